//! The Christoffel-consistent Coriolis matrix in closed form ([`coriolis_matrix_with`]).

use super::body_params::Params;
use super::momentum::forward_momenta;
use super::spatial::{
    add, along_axis, axis_cross, axis_rates, cross, dot6, origin, scale, wrench_to_parent, Force, JointTrig,
    SymInertia, V3,
};
use crate::ir::Scalar;
use crate::model::{Body, Model, Motion};

/// How [`coriolis_matrix_with`] forms the time derivative of each column force `F_b = I^C_b S_b`
/// (both give the same matrix; which costs fewer operations depends on the tree).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum InertiaRate {
    /// From `D^C_b`, the time derivative of the composite inertia in the world (every body's
    /// own motion adds to it): cheaper on long chains, where each body's term is shared by all
    /// of its ancestors.
    World,
    /// From `E_b`, the time derivative of the composite inertia in body b's own moving
    /// coordinates (only the joints inside the subtree add to it, and a leaf's is zero), plus
    /// `v_b ×* F_b`: cheaper on short branches.
    Body,
}

/// The Christoffel-consistent Coriolis matrix `C = ½ (Ṁ + N − Nᵀ)` in closed form, with
/// O(n·depth) force transforms and no differentiation of the traced code.
///
/// In world coordinates, with `F_b = I^C_b S_b` CRBA's column force, `K_b = I^C_b Ṡ_b`, `h^C_b`
/// the subtree momentum and `G_b = Ḟ_b = İ^C_b S_b + K_b` its time derivative:
/// `Ṁ_ab = Ṡ_a · F_b + S_a · G_b` and, from [`momentum_jacobian`](super::momentum_jacobian),
/// `N_ab = Ṡ_b · F_a` (b ⪯ a), `N_ab = S_a · H_b` with `H_b = S_b ×* h^C_b + K_b` (a ≺ b). So for
/// a a strict ancestor of b:
/// * `C_ab = S_a · P_b` with `P_b = ½ (G_b + H_b)`;
/// * `C_ba = Ṡ_a · F_b + S_a · Q_b` with `Q_b = ½ (G_b − H_b)`;
/// * and `C_bb = ½ Ṁ_bb`.
///
/// İ^C_b is accumulated from the leaves like a composite inertia: the rate of an inertia moving
/// with spatial velocity (ω, v), `v ×* I − I v×`, has the shape of an inertia of zero mass (first
/// moment `ω × h + m v`, rotational part `[ω]× Ī − Ī [ω]× − ([v]×[h]× + [h]×[v]×)`); `form`
/// says in which coordinates ([`InertiaRate`]). Each pair then costs three force transforms
/// (F_b's are CRBA's own, shared with the mass matrix) and one dot product. Everything is traced
/// in one pass from the leaves, each column as soon as its subtree is complete, so that the
/// values a pair needs are computed close together (shorter live ranges in the emitted code).
pub fn coriolis_matrix_with<S: Scalar>(
    model: &Model,
    params: &Params<S>,
    jt: &[JointTrig<S>],
    qd: &[S],
    form: InertiaRate,
) -> Vec<Vec<S>> {
    let n = model.dof();
    let z = jt[0].q.zero();
    let half = z.lit(0.5);
    let (w, v, mut lin, mut ang) = forward_momenta(model, params, jt, qd);
    // v ×* I − I v× for a spatial velocity (ω, v) and an inertia I.
    let rate = |w: &V3<S>, v: &V3<S>, p: &SymInertia<S>| -> SymInertia<S> {
        let full = p.full();
        let hd = add(&cross(w, &p.h), &scale(p.m, v));
        let wx = [[z, -w[2], w[1]], [w[2], z, -w[0]], [-w[1], w[0], z]];
        // ([ω]× Ī)_ac; [ω]× Ī − Ī [ω]× is its symmetric part, doubled.
        let wi = |a: usize, c: usize| {
            let mut acc = z;
            for k in 0..3 {
                if a != k {
                    acc += wx[a][k] * full[k][c];
                }
            }
            acc
        };
        let vh = v[0] * p.h[0] + v[1] * p.h[1] + v[2] * p.h[2];
        let two_vh = vh + vh;
        let ent = |a: usize, c: usize| {
            let mut e = wi(a, c) + wi(c, a) - (p.h[a] * v[c] + v[a] * p.h[c]);
            if a == c {
                e += two_vh;
            }
            e
        };
        SymInertia { m: z, h: hd, i: [ent(0, 0), ent(1, 1), ent(2, 2), ent(0, 1), ent(0, 2), ent(1, 2)] }
    };
    let sdot = axis_rates(model, &w, &v);
    // Force and moment of a (composite) inertia for unit motion of joint `b`: I S.
    let times_axis = |b: &Body, c: &SymInertia<S>| -> Force<S> {
        match b.motion {
            Motion::Revolute => (c.full().map(|row| row[2]), [-c.h[1], c.h[0], z]),
            Motion::Prismatic => ([c.h[1], -c.h[0], z], [z, z, c.m]),
        }
    };
    let zero_inertia = SymInertia { m: z, h: [z, z, z], i: [z; 6] };
    // One pass from the leaves: when body b is reached, its subtree's composite inertia I^C_b,
    // rate and momentum are complete; its column is formed at once (so that each pair's terms
    // are computed together) and then the three are moved into the parent.
    let mut ic: Vec<SymInertia<S>> = params.0.iter().map(SymInertia::of_params).collect();
    // World: D^C_b = Σ_{k ⪰ b} rate(v_k, I_k). Body: E_b = Σ over the joints c inside the
    // subtree of rate(S_c q̇_c, I^C_c), each moved into b's coordinates.
    // (World: each body's own term is formed when first needed, and first in its sum.)
    let mut dc: Vec<Option<SymInertia<S>>> = vec![None; n];
    let start = |k: usize| match form {
        InertiaRate::World => rate(&w[k], &v[k], &SymInertia::of_params(&params.0[k])),
        InertiaRate::Body => zero_inertia,
    };
    let mut cm = vec![vec![z; n]; n];
    for b in (0..n).rev() {
        let body = &model.bodies[b];
        let c = ic[b];
        let dcb = *dc[b].get_or_insert_with(|| start(b));
        let fb = times_axis(body, &c);
        let ds = times_axis(body, &dcb);
        match body.parent {
            None => {
                // ½ Ṁ_bb = ½ S_b · E_b S_b = ½ S_b · D^C_b S_b + Ṡ_b · F_b.
                cm[b][b] = match form {
                    InertiaRate::Body => half * along_axis(body, &ds),
                    InertiaRate::World => half * along_axis(body, &ds) + dot6(&sdot[b], &fb),
                };
            }
            Some(parent) => {
                // S_b ×* h^C_b and K_b = I^C_b Ṡ_b
                let (sn, sf) = axis_cross(body, &ang[b], &lin[b]);
                let (kn, kf) = (c.times_ang(&sdot[b]), c.times_lin(&sdot[b]));
                let (mut pf, mut qf) = match form {
                    InertiaRate::World => {
                        // G ± H = D^C S + K ± (S ×* h^C + K)
                        let p = |d: &V3<S>, s: &V3<S>, k: &V3<S>| [0, 1, 2].map(|i| half * (d[i] + s[i]) + k[i]);
                        let m = |d: &V3<S>, s: &V3<S>| [0, 1, 2].map(|i| half * (d[i] - s[i]));
                        ((p(&ds.0, &sn, &kn), p(&ds.1, &sf, &kf)), (m(&ds.0, &sn), m(&ds.1, &sf)))
                    }
                    InertiaRate::Body => {
                        // G = E S + v ×* F, with v ×* (n, f) = (ω × n + v × f, ω × f).
                        let (wb, vb) = (&w[b], &v[b]);
                        let gn = add(&ds.0, &add(&cross(wb, &fb.0), &cross(vb, &fb.1)));
                        let gf = add(&ds.1, &cross(wb, &fb.1));
                        let (hn, hf) = (add(&sn, &kn), add(&sf, &kf));
                        let p = |a: &V3<S>, c: &V3<S>| [0, 1, 2].map(|k| half * (a[k] + c[k]));
                        let m = |a: &V3<S>, c: &V3<S>| [0, 1, 2].map(|k| half * (a[k] - c[k]));
                        ((p(&gn, &hn), p(&gf, &hf)), (m(&gn, &hn), m(&gf, &hf)))
                    }
                };
                cm[b][b] = match form {
                    InertiaRate::Body => half * along_axis(body, &ds),
                    InertiaRate::World => along_axis(body, &pf),
                };
                // F_b, P_b and Q_b carried up together.
                let mut fa = fb;
                let mut k = b;
                while let Some(a) = model.bodies[k].parent {
                    let kb = &model.bodies[k];
                    fa = wrench_to_parent(kb, &jt[k], &fa.0, &fa.1);
                    pf = wrench_to_parent(kb, &jt[k], &pf.0, &pf.1);
                    qf = wrench_to_parent(kb, &jt[k], &qf.0, &qf.1);
                    let ab = &model.bodies[a];
                    cm[a][b] = along_axis(ab, &pf);
                    cm[b][a] = dot6(&sdot[a], &fa) + along_axis(ab, &qf);
                    k = a;
                }
                // Into the parent: the composite inertia, its rate and the momentum.
                let (jtb, r) = (&jt[b], origin(body, &jt[b]));
                let mut e = dcb;
                if form == InertiaRate::Body {
                    let (jw, jv) = match body.motion {
                        Motion::Revolute => ([z, z, qd[b]], [z, z, z]),
                        Motion::Prismatic => ([z, z, z], [z, z, qd[b]]),
                    };
                    e.add(&rate(&jw, &jv, &c));
                }
                let moved = e.in_parent(body, jtb, &r);
                dc[parent].get_or_insert_with(|| start(parent)).add(&moved);
                let moved = c.in_parent(body, jtb, &r);
                ic[parent].add(&moved);
                let (ap, lp) = wrench_to_parent(body, jtb, &ang[b], &lin[b]);
                lin[parent] = add(&lin[parent], &lp);
                ang[parent] = add(&ang[parent], &ap);
            }
        }
    }
    cm
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::derive::joint_trig;
    use rand::{Rng, SeedableRng};

    /// Both closed forms of [`coriolis_matrix_with`] against the Coriolis matrix of the
    /// independent numeric reference, on a serial arm, a tree of short legs and a tree with
    /// prismatic joints (only one form is compiled into each robot's code, so both are checked
    /// here).
    #[test]
    fn both_closed_forms_match_the_reference() {
        for file in ["sagittarius.toml", "quadruped_a1.urdf", "features.urdf", "ur5.urdf"] {
            let path = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../urdf")).join(file);
            let desc = crate::front::load(&path).unwrap();
            let model = Model::from_description(&desc).unwrap();
            let reference = armgen_runtime::reference::Model::new(&desc.to_reference()).unwrap();
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
            let n = model.dof();
            for _ in 0..10 {
                let v = |rng: &mut rand_chacha::ChaCha8Rng| -> Vec<f64> {
                    (0..n).map(|_| rng.random_range(-2.0..2.0)).collect()
                };
                let (q, qd) = (v(&mut rng), v(&mut rng));
                let jt = joint_trig(&model, &q);
                let params = Params::folded(&model, &0.0);
                let want = reference
                    .coriolis_matrix(&nalgebra::DVector::from_vec(q), &nalgebra::DVector::from_vec(qd.clone()));
                for form in [InertiaRate::World, InertiaRate::Body] {
                    let got = coriolis_matrix_with(&model, &params, &jt, &qd, form);
                    let mut err = 0.0f64;
                    for i in 0..n {
                        for j in 0..n {
                            let e = (got[i][j] - want[(i, j)]).abs();
                            err = if e.is_nan() { f64::INFINITY } else { err.max(e) };
                        }
                    }
                    assert!(err <= 1e-10 * want.amax().max(1.0), "{file} {form:?}: {err:e}");
                }
            }
        }
    }
}
