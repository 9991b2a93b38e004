//! The front ends' common output: a robot description with the semantics of URDF (links with
//! inertials in their own frames, joints with origins and axes, fixed joints kept), produced by
//! the front ends (URDF, DH, MJCF) and consumed by [`crate::model`] and by the numeric reference.
//! No parser type leaks past this module, and this module knows no front end: the invariants
//! every description must hold (e.g. [`Drive::check`]) live here, and the front ends call them.

use crate::error::{Error, Result};
use nalgebra::{Matrix3, Vector3};
use std::path::PathBuf;

/// Joint type.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JointKind {
    /// Rotation with limits.
    Revolute,
    /// Rotation without limits (q is the angle).
    Continuous,
    /// Translation along the axis (q is the displacement).
    Prismatic,
    /// No degree of freedom.
    Fixed,
}

impl JointKind {
    /// True for joints with one degree of freedom.
    pub fn is_actuated(self) -> bool {
        !matches!(self, JointKind::Fixed)
    }
}

/// Joint limits as given by the input (`None` = not given).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Limits {
    /// Maximum effort (N m or N).
    pub effort: Option<f64>,
    /// Maximum speed (rad/s or m/s).
    pub velocity: Option<f64>,
    /// Lower position limit.
    pub lower: Option<f64>,
    /// Upper position limit.
    pub upper: Option<f64>,
}

/// Default velocity scale `v_c` of the smooth Coulomb friction `f_c tanh(q̇ / v_c)` (rad/s or m/s).
pub const DEFAULT_VELOCITY_SCALE: f64 = 0.01;

/// A joint's drive train: reflected rotor inertia and friction, all zero when the input gives
/// none. Friction torque `τ_f = viscous · q̇ + coulomb · tanh(q̇ / velocity_scale) + offset`; the
/// armature adds to the joint's diagonal entry of M.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Drive {
    /// Reflected rotor inertia `I_a` = rotor inertia × gear ratio² (kg m², or kg for prismatic).
    pub armature: f64,
    /// Viscous friction `f_v` (N m s/rad or N s/m).
    pub viscous: f64,
    /// Coulomb friction `f_c` (N m or N).
    pub coulomb: f64,
    /// Constant torque offset `f_o` (N m or N).
    pub offset: f64,
    /// Velocity scale `v_c` of the Coulomb term's tanh (rad/s or m/s), > 0; a fixed shape, not a
    /// parameter.
    pub velocity_scale: f64,
}

impl Default for Drive {
    fn default() -> Self {
        Drive { armature: 0.0, viscous: 0.0, coulomb: 0.0, offset: 0.0, velocity_scale: DEFAULT_VELOCITY_SCALE }
    }
}

impl Drive {
    /// True when the drive adds nothing (no armature, no friction).
    pub fn is_zero(&self) -> bool {
        self.armature == 0.0 && self.viscous == 0.0 && self.coulomb == 0.0 && self.offset == 0.0
    }

    /// The values by key (the drive file's and the DH file's key names), in declaration order.
    pub fn values(&self) -> [(&'static str, f64); 5] {
        [
            ("armature", self.armature),
            ("viscous", self.viscous),
            ("coulomb", self.coulomb),
            ("offset", self.offset),
            ("velocity_scale", self.velocity_scale),
        ]
    }

    /// Checks every value ([`Drive::check_value`]); the error is the first bad value's
    /// (problem, fix).
    pub fn check(&self) -> std::result::Result<(), (String, String)> {
        self.values().into_iter().try_for_each(|(k, v)| Drive::check_value(k, v))
    }

    /// Checks one drive value: finite; armature, viscous and Coulomb friction nonnegative; the
    /// velocity scale positive (the offset may have either sign). The error is (problem, fix).
    pub fn check_value(key: &str, v: f64) -> std::result::Result<(), (String, String)> {
        if !v.is_finite() {
            return Err((
                format!("{key} = {} is not a finite number", num(v)),
                format!("give a finite number ({})", Drive::unit(key)),
            ));
        }
        match key {
            "velocity_scale" if v <= 0.0 => Err((
                format!("velocity_scale = {} is not positive", num(v)),
                format!(
                    "give the velocity (rad/s or m/s) over which the Coulomb friction changes sign, > 0 (default \
                     {DEFAULT_VELOCITY_SCALE})"
                ),
            )),
            "armature" if v < 0.0 => Err((
                format!("armature = {} is negative", num(v)),
                format!("give armature >= 0 ({}): the rotor inertia times the gear ratio squared", Drive::unit(key)),
            )),
            "viscous" | "coulomb" if v < 0.0 => Err((
                format!("{key} = {} is negative", num(v)),
                format!("give {key} >= 0 ({}); friction opposes motion", Drive::unit(key)),
            )),
            "velocity_scale" if !(bounds::VELOCITY_SCALE_MIN..=bounds::VELOCITY).contains(&v) => Err((
                format!(
                    "velocity_scale = {} is outside {} to {} (rad/s or m/s)",
                    num(v),
                    num(bounds::VELOCITY_SCALE_MIN),
                    num(bounds::VELOCITY)
                ),
                format!(
                    "give the velocity over which the Coulomb friction changes sign (default {DEFAULT_VELOCITY_SCALE})"
                ),
            )),
            "armature" | "viscous" | "coulomb" | "offset" if v.abs() > bounds::DRIVE => Err((
                format!("{key} = {} is beyond the bound of {} armgen accepts", num(v), num(bounds::DRIVE)),
                format!(
                    "give {key} in {} (a value this large is a unit or typing mistake; real drives are far below)",
                    Drive::unit(key)
                ),
            )),
            _ => Ok(()),
        }
    }

    /// The unit of a drive key, for messages.
    pub fn unit(key: &str) -> &'static str {
        match key {
            "armature" => "kg m², kg for a prismatic joint",
            "viscous" => "N m s/rad, N s/m for a prismatic joint",
            "coulomb" | "offset" => "N m, N for a prismatic joint",
            _ => "rad/s, m/s for a prismatic joint",
        }
    }
}

/// Bounds on the magnitude of every quantity a description holds, checked once for every front
/// end (URDF, DH, MJCF, a drive file, [`crate::Config::gravity`]) by
/// [`Description::validate_numbers`], after the drive file is applied. Each is far beyond any
/// robot (and documented in docs/inputs.md); a value past it is a unit or typing mistake, and
/// would overflow the dynamics (the mass matrix sums products of masses and squared lengths over
/// the chain) or make the later numerics meaningless.
pub mod bounds {
    /// Largest length (m): joint origins, centres of mass, prismatic position limits.
    pub const LENGTH: f64 = 1e4;
    /// Largest link mass (kg).
    pub const MASS: f64 = 1e6;
    /// Largest inertia-tensor entry (kg m²).
    pub const INERTIA: f64 = 1e10;
    /// Largest gravity magnitude (m/s²).
    pub const GRAVITY: f64 = 1e4;
    /// Largest revolute position limit (rad).
    pub const ANGLE: f64 = 1e4;
    /// Largest effort limit (N m or N).
    pub const EFFORT: f64 = 1e9;
    /// Largest velocity limit (rad/s or m/s), also of a drive's velocity scale.
    pub const VELOCITY: f64 = 1e6;
    /// Smallest drive velocity scale (rad/s or m/s).
    pub const VELOCITY_SCALE_MIN: f64 = 1e-9;
    /// Largest armature (kg m² or kg) and friction value (N m s/rad, N m, or N s/m, N).
    pub const DRIVE: f64 = 1e9;
    /// Largest number of links (bodies and frames) in a description; each moving or fixed link
    /// is a possible task-space frame. Real robots have a few hundred at most.
    pub const LINKS: usize = 4096;
}

/// `v` in a short form for messages: plain decimals for ordinary magnitudes, scientific notation
/// (`1e300`, `-2.5e-12`) for very large or small ones, so a huge value is never printed as
/// hundreds of digits.
pub fn num(v: f64) -> String {
    let a = v.abs();
    if v.is_finite() && a != 0.0 && !(1e-4..1e4).contains(&a) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

/// The error (problem, fix) when gravity `g` is not finite or its magnitude is beyond
/// [`bounds::GRAVITY`]; `None` when it is usable. The magnitude is computed without overflow.
pub fn gravity_problem(g: [f64; 3]) -> Option<(String, String)> {
    let shown = || format!("[{}, {}, {}]", num(g[0]), num(g[1]), num(g[2]));
    if !g.iter().all(|x| x.is_finite()) {
        return Some((
            format!("gravity {} is not three finite numbers", shown()),
            "give gravity in m/s², e.g. 0,0,-9.81".into(),
        ));
    }
    if !g.iter().all(|x| x.abs() <= bounds::GRAVITY) || Vector3::from(g).norm() > bounds::GRAVITY {
        return Some((
            format!("gravity {} has a magnitude beyond {} m/s²", shown(), num(bounds::GRAVITY)),
            "give gravity in m/s² (Earth's is 9.81), e.g. 0,0,-9.81".into(),
        ));
    }
    None
}

/// A link and its inertial properties.
#[derive(Clone, Debug)]
pub struct LinkDesc {
    /// Name.
    pub name: String,
    /// Mass (kg); 0 when the link has no inertial.
    pub mass: f64,
    /// Centre of mass in the link frame (m).
    pub com: Vector3<f64>,
    /// Inertia about the CoM in link-frame axes (kg m²).
    pub inertia: Matrix3<f64>,
}

/// A joint.
#[derive(Clone, Debug)]
pub struct JointDesc {
    /// Name.
    pub name: String,
    /// Type.
    pub kind: JointKind,
    /// Parent link index.
    pub parent: usize,
    /// Child link index.
    pub child: usize,
    /// Joint-frame axes in parent-link coordinates.
    pub rotation: Matrix3<f64>,
    /// Joint-frame origin in parent-link coordinates (m).
    pub translation: Vector3<f64>,
    /// Unit axis in joint-frame coordinates.
    pub axis: Vector3<f64>,
    /// Limits.
    pub limits: Limits,
    /// Drive train (zero for fixed joints).
    pub drive: Drive,
}

/// A robot as its description file states it.
#[derive(Clone, Debug)]
pub struct Description {
    /// Robot name.
    pub name: String,
    /// The file it came from (for messages and generated headers).
    pub source: PathBuf,
    /// The other files the front end read for it, each once, in the order first read: an MJCF
    /// model's `<include>`d files (directly or through other includes); empty for URDF and DH
    /// files. With [`Description::source`] and [`Description::drive_source`], every file the
    /// robot was read from (e.g. for a build script's `cargo:rerun-if-changed` lines).
    pub included: Vec<PathBuf>,
    /// Links in document order.
    pub links: Vec<LinkDesc>,
    /// Joints in document order.
    pub joints: Vec<JointDesc>,
    /// Gravity in root-link coordinates (m/s²).
    pub gravity: Vector3<f64>,
    /// Warnings the front end produced (e.g. mimic joints treated as independent, angles
    /// snapped to right angles).
    pub warnings: Vec<String>,
    /// What the front end snapped to right angles and coordinate axes ([`ANGLE_SNAP`]); empty
    /// when it loaded the file exactly.
    pub snapped: SnapRecord,
    /// The drive file applied to the joints' drive trains, if any
    /// (`None`: the drives are the robot file's own, or zero).
    pub drive_source: Option<PathBuf>,
    /// The rule the inertias were loaded under ([`Description::apply_inertia_policy`]): under
    /// [`InertiaPolicy::Accept`], [`Description::validate_numbers`] lets a triangle-inequality
    /// violation through (a tensor that is not positive semidefinite stays an error).
    pub inertia_policy: InertiaPolicy,
}

/// What loading does with a link inertia that violates the triangle inequality (a principal
/// moment larger than the sum of the other two, beyond [`INERTIA_TOLERANCE`]) but is otherwise
/// valid (symmetric, positive semidefinite, nonzero mass). Links fixed to the world are never
/// checked ([`Description::fixed_inertia_warnings`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum InertiaPolicy {
    /// No option given: a violation up to [`INERTIA_BALANCE_AUTO`] of the largest principal
    /// moment in the whole robot is balanced ([`InertiaPolicy::Balance`]) with a warning; a larger
    /// one is an error, as under [`InertiaPolicy::Strict`].
    #[default]
    Auto,
    /// Every violation is an error (`--inertia strict`).
    Strict,
    /// Every violation is balanced ([`balance_moments`]) with a warning naming the link, the old
    /// and the new principal moments (`--inertia balance`).
    Balance,
    /// The inertia is taken as written, with a warning (`--inertia accept`).
    Accept,
}

impl InertiaPolicy {
    /// The option value (`strict`, `balance`, `accept`; `auto` for the default, which has no
    /// option value: leave the option out).
    pub fn name(self) -> &'static str {
        match self {
            InertiaPolicy::Auto => "auto",
            InertiaPolicy::Strict => "strict",
            InertiaPolicy::Balance => "balance",
            InertiaPolicy::Accept => "accept",
        }
    }
}

impl std::str::FromStr for InertiaPolicy {
    type Err = Error;
    fn from_str(s: &str) -> Result<InertiaPolicy> {
        match s {
            "strict" => Ok(InertiaPolicy::Strict),
            "balance" => Ok(InertiaPolicy::Balance),
            "accept" => Ok(InertiaPolicy::Accept),
            other => Err(Error::Option {
                option: "--inertia".into(),
                problem: format!("unknown inertia policy \"{other}\""),
                fix: "use strict, balance or accept (or leave the option out: tiny violations balanced, others \
                      refused)"
                    .into(),
            }),
        }
    }
}

/// Without an [`InertiaPolicy`] option, a triangle-inequality violation this small relative to
/// the largest principal moment in the whole robot is balanced with a warning: it is negligible
/// in the dynamics (e.g. HyQ's feet: 3e-6 kg m² against a 9.2 kg m² trunk), while a mistyped or
/// mis-scaled entry is off by far more.
pub const INERTIA_BALANCE_AUTO: f64 = 1e-6;

/// The principal moments `m` (any order) raised to the nearest ones satisfying the triangle
/// inequality: when the largest `c` exceeds the sum of the other two `a + b`, both smaller ones
/// are raised by the same `(c − a − b)/2`, so that `a + b = c`. The largest moment is kept, no
/// moment is lowered, the total change `c − a − b` is the least any raising fix needs, and of
/// those fixes the equal split changes the moments least in the Euclidean sense. (MuJoCo's
/// `balanceinertia` instead sets all three to their mean, which changes every moment, the
/// largest included.) Moments already satisfying the inequality come back unchanged.
pub fn balance_moments(m: [f64; 3]) -> [f64; 3] {
    let mut order = [0, 1, 2];
    order.sort_by(|&i, &j| m[i].total_cmp(&m[j]));
    let [ia, ib, ic] = order;
    let d = m[ic] - m[ia] - m[ib];
    if d.is_nan() || d <= 0.0 {
        return m;
    }
    let mut out = m;
    out[ia] += d / 2.0;
    out[ib] += d / 2.0;
    out
}

/// How far principal moments `m` are from the triangle inequality: largest − sum of the other
/// two, positive when violated.
pub fn triangle_violation(m: [f64; 3]) -> f64 {
    let (a, b, c) = (m[0], m[1], m[2]);
    armgen_runtime::compare::max_of([c - a - b, b - a - c, a - b - c])
}

/// Angles (rad) and axis directions this close to a multiple of π/2 or to a coordinate axis are
/// taken as exact unless the description is loaded exactly (`front::LoadOptions::exact`):
/// 1e-5 rad is 2 arc seconds, far below any robot's build tolerance, and catches the rounded π/2
/// of real files (`1.5708` is 3.7e-6 rad off, `1.570796327` 3e-10), which would otherwise leave
/// 1e-6-sized entries in every joint transform and cost up to 90% more operations. The change is
/// physical (the model then differs from the file as written by up to about the snapped amount,
/// relative), so the front ends record it ([`SnapRecord`]) and warn.
pub const ANGLE_SNAP: f64 = 1e-5;

/// Snapping changes at or below this (rad, or relative for axis components) are floating-point
/// rounding of π/2 itself (e.g. `1.5707963267949`) and are not reported.
pub const SNAP_REPORT_FLOOR: f64 = 1e-12;

/// What snapping ([`ANGLE_SNAP`]) changed in a description: empty when it was loaded exactly or
/// nothing was within reach of a right angle or a coordinate axis.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SnapRecord {
    /// Angles (joint and inertial rpy components, DH α and θ) moved to a multiple of π/2.
    pub angles: usize,
    /// Joint axis components set to zero.
    pub axis_components: usize,
    /// The largest change: rad for an angle, relative to the axis length for an axis component
    /// (which is the change of the axis direction in rad, to first order).
    pub largest: f64,
    /// The elements with a snapped number (`joint "j1"`, `link "l2"`), in first-seen order.
    pub elements: Vec<String>,
    /// The first angle (element, rad) beyond [`bounds::ANGLE`] met, whose sine and cosine are
    /// rounding noise: [`Description::validate_numbers`] refuses the description.
    pub huge_angle: Option<(String, f64)>,
}

impl SnapRecord {
    /// True when nothing was snapped.
    pub fn is_empty(&self) -> bool {
        self.angles == 0 && self.axis_components == 0
    }

    fn note(&mut self, element: &str, change: f64) {
        self.largest = self.largest.max(change);
        if !self.elements.iter().any(|e| e == element) {
            self.elements.push(element.to_string());
        }
    }

    /// The warning the front ends add to [`Description::warnings`] (`None` when nothing was
    /// snapped): counts, the largest change, the elements, and how to avoid it.
    pub fn warning(&self, path: &std::path::Path) -> Option<String> {
        if self.is_empty() {
            return None;
        }
        let mut what = Vec::new();
        let plural = |n: usize, one: &str, many: &str| format!("{n} {}", if n == 1 { one } else { many });
        if self.angles > 0 {
            what.push(plural(self.angles, "angle", "angles"));
        }
        if self.axis_components > 0 {
            what.push(plural(self.axis_components, "axis component", "axis components"));
        }
        const SHOWN: usize = 6;
        let mut at = self.elements.iter().take(SHOWN).cloned().collect::<Vec<_>>().join(", ");
        if self.elements.len() > SHOWN {
            at.push_str(&format!(" and {} more", self.elements.len() - SHOWN));
        }
        Some(format!(
            "{}: {} within {ANGLE_SNAP:e} of a right angle or a coordinate axis snapped to it (largest change \
             {:.2e} rad) in {at}; the generated code and the check's reference differ from the file as written by \
             about that much, relative; load with --exact (build.rs: exact) to take every angle and axis as written",
            path.display(),
            what.join(" and "),
            self.largest,
        ))
    }
}

/// Turns a front end's angles and axes into rotations and unit axes, snapping ([`ANGLE_SNAP`])
/// unless `exact`, and records what snapping changed.
#[derive(Clone, Debug, Default)]
pub struct Snapper {
    /// Take every angle and axis as written.
    pub exact: bool,
    /// What was snapped so far.
    pub record: SnapRecord,
}

impl Snapper {
    /// A snapper that snaps (`exact = false`) or takes numbers as written.
    pub fn new(exact: bool) -> Self {
        Snapper { exact, record: SnapRecord::default() }
    }

    /// `(sin a, cos a)` of an angle of `element`, snapped as [`sin_cos_snapped`] unless exact.
    pub fn sin_cos(&mut self, element: &str, a: f64) -> (f64, f64) {
        if a.abs() > bounds::ANGLE && self.record.huge_angle.is_none() {
            self.record.huge_angle = Some((element.to_string(), a));
        }
        if self.exact {
            return a.sin_cos();
        }
        let k = (a / std::f64::consts::FRAC_PI_2).round();
        let change = (a - k * std::f64::consts::FRAC_PI_2).abs();
        if change <= ANGLE_SNAP && change > SNAP_REPORT_FLOOR && k.abs() < 1e9 {
            self.record.angles += 1;
            self.record.note(element, change);
        }
        sin_cos_snapped(a)
    }

    /// URDF's rotation from roll, pitch, yaw (as [`rpy_to_matrix`]) of `element`.
    pub fn rpy(&mut self, element: &str, rpy: [f64; 3]) -> Matrix3<f64> {
        let (sr, cr) = self.sin_cos(element, rpy[0]);
        let (sp, cp) = self.sin_cos(element, rpy[1]);
        let (sy, cy) = self.sin_cos(element, rpy[2]);
        rpy_from_sin_cos((sr, cr), (sp, cp), (sy, cy))
    }

    /// The unit axis of joint `joint` ([`unit_axis`], components snapped unless exact).
    pub fn axis(&mut self, path: &std::path::Path, joint: &str, xyz: [f64; 3]) -> Result<Vector3<f64>> {
        let a = unit_axis_exact(path, joint, xyz)?;
        if self.exact {
            return Ok(a);
        }
        let el = format!("joint \"{joint}\"");
        for x in a.iter().filter(|x| x.abs() <= ANGLE_SNAP && x.abs() > SNAP_REPORT_FLOOR) {
            self.record.axis_components += 1;
            self.record.note(&el, x.abs());
        }
        unit_axis(path, joint, xyz)
    }
}

/// `(sin a, cos a)`, exact when `a` is within [`ANGLE_SNAP`] of a multiple of π/2.
pub fn sin_cos_snapped(a: f64) -> (f64, f64) {
    let k = (a / std::f64::consts::FRAC_PI_2).round();
    if (a - k * std::f64::consts::FRAC_PI_2).abs() <= ANGLE_SNAP && k.abs() < 1e9 {
        [(0.0, 1.0), (1.0, 0.0), (0.0, -1.0), (-1.0, 0.0)][(k as i64).rem_euclid(4) as usize]
    } else {
        a.sin_cos()
    }
}

/// URDF's rotation from roll, pitch, yaw: R = Rz(yaw) Ry(pitch) Rx(roll). Angles within
/// [`ANGLE_SNAP`] of a multiple of π/2 are exact.
pub fn rpy_to_matrix(rpy: [f64; 3]) -> Matrix3<f64> {
    rpy_from_sin_cos(sin_cos_snapped(rpy[0]), sin_cos_snapped(rpy[1]), sin_cos_snapped(rpy[2]))
}

fn rpy_from_sin_cos((sr, cr): (f64, f64), (sp, cp): (f64, f64), (sy, cy): (f64, f64)) -> Matrix3<f64> {
    Matrix3::new(
        cy * cp,
        cy * sp * sr - sy * cr,
        cy * sp * cr + sy * sr,
        sy * cp,
        sy * sp * sr + cy * cr,
        sy * sp * cr - cy * sr,
        -sp,
        cp * sr,
        cp * cr,
    )
}

impl Description {
    /// The numeric reference's view of this robot (a plain copy; fixed joints kept).
    pub fn to_reference(&self) -> armgen_runtime::reference::Tree {
        use armgen_runtime::reference as r;
        r::Tree {
            name: self.name.clone(),
            links: self
                .links
                .iter()
                .map(|l| r::Link { name: l.name.clone(), mass: l.mass, com: l.com, inertia: l.inertia })
                .collect(),
            joints: self
                .joints
                .iter()
                .map(|j| r::Joint {
                    name: j.name.clone(),
                    kind: match j.kind {
                        JointKind::Revolute | JointKind::Continuous => r::JointKind::Revolute,
                        JointKind::Prismatic => r::JointKind::Prismatic,
                        JointKind::Fixed => r::JointKind::Fixed,
                    },
                    parent: j.parent,
                    child: j.child,
                    rotation: j.rotation,
                    translation: j.translation,
                    axis: j.axis,
                    drive: r::Drive {
                        armature: j.drive.armature,
                        viscous: j.drive.viscous,
                        coulomb: j.drive.coulomb,
                        offset: j.drive.offset,
                        velocity_scale: j.drive.velocity_scale,
                    },
                })
                .collect(),
            gravity: self.gravity,
        }
    }

    /// Takes a finite limit beyond its bound ([`bounds`]) as no limit, with a warning: exporters
    /// write an unlimited joint as one with huge limits (SDF and Gazebo: ±1e16), and a limit that
    /// large constrains nothing. Called by every front end before [`Description::validate`];
    /// infinite or NaN limits stay errors there.
    pub fn drop_unbounded_limits(&mut self) {
        // A fixed joint's limits (URDF lets any joint carry a <limit>) describe no motion: they
        // are not used, so they are not checked either (Pinocchio ignores them too).
        for j in self.joints.iter_mut().filter(|j| !j.kind.is_actuated()) {
            j.limits = Limits::default();
        }
        for j in self.joints.iter_mut().filter(|j| j.kind.is_actuated()) {
            let (position, unit, speed, force) = match j.kind {
                JointKind::Prismatic => (bounds::LENGTH, "m", "m/s", "N"),
                _ => (bounds::ANGLE, "rad", "rad/s", "N m"),
            };
            let lim = &mut j.limits;
            let mut dropped = Vec::new();
            let mut drop = |slot: &mut Option<f64>, what: &str, max: f64, unit: &str| {
                if let Some(v) = slot.filter(|v| v.is_finite() && v.abs() > max) {
                    dropped.push(format!("{what} {} {unit}", num(v)));
                    *slot = None;
                }
            };
            drop(&mut lim.lower, "lower position limit", position, unit);
            drop(&mut lim.upper, "upper position limit", position, unit);
            drop(&mut lim.effort, "effort limit", bounds::EFFORT, force);
            drop(&mut lim.velocity, "velocity limit", bounds::VELOCITY, speed);
            if !dropped.is_empty() {
                self.warnings.push(format!(
                    "{}: joint \"{}\": {} beyond what armgen takes as a limit: taken as no limit",
                    self.source.display(),
                    j.name,
                    dropped.join(", ")
                ));
            }
        }
    }

    /// Everything a front end must guarantee before the tree checks of [`crate::model`]:
    /// joint indices in range, usable names ([`Description::validate_names`]) and physically
    /// valid numbers ([`Description::validate_numbers`]).
    pub fn validate(&self) -> Result<()> {
        let path = &self.source;
        let n = self.links.len();
        if let Some(j) = self.joints.iter().find(|j| j.parent >= n || j.child >= n) {
            return Err(Error::robot(
                path,
                format!("joint \"{}\"", j.name),
                format!("parent or child link index out of range ({} links)", n),
                "index links of Description::links (a bug in the code that built the description)",
            ));
        }
        self.validate_names()?;
        self.validate_numbers()
    }

    /// Names end up in generated string literals and identifiers: they must be non-empty and
    /// free of control characters.
    pub fn validate_names(&self) -> Result<()> {
        let path = &self.source;
        let bad = |s: &str| s.is_empty() || s.chars().any(char::is_control);
        let fix = "use a non-empty name of printable characters (letters, digits, '_', '-', '.')";
        if bad(&self.name) {
            return Err(Error::robot(
                path,
                "robot name",
                format!("robot name {:?} is empty or has control characters", self.name),
                fix,
            ));
        }
        if let Some(l) = self.links.iter().find(|l| bad(&l.name)) {
            return Err(Error::robot(
                path,
                format!("link {:?}", l.name),
                "link name is empty or has control characters",
                fix,
            ));
        }
        if let Some(j) = self.joints.iter().find(|j| bad(&j.name)) {
            return Err(Error::robot(
                path,
                format!("joint {:?}", j.name),
                "joint name is empty or has control characters",
                fix,
            ));
        }
        Ok(())
    }

    /// Which links are fixed to the world: the root links (children of no joint) and every link
    /// welded to one by fixed joints. Their inertia never enters the dynamics.
    pub fn fixed_to_world(&self) -> Vec<bool> {
        let n = self.links.len();
        let mut fixed = vec![true; n];
        for j in self.joints.iter().filter(|j| j.child < n) {
            fixed[j.child] = false;
        }
        // Walk down fixed joints from the roots (a worklist: no recursion on deep trees).
        let mut work: Vec<usize> = (0..n).filter(|&k| fixed[k]).collect();
        let mut children: Vec<Vec<usize>> = vec![Vec::new(); n];
        for j in self.joints.iter().filter(|j| j.kind == JointKind::Fixed && j.parent < n && j.child < n) {
            children[j.parent].push(j.child);
        }
        while let Some(k) = work.pop() {
            for &c in &children[k] {
                if !fixed[c] {
                    fixed[c] = true;
                    work.push(c);
                }
            }
        }
        fixed
    }

    /// Warnings about the inertias of links fixed to the world ([`Description::fixed_to_world`]),
    /// which [`Description::validate_numbers`] does not check because they never enter the
    /// dynamics: one per link whose inertia would fail the check of a moving link.
    pub fn fixed_inertia_warnings(&self) -> Vec<String> {
        let fixed = self.fixed_to_world();
        self.links
            .iter()
            .zip(fixed)
            .filter(|(_, f)| *f)
            .filter_map(|(l, _)| {
                let el = format!("link \"{}\"", l.name);
                match check_inertia(&self.source, &el, l.mass, &l.inertia) {
                    Err(Error::Robot { problem, .. }) => Some(format!(
                        "{}: {el}: {problem}; ignored, because the link is fixed to the world and its inertia \
                         never enters the dynamics",
                        self.source.display()
                    )),
                    _ => None,
                }
            })
            .collect()
    }

    /// Applies `policy` to the links whose inertia violates the triangle inequality (see
    /// [`InertiaPolicy`]): balances them ([`balance_moments`], rotated back to the link frame) or
    /// records that they are taken as written, with one warning per link in
    /// [`Description::warnings`]. Links left as they are (strict, or a large violation by
    /// default) fail [`Description::validate_numbers`] with an error naming the options. Skips
    /// links fixed to the world and inertias that fail another check (non-finite, asymmetric,
    /// zero mass, not positive semidefinite), which [`Description::validate_numbers`] reports.
    pub fn apply_inertia_policy(&mut self, policy: InertiaPolicy) {
        self.inertia_policy = policy;
        if policy == InertiaPolicy::Strict {
            return;
        }
        let fixed = self.fixed_to_world();
        let finite = |l: &LinkDesc| l.inertia.iter().all(|x| x.is_finite());
        let usable = |l: &LinkDesc| l.mass > 0.0 && finite(l);
        // (usable links have finite tensors, so no NaN is dropped; 0 for a robot without one)
        let largest = armgen_runtime::compare::max_of(
            self.links
                .iter()
                .filter(|l| usable(l))
                .flat_map(|l| l.inertia.symmetric_eigenvalues().iter().copied().collect::<Vec<_>>())
                .chain([0.0]),
        );
        let path = self.source.display().to_string();
        let negligible = INERTIA_BALANCE_AUTO * largest;
        for (k, l) in self.links.iter_mut().enumerate() {
            if fixed[k] || !finite(l) {
                continue;
            }
            let el = format!("link \"{}\"", l.name);
            if check_inertia(&self.source, &el, l.mass, &l.inertia).is_ok() {
                continue;
            }
            let asym = (l.inertia - l.inertia.transpose()).abs().max();
            if asym > 1e-12 * l.inertia.abs().max() {
                continue; // not symmetric: an error whatever the policy
            }
            if l.mass == 0.0 {
                // A massless link with an inertia tensor (a CAD export's foot or sensor frame).
                // Taken as written under accept (the mass matrix stays positive semidefinite
                // when the tensor is); dropped when negligible against the robot by default or
                // under balance; otherwise an error naming the options.
                let m = l.inertia.symmetric_eigenvalues();
                let (lo, hi) = (m.min(), l.inertia.abs().max());
                if lo < -INERTIA_TOLERANCE * hi {
                    continue; // not positive semidefinite: an error whatever the policy
                }
                if policy == InertiaPolicy::Accept {
                    self.warnings.push(format!(
                        "{path}: {el}: zero mass with a nonzero inertia tensor (largest entry {hi:.3e} kg m²): \
                         taken as written (--inertia accept)"
                    ));
                } else if policy == InertiaPolicy::Balance || hi <= negligible {
                    l.inertia = Matrix3::zeros();
                    self.warnings.push(format!(
                        "{path}: {el}: zero mass with a nonzero inertia tensor (largest entry {hi:.3e} kg m²): the \
                         tensor is dropped ({}; --inertia accept takes it as written)",
                        if policy == InertiaPolicy::Balance {
                            "--inertia balance".to_string()
                        } else {
                            format!("below {INERTIA_BALANCE_AUTO:e} of the robot's largest principal moment, {largest:.3e} kg m²")
                        }
                    ));
                }
                continue;
            }
            if !usable(l) {
                continue;
            }
            let eig = l.inertia.symmetric_eigen();
            let mut m = [eig.eigenvalues[0], eig.eigenvalues[1], eig.eigenvalues[2]];
            let tol = INERTIA_TOLERANCE * armgen_runtime::compare::max_of(m.iter().chain(&[0.0]));
            let low = armgen_runtime::compare::min_of(m.iter().copied());
            let mut clipped = String::new();
            if low < -tol {
                // Not positive semidefinite. A negative moment negligible against the whole
                // robot is round-off of a zero (iCub's head: ±2.4e-35 kg m²): raised to zero
                // unless strict; a larger one is an error whatever the policy.
                if -low > negligible {
                    continue;
                }
                let before = format!("{:.6e}, {:.6e}, {:.6e}", m[0], m[1], m[2]);
                m = m.map(|x| x.max(0.0));
                let v = &eig.eigenvectors;
                let i = v * Matrix3::from_diagonal(&Vector3::from(m)) * v.transpose();
                l.inertia = (i + i.transpose()) / 2.0;
                clipped = format!(
                    "{path}: {el}: inertia tensor is not positive semidefinite (principal moments {before}): its \
                     negative moments, below {INERTIA_BALANCE_AUTO:e} of the robot's largest principal moment \
                     ({largest:.3e} kg m²), are raised to zero (--inertia strict refuses it)"
                );
                if check_inertia(&self.source, &el, l.mass, &l.inertia).is_ok() {
                    self.warnings.push(clipped);
                    continue;
                }
            }
            if !clipped.is_empty() {
                self.warnings.push(clipped);
            }
            let d = triangle_violation(m);
            let moments = |m: [f64; 3]| format!("{:.6e}, {:.6e}, {:.6e}", m[0], m[1], m[2]);
            let balance = match policy {
                InertiaPolicy::Balance => true,
                InertiaPolicy::Auto => d <= negligible,
                _ => false,
            };
            if balance {
                let new = balance_moments(m);
                let v = &eig.eigenvectors;
                let i = v * Matrix3::from_diagonal(&Vector3::from(new)) * v.transpose();
                l.inertia = (i + i.transpose()) / 2.0;
                let why = if policy == InertiaPolicy::Auto {
                    format!(
                        " (the violation, {d:.3e} kg m², is below {INERTIA_BALANCE_AUTO:e} of the robot's largest \
                         principal moment, {largest:.3e} kg m²; --inertia strict refuses it, --inertia accept takes \
                         it as written)"
                    )
                } else {
                    " (--inertia balance)".to_string()
                };
                self.warnings.push(format!(
                    "{path}: {el}: inertia violates the triangle inequality (principal moments {}): balanced to \
                     principal moments {}{why}",
                    moments(m),
                    moments(new)
                ));
            } else if policy == InertiaPolicy::Accept {
                self.warnings.push(format!(
                    "{path}: {el}: inertia violates the triangle inequality (principal moments {}): taken as \
                     written (--inertia accept); no rigid body has this inertia",
                    moments(m)
                ));
            }
        }
    }

    /// Checks numbers that every front end must guarantee: finite values, nonnegative masses,
    /// physically valid inertia tensors (within [`INERTIA_TOLERANCE`]; not for links fixed to the
    /// world, see [`Description::fixed_to_world`]), unit axes, limits with lower < upper and
    /// positive effort and velocity.
    pub fn validate_numbers(&self) -> Result<()> {
        let path = &self.source;
        if let Some((problem, fix)) = gravity_problem(self.gravity.into()) {
            return Err(Error::robot(path, "gravity", problem, fix));
        }
        let beyond = |el: &str, what: &str, v: f64, max: f64, unit: &str, fix: &str| {
            Error::robot(
                path,
                el,
                format!("{what} {} {unit} is beyond the bound of {} {unit} armgen accepts", num(v), num(max)),
                format!("{fix} (a value this large is a unit or typing mistake; docs/inputs.md lists the bounds)"),
            )
        };
        let largest = |v: &[f64]| armgen_runtime::compare::max_abs_of(v.iter().copied());
        if let Some((el, a)) = &self.snapped.huge_angle {
            return Err(Error::robot(
                path,
                el.as_str(),
                format!(
                    "an angle of {} rad is beyond the bound of {} rad; its sine and cosine would be rounding noise",
                    num(*a),
                    num(bounds::ANGLE)
                ),
                "give angles in rad within a turn (URDF rpy and DH alpha/theta are in rad)",
            ));
        }
        let fixed = self.fixed_to_world();
        for (k, l) in self.links.iter().enumerate() {
            let el = format!("link \"{}\"", l.name);
            let finite =
                l.mass.is_finite() && l.com.iter().all(|x| x.is_finite()) && l.inertia.iter().all(|x| x.is_finite());
            if !finite {
                return Err(Error::robot(
                    path,
                    el,
                    "inertial contains a NaN or infinite number",
                    "give finite numbers for mass, origin and inertia",
                ));
            }
            if l.mass < 0.0 {
                return Err(Error::robot(
                    path,
                    el,
                    format!("negative mass {} kg", num(l.mass)),
                    "give a mass > 0 kg (or drop the <inertial> of a massless frame link)",
                ));
            }
            if l.mass > bounds::MASS {
                return Err(beyond(&el, "mass", l.mass, bounds::MASS, "kg", "give the link's mass in kg"));
            }
            let c = largest(l.com.as_slice());
            if c > bounds::LENGTH {
                return Err(beyond(
                    &el,
                    "centre of mass offset",
                    c,
                    bounds::LENGTH,
                    "m",
                    "give the centre of mass in m",
                ));
            }
            let i = largest(l.inertia.as_slice());
            if i > bounds::INERTIA {
                return Err(beyond(&el, "inertia entry", i, bounds::INERTIA, "kg m²", "give the inertia in kg m²"));
            }
            if !fixed[k] {
                match check_inertia(path, &el, l.mass, &l.inertia) {
                    Err(Error::Robot { problem, .. })
                        if self.inertia_policy == InertiaPolicy::Accept
                            && (problem.contains(TRIANGLE) || problem.contains(ZERO_MASS)) => {}
                    r => r?,
                }
            }
        }
        for j in &self.joints {
            let el = format!("joint \"{}\"", j.name);
            let finite = j.rotation.iter().all(|x| x.is_finite())
                && j.translation.iter().all(|x| x.is_finite())
                && j.axis.iter().all(|x| x.is_finite());
            if !finite {
                return Err(Error::robot(
                    path,
                    el,
                    "origin or axis contains a NaN or infinite number",
                    "give finite numbers",
                ));
            }
            let t = largest(j.translation.as_slice());
            if t > bounds::LENGTH {
                return Err(beyond(&el, "origin coordinate", t, bounds::LENGTH, "m", "give the joint origin in m"));
            }
            if j.kind.is_actuated() && (j.axis.norm() - 1.0).abs() > 1e-9 {
                return Err(Error::robot(
                    path,
                    el,
                    "joint axis is not a unit vector",
                    "normalise the axis (front ends do this)",
                ));
            }
            let lim = &j.limits;
            let (unit, speed, force) = match j.kind {
                JointKind::Prismatic => ("m", "m/s", "N"),
                _ => ("rad", "rad/s", "N m"),
            };
            for (what, v, max, unit) in
                [("effort", lim.effort, bounds::EFFORT, force), ("velocity", lim.velocity, bounds::VELOCITY, speed)]
            {
                if let Some(v) = v.filter(|v| !(v.is_finite() && *v > 0.0)) {
                    return Err(Error::robot(
                        path,
                        el,
                        format!("{what} limit {} is not a positive finite number", num(v)),
                        format!("give {what} > 0, or leave it out for no limit"),
                    ));
                }
                if let Some(v) = v.filter(|v| *v > max) {
                    return Err(beyond(
                        &el,
                        &format!("{what} limit"),
                        v,
                        max,
                        unit,
                        &format!("give the {what} limit in {unit}, or leave it out for no limit"),
                    ));
                }
            }
            let max = if j.kind == JointKind::Prismatic { bounds::LENGTH } else { bounds::ANGLE };
            for (what, v) in [("lower", lim.lower), ("upper", lim.upper)] {
                if let Some(v) = v.filter(|v| !v.is_finite()) {
                    return Err(Error::robot(
                        path,
                        el,
                        format!("{what} position limit {} is not finite", num(v)),
                        "give a finite limit, or leave both lower and upper out for no limit",
                    ));
                }
                if let Some(v) = v.filter(|v| v.abs() > max) {
                    return Err(beyond(
                        &el,
                        &format!("{what} position limit"),
                        v,
                        max,
                        unit,
                        "for a joint without position limits leave them out (URDF: type=\"continuous\"; MJCF: \
                         limited=\"false\"; DH: no lower/upper)",
                    ));
                }
            }
            if let (Some(lo), Some(hi)) = (lim.lower, lim.upper) {
                if lo >= hi {
                    return Err(Error::robot(
                        path,
                        el,
                        format!("lower position limit {} is not below the upper limit {}", num(lo), num(hi)),
                        "give lower < upper",
                    ));
                }
            }
        }
        for j in self.joints.iter().filter(|j| j.kind.is_actuated()) {
            j.drive.check().map_err(|(p, f)| Error::robot(path, format!("joint \"{}\"", j.name), p, f))?;
        }
        Ok(())
    }
}

impl Description {
    /// Checks that the joint-space mass matrix is positive definite, at three fixed
    /// configurations, with the independent numeric reference: a moving subtree can have mass
    /// and still no inertia about its joint axis (a point mass on the axis, a thin rod along it),
    /// which makes M singular and forward dynamics divide by zero. The factorisation runs from
    /// the last joint to the first (as the tree LᵀDL of forward dynamics does), so the first zero
    /// pivot names the joint whose motion nothing resists. Call after the tree checks of
    /// [`crate::model::Model::from_description`].
    pub fn check_mass_matrix(&self) -> Result<()> {
        use armgen_runtime::reference::Model as Reference;
        let path = &self.source;
        let reference = Reference::new(&self.to_reference())
            .map_err(|e| Error::robot(path, "kinematic tree", e.to_string(), "correct the tree (see the message)"))?;
        let names = reference.joint_names();
        let n = names.len();
        for s in [0.0, 0.7, -1.9] {
            let q = nalgebra::DVector::from_fn(n, |i, _| s * (1.0 + 0.37 * i as f64));
            let mut m = reference.mass_matrix(&q);
            let scale = armgen_runtime::compare::max_abs_of((0..n).map(|i| m[(i, i)]));
            if !m.iter().all(|x| x.is_finite()) || !scale.is_finite() {
                let k = (0..n).find(|&k| !m.row(k).iter().all(|x| x.is_finite())).unwrap_or(0);
                return Err(Error::robot(
                    path,
                    format!("joint \"{}\"", names.get(k).map_or("?", |s| s.as_str())),
                    "the mass matrix overflows (its row for this joint is not finite): the masses, inertias, \
                     lengths or armatures of what this joint moves are too large to compute with",
                    "give masses in kg, lengths in m and inertias in kg m² (docs/inputs.md lists the bounds)",
                ));
            }
            for k in (0..n).rev() {
                let d = m[(k, k)];
                if !d.is_finite() {
                    return Err(Error::robot(
                        path,
                        format!("joint \"{}\"", names[k]),
                        "the mass matrix factorisation overflows at this joint (its pivot is not finite)",
                        "give masses in kg, lengths in m and inertias in kg m² (docs/inputs.md lists the bounds)",
                    ));
                }
                if d <= 1e-12 * scale {
                    return Err(Error::robot(
                        path,
                        format!("joint \"{}\"", names[k]),
                        format!(
                            "the mass matrix is singular: what this joint moves has no inertia about its axis \
                             (pivot {d:.3e} against a largest diagonal entry {scale:.3e} kg m²)"
                        ),
                        "give the links it moves rotational inertia about the axis or a centre of mass off the \
                         axis (a point mass or thin rod on the axis has none), or make the joint fixed",
                    ));
                }
                for i in 0..k {
                    let l = m[(i, k)] / d;
                    for j in 0..=i {
                        let v = m[(j, k)];
                        m[(i, j)] -= l * v;
                        m[(j, i)] = m[(i, j)];
                    }
                }
            }
        }
        Ok(())
    }
}

/// A normalised axis, or an error naming the joint when it has zero length. Components below
/// [`ANGLE_SNAP`] of the length are noise of a coordinate axis (e.g. 1e-9 from CAD) and are set
/// to zero; [`unit_axis_exact`] keeps them.
pub fn unit_axis(path: &std::path::Path, joint: &str, xyz: [f64; 3]) -> Result<Vector3<f64>> {
    unit_axis_exact(path, joint, xyz)?;
    let a = without_overflow(Vector3::from(xyz));
    let n = a.norm();
    let a = a.map(|x| if x.abs() <= ANGLE_SNAP * n { 0.0 } else { x });
    Ok(a / a.norm())
}

/// `v` itself when its length is finite, else `v` divided by its largest component: the same
/// direction, with a length that can be computed (a finite vector such as `[1e200, 0, 0]` has a
/// direction although its squared length overflows). Front ends normalise directions and
/// quaternions through it.
pub fn without_overflow<const N: usize>(v: nalgebra::SVector<f64, N>) -> nalgebra::SVector<f64, N> {
    if v.norm().is_finite() {
        return v;
    }
    let big = armgen_runtime::compare::max_abs_of(v.iter());
    if big.is_finite() && big > 0.0 {
        v / big
    } else {
        v
    }
}

/// A normalised axis as written, or an error naming the joint when it is not finite or has zero
/// length.
pub fn unit_axis_exact(path: &std::path::Path, joint: &str, xyz: [f64; 3]) -> Result<Vector3<f64>> {
    let el = format!("joint \"{joint}\" <axis>");
    let shown = format!("[{}, {}, {}]", num(xyz[0]), num(xyz[1]), num(xyz[2]));
    if !xyz.iter().all(|x| x.is_finite()) {
        return Err(Error::robot(
            path,
            el,
            format!("axis {shown} is not three finite numbers"),
            "give three finite numbers",
        ));
    }
    let a = without_overflow(Vector3::from(xyz));
    let n = a.norm();
    if n < 1e-12 {
        return Err(Error::robot(
            path,
            el,
            format!("axis {shown} has zero length, so the joint has no direction"),
            "give a nonzero axis, e.g. xyz=\"0 0 1\" (armgen normalises it)",
        ));
    }
    Ok(a / n)
}

/// Tolerance of the inertia checks, relative to the largest principal moment: a principal
/// moment may be this much below zero, and a triangle inequality may fail by this much, before
/// the tensor is rejected. Real files print inertias with 6–9 significant digits, and CAD
/// exports of thin parts land a rounding error off the boundary (a rod's (I, I, 0) written as
/// (I, I, −1e-22)); a mistyped entry is off by far more.
pub const INERTIA_TOLERANCE: f64 = 1e-9;

/// The start of the triangle-inequality error's problem text.
const TRIANGLE: &str = "inertia violates the triangle inequality";

/// The problem text of a massless link with an inertia tensor.
const ZERO_MASS: &str = "zero mass with a nonzero inertia tensor";

fn check_inertia(path: &std::path::Path, el: &str, mass: f64, i: &Matrix3<f64>) -> Result<()> {
    let asym = (i - i.transpose()).abs().max();
    let scale = i.abs().max();
    if asym > 1e-12 * scale.max(1e-300) {
        return Err(Error::robot(path, el, "inertia tensor is not symmetric", "use ixy, ixz, iyz once each"));
    }
    if mass == 0.0 {
        if scale != 0.0 {
            return Err(Error::robot(
                path,
                el,
                ZERO_MASS,
                "give the link its mass, or drop the <inertial> (all zeros) of a massless frame link, or load the \
                 file anyway: --inertia accept takes the tensor as written, --inertia balance drops it (build.rs: \
                 Config::inertia)",
            ));
        }
        return Ok(());
    }
    let eig = i.symmetric_eigenvalues();
    let (a, b, c) = (eig[0], eig[1], eig[2]);
    let tol = INERTIA_TOLERANCE * a.max(b).max(c).max(0.0);
    // Semidefinite tensors (point masses, thin rods) are physical and appear in real URDFs.
    if a < -tol || b < -tol || c < -tol {
        return Err(Error::robot(
            path,
            el,
            format!("inertia tensor is not positive semidefinite (principal moments {a:.6e}, {b:.6e}, {c:.6e})"),
            "give the inertia tensor about the CoM (in the <inertial> origin frame): it must have nonnegative \
             principal moments, e.g. ixx, iyy, izz > 0 with small products",
        ));
    }
    if a + b < c - tol || a + c < b - tol || b + c < a - tol {
        return Err(Error::robot(
            path,
            el,
            format!("{TRIANGLE} (principal moments {a:.6e}, {b:.6e}, {c:.6e})"),
            "each principal moment must be at most the sum of the other two (a rigid body's inertia always is); \
             check for a mistyped or mis-scaled entry, or load the file anyway: --inertia balance raises the two \
             smaller moments to the nearest valid inertia, --inertia accept takes it as written (build.rs: \
             Config::inertia)",
        ));
    }
    Ok(())
}
