//! Physical identities of the traced, scheduled dynamics on random robots (no reference needed).

use armgen::derive::functions::dynamics_functions;
use armgen::ir::schedule::Function;
use armgen::model::Model;
use armgen_cli::random::{random_robot, RandomRobot};
use rand::{Rng, SeedableRng};

fn get<'a>(fs: &'a [Function], name: &str) -> &'a Function {
    fs.iter().find(|f| f.name == name).unwrap()
}

fn check(opt: RandomRobot, seed: u64) {
    let desc = random_robot(seed, opt);
    let model = Model::from_description(&desc).unwrap();
    let n = model.dof();
    let fs = dynamics_functions(&model);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed + 100);
    for _ in 0..20 {
        let v = |rng: &mut rand_chacha::ChaCha8Rng| (0..n).map(|_| rng.random_range(-2.0..2.0)).collect::<Vec<f64>>();
        let (q, qd, qdd) = (v(&mut rng), v(&mut rng), v(&mut rng));
        let m = &get(&fs, "mass_matrix").run(&[&q])[0];
        let c = &get(&fs, "coriolis_matrix").run(&[&q, &qd])[0];
        let g = &get(&fs, "gravity").run(&[&q])[0];
        let tau = &get(&fs, "inverse_dynamics").run(&[&q, &qd, &qdd])[0];
        let back = &get(&fs, "forward_dynamics").run(&[&q, &qd, tau])[0];
        let scale = armgen_runtime::compare::nan_max(1.0, armgen_runtime::compare::max_abs_of(tau.iter()));
        for i in 0..n {
            let mut s = g[i];
            for j in 0..n {
                s += m[i * n + j] * qdd[j] + c[i * n + j] * qd[j];
                assert!((m[i * n + j] - m[j * n + i]).abs() < 1e-12);
            }
            assert!((s - tau[i]).abs() < 1e-9 * scale, "ID != M qdd + C qd + G at {i}: {s} vs {}", tau[i]);
            assert!((back[i] - qdd[i]).abs() < 1e-8 * (1.0 + qdd[i].abs()), "FD(ID) != qdd at {i}");
        }
        // Ṁ − 2C skew, Ṁ by central differences along q̇.
        let h = 1e-6;
        let qp: Vec<f64> = q.iter().zip(&qd).map(|(a, b)| a + h * b).collect();
        let qm: Vec<f64> = q.iter().zip(&qd).map(|(a, b)| a - h * b).collect();
        let mp = &get(&fs, "mass_matrix").run(&[&qp])[0];
        let mm = &get(&fs, "mass_matrix").run(&[&qm])[0];
        let mscale = armgen_runtime::compare::max_abs(m);
        for i in 0..n {
            for j in 0..n {
                let s = |i: usize, j: usize| (mp[i * n + j] - mm[i * n + j]) / (2.0 * h) - 2.0 * c[i * n + j];
                assert!((s(i, j) + s(j, i)).abs() < 1e-6 * mscale.max(1.0), "Mdot - 2C not skew at {i},{j}");
            }
        }
    }
}

#[test]
fn serial_chain_identities() {
    check(RandomRobot { dof: 7, ..RandomRobot::default() }, 1);
}

#[test]
fn branching_tree_with_prismatic_and_fixed_joints() {
    check(RandomRobot { dof: 12, branching: 0.4, prismatic: 0.25, fixed: 0.2, generic_axes: true }, 2);
}

#[test]
fn print_op_counts() {
    for (dof, generic) in [(6, true), (6, false), (29, true)] {
        let desc = random_robot(
            3,
            RandomRobot {
                dof,
                generic_axes: generic,
                branching: if dof > 10 { 0.3 } else { 0.0 },
                ..RandomRobot::default()
            },
        );
        let model = Model::from_description(&desc).unwrap();
        let t = std::time::Instant::now();
        let fs = dynamics_functions(&model);
        let el = t.elapsed();
        for f in &fs {
            let c = f.op_count();
            println!(
                "dof {dof} generic {generic}: {:18} add {:6} mul {:6} div {:3} neg {:5} trig {:3} total {:6}",
                f.name,
                c.add,
                c.mul,
                c.div,
                c.neg,
                c.trig,
                c.total()
            );
        }
        println!("gen time {:?}", el);
    }
}
