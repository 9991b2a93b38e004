//! The parameters the dynamics algorithms multiply by ([`Params`]).

use super::spatial::{add, cmul, lit3, scale, V3};
use crate::ir::Scalar;
use crate::model::Model;

/// The parameters the dynamics algorithms multiply by, per body in body coordinates: the rigid
/// body's mass, first moment and inertia about the body origin, and the joint's drive train.
/// Constants for the folded code ([`Params::folded`]), or expressions of input parameters
/// ([`Params::from_standard`]) for the regressor and the run-time-parameter variants.
#[derive(Clone, Copy)]
pub struct BodyParams<S> {
    /// Mass.
    pub m: S,
    /// First mass moment m·c.
    pub h: V3<S>,
    /// Rotational inertia about the body-frame origin (symmetric).
    pub i: [[S; 3]; 3],
    /// Drive train `[I_a, f_v, f_c, f_o]`.
    pub drive: [S; 4],
}

/// [`BodyParams`] of every body, in joint order.
#[derive(Clone)]
pub struct Params<S>(pub Vec<BodyParams<S>>);

impl<S: Scalar> Params<S> {
    /// The model's own parameters (after its regrouping) as constants in `ctx`'s context.
    pub fn folded(model: &Model, ctx: &S) -> Self {
        Params(
            model
                .bodies
                .iter()
                .map(|b| {
                    let d = &b.drive;
                    BodyParams {
                        m: ctx.lit(b.mass),
                        h: lit3(ctx, &b.h),
                        i: b.inertia.map(|row| lit3(ctx, &row)),
                        drive: [ctx.lit(d.armature), ctx.lit(d.viscous), ctx.lit(d.coulomb), ctx.lit(d.offset)],
                    }
                })
                .collect(),
        )
    }

    /// Parameters from a vector of standard parameters `pi` (length
    /// [`crate::model::BODY_PARAMS`] · n + [`crate::model::DRIVE_PARAMS`] · n, the order of
    /// [`crate::params`]): per body 10 values in its child link frame, mapped linearly into the
    /// body frame ([`crate::model::link_to_body`], symbolically), then per joint the drive train.
    pub fn from_standard(model: &Model, pi: &[S]) -> Self {
        use crate::model::{BODY_PARAMS, DRIVE_PARAMS};
        let n = model.dof();
        assert_eq!(pi.len(), (BODY_PARAMS + DRIVE_PARAMS) * n, "standard parameter vector length");
        Params(
            model
                .bodies
                .iter()
                .enumerate()
                .map(|(k, b)| {
                    let p = &pi[BODY_PARAMS * k..BODY_PARAMS * (k + 1)];
                    let m = p[0];
                    let hl = [p[1], p[2], p[3]];
                    let il = [[p[4], p[5], p[7]], [p[5], p[6], p[8]], [p[7], p[8], p[9]]];
                    let r = &b.link_rot;
                    let pos = lit3(&m, &b.link_pos);
                    let hr = cmul(r, &hl);
                    // r · il · rᵀ with r constant.
                    let ri: [V3<S>; 3] = [0, 1, 2].map(|c| cmul(r, &[il[0][c], il[1][c], il[2][c]]));
                    let rirt: [[S; 3]; 3] = [0, 1, 2].map(|a| {
                        let row = [ri[0][a], ri[1][a], ri[2][a]];
                        cmul(r, &row)
                    });
                    // − m [p]×² − [p]×[hr]× − [hr]×[p]×: for vectors a, b,
                    // ([a]×[b]×)_ij = b_i a_j − (a·b) δ_ij.
                    let dot = |a: &V3<S>, c: &V3<S>| a[0] * c[0] + a[1] * c[1] + a[2] * c[2];
                    let (pp, ph) = (dot(&pos, &pos), dot(&pos, &hr));
                    let i: [[S; 3]; 3] = [0, 1, 2].map(|a| {
                        [0, 1, 2].map(|c| {
                            let mut v = rirt[a][c] - m * (pos[a] * pos[c]) - (hr[a] * pos[c] + pos[a] * hr[c]);
                            if a == c {
                                v += m * pp + (ph + ph);
                            }
                            v
                        })
                    });
                    let h = add(&hr, &scale(m, &pos));
                    let d = &pi[BODY_PARAMS * n + DRIVE_PARAMS * k..BODY_PARAMS * n + DRIVE_PARAMS * (k + 1)];
                    BodyParams { m, h, i, drive: [d[0], d[1], d[2], d[3]] }
                })
                .collect(),
        )
    }
}
