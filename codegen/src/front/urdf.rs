//! URDF front end (the only module that names `urdf_rs`).
//!
//! Supported: `revolute`, `continuous`, `prismatic` and `fixed` joints in any tree; joint origins
//! (xyz + rpy); arbitrary axes (normalised here); inertial origins (xyz + rpy) and full inertia
//! tensors. Visual, collision, material, gazebo and transmission elements (every child of
//! `<robot>` other than `<link>` and `<joint>`, every child of `<link>` other than `<inertial>`)
//! are ignored, whatever they contain. `mimic` joints become independent joints (with a warning);
//! `floating`, `planar` and `spherical` joints are rejected.
//!
//! Reading is two passes over the same text:
//! 1. [`roxmltree`] checks that the text is well-formed XML (errors carry line:column), that the
//!    root is a `<robot>`, that it is not an unexpanded xacro file, and that every element and
//!    number armgen or urdf-rs reads is present, parses and is finite — so each such error points
//!    at the element that has it. This pass also records the position of every link and joint,
//!    and the byte ranges of the ignored elements.
//! 2. `urdf_rs` reads the URDF semantics (versions, defaults, `quat_xyzw`) from the text with the
//!    ignored elements blanked out (replaced by spaces, newlines kept, so offsets do not move and
//!    urdf-rs never sees them); the description is built from its result and checked
//!    ([`Description::validate`]), and errors about a link or joint get that element's position.
//!
//! Limits: `effort` and `velocity` of a moving joint must not be negative (an error at the
//! attribute); 0 means no limit, as urdf-rs reads a missing attribute and as many files write it.
//!
//! `<dynamics damping="…" friction="…"/>` (ROS meaning) gives a moving joint's viscous friction
//! (N m s/rad) and Coulomb friction (N m) in its [`Drive`]; negative values are an error at the
//! attribute, and a drive file ([`crate::front::drive`]) overrides them.
//!
//! urdf-rs defaults are kept on purpose: a link without `<inertial>` has mass 0 (the tree check
//! in [`crate::model`] rejects a moving subtree that then has no mass), a joint without `<axis>`
//! turns about x, as the URDF specification says.

use crate::desc::{Description, Drive, JointDesc, JointKind, Limits, LinkDesc, Snapper};
use crate::error::{Error, LineIndex, Location, Result};
use crate::front::LoadOptions;
use nalgebra::{Matrix3, Vector3};
use roxmltree::{Document, Node, ParsingOptions};
use std::collections::HashMap;
use std::path::Path;

/// Deepest element nesting accepted (real URDFs nest about 6 deep; urdf-rs recurses per level).
pub const MAX_DEPTH: usize = 64;
/// Largest number of XML nodes accepted (bounds memory on hostile input; the bundled A1 has ~1,500).
pub const MAX_NODES: u32 = 2_000_000;

/// xacro namespace URIs seen in the wild (with and without "www.").
const XACRO_NS: [&str; 2] = ["http://www.ros.org/wiki/xacro", "http://ros.org/wiki/xacro"];
const JOINT_TYPES: [&str; 7] = ["revolute", "continuous", "prismatic", "fixed", "floating", "planar", "spherical"];

/// Byte offsets of the links and joints of a URDF, keyed by the element names errors use
/// (`link "arm"`, `joint "elbow"`, `joint "elbow" <axis>`); turned into line:column only for an
/// error (counting columns for every element is quadratic on a one-line file).
#[derive(Default)]
struct Locations {
    /// `<link>` and `<joint>` elements (and joint axes).
    elements: HashMap<String, usize>,
    /// A link's `<inertial>` (or the link when it has none), for errors about its numbers.
    inertials: HashMap<String, usize>,
    /// Byte ranges of the elements armgen ignores (blanked before urdf-rs reads the text).
    ignored: Vec<std::ops::Range<usize>>,
}

/// Children of `<link>` that armgen reads; every other child (visual, collision, …) is ignored.
const LINK_CHILDREN: [&str; 1] = ["inertial"];
/// Children of `<robot>` that armgen reads; every other child (material, gazebo, transmission,
/// …) is ignored.
const ROBOT_CHILDREN: [&str; 2] = ["link", "joint"];

/// `text` with the byte ranges `ranges` replaced by spaces (line breaks kept): same length, same
/// line structure, still UTF-8 (whole elements are blanked, multi-byte characters become spaces).
fn blank(text: &str, ranges: &[std::ops::Range<usize>]) -> String {
    if ranges.is_empty() {
        return text.to_string();
    }
    let mut bytes = text.as_bytes().to_vec();
    for r in ranges {
        for b in &mut bytes[r.clone()] {
            if *b != b'\n' && *b != b'\r' {
                *b = b' ';
            }
        }
    }
    // Only ASCII was written over whole elements (which start and end at ASCII '<' and '>').
    String::from_utf8(bytes).unwrap_or_else(|_| text.to_string())
}

/// Parses URDF text with the default [`LoadOptions`] ([`parse_with`]).
pub fn parse(path: &Path, text: &str) -> Result<Description> {
    parse_with(path, text, &LoadOptions::default())
}

/// Parses URDF text. `path` is used in messages and recorded as the source. The returned
/// description has passed [`Description::validate`], the size limit of `opts` and the tree
/// checks.
pub fn parse_with(path: &Path, text: &str, opts: &LoadOptions) -> Result<Description> {
    let xml = ParsingOptions { allow_dtd: false, nodes_limit: MAX_NODES, ..ParsingOptions::default() };
    let doc = Document::parse_with_options(text, xml).map_err(|e| xml_error(path, e))?;
    let lines = LineIndex::new(text);
    let locs = Prepass { path, doc: &doc, lines: &lines }.run()?;
    let read = blank(text, &locs.ignored);
    let robot = urdf_rs::read_from_string(&read).map_err(|e| {
        Error::robot(
            path,
            "<robot>",
            format!("urdf-rs cannot read the robot: {e}"),
            "correct the element it names (see the URDF specification, wiki.ros.org/urdf/XML)",
        )
    })?;
    let locate = |e: Error| {
        let loc = e.element().and_then(|el| locs.elements.get(el)).map(|&o| lines.locate(o));
        e.at(loc)
    };
    let mut desc = convert(path, robot, opts.exact).map_err(locate)?;
    crate::front::check_size(&desc, opts)?;
    if let Some(w) = desc.snapped.warning(path) {
        desc.warnings.push(w);
    }
    desc.warnings.extend(desc.fixed_inertia_warnings());
    desc.drop_unbounded_limits();
    desc.apply_inertia_policy(opts.inertia);
    // Number errors about a link concern its <inertial>.
    desc.validate().map_err(|e| {
        let loc = e.element().and_then(|el| locs.inertials.get(el).or_else(|| locs.elements.get(el)));
        let loc = loc.map(|&o| lines.locate(o));
        e.at(loc)
    })?;
    // The tree checks run again when generating; running them here gives their errors positions.
    crate::model::Model::from_description(&desc).map_err(locate)?;
    desc.check_mass_matrix().map_err(locate)?;
    Ok(desc)
}

/// Builds the description from urdf-rs's robot.
fn convert(path: &Path, robot: urdf_rs::Robot, exact: bool) -> Result<Description> {
    let mut warnings = Vec::new();
    let mut snap = Snapper::new(exact);
    let mut index = HashMap::new();
    let mut links = Vec::with_capacity(robot.links.len());
    for (i, l) in robot.links.iter().enumerate() {
        if index.insert(l.name.clone(), i).is_some() {
            return Err(Error::robot(
                path,
                format!("link \"{}\"", l.name),
                "duplicate link name",
                "give every <link> a unique name",
            ));
        }
        let inertial = &l.inertial;
        let m = &inertial.inertia;
        let inertia_local = Matrix3::new(m.ixx, m.ixy, m.ixz, m.ixy, m.iyy, m.iyz, m.ixz, m.iyz, m.izz);
        let r = snap.rpy(&format!("link \"{}\"", l.name), *inertial.origin.rpy);
        links.push(LinkDesc {
            name: l.name.clone(),
            mass: inertial.mass.value,
            com: Vector3::from(*inertial.origin.xyz),
            inertia: r * inertia_local * r.transpose(),
        });
    }
    if links.is_empty() {
        return Err(Error::robot(path, "<robot>", "the robot has no <link>", "add at least a base link and one joint"));
    }
    let mut joint_names = HashMap::new();
    let mut joints = Vec::with_capacity(robot.joints.len());
    for j in &robot.joints {
        let el = format!("joint \"{}\"", j.name);
        if joint_names.insert(j.name.clone(), ()).is_some() {
            return Err(Error::robot(path, el, "duplicate joint name", "give every <joint> a unique name"));
        }
        let kind = match j.joint_type {
            urdf_rs::JointType::Revolute => JointKind::Revolute,
            urdf_rs::JointType::Continuous => JointKind::Continuous,
            urdf_rs::JointType::Prismatic => JointKind::Prismatic,
            urdf_rs::JointType::Fixed => JointKind::Fixed,
            ref other => {
                return Err(Error::robot(
                    path,
                    el,
                    format!("joint type \"{}\" is not supported", format!("{other:?}").to_lowercase()),
                    "armgen models fixed-base trees of revolute, continuous, prismatic and fixed joints; \
                     model a floating base as a fixed root, or replace the joint by a chain of 1-DOF joints",
                ))
            }
        };
        let find = |name: &str, role: &str| {
            index.get(name).copied().ok_or_else(|| {
                Error::robot(
                    path,
                    el.clone(),
                    format!("<{role} link=\"{name}\"> names no <link>"),
                    "declare the link or correct the name",
                )
            })
        };
        let parent = find(&j.parent.link, "parent")?;
        let child = find(&j.child.link, "child")?;
        if j.mimic.is_some() {
            warnings.push(format!("{}: {el} is a mimic joint; it is treated as an independent joint", path.display()));
        }
        let axis = if kind.is_actuated() { snap.axis(path, &j.name, *j.axis.xyz)? } else { Vector3::z() };
        let lim = &j.limit;
        // 0 (urdf-rs's value when the attribute is missing, and what files write for "none")
        // means no limit; negative values were rejected by the pre-pass.
        let pos = |v: f64| (v.is_finite() && v > 0.0).then_some(v);
        let limits = Limits {
            effort: pos(lim.effort),
            velocity: pos(lim.velocity),
            // lower = upper (both 0 when a URDF 1.0 <limit> leaves them out) means no limit;
            // lower > upper is kept so that the description check reports it.
            lower: (kind != JointKind::Continuous && lim.lower.is_finite() && lim.lower != lim.upper)
                .then_some(lim.lower),
            upper: (kind != JointKind::Continuous && lim.upper.is_finite() && lim.lower != lim.upper)
                .then_some(lim.upper),
        };
        joints.push(JointDesc {
            name: j.name.clone(),
            kind,
            parent,
            child,
            rotation: snap.rpy(&el, *j.origin.rpy),
            translation: Vector3::from(*j.origin.xyz),
            axis,
            limits,
            // ROS meaning of <dynamics>: damping is viscous friction, friction is Coulomb
            // friction (negative values were rejected by the pre-pass; fixed joints have none).
            drive: match (&j.dynamics, kind.is_actuated()) {
                (Some(d), true) => Drive { viscous: d.damping, coulomb: d.friction, ..Drive::default() },
                _ => Drive::default(),
            },
        });
    }
    Ok(Description {
        name: robot.name.clone(),
        source: path.into(),
        links,
        joints,
        gravity: Vector3::new(0.0, 0.0, -9.81),
        warnings,
        snapped: snap.record,
        drive_source: None,
        inertia_policy: Default::default(),
        included: Vec::new(),
    })
}

fn xml_error(path: &Path, e: roxmltree::Error) -> Error {
    let pos = e.pos();
    let full = e.to_string();
    // roxmltree ends most messages with " at LINE:COL"; the position is printed up front instead.
    let suffix = format!(" at {}:{}", pos.row, pos.col);
    let message = full.strip_suffix(&suffix).unwrap_or(&full).to_string();
    let fix = if message.contains("xacro") {
        "this looks like a xacro file: expand it first (`xacro robot.urdf.xacro > robot.urdf`)"
    } else if matches!(e, roxmltree::Error::DtdDetected) {
        "remove the <!DOCTYPE ...> declaration (URDF files do not use one)"
    } else if matches!(e, roxmltree::Error::NodesLimitReached) {
        "the file has more XML nodes than any robot needs; strip meshes or generated content from it"
    } else {
        "correct the XML at this position (every tag closed, attributes quoted, one root element)"
    };
    Error::robot(path, "XML", format!("not well-formed: {message}"), fix)
        .at(Some(Location { line: pos.row, column: pos.col }))
}

/// Numeric attributes that armgen or urdf-rs read, by element: (element, attribute, count)
/// (ignored elements excluded: urdf-rs does not see them).
const NUMBERS: &[(&str, &str, usize)] = &[
    ("origin", "xyz", 3),
    ("origin", "rpy", 3),
    ("origin", "quat_xyzw", 4),
    ("mass", "value", 1),
    ("inertia", "ixx", 1),
    ("inertia", "ixy", 1),
    ("inertia", "ixz", 1),
    ("inertia", "iyy", 1),
    ("inertia", "iyz", 1),
    ("inertia", "izz", 1),
    ("axis", "xyz", 3),
    ("limit", "lower", 1),
    ("limit", "upper", 1),
    ("limit", "effort", 1),
    ("limit", "velocity", 1),
    ("limit", "acceleration", 1),
    ("limit", "deceleration", 1),
    ("limit", "jerk", 1),
    ("dynamics", "damping", 1),
    ("dynamics", "friction", 1),
    ("calibration", "rising", 1),
    ("calibration", "falling", 1),
    ("mimic", "multiplier", 1),
    ("mimic", "offset", 1),
    ("safety_controller", "soft_lower_limit", 1),
    ("safety_controller", "soft_upper_limit", 1),
    ("safety_controller", "k_position", 1),
    ("safety_controller", "k_velocity", 1),
];

/// Required attributes (urdf-rs fails without them): (element, attribute).
const REQUIRED: &[(&str, &str)] = &[
    ("mass", "value"),
    ("inertia", "ixx"),
    ("inertia", "ixy"),
    ("inertia", "ixz"),
    ("inertia", "iyy"),
    ("inertia", "iyz"),
    ("inertia", "izz"),
    ("axis", "xyz"),
    ("limit", "velocity"),
    ("parent", "link"),
    ("child", "link"),
    ("mimic", "joint"),
];

/// Child elements that may appear at most once (urdf-rs reads one), by parent element.
const SINGLE: &[(&str, &[&str])] = &[
    ("link", &["inertial"]),
    ("inertial", &["origin", "mass", "inertia"]),
    ("joint", &["origin", "parent", "child", "axis", "limit", "dynamics", "calibration", "mimic", "safety_controller"]),
];

struct Prepass<'a, 'i> {
    path: &'a Path,
    doc: &'a Document<'i>,
    lines: &'a LineIndex<'i>,
}

impl Prepass<'_, '_> {
    fn pos(&self, offset: usize) -> Option<Location> {
        Some(self.lines.locate(offset))
    }

    fn err(&self, node: Node, element: impl Into<String>, problem: impl Into<String>, fix: &str) -> Error {
        Error::robot(self.path, element, problem, fix).at(self.pos(node.range().start))
    }

    fn run(&self) -> Result<Locations> {
        let robot = self.doc.root_element();
        if robot.tag_name().name() != "robot" {
            return Err(self.err(
                robot,
                format!("<{}>", robot.tag_name().name()),
                format!("the root element is <{}>, not <robot>: this is not a URDF robot", robot.tag_name().name()),
                "a URDF file has one <robot name=\"...\"> root element holding its <link> and <joint> elements",
            ));
        }
        self.check_depth_and_xacro(robot)?;
        match robot.attribute("name") {
            Some(n) if !n.trim().is_empty() => {}
            _ => {
                return Err(self.err(
                    robot,
                    "<robot>",
                    "the robot has no name attribute",
                    "give it one: <robot name=\"my_arm\"> (it becomes the prefix of the generated identifiers)",
                ))
            }
        }
        let mut locs = Locations::default();
        for child in robot.children().filter(|n| n.is_element()) {
            if !ROBOT_CHILDREN.contains(&child.tag_name().name()) {
                locs.ignored.push(child.range());
            } else if child.has_tag_name("link") {
                let ignored =
                    child.children().filter(|n| n.is_element() && !LINK_CHILDREN.contains(&n.tag_name().name()));
                locs.ignored.extend(ignored.map(|n| n.range()));
            }
        }
        let mut link_lines: HashMap<&str, usize> = HashMap::new();
        let mut joint_lines: HashMap<&str, usize> = HashMap::new();
        let elements = || robot.children().filter(|n| n.is_element());
        for link in elements().filter(|n| n.has_tag_name("link")) {
            let name = self.name_of(link, "<link>")?;
            let el = format!("link \"{name}\"");
            let here = link.range().start;
            if let Some(first) = link_lines.insert(name, here) {
                return Err(self.err(
                    link,
                    el,
                    format!("duplicate link name (first declared at line {})", self.lines.locate(first).line),
                    "give every <link> a unique name",
                ));
            }
            self.check_element(link, &el)?;
            let inertial = link.children().find(|n| n.has_tag_name("inertial"));
            if let Some(inertial) = inertial {
                for required in ["mass", "inertia"] {
                    if !inertial.children().any(|n| n.has_tag_name(required)) {
                        return Err(self.err(
                            inertial,
                            format!("{el} <inertial>"),
                            format!("<inertial> has no <{required}>"),
                            "an <inertial> needs <mass value=\"...\"/> and <inertia ixx=.. ixy=.. ixz=.. iyy=.. iyz=.. izz=../> \
                             (and optionally <origin xyz rpy>)",
                        ));
                    }
                }
            }
            locs.inertials.insert(el.clone(), inertial.unwrap_or(link).range().start);
            locs.elements.insert(el, here);
        }
        for joint in elements().filter(|n| n.has_tag_name("joint")) {
            let name = self.name_of(joint, "<joint>")?;
            let el = format!("joint \"{name}\"");
            let here = joint.range().start;
            if let Some(first) = joint_lines.insert(name, here) {
                return Err(self.err(
                    joint,
                    el,
                    format!("duplicate joint name (first declared at line {})", self.lines.locate(first).line),
                    "give every <joint> a unique name",
                ));
            }
            match joint.attribute("type") {
                Some(t) if JOINT_TYPES.contains(&t) => {}
                Some(t) => {
                    return Err(self.err(
                        joint,
                        el,
                        format!("unknown joint type \"{t}\""),
                        "use type=\"revolute\", \"continuous\", \"prismatic\" or \"fixed\" (URDF also defines \
                         floating, planar and spherical, which armgen does not support)",
                    ))
                }
                None => {
                    return Err(self.err(
                        joint,
                        el,
                        "the joint has no type attribute",
                        "add type=\"revolute\", \"continuous\", \"prismatic\" or \"fixed\"",
                    ))
                }
            }
            for role in ["parent", "child"] {
                let Some(r) = joint.children().find(|n| n.has_tag_name(role)) else {
                    return Err(self.err(
                        joint,
                        el,
                        format!("the joint has no <{role}> element"),
                        "every joint needs <parent link=\"...\"/> and <child link=\"...\"/>",
                    ));
                };
                if let Some(target) = r.attribute("link") {
                    if !link_lines.contains_key(target) {
                        return Err(self.err(
                            r,
                            el,
                            format!("<{role} link=\"{target}\"> names no <link>"),
                            "declare the link or correct the name",
                        ));
                    }
                }
            }
            self.check_element(joint, &el)?;
            self.check_limits(joint, &el)?;
            self.check_dynamics(joint, &el)?;
            let axis = joint.children().find(|n| n.has_tag_name("axis")).unwrap_or(joint);
            locs.elements.insert(format!("{el} <axis>"), axis.range().start);
            locs.elements.insert(el, here);
        }
        Ok(locs)
    }

    /// Effort and velocity limits of a moving joint must not be negative (0 means no limit, as
    /// in URDFs that write `effort="0"` for "not given"). Numbers were checked by
    /// [`Prepass::check_element`].
    fn check_limits(&self, joint: Node, el: &str) -> Result<()> {
        if joint.attribute("type") == Some("fixed") {
            return Ok(());
        }
        let Some(limit) = joint.children().find(|n| n.has_tag_name("limit")) else { return Ok(()) };
        for attr in ["effort", "velocity"] {
            let Some(a) = limit.attribute_node(attr) else { continue };
            if a.value().trim().parse::<f64>().is_ok_and(|v| v < 0.0) {
                let unit = if attr == "effort" { "N m, or N for a prismatic joint" } else { "rad/s or m/s" };
                return Err(Error::robot(
                    self.path,
                    format!("{el} <limit>"),
                    format!("{attr}=\"{}\" is negative", a.value()),
                    format!("give the largest {attr} as a positive number ({unit}); 0 means no limit"),
                )
                .at(self.pos(a.range_value().start)));
            }
        }
        Ok(())
    }

    /// `<dynamics damping friction>` of a moving joint must not be negative (friction opposes
    /// motion). Numbers were checked by [`Prepass::check_element`].
    fn check_dynamics(&self, joint: Node, el: &str) -> Result<()> {
        if joint.attribute("type") == Some("fixed") {
            return Ok(());
        }
        let Some(dynamics) = joint.children().find(|n| n.has_tag_name("dynamics")) else { return Ok(()) };
        for attr in ["damping", "friction"] {
            let Some(a) = dynamics.attribute_node(attr) else { continue };
            if a.value().trim().parse::<f64>().is_ok_and(|v| v < 0.0) {
                let (what, unit) = if attr == "damping" {
                    ("viscous friction", "N m s/rad, or N s/m for a prismatic joint")
                } else {
                    ("Coulomb friction", "N m, or N for a prismatic joint")
                };
                return Err(Error::robot(
                    self.path,
                    format!("{el} <dynamics>"),
                    format!("{attr}=\"{}\" is negative", a.value()),
                    format!("give the {what} as a number >= 0 ({unit}); friction opposes motion"),
                )
                .at(self.pos(a.range_value().start)));
            }
        }
        Ok(())
    }

    fn name_of<'n>(&self, node: Node<'n, '_>, what: &str) -> Result<&'n str> {
        match node.attribute("name") {
            Some(n) if !n.is_empty() => Ok(n),
            _ => Err(self.err(
                node,
                what,
                format!("{what} without a name attribute"),
                "give it a unique name=\"...\" (joints refer to links by name)",
            )),
        }
    }

    /// Nesting depth, xacro leftovers (iteratively: no recursion on hostile input).
    fn check_depth_and_xacro(&self, robot: Node) -> Result<()> {
        let mut stack = vec![(robot, 1usize)];
        while let Some((node, depth)) = stack.pop() {
            if depth > MAX_DEPTH {
                return Err(self.err(
                    node,
                    format!("<{}>", node.tag_name().name()),
                    format!("elements nested more than {MAX_DEPTH} deep"),
                    "a URDF nests a few levels (robot, link, visual, geometry, mesh); remove the deep nesting",
                ));
            }
            let xacro_attr = node.attributes().find(|a| a.value().contains("${") || a.value().contains("$("));
            if node.tag_name().namespace().is_some_and(|ns| XACRO_NS.contains(&ns)) || xacro_attr.is_some() {
                let what = match xacro_attr {
                    Some(a) => format!("attribute {}=\"{}\" is a xacro expression", a.name(), a.value()),
                    None => format!("<xacro:{}> is a xacro macro element", node.tag_name().name()),
                };
                return Err(self.err(
                    node,
                    format!("<{}>", node.tag_name().name()),
                    format!("{what}: this is an unexpanded xacro file, not a URDF"),
                    "expand it first: `xacro robot.urdf.xacro > robot.urdf`",
                ));
            }
            for c in node.children().filter(|n| n.is_element()) {
                stack.push((c, depth + 1));
            }
        }
        Ok(())
    }

    /// Required attributes, single children and numbers of `top` (a link or joint) and the
    /// elements inside it.
    fn check_element(&self, top: Node, el: &str) -> Result<()> {
        // Pre-order (document order, as errors are reported), skipping the ignored children of
        // a link.
        let mut stack = vec![top];
        while let Some(node) = stack.pop() {
            let skip = |c: &Node| node.has_tag_name("link") && !LINK_CHILDREN.contains(&c.tag_name().name());
            let children: Vec<Node> = node.children().filter(|c| c.is_element() && !skip(c)).collect();
            stack.extend(children.into_iter().rev());
            let tag = node.tag_name().name();
            let here = if node == top { el.to_string() } else { format!("{el} <{tag}>") };
            for &(_, attr) in REQUIRED.iter().filter(|(t, _)| *t == tag) {
                if node.attribute(attr).is_none() {
                    return Err(self.err(
                        node,
                        here,
                        format!("<{tag}> has no {attr} attribute"),
                        &required_fix(tag, attr),
                    ));
                }
            }
            if let Some((_, singles)) = SINGLE.iter().find(|(t, _)| *t == tag) {
                for single in singles.iter() {
                    let mut found = node.children().filter(|n| n.has_tag_name(*single));
                    if let (Some(_), Some(second)) = (found.next(), found.next()) {
                        return Err(self.err(
                            second,
                            here,
                            format!("more than one <{single}> in <{tag}>"),
                            &format!("keep one <{single}>"),
                        ));
                    }
                }
            }
            for &(_, attr, count) in NUMBERS.iter().filter(|(t, _, _)| *t == tag) {
                let Some(a) = node.attribute_node(attr) else { continue };
                let fix = match count {
                    1 => format!("write one finite number, e.g. {attr}=\"0.5\""),
                    _ => {
                        format!("write {count} finite numbers separated by spaces, e.g. {attr}=\"{}\"", example(count))
                    }
                };
                let tokens: Vec<&str> = a.value().split_whitespace().collect();
                let fail = |problem: String| {
                    Error::robot(self.path, here.clone(), problem, fix.clone()).at(self.pos(a.range_value().start))
                };
                if tokens.len() != count {
                    let n = tokens.len();
                    let numbers = if n == 1 { "number" } else { "numbers" };
                    return Err(fail(format!("{attr}=\"{}\" has {n} {numbers}, expected {count}", a.value())));
                }
                for t in tokens {
                    match t.parse::<f64>() {
                        Ok(v) if v.is_finite() => {}
                        Ok(_) => {
                            return Err(fail(format!("{attr}=\"{}\" contains {t}: not a finite number", a.value())))
                        }
                        Err(_) => return Err(fail(format!("{attr}=\"{}\": \"{t}\" is not a number", a.value()))),
                    }
                }
            }
        }
        Ok(())
    }
}

fn example(count: usize) -> &'static str {
    match count {
        3 => "0 0 1",
        _ => "0 0 0 1",
    }
}

fn required_fix(tag: &str, attr: &str) -> String {
    match tag {
        "inertia" => "give all six of ixx, ixy, ixz, iyy, iyz, izz (kg m², about the CoM; products may be 0)".into(),
        "limit" => {
            "give <limit effort=\"..\" velocity=\"..\" lower=\"..\" upper=\"..\"/> (velocity is required)".into()
        }
        "parent" | "child" => format!("write <{tag} link=\"name_of_a_link\"/>"),
        _ => format!("add the {attr} attribute to <{tag}>"),
    }
}
