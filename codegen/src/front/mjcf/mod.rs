//! MJCF front end: MuJoCo model files (`.xml` with a `<mujoco>` root, e.g. the MuJoCo
//! Menagerie arms) → [`Description`].
//!
//! Supported: `<compiler angle eulerseq autolimits inertiafromgeom inertiagrouprange>` (MJCF's
//! default angle unit is **degrees**), `<option gravity>` (and `<flag gravity="disable">`),
//! `<default>` classes with nesting, `class` and `childclass`, `<include file>` (resolved
//! relative to the including file; at most [`MAX_INCLUDE_DEPTH`] deep, no cycles, every file
//! counted against [`LoadOptions::max_input_bytes`]), `<body>` trees (also inside `<frame>`) with
//! `pos` and every orientation form (`quat` w x y z, `axisangle`, `euler` with `eulerseq`,
//! `xyaxes`, `zaxis`), bodies without joints welded to their parent (a fixed joint),
//! `<joint type="hinge|slide">` with `pos`, `axis`, `range`, `limited`, `ref`, `armature`,
//! `damping`, `frictionloss`, `actuatorfrcrange`, several joints in one body,
//! `<inertial pos quat mass diaginertia|fullinertia>`, and inertia from the primitive geoms
//! (sphere, capsule, cylinder, ellipsoid, box, with `size` or `fromto`, `mass` or `density`) as
//! MuJoCo computes it.
//!
//! Semantics, exactly as MuJoCo's:
//! - **Joint coordinates are MuJoCo's `qpos`.** MuJoCo turns a hinge by `qpos − ref` about its
//!   axis through its `pos` (a slide moves by `qpos − ref`), so the body is as written at
//!   `qpos = ref` (`qpos0`). Here the joint origin carries the constant `−ref` part, so the
//!   generated `q` is `qpos` and the limits are `range` as written.
//! - **Several joints in one body** act in sequence, each about its own `pos` and axis in the
//!   body frame as moved by the joints before it. They become a chain of massless links named
//!   `<body>/<joint>` (one per joint but the last), ending in the body's link.
//! - **URDF frames**: a body's link frame is its frame moved to the `pos` of its last joint
//!   (URDF's joint frame = child link frame); its inertia and its children are re-expressed
//!   there. The dynamics are unchanged.
//! - **Drive train**: `armature` → [`Drive::armature`], `damping` → [`Drive::viscous`],
//!   `frictionloss` → [`Drive::coulomb`]. MuJoCo treats `frictionloss` as a dry-friction
//!   constraint solved with the contacts; the model here is the smooth `tanh` of
//!   [`crate::desc::Drive`], so the two agree only away from zero velocity.
//! - **Effort limits** from the joint's `actuatorfrcrange` when it is limited, otherwise from the
//!   actuators that drive the joint (`forcerange` × `gear`, summed over the actuators); actuator
//!   dynamics, gains and control ranges are ignored.
//! - Ignored with a warning: `<equality>` constraints, `<tendon>`s, joint `stiffness` (springs),
//!   body `gravcomp`. Ignored silently: visual, collision and contact data, sites, cameras,
//!   lights, sensors, assets, keyframes, solver options.
//! - Refused with an error naming the element: `free` and `ball` joints (and `<freejoint>`),
//!   mesh, plane, height-field and SDF geoms when the body's inertia must come from its geoms
//!   (give the body an `<inertial>`), `shellinertia`, `<attach>`, `<replicate>`, `<composite>`,
//!   `<flexcomp>`, and the compiler's `settotalmass`, `boundmass`, `boundinertia`,
//!   `balanceinertia`.
//!
//! Errors carry the file (the included file where the element is), line:column, the element
//! and a fix.
//!
//! Layout: this module parses ([`parse_with`]) and builds the description (the element tree's
//! types, `Builder::build`, `<compiler>`); `include` reads the files and splices the includes,
//! `defaults` resolves classes, `attrs` reads attribute values, `orientation` the rotations,
//! `bodies` the body tree, joints and actuators, `inertia` the inertials and geoms. The
//! description lists the included files it was read from ([`Description::included`]).

use crate::desc::{Description, Drive, JointDesc, JointKind, Limits, LinkDesc, Snapper, ANGLE_SNAP, SNAP_REPORT_FLOOR};
use crate::error::{Error, LineIndex, Location, Result};
use crate::front::LoadOptions;
use nalgebra::{Matrix3, Rotation3, Unit, UnitQuaternion, Vector3};
use roxmltree::{Document, Node, ParsingOptions};
use std::collections::{HashMap, HashSet};
use std::f64::consts::PI;
use std::path::{Path, PathBuf};

mod attrs;
mod bodies;
mod defaults;
mod include;
mod inertia;
mod orientation;
mod schema;

use include::{robot_err, Loader};

/// Deepest element nesting accepted, includes spliced in (a chain of n bodies nests about n + 2
/// deep; the default DOF limit is far below this).
pub const MAX_DEPTH: usize = 256;
/// Deepest chain of `<include>`s accepted.
pub const MAX_INCLUDE_DEPTH: usize = 8;
/// Most files (the model and its includes) read for one model.
pub const MAX_FILES: usize = 64;
/// Largest number of XML nodes accepted per file (bounds memory on hostile input).
pub const MAX_NODES: u32 = 2_000_000;

/// True when `text` is XML whose root element is `<mujoco>` (an MJCF model) rather than, e.g.,
/// a URDF `<robot>`: looks past the XML declaration, comments and a doctype only.
pub fn looks_like_mjcf(text: &str) -> bool {
    let mut rest = text.trim_start_matches('\u{feff}');
    loop {
        rest = rest.trim_start();
        let skip_to = |s: &str, end: &str| s.find(end).map(|i| i + end.len());
        let next = if rest.starts_with("<?") {
            skip_to(rest, "?>")
        } else if rest.starts_with("<!--") {
            skip_to(rest, "-->")
        } else if rest.starts_with("<!") {
            let doctype = rest.get(..9).is_some_and(|d| d.eq_ignore_ascii_case("<!doctype"));
            if doctype && rest[9..].trim_start().starts_with("mujoco") {
                // (refused when parsed, with the MJCF message)
                return true;
            }
            // Past the declaration's internal subset `[...]`, whose entities may hold '>'.
            let mut depth = 0usize;
            rest.char_indices()
                .find(|&(_, c)| {
                    match c {
                        '[' => depth += 1,
                        ']' => depth = depth.saturating_sub(1),
                        _ => {}
                    }
                    c == '>' && depth == 0
                })
                .map(|(i, _)| i + 1)
        } else {
            let tail = rest.strip_prefix("<mujoco");
            return tail
                .is_some_and(|t| t.is_empty() || t.starts_with(|c: char| c.is_whitespace() || c == '>' || c == '/'));
        };
        match next {
            Some(i) => rest = &rest[i..],
            None => return false,
        }
    }
}

/// Parses MJCF text with the default [`LoadOptions`] ([`parse_with`]).
pub fn parse(path: &Path, text: &str) -> Result<Description> {
    parse_with(path, text, &LoadOptions::default())
}

/// Parses MJCF text. `path` is used in messages, recorded as the source and is where `<include
/// file>`s are resolved from (they are read from disk). The returned description has passed
/// [`Description::validate`], the size limit of `opts` and the tree checks.
pub fn parse_with(path: &Path, text: &str, opts: &LoadOptions) -> Result<Description> {
    let mut loader = Loader { opts, files: Vec::new(), used: text.len() as u64, stack: Vec::new() };
    loader.files.push(Source { path: path.to_path_buf(), text: text.to_string() });
    let root = loader.load(0, 0, 1)?;
    let files = loader.files;
    let mut b = Builder::new(&files, opts.exact);
    let mut desc = b.build(&root)?;
    let places = std::mem::take(&mut b.places);
    let locate = |e: Error| -> Error {
        let Some(&at) = e.element().and_then(|el| places.get(el)) else { return e };
        relocate(e, &files, at)
    };
    crate::front::check_size(&desc, opts)?;
    if let Some(w) = desc.snapped.warning(path) {
        desc.warnings.push(w);
    }
    desc.warnings.extend(desc.fixed_inertia_warnings());
    desc.drop_unbounded_limits();
    desc.apply_inertia_policy(opts.inertia);
    desc.validate().map_err(locate)?;
    crate::model::Model::from_description(&desc).map_err(locate)?;
    desc.check_mass_matrix().map_err(locate)?;
    Ok(desc)
}

/// Every file a model at `path` reads: the model and, in the order met, the files its
/// `<include>`s name (directly or through other includes). For build scripts, which print a
/// `cargo:rerun-if-changed` line for each input.
pub fn files(path: &Path, opts: &LoadOptions) -> Result<Vec<PathBuf>> {
    let text = crate::front::read_input_limited(path, "robot file", opts.max_input_bytes)?;
    let mut loader = Loader { opts, files: Vec::new(), used: text.len() as u64, stack: Vec::new() };
    loader.files.push(Source { path: path.to_path_buf(), text });
    loader.load(0, 0, 1)?;
    Ok(loader.files.into_iter().map(|f| f.path).collect())
}

/// An error about an element found at `at`: its file and position (the description checks name
/// the model file; an element may sit in an included one).
fn relocate(e: Error, files: &[Source], at: Pos) -> Error {
    match e {
        Error::Robot { location: None, element, problem, fix, .. } => {
            let f = &files[at.file];
            Error::Robot {
                path: f.path.clone(),
                location: Some(LineIndex::new(&f.text).locate(at.offset)),
                element,
                problem,
                fix,
            }
        }
        e => e,
    }
}

// ---------------------------------------------------------------------------------------------
// Reading: XML files → one owned element tree with the includes spliced in.

struct Source {
    path: PathBuf,
    text: String,
}

/// Where something is: file index and byte offset.
#[derive(Clone, Copy, Debug)]
struct Pos {
    file: usize,
    offset: usize,
}

#[derive(Debug)]
struct Attr {
    name: String,
    value: String,
    at: Pos,
}

#[derive(Debug)]
struct El {
    tag: String,
    attrs: Vec<Attr>,
    children: Vec<El>,
    at: Pos,
}

impl El {
    fn attr(&self, name: &str) -> Option<&Attr> {
        self.attrs.iter().find(|a| a.name == name)
    }
    fn value(&self, name: &str) -> Option<&str> {
        self.attr(name).map(|a| a.value.as_str())
    }
    fn elements<'a>(&'a self, tag: &'a str) -> impl Iterator<Item = &'a El> + 'a {
        self.children.iter().filter(move |c| c.tag == tag)
    }
}

// ---------------------------------------------------------------------------------------------
// Building: the element tree → Description.

#[derive(Clone, Copy)]
struct Pose {
    r: Matrix3<f64>,
    p: Vector3<f64>,
}

impl Pose {
    fn identity() -> Pose {
        Pose { r: Matrix3::identity(), p: Vector3::zeros() }
    }
    fn new(r: Matrix3<f64>, p: Vector3<f64>) -> Pose {
        Pose { r, p }
    }
    fn trans(p: Vector3<f64>) -> Pose {
        Pose { r: Matrix3::identity(), p }
    }
    fn then(&self, o: &Pose) -> Pose {
        Pose { r: self.r * o.r, p: self.r * o.p + self.p }
    }
}

#[derive(Clone, Copy, PartialEq)]
enum FromGeom {
    False,
    True,
    Auto,
}

/// A default class: its parent and the attributes it sets, by element tag.
struct Class<'e> {
    parent: Option<String>,
    elems: HashMap<&'e str, Vec<&'e Attr>>,
    at: Pos,
}

/// An element with its resolved default class.
#[derive(Clone, Copy)]
struct Item<'e> {
    el: &'e El,
    class: &'e str,
}

struct JointSpec {
    name: String,
    slide: bool,
    pos: Vector3<f64>,
    axis: Vector3<f64>,
    reference: f64,
    limits: Limits,
    drive: Drive,
}

struct Builder<'e> {
    files: &'e [Source],
    snap: Snapper,
    degrees: bool,
    eulerseq: [u8; 3],
    autolimits: bool,
    from_geom: FromGeom,
    groups: (i64, i64),
    classes: HashMap<String, Class<'e>>,
    links: Vec<LinkDesc>,
    joints: Vec<JointDesc>,
    warnings: Vec<String>,
    /// Where each element that the description names is (`body "b"`, `joint "j"`, `link "l"`).
    places: HashMap<String, Pos>,
    body_names: HashSet<String>,
    link_names: HashSet<String>,
    joint_names: HashSet<String>,
    /// Effort limits from actuators, by joint name.
    actuator_effort: HashMap<String, f64>,
    bodies: usize,
    /// Attributes ignored with a warning: (what, element, where); one warning per kind.
    ignored: Vec<(&'static str, String, Pos)>,
}

fn is_angle_free_joint(t: &str) -> bool {
    t == "slide"
}

impl<'e> Builder<'e> {
    fn new(files: &'e [Source], exact: bool) -> Self {
        Builder {
            files,
            snap: Snapper::new(exact),
            degrees: true,
            eulerseq: *b"xyz",
            autolimits: true,
            from_geom: FromGeom::Auto,
            groups: (0, 5),
            classes: HashMap::new(),
            links: Vec::new(),
            joints: Vec::new(),
            warnings: Vec::new(),
            places: HashMap::new(),
            body_names: HashSet::new(),
            link_names: HashSet::new(),
            joint_names: HashSet::new(),
            actuator_effort: HashMap::new(),
            bodies: 0,
            ignored: Vec::new(),
        }
    }

    fn path(&self, at: Pos) -> &'e Path {
        &self.files[at.file].path
    }

    fn err(&self, at: Pos, element: impl Into<String>, problem: impl Into<String>, fix: impl Into<String>) -> Error {
        robot_err(
            self.path(at),
            Some(LineIndex::new(&self.files[at.file].text).locate(at.offset)),
            element,
            problem,
            fix,
        )
    }

    fn warn(&mut self, at: Pos, text: String) {
        let loc = LineIndex::new(&self.files[at.file].text).locate(at.offset);
        self.warnings.push(format!("{}:{}:{}: {text}", self.path(at).display(), loc.line, loc.column));
    }

    fn build(&mut self, root: &'e El) -> Result<Description> {
        self.check_names(root)?;
        for c in root.elements("compiler") {
            self.compiler(c)?;
        }
        let mut gravity = Vector3::new(0.0, 0.0, -9.81);
        for o in root.elements("option") {
            if let Some(a) = o.attr("gravity") {
                gravity = Vector3::from_column_slice(&self.numbers(a, "<option>", 3)?);
            }
            for f in o.elements("flag") {
                if f.value("gravity") == Some("disable") {
                    gravity = Vector3::zeros();
                }
            }
        }
        self.classes.insert("main".into(), Class { parent: None, elems: HashMap::new(), at: root.at });
        for d in root.elements("default") {
            self.defaults(d, None)?;
        }
        for a in root.elements("actuator") {
            self.actuators(a)?;
        }
        if let Some(a) = root.elements("actuator").find(|a| !a.children.is_empty()) {
            self.warn(a.at, "<actuator>: actuators are ignored but for their force ranges (forcerange × gear), which become the effort limits of joints without actuatorfrcrange".into());
        }
        for (tag, what) in [("equality", "equality constraints"), ("tendon", "tendons")] {
            if let Some(e) = root.elements(tag).find(|e| !e.children.is_empty()) {
                self.warn(e.at, format!("<{tag}>: {what} are ignored (the model is the kinematic tree alone)"));
            }
        }
        let name = match root.value("model") {
            Some(m) if !m.trim().is_empty() => m.to_string(),
            _ => self.files[0].path.file_stem().and_then(|s| s.to_str()).unwrap_or("robot").to_string(),
        };
        self.links.push(LinkDesc { name: "world".into(), mass: 0.0, com: Vector3::zeros(), inertia: Matrix3::zeros() });
        self.link_names.insert("world".into());
        self.body_names.insert("world".into());
        for w in root.elements("worldbody") {
            self.children(w, 0, Pose::identity(), Pose::identity(), None, true)?;
        }
        // One warning per kind of ignored attribute (locating each would cost a scan per element).
        let mut kinds: Vec<&'static str> = self.ignored.iter().map(|i| i.0).collect();
        kinds.sort_unstable();
        kinds.dedup();
        for kind in kinds {
            let all: Vec<&(&str, String, Pos)> = self.ignored.iter().filter(|i| i.0 == kind).collect();
            const SHOWN: usize = 6;
            let mut names = all.iter().take(SHOWN).map(|i| i.1.as_str()).collect::<Vec<_>>().join(", ");
            if all.len() > SHOWN {
                names.push_str(&format!(" and {} more", all.len() - SHOWN));
            }
            let at = all[0].2;
            self.warn(at, format!("{names}: {kind}"));
        }
        for a in root.elements("actuator").flat_map(|a| a.children.iter()) {
            let Some(j) = a.attr("joint") else { continue };
            if !self.joint_names.contains(&j.value) {
                let mut known: Vec<&str> = self.joint_names.iter().map(String::as_str).collect();
                known.sort_unstable();
                return Err(self.err(
                    j.at,
                    format!("<{}>", a.tag),
                    format!("joint=\"{}\" names no joint of the model (MuJoCo refuses it too)", j.value),
                    format!("name one of the joints: {}", known.join(", ")),
                ));
            }
        }
        if self.joints.is_empty() {
            return Err(self.err(
                root.at,
                "<worldbody>",
                "the model has no body",
                "add <body> elements with joints to <worldbody>",
            ));
        }
        Ok(Description {
            name,
            source: self.files[0].path.clone(),
            links: std::mem::take(&mut self.links),
            joints: std::mem::take(&mut self.joints),
            gravity,
            warnings: std::mem::take(&mut self.warnings),
            snapped: std::mem::take(&mut self.snap.record),
            drive_source: None,
            inertia_policy: Default::default(),
            included: self.files[1..].iter().fold(Vec::new(), |mut v, f| {
                if !v.contains(&f.path) {
                    v.push(f.path.clone());
                }
                v
            }),
        })
    }

    fn compiler(&mut self, c: &'e El) -> Result<()> {
        for a in &c.attrs {
            let bad = |allowed: &str| {
                self.err(
                    a.at,
                    "<compiler>",
                    format!("{}=\"{}\" is not one of {allowed}", a.name, a.value),
                    format!("write {}=\"{}\"", a.name, allowed.split(' ').next().unwrap_or("")),
                )
            };
            match a.name.as_str() {
                "angle" => {
                    self.degrees = match a.value.as_str() {
                        "degree" => true,
                        "radian" => false,
                        _ => return Err(bad("radian degree")),
                    }
                }
                "autolimits" => self.autolimits = self.boolean(a, "<compiler>")?,
                "inertiafromgeom" => {
                    self.from_geom = match a.value.as_str() {
                        "true" => FromGeom::True,
                        "false" => FromGeom::False,
                        "auto" => FromGeom::Auto,
                        _ => return Err(bad("auto true false")),
                    }
                }
                "eulerseq" => {
                    let s = a.value.as_bytes();
                    if s.len() != 3 || !s.iter().all(|c| b"xyzXYZ".contains(c)) {
                        return Err(self.err(
                            a.at,
                            "<compiler>",
                            format!("eulerseq=\"{}\" is not three of x, y, z, X, Y, Z", a.value),
                            "write e.g. eulerseq=\"xyz\" (lower case: axes that move with the frame)",
                        ));
                    }
                    self.eulerseq = [s[0], s[1], s[2]];
                }
                "inertiagrouprange" => {
                    let g = self.numbers(a, "<compiler>", 2)?;
                    self.groups = (g[0] as i64, g[1] as i64);
                }
                "settotalmass" | "boundmass" | "boundinertia" | "balanceinertia" => {
                    let default_off = matches!(a.value.trim(), "-1" | "0" | "false");
                    if !default_off {
                        return Err(self.err(a.at, "<compiler>", format!("{}=\"{}\" is not supported: armgen does not change masses and inertias", a.name, a.value), "remove the attribute and write the final inertias in <inertial> elements (MuJoCo's compiled model, mj_saveLastXML, has them)"));
                    }
                }
                _ => {}
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::inertia::primitive;
    use super::orientation::z_to;
    use super::*;

    #[test]
    fn sniffs_the_root_element() {
        assert!(looks_like_mjcf("<?xml version=\"1.0\"?>\n<!-- c -->\n<mujoco model=\"a\"/>"));
        assert!(looks_like_mjcf("<mujoco>"));
        assert!(!looks_like_mjcf("<robot name=\"a\"/>"));
        assert!(!looks_like_mjcf("<mujocox/>"));
        assert!(!looks_like_mjcf("<!-- unterminated"));
    }

    #[test]
    fn capsule_volume_and_inertia_are_a_cylinder_plus_a_sphere() {
        // Half-length 0: a sphere.
        let (v, i) = primitive("capsule", [0.3, 0.0, 0.0]);
        let (vs, is) = primitive("sphere", [0.3, 0.0, 0.0]);
        assert!((v - vs).abs() < 1e-15 && (i - is).norm() < 1e-15);
        // Radius → 0: a thin rod of length h, I = h²/12 per unit mass.
        let (_, i) = primitive("capsule", [1e-6, 0.5, 0.0]);
        assert!((i.x - 1.0 / 12.0).abs() < 1e-5, "{i}");
    }

    #[test]
    fn z_to_maps_z_onto_the_direction() {
        for v in [
            Vector3::new(1.0, 2.0, 3.0),
            Vector3::new(0.0, 0.0, -2.0),
            Vector3::new(0.0, 0.0, 5.0),
            Vector3::new(-1.0, 0.0, 0.0),
        ] {
            let r = z_to(&v);
            assert!((r * Vector3::z() - v.normalize()).norm() < 1e-12);
            assert!((r.determinant() - 1.0).abs() < 1e-12);
        }
    }
}
