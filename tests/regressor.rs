//! The dynamic regressor, the base parameters and the run-time-parameter variants, on every
//! bundled robot and on random trees with drive trains:
//! * Y π = ID and Y_b θ = ID on random states (the generated functions, interpreted as printed);
//! * the base regressor has full column rank, and its rank is the numerical rank of the stacked
//!   full regressor (SVD, independent of the Gram–Schmidt that chose the columns);
//! * a change of the standard parameters the base map says is unidentifiable leaves the
//!   *reference's* inverse dynamics unchanged (physical perturbation, independent model);
//! * the run-time variant with `base_params` equals the folded code, and with the base parameters
//!   of a perturbed robot (mapped by the nominal `base_map`) equals the code generated from that
//!   robot.

use armgen::desc::{Description, Drive, JointKind};
use armgen::ir::schedule::Function;
use armgen_cli::random::{random_robot, RandomRobot};
use armgen_runtime::compare::MaxError;
use armgen_tests::{bundled, description};
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn robots() -> Vec<Description> {
    let mut all: Vec<Description> = bundled().iter().map(description).collect();
    let options = [
        RandomRobot { dof: 3, ..Default::default() },
        RandomRobot { dof: 6, generic_axes: false, ..Default::default() },
        RandomRobot { dof: 7, branching: 0.4, prismatic: 0.3, fixed: 0.3, generic_axes: true },
        RandomRobot { dof: 5, prismatic: 0.5, fixed: 0.5, generic_axes: false, ..Default::default() },
        RandomRobot { dof: 9, branching: 0.5, ..Default::default() },
    ];
    for (k, o) in options.iter().enumerate() {
        let mut d = random_robot(100 + k as u64, *o);
        let mut rng = ChaCha8Rng::seed_from_u64(k as u64);
        for j in d.joints.iter_mut().filter(|j| j.kind != JointKind::Fixed) {
            j.drive = random_drive(&mut rng);
        }
        all.push(d);
    }
    all
}

fn random_drive(rng: &mut ChaCha8Rng) -> Drive {
    Drive {
        armature: rng.random_range(0.0..0.05),
        viscous: rng.random_range(0.0..0.5),
        coulomb: rng.random_range(0.0..1.0),
        offset: rng.random_range(-0.2..0.2),
        velocity_scale: rng.random_range(0.005..0.1),
    }
}

fn find<'a>(out: &'a armgen::Output, name: &str) -> &'a Function {
    out.unit.functions.iter().find(|f| f.name == name).unwrap_or_else(|| panic!("no function {name}"))
}

fn state(rng: &mut ChaCha8Rng, n: usize) -> [Vec<f64>; 3] {
    let v = |rng: &mut ChaCha8Rng, a: f64| (0..n).map(|_| rng.random_range(-a..a)).collect::<Vec<f64>>();
    [v(rng, 3.0), v(rng, 2.0), v(rng, 5.0)]
}

fn mat_vec(y: &[f64], rows: usize, x: &[f64]) -> Vec<f64> {
    let cols = x.len();
    (0..rows).map(|i| (0..cols).map(|j| y[i * cols + j] * x[j]).sum()).collect()
}

#[test]
fn regressor_times_parameters_is_inverse_dynamics() {
    for desc in robots() {
        let out =
            armgen::Config::from_description(desc.clone()).functions(&["dynamics", "regressor"]).generate().unwrap();
        let n = out.robot.model.dof();
        let p = out.params.as_ref().expect("the regressor group");
        let (fy, fyb, fid) = (find(&out, "regressor"), find(&out, "base_regressor"), find(&out, "inverse_dynamics"));
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let (mut full, mut base) = (MaxError::new(), MaxError::new());
        for _ in 0..20 {
            let [q, qd, qdd] = state(&mut rng, n);
            let tau = &fid.run(&[&q, &qd, &qdd])[0];
            let y = &fy.run(&[&q, &qd, &qdd])[0];
            let yb = &fyb.run(&[&q, &qd, &qdd])[0];
            full.add(&mat_vec(y, n, &p.standard), tau);
            base.add(&mat_vec(yb, n, &p.base_values), tau);
        }
        println!(
            "{:14} dof {n:2}  NPARAMS {:3}  NBASE {:3}  Y pi vs ID {:.1e}  Yb theta vs ID {:.1e}",
            desc.name,
            p.count(),
            p.base_count(),
            full.rel,
            base.rel
        );
        assert!(full.within(1e-12), "{}: Y pi differs from ID by {:.3e}", desc.name, full.rel);
        assert!(base.within(1e-12), "{}: Yb theta differs from ID by {:.3e}", desc.name, base.rel);
    }
}

/// Numerical rank by SVD: singular values above 1e-9 of the largest, on columns scaled to unit
/// norm (so that parameters of different units weigh alike); columns at rounding level (1e-13 of
/// the largest column) are zero columns, not scaled up.
fn rank(w: &DMatrix<f64>) -> usize {
    let mut w = w.clone();
    let largest = armgen_runtime::compare::max_abs_of(w.column_iter().map(|c| c.norm()));
    for mut c in w.column_iter_mut() {
        let norm = c.norm();
        if norm > 1e-13 * largest {
            c /= norm;
        } else {
            c.fill(0.0);
        }
    }
    let sv = w.singular_values();
    let top = sv.max();
    sv.iter().filter(|&&s| s > 1e-9 * top).count()
}

#[test]
fn base_regressor_has_the_rank_of_the_regressor() {
    for desc in robots() {
        let out =
            armgen::Config::from_description(desc.clone()).functions(&["dynamics", "regressor"]).generate().unwrap();
        let n = out.robot.model.dof();
        let p = out.params.as_ref().expect("the regressor group");
        let (np, nb) = (p.count(), p.base_count());
        let (fy, fyb) = (find(&out, "regressor"), find(&out, "base_regressor"));
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let states = (3 * np).div_ceil(n) + 10;
        let mut w = DMatrix::zeros(states * n, np);
        let mut wb = DMatrix::zeros(states * n, nb);
        for s in 0..states {
            let [q, qd, qdd] = state(&mut rng, n);
            let y = &fy.run(&[&q, &qd, &qdd])[0];
            let yb = &fyb.run(&[&q, &qd, &qdd])[0];
            for i in 0..n {
                for j in 0..np {
                    w[(s * n + i, j)] = y[i * np + j];
                }
                for j in 0..nb {
                    wb[(s * n + i, j)] = yb[i * nb + j];
                }
            }
        }
        let (rw, rb) = (rank(&w), rank(&wb));
        assert_eq!(rb, nb, "{}: the base regressor is rank deficient ({rb} of {nb})", desc.name);
        assert_eq!(rw, nb, "{}: NBASE {nb} but the stacked regressor has rank {rw}", desc.name);
    }
}

/// The inertial of `link` moved by a change that the base map calls unidentifiable must not change
/// the reference's inverse dynamics; a change of an identifiable parameter must.
#[test]
fn unidentifiable_changes_leave_the_reference_dynamics_unchanged() {
    let mut checked = 0;
    for desc in robots() {
        let out =
            armgen::Config::from_description(desc.clone()).functions(&["dynamics", "regressor"]).generate().unwrap();
        let model = &out.robot.model;
        let p = out.params.as_ref().expect("the regressor group");
        let reference = armgen_runtime::reference::Model::new(&desc.to_reference()).unwrap();
        let n = model.dof();
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        // Every link of the description, perturbed in mass, centre of mass and inertia (physically
        // valid); keep the perturbations whose standard-parameter change K maps to zero.
        for l in 0..desc.links.len() {
            let mut changed = desc.clone();
            let link = &mut changed.links[l];
            if link.mass == 0.0 {
                continue;
            }
            link.mass *= 1.3;
            link.com += Vector3::new(0.01, -0.02, 0.015);
            link.inertia = link.inertia * 1.2 + Matrix3::from_diagonal(&Vector3::new(1e-3, 2e-3, 1.5e-3));
            let Ok(changed_model) = armgen::model::Model::from_description(&changed) else { continue };
            let dpi: Vec<f64> =
                armgen::params::standard_vector(&changed_model).iter().zip(&p.standard).map(|(a, b)| a - b).collect();
            let dtheta = p.base_of(&dpi);
            let scale = armgen_runtime::compare::max_abs_of(dpi.iter());
            let unidentifiable = dtheta.iter().all(|x| x.abs() <= 1e-12 * scale);
            let changed_ref = armgen_runtime::reference::Model::new(&changed.to_reference()).unwrap();
            let mut diff = 0.0f64;
            let mut size = 0.0f64;
            for _ in 0..10 {
                let [q, qd, qdd] = state(&mut rng, n);
                let (q, qd, qdd) = (DVector::from_vec(q), DVector::from_vec(qd), DVector::from_vec(qdd));
                let a = reference.inverse_dynamics(&q, &qd, &qdd);
                let b = changed_ref.inverse_dynamics(&q, &qd, &qdd);
                diff = armgen_runtime::compare::nan_max(diff, (&a - &b).amax());
                size = armgen_runtime::compare::nan_max(size, a.amax());
            }
            if unidentifiable {
                assert!(
                    diff <= 1e-10 * size.max(1.0),
                    "{} link {}: K says unidentifiable, but ID changed by {diff:.3e}",
                    desc.name,
                    desc.links[l].name
                );
                checked += 1;
            } else {
                assert!(
                    diff > 1e-9 * size.max(1.0),
                    "{} link {}: K says identifiable, but ID did not change",
                    desc.name,
                    desc.links[l].name
                );
            }
        }
    }
    println!("{checked} unidentifiable link changes checked");
}

fn run_all(out: &armgen::Output, theta: Option<&[f64]>, state: &[Vec<f64>; 3], tau: &[f64]) -> Vec<Vec<f64>> {
    let names = [
        "mass_matrix",
        "coriolis_matrix",
        "gravity",
        "mass_coriolis_gravity",
        "inverse_dynamics",
        "forward_dynamics",
        "friction",
    ];
    let mut all = Vec::new();
    for name in names {
        let f = find(out, name);
        let mut inputs: Vec<&[f64]> = Vec::new();
        for p in &f.inputs {
            inputs.push(match p.name.as_str() {
                "theta" => theta.expect("theta"),
                "q" => &state[0],
                "qd" => &state[1],
                "qdd" => &state[2],
                "tau" => tau,
                other => panic!("input {other}"),
            });
        }
        all.extend(f.run(&inputs));
    }
    all
}

/// The outputs of [`run_all`] that the parameters determine: all of them, or, where gravity and the
/// friction offset are not separable ([`armgen::params::Parameters::gravity_separable`]), all but
/// G and τ_f alone (their sum is in ID and FD, which stay compared).
fn comparable(mut outs: Vec<Vec<f64>>, separable: bool) -> Vec<Vec<f64>> {
    if separable {
        return outs;
    }
    // Indices: 0 M, 1 C, 2 G, 3-5 fused M, C, G, 6 ID, 7 FD, 8 friction.
    outs.remove(8);
    outs.remove(5);
    outs.remove(2);
    outs
}

fn perturbed(desc: &Description, seed: u64) -> Description {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut d = desc.clone();
    for l in d.links.iter_mut().filter(|l| l.mass > 0.0) {
        let s = rng.random_range(0.7..1.3);
        l.mass *= s;
        l.com +=
            Vector3::new(rng.random_range(-0.01..0.01), rng.random_range(-0.01..0.01), rng.random_range(-0.01..0.01));
        l.inertia *= rng.random_range(0.7..1.3);
    }
    for j in d.joints.iter_mut().filter(|j| j.kind != JointKind::Fixed) {
        let vc = j.drive.velocity_scale;
        j.drive = Drive { velocity_scale: vc, ..random_drive(&mut rng) };
    }
    d
}

#[test]
fn runtime_parameters_reproduce_folded_code() {
    for desc in robots() {
        let folded = armgen::Config::from_description(desc.clone())
            .functions(&["dynamics", "fused", "regressor"])
            .generate()
            .unwrap();
        let runtime = armgen::Config::from_description(desc.clone())
            .functions(&["dynamics", "fused"])
            .runtime_params(true)
            .generate()
            .unwrap();
        let other_desc = perturbed(&desc, 5);
        let other = armgen::Config::from_description(other_desc.clone())
            .functions(&["dynamics", "fused", "regressor"])
            .generate()
            .unwrap();
        let n = folded.robot.model.dof();
        let p = folded.params.as_ref().expect("the regressor group");
        let other_theta = p.base_of(&other.params.as_ref().expect("the regressor group").standard);
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let (mut same, mut moved) = (MaxError::new(), MaxError::new());
        for _ in 0..10 {
            let s = state(&mut rng, n);
            let tau: Vec<f64> = (0..n).map(|_| rng.random_range(-10.0..10.0)).collect();
            let sep = p.gravity_separable();
            let rt = comparable(run_all(&runtime, Some(&p.base_values), &s, &tau), sep);
            for (a, b) in rt.iter().zip(comparable(run_all(&folded, None, &s, &tau), sep)) {
                same.add(a, &b);
            }
            let rt = comparable(run_all(&runtime, Some(&other_theta), &s, &tau), sep);
            for (a, b) in rt.iter().zip(comparable(run_all(&other, None, &s, &tau), sep)) {
                moved.add(a, &b);
            }
        }
        println!("{:14} run-time vs folded {:.1e}, perturbed robot {:.1e}", desc.name, same.rel, moved.rel);
        assert!(same.within(1e-11), "{}: run-time variant differs from the folded code by {:.3e}", desc.name, same.rel);
        assert!(
            moved.within(1e-9),
            "{}: run-time variant differs from the perturbed robot's code by {:.3e}",
            desc.name,
            moved.rel
        );
    }
}
