//! Shared helpers of the workspace tests: the bundled robots, their generated C (over FFI) and
//! generated Rust behind one dynamic interface, the numeric reference, and random states.

use armgen_runtime::reference::Model as Reference;
use armgen_runtime::Dynamics;
use rand::{Rng, SeedableRng};
use std::path::{Path, PathBuf};

/// A fresh temporary folder, removed (with what the test wrote into it) when this is dropped.
/// Derefs to its path, so `dir.join("x")` and `&dir` work where a path is wanted.
pub struct Scratch(tempfile::TempDir);

impl std::ops::Deref for Scratch {
    type Target = Path;
    fn deref(&self) -> &Path {
        self.0.path()
    }
}

impl AsRef<Path> for Scratch {
    fn as_ref(&self) -> &Path {
        self.0.path()
    }
}

/// A [`Scratch`] folder named after `what` (a prefix, for a reader of a left-over folder).
pub fn scratch(what: &str) -> Scratch {
    Scratch(tempfile::Builder::new().prefix(&format!("armgen-{what}-")).tempdir().expect("a temporary folder"))
}

/// The workspace root.
pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap().to_path_buf()
}

/// The folder with the generated C of the bundled unit `unit` (e.g. `panda_f32`): the committed
/// `generated/c`, or for the robots of tests/robots.toml the folder tests/build.rs generated
/// them into.
pub fn c_dir(unit: &str) -> PathBuf {
    let committed = root().join("generated/c");
    if committed.join(format!("{unit}.c")).exists() {
        committed
    } else {
        PathBuf::from(env!("OUT_DIR")).join("robots/c")
    }
}

/// A robot entry of generated/bundled.toml or tests/robots.toml.
#[derive(serde::Deserialize, Clone, Debug)]
pub struct Entry {
    pub name: String,
    pub file: String,
    pub gravity: Option<[f64; 3]>,
}

#[derive(serde::Deserialize)]
struct Manifest {
    robot: Vec<Entry>,
}

/// The bundled robots: the committed ones (generated/bundled.toml), then those the tests
/// generate at build time (tests/robots.toml), each once (an entry of the second that only adds
/// a precision to a robot of the first is not repeated).
pub fn bundled() -> Vec<Entry> {
    let mut all: Vec<Entry> = Vec::new();
    for manifest in ["generated/bundled.toml", "tests/robots.toml"] {
        let text = std::fs::read_to_string(root().join(manifest)).unwrap();
        for e in toml::from_str::<Manifest>(&text).unwrap().robot {
            if !all.iter().any(|a| a.name == e.name) {
                all.push(e);
            }
        }
    }
    all
}

/// The description of a bundled robot, with the manifest's gravity.
pub fn description(e: &Entry) -> armgen::desc::Description {
    let mut d = armgen::front::load(&root().join(&e.file)).unwrap();
    if let Some(g) = e.gravity {
        d.gravity = g.into();
    }
    d
}

/// The reference model of a bundled robot.
pub fn reference(e: &Entry) -> Reference {
    Reference::new(&description(e).to_reference()).unwrap()
}

/// f(q) → flat output.
pub type Fn1 = Box<dyn Fn(&[f64]) -> Vec<f64>>;
/// f(q, q̇) → flat output.
pub type Fn2 = Box<dyn Fn(&[f64], &[f64]) -> Vec<f64>>;
/// f(q, q̇, x) → flat output.
pub type Fn3 = Box<dyn Fn(&[f64], &[f64], &[f64]) -> Vec<f64>>;
/// `(q, qd) -> (M, C, G)`, matrices row-major.
pub type FnMcg = Box<dyn Fn(&[f64], &[f64]) -> (Vec<f64>, Vec<f64>, Vec<f64>)>;

/// Dynamics of one robot behind flat slices (row-major matrices), whatever implements them.
pub struct Dyn {
    pub dof: usize,
    pub joint_names: Vec<String>,
    pub mass_matrix: Fn1,
    pub coriolis_matrix: Fn2,
    pub gravity: Fn1,
    pub inverse_dynamics: Fn3,
    pub forward_dynamics: Fn3,
    pub mass_coriolis_gravity: FnMcg,
}

fn arr<const N: usize>(v: &[f64]) -> [f64; N] {
    v.try_into().unwrap()
}

/// The generated Rust of robot `R`.
pub fn rust<R: Dynamics<N> + 'static, const N: usize>() -> Dyn {
    Dyn {
        dof: N,
        joint_names: R::JOINT_NAMES.iter().map(|s| s.to_string()).collect(),
        mass_matrix: Box::new(|q| {
            let mut m = [[0.0; N]; N];
            R::mass_matrix(&arr(q), &mut m);
            m.iter().flatten().copied().collect()
        }),
        coriolis_matrix: Box::new(|q, qd| {
            let mut c = [[0.0; N]; N];
            R::coriolis_matrix(&arr(q), &arr(qd), &mut c);
            c.iter().flatten().copied().collect()
        }),
        gravity: Box::new(|q| {
            let mut g = [0.0; N];
            R::gravity(&arr(q), &mut g);
            g.to_vec()
        }),
        inverse_dynamics: Box::new(|q, qd, qdd| {
            let mut t = [0.0; N];
            R::inverse_dynamics(&arr(q), &arr(qd), &arr(qdd), &mut t);
            t.to_vec()
        }),
        forward_dynamics: Box::new(|q, qd, tau| {
            let mut a = [0.0; N];
            R::forward_dynamics(&arr(q), &arr(qd), &arr(tau), &mut a);
            a.to_vec()
        }),
        mass_coriolis_gravity: Box::new(|q, qd| {
            let (mut m, mut c, mut g) = ([[0.0; N]; N], [[0.0; N]; N], [0.0; N]);
            R::mass_coriolis_gravity(&arr(q), &arr(qd), &mut m, &mut c, &mut g);
            (m.iter().flatten().copied().collect(), c.iter().flatten().copied().collect(), g.to_vec())
        }),
    }
}

/// C function pointers of one generated robot.
pub struct CFns {
    pub dof: usize,
    pub names: *const *const std::ffi::c_char,
    pub mass_matrix: unsafe extern "C" fn(*const f64, *mut f64),
    pub coriolis_matrix: unsafe extern "C" fn(*const f64, *const f64, *mut f64),
    pub gravity: unsafe extern "C" fn(*const f64, *mut f64),
    pub inverse_dynamics: unsafe extern "C" fn(*const f64, *const f64, *const f64, *mut f64),
    pub forward_dynamics: unsafe extern "C" fn(*const f64, *const f64, *const f64, *mut f64),
    /// The fused M, C, G, where the unit has the `fused` group.
    pub mass_coriolis_gravity: Option<unsafe extern "C" fn(*const f64, *const f64, *mut f64, *mut f64, *mut f64)>,
}

/// Declares the C API of a generated robot and returns its [`CFns`] (the last name, the fused
/// M, C, G, is left out for a unit without the `fused` group).
#[macro_export]
macro_rules! c_robot {
    ($dof:expr, $names:ident, $mm:ident, $cm:ident, $g:ident, $id:ident, $fd:ident $(, $mcg:ident)?) => {{
        unsafe extern "C" {
            static $names: [*const std::ffi::c_char; $dof];
            fn $mm(q: *const f64, m: *mut f64);
            fn $cm(q: *const f64, qd: *const f64, c: *mut f64);
            fn $g(q: *const f64, g: *mut f64);
            fn $id(q: *const f64, qd: *const f64, qdd: *const f64, tau: *mut f64);
            fn $fd(q: *const f64, qd: *const f64, tau: *const f64, qdd: *mut f64);
            $(fn $mcg(q: *const f64, qd: *const f64, m: *mut f64, c: *mut f64, g: *mut f64);)?
        }
        // The first of [Some(fused), None], or None without it.
        let fused: Option<unsafe extern "C" fn(*const f64, *const f64, *mut f64, *mut f64, *mut f64)> =
            [$(Some($mcg as unsafe extern "C" fn(*const f64, *const f64, *mut f64, *mut f64, *mut f64)),)? None][0];
        $crate::CFns {
            dof: $dof,
            names: std::ptr::addr_of!($names) as *const *const std::ffi::c_char,
            mass_matrix: $mm,
            coriolis_matrix: $cm,
            gravity: $g,
            inverse_dynamics: $id,
            forward_dynamics: $fd,
            mass_coriolis_gravity: fused,
        }
    }};
}

/// Wraps C function pointers as a [`Dyn`] (checking every call's array sizes on the Rust side).
pub fn c(f: CFns) -> Dyn {
    let n = f.dof;
    let joint_names =
        (0..n).map(|i| unsafe { std::ffi::CStr::from_ptr(*f.names.add(i)) }.to_str().unwrap().to_string()).collect();
    let (mm, cm, g, id, fd) = (f.mass_matrix, f.coriolis_matrix, f.gravity, f.inverse_dynamics, f.forward_dynamics);
    let mcg = f.mass_coriolis_gravity;
    Dyn {
        dof: n,
        joint_names,
        mass_matrix: Box::new(move |q| {
            assert_eq!(q.len(), n);
            let mut m = vec![0.0; n * n];
            unsafe { mm(q.as_ptr(), m.as_mut_ptr()) };
            m
        }),
        coriolis_matrix: Box::new(move |q, qd| {
            assert!(q.len() == n && qd.len() == n);
            let mut c = vec![0.0; n * n];
            unsafe { cm(q.as_ptr(), qd.as_ptr(), c.as_mut_ptr()) };
            c
        }),
        gravity: Box::new(move |q| {
            assert_eq!(q.len(), n);
            let mut out = vec![0.0; n];
            unsafe { g(q.as_ptr(), out.as_mut_ptr()) };
            out
        }),
        inverse_dynamics: Box::new(move |q, qd, qdd| {
            assert!(q.len() == n && qd.len() == n && qdd.len() == n);
            let mut out = vec![0.0; n];
            unsafe { id(q.as_ptr(), qd.as_ptr(), qdd.as_ptr(), out.as_mut_ptr()) };
            out
        }),
        forward_dynamics: Box::new(move |q, qd, tau| {
            assert!(q.len() == n && qd.len() == n && tau.len() == n);
            let mut out = vec![0.0; n];
            unsafe { fd(q.as_ptr(), qd.as_ptr(), tau.as_ptr(), out.as_mut_ptr()) };
            out
        }),
        mass_coriolis_gravity: Box::new(move |q, qd| {
            assert!(q.len() == n && qd.len() == n);
            let (mut m, mut c, mut gv) = (vec![0.0; n * n], vec![0.0; n * n], vec![0.0; n]);
            match mcg {
                Some(mcg) => unsafe { mcg(q.as_ptr(), qd.as_ptr(), m.as_mut_ptr(), c.as_mut_ptr(), gv.as_mut_ptr()) },
                // Without the fused group, the three functions in turn (as the Rust trait's default).
                None => unsafe {
                    mm(q.as_ptr(), m.as_mut_ptr());
                    cm(q.as_ptr(), qd.as_ptr(), c.as_mut_ptr());
                    g(q.as_ptr(), gv.as_mut_ptr());
                },
            }
            (m, c, gv)
        }),
    }
}

/// The robots of `tests/robots.toml`, generated at build time (`tests/build.rs`), as Rust
/// modules beside the committed ones of `armgen_generated`.
#[allow(missing_docs)]
#[doc(hidden)]
pub mod gen {
    include!(concat!(env!("OUT_DIR"), "/robots.rs"));
}

/// Generated C and generated Rust of every bundled robot, by bundle name.
pub fn implementations(name: &str) -> (Dyn, Dyn) {
    use armgen_generated as c;
    use gen as g;
    match name {
        "sagittarius" => (rust::<c::sagittarius::Sagittarius, { c::sagittarius::DOF }>(), c_for(name)),
        "sagittarius_urdf" => {
            (rust::<g::sagittarius_urdf::SagittariusUrdf, { g::sagittarius_urdf::DOF }>(), c_for(name))
        }
        "planar2" => (rust::<c::planar2::Planar2, { c::planar2::DOF }>(), c_for(name)),
        "panda" => (rust::<g::panda::Panda, { g::panda::DOF }>(), c_for(name)),
        "a1" => (rust::<g::a1::A1, { g::a1::DOF }>(), c_for(name)),
        "features_demo" => (rust::<g::features_demo::FeaturesDemo, { g::features_demo::DOF }>(), c_for(name)),
        "ur5" => (rust::<g::ur5::Ur5, { g::ur5::DOF }>(), c_for(name)),
        other => panic!("no implementations registered for bundled robot {other}; add it to tests/lib.rs"),
    }
}

fn c_for(name: &str) -> Dyn {
    c(match name {
        "sagittarius" => c_robot!(
            6,
            sagittarius_joint_names,
            sagittarius_mass_matrix,
            sagittarius_coriolis_matrix,
            sagittarius_gravity,
            sagittarius_inverse_dynamics,
            sagittarius_forward_dynamics
        ),
        "sagittarius_urdf" => c_robot!(
            6,
            sagittarius_urdf_joint_names,
            sagittarius_urdf_mass_matrix,
            sagittarius_urdf_coriolis_matrix,
            sagittarius_urdf_gravity,
            sagittarius_urdf_inverse_dynamics,
            sagittarius_urdf_forward_dynamics,
            sagittarius_urdf_mass_coriolis_gravity
        ),
        "planar2" => c_robot!(
            2,
            planar2_joint_names,
            planar2_mass_matrix,
            planar2_coriolis_matrix,
            planar2_gravity,
            planar2_inverse_dynamics,
            planar2_forward_dynamics,
            planar2_mass_coriolis_gravity
        ),
        "panda" => c_robot!(
            7,
            panda_joint_names,
            panda_mass_matrix,
            panda_coriolis_matrix,
            panda_gravity,
            panda_inverse_dynamics,
            panda_forward_dynamics,
            panda_mass_coriolis_gravity
        ),
        "a1" => c_robot!(
            12,
            a1_joint_names,
            a1_mass_matrix,
            a1_coriolis_matrix,
            a1_gravity,
            a1_inverse_dynamics,
            a1_forward_dynamics,
            a1_mass_coriolis_gravity
        ),
        "features_demo" => c_robot!(
            7,
            features_demo_joint_names,
            features_demo_mass_matrix,
            features_demo_coriolis_matrix,
            features_demo_gravity,
            features_demo_inverse_dynamics,
            features_demo_forward_dynamics,
            features_demo_mass_coriolis_gravity
        ),
        "ur5" => c_robot!(
            6,
            ur5_joint_names,
            ur5_mass_matrix,
            ur5_coriolis_matrix,
            ur5_gravity,
            ur5_inverse_dynamics,
            ur5_forward_dynamics,
            ur5_mass_coriolis_gravity
        ),
        other => panic!("no C registered for {other}"),
    })
}

/// Random states (q within limits or ±π, q̇ in ±2, q̈ in ±5), reproducible.
pub struct States {
    rng: rand_chacha::ChaCha8Rng,
    limits: Vec<(f64, f64)>,
}

impl States {
    pub fn new(e: &Entry, seed: u64) -> Self {
        let model = armgen::model::Model::from_description(&description(e)).unwrap();
        let limits = model
            .bodies
            .iter()
            .map(|b| match (b.limits.lower, b.limits.upper) {
                (Some(lo), Some(hi)) if lo < hi => (lo, hi),
                _ => (-std::f64::consts::PI, std::f64::consts::PI),
            })
            .collect();
        States { rng: rand_chacha::ChaCha8Rng::seed_from_u64(seed), limits }
    }
    /// (q, q̇, q̈).
    pub fn sample(&mut self) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let q = self.limits.iter().map(|&(lo, hi)| self.rng.random_range(lo..hi)).collect();
        let n = self.limits.len();
        let qd = (0..n).map(|_| self.rng.random_range(-2.0..2.0)).collect();
        let qdd = (0..n).map(|_| self.rng.random_range(-5.0..5.0)).collect();
        (q, qd, qdd)
    }
}

/// The HOFA design of a controller design (panics without one: tests only).
pub fn hofa(design: &armgen::control::design::Design) -> &armgen::control::law::hofa::HofaDesign {
    design.law::<armgen::control::law::hofa::HofaDesign>().expect("the design has a HOFA law")
}

/// max |a − b| / max(max |b|, floor), NaN on any NaN ([`armgen_runtime::compare`]).
pub fn rel_err(a: &[f64], b: &[f64], floor: f64) -> f64 {
    assert_eq!(a.len(), b.len());
    armgen_runtime::compare::rel_err(a, b, floor)
}

/// The generated controllers (`generated/<name>_control.*`) in C (over FFI) and Rust, and the
/// reference implementation of the same laws, behind one interface with a plain state.
pub mod control {
    use armgen_runtime::control::Status;
    use armgen_runtime::reference::control as rc;
    use nalgebra::DVector;

    /// A controller state in plain vectors (the union of every law's fields).
    #[derive(Clone, Debug, PartialEq)]
    pub struct Plain {
        pub z: Vec<f64>,
        pub d_hat: Vec<f64>,
        pub u_prev: Vec<f64>,
        pub primed: bool,
        pub ramp: Vec<f64>,
        pub q_hold: Vec<f64>,
        pub has_q_hold: bool,
        pub saturated: Vec<bool>,
        pub step: u64,
        pub status: u32,
    }

    /// One step's inputs.
    pub struct Inputs<'a> {
        pub q: &'a [f64],
        pub qd: &'a [f64],
        pub q_ref: &'a [f64],
        pub qd_ref: &'a [f64],
        pub qdd_ref: &'a [f64],
    }

    /// `step(state, inputs) -> (tau, d_hat, status)`.
    pub type StepFn = Box<dyn Fn(&mut Plain, &Inputs) -> (Vec<f64>, Vec<f64>, u32)>;

    /// One controller implementation.
    pub struct Impl {
        pub init: Box<dyn Fn() -> Plain>,
        pub step: StepFn,
    }

    fn arr<const N: usize>(v: &[f64]) -> [f64; N] {
        v.try_into().unwrap()
    }

    /// State of a C controller with an observer.
    #[repr(C)]
    #[derive(Clone, Copy)]
    pub struct CHofa<const N: usize> {
        pub z: [f64; N],
        pub d_hat: [f64; N],
        pub u_prev: [f64; N],
        pub q_hold: [f64; N],
        pub saturated: [u8; N],
        pub has_q_hold: u8,
        pub primed: u8,
        pub step: u64,
        pub status: u32,
    }

    /// State of a C controller with `R` gain ramps (`R` = 0: none; C has no empty arrays, so
    /// the ramp-less layout is [`CPlain`]).
    #[repr(C)]
    #[derive(Clone, Copy)]
    pub struct CRamp<const N: usize, const R: usize> {
        pub ramp: [f64; R],
        pub q_hold: [f64; N],
        pub saturated: [u8; N],
        pub has_q_hold: u8,
        pub step: u64,
        pub status: u32,
    }

    /// State of a C controller without observer and ramps.
    #[repr(C)]
    #[derive(Clone, Copy)]
    pub struct CPlain<const N: usize> {
        pub q_hold: [f64; N],
        pub saturated: [u8; N],
        pub has_q_hold: u8,
        pub step: u64,
        pub status: u32,
    }

    /// C step without d_hat.
    pub type CStep<S> =
        unsafe extern "C" fn(*mut S, *const f64, *const f64, *const f64, *const f64, *const f64, *mut f64) -> u32;
    /// C step with d_hat.
    pub type CStepObs<S> = unsafe extern "C" fn(
        *mut S,
        *const f64,
        *const f64,
        *const f64,
        *const f64,
        *const f64,
        *mut f64,
        *mut f64,
    ) -> u32;

    fn u8s<const N: usize>(b: &[bool]) -> [u8; N] {
        let mut o = [0u8; N];
        for (x, &y) in o.iter_mut().zip(b) {
            *x = y as u8;
        }
        o
    }

    /// A C controller with an observer.
    pub fn c_hofa<const N: usize>(init: unsafe extern "C" fn(*mut CHofa<N>), step: CStepObs<CHofa<N>>) -> Impl {
        let to = |p: &Plain| CHofa::<N> {
            z: arr(&p.z),
            d_hat: arr(&p.d_hat),
            u_prev: arr(&p.u_prev),
            q_hold: arr(&p.q_hold),
            saturated: u8s(&p.saturated),
            has_q_hold: p.has_q_hold as u8,
            primed: p.primed as u8,
            step: p.step,
            status: p.status,
        };
        let from = |s: &CHofa<N>| Plain {
            z: s.z.to_vec(),
            d_hat: s.d_hat.to_vec(),
            u_prev: s.u_prev.to_vec(),
            primed: s.primed != 0,
            ramp: vec![],
            q_hold: s.q_hold.to_vec(),
            has_q_hold: s.has_q_hold != 0,
            saturated: s.saturated.iter().map(|&x| x != 0).collect(),
            step: s.step,
            status: s.status,
        };
        Impl {
            init: Box::new(move || {
                let mut s = std::mem::MaybeUninit::<CHofa<N>>::zeroed();
                unsafe { init(s.as_mut_ptr()) };
                from(&unsafe { s.assume_init() })
            }),
            step: Box::new(move |p, i| {
                let mut s = to(p);
                let (mut tau, mut d) = ([0.0; N], [0.0; N]);
                let st = unsafe {
                    step(
                        &mut s,
                        i.q.as_ptr(),
                        i.qd.as_ptr(),
                        i.q_ref.as_ptr(),
                        i.qd_ref.as_ptr(),
                        i.qdd_ref.as_ptr(),
                        tau.as_mut_ptr(),
                        d.as_mut_ptr(),
                    )
                };
                *p = from(&s);
                (tau.to_vec(), d.to_vec(), st)
            }),
        }
    }

    /// A C controller with `R` > 0 ramps.
    pub fn c_ramp<const N: usize, const R: usize>(
        init: unsafe extern "C" fn(*mut CRamp<N, R>),
        step: CStep<CRamp<N, R>>,
    ) -> Impl {
        let to = |p: &Plain| CRamp::<N, R> {
            ramp: arr(&p.ramp),
            q_hold: arr(&p.q_hold),
            saturated: u8s(&p.saturated),
            has_q_hold: p.has_q_hold as u8,
            step: p.step,
            status: p.status,
        };
        let from = |s: &CRamp<N, R>| Plain {
            z: vec![0.0; N],
            d_hat: vec![0.0; N],
            u_prev: vec![0.0; N],
            primed: false,
            ramp: s.ramp.to_vec(),
            q_hold: s.q_hold.to_vec(),
            has_q_hold: s.has_q_hold != 0,
            saturated: s.saturated.iter().map(|&x| x != 0).collect(),
            step: s.step,
            status: s.status,
        };
        c_plain_impl::<_, N>(init, step, to, from)
    }

    /// A C controller without observer and ramps.
    pub fn c_plain<const N: usize>(init: unsafe extern "C" fn(*mut CPlain<N>), step: CStep<CPlain<N>>) -> Impl {
        let to = |p: &Plain| CPlain::<N> {
            q_hold: arr(&p.q_hold),
            saturated: u8s(&p.saturated),
            has_q_hold: p.has_q_hold as u8,
            step: p.step,
            status: p.status,
        };
        let from = |s: &CPlain<N>| Plain {
            z: vec![0.0; N],
            d_hat: vec![0.0; N],
            u_prev: vec![0.0; N],
            primed: false,
            ramp: vec![],
            q_hold: s.q_hold.to_vec(),
            has_q_hold: s.has_q_hold != 0,
            saturated: s.saturated.iter().map(|&x| x != 0).collect(),
            step: s.step,
            status: s.status,
        };
        c_plain_impl::<_, N>(init, step, to, from)
    }

    fn c_plain_impl<S: 'static, const N: usize>(
        init: unsafe extern "C" fn(*mut S),
        step: CStep<S>,
        to: impl Fn(&Plain) -> S + 'static,
        from: impl Fn(&S) -> Plain + Copy + 'static,
    ) -> Impl {
        Impl {
            init: Box::new(move || {
                let mut s = std::mem::MaybeUninit::<S>::zeroed();
                unsafe { init(s.as_mut_ptr()) };
                from(&unsafe { s.assume_init() })
            }),
            step: Box::new(move |p, i| {
                let mut s = to(p);
                let mut tau = [0.0; N];
                let st = unsafe {
                    step(
                        &mut s,
                        i.q.as_ptr(),
                        i.qd.as_ptr(),
                        i.q_ref.as_ptr(),
                        i.qd_ref.as_ptr(),
                        i.qdd_ref.as_ptr(),
                        tau.as_mut_ptr(),
                    )
                };
                *p = from(&s);
                (tau.to_vec(), vec![0.0; N], st)
            }),
        }
    }

    /// A generated Rust controller module as an [`Impl`]: `rust_impl!(N, path::to::law, kind)`
    /// with kind `hofa`, `ramp` or `plain`.
    #[macro_export]
    macro_rules! rust_impl {
        ($n:expr, $($m:ident)::+, hofa) => {{
            use $($m)::+ as m;
            fn to(p: &$crate::control::Plain) -> m::State {
                let mut s = m::State::new();
                s.z = p.z.as_slice().try_into().unwrap();
                s.d_hat = p.d_hat.as_slice().try_into().unwrap();
                s.u_prev = p.u_prev.as_slice().try_into().unwrap();
                s.primed = p.primed;
                $crate::rust_impl!(@common s, p);
                s
            }
            fn from(s: &m::State) -> $crate::control::Plain {
                $crate::control::Plain {
                    z: s.z.to_vec(), d_hat: s.d_hat.to_vec(), u_prev: s.u_prev.to_vec(), primed: s.primed,
                    ramp: vec![], q_hold: s.q_hold.to_vec(), has_q_hold: s.has_q_hold,
                    saturated: s.saturated.to_vec(), step: s.step, status: s.status.0,
                }
            }
            $crate::control::Impl {
                init: Box::new(|| from(&m::init())),
                step: Box::new(|p, i| {
                    let mut s = to(p);
                    let (mut tau, mut d) = ([0.0; $n], [0.0; $n]);
                    let st = m::step(&mut s, &i.q.try_into().unwrap(), &i.qd.try_into().unwrap(),
                        &i.q_ref.try_into().unwrap(), &i.qd_ref.try_into().unwrap(), &i.qdd_ref.try_into().unwrap(),
                        &mut tau, &mut d);
                    *p = from(&s);
                    (tau.to_vec(), d.to_vec(), st.0)
                }),
            }
        }};
        ($n:expr, $($m:ident)::+, $kind:ident) => {{
            use $($m)::+ as m;
            fn to(p: &$crate::control::Plain) -> m::State {
                let mut s = m::State::new();
                $crate::rust_impl!(@ramp $kind s, p);
                $crate::rust_impl!(@common s, p);
                s
            }
            fn from(s: &m::State) -> $crate::control::Plain {
                $crate::control::Plain {
                    z: vec![0.0; $n], d_hat: vec![0.0; $n], u_prev: vec![0.0; $n], primed: false,
                    ramp: $crate::rust_impl!(@ramp_out $kind s), q_hold: s.q_hold.to_vec(), has_q_hold: s.has_q_hold,
                    saturated: s.saturated.to_vec(), step: s.step, status: s.status.0,
                }
            }
            $crate::control::Impl {
                init: Box::new(|| from(&m::init())),
                step: Box::new(|p, i| {
                    let mut s = to(p);
                    let mut tau = [0.0; $n];
                    let st = m::step(&mut s, &i.q.try_into().unwrap(), &i.qd.try_into().unwrap(),
                        &i.q_ref.try_into().unwrap(), &i.qd_ref.try_into().unwrap(), &i.qdd_ref.try_into().unwrap(),
                        &mut tau);
                    *p = from(&s);
                    (tau.to_vec(), vec![0.0; $n], st.0)
                }),
            }
        }};
        (@common $s:ident, $p:ident) => {
            $s.q_hold = $p.q_hold.as_slice().try_into().unwrap();
            $s.has_q_hold = $p.has_q_hold;
            $s.saturated = $p.saturated.as_slice().try_into().unwrap();
            $s.step = $p.step;
            $s.status = armgen_runtime::control::Status($p.status);
        };
        (@ramp ramp $s:ident, $p:ident) => { $s.ramp = $p.ramp.as_slice().try_into().unwrap(); };
        (@ramp plain $s:ident, $p:ident) => {};
        (@ramp_out ramp $s:ident) => { $s.ramp.to_vec() };
        (@ramp_out plain $s:ident) => { vec![] };
    }

    /// The reference implementation as an [`Impl`] (the model is leaked: tests only).
    pub fn reference(
        model: armgen_runtime::reference::Model,
        common: rc::Common,
        law: std::sync::Arc<dyn rc::Law>,
    ) -> Impl {
        let model: &'static armgen_runtime::reference::Model = Box::leak(Box::new(model));
        let ctl: &'static rc::Controller<'static> = Box::leak(Box::new(rc::Controller::new(model, common, law)));
        let v = |x: &[f64]| DVector::from_vec(x.to_vec());
        let from = |s: &rc::State| Plain {
            z: s.z.as_slice().to_vec(),
            d_hat: s.d_hat.as_slice().to_vec(),
            u_prev: s.u_prev.as_slice().to_vec(),
            primed: s.primed,
            ramp: s.ramp.clone(),
            q_hold: s.q_hold.as_ref().map_or(vec![0.0; s.z.len()], |q| q.as_slice().to_vec()),
            has_q_hold: s.q_hold.is_some(),
            saturated: s.saturated.clone(),
            step: s.step,
            status: s.status.0,
        };
        Impl {
            init: Box::new(move || from(&ctl.init())),
            step: Box::new(move |p, i| {
                let mut s = ctl.init();
                s.z = v(&p.z);
                s.d_hat = v(&p.d_hat);
                s.u_prev = v(&p.u_prev);
                s.primed = p.primed;
                s.ramp = p.ramp.clone();
                s.q_hold = p.has_q_hold.then(|| v(&p.q_hold));
                s.saturated = p.saturated.clone();
                s.step = p.step;
                s.status = Status(p.status);
                let out = ctl.step(&mut s, &v(i.q), &v(i.qd), &v(i.q_ref), &v(i.qd_ref), &v(i.qdd_ref));
                let mut np = from(&s);
                if !np.has_q_hold {
                    np.q_hold = p.q_hold.clone();
                }
                *p = np;
                (out.tau.as_slice().to_vec(), out.d_hat.as_slice().to_vec(), out.status.0)
            }),
        }
    }

    macro_rules! c_decls {
        ($($name:ident: $ty:ty;)*) => {
            unsafe extern "C" {
                $(pub fn $name(s: *mut $ty);)*
            }
        };
    }
    macro_rules! c_steps {
        ($($name:ident: $ty:ty;)*) => {
            unsafe extern "C" {
                $(pub fn $name(s: *mut $ty, q: *const f64, qd: *const f64, q_ref: *const f64, qd_ref: *const f64,
                    qdd_ref: *const f64, tau: *mut f64) -> u32;)*
            }
        };
    }
    c_decls! {
        sagittarius_hofa_init: CHofa<6>;
        sagittarius_ct_init: CPlain<6>;
        sagittarius_pd_init: CRamp<6, 2>;
        sagittarius_backstepping_init: CRamp<6, 2>;
        planar2_hofa_init: CHofa<2>;
        planar2_ct_init: CPlain<2>;
        planar2_pd_init: CRamp<2, 1>;
        planar2_backstepping_init: CRamp<2, 1>;
    }
    c_steps! {
        sagittarius_ct_step: CPlain<6>;
        sagittarius_pd_step: CRamp<6, 2>;
        sagittarius_backstepping_step: CRamp<6, 2>;
        planar2_ct_step: CPlain<2>;
        planar2_pd_step: CRamp<2, 1>;
        planar2_backstepping_step: CRamp<2, 1>;
    }
    unsafe extern "C" {
        pub fn sagittarius_hofa_step(
            s: *mut CHofa<6>,
            q: *const f64,
            qd: *const f64,
            q_ref: *const f64,
            qd_ref: *const f64,
            qdd_ref: *const f64,
            tau: *mut f64,
            d_hat: *mut f64,
        ) -> u32;
        pub fn planar2_hofa_step(
            s: *mut CHofa<2>,
            q: *const f64,
            qd: *const f64,
            q_ref: *const f64,
            qd_ref: *const f64,
            qdd_ref: *const f64,
            tau: *mut f64,
            d_hat: *mut f64,
        ) -> u32;
        pub fn sagittarius_hofa_split(
            q: *const f64,
            qd: *const f64,
            q_ref: *const f64,
            qd_ref: *const f64,
            qdd_ref: *const f64,
            d_hat: *const f64,
            u_c: *mut f64,
            u_f: *mut f64,
        );
    }

    /// (law name, Rust, C) of every committed controller of bundled robot `robot`.
    pub fn committed(robot: &str) -> Vec<(&'static str, Impl, Impl)> {
        use armgen_generated::{planar2_control as p2, sagittarius_control as sg};
        let _ = (&sg::DT, &p2::DT);
        match robot {
            "sagittarius" => vec![
                ("hofa", crate::rust_impl!(6, sg::hofa, hofa), c_hofa(sagittarius_hofa_init, sagittarius_hofa_step)),
                ("ct", crate::rust_impl!(6, sg::ct, plain), c_plain(sagittarius_ct_init, sagittarius_ct_step)),
                ("pd", crate::rust_impl!(6, sg::pd, ramp), c_ramp(sagittarius_pd_init, sagittarius_pd_step)),
                (
                    "backstepping",
                    crate::rust_impl!(6, sg::backstepping, ramp),
                    c_ramp(sagittarius_backstepping_init, sagittarius_backstepping_step),
                ),
            ],
            "planar2" => vec![
                ("hofa", crate::rust_impl!(2, p2::hofa, hofa), c_hofa(planar2_hofa_init, planar2_hofa_step)),
                ("ct", crate::rust_impl!(2, p2::ct, plain), c_plain(planar2_ct_init, planar2_ct_step)),
                ("pd", crate::rust_impl!(2, p2::pd, ramp), c_ramp(planar2_pd_init, planar2_pd_step)),
                (
                    "backstepping",
                    crate::rust_impl!(2, p2::backstepping, ramp),
                    c_ramp(planar2_backstepping_init, planar2_backstepping_step),
                ),
            ],
            other => panic!("no committed controllers registered for {other}; add them to tests/lib.rs"),
        }
    }
}

/// The seed experiment (`EXPERIMENT.md`) on the bundled sagittarius arm, shared by the
/// controller tests.
pub mod seed {
    /// The seed's reference [q_ref, q̇_ref, q̈_ref] at time `t`.
    pub fn reference(t: f64) -> [[f64; 6]; 3] {
        let w = 0.6;
        let a = [0.1, 0.3, 0.5, 0.7, 0.9, 1.5];
        let cosine = [true, false, true, false, true, false];
        let mut out = [[0.0; 6]; 3];
        for i in 0..6 {
            let (s, c) = (w * t).sin_cos();
            if cosine[i] {
                out[0][i] = a[i] * c;
                out[1][i] = -a[i] * w * s;
                out[2][i] = -a[i] * w * w * c;
            } else {
                out[0][i] = a[i] * s;
                out[1][i] = a[i] * w * c;
                out[2][i] = -a[i] * w * w * s;
            }
        }
        out
    }

    /// The seed experiment's disturbance d(t) (N m).
    pub fn disturbance(t: f64) -> [f64; 6] {
        let (s, c) = ((6.0 * t).sin(), (6.0 * t).cos());
        [20.0 * s, 40.0 * s, 10.0 * s, 2.0 * c, 0.5 * c, 0.1 * c]
    }

    /// One controller sample of the plant M q̈ + C q̇ + G = τ + d(t) (the generated f64 forward
    /// dynamics of sagittarius), τ held over the sample: RK4 with 4 substeps from t to t + dt.
    pub fn plant_sample(t: f64, dt: f64, tau: &[f64; 6], q: &mut [f64; 6], qd: &mut [f64; 6]) {
        use armgen_generated::sagittarius as robot;
        let h = dt / 4.0;
        let acc = |t: f64, q: &[f64; 6], qd: &[f64; 6]| {
            let d = disturbance(t);
            let u: [f64; 6] = std::array::from_fn(|i| tau[i] + d[i]);
            let mut a = [0.0; 6];
            robot::forward_dynamics(q, qd, &u, &mut a);
            a
        };
        let add = |a: &[f64; 6], b: &[f64; 6], s: f64| -> [f64; 6] { std::array::from_fn(|i| a[i] + s * b[i]) };
        for j in 0..4 {
            let t0 = t + j as f64 * h;
            let (q1, v1) = (*q, *qd);
            let k1a = acc(t0, &q1, &v1);
            let (q2, v2) = (add(&q1, &v1, h / 2.0), add(&v1, &k1a, h / 2.0));
            let k2a = acc(t0 + h / 2.0, &q2, &v2);
            let (q3, v3) = (add(&q1, &v2, h / 2.0), add(&v1, &k2a, h / 2.0));
            let k3a = acc(t0 + h / 2.0, &q3, &v3);
            let (q4, v4) = (add(&q1, &v3, h), add(&v1, &k3a, h));
            let k4a = acc(t0 + h, &q4, &v4);
            *q = std::array::from_fn(|i| q1[i] + h / 6.0 * (v1[i] + 2.0 * v2[i] + 2.0 * v3[i] + v4[i]));
            *qd = std::array::from_fn(|i| v1[i] + h / 6.0 * (k1a[i] + 2.0 * k2a[i] + 2.0 * k3a[i] + k4a[i]));
        }
    }
}

/// The runtime's rlib and the folder of its dependencies, from the calling test binary's build
/// (to compile generated Rust with rustc).
pub fn runtime_rlib() -> (PathBuf, PathBuf) {
    let exe = std::env::current_exe().unwrap();
    let deps = exe.parent().unwrap().to_path_buf();
    let mut rlibs: Vec<PathBuf> = std::fs::read_dir(&deps)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| {
            let n = p.file_name().unwrap().to_string_lossy();
            n.starts_with("libarmgen_runtime-") && n.ends_with(".rlib")
        })
        .collect();
    rlibs.sort_by_key(|p| std::fs::metadata(p).and_then(|m| m.modified()).ok());
    (rlibs.pop().expect("the runtime rlib is built with this test"), deps)
}
