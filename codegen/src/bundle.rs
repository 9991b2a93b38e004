//! A manifest of robots generated together into one folder (the committed `generated/` crate,
//! and the robots the workspace tests generate into `OUT_DIR`).
//!
//! The manifest holds `rust_dir`, `c_dir` and `[[robot]]` entries. An entry is read straight
//! into the generation options ([`crate::options::Options`]: every [`Config`] setter, under the
//! name of its `armgen generate` option with `_` for `-`), plus two keys of its own:
//! * `file` (required): the robot file, relative to the workspace root (the manifest folder's
//!   parent), as are every other path (`controller`, `drive`);
//! * `controller_precision`: the variants that get the controller (default `["f64"]`).
//!
//! Unlike `armgen generate`: `name` is required; `lang` defaults to both C and Rust (the bundle
//! layout); `precision` may be a list, one variant each (default `["f64"]`; f32 is written as
//! `<name>_f32.{h,c,rs}`, and `<name>_f32_control.*` when `controller_precision` holds `"f32"`);
//! without `controller` (or `default_controller = true`) no controller is generated. A unit that
//! holds the regressor group also gets `<name>_params.json`, as `armgen generate` writes it. An
//! unknown key is an error naming the manifest, the entry and the key, with the valid keys.

use crate::back::names;
use crate::error::{Error, Result};
use crate::generate::{File, Lang};
use crate::options::{Options, PrecisionName, Precisions};
use crate::Config;
use serde::Deserialize;
use std::path::{Path, PathBuf};

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Manifest {
    rust_dir: String,
    c_dir: String,
    robot: Vec<toml::Table>,
}

/// The keys of an entry that are not generation options.
const ENTRY_KEYS: [&str; 2] = ["file", "controller_precision"];

/// One `[[robot]]` entry: its own keys, and the generation options.
struct Entry {
    name: String,
    file: String,
    controller_precision: Vec<PrecisionName>,
    options: Options,
}

impl Entry {
    /// Reads entry number `index` (from 0); an unknown key or a value of the wrong type is an
    /// error naming the manifest, the entry and the key.
    fn read(manifest: &Path, index: usize, mut table: toml::Table) -> Result<Entry> {
        let label = match table.get("name").and_then(|n| n.as_str()) {
            Some(n) => e_name(n),
            None => format!("entry {}", index + 1),
        };
        let err = |key: &str, problem: String, fix: String| Error::Option {
            option: format!("{} [[robot]] {label}: key `{key}`", manifest.display()),
            problem,
            fix,
        };
        let keys: Vec<&str> = ENTRY_KEYS.iter().chain(Options::keys()).copied().collect();
        if let Some(k) = table.keys().find(|k| !keys.contains(&k.as_str())) {
            return Err(err(k, "unknown key".into(), format!("use one of: {}", keys.join(", "))));
        }
        let file = match table.remove("file") {
            Some(toml::Value::String(f)) => f,
            Some(v) => return Err(err("file", format!("{v} is not a string"), "give the robot file's path".into())),
            None => {
                return Err(err("file", "missing".into(), "give the robot file, relative to the workspace root".into()))
            }
        };
        let controller_precision = match table.remove("controller_precision") {
            Some(v) => v
                .try_into::<Precisions>()
                .map(|p| p.list())
                .map_err(|e| err("controller_precision", e.to_string(), "give a list of \"f64\" and \"f32\"".into()))?,
            None => vec![PrecisionName::F64],
        };
        // Key by key first, so that a value of the wrong type names its key.
        let read = |t: toml::Table| toml::Value::Table(t).try_into::<Options>();
        for (k, v) in &table {
            if let Err(e) = read(toml::Table::from_iter([(k.clone(), v.clone())])) {
                let fix = "give the value the type of the `armgen generate` option of that name (see docs/api.md)";
                return Err(err(k, e.to_string().trim_end().to_string(), fix.into()));
            }
        }
        let options = read(table).map_err(|e| err("(entry)", e.to_string(), "see docs/api.md".into()))?;
        let Some(name) = options.name.clone() else {
            return Err(err("name", "missing".into(), "give the module name, e.g. name = \"arm\"".into()));
        };
        Ok(Entry { name, file, controller_precision, options })
    }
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
    for (key, value) in [("rust_dir", &m.rust_dir), ("c_dir", &m.c_dir)] {
        inside(manifest, key, value)?;
    }
    let dir = manifest.parent().unwrap_or(Path::new(".")).to_path_buf();
    let root = dir.parent().unwrap_or(Path::new(".")).to_path_buf();
    let mut files = Vec::new();
    let mut inputs = vec![manifest.to_path_buf()];
    let mut mods = Vec::new();
    let mut controls = Vec::new();
    // The entry each file of `files` comes from.
    let mut owners: Vec<(PathBuf, String)> = Vec::new();
    for (index, table) in m.robot.into_iter().enumerate() {
        let e = Entry::read(manifest, index, table)?;
        let entry = e_name(&e.name);
        let variants = e.options.precision.as_ref().map_or(vec![PrecisionName::F64], |p| p.list());
        for &p in &variants {
            let (name, note) = match p {
                PrecisionName::F64 => (e.name.clone(), ""),
                PrecisionName::F32 => (format!("{}_f32", e.name), ", f32"),
            };
            let mut options = e.options.clone();
            options.name = Some(name);
            options.precision = Some(Precisions::One(p));
            let wants_control = options.controller.is_some() || options.default_controller == Some(true);
            let control = wants_control && e.controller_precision.contains(&p);
            if !control {
                options.controller = None;
                options.default_controller = None;
            }
            // Robot and spec paths are relative to the workspace root; the banners name files by
            // their file name, so the output does not depend on where the bundle is read from.
            let mut config = Config::new(root.join(&e.file));
            config.langs(&[Lang::C, Lang::Rust]);
            options.apply(&mut config, &root).map_err(|err| in_entry(err, manifest, &entry))?;
            let out = config.generate().map_err(|err| in_entry(err, manifest, &entry))?;
            // The module and file stem as generated (a legal identifier; `my-arm` gives `my_arm`).
            let module = out.unit.name.clone();
            inputs.extend(out.inputs.iter().filter(|p| !inputs.contains(p)).cloned().collect::<Vec<_>>());
            let has = |file: String| out.files.iter().any(|f| f.name == file);
            if control && has(format!("{module}_control.rs")) {
                let spec = match &options.controller {
                    Some(spec) => spec.display().to_string(),
                    None => "the default spec".into(),
                };
                controls.push((module.clone(), spec));
            }
            let rust = has(format!("{module}.rs"));
            let first_file = files.len();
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
            owners.extend(files[first_file..].iter().map(|(p, _)| (p.clone(), entry.clone())));
            if rust {
                mods.push((module, format!("{}{note}", e.file), out.robot.model.dof()));
            }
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
    collisions(manifest, &files, &owners)?;
    Ok(Bundle { dir, files, inputs })
}

/// Refuses a `rust_dir` or `c_dir` that leaves the manifest's folder: an absolute path, a `..`
/// component, or a drive prefix.
fn inside(manifest: &Path, key: &str, value: &str) -> Result<()> {
    use std::path::Component;
    let bad = value.is_empty()
        || Path::new(value).components().any(|c| !matches!(c, Component::Normal(_) | Component::CurDir));
    if bad {
        return Err(Error::Option {
            option: format!("{}: key `{key}`", manifest.display()),
            problem: format!(
                "\"{}\" is not a folder inside the manifest's folder (the bundle writes only there)",
                names::comment_text(value)
            ),
            fix: format!("give a relative path without `..`, e.g. {key} = \"src\""),
        });
    }
    Ok(())
}

/// Refuses two outputs with one path, compared without case (as a case-insensitive file system
/// would): e.g. entries `p2` and `P2` (both give module `p2`), an entry `p` and an entry `p_f32`
/// beside `p`'s f32 variant, or an entry named `lib` (its `lib.rs` would be the crate root).
fn collisions(manifest: &Path, files: &[(PathBuf, File)], owners: &[(PathBuf, String)]) -> Result<()> {
    let owner = |k: usize| owners.get(k).map_or("the crate root lib.rs".to_string(), |(_, e)| e.clone());
    for (k, (path, _)) in files.iter().enumerate() {
        let key = path.to_string_lossy().to_lowercase();
        if let Some(first) = files[..k].iter().position(|(p, _)| p.to_string_lossy().to_lowercase() == key) {
            let (a, b) = (owner(first), owner(k));
            return Err(Error::Option {
                option: format!("{} [[robot]] {b}", manifest.display()),
                problem: format!(
                    "its output {} is also an output of {a} (names are compared after making them identifiers, and without case)",
                    path.display()
                ),
                fix: "give the entries names that differ in more than case, and none named `lib`".into(),
            });
        }
    }
    Ok(())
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
    /// Every file is written before any is renamed into place (see [`crate::files::write_all`]):
    /// an error leaves no output file created or changed.
    pub fn write_into(&self, dir: &Path) -> Result<Vec<crate::generate::Written>> {
        let set: Vec<(PathBuf, &[u8])> =
            self.files.iter().map(|(rel, f)| (dir.join(rel), f.contents.as_bytes())).collect();
        crate::files::write_all(&set)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A manifest in a fresh folder `<tmp>/m/bundle.toml` with one entry for planar2 (an
    /// absolute path, so the workspace root the manifest implies does not matter).
    fn manifest(dir: &tempfile::TempDir, entry: &str) -> PathBuf {
        let robot = Path::new(env!("CARGO_MANIFEST_DIR")).join("../urdf/planar2.urdf");
        let m = dir.path().join("m");
        std::fs::create_dir_all(&m).unwrap();
        let text = format!(
            "rust_dir = \"src\"\nc_dir = \"c\"\n\n[[robot]]\nname = \"p\"\nfile = {:?}\n{entry}\n",
            robot.display().to_string()
        );
        let path = m.join("bundle.toml");
        std::fs::write(&path, text).unwrap();
        path
    }

    fn error(entry: &str) -> String {
        let dir = tempfile::tempdir().unwrap();
        let path = manifest(&dir, entry);
        let e = generate(&path).err().unwrap_or_else(|| panic!("{entry:?} was accepted")).to_string();
        assert!(e.contains(&path.display().to_string()) && e.contains("name = \"p\""), "{e}");
        assert!(e.contains("\n  fix: "), "{e}");
        e
    }

    fn fails(entry: &str) -> String {
        let dir = tempfile::tempdir().unwrap();
        generate(&manifest(&dir, entry)).err().unwrap_or_else(|| panic!("{entry:?} was accepted")).to_string()
    }

    #[test]
    fn unknown_keys_and_wrong_types_name_the_manifest_entry_and_key() {
        let e = error("colour = \"red\"");
        assert!(e.contains("key `colour`: unknown key") && e.contains("frames") && e.contains("file"), "{e}");
        let e = error("exact = \"yes\"");
        assert!(e.contains("key `exact`"), "{e}");
        let e = error("controller_precision = [\"f16\"]");
        assert!(e.contains("key `controller_precision`"), "{e}");
        let e = fails("frames = [\"no_such_link\"]");
        assert!(e.contains("no_such_link"), "{e}");
    }

    #[test]
    fn every_generate_option_can_be_set_in_an_entry() {
        let dir = tempfile::tempdir().unwrap();
        let entry = "lang = [\"rust\"]\nprecision = \"f32\"\nfunctions = [\"gravity\"]\nframes = [\"link2\"]\n\
                     exact = true\nruntime_params = true\nruntime_path = \"crate::rt\"\nmax_dof = 4\ngravity = [0.0, -9.8, 0.0]";
        let b = generate(&manifest(&dir, entry)).unwrap();
        let names: Vec<String> = b.files.iter().map(|(p, _)| p.display().to_string()).collect();
        // Rust only, the f32 variant only, with the parameter table of the run-time parameters.
        assert!(names.iter().all(|n| !n.ends_with(".c") && !n.ends_with(".h")), "{names:?}");
        let unit = &b.files.iter().find(|(p, _)| p.ends_with("src/p_f32.rs")).expect("src/p_f32.rs").1.contents;
        assert!(unit.contains("crate::rt") && unit.contains("theta") && unit.contains("f32"), "{unit:.400}");
        assert!(unit.contains("fn gravity") && unit.contains("link2"), "functions and frames");
        assert!(!unit.contains("fn mass_matrix"), "only the selected functions");
        let lib = &b.files.iter().find(|(p, _)| p.ends_with("src/lib.rs")).unwrap().1.contents;
        assert!(lib.contains("include!(\"p_f32.rs\")"), "{lib}");
        // max_dof below the robot's refuses it, naming the entry.
        let e = fails("max_dof = 1");
        assert!(e.contains("DOF") || e.contains("dof") || e.contains("joints"), "{e}");
    }
}
