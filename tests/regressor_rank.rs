//! The numeric reference's regressor on every bundled robot (with a random drive train on every
//! joint): `Y π = ID`, the numerical rank of Y stacked over many random states (the number of
//! identifiable parameter combinations, NBASE, to compare with the symbolic base parameters),
//! and that moving π along the null space of the stacked Y (a change no measurement can see)
//! leaves inverse dynamics unchanged on fresh states, through `Model::with_parameters`.
//!
//! Run with `-- --nocapture` for the table of ranks.

use armgen_runtime::compare::rel_err;
use armgen_runtime::reference::{Drive, Model};
use armgen_tests::{bundled, description};
use nalgebra::{DMatrix, DVector};
use rand::{Rng, SeedableRng};

fn state(rng: &mut impl Rng, n: usize) -> (DVector<f64>, DVector<f64>, DVector<f64>) {
    let mut v = |s: f64| DVector::from_fn(n, |_, _| rng.random_range(-s..s));
    (v(3.0), v(2.0), v(5.0))
}

/// Singular values in decreasing order, with their index in nalgebra's order.
fn sorted_singular_values(m: &DMatrix<f64>) -> Vec<(f64, usize)> {
    let mut sv: Vec<(f64, usize)> = m.singular_values().iter().copied().zip(0..).collect();
    sv.sort_by(|a, b| b.0.partial_cmp(&a.0).expect("finite singular values"));
    sv
}

/// The numerical rank (singular values above 1e-9 of the largest) and the ratio of the last one
/// kept to the first one dropped.
fn rank_and_gap(sv: &[(f64, usize)]) -> (usize, f64) {
    let tol = 1e-9 * sv[0].0;
    let rank = sv.iter().filter(|(s, _)| *s > tol).count();
    let gap = if rank < sv.len() { sv[rank - 1].0 / sv[rank].0.max(1e-300) } else { f64::INFINITY };
    (rank, gap)
}

#[test]
fn stacked_regressor_rank_and_null_space_of_the_bundled_robots() {
    println!("{:18} {:>4} {:>8} {:>6} {:>10} {:>9} {:>10}", "robot", "DOF", "NPARAMS", "rank", "gap", "links", "gap");
    for e in bundled() {
        let mut model = Model::new(&description(&e).to_reference()).expect("reference");
        let n = model.dof();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(21);
        let drives: Vec<Drive> = (0..n)
            .map(|_| Drive {
                armature: rng.random_range(0.001..0.05),
                viscous: rng.random_range(0.01..0.5),
                coulomb: rng.random_range(0.01..1.0),
                offset: rng.random_range(-0.2..0.2),
                velocity_scale: 0.05,
            })
            .collect();
        model.set_drives(&drives);
        let pi = model.standard_parameters();
        let np = pi.len();
        assert_eq!(np, 14 * n);
        // Stack Y over many states; check Y π = ID on each.
        let states = 12 * np / n + 20;
        let mut y = DMatrix::zeros(states * n, np);
        for s in 0..states {
            let (q, qd, qdd) = state(&mut rng, n);
            let ys = model.regressor(&q, &qd, &qdd);
            let tau = model.inverse_dynamics(&q, &qd, &qdd);
            let e_rel = rel_err((&ys * &pi).as_slice(), tau.as_slice(), 1e-9);
            assert!(e_rel <= 1e-11, "{}: Y pi vs ID {e_rel:e}", e.name);
            y.view_mut((s * n, 0), (n, np)).copy_from(&ys);
        }
        // Columns scaled to unit norm (parameters have different units); rank at a relative
        // threshold, with the gap to the next singular value as evidence that it is clear-cut.
        // (a column at rounding level, e.g. a parameter a joint cannot feel, counts as zero)
        let raw: Vec<f64> = (0..np).map(|c| y.column(c).norm()).collect();
        let largest = armgen_runtime::compare::nan_max(0.0, armgen_runtime::compare::max_of(raw.iter()));
        let norms: Vec<f64> = raw.iter().map(|&r| if r > 1e-10 * largest { r } else { 0.0 }).collect();
        let mut ys = y.clone();
        for (c, &nc) in norms.iter().enumerate() {
            if nc > 0.0 {
                ys.column_mut(c).scale_mut(1.0 / nc);
            } else {
                ys.column_mut(c).fill(0.0);
            }
        }
        let svd = ys.clone().svd(false, true);
        let mut sv: Vec<(f64, usize)> = svd.singular_values.iter().copied().zip(0..).collect();
        sv.sort_by(|a, b| b.0.partial_cmp(&a.0).expect("finite singular values"));
        let (rank, gap) = rank_and_gap(&sv);
        // The links alone (the first 10 · dof columns): the inertial base parameters.
        let inertial = rank_and_gap(&sorted_singular_values(&ys.columns(0, 10 * n).into_owned()));
        println!("{:18} {n:>4} {np:>8} {rank:>6} {gap:>10.1e} {:>9} {:>10.1e}", e.name, inertial.0, inertial.1);
        assert!(gap > 1e4 && inertial.1 > 1e4, "{}: no clear rank gap ({gap:e}, {:e})", e.name, inertial.1);
        // A direction of the null space (in the scaled coordinates, mapped back), added to π:
        // no state can tell the two models apart.
        let v_t = svd.v_t.expect("V");
        for &(_, k) in sv.iter().skip(rank).take(3) {
            let dir = DVector::from_fn(np, |c, _| if norms[c] > 0.0 { v_t[(k, c)] / norms[c] } else { v_t[(k, c)] });
            let step = 0.1 * pi.amax().max(1e-3) / dir.amax();
            let other = model.with_parameters(&(&pi + &dir * step));
            for _ in 0..10 {
                let (q, qd, qdd) = state(&mut rng, n);
                let a = model.inverse_dynamics(&q, &qd, &qdd);
                let b = other.inverse_dynamics(&q, &qd, &qdd);
                let e_rel = rel_err(b.as_slice(), a.as_slice(), 1e-9);
                assert!(e_rel <= 1e-8, "{}: a null-space change of pi changed ID by {e_rel:e}", e.name);
            }
        }
        // And a change outside it does change ID (the check above can fail).
        let &(_, k) = &sv[0];
        let dir = DVector::from_fn(np, |c, _| if norms[c] > 0.0 { v_t[(k, c)] / norms[c] } else { 0.0 });
        let other = model.with_parameters(&(&pi + &dir * (0.1 * pi.amax() / dir.amax())));
        let (q, qd, qdd) = state(&mut rng, n);
        let moved = rel_err(
            other.inverse_dynamics(&q, &qd, &qdd).as_slice(),
            model.inverse_dynamics(&q, &qd, &qdd).as_slice(),
            1e-9,
        );
        assert!(moved > 1e-6, "{}: an identifiable change of pi left ID unchanged ({moved:e})", e.name);
    }
}
