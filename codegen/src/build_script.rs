//! Code generation from a cargo build script (`build.rs`), in the style of `prost-build`.
//!
//! A crate that needs the dynamics of its robot adds `armgen` as a build dependency and
//! `armgen-runtime` as a dependency, and generates the code at build time:
//!
//! ```no_run
//! // build.rs
//! fn main() {
//!     armgen::build_script::compile_robot("urdf/panda.urdf");
//! }
//! ```
//!
//! ```ignore
//! // src/lib.rs: the module is named after the robot (`<robot name="panda">`)
//! include!(concat!(env!("OUT_DIR"), "/panda.rs"));
//! ```
//!
//! For more control, [`Config`] (the crate's one builder, re-exported here) sets the robot file,
//! an optional controller spec, languages, precision, names and the output folder:
//!
//! ```no_run
//! use armgen::build_script::Config;
//! use armgen::Lang;
//!
//! fn main() -> Result<(), armgen::build_script::Error> {
//!     let generated = Config::new("urdf/panda.urdf")
//!         .name("arm")                       // module `arm`, files arm.rs / arm.h / arm.c
//!         .langs(&[Lang::Rust, Lang::C])     // also C, e.g. for the `cc` crate
//!         .gravity([0.0, 0.0, -9.80665])
//!         .compile()?;                       // into OUT_DIR
//!     for c in generated.c_sources() {
//!         println!("C source for cc::Build: {}", c.display());
//!     }
//!     Ok(())
//! }
//! ```
//!
//! The layers follow the rest of the crate: [`Config::generate`](crate::Config::generate) is pure (files in memory, no
//! printing, no writing); [`Config::compile`] is the build-script driver: it prints
//! `cargo:rerun-if-changed=` for every input file (before reading them, so a fixed file re-runs
//! the script), generates everything in memory, writes into the output folder only the files
//! whose content changed (atomically; unchanged files keep their modification time, so cargo
//! does not recompile the crate), and turns front-end warnings into `cargo:warning=` lines.
//!
//! **Paths.** Cargo runs a build script in the package root (`CARGO_MANIFEST_DIR`) and reads
//! relative `rerun-if-changed` paths relative to it, so relative paths given here are relative
//! to the package root, both for reading and for cargo's change tracking. They are recorded as
//! given in the `@generated` banner of the output, so the output does not depend on where the
//! crate is checked out.
//!
//! **Errors.** [`Error`] prints as `armgen: <file>: <element>: <problem>` with a `fix:` line,
//! and its `Debug` is the same text, so returning it from `fn main() -> Result<(), Error>` gives
//! a clean build failure. [`compile_robot`] goes one step further: it reports the error as
//! cargo diagnostics (`cargo::error=` lines, which cargo ≥ 1.84 shows as the build's only error)
//! and ends the script, with no panic message, no backtrace
//! and no dump of the script's output.

// The examples are build scripts, whose `fn main` is the point.
#![allow(clippy::needless_doctest_main)]

pub use crate::generate::Config;
use crate::generate::{Output, Written};
use std::fmt;
use std::io::Write;
use std::path::{Path, PathBuf};

/// What [`Config::compile`] produced.
#[derive(Clone, Debug)]
pub struct Generated {
    /// The folder the files were written to.
    pub out_dir: PathBuf,
    /// The module name / C identifier prefix (the file stem of every output file).
    pub name: String,
    /// Every output file, with whether it was (re)written.
    pub files: Vec<Written>,
    /// The input files (robot, controller spec), as given.
    pub inputs: Vec<PathBuf>,
    /// The in-memory output (files, scheduled functions with operation counts, model).
    pub output: Output,
}

impl Generated {
    /// Path of the generated Rust module (`<out_dir>/<name>.rs`), if Rust was generated.
    pub fn rust_file(&self) -> Option<&Path> {
        self.paths().find(|p| p.extension().is_some_and(|e| e == "rs"))
    }

    /// Paths of the generated C sources (`.c`), e.g. for `cc::Build::files`.
    pub fn c_sources(&self) -> impl Iterator<Item = &Path> {
        self.paths().filter(|p| p.extension().is_some_and(|e| e == "c"))
    }

    fn paths(&self) -> impl Iterator<Item = &Path> {
        self.files.iter().map(|w| w.path.as_path())
    }
}

/// A build-script error: the library's [`crate::Error`] (which names the file, the element and
/// the fix), with a hint about paths where one helps.
///
/// `Display` and `Debug` print the same clean text (no struct dump), so the error can be
/// returned from a build script's `main`.
pub struct Error {
    // Boxed: a build script's `Result` stays one pointer wide on the happy path.
    inner: Box<crate::Error>,
    hint: Option<String>,
}

impl Error {
    fn new(inner: crate::Error) -> Self {
        let hint = match &inner {
            crate::Error::Read { path, .. } if path.is_relative() => Some(format!(
                "relative paths are relative to the package root{}; check the path given to armgen::build_script",
                std::env::var("CARGO_MANIFEST_DIR").map(|d| format!(" ({d})")).unwrap_or_default()
            )),
            _ => None,
        };
        Error { inner: Box::new(inner), hint }
    }

    /// The library error.
    pub fn inner(&self) -> &crate::Error {
        &self.inner
    }

    /// Prints the error as cargo diagnostics, one `cargo::error=` line per line of the message.
    /// Cargo shows them at the top of the build output and fails the build.
    pub fn emit_cargo_error(&self) {
        let mut stdout = std::io::stdout().lock();
        for line in self.to_string().lines() {
            // Nothing useful can be done if stdout is closed.
            let _ = writeln!(stdout, "cargo::error={line}");
        }
    }
}

impl From<crate::Error> for Error {
    fn from(e: crate::Error) -> Self {
        Error::new(e)
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "armgen: {}", self.inner)?;
        if let Some(h) = &self.hint {
            write!(f, "\n  fix: {h}")?;
        }
        Ok(())
    }
}

impl fmt::Debug for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Display::fmt(self, f)
    }
}

impl std::error::Error for Error {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        Some(&*self.inner)
    }
}

fn option_error(option: &str, problem: impl Into<String>, fix: impl Into<String>) -> Error {
    Error::new(crate::Error::Option { option: option.into(), problem: problem.into(), fix: fix.into() })
}

impl Config {
    /// The build-script driver: prints `cargo:rerun-if-changed=` for every input file, generates
    /// in memory, writes the files whose content changed into the output folder
    /// ([`Config::out_dir`], default `OUT_DIR`), and prints front-end warnings as
    /// `cargo:warning=`. Nothing is written if generation fails.
    pub fn compile(&self) -> Result<Generated, Error> {
        self.compile_to(&mut std::io::stdout().lock())
    }

    /// [`compile`](Config::compile), writing the cargo directives to `cargo` instead of stdout
    /// (for tests, or for a tool that drives build scripts itself).
    pub fn compile_to(&self, cargo: &mut dyn Write) -> Result<Generated, Error> {
        let mut inputs = self.inputs();
        // First, so that cargo re-runs the script once a broken input is fixed.
        for p in &inputs {
            directive(cargo, &format!("cargo:rerun-if-changed={}", p.display()))?;
        }
        let out_dir = match &self.out_dir {
            Some(d) => d.clone(),
            None => std::env::var_os("OUT_DIR").map(PathBuf::from).ok_or_else(|| {
                option_error(
                    "OUT_DIR",
                    "the environment variable OUT_DIR is not set (this is not running inside a cargo build script)",
                    "call this from build.rs, or set the folder with Config::out_dir",
                )
            })?,
        };
        let output = self.generate()?;
        // Anything else the generator read (none today; e.g. included files later).
        for p in &output.inputs {
            if !inputs.contains(p) {
                directive(cargo, &format!("cargo:rerun-if-changed={}", p.display()))?;
                inputs.push(p.clone());
            }
        }
        let files = output.write(&out_dir)?;
        for w in &output.warnings {
            // The front end's warnings already name the file and the element.
            directive(cargo, &format!("cargo:warning=armgen: {}", w.replace('\n', " ")))?;
        }
        let name = output.unit.name.clone();
        Ok(Generated { out_dir, name, files, inputs, output })
    }
}

fn directive(cargo: &mut dyn Write, line: &str) -> Result<(), Error> {
    writeln!(cargo, "{line}")
        .map_err(|source| Error::new(crate::Error::Write { path: PathBuf::from("<cargo directives>"), source }))
}

/// The one-line build script: generates the Rust dynamics of the robot at `robot` (path relative
/// to the package root) into `OUT_DIR`, as `<robot name>.rs`, with every default of [`Config`].
///
/// On failure it reports the error as cargo diagnostics ([`Error::emit_cargo_error`]) and ends
/// the build script, so the build fails with exactly the message (file, element, fix):
///
/// ```text
/// error: myarm@0.1.0: armgen: urdf/panda.urdf:67:3: joint "panda_joint1": joint type "floating" is not supported
/// error: myarm@0.1.0:   fix: armgen models fixed-base trees of revolute, continuous, prismatic and fixed joints; …
/// error: build script logged errors
/// ```
///
/// No panic, no backtrace. A build script that wants to handle the error itself uses
/// [`Config::compile`], which returns it.
///
/// The script then exits with status 0 on purpose: cargo fails the build on a `cargo::error`
/// line whatever the exit status (cargo ≥ 1.84; older cargos that know the `cargo::` syntax
/// reject the unknown key, which fails the build too), while a non-zero status makes cargo add a "failed to run custom build command" block,
/// a dump of everything the script printed and a hint about backtraces, which bury the message.
///
/// ```no_run
/// // build.rs
/// fn main() {
///     armgen::build_script::compile_robot("urdf/panda.urdf");
/// }
/// ```
pub fn compile_robot(robot: impl AsRef<Path>) -> Generated {
    match Config::new(robot).compile() {
        Ok(g) => g,
        Err(e) => {
            e.emit_cargo_error();
            // Status 0: the `cargo::error` lines already fail the build (see above).
            std::process::exit(0)
        }
    }
}
