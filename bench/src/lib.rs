//! # armgen-bench
//!
//! Measurement side of armgen: the generated code of every bundled robot wired for side-by-side
//! timing (the criterion benchmark `benches/dynamics.rs`), the states they run on, the numeric
//! reference, and a reader of criterion's results for the `summary` binary. The `scaling`
//! binary is the scaling study (random chains and trees, 2 … 45 DOF).
//!
//! The generated Rust and C come from `generated/` (or `$ARMGEN_BENCH_GENERATED`), see `build.rs`:
//! the C is compiled at `-O3 -march=x86-64-v3` (the callgrind script's flags). [`visit`] hands
//! each robot's generated Rust type and its C twin (both implementing
//! [`armgen_runtime::Dynamics`]) to a [`Visitor`], so a benchmark is one generic function,
//! statically dispatched: the Rust is called directly (and may be inlined), the C through one
//! FFI call, like a user would call either.
#![warn(missing_docs)]

include!(concat!(env!("OUT_DIR"), "/generated.rs"));

pub mod results;

use armgen_runtime::control::Controller;
use armgen_runtime::reference::Model as Reference;
use armgen_runtime::Dynamics;
use nalgebra::DVector;
use rand::{Rng, SeedableRng};
use std::path::{Path, PathBuf};

/// Receives every wired robot from [`visit`].
pub trait Visitor {
    /// A robot: `R` is its generated Rust, `C` its generated C over FFI, `N` its DOF, `name` its
    /// module name (the bundle name, e.g. `sagittarius`).
    fn robot<R: Dynamics<N>, C: Dynamics<N>, const N: usize>(&mut self, name: &str);
    /// A generated HOFA controller of robot `name`: `R` in Rust, `C` in C.
    fn controller<R: Controller<N>, C: Controller<N>, const N: usize>(&mut self, name: &str);
}

/// The state of a generated C controller, as 8-byte words (the C struct holds doubles, bytes and
/// integers only, so a copy is a valid copy).
#[derive(Clone, Debug)]
pub struct CState(Vec<u64>);

impl CState {
    /// Zeroed storage for a C struct of `bytes` bytes.
    pub fn new(bytes: usize) -> CState {
        CState(vec![0; bytes.div_ceil(8).max(1)])
    }
    /// Pointer to the struct.
    pub fn as_mut_ptr(&mut self) -> *mut u64 {
        self.0.as_mut_ptr()
    }
}

/// The folder of the generated code this crate was built from (the robots of bench/robots.toml,
/// generated into `OUT_DIR`, by default).
pub fn generated_dir() -> PathBuf {
    PathBuf::from(env!("ARMGEN_BENCH_GENERATED_DIR"))
}

/// The workspace root.
pub fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().expect("bench/ has a parent").to_path_buf()
}

#[derive(serde::Deserialize)]
struct Manifest {
    robot: Vec<Entry>,
}

/// A robot of the bundle manifest (`bundled.toml` in the generated folder).
#[derive(serde::Deserialize, Clone, Debug)]
pub struct Entry {
    /// Module name.
    pub name: String,
    /// Description file, relative to the workspace root.
    pub file: String,
    /// Gravity override (m/s²).
    pub gravity: Option<[f64; 3]>,
}

/// The manifest entry of robot `name`: from the `bundled.toml` of the generated folder when it
/// has one (`$ARMGEN_BENCH_GENERATED`), else from bench/robots.toml.
pub fn entry(name: &str) -> Entry {
    let own = generated_dir().join("bundled.toml");
    let path = if own.is_file() { own } else { workspace_root().join("bench/robots.toml") };
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let m: Manifest = toml::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    m.robot.into_iter().find(|e| e.name == name).unwrap_or_else(|| panic!("{name} is not in {}", path.display()))
}

/// The description of robot `name` (with the manifest's gravity).
pub fn description(name: &str) -> armgen::desc::Description {
    let e = entry(name);
    let mut d = armgen::front::load(&workspace_root().join(&e.file)).unwrap_or_else(|err| panic!("{err}"));
    if let Some(g) = e.gravity {
        d.gravity = g.into();
    }
    d
}

/// The numeric reference model of robot `name`.
pub fn reference(name: &str) -> Reference {
    Reference::new(&description(name).to_reference()).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// Number of states every benchmark cycles through.
pub const STATES: usize = 64;

/// One state of an `N`-joint robot, as fixed arrays (for the generated code) and as vectors (for
/// the reference); `tau` = ID(q, q̇, q̈), so forward dynamics is fed realistic torques.
#[derive(Clone, Debug)]
pub struct State<const N: usize> {
    /// Joint positions.
    pub q: [f64; N],
    /// Joint velocities.
    pub qd: [f64; N],
    /// Joint accelerations.
    pub qdd: [f64; N],
    /// Joint torques, the reference's inverse dynamics at (q, q̇, q̈).
    pub tau: [f64; N],
    /// `q` as a vector.
    pub vq: DVector<f64>,
    /// `qd` as a vector.
    pub vqd: DVector<f64>,
    /// `qdd` as a vector.
    pub vqdd: DVector<f64>,
    /// `tau` as a vector.
    pub vtau: DVector<f64>,
}

/// [`STATES`] reproducible random states (seed 7): q ∈ [−π, π], q̇ ∈ [−2, 2], q̈ ∈ [−5, 5].
pub fn states<const N: usize>(reference: &Reference) -> Vec<State<N>> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let pi = std::f64::consts::PI;
    let mut draw = |r: f64| -> [f64; N] { std::array::from_fn(|_| rng.random_range(-r..r)) };
    (0..STATES)
        .map(|_| {
            let (q, qd, qdd) = (draw(pi), draw(2.0), draw(5.0));
            let v = |a: &[f64; N]| DVector::from_column_slice(a);
            let vtau = reference.inverse_dynamics(&v(&q), &v(&qd), &v(&qdd));
            let tau = std::array::from_fn(|i| vtau[i]);
            State { q, qd, qdd, tau, vq: v(&q), vqd: v(&qd), vqdd: v(&qdd), vtau }
        })
        .collect()
}

/// The controller spec a generated controller was made from, read from the `@generated` banner
/// of `<name>_control.rs` (`… from ROBOT and SPEC. Do not edit.`); `None` for the default spec.
pub fn controller_spec(name: &str) -> Option<PathBuf> {
    let path = generated_dir().join("src").join(format!("{name}_control.rs"));
    let text = std::fs::read_to_string(&path).ok()?;
    let banner = text.lines().next()?;
    let spec = banner.split(" and ").nth(1)?.split(". Do not edit").next()?.trim();
    (spec != "the default spec").then(|| workspace_root().join(spec))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The wiring computes what the reference computes, for every robot, Rust and C alike: a
    /// benchmark of the wrong function or with swapped arguments fails here.
    struct Agree(usize);

    fn close(a: &[f64], b: &[f64], what: &str) {
        let scale = armgen_runtime::compare::nan_max(1.0, armgen_runtime::compare::max_abs_of(b));
        for (x, y) in a.iter().zip(b) {
            assert!((x - y).abs() <= 1e-9 * scale, "{what}: {x} vs {y}");
        }
    }

    impl Visitor for Agree {
        fn robot<R: Dynamics<N>, C: Dynamics<N>, const N: usize>(&mut self, name: &str) {
            let reference = reference(name);
            for s in states::<N>(&reference).iter().take(4) {
                let (mut a, mut b) = ([[0.0; N]; N], [[0.0; N]; N]);
                R::mass_matrix(&s.q, &mut a);
                C::mass_matrix(&s.q, &mut b);
                let m = reference.mass_matrix(&s.vq).transpose();
                close(a.as_flattened(), m.as_slice(), &format!("{name} M Rust"));
                close(b.as_flattened(), m.as_slice(), &format!("{name} M C"));
                R::coriolis_matrix(&s.q, &s.qd, &mut a);
                C::coriolis_matrix(&s.q, &s.qd, &mut b);
                let c = reference.coriolis_matrix(&s.vq, &s.vqd).transpose();
                close(a.as_flattened(), c.as_slice(), &format!("{name} C Rust"));
                close(b.as_flattened(), c.as_slice(), &format!("{name} C C"));
                let (mut x, mut y) = ([0.0; N], [0.0; N]);
                R::gravity(&s.q, &mut x);
                C::gravity(&s.q, &mut y);
                let g = reference.gravity_torque(&s.vq);
                close(&x, g.as_slice(), &format!("{name} G Rust"));
                close(&y, g.as_slice(), &format!("{name} G C"));
                R::inverse_dynamics(&s.q, &s.qd, &s.qdd, &mut x);
                C::inverse_dynamics(&s.q, &s.qd, &s.qdd, &mut y);
                close(&x, &s.tau, &format!("{name} ID Rust"));
                close(&y, &s.tau, &format!("{name} ID C"));
                R::forward_dynamics(&s.q, &s.qd, &s.tau, &mut x);
                C::forward_dynamics(&s.q, &s.qd, &s.tau, &mut y);
                close(&x, &s.qdd, &format!("{name} FD Rust"));
                close(&y, &s.qdd, &format!("{name} FD C"));
            }
            self.0 += 1;
        }
        fn controller<R: Controller<N>, C: Controller<N>, const N: usize>(&mut self, name: &str) {
            let (mut r, mut c) = (R::init(), C::init());
            let reference = reference(name);
            for s in states::<N>(&reference).iter().take(8) {
                let (mut a, mut b) = ([0.0; N], [0.0; N]);
                let zero = [0.0; N];
                let sa = R::step(&mut r, &s.q, &s.qd, &zero, &zero, &zero, &mut a);
                let sb = C::step(&mut c, &s.q, &s.qd, &zero, &zero, &zero, &mut b);
                assert_eq!(sa, sb, "{name} hofa status");
                close(&a, &b, &format!("{name} hofa Rust vs C"));
            }
        }
    }

    #[test]
    fn every_bundled_robot_is_wired_and_computes_the_reference() {
        let mut v = Agree(0);
        visit(&mut v);
        assert!(v.0 >= 6, "only {} robots wired", v.0);
    }
}
