//! The `armgen` command line.

use anyhow::Context;
use armgen::back::Precision;
use armgen::{Generator, Lang};
use clap::{Parser, Subcommand};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "armgen",
    version,
    about = "Generate flat, allocation-free robot dynamics (Rust and C) from URDF or DH tables"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Generate dynamics code for a robot (.urdf or DH .toml).
    Generate {
        /// Robot description: a .urdf file or a DH table (.toml).
        robot: PathBuf,
        /// Output language(s): c, rust (repeat or comma-separate; default both).
        #[arg(long, value_delimiter = ',')]
        lang: Vec<String>,
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
        /// Identifier prefix / module name (default: the robot's name, sanitised).
        #[arg(long)]
        name: Option<String>,
        /// Gravity in the root frame, m/s² (default 0,0,-9.81 or the DH file's).
        #[arg(long, value_name = "GX,GY,GZ", allow_hyphen_values = true)]
        gravity: Option<String>,
        /// Floating-point precision of the emitted code.
        #[arg(long, default_value = "f64")]
        precision: String,
        /// After writing, validate against the numeric reference (like `armgen check`).
        #[arg(long)]
        check: bool,
        /// Controller spec (TOML). Default: `<robot stem>.control.toml` next to the robot file if
        /// it exists, else a default derived from the robot (and said so).
        #[arg(long, value_name = "FILE")]
        controller: Option<PathBuf>,
        /// Generate the dynamics only, no controller.
        #[arg(long, conflicts_with = "controller")]
        no_controller: bool,
    },
    /// Regenerate every robot of a bundle manifest (e.g. generated/bundled.toml).
    Bundle {
        /// The manifest.
        manifest: PathBuf,
    },
    /// Size of the generated code: per function, operation counts, temporaries and lines of C and
    /// Rust, against Featherstone's RNEA/CRBA counts (Table 10.1) for the robot's DOF.
    Stats {
        /// Robot description: a .urdf file or a DH table (.toml).
        robot: PathBuf,
        /// Also measure the controller kernels of this spec (TOML).
        #[arg(long, value_name = "FILE")]
        controller: Option<PathBuf>,
        /// Print JSON instead of a Markdown table.
        #[arg(long)]
        json: bool,
    },
    /// Validate the generated expressions against the independent numeric reference.
    Check {
        /// Robot description: a .urdf file or a DH table (.toml).
        robot: PathBuf,
        /// Number of random states.
        #[arg(long, default_value_t = 1000)]
        states: usize,
        /// Gravity in the root frame, m/s².
        #[arg(long, value_name = "GX,GY,GZ", allow_hyphen_values = true)]
        gravity: Option<String>,
        /// Also check the controllers of this spec (TOML): design checks, and the traced laws
        /// against the reference implementation of the same laws.
        #[arg(long, value_name = "FILE")]
        controller: Option<PathBuf>,
        /// Also compile the emitted C with this command (program and flags, e.g. "gcc -O2" or
        /// "clang -fsanitize=address,undefined -fno-sanitize-recover=all -g -O1"), run it on the
        /// same states and add its rows. The strict flags (-std=c99 -Wall … -Werror) are added.
        /// Default: `cc` if installed (skipped with a note if not); a given compiler must exist.
        #[arg(long, value_name = "CMD", allow_hyphen_values = true)]
        cc: Option<String>,
        /// Do not compile and run the emitted C.
        #[arg(long, conflicts_with = "cc")]
        no_c: bool,
    },
    /// Simulate the generated controllers of the bundled sagittarius arm in closed loop with the
    /// numeric reference dynamics (default: the seed experiment, 5 s at 1 ms) and write a CSV of
    /// every time series, plots (SVG + PNG) and a comparison table.
    Simulate {
        /// Robot description; only the bundled arm (urdf/sagittarius.toml) is linked in this version.
        robot: Option<PathBuf>,
        /// Controllers to run, comma-separated: hofa, ct, pd, backstepping (default all).
        #[arg(long, value_name = "SPEC")]
        controller: Option<String>,
        /// Simulated time (s).
        #[arg(long, default_value_t = 5.0)]
        duration: f64,
        /// Controller sample time (s); the generated controllers were designed for 0.001.
        #[arg(long)]
        dt: Option<f64>,
        /// Output folder.
        #[arg(long, default_value = "out/simulate")]
        out: PathBuf,
        /// Plant masses and inertias = nominal × F (the controllers keep the nominal model).
        #[arg(long, value_name = "F", default_value_t = 1.0)]
        mismatch: f64,
        /// Gaussian measurement noise on q (rad) and q̇ (rad/s), standard deviation.
        #[arg(long, value_name = "SIGMA", default_value_t = 0.0)]
        noise: f64,
        /// Run without the seed disturbance d(t).
        #[arg(long)]
        no_disturbance: bool,
        /// Clip the applied torque at the robot file's efforts (at the actuator).
        #[arg(long)]
        torque_limits: bool,
        /// Constant reference q_ref(0) instead of the sinusoids.
        #[arg(long)]
        setpoint: bool,
    },
}

fn parse_gravity(s: &str) -> anyhow::Result<[f64; 3]> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    let nums: Result<Vec<f64>, _> = parts.iter().map(|p| p.parse::<f64>()).collect();
    match nums {
        Ok(v) if v.len() == 3 && v.iter().all(|x| x.is_finite()) => Ok([v[0], v[1], v[2]]),
        _ => Err(armgen::Error::Option {
            option: "--gravity".into(),
            problem: format!("\"{s}\" is not three finite numbers"),
            fix: "write it as gx,gy,gz, e.g. --gravity 0,0,-9.81".into(),
        }
        .into()),
    }
}

fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Generate { robot, lang, out, name, gravity, precision, check, controller, no_controller } => {
            let t0 = std::time::Instant::now();
            let mut gen = Generator::from_file(&robot)?;
            if let Some(n) = &name {
                gen.name(n);
            }
            if let Some(g) = &gravity {
                gen.gravity(parse_gravity(g)?);
            }
            if !lang.is_empty() {
                let langs: Result<Vec<Lang>, _> = lang.iter().map(|l| l.parse()).collect();
                gen.langs(&langs?);
            }
            gen.precision(match precision.as_str() {
                "f64" => Precision::F64,
                "f32" => Precision::F32,
                other => {
                    return Err(armgen::Error::Option {
                        option: "--precision".into(),
                        problem: format!("unknown precision \"{other}\""),
                        fix: "use f64 or f32".into(),
                    }
                    .into())
                }
            });
            if !no_controller {
                select_controller(&mut gen, &robot, controller.as_deref())?;
            }
            let output = gen.generate()?;
            for w in &output.warnings {
                eprintln!("warning: {w}");
            }
            let written = output.write(&out)?;
            let dt = t0.elapsed();
            println!(
                "{} ({} DOF, joints: {}) generated in {:.1} ms",
                robot.display(),
                output.model.dof(),
                output.model.joint_names().join(", "),
                dt.as_secs_f64() * 1e3
            );
            for f in &output.unit.functions {
                println!(
                    "  {:21} {:6} ops ({})",
                    f.name,
                    f.op_count().total(),
                    armgen::back::ops_comment(&f.op_count())
                );
            }
            if let (Some(cu), Some(design)) = (&output.control, gen.controller_design()) {
                print_controller(cu, design);
            }
            for w in written {
                println!("  {} {}", if w.changed { "wrote    " } else { "unchanged" }, w.path.display());
            }
            if check {
                let report = armgen::check::check(&gen, 1000)?;
                print!("{report}");
                if !report.passed() {
                    anyhow::bail!("{}: validation failed", robot.display());
                }
                if gen.controller_design().is_some() {
                    let report = armgen::control::verify::check(&gen, 1000)?;
                    print!("{report}");
                    if !report.passed() {
                        anyhow::bail!("{}: controller validation failed", robot.display());
                    }
                }
            }
            Ok(())
        }
        Command::Bundle { manifest } => {
            let bundle = armgen::bundle::generate(&manifest)?;
            for w in bundle.write()? {
                println!("  {} {}", if w.changed { "wrote    " } else { "unchanged" }, w.path.display());
            }
            Ok(())
        }
        Command::Stats { robot, controller, json } => {
            let mut gen = Generator::from_file(&robot)?;
            if let Some(spec) = &controller {
                gen.controller(spec)?;
            }
            let output = gen.generate()?;
            let stats = armgen::stats::Stats::of(&output, &robot.display().to_string());
            if json {
                println!("{}", serde_json::to_string_pretty(&stats)?);
            } else {
                print!("{}", stats.markdown());
            }
            Ok(())
        }
        Command::Check { robot, states, gravity, controller, cc, no_c } => {
            let mut gen = Generator::from_file(&robot)?;
            if let Some(g) = &gravity {
                gen.gravity(parse_gravity(g)?);
            }
            if let Some(spec) = &controller {
                gen.controller(spec)?;
                let report = armgen::control::verify::check(&gen, states)
                    .with_context(|| format!("checking the controllers of {}", spec.display()))?;
                print!("{report}");
                if !report.passed() {
                    anyhow::bail!("{}: controller validation failed", spec.display());
                }
            }
            let cc = match (cc, no_c) {
                (_, true) => armgen::check::CCompiler::Skip,
                (Some(cmd), false) => armgen::check::CCompiler::Command(cmd),
                (None, false) => armgen::check::CCompiler::Auto,
            };
            let options = armgen::check::Options { states, cc };
            let report =
                armgen::check::check_with(&gen, &options).with_context(|| format!("checking {}", robot.display()))?;
            print!("{report}");
            if report.passed() {
                Ok(())
            } else {
                anyhow::bail!("{}: validation failed", robot.display())
            }
        }
        Command::Simulate {
            robot,
            controller,
            duration,
            dt,
            out,
            mismatch,
            noise,
            no_disturbance,
            torque_limits,
            setpoint,
        } => armgen::simulate::cli::run(&armgen::simulate::cli::Options {
            robot,
            controller,
            duration,
            dt,
            out,
            mismatch,
            noise,
            disturbance: !no_disturbance,
            torque_limits,
            setpoint,
        }),
    }
}

/// `--controller FILE`, else `<stem>.control.toml` beside the robot, else the default spec.
fn select_controller(gen: &mut Generator, robot: &Path, spec: Option<&Path>) -> anyhow::Result<()> {
    let sibling = robot.with_file_name(format!(
        "{}.control.toml",
        robot.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default()
    ));
    match spec {
        Some(s) => gen.controller(s)?,
        None if sibling.is_file() => {
            println!("controller spec: {} (found next to the robot file)", sibling.display());
            gen.controller(&sibling)?
        }
        None => {
            println!(
                "controller spec: none given and no {} found: using the default controller (--no-controller to skip)",
                sibling.display()
            );
            gen.default_controller()?
        }
    };
    Ok(())
}

fn print_controller(cu: &armgen::control::ControlUnit, design: &armgen::control::design::Design) {
    match &design.spec {
        Some(p) => println!("  controllers from {}:", p.display()),
        None => println!("  controllers from the default spec:"),
    }
    for law in &cu.laws {
        let f = &law.kernel;
        println!(
            "  {:21} {:6} ops ({})",
            format!("{}_step", law.kind.id()),
            f.op_count().total(),
            armgen::back::ops_comment(&f.op_count())
        );
    }
    for note in &design.notes {
        println!("    {note}");
    }
}

fn main() -> ExitCode {
    // Like other Unix filters, end quietly when the reader goes away (`armgen stats | head`)
    // instead of panicking on the failed write: Rust ignores SIGPIPE by default.
    #[cfg(unix)]
    // SAFETY: called first thing in main, before any thread exists; SIG_DFL is a valid handler.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            // armgen's errors already print their cause (an I/O error) in their message; print the
            // chain only when a context was added around them.
            match e.chain().next().and_then(|top| top.downcast_ref::<armgen::Error>()) {
                Some(inner) if e.chain().count() <= 2 => eprintln!("error: {inner}"),
                _ => eprintln!("error: {e:#}"),
            }
            ExitCode::FAILURE
        }
    }
}
