//! The library API: a builder in the style of `prost-build`, a pure [`Generator::generate`]
//! that returns files in memory, and a thin [`Output::write`] that writes them atomically and
//! only when their content changed.

use crate::back::{self, c::COptions, names, rust::RustOptions, Precision, Unit};
use crate::control::{design::Design, spec::Spec, ControlUnit};
use crate::derive::functions::dynamics_functions;
use crate::desc::Description;
use crate::error::{Error, Result};
use crate::model::Model;
use std::path::{Path, PathBuf};

/// Output language.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Lang {
    /// C99 header + source.
    C,
    /// A Rust module.
    Rust,
}

impl std::str::FromStr for Lang {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "c" | "C" => Ok(Lang::C),
            "rust" | "rs" => Ok(Lang::Rust),
            _ => Err(Error::Option {
                option: "--lang".into(),
                problem: format!("unknown language \"{s}\""),
                fix: "use c or rust".into(),
            }),
        }
    }
}

/// Configures and runs code generation for one robot.
#[derive(Clone, Debug)]
pub struct Generator {
    desc: Description,
    name: Option<String>,
    langs: Vec<Lang>,
    precision: Precision,
    runtime_path: Option<String>,
    controller: Option<Design>,
}

/// One generated file.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct File {
    /// File name relative to the output folder.
    pub name: String,
    /// Contents.
    pub contents: String,
}

/// Everything generated for one robot, in memory.
#[derive(Clone, Debug)]
pub struct Output {
    /// The files, in a deterministic order.
    pub files: Vec<File>,
    /// The unit that was printed (functions with their operation counts).
    pub unit: Unit,
    /// The derivation model.
    pub model: Model,
    /// Warnings from the front end.
    pub warnings: Vec<String>,
    /// The controllers that were printed (when a controller was requested).
    pub control: Option<ControlUnit>,
}

/// What [`Output::write`] did to one file.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Written {
    /// The path.
    pub path: PathBuf,
    /// False when the file already had this content and was left untouched.
    pub changed: bool,
}

impl Generator {
    /// Loads a robot from a `.urdf` or DH `.toml` file.
    pub fn from_file(path: impl AsRef<Path>) -> Result<Self> {
        Ok(Self::from_description(crate::front::load(path.as_ref())?))
    }

    /// Starts from an already-loaded description.
    pub fn from_description(desc: Description) -> Self {
        Generator {
            desc,
            name: None,
            langs: vec![Lang::C, Lang::Rust],
            precision: Precision::F64,
            runtime_path: None,
            controller: None,
        }
    }

    /// Overrides the identifier prefix / module name (default: the robot's sanitised name).
    pub fn name(&mut self, name: &str) -> &mut Self {
        self.name = Some(name.to_string());
        self
    }

    /// Overrides gravity (m/s², root-link coordinates).
    pub fn gravity(&mut self, g: [f64; 3]) -> &mut Self {
        self.desc.gravity = g.into();
        self
    }

    /// Chooses the output languages (default: C and Rust).
    pub fn langs(&mut self, langs: &[Lang]) -> &mut Self {
        self.langs = langs.to_vec();
        self.langs.sort();
        self.langs.dedup();
        self
    }

    /// Chooses the floating-point precision (default f64).
    pub fn precision(&mut self, p: Precision) -> &mut Self {
        self.precision = p;
        self
    }

    /// Path of the runtime crate as the generated Rust names it (default `::armgen_runtime`).
    pub fn runtime_path(&mut self, path: &str) -> &mut Self {
        self.runtime_path = Some(path.to_string());
        self
    }

    /// The loaded description.
    pub fn description(&self) -> &Description {
        &self.desc
    }

    /// Also generates the controllers described by the TOML controller spec at `spec` (see
    /// [`crate::control::spec`]): loads it and runs every design check now, so a bad spec fails
    /// here, before anything is generated or written. [`Generator::generate`] then also emits
    /// `<name>_control.{h,c,rs}`.
    pub fn controller(&mut self, spec: impl AsRef<Path>) -> Result<&mut Self> {
        self.controller_recorded(spec.as_ref(), spec.as_ref().to_path_buf())
    }

    /// [`Generator::controller`], reading `path` but naming it `recorded` in messages and banners
    /// (the bundle records workspace-relative paths).
    pub(crate) fn controller_recorded(&mut self, path: &Path, recorded: PathBuf) -> Result<&mut Self> {
        let model = Model::from_description(&self.desc)?;
        let text = std::fs::read_to_string(path).map_err(|source| Error::Read { path: recorded.clone(), source })?;
        let spec = Spec::parse(&text, &recorded, &model)?;
        self.controller = Some(self.design(&spec, &model)?);
        Ok(self)
    }

    /// Also generates controllers with the built-in default spec (derived from the robot; the
    /// design notes say what was chosen, see [`Generator::controller_design`]).
    pub fn default_controller(&mut self) -> Result<&mut Self> {
        let model = Model::from_description(&self.desc)?;
        self.controller = Some(self.design(&Spec::default_spec(), &model)?);
        Ok(self)
    }

    fn design(&self, spec: &Spec, model: &Model) -> Result<Design> {
        let reference = armgen_runtime::reference::Model::new(&self.desc.to_reference()).map_err(|e| {
            Error::robot(&self.desc.source, "kinematic tree", e.to_string(), "see the reference's message")
        })?;
        crate::control::design::design(spec, model, &reference, &self.desc.source)
    }

    /// The controller design (constants, checks and notes), when a controller was requested.
    pub fn controller_design(&self) -> Option<&Design> {
        self.controller.as_ref()
    }

    /// Every input file: the robot description and, when given, the controller spec (for
    /// `cargo:rerun-if-changed`).
    pub fn inputs(&self) -> Vec<PathBuf> {
        let mut v = vec![self.desc.source.clone()];
        v.extend(self.controller.as_ref().and_then(|d| d.spec.clone()));
        v
    }

    /// Runs the pipeline and returns the files in memory. Writes nothing.
    pub fn generate(&self) -> Result<Output> {
        // A description built in code (`from_description`) gets the checks a loaded file got.
        self.desc.validate()?;
        let model = Model::from_description(&self.desc)?;
        let name = names::snake(self.name.as_deref().unwrap_or(&self.desc.name));
        let unit = Unit {
            name: name.clone(),
            title: format!("Rigid-body dynamics of \"{}\" ({} DOF).", self.desc.name, model.dof()),
            banner: format!(
                "@generated by armgen {} from {} (gravity {:?} m/s^2). Do not edit.",
                env!("CARGO_PKG_VERSION"),
                self.desc.source.display().to_string().replace('\\', "/"),
                [model.gravity[0], model.gravity[1], model.gravity[2]],
            ),
            joints: model.joint_names(),
            functions: dynamics_functions(&model),
        };
        let mut warnings = self.desc.warnings.clone();
        let control = match &self.controller {
            None => None,
            // Controllers are f64 only (until f32 controllers exist): the dynamics are generated
            // and the controller is skipped, with a warning.
            Some(_) if self.precision != Precision::F64 => {
                warnings.push(
                    "controllers are generated in f64 only: skipped the controller of this f32 output \
                     (generate with --precision f64 for <name>_control.*)"
                        .into(),
                );
                None
            }
            Some(design) => {
                let spec = design
                    .spec
                    .as_ref()
                    .map_or("the default spec".to_string(), |p| p.display().to_string().replace('\\', "/"));
                let banner = format!(
                    "@generated by armgen {} from {} and {spec}. Do not edit.",
                    env!("CARGO_PKG_VERSION"),
                    self.desc.source.display().to_string().replace('\\', "/"),
                );
                Some(ControlUnit::new(&model, design, &name, banner))
            }
        };
        let mut files = Vec::new();
        for lang in &self.langs {
            let printed = match lang {
                Lang::C => back::c::emit(&unit, &COptions { precision: self.precision })?,
                Lang::Rust => back::rust::emit(
                    &unit,
                    &RustOptions { precision: self.precision, runtime_path: self.runtime_path.clone() },
                )?,
            };
            files.extend(printed.into_iter().map(|(name, contents)| File { name, contents }));
            if let Some(cu) = &control {
                let printed = match lang {
                    Lang::C => back::plan::c::emit(cu)?,
                    Lang::Rust => back::plan::rust::emit(
                        cu,
                        &RustOptions { precision: self.precision, runtime_path: self.runtime_path.clone() },
                    )?,
                };
                files.extend(printed.into_iter().map(|(name, contents)| File { name, contents }));
            }
        }
        Ok(Output { files, unit, model, warnings, control })
    }
}

impl Output {
    /// Writes every file into `dir`; see [`write_files`].
    pub fn write(&self, dir: &Path) -> Result<Vec<Written>> {
        write_files(&self.files, dir)
    }
}

#[cfg(unix)]
fn default_permissions(_: &std::fs::File) -> std::io::Result<std::fs::Permissions> {
    use std::os::unix::fs::PermissionsExt;
    Ok(std::fs::Permissions::from_mode(0o644))
}
#[cfg(not(unix))]
fn default_permissions(f: &std::fs::File) -> std::io::Result<std::fs::Permissions> {
    Ok(f.metadata()?.permissions())
}

/// Writes `files` into `dir` (created if missing). Each file is written to a temporary file in
/// the same folder and renamed into place, so a reader never sees half a file; a file whose
/// content is unchanged is not touched (its modification time stays). Callers generate every
/// file before writing the first, so a generation error writes nothing. All temporary files are
/// written before the first rename, so an unwritable folder, a full disk or a folder standing
/// where a file should be fails before any output file is created or modified (the error names
/// the path).
pub fn write_files(files: &[File], dir: &Path) -> Result<Vec<Written>> {
    std::fs::create_dir_all(dir).map_err(|source| Error::Write { path: dir.into(), source })?;
    let mut staged = Vec::new();
    let mut done = Vec::new();
    for f in files {
        let path = dir.join(&f.name);
        if std::fs::read_to_string(&path).map(|old| old == f.contents).unwrap_or(false) {
            done.push(Written { path, changed: false });
            continue;
        }
        let werr = |source| Error::Write { path: path.clone(), source };
        if path.is_dir() {
            return Err(werr(std::io::Error::other("a folder is in the way of this file")));
        }
        let mut tmp = tempfile::NamedTempFile::new_in(dir).map_err(werr)?;
        std::io::Write::write_all(&mut tmp, f.contents.as_bytes()).map_err(werr)?;
        // A temporary file is private (0600); the output keeps the permissions of the file it
        // replaces, or gets the usual 0644 (rw-r--r--).
        let permissions = match std::fs::metadata(&path) {
            Ok(old) => old.permissions(),
            Err(_) => default_permissions(tmp.as_file()).map_err(werr)?,
        };
        tmp.as_file().set_permissions(permissions).map_err(werr)?;
        staged.push((tmp, path.clone()));
        done.push(Written { path, changed: true });
    }
    for (tmp, path) in staged {
        tmp.persist(&path).map_err(|e| Error::Write { path, source: e.error })?;
    }
    Ok(done)
}
