//! The body tree: bodies (inside `<frame>`s too), their joints (several per body become a chain
//! of massless links), unique link and joint names, and the actuators' effort limits.

use super::*;

impl<'e> Builder<'e> {
    pub(super) fn actuators(&mut self, section: &'e El) -> Result<()> {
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

    pub(super) fn unique_link(&mut self, want: String) -> String {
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
    pub(super) fn children(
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

    pub(super) fn body(
        &mut self,
        b: &'e El,
        parent_link: usize,
        to_body_parent: Pose,
        childclass: Option<&'e str>,
    ) -> Result<()> {
        self.bodies += 1;
        if self.links.len() >= crate::desc::bounds::LINKS {
            return Err(self.err(
                b.at,
                "<body>",
                format!(
                    "the model has more than {} bodies and joint frames, the most armgen loads (each is a link and \
                     a possible task-space frame)",
                    crate::desc::bounds::LINKS
                ),
                "merge bodies that only carry geoms or sites into their parent (their inertia adds up), or split \
                 the model",
            ));
        }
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

    pub(super) fn unique_joint(&mut self, want: String) -> String {
        let mut name = want.clone();
        let mut k = 1;
        while self.joint_names.contains(&name) {
            k += 1;
            name = format!("{want}_{k}");
        }
        self.joint_names.insert(name.clone());
        name
    }

    pub(super) fn joint(
        &mut self,
        j: &'e El,
        childclass: Option<&'e str>,
        body: &str,
        unnamed: &mut usize,
    ) -> Result<JointSpec> {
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
}
