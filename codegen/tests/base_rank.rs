//! The base parameters a fit can use. On every robot of the suite's outside-reference list (the
//! bundled URDFs that `tests/pinocchio.rs` compares with Pinocchio: `generated/bundled.toml` and
//! `tests/robots.toml`), and on Kinova (example-robot-data's `kinova.urdf`, whose near-dependent
//! combinations made NBASE too large), default and `--exact`: the generated base regressor
//! stacked over 200 fresh random states has full column rank NBASE with
//! σ_min / σ_max ≥ 1e-8 (in SI units, and with every column scaled to unit norm), and
//! Y_b θ equals the numeric reference's inverse dynamics to 1e-10 (relative, per state).
//!
//! Run with `-- --nocapture` for the table.

use armgen_runtime::compare::MaxError;
use nalgebra::{DMatrix, DVector};
use rand::{Rng, SeedableRng};
use std::path::{Path, PathBuf};

const STATES: usize = 200;

fn root() -> PathBuf {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/..")).to_path_buf()
}

#[derive(serde::Deserialize)]
struct Entry {
    file: String,
    gravity: Option<[f64; 3]>,
}

#[derive(serde::Deserialize)]
struct Manifest {
    robot: Vec<Entry>,
}

/// The URDFs of the two manifests (each file once), then Kinova.
fn robots() -> Vec<(String, Option<[f64; 3]>)> {
    let mut all: Vec<(String, Option<[f64; 3]>)> = Vec::new();
    for manifest in ["generated/bundled.toml", "tests/robots.toml"] {
        let text = std::fs::read_to_string(root().join(manifest)).expect("manifest");
        for e in toml::from_str::<Manifest>(&text).expect("manifest TOML").robot {
            if e.file.ends_with(".urdf") && !all.iter().any(|(f, _)| *f == e.file) {
                all.push((e.file, e.gravity));
            }
        }
    }
    all.push(("bench/urdf/kinova.urdf".into(), None));
    all
}

/// Singular values of `m` with every nonzero column scaled to unit norm, largest first.
fn scaled_singular_values(m: &DMatrix<f64>) -> Vec<f64> {
    let mut s = m.clone();
    for mut c in s.column_iter_mut() {
        let norm = c.norm();
        if norm > 0.0 {
            c /= norm;
        }
    }
    let mut sv: Vec<f64> = s.singular_values().iter().copied().collect();
    sv.sort_by(|a, b| b.partial_cmp(a).expect("finite singular values"));
    sv
}

/// The generated base regressor stacked over [`STATES`] fresh random states (not those the base
/// parameters were found on): σ_min / σ_max in SI units and with unit columns, and the largest
/// relative error of Y_b θ against the reference's inverse dynamics.
fn measure(out: &armgen::Output) -> (f64, f64, f64) {
    let params = out.params.as_ref().expect("the regressor group");
    let yb = out.unit.functions.iter().find(|f| f.name == "base_regressor").expect("base_regressor");
    let reference = out.robot.reference().expect("reference");
    let model = &out.robot.model;
    let n = model.dof();
    let nb = params.base_count();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0x0b5e);
    let mut stacked = DMatrix::<f64>::zeros(STATES * n, nb);
    let mut err = MaxError::new();
    for s in 0..STATES {
        let q: Vec<f64> = model
            .bodies
            .iter()
            .map(|b| match (b.limits.lower, b.limits.upper) {
                (Some(lo), Some(hi)) if lo < hi && hi - lo < 10.0 => rng.random_range(lo..hi),
                _ => rng.random_range(-3.0..3.0),
            })
            .collect();
        let qd: Vec<f64> = (0..n).map(|_| rng.random_range(-2.0..2.0)).collect();
        let qdd: Vec<f64> = (0..n).map(|_| rng.random_range(-5.0..5.0)).collect();
        let y = yb.run(&[&q, &qd, &qdd]).swap_remove(0);
        let tau: Vec<f64> = (0..n).map(|i| (0..nb).map(|b| y[i * nb + b] * params.base_values[b]).sum()).collect();
        let id = reference.inverse_dynamics(
            &DVector::from_column_slice(&q),
            &DVector::from_column_slice(&qd),
            &DVector::from_column_slice(&qdd),
        );
        err.add(&tau, id.as_slice());
        for i in 0..n {
            for b in 0..nb {
                stacked[(s * n + i, b)] = y[i * nb + b];
            }
        }
    }
    let sv = scaled_singular_values(&stacked);
    let ratio = sv[nb - 1] / sv[0];
    let mut raw: Vec<f64> = stacked.singular_values().iter().copied().collect();
    raw.sort_by(|a, b| b.partial_cmp(a).expect("finite singular values"));
    (raw[nb - 1] / raw[0], ratio, err.rel)
}

#[test]
fn stacked_base_regressor_is_well_conditioned_and_exact() {
    println!(
        "{:26} {:>6} {:>4} {:>8} {:>6} {:>10} {:>10} {:>10} {:>10}",
        "robot", "mode", "DOF", "NPARAMS", "NBASE", "smin/smax", "unit cols", "Yb th-ID", "regroup"
    );
    let mut failures = Vec::new();
    for (file, gravity) in robots() {
        for exact in [false, true] {
            let mut config = armgen::Config::new(root().join(&file));
            config.exact(exact).functions(&["regressor"]);
            if let Some(g) = gravity {
                config.gravity(g);
            }
            let out = config.generate().unwrap_or_else(|e| panic!("{file}: {e}"));
            let params = out.params.as_ref().expect("the regressor group");
            let (nb, n) = (params.base_count(), out.robot.model.dof());
            let (raw, ratio, err) = measure(&out);
            let mode = if exact { "exact" } else { "snap" };
            println!(
                "{file:26} {mode:>6} {n:>4} {:>8} {nb:>6} {raw:>10.2e} {ratio:>10.2e} {:>10.2e} {:>10.2e}",
                params.count(),
                err,
                params.regroup_error
            );
            for w in &params.warnings {
                println!("  warning: {w}");
            }
            // NaN fails every comparison.
            if !(raw >= 1e-8 && ratio >= 1e-8 && err <= 1e-10) {
                failures.push(format!(
                    "{file} {mode}: NBASE {nb}, smin/smax {raw:e} (SI units), {ratio:e} (unit columns), Yb theta vs ID {err:e}"
                ));
            }
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}

/// Large inputs in the base-parameter step: at the description's bounds (gravity 1e4 m/s², limits
/// of ±1e4 rad in URDF, MJCF and DH, beyond the range the states are sampled in) the base
/// parameters reproduce inverse dynamics, as they do with limits of ±1e308 (taken as no limit);
/// a gravity beyond the bound (1e200) is refused with a clear error naming the option and the
/// fix; never a panic.
#[test]
fn huge_gravity_and_limits_do_not_break_the_base_parameters() {
    let dir = tempfile::tempdir().expect("temp dir");
    let planar = std::fs::read_to_string(root().join("urdf/planar2.urdf")).expect("planar2");
    let wide =
        planar.replace("lower=\"-3.1415926535897931\" upper=\"3.1415926535897931\"", "lower=\"-1e4\" upper=\"1e4\"");
    assert_ne!(wide, planar, "planar2's limits were replaced");
    let urdf = dir.path().join("wide.urdf");
    std::fs::write(&urdf, &wide).expect("write");
    let mjcf = dir.path().join("wide.xml");
    std::fs::write(
        &mjcf,
        r#"<mujoco model="wide"><compiler angle="radian"/><worldbody><body name="a"><joint name="j1" type="hinge" axis="0 1 0" range="-1e4 1e4" limited="true"/>
<inertial pos="0.5 0 0" mass="1" diaginertia="0.1 0.1 0.1"/><body name="b" pos="1 0 0"><joint name="j2" type="slide" axis="1 0 0" range="-1e4 1e4" limited="true"/>
<inertial pos="0.2 0 0" mass="1" diaginertia="0.1 0.1 0.1"/></body></body></worldbody></mujoco>"#,
    )
    .expect("write");
    let dh = std::fs::read_to_string(root().join("urdf/sagittarius.toml")).expect("sagittarius.toml");
    let wide_dh =
        dh.replace("lower = -3.1415926535897931", "lower = -1e4").replace("upper = 3.1415926535897931", "upper = 1e4");
    assert_ne!(wide_dh, dh, "sagittarius.toml's limits were replaced");
    let dh = dir.path().join("wide.toml");
    std::fs::write(&dh, &wide_dh).expect("write");
    // Finite limits beyond the bound are taken as no limit (a warning): sampled like a continuous joint.
    let too_wide = dir.path().join("too_wide.urdf");
    std::fs::write(&too_wide, wide.replace("\"-1e4\"", "\"-1e308\"").replace("\"1e4\"", "\"1e308\"")).expect("write");
    // (file, gravity, whether it generates).
    let cases: Vec<(PathBuf, Option<[f64; 3]>, bool)> = vec![
        (root().join("urdf/planar2.urdf"), Some([1e4, 0.0, 0.0]), true),
        (root().join("urdf/planar2.urdf"), Some([0.0, 0.0, -1e4]), true),
        (root().join("urdf/planar2.urdf"), Some([1e200, 0.0, 0.0]), false),
        (root().join("urdf/planar2.urdf"), Some([1e308, 0.0, 0.0]), false),
        (urdf.clone(), None, true),
        (mjcf, None, true),
        (dh, None, true),
        (too_wide, None, true),
    ];
    for (file, gravity, generates) in cases {
        let mut config = armgen::Config::new(&file);
        config.functions(&["regressor"]);
        if let Some(g) = gravity {
            config.gravity(g);
        }
        match config.generate() {
            Ok(out) => {
                let params = out.params.as_ref().expect("the regressor group");
                println!(
                    "{} {gravity:?}: NBASE {}, regrouping error {:.1e}",
                    file.display(),
                    params.base_count(),
                    params.regroup_error
                );
                assert!(generates, "{} {gravity:?}: generated", file.display());
                assert!(params.base_count() > 0, "{}: no base parameter", file.display());
                assert!(
                    params.regroup_error <= 1e-10,
                    "{} {gravity:?}: regrouping error {:e}",
                    file.display(),
                    params.regroup_error
                );
            }
            Err(e) => {
                let text = e.to_string();
                println!("{} {gravity:?}: {text}", file.display());
                assert!(!generates, "{} {gravity:?}: {text}", file.display());
                // The gravity is an option (named as such); a limit is in the file (named with it).
                let named = match gravity {
                    Some(_) => text.contains("gravity"),
                    None => text.contains(&*file.file_name().unwrap().to_string_lossy()) && text.contains("limit"),
                };
                assert!(named && text.contains("fix:"), "{text}");
            }
        }
    }
}

/// A gravity a hair off planar2's joint axes excites the first link's m c_x and m c_z at about
/// 1e-9 of the rest: not round-off, not identifiable either. The generator says the gap is not
/// clear (naming the singular values and the parameters), keeps the rank of the exactly
/// axis-parallel gravity, and the stacked base regressor stays well conditioned. A gravity off
/// by a visible angle keeps those parameters, and one off by round-off drops them silently.
#[test]
fn an_unclear_rank_gap_is_reported_and_resolved_toward_conditioning() {
    let generate = |g: [f64; 3]| {
        let mut config = armgen::Config::new(root().join("urdf/planar2.urdf"));
        config.functions(&["regressor"]).gravity(g);
        config.generate().expect("planar2")
    };
    let parallel = generate([0.0, -9.81, 0.0]);
    let nb_parallel = parallel.params.as_ref().expect("params").base_count();
    let tilted = generate([0.0, -9.81, 1e-8]);
    let params = tilted.params.as_ref().expect("params");
    let (raw, ratio, err) = measure(&tilted);
    println!("planar2 g [0, -9.81, 1e-8]: NBASE {} ({nb_parallel} axis-parallel), smin/smax {raw:.2e}, unit columns {ratio:.2e}, Yb theta vs ID {err:.2e}", params.base_count());
    let warning =
        tilted.warnings.iter().find(|w| w.contains("the rank gap is not clear")).expect("the unclear gap is reported");
    println!("  warning: {warning}");
    assert!(warning.contains("joint1.mcz") && warning.contains("e-9"), "{warning}");
    assert_eq!(params.base_count(), nb_parallel);
    assert!(raw >= 1e-8 && ratio >= 1e-8, "smin/smax {raw:e}, {ratio:e}");
    // What the regrouping neglects: the torque of a 1e-8 m/s^2 gravity component (relative to
    // each state's torque, some of which are small).
    assert!(err > 1e-12 && err <= 1e-6, "Yb theta vs ID {err:e}");

    for (g, more) in [([0.0, -9.81, 1e-2], true), ([0.0, -9.81, 1e-14], false)] {
        let out = generate(g);
        let nb = out.params.as_ref().expect("params").base_count();
        assert_eq!(nb > nb_parallel, more, "{g:?}: NBASE {nb}");
        assert!(!out.warnings.iter().any(|w| w.contains("rank gap")), "{g:?}: {:?}", out.warnings);
        let (raw, ratio, err) = measure(&out);
        println!(
            "planar2 g {g:?}: NBASE {nb}, smin/smax {raw:.2e}, unit columns {ratio:.2e}, Yb theta vs ID {err:.2e}"
        );
        assert!(raw >= 1e-8 && ratio >= 1e-8 && err <= 1e-10, "{g:?}: {raw:e} {ratio:e} {err:e}");
    }
}
