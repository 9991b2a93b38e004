//! A manifest of robots generated together into one folder (the committed `generated/` crate,
//! and the robots the workspace tests generate into `OUT_DIR`): `[[robot]]` entries with
//! `name`, `file` (relative to the workspace root, i.e. the manifest's parent folder), optional
//! `gravity`, optional `functions` (the function groups or names of [`crate::functions`],
//! default `["dynamics"]`), optional `precision` (a list of `"f64"` and `"f32"`, default
//! `["f64"]`; f32 is written as `<name>_f32.{h,c,rs}`), optional `controller` (a controller spec
//! relative to the workspace root: the f64 variant then also gets `<name>_control.{h,c,rs}`),
//! and optional `controller_precision` (the variants that get the controller, default
//! `["f64"]`; `["f64", "f32"]` also writes `<name>_f32_control.{h,c,rs}`). A unit that holds the
//! regressor group also gets `<name>_params.json`, as `armgen generate` writes it.

use crate::back::names;
use crate::back::Precision;
use crate::error::{Error, Result};
use crate::generate::{File, Lang};
use crate::Config;
use serde::Deserialize;
use std::path::{Path, PathBuf};

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Manifest {
    rust_dir: String,
    c_dir: String,
    robot: Vec<Entry>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Entry {
    name: String,
    file: String,
    gravity: Option<[f64; 3]>,
    functions: Option<Vec<String>>,
    #[serde(default = "default_precision")]
    precision: Vec<EntryPrecision>,
    controller: Option<String>,
    #[serde(default = "default_precision")]
    controller_precision: Vec<EntryPrecision>,
}

/// A `precision` list item of a manifest entry.
#[derive(Deserialize, Clone, Copy, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
enum EntryPrecision {
    F64,
    F32,
}

fn default_precision() -> Vec<EntryPrecision> {
    vec![EntryPrecision::F64]
}

/// Every file of a bundle, with paths relative to the manifest's folder.
pub struct Bundle {
    /// The folder holding the manifest.
    pub dir: PathBuf,
    /// `(path relative to dir, file)`.
    pub files: Vec<(PathBuf, File)>,
    /// Every file read: the manifest, then each robot's inputs (robot file, spec, drive file).
    inputs: Vec<PathBuf>,
}

/// Generates every robot of the manifest at `manifest` in memory. Robot paths are relative to
/// the manifest folder's parent (the workspace root), and are recorded as given in the headers.
pub fn generate(manifest: &Path) -> Result<Bundle> {
    let text = crate::front::read_input(manifest, "bundle manifest")?;
    let m: Manifest =
        toml::from_str(&text).map_err(|e| Error::Syntax { path: manifest.into(), message: e.to_string() })?;
    let dir = manifest.parent().unwrap_or(Path::new(".")).to_path_buf();
    let root = dir.parent().unwrap_or(Path::new(".")).to_path_buf();
    let mut files = Vec::new();
    let mut inputs = vec![manifest.to_path_buf()];
    let mut mods = Vec::new();
    let mut controls = Vec::new();
    for e in &m.robot {
        // Robot and spec paths are relative to the workspace root; the banners name files by
        // their file name, so the output does not depend on where the bundle is read from.
        let mut config = Config::new(root.join(&e.file));
        config.langs(&[Lang::C, Lang::Rust]);
        if let Some(g) = e.gravity {
            config.gravity(g);
        }
        if let Some(f) = &e.functions {
            config.functions(f);
        }
        for &p in &e.precision {
            let (name, note) = match p {
                EntryPrecision::F64 => (e.name.clone(), ""),
                EntryPrecision::F32 => (format!("{}_f32", e.name), ", f32"),
            };
            let mut config = config.clone();
            config.name(&name).precision(if p == EntryPrecision::F32 { Precision::F32 } else { Precision::F64 });
            let control = match (p, &e.controller) {
                (p, Some(spec)) if e.controller_precision.contains(&p) => {
                    config.controller(root.join(spec));
                    true
                }
                _ => false,
            };
            let entry = e_name(&e.name);
            let out = config.generate().map_err(|err| in_entry(err, manifest, &entry))?;
            // The module and file stem as generated (a legal identifier; `my-arm` gives `my_arm`).
            let module = out.unit.name.clone();
            inputs.extend(out.inputs.iter().filter(|p| !inputs.contains(p)).cloned().collect::<Vec<_>>());
            if control {
                controls.push((module.clone(), e.controller.clone().unwrap_or_default()));
            }
            if let Some(params) = &out.params {
                let json = params.to_json(&out.robot.desc.name);
                files.push((
                    Path::new(&m.c_dir).join(format!("{module}_params.json")),
                    File { name: format!("{module}_params.json"), contents: json },
                ));
            }
            for f in out.files {
                let sub = if f.name.ends_with(".rs") { &m.rust_dir } else { &m.c_dir };
                files.push((Path::new(sub).join(&f.name), f));
            }
            mods.push((module, format!("{}{note}", e.file), out.robot.model.dof()));
        }
    }
    let label =
        names::comment_text(&manifest.file_name().map(|f| f.to_string_lossy().into_owned()).unwrap_or_default());
    let mut lib = format!("// @generated by armgen bundle from {label}. Do not edit.\n");
    lib.push_str(
        "//! Generated dynamics of the robots bundled with armgen (see `bundled.toml`).\n\
         //!\n\
         //! Every module is `no_std` and allocation-free; the f64 ones implement\n\
         //! `armgen_runtime::Dynamics`, the `_f32` ones are the same functions in single precision.\n\
         #![no_std]\n\n",
    );
    for (name, file, dof) in &mods {
        let file = names::comment_text(file);
        lib.push_str(&format!("// {name}: {dof} DOF, from {file}\ninclude!(\"{name}.rs\");\n"));
    }
    for (name, spec) in &controls {
        let spec = names::comment_text(spec);
        lib.push_str(&format!(
            "// {name}_control: controllers (armgen_runtime::control::Controller) from {spec}\n\
             include!(\"{name}_control.rs\");\n"
        ));
    }
    files.push((Path::new(&m.rust_dir).join("lib.rs"), File { name: "lib.rs".into(), contents: lib }));
    Ok(Bundle { dir, files, inputs })
}

/// The error of one manifest entry, with the entry named.
fn in_entry(e: Error, manifest: &Path, entry: &str) -> Error {
    match e {
        Error::Option { option, problem, fix } => {
            Error::Option { option: format!("{} [[robot]] {entry}: {option}", manifest.display()), problem, fix }
        }
        other => other,
    }
}

fn e_name(name: &str) -> String {
    format!("name = \"{}\"", names::comment_text(name))
}

impl Bundle {
    /// Every file the bundle was generated from: the manifest and each robot's inputs.
    pub fn inputs(&self) -> &[PathBuf] {
        &self.inputs
    }

    /// Writes every file into the manifest's folder (atomically, only when changed).
    pub fn write(&self) -> Result<Vec<crate::generate::Written>> {
        self.write_into(&self.dir)
    }

    /// Writes every file into `dir` instead (e.g. a build script's `OUT_DIR`), with the same
    /// layout.
    pub fn write_into(&self, dir: &Path) -> Result<Vec<crate::generate::Written>> {
        let mut done = Vec::new();
        for (rel, f) in &self.files {
            let path = dir.join(rel);
            let folder = path.parent().unwrap_or(Path::new("."));
            done.extend(crate::generate::write_files(std::slice::from_ref(f), folder)?);
        }
        Ok(done)
    }
}
