//! The `armgen` command line.

use anyhow::Context;
use armgen::back::Precision;
use armgen::{Config, Lang};
use armgen_cli::check_c::{self, CCompiler};
use clap::{Parser, Subcommand};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "armgen",
    version,
    about = "Generate flat, allocation-free robot dynamics and controllers (Rust and C) from a URDF, a DH table or an MJCF file"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Generate dynamics code for a robot (a .urdf, a DH .toml or an MJCF .xml).
    Generate {
        /// Robot description: a .urdf, a DH .toml or an MJCF .xml.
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
        /// Dynamics functions take the base parameters `theta[NBASE]` (order of
        /// `<name>_base_params`) as their first argument instead of folding the robot file's
        /// values in, so identified parameters drop in without regenerating. The controllers keep
        /// θ in their state (initially the robot file's) and take new values from `set_params`.
        #[arg(long)]
        runtime_params: bool,
        /// Take every angle and axis as written (default: angles within 1e-5 rad of a right angle,
        /// and axis components below 1e-5, are snapped, with a warning saying what was snapped).
        #[arg(long)]
        exact: bool,
        /// What to do with a link inertia that violates the triangle inequality: strict (refuse),
        /// balance (raise the two smaller principal moments to the nearest valid inertia, with a
        /// warning) or accept (take it as written, with a warning). Default: a violation below
        /// 1e-6 of the robot's largest principal moment is balanced, a larger one refused.
        #[arg(long, value_name = "strict|balance|accept")]
        inertia: Option<String>,
        /// Refuse robots with more degrees of freedom than this (generation cost grows faster
        /// than the square of the DOF).
        #[arg(long, value_name = "N", default_value_t = armgen::front::DEFAULT_MAX_DOF)]
        max_dof: usize,
        /// Drive file (TOML: joint armature and friction). Default: `<robot stem>.drive.toml`
        /// next to the robot file if it exists.
        #[arg(long, value_name = "FILE")]
        drive: Option<PathBuf>,
        /// Links that get task-space functions (pose, Jacobian, Jdot qd), comma-separated
        /// (default: every leaf link that a joint moves).
        #[arg(long, value_name = "LINK,LINK", value_delimiter = ',')]
        frames: Vec<String>,
        /// Functions to generate, comma-separated: groups (dynamics, fused, regressor, task,
        /// derivatives, all) or single functions (e.g. gravity,mass_matrix). Default: dynamics
        /// (M, C, G, ID, FD, C qd + G + friction, friction). --frames implies task.
        #[arg(long, value_name = "GROUP,...", value_delimiter = ',')]
        functions: Vec<String>,
    },
    /// Regenerate every robot of a bundle manifest (e.g. generated/bundled.toml).
    Bundle {
        /// The manifest.
        manifest: PathBuf,
        /// Write into this folder instead of the manifest's (same layout).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Size of the generated code: per function, operation counts, temporaries and lines of C and
    /// Rust, against Featherstone's RNEA/CRBA counts (Table 10.1) for the robot's DOF.
    Stats {
        /// Robot description: a .urdf, a DH .toml or an MJCF .xml.
        robot: PathBuf,
        /// Also measure the controller kernels of this spec (TOML).
        #[arg(long, value_name = "FILE")]
        controller: Option<PathBuf>,
        /// Print JSON instead of a Markdown table.
        #[arg(long)]
        json: bool,
        /// Count the run-time-parameter variant (see `generate --runtime-params`).
        #[arg(long)]
        runtime_params: bool,
        /// Take every angle and axis as written (default: angles within 1e-5 rad of a right angle,
        /// and axis components below 1e-5, are snapped, with a warning saying what was snapped).
        #[arg(long)]
        exact: bool,
        /// What to do with a link inertia that violates the triangle inequality: strict (refuse),
        /// balance (raise the two smaller principal moments to the nearest valid inertia, with a
        /// warning) or accept (take it as written, with a warning). Default: a violation below
        /// 1e-6 of the robot's largest principal moment is balanced, a larger one refused.
        #[arg(long, value_name = "strict|balance|accept")]
        inertia: Option<String>,
        /// Refuse robots with more degrees of freedom than this (generation cost grows faster
        /// than the square of the DOF).
        #[arg(long, value_name = "N", default_value_t = armgen::front::DEFAULT_MAX_DOF)]
        max_dof: usize,
        /// Drive file (TOML: joint armature and friction). Default: `<robot stem>.drive.toml`
        /// next to the robot file if it exists.
        #[arg(long, value_name = "FILE")]
        drive: Option<PathBuf>,
        /// Links that get task-space functions (pose, Jacobian, Jdot qd), comma-separated
        /// (default: every leaf link that a joint moves).
        #[arg(long, value_name = "LINK,LINK", value_delimiter = ',')]
        frames: Vec<String>,
        /// Functions to generate, comma-separated: groups (dynamics, fused, regressor, task,
        /// derivatives, all) or single functions (e.g. gravity,mass_matrix). Default: dynamics
        /// (M, C, G, ID, FD, C qd + G + friction, friction). --frames implies task.
        #[arg(long, value_name = "GROUP,...", value_delimiter = ',')]
        functions: Vec<String>,
    },
    /// Validate the generated expressions against the independent numeric reference.
    Check {
        /// Robot description: a .urdf, a DH .toml or an MJCF .xml.
        robot: PathBuf,
        /// Number of random states (at most 100000: each is kept, with its reference values, for
        /// the C harness).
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
        /// Take every angle and axis as written (default: angles within 1e-5 rad of a right angle,
        /// and axis components below 1e-5, are snapped, with a warning saying what was snapped).
        #[arg(long)]
        exact: bool,
        /// What to do with a link inertia that violates the triangle inequality: strict (refuse),
        /// balance (raise the two smaller principal moments to the nearest valid inertia, with a
        /// warning) or accept (take it as written, with a warning). Default: a violation below
        /// 1e-6 of the robot's largest principal moment is balanced, a larger one refused.
        #[arg(long, value_name = "strict|balance|accept")]
        inertia: Option<String>,
        /// Refuse robots with more degrees of freedom than this (generation cost grows faster
        /// than the square of the DOF).
        #[arg(long, value_name = "N", default_value_t = armgen::front::DEFAULT_MAX_DOF)]
        max_dof: usize,
        /// Drive file (TOML: joint armature and friction). Default: `<robot stem>.drive.toml`
        /// next to the robot file if it exists.
        #[arg(long, value_name = "FILE")]
        drive: Option<PathBuf>,
        /// Links that get task-space functions (pose, Jacobian, Jdot qd), comma-separated
        /// (default: every leaf link that a joint moves).
        #[arg(long, value_name = "LINK,LINK", value_delimiter = ',')]
        frames: Vec<String>,
        /// Functions to generate, comma-separated: groups (dynamics, fused, regressor, task,
        /// derivatives, all) or single functions (e.g. gravity,mass_matrix). Default: dynamics
        /// (M, C, G, ID, FD, C qd + G + friction, friction). --frames implies task.
        #[arg(long, value_name = "GROUP,...", value_delimiter = ',')]
        functions: Vec<String>,
    },
    /// An excitation trajectory for identification: per joint a finite Fourier series, optimised
    /// for the condition number of the stacked base regressor within the robot file's position
    /// and velocity limits (and --max-acceleration). Writes `t, q_<joint>, qd_<joint>, qdd_<joint>`.
    Excite(armgen_cli::excite::Options),
    /// Identify the base and drive-train parameters from one or more logged CSVs (`t, q_<joint>,
    /// tau_<joint>`, optionally `qd_<joint>, qdd_<joint>`) by two-step weighted least squares, then
    /// a physically consistent standard set; writes identified.toml, the robot file with the
    /// identified inertials, its drive file, report.md and torque.png (validate.png with
    /// --validate held-out logs) into --out. With --payload LINK: the mass, centre of mass and
    /// inertia of a payload fixed to LINK, the arm's parameters fixed (payload.toml,
    /// payload_report.md; --unloaded logs of the same motion without it; --write-urdf).
    Identify {
        #[command(flatten)]
        options: armgen_cli::identify::Options,
        #[command(flatten)]
        payload: armgen_cli::identify::payload::PayloadOptions,
    },
    /// Payloads identified by `identify --payload`: `armgen payload apply ROBOT payload.toml`
    /// prints the robot's base parameters θ with the payload (for --runtime-params units).
    Payload(armgen_cli::identify::payload::PayloadCommand),
    #[cfg(feature = "simulate")]
    /// Simulate the controllers armgen generates for a robot (default: the bundled sagittarius arm
    /// with its seed spec, on the seed experiment, 5 s at 1 ms) in closed loop with the numeric
    /// reference dynamics, and write a CSV of every time series, simulate.json, plots (SVG + PNG)
    /// and a comparison table. The controllers are generated at run time from the spec and run
    /// through the IR interpreter (the operations the emitted code performs).
    Simulate {
        /// Robot description (URDF or DH TOML); default the bundled urdf/sagittarius.toml.
        #[arg(long = "robot", value_name = "FILE")]
        robot_flag: Option<PathBuf>,
        /// The robot as a positional argument (same as --robot).
        robot: Option<PathBuf>,
        /// Controller spec (TOML); default ROBOT.control.toml beside the robot file, else armgen's
        /// default spec. A comma-separated list of law names is also accepted (as --laws).
        #[arg(long, value_name = "SPEC")]
        controller: Option<String>,
        /// Controllers to run, comma-separated: hofa, ct, pd, backstepping (default every one the
        /// spec designs).
        #[arg(long, value_name = "LIST")]
        laws: Option<String>,
        /// Simulated time (s).
        #[arg(long, default_value_t = 5.0)]
        duration: f64,
        /// Controller sample time (s); default the spec's dt (another value is a sample-period
        /// mismatch experiment).
        #[arg(long)]
        dt: Option<f64>,
        /// Output folder.
        #[arg(long, default_value = "out/simulate")]
        out: PathBuf,
        /// Plant link masses and inertias = nominal × S (the controllers keep the nominal model).
        /// `--mismatch S` is the older name of the same option.
        #[arg(long, visible_alias = "mismatch", value_name = "S", default_value_t = 1.0)]
        mass_scale: f64,
        /// Samples of actuation delay: the command of sample k is applied over sample k + K.
        #[arg(long, value_name = "K", default_value_t = 0)]
        delay: usize,
        /// Gaussian measurement noise on q (rad) and q̇ (rad/s), standard deviation.
        #[arg(long, value_name = "SIGMA", default_value_t = 0.0)]
        noise: f64,
        /// Run without the disturbance d(t).
        #[arg(long)]
        no_disturbance: bool,
        /// Generate the controllers with the robot file's efforts as torque limits (they clip
        /// and feed the applied torque to their observer) and clip the plant input there.
        #[arg(long)]
        torque_limits: bool,
        /// Rate-limit the reference the controllers see at the robot file's velocity limits,
        /// starting from the measured q(0) (a prefilter against large initial errors).
        #[arg(long)]
        velocity_limit: bool,
        /// Constant reference q_ref(0) instead of the sinusoids.
        #[arg(long)]
        setpoint: bool,
        /// Run the scenario table instead (the robot's scenario as given, no disturbance, noise
        /// σ = 1e-3, plant mass ×0.5 and ×2, one sample of delay; every controller) and write
        /// scenarios.md and scenarios.json.
        #[arg(long)]
        scenarios: bool,
        /// Compare at equal peak torque: scale the PD and backstepping gains (one bandwidth
        /// factor each, damping kept) so that their peak |u| on the scenario (the seed
        /// experiment with --scenarios) equals HOFA + NDO's; prints the factors chosen.
        #[arg(long)]
        equal_peak_torque: bool,
    },
}

/// Most random states of `armgen check`.
const MAX_STATES: usize = 100_000;

fn parse_gravity(s: &str) -> anyhow::Result<[f64; 3]> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    let nums: Result<Vec<f64>, _> = parts.iter().map(|p| p.parse::<f64>()).collect();
    match nums {
        Ok(v) if v.len() == 3 && v.iter().all(|x| x.is_finite()) => {
            match armgen::desc::gravity_problem([v[0], v[1], v[2]]) {
                None => Ok([v[0], v[1], v[2]]),
                Some((problem, fix)) => Err(armgen::Error::Option { option: "--gravity".into(), problem, fix }.into()),
            }
        }
        _ => Err(armgen::Error::Option {
            option: "--gravity".into(),
            problem: format!("\"{s}\" is not three finite numbers"),
            fix: "write it as gx,gy,gz, e.g. --gravity 0,0,-9.81".into(),
        }
        .into()),
    }
}

fn parse_precision(s: &str) -> anyhow::Result<Precision> {
    match s {
        "f64" => Ok(Precision::F64),
        "f32" => Ok(Precision::F32),
        other => Err(armgen::Error::Option {
            option: "--precision".into(),
            problem: format!("unknown precision \"{other}\""),
            fix: "use f64 or f32".into(),
        }
        .into()),
    }
}

/// The `Config` every command starts from: the robot, C and Rust, the loading options.
fn base_config(
    robot: &Path,
    exact: bool,
    inertia: Option<&str>,
    max_dof: usize,
    drive: Option<&Path>,
    frames: &[String],
    functions: &[String],
) -> anyhow::Result<Config> {
    let mut config = Config::new(robot);
    if let Some(p) = inertia {
        config.inertia(p.parse()?);
    }
    if !functions.is_empty() {
        config.functions(functions);
    }
    config.exact(exact).max_dof(max_dof).langs(&[Lang::C, Lang::Rust]);
    if let Some(d) = drive {
        config.drive(d);
    }
    if !frames.is_empty() {
        config.frames(frames);
    }
    Ok(config)
}

/// Prints the front end's and the generator's warnings on stderr.
fn warn(output: &armgen::Output) {
    for w in &output.warnings {
        eprintln!("warning: {w}");
    }
}

/// Prints the rows of a report and fails if any row failed.
fn report(report: &armgen::check::Report, what: &Path, kind: &str) -> anyhow::Result<()> {
    print!("{report}");
    if report.passed() {
        Ok(())
    } else {
        anyhow::bail!("{}: {kind}validation failed", what.display())
    }
}

fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Generate {
            robot,
            lang,
            out,
            name,
            gravity,
            precision,
            check,
            controller,
            no_controller,
            runtime_params,
            exact,
            inertia,
            max_dof,
            drive,
            frames,
            functions,
        } => {
            let t0 = std::time::Instant::now();
            let mut config =
                base_config(&robot, exact, inertia.as_deref(), max_dof, drive.as_deref(), &frames, &functions)?;
            config.runtime_params(runtime_params);
            if let Some(n) = &name {
                config.name(n);
            }
            if let Some(g) = &gravity {
                config.gravity(parse_gravity(g)?);
            }
            if !lang.is_empty() {
                let langs: Result<Vec<Lang>, _> = lang.iter().map(|l| l.parse()).collect();
                config.langs(&langs?);
            }
            config.precision(parse_precision(&precision)?);
            let chosen =
                if no_controller { None } else { select_controller(&mut config, &robot, controller.as_deref()) };
            let mut output = config.generate()?;
            // The parameter table for scripts (identification), beside the code that holds it.
            if let Some(params) = &output.params {
                let json = params.to_json(&output.robot.desc.name);
                output.files.insert(
                    0,
                    armgen::generate::File { name: format!("{}_params.json", output.unit.name), contents: json },
                );
            }
            if let Some(line) = chosen {
                println!("{line}");
            }
            warn(&output);
            let written = hold_signals(|| output.write(&out))?;
            let dt = t0.elapsed();
            println!(
                "{} ({} DOF, joints: {}) generated in {:.1} ms",
                robot.display(),
                output.robot.model.dof(),
                output.robot.model.joint_names().join(", "),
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
            if let (Some(cu), Some(design)) = (&output.control, &output.design) {
                print_controller(cu, design);
            }
            for w in written {
                println!("  {} {}", if w.changed { "wrote    " } else { "unchanged" }, w.path.display());
            }
            if check {
                // What was written: the interpreter runs the printed unit, the C harness compiles
                // the files as they are on disk.
                let (mut rep, samples) = armgen::check::check(&output, 1000)?;
                let c_files = check_c::c_on_disk(&output, &out)?;
                if !c_files.is_empty() {
                    check_c::c_check(&output, &c_files, &CCompiler::Auto, &samples, &mut rep)?;
                }
                report(&rep, &robot, "")?;
                if output.control.is_some() {
                    report(&armgen::check::control::check(&output, 1000)?, &robot, "controller ")?;
                }
            }
            Ok(())
        }
        Command::Bundle { manifest, out } => {
            let bundle = armgen_cli::bundle::generate(&manifest)?;
            let dir = out.unwrap_or_else(|| bundle.dir.clone());
            for w in hold_signals(|| bundle.write_into(&dir))? {
                println!("  {} {}", if w.changed { "wrote    " } else { "unchanged" }, w.path.display());
            }
            Ok(())
        }
        Command::Stats {
            robot,
            controller,
            json,
            runtime_params,
            exact,
            inertia,
            max_dof,
            drive,
            frames,
            functions,
        } => {
            let mut config =
                base_config(&robot, exact, inertia.as_deref(), max_dof, drive.as_deref(), &frames, &functions)?;
            config.runtime_params(runtime_params);
            if let Some(spec) = &controller {
                config.controller(spec);
            }
            let output = config.generate()?;
            warn(&output);
            let mut stats = armgen_cli::stats::Stats::of(&output, &robot.display().to_string());
            stats.measure_m4f(&output)?;
            if json {
                println!("{}", serde_json::to_string_pretty(&stats)?);
            } else {
                print!("{}", stats.markdown());
            }
            Ok(())
        }
        Command::Check {
            robot,
            states,
            gravity,
            controller,
            cc,
            no_c,
            exact,
            inertia,
            max_dof,
            drive,
            frames,
            functions,
        } => {
            if !(1..=MAX_STATES).contains(&states) {
                anyhow::bail!(armgen::Error::Option {
                    option: "--states".into(),
                    problem: format!("{states} is not in 1..={MAX_STATES} (every state is kept for the C harness)"),
                    fix:
                        "e.g. --states 1000 (the default); run check several times with other robots or seeds for more"
                            .into(),
                });
            }
            let mut config =
                base_config(&robot, exact, inertia.as_deref(), max_dof, drive.as_deref(), &frames, &functions)?;
            if let Some(g) = &gravity {
                config.gravity(parse_gravity(g)?);
            }
            if let Some(spec) = &controller {
                config.controller(spec);
            }
            let output = config.generate().with_context(|| format!("checking {}", robot.display()))?;
            warn(&output);
            if let Some(spec) = &controller {
                let rep = armgen::check::control::check(&output, states)
                    .with_context(|| format!("checking the controllers of {}", spec.display()))?;
                report(&rep, spec, "controller ")?;
            }
            let cc = match (cc, no_c) {
                (_, true) => CCompiler::Skip,
                (Some(cmd), false) => CCompiler::Command(cmd),
                (None, false) => CCompiler::Auto,
            };
            let (mut rep, samples) =
                armgen::check::check(&output, states).with_context(|| format!("checking {}", robot.display()))?;
            check_c::c_check(&output, &check_c::emitted_c(&output), &cc, &samples, &mut rep)?;
            report(&rep, &robot, "")
        }
        Command::Excite(options) => {
            armgen_cli::excite::run(&options)?;
            Ok(())
        }
        Command::Identify { options, payload } => armgen_cli::identify::payload::run_command(&options, &payload),
        Command::Payload(c) => armgen_cli::identify::payload::run_payload_command(&c),
        #[cfg(feature = "simulate")]
        Command::Simulate {
            robot_flag,
            robot,
            controller,
            laws,
            duration,
            dt,
            out,
            mass_scale,
            delay,
            noise,
            no_disturbance,
            torque_limits,
            velocity_limit,
            setpoint,
            scenarios,
            equal_peak_torque,
        } => {
            if robot_flag.is_some() && robot.is_some() {
                anyhow::bail!(armgen::error::Error::Option {
                    option: "--robot".into(),
                    problem: "the robot is given twice (as --robot and as an argument)".into(),
                    fix: "give it once".into(),
                });
            }
            armgen_cli::simulate::cli::run(&armgen_cli::simulate::cli::Options {
                robot: robot_flag.or(robot),
                controller,
                laws,
                duration,
                dt,
                out,
                mass_scale,
                delay,
                noise,
                disturbance: !no_disturbance,
                torque_limits,
                velocity_limit,
                setpoint,
                scenarios,
                equal_peak_torque,
            })
        }
    }
}

/// Runs `f` with SIGINT, SIGTERM, SIGHUP and SIGQUIT held (blocked, not ignored): one that
/// arrives while the files are being written is delivered when `f` returns, after every
/// temporary file was renamed into place or removed, so an interrupted run leaves either the
/// old or the new files, and no temporary.
#[cfg(unix)]
fn hold_signals<T>(f: impl FnOnce() -> T) -> T {
    // SAFETY: plain libc calls on a local, zero-initialised sigset_t; the previous mask is
    // restored before returning.
    unsafe {
        let mut set: libc::sigset_t = std::mem::zeroed();
        let mut old: libc::sigset_t = std::mem::zeroed();
        libc::sigemptyset(&mut set);
        for sig in [libc::SIGINT, libc::SIGTERM, libc::SIGHUP, libc::SIGQUIT] {
            libc::sigaddset(&mut set, sig);
        }
        libc::pthread_sigmask(libc::SIG_BLOCK, &set, &mut old);
        let result = f();
        libc::pthread_sigmask(libc::SIG_SETMASK, &old, std::ptr::null_mut());
        result
    }
}
#[cfg(not(unix))]
fn hold_signals<T>(f: impl FnOnce() -> T) -> T {
    f()
}

/// `--controller FILE`, else `<stem>.control.toml` beside the robot, else the default spec; the
/// line saying which, printed once generation succeeded.
fn select_controller(config: &mut Config, robot: &Path, spec: Option<&Path>) -> Option<String> {
    let sibling = robot.with_file_name(format!(
        "{}.control.toml",
        robot.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default()
    ));
    match spec {
        Some(s) => {
            config.controller(s);
            None
        }
        None if sibling.is_file() => {
            config.controller(&sibling);
            Some(format!("controller spec: {} (found next to the robot file)", sibling.display()))
        }
        None => {
            config.default_controller();
            Some(format!(
                "controller spec: none given and no {} found: using the default controller (--no-controller to skip)",
                sibling.display()
            ))
        }
    }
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
    // Usage errors exit with status 1 like every other error (clap's own default is 2); --help
    // and --version print and succeed.
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            let code = if e.use_stderr() { ExitCode::FAILURE } else { ExitCode::SUCCESS };
            let _ = e.print();
            return code;
        }
    };
    match run(cli) {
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

#[cfg(test)]
mod tests {
    use super::Cli;
    use clap::CommandFactory;

    /// Every `armgen generate` option is a key of a bundle manifest entry under the same name
    /// (`-` for `_`; armgen::options::Options defines them), except those that are not generation
    /// options.
    #[test]
    fn generate_options_are_manifest_keys() {
        // Not options of one generation: where to write, what to run after, and the robot (an
        // entry's `file`); an entry without `controller` has none (`--no-controller`).
        let not_options = ["robot", "out", "check", "no_controller", "help"];
        let cli = Cli::command();
        let generate = cli.find_subcommand("generate").expect("generate subcommand");
        let keys = armgen::options::Options::keys();
        let mut checked = 0;
        for arg in generate.get_arguments() {
            let id = arg.get_id().as_str().replace('-', "_");
            if not_options.contains(&id.as_str()) {
                continue;
            }
            assert!(keys.contains(&id.as_str()), "armgen generate --{id} is not a manifest key ({keys:?})");
            checked += 1;
        }
        assert!(checked >= 11, "only {checked} generate options checked");
    }
}
