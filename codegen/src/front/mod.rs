//! Front ends: robot files → [`crate::desc::Description`]. The only modules that know file formats.
//!
//! Every input file goes through [`read_input`] first: it refuses what is not a regular file
//! (FIFO, device, folder) before reading, reads at most [`MAX_INPUT_BYTES`], and refuses text
//! that is not UTF-8, naming the byte. The work a robot costs is bounded before any of it is
//! done: [`LoadOptions::max_dof`] refuses robots with more degrees of freedom than the limit.

pub mod dh;
pub mod drive;
pub mod mjcf;
pub mod urdf;

use crate::desc::{Description, InertiaPolicy};
use crate::error::{Error, Location, Result};
use std::path::{Path, PathBuf};

/// Largest input file read (64 MiB). The largest real URDFs (humanoids with inline meshes
/// stripped) are a few MB; a file past this is almost certainly not a robot description.
/// [`LoadOptions::max_input_bytes`] overrides it.
pub const MAX_INPUT_BYTES: u64 = 64 << 20;

/// Default [`LoadOptions::max_dof`]. Generation time, memory and code size grow faster than the
/// square of the DOF (the mass and Coriolis matrices have n² entries, each a sum over the chain);
/// docs/bad-input.md gives measured costs. Real arms, legged robots and humanoids
/// have well under this.
pub const DEFAULT_MAX_DOF: usize = 64;

/// How to load a robot file.
#[derive(Clone, Debug, PartialEq)]
pub struct LoadOptions {
    /// Take every angle and axis as written: no snapping of angles within
    /// [`crate::desc::ANGLE_SNAP`] of a multiple of π/2 or of axis components below it (default
    /// false: snap, record what was snapped in [`Description::snapped`] and warn).
    pub exact: bool,
    /// Refuse robots with more actuated joints than this (default [`DEFAULT_MAX_DOF`]).
    pub max_dof: usize,
    /// Refuse input files larger than this many bytes (default [`MAX_INPUT_BYTES`]).
    pub max_input_bytes: u64,
    /// The drive file to apply ([`drive`]); it must exist. `None` (default): the robot's
    /// `<stem>.drive.toml` next to it ([`drive::default_path`]) when that exists, else none.
    pub drive: Option<PathBuf>,
    /// What to do with inertias that violate the triangle inequality (default
    /// [`InertiaPolicy::Auto`]: balance negligible violations, refuse the others).
    pub inertia: InertiaPolicy,
}

impl Default for LoadOptions {
    fn default() -> Self {
        LoadOptions {
            exact: false,
            max_dof: DEFAULT_MAX_DOF,
            max_input_bytes: MAX_INPUT_BYTES,
            drive: None,
            inertia: InertiaPolicy::Auto,
        }
    }
}

impl LoadOptions {
    /// Sets [`LoadOptions::exact`].
    pub fn exact(mut self, exact: bool) -> Self {
        self.exact = exact;
        self
    }
    /// Sets [`LoadOptions::max_dof`].
    pub fn max_dof(mut self, max_dof: usize) -> Self {
        self.max_dof = max_dof;
        self
    }
    /// Sets [`LoadOptions::inertia`].
    pub fn inertia(mut self, policy: InertiaPolicy) -> Self {
        self.inertia = policy;
        self
    }
    /// Sets [`LoadOptions::drive`].
    pub fn drive(mut self, drive: impl Into<PathBuf>) -> Self {
        self.drive = Some(drive.into());
        self
    }
}

/// Loads a robot from a `.urdf` file or a DH `.toml` file with the default options
/// ([`load_with`]).
pub fn load(path: &Path) -> Result<Description> {
    load_with(path, &LoadOptions::default())
}

/// Loads a robot from a `.urdf` file or a DH `.toml` file, chosen by extension, and checks it
/// ([`Description::validate`]), then applies its drive file ([`LoadOptions::drive`]). Errors
/// name the file, the element, the problem and the fix, with line and column where the front end
/// knows them.
pub fn load_with(path: &Path, opts: &LoadOptions) -> Result<Description> {
    let kind = Kind::of(path)?;
    let text = read_input_limited(path, "robot file", opts.max_input_bytes)?;
    let mut desc = kind.parse(path, &text, opts)?;
    if let Some((drive_path, drive_text)) = read_drive(path, opts)? {
        apply_drive(&mut desc, &drive_path, &drive_text)?;
    }
    Ok(desc)
}

/// The drive file to apply to the robot in `path` and its text: the explicit
/// [`LoadOptions::drive`] (an error if it does not exist), else the default
/// [`drive::default_path`] when it exists, else `None`.
pub fn read_drive(path: &Path, opts: &LoadOptions) -> Result<Option<(PathBuf, String)>> {
    let drive_path = match &opts.drive {
        Some(p) => {
            if std::fs::symlink_metadata(p).is_err() {
                return Err(Error::Input {
                    path: p.clone(),
                    location: None,
                    what: "drive file".into(),
                    problem: "does not exist".into(),
                    fix: "give the path of an existing drive file (--drive FILE, Config::drive), or leave the option \
                          out to use <robot stem>.drive.toml next to the robot file when there is one"
                        .into(),
                });
            }
            p.clone()
        }
        None => {
            let p = drive::default_path(path);
            if std::fs::symlink_metadata(&p).is_err() {
                return Ok(None);
            }
            p
        }
    };
    let text = read_input_limited(&drive_path, "drive file", opts.max_input_bytes)?;
    Ok(Some((drive_path, text)))
}

/// Loads a robot twice from one read of the file: as `opts` say, and — when that snapped anything
/// ([`Description::snapped`]) — taken as written (`exact`), for comparing the two (e.g. the
/// check's "snapped against as written" row: build the reference of both with
/// [`Description::to_reference`]). The second is `None` when loading was exact or nothing was
/// snapped, so the two would be identical.
pub fn load_with_as_written(path: &Path, opts: &LoadOptions) -> Result<(Description, Option<Description>)> {
    let kind = Kind::of(path)?;
    let text = read_input_limited(path, "robot file", opts.max_input_bytes)?;
    let drive_file = read_drive(path, opts)?;
    let mut desc = kind.parse(path, &text, opts)?;
    if let Some((p, t)) = &drive_file {
        apply_drive(&mut desc, p, t)?;
    }
    if opts.exact || desc.snapped.is_empty() {
        return Ok((desc, None));
    }
    let mut exact = kind.parse(path, &text, &LoadOptions { exact: true, ..opts.clone() })?;
    if let Some((p, t)) = &drive_file {
        apply_drive(&mut exact, p, t)?;
    }
    Ok((desc, Some(exact)))
}

/// Applies a drive file ([`drive::apply`]) and runs the description checks again on the result
/// (the numbers' bounds and the mass matrix): the drive file's values pass the same checks as
/// the robot file's own.
pub fn apply_drive(desc: &mut Description, path: &Path, text: &str) -> Result<()> {
    drive::apply(desc, path, text)?;
    desc.validate()?;
    desc.check_mass_matrix()
}

/// The numeric reference of the robot in `path` taken as written (no snapping), whatever
/// `opts.exact` says.
pub fn as_written_reference(path: &Path, opts: &LoadOptions) -> Result<armgen_runtime::reference::Tree> {
    Ok(load_with(path, &LoadOptions { exact: true, ..opts.clone() })?.to_reference())
}

/// Parses robot text (a URDF or a DH table, chosen by the extension of `path`) as [`load_with`]
/// does, without reading the file (and without a drive file: apply one with [`drive::apply`]).
pub fn parse_with(path: &Path, text: &str, opts: &LoadOptions) -> Result<Description> {
    Kind::of(path)?.parse(path, text, opts)
}

#[derive(Clone, Copy)]
enum Kind {
    Urdf,
    Xml,
    Dh,
}

impl Kind {
    fn of(path: &Path) -> Result<Kind> {
        let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
        match ext.as_str() {
            "urdf" => Ok(Kind::Urdf),
            // MJCF when the root element is <mujoco>, else URDF (decided on the text).
            "xml" => Ok(Kind::Xml),
            "toml" => Ok(Kind::Dh),
            _ => Err(Error::robot(
                path,
                "file name",
                format!("unknown robot file type \".{ext}\""),
                "give a .urdf file, an MJCF model as .xml or a DH table as .toml (xacro files must be expanded to .urdf first: `xacro robot.urdf.xacro > robot.urdf`)",
            )),
        }
    }

    fn parse(self, path: &Path, text: &str, opts: &LoadOptions) -> Result<Description> {
        match self {
            // (the URDF front end runs the tree checks itself, to give their errors line numbers)
            Kind::Urdf => urdf::parse_with(path, text, opts),
            Kind::Xml if mjcf::looks_like_mjcf(text) => mjcf::parse_with(path, text, opts),
            Kind::Xml => urdf::parse_with(path, text, opts),
            Kind::Dh => {
                let desc = dh::parse_with(path, text, opts)?;
                crate::model::Model::from_description(&desc)?;
                desc.check_mass_matrix()?;
                Ok(desc)
            }
        }
    }
}

/// Refuses a description with more degrees of freedom than `opts.max_dof`, before any work that
/// grows with them is done. Front ends call it right after building the description.
pub fn check_size(desc: &Description, opts: &LoadOptions) -> Result<()> {
    if desc.links.len() > crate::desc::bounds::LINKS {
        return Err(Error::robot(
            &desc.source,
            "kinematic tree",
            format!(
                "the robot has {} links, more than the limit of {} (each link is a possible task-space frame)",
                desc.links.len(),
                crate::desc::bounds::LINKS
            ),
            "merge links fixed to each other (their inertia adds up), or split the robot into smaller subtrees",
        ));
    }
    let dof = desc.joints.iter().filter(|j| j.kind.is_actuated()).count();
    if dof > opts.max_dof {
        return Err(Error::robot(
            &desc.source,
            "kinematic tree",
            format!(
                "the robot has {dof} degrees of freedom, more than the limit of {} (generation time, memory and \
                 code size grow faster than the square of the DOF; {} links, {} joints)",
                opts.max_dof,
                desc.links.len(),
                desc.joints.len()
            ),
            format!(
                "raise the limit if you mean it: --max-dof {dof} (build.rs: Config::max_dof; library: \
                 LoadOptions::max_dof), or split the robot into smaller subtrees"
            ),
        ));
    }
    Ok(())
}

/// Reads an input file (`what` names it in errors, e.g. `robot file`, `controller spec`) with the
/// limit [`MAX_INPUT_BYTES`]: see [`read_input_limited`].
pub fn read_input(path: &Path, what: &str) -> Result<String> {
    read_input_limited(path, what, MAX_INPUT_BYTES)
}

/// Reads an input file as UTF-8 text, refusing — with an [`Error::Input`] that says why and how
/// to fix it — anything that is not a regular file (checked on the opened file before reading,
/// so a FIFO or device never blocks or streams), files larger than `limit` bytes (read through
/// a bounded reader, so a file growing meanwhile cannot exceed it), and text that is not UTF-8
/// (naming the first bad byte and its line:column). Errors opening or reading are
/// [`Error::Read`].
pub fn read_input_limited(path: &Path, what: &str, limit: u64) -> Result<String> {
    read_input_budget(path, what, limit, 0)
}

/// [`read_input_limited`] for one of several files that share the limit `limit` (an MJCF model
/// and its includes): `used` bytes of it went to the files read before, and the error says so.
pub fn read_input_budget(path: &Path, what: &str, limit: u64, used: u64) -> Result<String> {
    let total = limit;
    let limit = total.saturating_sub(used);
    let too_large = |size: String| {
        let problem = if used == 0 {
            format!("is {size}, larger than the input limit of {}", bytes(total))
        } else {
            format!(
                "is {size}: with the {} of the files read before it for this model, more than the input limit \
                 of {} for all of them together",
                bytes(used),
                bytes(total)
            )
        };
        let fix = "give the robot description itself (strip inline meshes or generated content), or raise the limit \
                   (library: LoadOptions::max_input_bytes)";
        (problem, fix.to_string())
    };
    let buf = crate::files::read_bounded(path, what, limit, &too_large)?;
    String::from_utf8(buf).map_err(|e| {
        let at = e.utf8_error().valid_up_to();
        let bytes = e.as_bytes();
        // The prefix is valid UTF-8, so the position can be given as line:column too.
        let prefix = std::str::from_utf8(&bytes[..at]).unwrap_or("");
        let location = Location::of_offset(prefix, prefix.len());
        let byte = bytes.get(at).copied().unwrap_or(0);
        Error::Input {
            path: path.into(),
            location: Some(location),
            what: what.into(),
            problem: format!("not UTF-8 text: byte {at} (0x{byte:02x}) does not start a valid UTF-8 character"),
            fix: "save the file as UTF-8 (e.g. `iconv -f LATIN1 -t UTF-8 file > file.utf8`); URDF and TOML are \
                  UTF-8 text"
                .into(),
        }
    })
}

/// `n` bytes in the largest binary unit that keeps it readable.
fn bytes(n: u64) -> String {
    match n {
        n if n >= 1 << 30 => format!("{:.1} GiB", n as f64 / (1u64 << 30) as f64),
        n if n >= 1 << 20 => format!("{:.1} MiB", n as f64 / (1u64 << 20) as f64),
        n if n >= 1 << 10 => format!("{:.1} KiB", n as f64 / 1024.0),
        n => format!("{n} bytes"),
    }
}
