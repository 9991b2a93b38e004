//! The library API, in the style of `prost-build`: one [`Config`] whose setters only record,
//! a pure [`Config::generate`] that returns files in memory ([`Output`]), [`Config::write_to`]
//! that also writes them (atomically, only files whose content changed), and
//! [`Config::compile`], the build-script entry that also prints the cargo lines. The CLI builds
//! the same `Config`.
//!
//! Validation runs once per generation: [`Config::load`] reads the robot, applies the options
//! and returns a [`Checked`] robot (the description with its derivation model, built once);
//! everything after it (controller design, tracing, printing) takes that.

use crate::back::{self, c::COptions, names, rust::RustOptions, Precision, Unit};
use crate::back::{Size, Table};
use crate::control::{design::Design, spec::Spec, ControlUnit};
use crate::derive::functions::{base_regressor_function, dynamics_functions_selected, regressor_function, size};
use crate::desc::Description;
use crate::error::{Error, Result};
use crate::front::LoadOptions;
use crate::functions::{Group, Selection};
use crate::model::Model;
use crate::params::Parameters;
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

/// Configures code generation for one robot: the robot file (or a description built in code),
/// an optional controller, languages, precision, names and the output folder.
///
/// Every setter records a value and returns `&mut Self`; nothing is read until
/// [`generate`](Config::generate), [`write_to`](Config::write_to) or
/// [`compile`](Config::compile). Defaults: Rust only, `f64`, no controller, the robot's own name
/// and gravity, the runtime at `::armgen_runtime`, output into `OUT_DIR` (for `compile`).
///
/// ```
/// use armgen::Config;
///
/// let root = concat!(env!("CARGO_MANIFEST_DIR"), "/..");
/// let out = Config::new(format!("{root}/urdf/planar2.urdf")).generate().unwrap();
/// assert_eq!(out.files.len(), 1); // planar2.rs: Rust only by default
/// assert!(out.files[0].contents.contains("pub mod planar2"));
/// ```
#[derive(Clone, Debug)]
pub struct Config {
    robot: Robot,
    pub(crate) controller: Controller,
    name: Option<String>,
    gravity: Option<[f64; 3]>,
    langs: Vec<Lang>,
    precision: Precision,
    runtime_path: Option<String>,
    pub(crate) out_dir: Option<PathBuf>,
    load: LoadOptions,
    runtime_params: bool,
    frames: Option<Vec<String>>,
    functions: Option<Vec<String>>,
}

/// Where the robot comes from.
#[derive(Clone, Debug)]
enum Robot {
    File(PathBuf),
    Description(Box<Description>),
}

/// Which controllers to generate.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) enum Controller {
    None,
    Spec(PathBuf),
    Default,
}

/// A robot that passed every check, with its derivation model (built once).
#[derive(Clone, Debug)]
pub struct Checked {
    /// The description (options such as gravity applied).
    pub desc: Description,
    /// The derivation model of `desc`.
    pub model: Model,
    /// The same robot taken as written, when loading snapped angles or axes
    /// ([`Description::snapped`]); `None` when it was loaded exactly or nothing was snapped.
    pub as_written: Option<Description>,
}

impl Checked {
    /// Validates `desc` and builds its model: the one place generation does so.
    pub fn new(desc: Description) -> Result<Checked> {
        Self::with_as_written(desc, None)
    }

    fn with_as_written(desc: Description, as_written: Option<Description>) -> Result<Checked> {
        desc.validate()?;
        let model = Model::from_description(&desc)?;
        // (again after the drive file and the options: one path of checks for every front end)
        desc.check_mass_matrix()?;
        Ok(Checked { desc, model, as_written })
    }

    /// The independent numeric reference of the same description.
    pub fn reference(&self) -> Result<armgen_runtime::reference::Model> {
        armgen_runtime::reference::Model::new(&self.desc.to_reference()).map_err(|e| {
            Error::robot(&self.desc.source, "kinematic tree", e.to_string(), "see the reference's message")
        })
    }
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
    /// The checked robot (description and derivation model) the unit was derived from.
    pub robot: Checked,
    /// Warnings from the front end.
    pub warnings: Vec<String>,
    /// The controllers that were printed (when a controller was requested).
    pub control: Option<ControlUnit>,
    /// The controller design (constants, checks and notes), when a controller was requested.
    pub design: Option<Design>,
    /// Every input file that was read: the robot file and, when given, the controller spec.
    pub inputs: Vec<PathBuf>,
    /// The precision of the printed code.
    pub precision: Precision,
    /// The dynamic parameters: standard vector, base parameters and their regrouping (`None`
    /// when neither the regressor group nor run-time parameters were asked for: the regressor
    /// they are found from is then not traced).
    pub params: Option<Parameters>,
}

/// What [`Output::write`] did to one file.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Written {
    /// The path.
    pub path: PathBuf,
    /// False when the file already had this content and was left untouched.
    pub changed: bool,
}

fn option_error(option: &str, problem: impl Into<String>, fix: impl Into<String>) -> Error {
    Error::Option { option: option.into(), problem: problem.into(), fix: fix.into() }
}

impl Config {
    /// Starts a configuration for the robot description at `robot` (a `.urdf` file or a DH
    /// table `.toml`). Relative paths are relative to the current folder (in a build script, the
    /// package root).
    pub fn new(robot: impl AsRef<Path>) -> Self {
        Self::with_robot(Robot::File(robot.as_ref().to_path_buf()))
    }

    /// Starts from a description built in code; [`generate`](Config::generate) gives it the
    /// checks a loaded file gets.
    pub fn from_description(desc: Description) -> Self {
        Self::with_robot(Robot::Description(Box::new(desc)))
    }

    fn with_robot(robot: Robot) -> Self {
        Config {
            robot,
            controller: Controller::None,
            name: None,
            gravity: None,
            langs: vec![Lang::Rust],
            precision: Precision::F64,
            runtime_path: None,
            out_dir: None,
            load: LoadOptions::default(),
            runtime_params: false,
            frames: None,
            functions: None,
        }
    }

    /// Also generates the controllers described by the TOML controller spec at `spec` (format:
    /// [`crate::control::spec`]) into `<name>_control.{rs,h,c}`. The spec's design checks run in
    /// [`generate`](Config::generate); a failed check is an error naming the spec file and key.
    pub fn controller(&mut self, spec: impl AsRef<Path>) -> &mut Self {
        self.controller = Controller::Spec(spec.as_ref().to_path_buf());
        self
    }

    /// Also generates controllers, with the default spec armgen derives from the robot (the
    /// design notes say what was chosen). Replaces [`Config::controller`].
    pub fn default_controller(&mut self) -> &mut Self {
        self.controller = Controller::Default;
        self
    }

    /// Generates no controller (the default).
    pub fn no_controller(&mut self) -> &mut Self {
        self.controller = Controller::None;
        self
    }

    /// Module name and C identifier prefix, also the stem of the output files (default: the
    /// robot's name, made a legal identifier by [`names::snake`]).
    pub fn name(&mut self, name: &str) -> &mut Self {
        self.name = Some(name.to_string());
        self
    }

    /// Refuses a given name with no ASCII letter or digit (it would silently become `robot`) and a
    /// module name longer than [`MAX_NAME`] (file names past the file system's limit); the note
    /// saying what a given name became when it is not already an identifier.
    fn check_name(&self, robot_name: &str, name: &str) -> Result<Option<String>> {
        let (given, option) = match &self.name {
            Some(n) => (n.as_str(), "--name (Config::name)"),
            None => (robot_name, "the robot's name"),
        };
        let shown = names::comment_text(&given.chars().take(80).collect::<String>());
        if self.name.is_some() && !given.chars().any(|c| c.is_ascii_alphanumeric()) {
            return Err(option_error(
                option,
                format!("\"{shown}\" has no ASCII letter or digit, so it gives no C or Rust identifier"),
                "give a name made of ASCII letters, digits and `_`, e.g. --name arm",
            ));
        }
        if name.len() > MAX_NAME {
            return Err(option_error(
                option,
                format!(
                    "\"{shown}…\" gives a module name of {} characters, more than {MAX_NAME} (it is the stem of every output file)",
                    name.len()
                ),
                format!("give a shorter name, at most {MAX_NAME} characters, e.g. --name arm"),
            ));
        }
        Ok((self.name.is_some() && given != name).then(|| {
            format!("--name \"{shown}\" is not a C and Rust identifier: the module and files are named `{name}`")
        }))
    }

    /// Overrides gravity (m/s², root-link coordinates).
    pub fn gravity(&mut self, g: [f64; 3]) -> &mut Self {
        self.gravity = Some(g);
        self
    }

    /// Output languages (default: Rust only).
    pub fn langs(&mut self, langs: &[Lang]) -> &mut Self {
        let mut v = langs.to_vec();
        v.sort();
        v.dedup();
        self.langs = v;
        self
    }

    /// Floating-point precision of the emitted code (default `f64`).
    pub fn precision(&mut self, p: Precision) -> &mut Self {
        self.precision = p;
        self
    }

    /// Path of the runtime crate as the generated Rust names it (default `::armgen_runtime`),
    /// e.g. `crate::rt` when the runtime is re-exported.
    pub fn runtime_path(&mut self, path: &str) -> &mut Self {
        self.runtime_path = Some(path.to_string());
        self
    }

    /// Output folder of [`compile`](Config::compile) (default: the `OUT_DIR` cargo sets for
    /// build scripts).
    pub fn out_dir(&mut self, dir: impl Into<PathBuf>) -> &mut Self {
        self.out_dir = Some(dir.into());
        self
    }

    /// Takes every angle and axis of the robot file as written (default false: angles within
    /// [`crate::desc::ANGLE_SNAP`] of a right angle, and tiny axis components, are snapped, and
    /// a warning says what was snapped).
    pub fn exact(&mut self, exact: bool) -> &mut Self {
        self.load.exact = exact;
        self
    }

    /// With `true`, the dynamics functions take the base parameters θ (`theta[NBASE]`, the order
    /// of `<name>_base_params`) as their first argument instead of folding the description's
    /// parameters into the code, so identified parameters drop in without regenerating.
    pub fn runtime_params(&mut self, on: bool) -> &mut Self {
        self.runtime_params = on;
        self
    }

    /// The links that get task-space functions (pose, Jacobian, J̇ q̇; see
    /// [`crate::derive::task`]), in this order; default: every leaf link that a joint moves. A
    /// name that is not a link of the robot is an error listing the links.
    pub fn frames<S: AsRef<str>>(&mut self, links: &[S]) -> &mut Self {
        self.frames = Some(links.iter().map(|l| l.as_ref().to_string()).collect());
        self
    }

    /// The functions to generate: group names (`dynamics`, `fused`, `regressor`, `task`,
    /// `derivatives`, `all`) and single function names, as [`crate::functions`] lists them
    /// (default: `dynamics`). Only what is selected is traced and printed. [`Config::frames`]
    /// adds the `task` group. An unknown name is an error of [`generate`](Config::generate)
    /// listing the valid ones.
    ///
    /// ```
    /// use armgen::Config;
    ///
    /// let root = concat!(env!("CARGO_MANIFEST_DIR"), "/..");
    /// let out = Config::new(format!("{root}/urdf/planar2.urdf")).functions(&["gravity", "mass_matrix"]).generate().unwrap();
    /// let names: Vec<&str> = out.unit.functions.iter().map(|f| f.name.as_str()).collect();
    /// assert_eq!(names, ["mass_matrix", "gravity"]);
    /// ```
    pub fn functions<S: AsRef<str>>(&mut self, names: &[S]) -> &mut Self {
        self.functions = Some(names.iter().map(|n| n.as_ref().to_string()).collect());
        self
    }

    /// The functions this configuration selects ([`Config::functions`], plus `task` when frames
    /// are given); an error for an unknown name.
    pub fn selection(&self) -> Result<Selection> {
        let mut sel = match &self.functions {
            None => Selection::default(),
            Some(names) => Selection::parse(names, "--functions")?,
        };
        if self.frames.is_some() && !sel.has(Group::Task) {
            sel.add(Group::Task);
        }
        Ok(sel)
    }

    /// What to do with link inertias that violate the triangle inequality
    /// ([`crate::desc::InertiaPolicy`]; default `Auto`: negligible violations balanced with a
    /// warning, others refused; `--inertia` of the command line).
    pub fn inertia(&mut self, policy: crate::desc::InertiaPolicy) -> &mut Self {
        self.load.inertia = policy;
        self
    }

    /// Refuses robots with more actuated joints than `max_dof` before any work (default
    /// [`crate::front::DEFAULT_MAX_DOF`]).
    pub fn max_dof(&mut self, max_dof: usize) -> &mut Self {
        self.load.max_dof = max_dof;
        self
    }

    /// Applies the drive file `path` (joint armature and friction, [`crate::front::drive`]),
    /// which must exist (default: `<robot stem>.drive.toml` next to the robot file when it
    /// exists; for a robot given as a description, only an explicit file is applied).
    pub fn drive(&mut self, path: impl Into<PathBuf>) -> &mut Self {
        self.load.drive = Some(path.into());
        self
    }

    /// Every input file, as given: the robot file (when the robot comes from a file) and, if
    /// set, the controller spec.
    pub fn inputs(&self) -> Vec<PathBuf> {
        let mut v = Vec::new();
        match &self.robot {
            Robot::File(p) => v.push(p.clone()),
            Robot::Description(d) if !d.source.as_os_str().is_empty() && d.source.is_file() => v.push(d.source.clone()),
            Robot::Description(_) => {}
        }
        if let Controller::Spec(spec) = &self.controller {
            v.push(spec.clone());
        }
        match (&self.load.drive, &self.robot) {
            (Some(d), _) => v.push(d.clone()),
            (None, Robot::File(p)) if crate::front::drive::default_path(p).is_file() => {
                v.push(crate::front::drive::default_path(p))
            }
            _ => {}
        }
        v
    }

    /// Reads the robot (or takes the description), applies the options that change the model
    /// (gravity) and runs every check once.
    pub fn load(&self) -> Result<Checked> {
        if let Some((problem, fix)) = self.gravity.and_then(crate::desc::gravity_problem) {
            return Err(option_error("Config::gravity", problem, fix));
        }
        let (mut desc, mut as_written) = match &self.robot {
            Robot::File(p) => crate::front::load_with_as_written(p, &self.load)?,
            Robot::Description(d) => {
                crate::front::check_size(d, &self.load)?;
                let mut desc = (**d).clone();
                // The description's own rule (e.g. loaded with accept) stands unless one is set here.
                if self.load.inertia != crate::desc::InertiaPolicy::Auto
                    || desc.inertia_policy == crate::desc::InertiaPolicy::Auto
                {
                    desc.apply_inertia_policy(self.load.inertia);
                }
                // An explicit drive file applies to a given description too (the default one
                // next to its source is not looked for: the description is taken as given).
                if self.load.drive.is_some() {
                    if let Some((p, t)) = crate::front::read_drive(&desc.source, &self.load)? {
                        crate::front::drive::apply(&mut desc, &p, &t)?;
                    }
                }
                (desc, None)
            }
        };
        if let Some(g) = self.gravity {
            desc.gravity = g.into();
            if let Some(w) = as_written.as_mut() {
                w.gravity = g.into();
            }
        }
        Checked::with_as_written(desc, as_written)
    }

    /// The controller design of `robot` as configured (`None` without a controller). Reads the
    /// spec and runs every design check.
    pub fn design(&self, robot: &Checked) -> Result<Option<Design>> {
        let spec = match &self.controller {
            Controller::None => return Ok(None),
            Controller::Default => Spec::default_spec(),
            Controller::Spec(path) => Spec::load(path, &robot.model)?,
        };
        let reference = robot.reference()?;
        crate::control::design::design(&spec, &robot.model, &reference, &robot.desc.source).map(Some)
    }

    /// Loads the robot and runs the controller design only (no tracing, no printing): its
    /// constants, checks and notes, or `None` without a controller.
    pub fn controller_design(&self) -> Result<Option<Design>> {
        let robot = self.load()?;
        self.design(&robot)
    }

    /// Runs the whole pipeline in memory and returns the files. Reads the input files; prints
    /// nothing, writes nothing.
    pub fn generate(&self) -> Result<Output> {
        if self.langs.is_empty() {
            return Err(option_error(
                "Config::langs",
                "no output language is selected",
                "select at least one of Lang::Rust and Lang::C (--lang rust,c)",
            ));
        }
        let robot = self.load()?;
        let design = self.design(&robot)?;
        self.generate_from(robot, design)
    }

    /// [`generate`](Config::generate) on an already checked robot and design.
    pub fn generate_from(&self, robot: Checked, design: Option<Design>) -> Result<Output> {
        let model = &robot.model;
        let desc = &robot.desc;
        let name = names::snake(self.name.as_deref().unwrap_or(&desc.name));
        let name_note = self.check_name(&desc.name, &name)?;
        let source = match &desc.drive_source {
            Some(d) => format!("{} and the drive file {}", names::file_label(&desc.source), names::file_label(d)),
            None => names::file_label(&desc.source),
        };
        let mut sel = self.selection()?;
        let mut warnings = desc.warnings.clone();
        warnings.extend(name_note);
        if self.runtime_params && sel.has(Group::Derivatives) {
            // The derivatives are traced on the folded parameters: not offered with θ.
            if !sel.everything {
                return Err(option_error(
                    "--functions",
                    "the derivatives are not generated with run-time parameters",
                    "leave the derivatives group out, or generate without --runtime-params",
                ));
            }
            sel.remove(Group::Derivatives);
            warnings.push("the derivatives are not generated with run-time parameters: left out of `all`".into());
        }
        // The regressor (and with it the base parameters) is traced only when its group or the
        // run-time parameters ask for it.
        let params = if sel.has(Group::Regressor) || self.runtime_params {
            let regressor = regressor_function(model);
            let params = crate::params::base_parameters(model, &regressor, &desc.source)?;
            warnings.extend(params.warnings.iter().cloned());
            Some((regressor, params))
        } else {
            None
        };
        let runtime = match (&params, self.runtime_params) {
            (Some((_, p)), true) => Some(p.base.as_slice()),
            _ => None,
        };
        let want = |name: &str| sel.wants(name);
        let mut functions = if sel.has(Group::Dynamics) || sel.has(Group::Fused) {
            dynamics_functions_selected(model, runtime, &want)
        } else {
            Vec::new()
        };
        let mut sizes = Vec::new();
        let mut tables = limit_tables(model);
        let params = params.map(|(regressor, params)| {
            if sel.wants("regressor") {
                functions.push(regressor);
            }
            if sel.wants("base_regressor") {
                functions.push(base_regressor_function(model, &params.base));
            }
            let (s, t) = parameter_tables(&params);
            sizes.extend(s);
            tables.extend(t);
            params
        });
        let frames = if sel.has(Group::Task) {
            crate::derive::task::select_frames(model, self.frames.as_deref())?
        } else {
            Vec::new()
        };
        if !frames.is_empty() || sel.has(Group::Derivatives) {
            let mut task = crate::derive::task::task_functions(model, &frames, sel.has(Group::Derivatives));
            task.retain(|f| sel.holds(&f.name));
            functions.extend(task);
        }
        let unit = Unit {
            name: name.clone(),
            title: names::comment_text(&format!("Rigid-body dynamics of \"{}\" ({} DOF).", desc.name, model.dof())),
            banner: names::comment_text(&format!(
                "@generated by armgen {} from {source} (gravity {:?} m/s^2). Do not edit.",
                env!("CARGO_PKG_VERSION"),
                [model.gravity[0], model.gravity[1], model.gravity[2]],
            )),
            contents: names::comment_text(&format!("Functions: {} (armgen generate --functions).", sel.describe())),
            joints: model.joint_names(),
            functions,
            sizes,
            tables,
            frames,
        };
        let control = match &design {
            None => None,
            Some(design) => {
                let spec = design.spec.as_ref().map_or("the default spec".to_string(), |p| names::file_label(p));
                let banner = names::comment_text(&format!(
                    "@generated by armgen {} from {source} and {spec}. Do not edit.",
                    env!("CARGO_PKG_VERSION"),
                ));
                // The same traced kernels in either precision: the back ends print the scalar.
                let runtime = if self.runtime_params { params.as_ref() } else { None };
                let mut unit = ControlUnit::with_params(model, design, &name, banner, runtime);
                unit.precision = self.precision;
                Some(unit)
            }
        };
        let rust_options = RustOptions { precision: self.precision, runtime_path: self.runtime_path.clone() };
        let mut files = Vec::new();
        for lang in &self.langs {
            let printed = match lang {
                Lang::C => back::c::emit(&unit, &COptions { precision: self.precision })?,
                Lang::Rust => back::rust::emit(&unit, &rust_options)?,
            };
            files.extend(printed.into_iter().map(|(name, contents)| File { name, contents }));
            if let Some(cu) = &control {
                let printed = match lang {
                    Lang::C => back::plan::c::emit(cu)?,
                    Lang::Rust => back::plan::rust::emit(cu, &rust_options)?,
                };
                files.extend(printed.into_iter().map(|(name, contents)| File { name, contents }));
            }
        }
        let mut inputs = self.inputs();
        // The other files the front end read (an MJCF model's <include>s) are inputs too
        // (build.rs reruns when one changes).
        if let Robot::File(_) = &self.robot {
            let new: Vec<PathBuf> = desc.included.iter().filter(|f| !inputs.contains(f)).cloned().collect();
            inputs.extend(new);
        }
        if let Robot::Description(_) = self.robot {
            inputs.retain(|p| p != &desc.source);
        }
        Ok(Output { files, unit, robot, warnings, control, design, inputs, precision: self.precision, params })
    }

    /// [`generate`](Config::generate), then writes every file into `dir` ([`Output::write`]).
    /// Nothing is written if generation fails.
    pub fn write_to(&self, dir: &Path) -> Result<(Output, Vec<Written>)> {
        let output = self.generate()?;
        let written = output.write(dir)?;
        Ok((output, written))
    }
}

impl Output {
    /// Runs `f` as printed ([`crate::ir::schedule::Function::run`]) on `inputs`; a run-time-parameter function
    /// ([`Config::runtime_params`]) gets the description's base parameters as its `theta`.
    pub fn call(&self, f: &crate::ir::schedule::Function, inputs: &[&[f64]]) -> Vec<Vec<f64>> {
        if let (true, Some(params)) = (f.inputs.first().is_some_and(|p| p.name == "theta"), &self.params) {
            let mut all: Vec<&[f64]> = vec![&params.base_values];
            all.extend_from_slice(inputs);
            f.run(&all)
        } else {
            f.run(inputs)
        }
    }

    /// Writes every file into `dir`; see [`write_files`].
    pub fn write(&self, dir: &Path) -> Result<Vec<Written>> {
        write_files(&self.files, dir)
    }
}

/// The joint limits of the robot file, in every unit whatever its groups (the unit's identity,
/// like its joint names): position limits, velocity and effort limits, infinite where the file
/// gives none.
fn limit_tables(model: &Model) -> Vec<Table> {
    let table = |name: &str, doc: &str, value: &dyn Fn(&crate::desc::Limits) -> Option<f64>, missing: f64| Table {
        name: name.into(),
        doc: vec![doc.into()],
        dims: vec!["DOF".into()],
        values: model.bodies.iter().map(|b| value(&b.limits).unwrap_or(missing)).collect(),
    };
    let inf = f64::INFINITY;
    vec![
        table(
            "q_min",
            "Lower position limits from the robot file (rad or m); -infinity where it gives none.",
            &|l| l.lower,
            -inf,
        ),
        table(
            "q_max",
            "Upper position limits from the robot file (rad or m); infinity where it gives none.",
            &|l| l.upper,
            inf,
        ),
        table(
            "qd_max",
            "Velocity limits from the robot file (rad/s or m/s); infinity where it gives none.",
            &|l| l.velocity,
            inf,
        ),
        table(
            "tau_max",
            "Effort limits from the robot file (N m or N); infinity where it gives none.",
            &|l| l.effort,
            inf,
        ),
    ]
}

/// The sizes and tables of the regressor group: `NPARAMS`, `NBASE`, the standard and base
/// parameters and the regrouping.
fn parameter_tables(params: &Parameters) -> (Vec<Size>, Vec<Table>) {
    let np = params.count();
    let sizes = vec![
        Size {
            name: size::NPARAMS.into(),
            value: np,
            doc: "Number of standard parameters: 10 per moving body, then 4 drive-train parameters per joint.".into(),
        },
        Size {
            name: size::NBASE.into(),
            value: params.base_count(),
            doc: "Number of base parameters (independent combinations of the standard ones).".into(),
        },
    ];
    let mut map_doc = vec![
        "The regrouping K, row-major NBASE x NPARAMS: base_params = K params for any standard vector.".to_string(),
        "Each base parameter combines standard ones as follows:".to_string(),
    ];
    map_doc.extend(params.describe().into_iter().map(|l| format!("  {l}")));
    let tables = vec![
        Table {
            name: "params".into(),
            doc: vec![
                "The description's standard parameters: per moving body in joint order".into(),
                "[m, m*cx, m*cy, m*cz, Ixx, Ixy, Iyy, Ixz, Iyz, Izz] (kg, kg m, kg m^2) of the body about the".into(),
                "origin of its joint's child link frame, in that frame's axes (Pinocchio's toDynamicParameters);"
                    .into(),
                "then per joint [armature, viscous, coulomb, offset] (kg m^2, N m s/rad, N m, N m).".into(),
                format!("Names in order: {}.", params.names.join(", ")),
            ],
            dims: vec![size::NPARAMS.into()],
            values: params.standard.clone(),
        },
        Table {
            name: "base_params".into(),
            doc: vec![
                "The description's base parameters, base_params = base_map * params (the theta argument of".into(),
                "the run-time-parameter variants).".into(),
            ],
            dims: vec![size::NBASE.into()],
            values: params.base_values.clone(),
        },
        Table {
            name: "base_map".into(),
            doc: map_doc,
            dims: vec![size::NBASE.into(), size::NPARAMS.into()],
            values: params.map.clone(),
        },
    ];
    (sizes, tables)
}

/// Longest module name (the stem of every output file, e.g. `<name>_f32_control.rs`, and the
/// prefix of every C identifier).
pub const MAX_NAME: usize = 64;

/// Writes `files` into `dir` (created if missing). Each file is written to a temporary file in
/// the same folder and renamed into place, so a reader never sees half a file; a file whose
/// content is unchanged is not touched (its modification time stays). Callers generate every
/// file before writing the first, so a generation error writes nothing. All temporary files are
/// written before the first rename, so an unwritable folder, a full disk, or a folder or special
/// file (FIFO, device) standing where a file should be fails before any output file is created
/// or modified (the error names the path), and the temporaries are removed.
///
/// The folder is locked (an exclusive advisory lock on the folder itself) from the first
/// comparison to the last rename, so two runs writing into one folder at once leave the complete
/// set of one of them, never a mix. The command line also holds SIGINT and SIGTERM while this
/// runs, so an interrupt leaves no temporary file behind.
pub fn write_files(files: &[File], dir: &Path) -> Result<Vec<Written>> {
    let set: Vec<(PathBuf, &[u8])> = files.iter().map(|f| (dir.join(&f.name), f.contents.as_bytes())).collect();
    crate::files::write_all(&set)
}
