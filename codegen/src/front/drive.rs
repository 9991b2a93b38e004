//! The drive file: per-joint drive-train numbers ([`Drive`]: armature and friction) that
//! override what the robot file gave (the URDF's `<dynamics>`, a DH row's drive keys).
//!
//! ```toml
//! [joint.joint2]
//! armature = 0.012      # kg m² (kg for a prismatic joint): rotor inertia × gear ratio²
//! viscous = 0.35        # N m s/rad (N s/m)
//! coulomb = 0.6         # N m (N)
//! offset = 0.0          # N m (N), may be negative
//! velocity_scale = 0.01 # rad/s (m/s) of the Coulomb term's tanh, > 0
//! ```
//!
//! Every key is optional; a key given replaces the robot file's value, a key left out keeps it.
//! Joints not named keep theirs. By default the file `<robot stem>.drive.toml` next to the robot
//! file is read when it exists ([`default_path`]); [`crate::front::LoadOptions::drive`] names
//! one explicitly (then it must exist). Errors name the file, line:column, the joint and the key,
//! and say how to fix it: unknown keys and joints (listing the moving joints), fixed joints,
//! values that are not numbers, not finite, negative (armature, viscous, coulomb) or, for the
//! velocity scale, not positive (the checks of [`Drive::check_value`]).

use crate::desc::{Description, Drive, JointKind};
use crate::error::{Error, Location, Result};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use toml::Spanned;

/// The keys of a `[joint.<name>]` table.
pub const KEYS: [&str; 5] = ["armature", "viscous", "coulomb", "offset", "velocity_scale"];

/// The default drive file of a robot file: `<stem>.drive.toml` in the same folder
/// (`arm.urdf` → `arm.drive.toml`, `arm.toml` → `arm.drive.toml`).
pub fn default_path(robot: &Path) -> PathBuf {
    let stem = robot.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    robot.with_file_name(format!("{stem}.drive.toml"))
}

type Keys = BTreeMap<Spanned<String>, Spanned<toml::Value>>;

#[derive(Deserialize)]
struct File {
    #[serde(default)]
    joint: BTreeMap<Spanned<String>, Spanned<Keys>>,
}

/// Applies the drive file `path` (its text `text`) to `desc`: each key given replaces the value
/// of that joint's drive, and [`Description::drive_source`] records the file.
pub fn apply(desc: &mut Description, path: &Path, text: &str) -> Result<()> {
    let at = |offset: usize| Some(Location::of_offset(text, offset));
    let err = |element: String, problem: String, fix: String, offset: usize| {
        Error::robot(path, element, problem, fix).at(at(offset))
    };
    let top: BTreeMap<Spanned<String>, Spanned<toml::Value>> = toml::from_str(text).map_err(|e| {
        Error::robot(
            path,
            "TOML",
            format!("not well-formed: {}", e.message()),
            "correct the TOML syntax at this position (toml.io)",
        )
        .at(e.span().and_then(|s| at(s.start)))
    })?;
    if let Some((k, _)) = top.iter().find(|(k, _)| k.get_ref() != "joint") {
        return Err(err(
            format!("key \"{}\"", k.get_ref()),
            format!("unknown key \"{}\"", k.get_ref()),
            "a drive file holds only [joint.<name>] tables (keys: armature, viscous, coulomb, offset, velocity_scale)"
                .into(),
            k.span().start,
        ));
    }
    let file: File = toml::from_str(text).map_err(|e| {
        let msg = e.message();
        let problem = match msg.strip_prefix("invalid type: ") {
            Some(rest) => {
                let (found, expected) = rest.split_once(", expected ").unwrap_or((rest, "a table"));
                format!("expected {}, found {found}", expected.replace("a map", "a table"))
            }
            None => msg.to_string(),
        };
        Error::robot(
            path,
            "[joint]",
            problem,
            "write one table per joint: [joint.<name>] with keys armature, viscous, coulomb, offset, velocity_scale",
        )
        .at(e.span().and_then(|s| at(s.start)))
    })?;
    let moving: Vec<String> = desc.joints.iter().filter(|j| j.kind.is_actuated()).map(|j| j.name.clone()).collect();
    for (name, keys) in &file.joint {
        let name_str = name.get_ref();
        let el = format!("[joint.{}]", toml_key(name_str));
        let Some(joint) = desc.joints.iter_mut().find(|j| &j.name == name_str) else {
            return Err(err(
                el,
                format!("the robot has no joint \"{name_str}\""),
                format!("name one of the robot's moving joints: {}", moving.join(", ")),
                name.span().start,
            ));
        };
        if joint.kind == JointKind::Fixed {
            return Err(err(
                el,
                format!("joint \"{name_str}\" is fixed: it has no drive"),
                format!("remove the table, or name one of the robot's moving joints: {}", moving.join(", ")),
                name.span().start,
            ));
        }
        let mut drive = joint.drive;
        for (key, value) in keys.get_ref() {
            let k = key.get_ref().as_str();
            let el = format!("{el} key \"{k}\"");
            let slot = match k {
                "armature" => &mut drive.armature,
                "viscous" => &mut drive.viscous,
                "coulomb" => &mut drive.coulomb,
                "offset" => &mut drive.offset,
                "velocity_scale" => &mut drive.velocity_scale,
                _ => {
                    let hint = match k {
                        "damping" | "friction" => " (URDF's <dynamics> damping is viscous, its friction is coulomb)",
                        _ => "",
                    };
                    return Err(err(
                        el,
                        format!("unknown key \"{k}\""),
                        format!("use the keys {}{hint}", KEYS.join(", ")),
                        key.span().start,
                    ));
                }
            };
            let v = match value.get_ref() {
                toml::Value::Float(v) => *v,
                toml::Value::Integer(v) => *v as f64,
                other => {
                    return Err(err(
                        el,
                        format!("expected a number, found {} {other}", other.type_str()),
                        format!("write {k} = <number> ({})", Drive::unit(k)),
                        value.span().start,
                    ))
                }
            };
            Drive::check_value(k, v).map_err(|(problem, fix)| err(el, problem, fix, value.span().start))?;
            *slot = v;
        }
        joint.drive = drive;
    }
    desc.drive_source = Some(path.to_path_buf());
    Ok(())
}

/// A joint name as a TOML key (bare when it can be, quoted otherwise), for messages.
fn toml_key(name: &str) -> String {
    if !name.is_empty() && name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-') {
        name.to_string()
    } else {
        format!("{:?}", name)
    }
}
