//! Orientations: every MJCF form (`quat`, `axisangle`, `euler` with `eulerseq`, `xyaxes`,
//! `zaxis`) → a rotation matrix, snapped to right angles unless loading exactly.

use super::*;
use crate::desc::{bounds, num, without_overflow};

impl<'e> Builder<'e> {
    /// The rotation an element's orientation attributes give (identity when none).
    pub(super) fn orientation(&mut self, item: Item<'e>, el: &str) -> Result<Matrix3<f64>> {
        const FORMS: [&str; 5] = ["quat", "axisangle", "euler", "xyaxes", "zaxis"];
        let own: Vec<&Attr> = FORMS.iter().filter_map(|f| item.el.attr(f)).collect();
        if own.len() > 1 {
            return Err(self.err(
                own[1].at,
                el,
                format!("both {} and {} give the orientation", own[0].name, own[1].name),
                "give one of quat, axisangle, euler, xyaxes, zaxis",
            ));
        }
        let a = match own.first() {
            Some(a) => *a,
            None => match FORMS.iter().find_map(|f| self.get(item, f)) {
                Some(a) => a,
                None => return Ok(Matrix3::identity()),
            },
        };
        let r = match a.name.as_str() {
            "quat" => {
                let q = self.numbers(a, el, 4)?;
                // (scaled first, so that a finite quaternion's squared length cannot overflow)
                let q = without_overflow(nalgebra::Vector4::new(q[0], q[1], q[2], q[3]));
                let n = q.norm();
                if n < 1e-12 {
                    return Err(self.err(
                        a.at,
                        el,
                        format!("quat=\"{}\" has zero length", a.value),
                        "give a unit quaternion w x y z, e.g. quat=\"1 0 0 0\"",
                    ));
                }
                UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q[0], q[1], q[2], q[3]))
                    .to_rotation_matrix()
                    .into_inner()
            }
            "axisangle" => {
                let v = self.numbers(a, el, 4)?;
                let axis = without_overflow(Vector3::new(v[0], v[1], v[2]));
                if axis.norm() < 1e-12 {
                    return Err(self.err(
                        a.at,
                        el,
                        format!("axisangle=\"{}\" has a zero axis", a.value),
                        "give a nonzero axis and an angle, e.g. axisangle=\"0 0 1 90\"",
                    ));
                }
                let angle = self.angle(v[3]);
                self.check_angle(a, el, angle)?;
                let (s, c) = self.snap.sin_cos(el, angle);
                rotation_about(&axis.normalize(), s, c)
            }
            "euler" => {
                let v = self.numbers(a, el, 3)?;
                let mut r = Matrix3::identity();
                let seq = self.eulerseq;
                for (k, &axis) in seq.iter().enumerate() {
                    let unit = match axis.to_ascii_lowercase() {
                        b'x' => Vector3::x(),
                        b'y' => Vector3::y(),
                        _ => Vector3::z(),
                    };
                    self.check_angle(a, el, self.angle(v[k]))?;
                    let (s, c) = self.snap.sin_cos(el, self.angle(v[k]));
                    let step = rotation_about(&unit, s, c);
                    r = if axis.is_ascii_lowercase() { r * step } else { step * r };
                }
                r
            }
            "xyaxes" => {
                let v = self.numbers(a, el, 6)?;
                let x = without_overflow(Vector3::new(v[0], v[1], v[2]));
                let y = without_overflow(Vector3::new(v[3], v[4], v[5]));
                let xn = x.norm();
                let y = if xn > 1e-12 { y - x * (x.dot(&y) / (xn * xn)) } else { y };
                if xn < 1e-12 || y.norm() < 1e-12 {
                    return Err(self.err(
                        a.at,
                        el,
                        format!("xyaxes=\"{}\" does not give two independent axes", a.value),
                        "give a nonzero x axis and a y axis not parallel to it",
                    ));
                }
                let (x, y) = (x / xn, y.normalize());
                Matrix3::from_columns(&[x, y, x.cross(&y)])
            }
            _ => {
                let v = self.numbers(a, el, 3)?;
                let z = without_overflow(Vector3::new(v[0], v[1], v[2]));
                if z.norm() < 1e-12 {
                    return Err(self.err(
                        a.at,
                        el,
                        format!("zaxis=\"{}\" has zero length", a.value),
                        "give a nonzero direction",
                    ));
                }
                z_to(&z)
            }
        };
        Ok(self.snap_rotation(el, r))
    }

    /// Refuses an angle (rad) of orientation attribute `a` beyond [`bounds::ANGLE`]: its sine and
    /// cosine would be rounding noise.
    fn check_angle(&self, a: &Attr, el: &str, angle: f64) -> Result<()> {
        if angle.abs() > bounds::ANGLE {
            let unit = if self.degrees { "degrees (<compiler angle=\"degree\">, MJCF's default)" } else { "radians" };
            return Err(self.err(
                a.at,
                el,
                format!(
                    "{}=\"{}\" has an angle beyond {} rad, whose sine and cosine are rounding noise",
                    a.name,
                    a.value,
                    num(bounds::ANGLE)
                ),
                format!("give the angle in {unit}, within one turn"),
            ));
        }
        Ok(())
    }

    /// A rotation within [`ANGLE_SNAP`] of a signed permutation (a multiple of π/2 about the
    /// axes, e.g. a quaternion written `0.707107 0 0 0.707107`) taken as exact, and recorded.
    pub(super) fn snap_rotation(&mut self, el: &str, r: Matrix3<f64>) -> Matrix3<f64> {
        if self.snap.exact {
            return r;
        }
        let p = r.map(|x| x.round());
        let change = (r - p).abs().max();
        let orthogonal = (p * p.transpose() - Matrix3::identity()).abs().max() == 0.0 && p.determinant() == 1.0;
        if !orthogonal || change > ANGLE_SNAP {
            return r;
        }
        if change > SNAP_REPORT_FLOOR {
            let rec = &mut self.snap.record;
            rec.angles += 1;
            rec.largest = rec.largest.max(change);
            if !rec.elements.iter().any(|e| e == el) {
                rec.elements.push(el.to_string());
            }
        }
        p
    }
}

/// Rotation about unit `axis` with the given sine and cosine (Rodrigues).
pub(super) fn rotation_about(axis: &Vector3<f64>, s: f64, c: f64) -> Matrix3<f64> {
    let k = axis.cross_matrix();
    Matrix3::identity() + k * s + k * k * (1.0 - c)
}

/// MuJoCo's `zaxis` rotation: the smallest rotation taking +z to the direction of `v` (a half
/// turn about x when `v` points along −z).
pub(super) fn z_to(v: &Vector3<f64>) -> Matrix3<f64> {
    let v = v.normalize();
    let z = Vector3::z();
    let c = z.dot(&v);
    let axis = z.cross(&v);
    let s = axis.norm();
    if s < 1e-14 {
        return if c > 0.0 { Matrix3::identity() } else { Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, -1.0)) };
    }
    rotation_about(&(axis / s), s, c)
}
