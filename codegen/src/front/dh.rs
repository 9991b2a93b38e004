//! Denavit–Hartenberg front end: a small TOML format (documented in docs/inputs.md, "DH tables"), standard or
//! modified (Craig) convention, turned into a URDF-like [`Description`].
//!
//! * Modified: `T_i = Rx(α_{i−1}) Dx(a_{i−1}) Rz(θ_i) Dz(d_i)`; the row holds α_{i−1}, a_{i−1},
//!   d_i, θ_i. Joint i's origin is the whole constant part and its axis is z; link i's frame is
//!   DH frame i.
//! * Standard: `T_i = Rz(θ_i) Dz(d_i) Dx(a_i) Rx(α_i)`. The joint motion comes first, so the
//!   description's link i frame is the frame right after joint i's motion (`F_{i−1} Rz(q_i)`); the
//!   constant part `Rz(θ_off) Dz(d) Dx(a) Rx(α)` of row i becomes the origin of joint i+1, and link
//!   i's CoM and inertia (given in DH frame i) are re-expressed in that frame.
//!
//! Errors carry line and column: the text is read three times — as plain TOML (syntax errors),
//! leniently with spans (where each row and key is), and into the typed schema below (serde
//! with `deny_unknown_fields`, the single definition of the format) — and serde's messages are
//! translated to name the row and key and say how to fix them.

use crate::desc::{Description, Drive, JointDesc, JointKind, Limits, LinkDesc, Snapper};
use crate::error::{Error, Location, Result};
use crate::front::LoadOptions;
use nalgebra::{Matrix3, Vector3};
use serde::Deserialize;
use std::collections::{BTreeMap, HashMap};
use std::path::Path;
use toml::Spanned;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Table {
    name: String,
    convention: String,
    gravity: Option<[f64; 3]>,
    base: Option<String>,
    link: Vec<Row>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Row {
    name: String,
    joint: String,
    #[serde(rename = "type")]
    kind: String,
    a: f64,
    alpha: f64,
    d: f64,
    theta: f64,
    mass: f64,
    com: [f64; 3],
    inertia: Inertia,
    effort: Option<f64>,
    velocity: Option<f64>,
    lower: Option<f64>,
    upper: Option<f64>,
    armature: Option<f64>,
    viscous: Option<f64>,
    coulomb: Option<f64>,
    offset: Option<f64>,
    velocity_scale: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Inertia {
    ixx: f64,
    iyy: f64,
    izz: f64,
    #[serde(default)]
    ixy: f64,
    #[serde(default)]
    ixz: f64,
    #[serde(default)]
    iyz: f64,
}

/// Rotations about x and z, exact for angles within [`crate::desc::ANGLE_SNAP`] of a multiple of
/// π/2 unless the snapper is exact.
fn rx(snap: &mut Snapper, element: &str, a: f64) -> Matrix3<f64> {
    let (s, c) = snap.sin_cos(element, a);
    Matrix3::new(1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c)
}
fn rz(snap: &mut Snapper, element: &str, a: f64) -> Matrix3<f64> {
    let (s, c) = snap.sin_cos(element, a);
    Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
}

/// Parses a DH table with the default [`LoadOptions`] ([`parse_with`]).
pub fn parse(path: &Path, text: &str) -> Result<Description> {
    parse_with(path, text, &LoadOptions::default())
}

/// Parses a DH table. The returned description has passed [`Description::validate`] and the
/// size limit of `opts`.
pub fn parse_with(path: &Path, text: &str, opts: &LoadOptions) -> Result<Description> {
    let src = Source { path, text, skeleton: Skeleton::default() };
    if let Err(e) = toml::from_str::<toml::Table>(text) {
        let problem = format!("not well-formed: {}", e.message());
        return Err(Error::robot(path, "TOML", problem, "correct the TOML syntax at this position (toml.io)")
            .at(src.offset(e.span().map(|s| s.start))));
    }
    let src = Source { skeleton: toml::from_str(text).unwrap_or_default(), ..src };
    let table: Table = toml::from_str(text).map_err(|e| src.translate(&e))?;
    let modified = match table.convention.as_str() {
        "modified" | "craig" => true,
        "standard" => false,
        other => {
            return Err(src.top_error(
                "convention",
                format!("unknown DH convention \"{other}\""),
                "use convention = \"modified\" (Craig: alpha_{i-1}, a_{i-1}, d_i, theta_i) or \"standard\"",
            ))
        }
    };
    if table.link.is_empty() {
        return Err(src.top_error("link", "the table has no rows", "add one [[link]] per joint"));
    }
    if let Some(g) = table.gravity.filter(|g| !g.iter().all(|x| x.is_finite())) {
        return Err(src.top_error("gravity", format!("gravity {g:?} is not finite"), "give three finite numbers"));
    }
    let base = table.base.clone().unwrap_or_else(|| "base_link".into());
    let mut link_rows: HashMap<&str, usize> = HashMap::new();
    let mut joint_rows: HashMap<&str, usize> = HashMap::new();
    for (i, row) in table.link.iter().enumerate() {
        src.check_row(i, row)?;
        let first = if row.name == base { Some(None) } else { link_rows.insert(&row.name, i).map(Some) };
        if let Some(first) = first {
            let where_ = first.map_or("the base link (key \"base\")".to_string(), |f| format!("row #{}", f + 1));
            return Err(src.row_error(
                i,
                Some("name"),
                format!("duplicate link name \"{}\", also {where_}", row.name),
                "give every link a unique name",
            ));
        }
        if let Some(f) = joint_rows.insert(&row.joint, i) {
            return Err(src.row_error(
                i,
                Some("joint"),
                format!("duplicate joint name \"{}\", also row #{}", row.joint, f + 1),
                "give every joint a unique name",
            ));
        }
    }
    let mut desc = build(path, table, modified, base, opts.exact)?;
    crate::front::check_size(&desc, opts)?;
    if let Some(w) = desc.snapped.warning(path) {
        desc.warnings.push(w);
    }
    desc.drop_unbounded_limits();
    desc.apply_inertia_policy(opts.inertia);
    desc.validate().map_err(|e| {
        // Errors about link i (link 0 is the base) concern the inertial numbers of row i.
        let row =
            e.element().and_then(|el| desc.links.iter().skip(1).position(|l| el == format!("link \"{}\"", l.name)));
        match (row, e) {
            (Some(i), Error::Robot { problem, fix, .. }) => src.row_error(i, Some("inertia"), problem, fix),
            (_, e) => {
                let joint =
                    e.element().and_then(|el| desc.joints.iter().position(|j| el == format!("joint \"{}\"", j.name)));
                let loc = joint.and_then(|r| src.row_location(r, None));
                e.at(loc)
            }
        }
    })?;

    Ok(desc)
}

fn build(path: &Path, table: Table, modified: bool, base: String, exact: bool) -> Result<Description> {
    let mut snap = Snapper::new(exact);
    let mut links = vec![LinkDesc { name: base, mass: 0.0, com: Vector3::zeros(), inertia: Matrix3::zeros() }];
    let mut joints = Vec::new();
    // Constant part of the previous standard-DH row, carried to the next joint's origin.
    let mut carry = (Matrix3::identity(), Vector3::zeros());
    for (i, row) in table.link.iter().enumerate() {
        let kind = joint_kind(&row.kind).unwrap_or(JointKind::Revolute); // checked by check_row
        let inertia_dh = Matrix3::new(
            row.inertia.ixx,
            row.inertia.ixy,
            row.inertia.ixz,
            row.inertia.ixy,
            row.inertia.iyy,
            row.inertia.iyz,
            row.inertia.ixz,
            row.inertia.iyz,
            row.inertia.izz,
        );
        let com_dh = Vector3::from(row.com);
        let el = format!("joint \"{}\"", row.joint);
        let (rotation, translation, com, inertia) = if modified {
            // Rx(α) Dx(a) Rz(θ) Dz(d): rotation Rx(α)Rz(θ), origin Rx(α)(a,0,0) + Rx(α)Rz(θ)(0,0,d).
            let r = rx(&mut snap, &el, row.alpha) * rz(&mut snap, &el, row.theta);
            let p = Vector3::new(row.a, 0.0, 0.0) + r * Vector3::new(0.0, 0.0, row.d);
            (r, p, com_dh, inertia_dh)
        } else {
            // This row's constant part C = Rz(θ) Dz(d) Dx(a) Rx(α) follows the motion.
            let rz_theta = rz(&mut snap, &el, row.theta);
            let rc = rz_theta * rx(&mut snap, &el, row.alpha);
            let pc = Vector3::new(0.0, 0.0, row.d) + rz_theta * Vector3::new(row.a, 0.0, 0.0);
            let (r, p) = std::mem::replace(&mut carry, (rc, pc));
            (r, p, rc * com_dh + pc, rc * inertia_dh * rc.transpose())
        };
        links.push(LinkDesc { name: row.name.clone(), mass: row.mass, com, inertia });
        joints.push(JointDesc {
            name: row.joint.clone(),
            kind,
            parent: i,
            child: i + 1,
            rotation,
            translation,
            axis: Vector3::z(),
            limits: Limits { effort: row.effort, velocity: row.velocity, lower: row.lower, upper: row.upper },
            drive: {
                let d = Drive::default();
                Drive {
                    armature: row.armature.unwrap_or(d.armature),
                    viscous: row.viscous.unwrap_or(d.viscous),
                    coulomb: row.coulomb.unwrap_or(d.coulomb),
                    offset: row.offset.unwrap_or(d.offset),
                    velocity_scale: row.velocity_scale.unwrap_or(d.velocity_scale),
                }
            },
        });
    }
    let gravity = Vector3::from(table.gravity.unwrap_or([0.0, 0.0, -9.81]));
    Ok(Description {
        name: table.name,
        source: path.into(),
        links,
        joints,
        gravity,
        warnings: Vec::new(),
        snapped: snap.record,
        drive_source: None,
        inertia_policy: Default::default(),
        included: Vec::new(),
    })
}

fn joint_kind(s: &str) -> Option<JointKind> {
    match s {
        "revolute" => Some(JointKind::Revolute),
        "continuous" => Some(JointKind::Continuous),
        "prismatic" => Some(JointKind::Prismatic),
        _ => None,
    }
}

const ROW_KEYS: &str = "name, joint, type, a, alpha, d, theta, mass, com and inertia \
                        (optional: effort, velocity, lower, upper; drive: armature, viscous, coulomb, offset, \
                        velocity_scale)";

type SpannedMap = BTreeMap<Spanned<String>, Spanned<toml::Value>>;

/// Where things are: the same text read leniently with spans (empty when even that fails).
#[derive(Deserialize, Default)]
struct Skeleton {
    #[serde(default)]
    link: Vec<Spanned<SpannedMap>>,
}

struct Source<'a> {
    path: &'a Path,
    text: &'a str,
    skeleton: Skeleton,
}

impl Source<'_> {
    fn offset(&self, offset: Option<usize>) -> Option<Location> {
        offset.map(|o| Location::of_offset(self.text, o))
    }

    /// The position of a top-level key (searched as `key =` at the start of a line).
    fn top_location(&self, key: &str) -> Option<Location> {
        let mut offset = 0;
        for line in self.text.split_inclusive('\n') {
            let t = line.trim_start();
            if t.strip_prefix(key).is_some_and(|r| r.trim_start().starts_with('=')) {
                return self.offset(Some(offset + line.len() - t.len()));
            }
            offset += line.len();
        }
        None
    }

    /// The key of the `key = value` line holding byte `offset` (for top-level errors).
    fn top_key_at(&self, offset: usize) -> Option<String> {
        let start = self.text.get(..offset)?.rfind('\n').map_or(0, |i| i + 1);
        let line = self.text.get(start..)?.lines().next()?;
        let (key, _) = line.split_once('=')?;
        let key = key.trim();
        (!key.is_empty() && key.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-'))
            .then(|| key.to_string())
    }

    fn row_name(&self, i: usize) -> String {
        let name = self.skeleton.link.get(i).and_then(|r| {
            r.get_ref()
                .iter()
                .find(|(k, _)| k.get_ref() == "name")
                .and_then(|(_, v)| v.get_ref().as_str().map(str::to_string))
        });
        match name {
            Some(n) => format!("[[link]] #{} (\"{n}\")", i + 1),
            None => format!("[[link]] #{}", i + 1),
        }
    }

    /// The row's position, or its key's value when `key` is given and present.
    fn row_location(&self, i: usize, key: Option<&str>) -> Option<Location> {
        let row = self.skeleton.link.get(i)?;
        let value =
            key.and_then(|k| row.get_ref().iter().find(|(rk, _)| rk.get_ref() == k)).map(|(_, v)| v.span().start);
        self.offset(Some(value.unwrap_or(row.span().start)))
    }

    fn row_error(&self, i: usize, key: Option<&str>, problem: impl Into<String>, fix: impl Into<String>) -> Error {
        let el = match key {
            Some(k) => format!("{} key \"{k}\"", self.row_name(i)),
            None => self.row_name(i),
        };
        Error::robot(self.path, el, problem, fix).at(self.row_location(i, key))
    }

    fn top_error(&self, key: &str, problem: impl Into<String>, fix: impl Into<String>) -> Error {
        let el = if key == "link" { "[[link]]".to_string() } else { format!("key \"{key}\"") };
        Error::robot(self.path, el, problem, fix).at(self.top_location(key))
    }

    /// Numbers, joint type and limits of row `i`.
    fn check_row(&self, i: usize, row: &Row) -> Result<()> {
        if joint_kind(&row.kind).is_none() {
            return Err(self.row_error(
                i,
                Some("type"),
                format!("unknown joint type \"{}\"", row.kind),
                "use type = \"revolute\", \"continuous\" or \"prismatic\" (a DH row is one moving joint)",
            ));
        }
        let inertia =
            [row.inertia.ixx, row.inertia.iyy, row.inertia.izz, row.inertia.ixy, row.inertia.ixz, row.inertia.iyz];
        let numbers: [(&str, &[f64]); 7] = [
            ("a", &[row.a]),
            ("alpha", &[row.alpha]),
            ("d", &[row.d]),
            ("theta", &[row.theta]),
            ("mass", &[row.mass]),
            ("com", &row.com),
            ("inertia", &inertia),
        ];
        let drive = [
            ("armature", row.armature),
            ("viscous", row.viscous),
            ("coulomb", row.coulomb),
            ("offset", row.offset),
            ("velocity_scale", row.velocity_scale),
        ];
        let optional = [("effort", row.effort), ("velocity", row.velocity), ("lower", row.lower), ("upper", row.upper)];
        for (key, values) in numbers
            .iter()
            .copied()
            .chain(optional.iter().chain(&drive).filter_map(|(k, v)| v.as_ref().map(|v| (*k, std::slice::from_ref(v)))))
        {
            if let Some(v) = values.iter().find(|v| !v.is_finite()) {
                return Err(self.row_error(
                    i,
                    Some(key),
                    format!("{key} contains {v}: not a finite number"),
                    "give finite numbers (TOML's nan and inf are not accepted)",
                ));
            }
        }
        for (key, v) in drive.iter().filter_map(|(k, v)| v.map(|v| (*k, v))) {
            if let Err((problem, fix)) = crate::desc::Drive::check_value(key, v) {
                return Err(self.row_error(i, Some(key), problem, fix));
            }
        }
        if row.mass < 0.0 {
            return Err(self.row_error(
                i,
                Some("mass"),
                format!("negative mass {} kg", row.mass),
                "give a mass > 0 kg",
            ));
        }
        for (key, v) in [("effort", row.effort), ("velocity", row.velocity)] {
            if let Some(v) = v.filter(|v| *v <= 0.0) {
                return Err(self.row_error(
                    i,
                    Some(key),
                    format!("{key} limit {} is not positive", crate::desc::num(v)),
                    format!("give {key} > 0, or leave it out for no limit"),
                ));
            }
        }
        if let (Some(lo), Some(hi)) = (row.lower, row.upper) {
            if lo >= hi {
                return Err(self.row_error(
                    i,
                    Some("lower"),
                    format!("lower limit {} is not below upper limit {}", crate::desc::num(lo), crate::desc::num(hi)),
                    "give lower < upper",
                ));
            }
        }
        if row.kind == "continuous" && (row.lower.is_some() || row.upper.is_some()) {
            return Err(self.row_error(
                i,
                Some("lower"),
                "a continuous joint has position limits",
                "drop lower/upper, or use type = \"revolute\"",
            ));
        }
        Ok(())
    }

    /// serde's message → an error naming the row and key, with the position.
    fn translate(&self, e: &toml::de::Error) -> Error {
        let offset = e.span().map(|s| s.start);
        let msg = e.message();
        let quoted = |prefix: &str| msg.strip_prefix(prefix).and_then(|r| r.split('`').next()).map(str::to_string);
        // Which row (if any) the span falls in: its header, or one of its keys or values.
        let row = offset.and_then(|o| {
            self.skeleton.link.iter().position(|r| {
                r.span().contains(&o) || r.get_ref().iter().any(|(k, v)| k.span().contains(&o) || v.span().contains(&o))
            })
        });
        let key_at = match row {
            Some(i) => offset.and_then(|o| {
                let keys = self.skeleton.link[i].get_ref().iter();
                keys.filter(|(k, v)| k.span().contains(&o) || v.span().contains(&o))
                    .map(|(k, _)| k.get_ref().clone())
                    .next()
            }),
            None => offset.and_then(|o| self.top_key_at(o)),
        };
        let (key, problem, fix) = if let Some(k) = quoted("missing field `") {
            let fix = if k.starts_with('i') && k.len() == 3 {
                "inertia = { ixx = .., iyy = .., izz = .. } (kg m², about the CoM; ixy, ixz, iyz default to 0)"
                    .to_string()
            } else if row.is_some() {
                format!("every [[link]] row needs {ROW_KEYS}")
            } else {
                "the table needs name, convention and [[link]] rows (see the section DH tables of docs/inputs.md)"
                    .to_string()
            };
            (Some(k.clone()), format!("missing key \"{k}\""), fix)
        } else if let Some(k) = quoted("unknown field `") {
            let allowed: Vec<&str> =
                msg.split("expected one of ").nth(1).unwrap_or("").split(", ").map(|s| s.trim_matches('`')).collect();
            let guess = allowed.iter().find(|a| close(a, &k));
            let fix = match guess {
                Some(g) => format!("did you mean \"{g}\"? allowed keys: {}", allowed.join(", ")),
                None => format!("remove it; allowed keys: {}", allowed.join(", ")),
            };
            (Some(k.clone()), format!("unknown key \"{k}\""), fix)
        } else if let Some(rest) = msg.strip_prefix("invalid length ") {
            let n = rest.split(',').next().unwrap_or("?");
            let k = key_at.clone().unwrap_or_else(|| "array".into());
            (key_at.clone(), format!("{k} has {n} numbers, expected 3"), format!("write {k} = [x, y, z]"))
        } else if let Some(rest) = msg.strip_prefix("invalid type: ") {
            let (found, expected) = rest.split_once(", expected ").unwrap_or((rest, "another type"));
            (
                key_at.clone(),
                format!("expected {expected}, found {found}"),
                "write the value in the type the DH format (docs/inputs.md) gives".to_string(),
            )
        } else {
            (key_at.clone(), msg.to_string(), "see the section DH tables of docs/inputs.md for the format".to_string())
        };
        let el = match (row, &key) {
            (Some(i), Some(k)) => format!("{} key \"{k}\"", self.row_name(i)),
            (Some(i), None) => self.row_name(i),
            (None, Some(k)) => format!("key \"{k}\""),
            (None, None) => "table".to_string(),
        };
        Error::robot(self.path, el, problem, fix).at(self.offset(offset))
    }
}

/// Edit distance at most 1 (short keys) or 2 (keys of 5 or more letters), for "did you mean".
fn close(a: &str, b: &str) -> bool {
    let (a, b): (Vec<char>, Vec<char>) = (a.chars().collect(), b.chars().collect());
    let limit = if a.len().min(b.len()) >= 5 { 2 } else { 1 };
    if a.len().abs_diff(b.len()) > limit {
        return false;
    }
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.iter().enumerate() {
        let mut cur = vec![i + 1; b.len() + 1];
        for (j, cb) in b.iter().enumerate() {
            cur[j + 1] = (prev[j] + usize::from(ca != cb)).min(prev[j + 1] + 1).min(cur[j] + 1);
        }
        prev = cur;
    }
    prev[b.len()] <= limit
}
