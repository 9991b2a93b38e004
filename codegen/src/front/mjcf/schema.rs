//! The names MuJoCo knows: elements of the sections armgen reads (`<worldbody>` and its bodies,
//! `<default>`, `<actuator>`, `<compiler>`, `<option>`) and their attributes. MuJoCo refuses a
//! model with an unknown element or attribute there, so armgen does too (a misspelt `rnage=`
//! would otherwise be a joint without limits), with a "did you mean" when a known name is close.
//! Sections armgen ignores (`<visual>`, `<asset>`, `<contact>`, `<sensor>`, ...) are not checked.

use super::*;

/// The top-level sections of `<mujoco>`.
const SECTIONS: &[&str] = &[
    "compiler",
    "option",
    "size",
    "visual",
    "statistic",
    "default",
    "extension",
    "custom",
    "asset",
    "worldbody",
    "contact",
    "deformable",
    "equality",
    "tendon",
    "actuator",
    "sensor",
    "keyframe",
    "include",
];

/// Elements allowed in `<worldbody>`, `<body>` and `<frame>`.
const BODY_CHILDREN: &[&str] = &[
    "body",
    "frame",
    "joint",
    "freejoint",
    "geom",
    "site",
    "camera",
    "light",
    "inertial",
    "composite",
    "flexcomp",
    "plugin",
    "attach",
    "replicate",
    "include",
];

/// Elements of `<actuator>` (and of `<default>`, with the element types defaults set).
const ACTUATORS: &[&str] =
    &["general", "motor", "position", "velocity", "intvelocity", "damper", "cylinder", "muscle", "adhesion", "plugin"];

const DEFAULT_CHILDREN: &[&str] = &[
    "default",
    "mesh",
    "material",
    "joint",
    "geom",
    "site",
    "camera",
    "light",
    "pair",
    "equality",
    "tendon",
    "general",
    "motor",
    "position",
    "velocity",
    "intvelocity",
    "damper",
    "cylinder",
    "muscle",
    "adhesion",
];

const ORIENT: &[&str] = &["quat", "axisangle", "xyaxes", "zaxis", "euler"];

const ACTUATOR_COMMON: &[&str] = &[
    "name",
    "class",
    "group",
    "ctrllimited",
    "forcelimited",
    "actlimited",
    "ctrlrange",
    "forcerange",
    "actrange",
    "lengthrange",
    "gear",
    "cranklength",
    "joint",
    "jointinparent",
    "tendon",
    "cranksite",
    "site",
    "refsite",
    "body",
    "user",
    "actdim",
    "dyntype",
    "gaintype",
    "biastype",
    "dynprm",
    "gainprm",
    "biasprm",
    "actearly",
    "kp",
    "kv",
    "dampratio",
    "timeconst",
    "inheritrange",
    "area",
    "diameter",
    "bias",
    "range",
    "force",
    "scale",
    "lmin",
    "lmax",
    "vmax",
    "fpmax",
    "fvmax",
    "tausmooth",
    "gain",
    "plugin",
    "instance",
];

/// The attributes MuJoCo knows on an element this module checks (`None`: not checked).
fn attributes(tag: &str) -> Option<Vec<&'static str>> {
    let own: &[&str] = match tag {
        "mujoco" => &["model"],
        "compiler" => &[
            "autolimits",
            "boundmass",
            "boundinertia",
            "settotalmass",
            "balanceinertia",
            "strippath",
            "coordinate",
            "angle",
            "fitaabb",
            "eulerseq",
            "meshdir",
            "texturedir",
            "discardvisual",
            "convexhull",
            "usethread",
            "fusestatic",
            "inertiafromgeom",
            "inertiagrouprange",
            "exactmeshinertia",
            "assetdir",
            "alignfree",
            "saveinertial",
            "maxhullvert",
        ],
        "option" => &[
            "timestep",
            "apirate",
            "impratio",
            "tolerance",
            "ls_tolerance",
            "noslip_tolerance",
            "ccd_tolerance",
            "mpr_tolerance",
            "gravity",
            "wind",
            "magnetic",
            "density",
            "viscosity",
            "o_margin",
            "o_solref",
            "o_solimp",
            "o_friction",
            "integrator",
            "collision",
            "cone",
            "jacobian",
            "solver",
            "iterations",
            "ls_iterations",
            "noslip_iterations",
            "ccd_iterations",
            "mpr_iterations",
            "sdf_iterations",
            "sdf_initpoints",
            "actuatorgroupdisable",
            "sleep_tolerance",
        ],
        "worldbody" => &["childclass"],
        "default" => &["class"],
        "body" => &["name", "childclass", "pos", "mocap", "gravcomp", "user", "sleep"],
        "frame" => &["name", "childclass", "pos"],
        "joint" => &[
            "name",
            "class",
            "type",
            "group",
            "pos",
            "axis",
            "springdamper",
            "limited",
            "actuatorfrclimited",
            "solreflimit",
            "solimplimit",
            "solreffriction",
            "solimpfriction",
            "stiffness",
            "range",
            "actuatorfrcrange",
            "actuatorgravcomp",
            "margin",
            "ref",
            "springref",
            "armature",
            "damping",
            "frictionloss",
            "user",
        ],
        "freejoint" => &["name", "group", "align"],
        "geom" => &[
            "name",
            "class",
            "type",
            "contype",
            "conaffinity",
            "condim",
            "group",
            "priority",
            "size",
            "material",
            "friction",
            "mass",
            "density",
            "shellinertia",
            "solmix",
            "solref",
            "solimp",
            "margin",
            "gap",
            "fromto",
            "pos",
            "hfield",
            "mesh",
            "fitscale",
            "rgba",
            "fluidshape",
            "fluidcoef",
            "user",
        ],
        "site" => &["name", "class", "type", "group", "pos", "material", "size", "fromto", "rgba", "user"],
        "inertial" => &["pos", "mass", "diaginertia", "fullinertia"],
        t if ACTUATORS.contains(&t) && t != "plugin" => ACTUATOR_COMMON,
        _ => return None,
    };
    let mut v = own.to_vec();
    if matches!(tag, "body" | "frame" | "geom" | "site" | "inertial") {
        v.extend_from_slice(ORIENT);
    }
    Some(v)
}

/// The closest of `known` to `name` within two edits, for a "did you mean".
fn closest<'a>(name: &str, known: &[&'a str]) -> Option<&'a str> {
    // Edit distance with transpositions (optimal string alignment): `rnage` is one edit from
    // `range`, two from `name`.
    let d = |a: &str, b: &str| {
        let (a, b): (Vec<char>, Vec<char>) = (a.chars().collect(), b.chars().collect());
        let mut t = vec![vec![0usize; b.len() + 1]; a.len() + 1];
        for (i, row) in t.iter_mut().enumerate() {
            row[0] = i;
        }
        for (j, x) in t[0].iter_mut().enumerate() {
            *x = j;
        }
        for i in 1..=a.len() {
            for j in 1..=b.len() {
                let cost = usize::from(a[i - 1] != b[j - 1]);
                let mut v = (t[i - 1][j - 1] + cost).min(t[i - 1][j] + 1).min(t[i][j - 1] + 1);
                if i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1] {
                    v = v.min(t[i - 2][j - 2] + 1);
                }
                t[i][j] = v;
            }
        }
        t[a.len()][b.len()]
    };
    if name.chars().count() > 64 {
        return None;
    }
    known.iter().map(|k| (d(name, k), *k)).filter(|(n, _)| *n <= 2).min_by_key(|(n, _)| *n).map(|(_, k)| k)
}

impl<'e> Builder<'e> {
    /// Refuses unknown elements and attributes where MuJoCo would ([`attributes`]).
    pub(super) fn check_names(&self, root: &'e El) -> Result<()> {
        // A worklist (no recursion on deep trees): (element, the set its children come from).
        let mut work: Vec<(&El, &[&str])> = vec![(root, SECTIONS)];
        while let Some((el, allowed)) = work.pop() {
            self.check_attributes(el)?;
            for c in &el.children {
                if !allowed.contains(&c.tag.as_str()) {
                    let hint = match closest(&c.tag, allowed) {
                        Some(k) => format!("did you mean <{k}>? "),
                        None => String::new(),
                    };
                    return Err(self.err(
                        c.at,
                        format!("<{}>", c.tag),
                        format!("unknown element <{}> in <{}> (MuJoCo refuses it too)", c.tag, el.tag),
                        format!("{hint}<{}> holds {}", el.tag, allowed.join(", ")),
                    ));
                }
                let inner: Option<&[&str]> = match (el.tag.as_str(), c.tag.as_str()) {
                    (_, "worldbody" | "body" | "frame") => Some(BODY_CHILDREN),
                    (_, "actuator") => Some(ACTUATORS),
                    (_, "default") => Some(DEFAULT_CHILDREN),
                    // (any other element: its attributes only)
                    _ => None,
                };
                match inner {
                    Some(set) => work.push((c, set)),
                    None => self.check_attributes(c)?,
                }
            }
        }
        Ok(())
    }

    fn check_attributes(&self, el: &El) -> Result<()> {
        let Some(known) = attributes(&el.tag) else { return Ok(()) };
        for a in &el.attrs {
            // (namespaced attributes, e.g. xmlns or xml:lang, are XML's, not MuJoCo's)
            if known.contains(&a.name.as_str()) || a.name.contains(':') || a.name.starts_with("xmlns") {
                continue;
            }
            let hint = match closest(&a.name, &known) {
                Some(k) => format!("did you mean {k}=? "),
                None => String::new(),
            };
            return Err(self.err(
                a.at,
                format!("<{}>", el.tag),
                format!("unknown attribute {}=\"{}\" (MuJoCo refuses it too)", a.name, a.value),
                format!("{hint}<{}> takes {}", el.tag, known.join(", ")),
            ));
        }
        Ok(())
    }
}
