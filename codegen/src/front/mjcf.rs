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

use crate::desc::{Description, Drive, JointDesc, JointKind, Limits, LinkDesc, Snapper, ANGLE_SNAP, SNAP_REPORT_FLOOR};
use crate::error::{Error, LineIndex, Location, Result};
use crate::front::LoadOptions;
use nalgebra::{Matrix3, Rotation3, Unit, UnitQuaternion, Vector3};
use roxmltree::{Document, Node, ParsingOptions};
use std::collections::{HashMap, HashSet};
use std::f64::consts::PI;
use std::path::{Path, PathBuf};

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
            skip_to(rest, ">")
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

struct Loader<'o> {
    opts: &'o LoadOptions,
    files: Vec<Source>,
    /// Bytes read so far (all files).
    used: u64,
    /// The chain of files being included (canonical paths), for cycles.
    stack: Vec<PathBuf>,
}

fn robot_err(
    path: &Path,
    loc: Option<Location>,
    element: impl Into<String>,
    problem: impl Into<String>,
    fix: impl Into<String>,
) -> Error {
    Error::robot(path, element, problem, fix).at(loc)
}

impl Loader<'_> {
    /// Parses file `file` (already in `files`) and returns its root element, includes spliced.
    fn load(&mut self, file: usize, include_depth: usize, depth: usize) -> Result<El> {
        let canonical = std::fs::canonicalize(&self.files[file].path).unwrap_or_else(|_| self.files[file].path.clone());
        self.stack.push(canonical);
        // The text is moved out while its document borrows it (put back below).
        let text = std::mem::take(&mut self.files[file].text);
        let result = (|| {
            let xml = ParsingOptions { allow_dtd: false, nodes_limit: MAX_NODES, ..ParsingOptions::default() };
            let doc = Document::parse_with_options(&text, xml).map_err(|e| xml_error(&self.files[file].path, e))?;
            let root = doc.root_element();
            if root.tag_name().name() != "mujoco" {
                let tag = root.tag_name().name();
                let (problem, fix) = if tag == "robot" && include_depth == 0 {
                    (
                        "the root element is <robot>: this is a URDF, not an MJCF model".to_string(),
                        "name URDF files .urdf (an .xml file is read as MJCF when its root is <mujoco>)",
                    )
                } else {
                    (
                        format!("the root element is <{tag}>, not <mujoco>: this is not an MJCF model"),
                        "an MJCF file (and every file it includes) has one <mujoco> root element",
                    )
                };
                return Err(Error::robot(&self.files[file].path, format!("<{tag}>"), problem, fix)
                    .at(Some(LineIndex::new(&text).locate(root.range().start))));
            }
            self.convert(root, file, depth, include_depth, &text)
        })();
        self.files[file].text = text;
        self.stack.pop();
        result
    }

    fn convert(&mut self, node: Node, file: usize, depth: usize, include_depth: usize, text: &str) -> Result<El> {
        let at = Pos { file, offset: node.range().start };
        let tag = node.tag_name().name().to_string();
        if depth > MAX_DEPTH {
            return Err(Error::robot(
                &self.files[file].path,
                format!("<{tag}>"),
                format!("elements nested more than {MAX_DEPTH} deep"),
                "an arm's body tree nests one level per body; remove the deep nesting",
            )
            .at(Some(LineIndex::new(text).locate(at.offset))));
        }
        let attrs = node
            .attributes()
            .map(|a| Attr {
                name: a.name().to_string(),
                value: a.value().to_string(),
                at: Pos { file, offset: a.range_value().start },
            })
            .collect();
        let mut children = Vec::new();
        for c in node.children().filter(|n| n.is_element()) {
            if c.tag_name().name() == "include" {
                children.extend(self.include(c, file, depth, include_depth, text)?);
            } else {
                children.push(self.convert(c, file, depth + 1, include_depth, text)?);
            }
        }
        Ok(El { tag, attrs, children, at })
    }

    /// The children of the `<mujoco>` root of the file an `<include>` names.
    fn include(&mut self, node: Node, file: usize, depth: usize, include_depth: usize, text: &str) -> Result<Vec<El>> {
        let here = |offset: usize| Some(LineIndex::new(text).locate(offset));
        let path = self.files[file].path.clone();
        let Some(name) = node.attribute("file") else {
            return Err(robot_err(
                &path,
                here(node.range().start),
                "<include>",
                "<include> has no file attribute",
                "write <include file=\"other.xml\"/> (relative to this file)",
            ));
        };
        let at = here(node.attribute_node("file").map_or(node.range().start, |a| a.range_value().start));
        let el = format!("<include file=\"{name}\">");
        if include_depth + 1 > MAX_INCLUDE_DEPTH {
            return Err(robot_err(
                &path,
                at,
                el,
                format!("includes nested more than {MAX_INCLUDE_DEPTH} deep"),
                "include the files from fewer levels",
            ));
        }
        if self.files.len() >= MAX_FILES {
            return Err(robot_err(
                &path,
                at,
                el,
                format!("more than {MAX_FILES} files included"),
                "merge the included files",
            ));
        }
        let target = path.parent().unwrap_or(Path::new("")).join(name);
        let canonical = std::fs::canonicalize(&target).unwrap_or_else(|_| target.clone());
        if self.stack.contains(&canonical) {
            return Err(robot_err(
                &path,
                at,
                el,
                "the file includes itself (directly or through other includes)",
                "remove the <include> that closes the cycle",
            ));
        }
        let remaining = self.opts.max_input_bytes.saturating_sub(self.used);
        let body = crate::front::read_input_limited(&target, "included MJCF file", remaining).map_err(|e| match e {
            Error::Read { source, .. } => robot_err(
                &path,
                at,
                el.clone(),
                format!("cannot read {}: {source}", target.display()),
                "give the path of the file relative to the file that includes it",
            ),
            e => e,
        })?;
        self.used += body.len() as u64;
        self.files.push(Source { path: target, text: body });
        let index = self.files.len() - 1;
        // The included root stands at the level of the element holding the <include>, so its
        // children are nested as deep as the <include> was.
        Ok(self.load(index, include_depth + 1, depth)?.children)
    }
}

fn xml_error(path: &Path, e: roxmltree::Error) -> Error {
    let pos = e.pos();
    let full = e.to_string();
    let suffix = format!(" at {}:{}", pos.row, pos.col);
    let message = full.strip_suffix(&suffix).unwrap_or(&full).to_string();
    let fix = if matches!(e, roxmltree::Error::DtdDetected) {
        "remove the <!DOCTYPE ...> declaration (MJCF files do not use one)"
    } else if matches!(e, roxmltree::Error::NodesLimitReached) {
        "the file has more XML nodes than any robot needs; strip generated content from it"
    } else {
        "correct the XML at this position (every tag closed, attributes quoted, one root element)"
    };
    Error::robot(path, "XML", format!("not well-formed: {message}"), fix)
        .at(Some(Location { line: pos.row, column: pos.col }))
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

    fn defaults(&mut self, d: &'e El, parent: Option<&str>) -> Result<()> {
        let name = match (parent, d.value("class")) {
            (None, _) => "main".to_string(),
            (Some(_), Some(c)) => c.to_string(),
            (Some(_), None) => {
                return Err(self.err(
                    d.at,
                    "<default>",
                    "a nested <default> has no class attribute",
                    "give it one: <default class=\"arm\">",
                ))
            }
        };
        if parent.is_some() {
            if let Some(first) = self.classes.get(&name) {
                let line = LineIndex::new(&self.files[first.at.file].text).locate(first.at.offset).line;
                return Err(self.err(
                    d.at,
                    format!("<default class=\"{name}\">"),
                    format!("class \"{name}\" is defined twice (first at line {line})"),
                    "give every default class a unique name",
                ));
            }
            self.classes
                .insert(name.clone(), Class { parent: parent.map(str::to_string), elems: HashMap::new(), at: d.at });
        }
        for c in &d.children {
            if c.tag == "default" {
                self.defaults(c, Some(&name))?;
            } else if let Some(class) = self.classes.get_mut(&name) {
                class.elems.entry(c.tag.as_str()).or_default().extend(c.attrs.iter());
            }
        }
        Ok(())
    }

    /// The class an element uses: its own `class`, else the inherited `childclass`, else main.
    fn item(&self, el: &'e El, childclass: Option<&'e str>) -> Result<Item<'e>> {
        let class = match el.attr("class") {
            Some(a) => a.value.as_str(),
            None => childclass.unwrap_or("main"),
        };
        if !self.classes.contains_key(class) {
            let at = el.attr("class").map_or(el.at, |a| a.at);
            let element = match el.value("name") {
                Some(n) => format!("{} \"{n}\"", el.tag),
                None => format!("<{}>", el.tag),
            };
            return Err(self.err(
                at,
                element,
                format!("class \"{class}\" is not defined"),
                "define it in <default> (<default class=\"...\">) or correct the name",
            ));
        }
        Ok(Item { el, class })
    }

    /// An attribute of an item: its own, else from its class and the class's parents.
    fn get(&self, item: Item<'e>, name: &str) -> Option<&'e Attr> {
        if let Some(a) = item.el.attr(name) {
            return Some(a);
        }
        let mut class = Some(item.class);
        let mut hops = 0;
        while let Some(c) = class {
            let k = self.classes.get(c)?;
            if let Some(a) = k.elems.get(item.el.tag.as_str()).and_then(|v| v.iter().rev().find(|a| a.name == name)) {
                return Some(a);
            }
            class = k.parent.as_deref();
            hops += 1;
            if hops > self.classes.len() {
                return None;
            }
        }
        None
    }

    fn numbers(&self, a: &Attr, el: &str, count: usize) -> Result<Vec<f64>> {
        let v = self.numbers_any(a, el)?;
        if v.len() != count {
            let n = v.len();
            return Err(self.err(
                a.at,
                el,
                format!("{}=\"{}\" has {n} number{}, expected {count}", a.name, a.value, if n == 1 { "" } else { "s" }),
                format!("write {count} numbers separated by spaces"),
            ));
        }
        Ok(v)
    }

    fn numbers_any(&self, a: &Attr, el: &str) -> Result<Vec<f64>> {
        let mut v = Vec::new();
        for t in a.value.split_whitespace() {
            match t.parse::<f64>() {
                Ok(x) if x.is_finite() => v.push(x),
                Ok(_) => {
                    return Err(self.err(
                        a.at,
                        el,
                        format!("{}=\"{}\" contains {t}: not a finite number", a.name, a.value),
                        "write finite numbers",
                    ))
                }
                Err(_) => {
                    return Err(self.err(
                        a.at,
                        el,
                        format!("{}=\"{}\": \"{t}\" is not a number", a.name, a.value),
                        "write numbers separated by spaces, e.g. \"0 0 1\"",
                    ))
                }
            }
        }
        Ok(v)
    }

    fn number(&self, a: &Attr, el: &str) -> Result<f64> {
        Ok(self.numbers(a, el, 1)?[0])
    }

    fn boolean(&self, a: &Attr, el: &str) -> Result<bool> {
        match a.value.as_str() {
            "true" => Ok(true),
            "false" => Ok(false),
            _ => Err(self.err(
                a.at,
                el,
                format!("{}=\"{}\" is not true or false", a.name, a.value),
                format!("write {}=\"true\" or \"false\"", a.name),
            )),
        }
    }

    /// `limited`-style attribute: Some(true/false), or None for "auto" / absent.
    fn tristate(&self, a: Option<&Attr>, el: &str) -> Result<Option<bool>> {
        match a {
            None => Ok(None),
            Some(a) if a.value == "auto" => Ok(None),
            Some(a) => self.boolean(a, el).map(Some),
        }
    }

    fn angle(&self, v: f64) -> f64 {
        if self.degrees {
            v * PI / 180.0
        } else {
            v
        }
    }

    /// The rotation an element's orientation attributes give (identity when none).
    fn orientation(&mut self, item: Item<'e>, el: &str) -> Result<Matrix3<f64>> {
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
                let n = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt();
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
                let axis = Vector3::new(v[0], v[1], v[2]);
                if axis.norm() < 1e-12 {
                    return Err(self.err(
                        a.at,
                        el,
                        format!("axisangle=\"{}\" has a zero axis", a.value),
                        "give a nonzero axis and an angle, e.g. axisangle=\"0 0 1 90\"",
                    ));
                }
                let angle = self.angle(v[3]);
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
                    let (s, c) = self.snap.sin_cos(el, self.angle(v[k]));
                    let step = rotation_about(&unit, s, c);
                    r = if axis.is_ascii_lowercase() { r * step } else { step * r };
                }
                r
            }
            "xyaxes" => {
                let v = self.numbers(a, el, 6)?;
                let x = Vector3::new(v[0], v[1], v[2]);
                let y = Vector3::new(v[3], v[4], v[5]);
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
                let z = Vector3::new(v[0], v[1], v[2]);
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

    /// A rotation within [`ANGLE_SNAP`] of a signed permutation (a multiple of π/2 about the
    /// axes, e.g. a quaternion written `0.707107 0 0 0.707107`) taken as exact, and recorded.
    fn snap_rotation(&mut self, el: &str, r: Matrix3<f64>) -> Matrix3<f64> {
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

    fn vector(&self, item: Item<'e>, name: &str, el: &str, default: Vector3<f64>) -> Result<Vector3<f64>> {
        match self.get(item, name) {
            Some(a) => Ok(Vector3::from_column_slice(&self.numbers(a, el, 3)?)),
            None => Ok(default),
        }
    }

    fn scalar(&self, item: Item<'e>, name: &str, el: &str, default: f64) -> Result<f64> {
        match self.get(item, name) {
            Some(a) => self.number(a, el),
            None => Ok(default),
        }
    }

    fn actuators(&mut self, section: &'e El) -> Result<()> {
        for act in &section.children {
            let Some(joint) = act.value("joint") else { continue };
            let item = self.item(act, None)?;
            let el = format!("<{}> on joint \"{joint}\"", act.tag);
            let range = self.get(item, "forcerange");
            let limited =
                self.tristate(self.get(item, "forcelimited"), &el)?.unwrap_or(self.autolimits && range.is_some());
            let Some(range) = range.filter(|_| limited) else { continue };
            let r = self.numbers(range, &el, 2)?;
            let gear = match self.get(item, "gear") {
                Some(g) => self.numbers_any(g, &el)?.first().copied().unwrap_or(1.0),
                None => 1.0,
            };
            let limit = r[0].abs().max(r[1].abs()) * gear.abs();
            *self.actuator_effort.entry(joint.to_string()).or_insert(0.0) += limit;
        }
        Ok(())
    }

    fn unique_link(&mut self, want: String) -> String {
        let mut name = want.clone();
        let mut k = 1;
        while self.link_names.contains(&name) {
            k += 1;
            name = format!("{want}_{k}");
        }
        self.link_names.insert(name.clone());
        name
    }

    /// The bodies (and geoms, for the inertia of `link`'s body) among the children of `parent`,
    /// descending into `<frame>`s. `offset` is the pose of the parent body's frame in its link
    /// frame; `frame` the pose of the current `<frame>` in the parent body's frame.
    fn children(
        &mut self,
        parent: &'e El,
        link: usize,
        offset: Pose,
        frame: Pose,
        childclass: Option<&'e str>,
        world: bool,
    ) -> Result<()> {
        for c in &parent.children {
            match c.tag.as_str() {
                "body" => self.body(c, link, offset.then(&frame), childclass)?,
                "frame" => {
                    let item = self.item(c, childclass)?;
                    let el = "<frame>";
                    let pos = self.vector(item, "pos", el, Vector3::zeros())?;
                    let rot = self.orientation(item, el)?;
                    let inner = c.value("childclass").or(childclass);
                    if let Some(cc) = c.attr("childclass") {
                        if !self.classes.contains_key(&cc.value) {
                            return Err(self.err(
                                cc.at,
                                el,
                                format!("childclass \"{}\" is not defined", cc.value),
                                "define it in <default> or correct the name",
                            ));
                        }
                    }
                    self.children(c, link, offset, frame.then(&Pose::new(rot, pos)), inner, world)?;
                }
                "joint" | "freejoint" if world => {
                    return Err(self.err(
                        c.at,
                        format!("<{}>", c.tag),
                        "a joint directly in <worldbody>",
                        "put joints inside the <body> they move",
                    ));
                }
                "attach" | "replicate" | "composite" | "flexcomp" => {
                    return Err(self.err(
                        c.at,
                        format!("<{}>", c.tag),
                        format!("<{}> is not supported", c.tag),
                        "expand it into plain bodies first (MuJoCo's compiled model, mj_saveLastXML, has them)",
                    ));
                }
                _ => {}
            }
        }
        Ok(())
    }

    fn body(&mut self, b: &'e El, parent_link: usize, to_body_parent: Pose, childclass: Option<&'e str>) -> Result<()> {
        self.bodies += 1;
        let name = match b.value("name") {
            Some(n) if !n.is_empty() => n.to_string(),
            _ => format!("body{}", self.bodies),
        };
        let el = format!("body \"{name}\"");
        if !self.body_names.insert(name.clone()) {
            return Err(self.err(b.at, el, "duplicate body name", "give every <body> a unique name"));
        }
        self.places.insert(el.clone(), b.at);
        let inner = match b.attr("childclass") {
            Some(cc) => {
                if !self.classes.contains_key(&cc.value) {
                    return Err(self.err(
                        cc.at,
                        el,
                        format!("childclass \"{}\" is not defined", cc.value),
                        "define it in <default> (<default class=\"...\">) or correct the name",
                    ));
                }
                Some(cc.value.as_str())
            }
            None => childclass,
        };
        // A body has no defaults of its own: its attributes are its own.
        let own = Item { el: b, class: "main" };
        let pos = match b.attr("pos") {
            Some(a) => Vector3::from_column_slice(&self.numbers(a, &el, 3)?),
            None => Vector3::zeros(),
        };
        let rot = self.orientation(own, &el)?;
        if let Some(g) = b.attr("gravcomp") {
            if self.number(g, &el)? != 0.0 {
                self.ignored.push(("gravcomp (MuJoCo's gravity compensation force) is ignored", el.clone(), g.at));
            }
        }
        let to_body = to_body_parent.then(&Pose::new(rot, pos));

        let mut specs = Vec::new();
        let mut unnamed = 0;
        for j in b.children.iter().filter(|c| c.tag == "joint" || c.tag == "freejoint") {
            specs.push(self.joint(j, inner, &name, &mut unnamed)?);
        }
        // The chain of joints (or a weld), each joint's link frame at its pos.
        let mut link = parent_link;
        let mut prefix = to_body;
        let mut last_pos = Vector3::zeros();
        let body_link_name = self.unique_link(name.clone());
        // One step per joint, or one weld for a body without joints.
        let steps: Vec<Option<&JointSpec>> =
            if specs.is_empty() { vec![None] } else { specs.iter().map(Some).collect() };
        for (k, step) in steps.iter().enumerate() {
            let link_name = match step {
                Some(s) if k + 1 < steps.len() => self.unique_link(format!("{name}/{}", s.name)),
                _ => body_link_name.clone(),
            };
            self.links.push(LinkDesc {
                name: link_name.clone(),
                mass: 0.0,
                com: Vector3::zeros(),
                inertia: Matrix3::zeros(),
            });
            let child = self.links.len() - 1;
            self.places.insert(format!("link \"{link_name}\""), b.at);
            let joint = match step {
                None => JointDesc {
                    name: self.unique_joint(format!("{name}_weld")),
                    kind: JointKind::Fixed,
                    parent: link,
                    child,
                    rotation: prefix.r,
                    translation: prefix.p,
                    axis: Vector3::z(),
                    limits: Limits::default(),
                    drive: Drive::default(),
                },
                Some(s) => {
                    // Origin: up to the joint's pos, then the constant −ref part of the motion.
                    let reference = if s.slide {
                        Pose::trans(-s.axis * s.reference)
                    } else {
                        let r = Rotation3::from_axis_angle(&Unit::new_unchecked(s.axis), -s.reference);
                        Pose::new(r.into_inner(), Vector3::zeros())
                    };
                    let origin = prefix.then(&Pose::trans(s.pos)).then(&reference);
                    // The next joint (or the body frame) starts from this joint's pos.
                    prefix = Pose::trans(-s.pos);
                    last_pos = s.pos;
                    let kind = match (s.slide, s.limits.lower.is_some()) {
                        (true, _) => JointKind::Prismatic,
                        (false, true) => JointKind::Revolute,
                        (false, false) => JointKind::Continuous,
                    };
                    JointDesc {
                        name: s.name.clone(),
                        kind,
                        parent: link,
                        child,
                        rotation: origin.r,
                        translation: origin.p,
                        axis: s.axis,
                        limits: s.limits,
                        drive: s.drive,
                    }
                }
            };
            self.joints.push(joint);
            link = child;
        }
        // The body's frame in its link frame.
        let offset = Pose::trans(-last_pos);
        let (mass, com, inertia) = self.inertia(b, inner, &el)?;
        if let Some(i) = b.elements("inertial").next() {
            // Number errors about the link concern its <inertial>.
            self.places.insert(format!("link \"{body_link_name}\""), i.at);
        }
        let l = &mut self.links[link];
        l.mass = mass;
        l.com = offset.then(&Pose::trans(com)).p;
        l.inertia = inertia;
        self.children(b, link, offset, Pose::identity(), inner, false)
    }

    fn unique_joint(&mut self, want: String) -> String {
        let mut name = want.clone();
        let mut k = 1;
        while self.joint_names.contains(&name) {
            k += 1;
            name = format!("{want}_{k}");
        }
        self.joint_names.insert(name.clone());
        name
    }

    fn joint(&mut self, j: &'e El, childclass: Option<&'e str>, body: &str, unnamed: &mut usize) -> Result<JointSpec> {
        let item = self.item(j, childclass)?;
        let name_attr = j.value("name").filter(|n| !n.is_empty());
        let shown = name_attr.map_or_else(|| format!("<joint> in body \"{body}\""), |n| format!("joint \"{n}\""));
        let kind =
            if j.tag == "freejoint" { "free" } else { self.get(item, "type").map_or("hinge", |a| a.value.as_str()) };
        match kind {
            "hinge" | "slide" => {}
            "free" | "ball" => {
                let fix = if kind == "free" {
                    "armgen models fixed-base trees of hinge and slide joints: remove the free joint (the body is then fixed to the world)"
                } else {
                    "armgen models trees of hinge and slide joints: replace the ball joint by three hinges in one body (e.g. axes x, y, z)"
                };
                return Err(self.err(j.at, shown, format!("{kind} joints are not supported"), fix));
            }
            other => {
                let at = self.get(item, "type").map_or(j.at, |a| a.at);
                return Err(self.err(
                    at,
                    shown,
                    format!("unknown joint type \"{other}\""),
                    "use type=\"hinge\" or \"slide\"",
                ));
            }
        }
        let slide = is_angle_free_joint(kind);
        let name = match name_attr {
            Some(n) => {
                if !self.joint_names.insert(n.to_string()) {
                    return Err(self.err(j.at, shown, "duplicate joint name", "give every <joint> a unique name"));
                }
                n.to_string()
            }
            None => {
                *unnamed += 1;
                let want = if *unnamed == 1 { format!("{body}_joint") } else { format!("{body}_joint{unnamed}") };
                self.unique_joint(want)
            }
        };
        let el = format!("joint \"{name}\"");
        self.places.insert(el.clone(), j.at);
        let pos = self.vector(item, "pos", &el, Vector3::zeros())?;
        let axis_raw = self.vector(item, "axis", &el, Vector3::z())?;
        let axis_at = self.get(item, "axis").map_or(j.at, |a| a.at);
        let axis = self
            .snap
            .axis(self.path(axis_at), &name, [axis_raw.x, axis_raw.y, axis_raw.z])
            .map_err(|e| relocate(e, self.files, axis_at))?;
        let to_q = |b: &Self, v: f64| if slide { v } else { b.angle(v) };
        let reference = to_q(self, self.scalar(item, "ref", &el, 0.0)?);
        let range = self.get(item, "range");
        let limited = self.tristate(self.get(item, "limited"), &el)?.unwrap_or(self.autolimits && range.is_some());
        let mut limits = Limits::default();
        if limited {
            let Some(range) = range else {
                return Err(self.err(
                    j.at,
                    el,
                    "limited=\"true\" without a range",
                    "give range=\"lower upper\" or remove limited",
                ));
            };
            let r = self.numbers(range, &el, 2)?;
            if r[0] >= r[1] {
                return Err(self.err(
                    range.at,
                    el,
                    format!("range=\"{}\": the lower limit is not below the upper", range.value),
                    "give range=\"lower upper\" with lower < upper",
                ));
            }
            limits.lower = Some(to_q(self, r[0]));
            limits.upper = Some(to_q(self, r[1]));
        }
        let frc = self.get(item, "actuatorfrcrange");
        let frc_limited =
            self.tristate(self.get(item, "actuatorfrclimited"), &el)?.unwrap_or(self.autolimits && frc.is_some());
        limits.effort = match frc.filter(|_| frc_limited) {
            Some(a) => {
                let r = self.numbers(a, &el, 2)?;
                Some(r[0].abs().max(r[1].abs())).filter(|v| *v > 0.0)
            }
            None => self.actuator_effort.get(&name).copied().filter(|v| *v > 0.0),
        };
        let mut drive = Drive::default();
        for (attr, slot) in
            [("armature", &mut drive.armature), ("damping", &mut drive.viscous), ("frictionloss", &mut drive.coulomb)]
        {
            if let Some(a) = self.get(item, attr) {
                let v = self.number(a, &el)?;
                if v < 0.0 {
                    return Err(self.err(
                        a.at,
                        el,
                        format!("{attr}=\"{}\" is negative", a.value),
                        format!("give {attr} >= 0"),
                    ));
                }
                *slot = v;
            }
        }
        if let Some(s) = self.get(item, "stiffness") {
            if self.number(s, &el)? != 0.0 {
                self.ignored.push(("stiffness (a joint spring) is ignored", el.clone(), s.at));
            }
        }
        Ok(JointSpec { name, slide, pos, axis, reference, limits, drive })
    }

    /// Mass, centre of mass and inertia about it (body-frame axes) of a body: its `<inertial>`,
    /// or its geoms as `inertiafromgeom` says.
    fn inertia(
        &mut self,
        b: &'e El,
        childclass: Option<&'e str>,
        el: &str,
    ) -> Result<(f64, Vector3<f64>, Matrix3<f64>)> {
        let inertials: Vec<&El> = b.elements("inertial").collect();
        if inertials.len() > 1 {
            return Err(self.err(inertials[1].at, format!("{el} <inertial>"), "more than one <inertial>", "keep one"));
        }
        let geoms = match (self.from_geom, inertials.first()) {
            (FromGeom::True, _) | (FromGeom::Auto, None) => true,
            (FromGeom::False, None) => return Ok((0.0, Vector3::zeros(), Matrix3::zeros())),
            (_, Some(_)) => false,
        };
        if !geoms {
            let i = inertials[0];
            let iel = format!("{el} <inertial>");
            let own = Item { el: i, class: "main" };
            let need = |name: &str| {
                i.attr(name).ok_or_else(|| {
                    self.err(
                        i.at,
                        iel.clone(),
                        format!("<inertial> has no {name} attribute"),
                        "an <inertial> needs pos, mass and diaginertia (or fullinertia)",
                    )
                })
            };
            let pos = Vector3::from_column_slice(&self.numbers(need("pos")?, &iel, 3)?);
            let mass = self.number(need("mass")?, &iel)?;
            let inertia = match (i.attr("diaginertia"), i.attr("fullinertia")) {
                (Some(d), None) => {
                    let v = self.numbers(d, &iel, 3)?;
                    let r = self.orientation(own, &iel)?;
                    r * Matrix3::from_diagonal(&Vector3::new(v[0], v[1], v[2])) * r.transpose()
                }
                (None, Some(f)) => {
                    if let Some(o) = ["quat", "axisangle", "euler", "xyaxes", "zaxis"].iter().find_map(|n| i.attr(n)) {
                        return Err(self.err(o.at, iel, format!("{} together with fullinertia", o.name), "fullinertia is in the body frame: remove the orientation"));
                    }
                    let v = self.numbers(f, &iel, 6)?;
                    Matrix3::new(v[0], v[3], v[4], v[3], v[1], v[5], v[4], v[5], v[2])
                }
                (Some(_), Some(f)) => return Err(self.err(f.at, iel, "both diaginertia and fullinertia", "give one of them")),
                (None, None) => return Err(self.err(i.at, iel, "<inertial> has neither diaginertia nor fullinertia", "give diaginertia=\"ixx iyy izz\" (principal, in the quat frame) or fullinertia=\"ixx iyy izz ixy ixz iyz\"")),
            };
            return Ok((mass, pos, inertia));
        }
        let mut parts = Vec::new();
        self.geoms(b, childclass, Pose::identity(), el, &mut parts)?;
        let mass: f64 = parts.iter().map(|p| p.0).sum();
        if mass <= 0.0 {
            return Ok((0.0, Vector3::zeros(), Matrix3::zeros()));
        }
        let com = parts.iter().fold(Vector3::zeros(), |a, p| a + p.1 * p.0) / mass;
        let inertia = parts.iter().fold(Matrix3::zeros(), |a, (m, c, i)| {
            let d = c - com;
            a + i + (Matrix3::identity() * d.norm_squared() - d * d.transpose()) * *m
        });
        Ok((mass, com, inertia))
    }

    /// The geoms of a body (inside its frames too): (mass, centre, inertia about the centre in
    /// body axes).
    fn geoms(
        &mut self,
        parent: &'e El,
        childclass: Option<&'e str>,
        frame: Pose,
        el: &str,
        out: &mut Vec<(f64, Vector3<f64>, Matrix3<f64>)>,
    ) -> Result<()> {
        for g in &parent.children {
            if g.tag == "frame" {
                let item = self.item(g, childclass)?;
                let pos = self.vector(item, "pos", "<frame>", Vector3::zeros())?;
                let rot = self.orientation(item, "<frame>")?;
                let inner = g.value("childclass").or(childclass);
                self.geoms(g, inner, frame.then(&Pose::new(rot, pos)), el, out)?;
                continue;
            }
            if g.tag != "geom" {
                continue;
            }
            let item = self.item(g, childclass)?;
            let gel = match g.value("name") {
                Some(n) => format!("{el} <geom name=\"{n}\">"),
                None => format!("{el} <geom>"),
            };
            let group = match self.get(item, "group") {
                Some(a) => self.number(a, &gel)? as i64,
                None => 0,
            };
            if group < self.groups.0 || group > self.groups.1 {
                continue;
            }
            let kind = self.get(item, "type").map_or("sphere", |a| a.value.as_str());
            let mass_attr = self.get(item, "mass");
            let density = self.scalar(item, "density", &gel, 1000.0)?;
            let explicit_mass = match mass_attr {
                Some(a) => Some(self.number(a, &gel)?),
                None => None,
            };
            if explicit_mass == Some(0.0) || (explicit_mass.is_none() && density == 0.0) {
                continue;
            }
            if let Some(s) = self.get(item, "shellinertia") {
                if s.value == "true" {
                    return Err(self.err(
                        s.at,
                        gel,
                        "shellinertia is not supported",
                        "give the body an <inertial> instead",
                    ));
                }
            }
            let fromto = match self.get(item, "fromto") {
                Some(a) => Some(self.numbers(a, &gel, 6)?),
                None => None,
            };
            let size_attr = self.get(item, "size");
            let size = match size_attr {
                Some(a) => self.numbers_any(a, &gel)?,
                None => Vec::new(),
            };
            let need = match (kind, fromto.is_some()) {
                ("sphere", _) => 1,
                ("capsule" | "cylinder", true) => 1,
                ("capsule" | "cylinder", false) => 2,
                ("box" | "ellipsoid", true) => 2,
                ("box" | "ellipsoid", false) => 3,
                ("mesh" | "plane" | "hfield" | "sdf", _) => {
                    let at = self.get(item, "type").map_or(g.at, |a| a.at);
                    return Err(self.err(at, gel, format!("the body's inertia would come from its geoms, and a {kind} geom's inertia is not computed here"), "give the body an <inertial pos=\"..\" mass=\"..\" diaginertia=\"..\"/> (MuJoCo's compiled model, mj_saveLastXML, has it), or mass=\"0\" on this geom if it is visual only"));
                }
                (other, _) => {
                    let at = self.get(item, "type").map_or(g.at, |a| a.at);
                    return Err(self.err(
                        at,
                        gel,
                        format!("unknown geom type \"{other}\""),
                        "use sphere, capsule, cylinder, ellipsoid, box or mesh",
                    ));
                }
            };
            if size.len() < need {
                let at = size_attr.map_or(g.at, |a| a.at);
                return Err(self.err(
                    at,
                    gel,
                    format!(
                        "a {kind} geom needs {need} size number{} here, found {}",
                        if need == 1 { "" } else { "s" },
                        size.len()
                    ),
                    "give its size (half-sizes and radii in m, as MuJoCo's size attribute)",
                ));
            }
            if let Some(bad) = size.iter().take(need).find(|s| **s <= 0.0) {
                let at = size_attr.map_or(g.at, |a| a.at);
                return Err(self.err(at, gel, format!("size {bad} is not positive"), "give positive sizes"));
            }
            let (pose, s) = match &fromto {
                Some(v) => {
                    let a = Vector3::new(v[0], v[1], v[2]);
                    let b = Vector3::new(v[3], v[4], v[5]);
                    let d = b - a;
                    if d.norm() < 1e-12 {
                        let at = self.get(item, "fromto").map_or(g.at, |a| a.at);
                        return Err(self.err(at, gel, "fromto has two equal ends", "give two different points"));
                    }
                    let half = d.norm() / 2.0;
                    let s = match kind {
                        "capsule" | "cylinder" => [size[0], half, 0.0],
                        "sphere" => [size[0], 0.0, 0.0],
                        _ => [size[0], size[1], half],
                    };
                    (Pose::new(z_to(&d), (a + b) / 2.0), s)
                }
                None => {
                    let pos = self.vector(item, "pos", &gel, Vector3::zeros())?;
                    let rot = self.orientation(item, &gel)?;
                    let s = [size[0], size.get(1).copied().unwrap_or(0.0), size.get(2).copied().unwrap_or(0.0)];
                    (Pose::new(rot, pos), s)
                }
            };
            let (volume, unit) = primitive(kind, s);
            let mass = explicit_mass.unwrap_or(density * volume);
            if mass < 0.0 {
                return Err(self.err(g.at, gel, format!("negative mass {mass} kg"), "give mass or density >= 0"));
            }
            let pose = frame.then(&pose);
            let i_local = Matrix3::from_diagonal(&(unit * mass));
            out.push((mass, pose.p, pose.r * i_local * pose.r.transpose()));
        }
        Ok(())
    }
}

/// Volume and principal inertia per unit mass (about the centre, geom axes) of a primitive
/// geom with MuJoCo's sizes: sphere r; capsule and cylinder r, half-length; ellipsoid radii; box
/// half-sizes. A capsule is a cylinder plus two hemispheres, each hemisphere's inertia moved from
/// its own centre of mass (3r/8 from its flat face) to the capsule's centre.
fn primitive(kind: &str, s: [f64; 3]) -> (f64, Vector3<f64>) {
    match kind {
        "sphere" => {
            let r = s[0];
            (4.0 / 3.0 * PI * r.powi(3), Vector3::repeat(0.4 * r * r))
        }
        "capsule" => {
            let (r, h) = (s[0], 2.0 * s[1]);
            let vc = PI * r * r * h;
            let vs = 4.0 / 3.0 * PI * r.powi(3);
            let v = vc + vs;
            let (fc, fs) = (vc / v, vs / v);
            let axial = fc * r * r / 2.0 + fs * 0.4 * r * r;
            let hemi = 0.4 * r * r - (3.0 * r / 8.0).powi(2) + (h / 2.0 + 3.0 * r / 8.0).powi(2);
            let side = fc * (3.0 * r * r + h * h) / 12.0 + fs * hemi;
            (v, Vector3::new(side, side, axial))
        }
        "cylinder" => {
            let (r, h) = (s[0], 2.0 * s[1]);
            let side = (3.0 * r * r + h * h) / 12.0;
            (PI * r * r * h, Vector3::new(side, side, r * r / 2.0))
        }
        "ellipsoid" => {
            let (a, b, c) = (s[0], s[1], s[2]);
            (4.0 / 3.0 * PI * a * b * c, Vector3::new(b * b + c * c, a * a + c * c, a * a + b * b) / 5.0)
        }
        _ => {
            let (a, b, c) = (s[0], s[1], s[2]);
            (8.0 * a * b * c, Vector3::new(b * b + c * c, a * a + c * c, a * a + b * b) / 3.0)
        }
    }
}

/// Rotation about unit `axis` with the given sine and cosine (Rodrigues).
fn rotation_about(axis: &Vector3<f64>, s: f64, c: f64) -> Matrix3<f64> {
    let k = axis.cross_matrix();
    Matrix3::identity() + k * s + k * k * (1.0 - c)
}

/// MuJoCo's `zaxis` rotation: the smallest rotation taking +z to the direction of `v` (a half
/// turn about x when `v` points along −z).
fn z_to(v: &Vector3<f64>) -> Matrix3<f64> {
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

#[cfg(test)]
mod tests {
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
