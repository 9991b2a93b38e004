//! The `armgen simulate` command: options → scenario → runs → files and the printed table.

use super::{output, Law, Metrics, Scenario, Trace, DOF};
use armgen::error::Error;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};

/// The bundled arm's DH table, as committed (the plant of the default run).
const BUNDLED: &str = include_str!("../../../urdf/sagittarius.toml");
/// Where [`BUNDLED`] lives in the repository (for messages).
const BUNDLED_PATH: &str = "urdf/sagittarius.toml";

/// The command-line options of `armgen simulate`.
#[derive(Clone, Debug)]
pub struct Options {
    /// Robot file; `None` = the bundled arm.
    pub robot: Option<PathBuf>,
    /// Comma-separated law names; `None` = all.
    pub controller: Option<String>,
    /// Simulated time (s).
    pub duration: f64,
    /// Controller sample time (s); `None` = the generated controllers' DT.
    pub dt: Option<f64>,
    /// Output folder.
    pub out: PathBuf,
    /// Plant mass/inertia scale.
    pub mismatch: f64,
    /// Measurement noise σ.
    pub noise: f64,
    /// Seed disturbance on.
    pub disturbance: bool,
    /// Clip at the robot file's efforts.
    pub torque_limits: bool,
    /// Constant reference.
    pub setpoint: bool,
}

fn option_error(option: &str, problem: String, fix: &str) -> anyhow::Error {
    Error::Option { option: option.into(), problem, fix: fix.into() }.into()
}

fn parse_laws(spec: Option<&str>) -> anyhow::Result<Vec<Law>> {
    let Some(spec) = spec else { return Ok(Law::ALL.to_vec()) };
    if spec.ends_with(".toml") {
        return Err(option_error(
            "--controller",
            format!("\"{spec}\" is a controller spec file, but simulate runs the generated controllers compiled into armgen (from urdf/sagittarius.control.toml)"),
            "give law names instead (--controller hofa,ct,pd,backstepping); to simulate another spec, regenerate with `armgen bundle generated/bundled.toml` and rebuild armgen",
        ));
    }
    let mut laws = Vec::new();
    for part in spec.split(',').filter(|p| !p.trim().is_empty()) {
        let law = Law::parse(part).ok_or_else(|| {
            option_error(
                "--controller",
                format!("unknown controller \"{}\"", part.trim()),
                "use a comma-separated list of hofa, ct, pd, backstepping",
            )
        })?;
        if !laws.contains(&law) {
            laws.push(law);
        }
    }
    if laws.is_empty() {
        return Err(option_error("--controller", "no controller named".into(), "e.g. --controller hofa,backstepping"));
    }
    Ok(laws)
}

/// The plant's description: the bundled arm, or a robot file with the bundled arm's kinematics
/// (its inertial parameters may differ: a mismatched plant).
fn plant_description(robot: Option<&Path>) -> anyhow::Result<armgen::desc::Description> {
    let bundled = armgen::front::dh::parse(Path::new(BUNDLED_PATH), BUNDLED)?;
    let Some(path) = robot else { return Ok(bundled) };
    let desc = armgen::front::load(path)?;
    let same_kinematics = desc.joints.len() == bundled.joints.len()
        && desc.joints.iter().zip(&bundled.joints).all(|(a, b)| {
            a.kind == b.kind
                && a.parent == b.parent
                && a.child == b.child
                && (a.rotation - b.rotation).abs().max() < 1e-9
                && (a.translation - b.translation).abs().max() < 1e-9
                && (a.axis - b.axis).abs().max() < 1e-9
        });
    if !same_kinematics {
        return Err(Error::robot(
            path,
            "robot",
            "this version of armgen links only the bundled sagittarius arm's generated controller (generated/src/sagittarius_control.rs) into the CLI, and this robot's kinematics differ from urdf/sagittarius.toml".to_string(),
            "for another robot, generate its controller at build time (README, \"build.rs\": armgen::build_script::Config::new(\"robot.urdf\").controller(\"robot.control.toml\").compile()), then step it in your own loop against armgen_runtime::reference::Model (see codegen/src/simulate/mod.rs for the loop); or pass a variant of urdf/sagittarius.toml with other masses as the plant",
        )
        .into());
    }
    Ok(desc)
}

/// Smallest accepted controller sample time (s).
pub const MIN_DT: f64 = 1e-6;
/// Most samples simulated per controller (each is kept for the CSV and the plots).
pub const MAX_STEPS: usize = 200_000;

fn validate(o: &Options) -> anyhow::Result<()> {
    if !(o.duration.is_finite() && o.duration > 0.0 && o.duration <= 600.0) {
        return Err(option_error("--duration", format!("{} is not in (0, 600] s", o.duration), "e.g. --duration 5"));
    }
    if let Some(dt) = o.dt {
        if !(dt.is_finite() && dt >= MIN_DT && dt <= o.duration) {
            return Err(option_error(
                "--dt",
                format!("{dt} is not in [{MIN_DT:e} s, duration]"),
                "give the controller sample time in s, e.g. --dt 0.001",
            ));
        }
    }
    let steps = o.duration / o.dt.unwrap_or(1e-3);
    if steps > MAX_STEPS as f64 {
        return Err(option_error(
            "--duration / --dt",
            format!("{steps:.0} samples per controller; at most {MAX_STEPS} are simulated (every sample is kept for the CSV and plots)"),
            "shorten --duration or raise --dt",
        ));
    }
    if !(o.mismatch.is_finite() && o.mismatch > 0.0) {
        return Err(option_error(
            "--mismatch",
            format!("{} is not a positive factor", o.mismatch),
            "e.g. --mismatch 1.1",
        ));
    }
    if !(o.noise.is_finite() && o.noise >= 0.0) {
        return Err(option_error(
            "--noise",
            format!("{} is not a standard deviation ≥ 0", o.noise),
            "e.g. --noise 1e-4",
        ));
    }
    Ok(())
}

fn write(path: &Path, text: &str) -> anyhow::Result<()> {
    std::fs::write(path, text).map_err(|source| Error::Write { path: path.into(), source }.into())
}

/// Runs the command.
pub fn run(o: &Options) -> anyhow::Result<()> {
    validate(o)?;
    let laws = parse_laws(o.controller.as_deref())?;
    let desc = plant_description(o.robot.as_deref())?;
    let mut scenario = Scenario::seed();
    scenario.duration = o.duration;
    if let Some(dt) = o.dt {
        scenario.dt = dt;
    }
    let design_dt = armgen_generated::sagittarius_control::DT;
    // The generated controllers' observer discretisation and gain ramps assume their design
    // period: another --dt is a sample-period mismatch experiment, and says so up front (a law
    // that diverges because of it then fails with this explanation already printed).
    let mismatch_note = ((scenario.dt - design_dt).abs() > 1e-12 * design_dt).then(|| {
        let note = format!(
            "Sample-period mismatch: the generated controllers were designed for dt = {design_dt} s \
             (urdf/sagittarius.control.toml; their observer step and gain ramps assume it) and run here every {} s. \
             To study another rate, set dt in the spec and regenerate.\n\n",
            scenario.dt
        );
        eprintln!("note: {}", note.trim_end());
        note
    });
    scenario.mismatch = o.mismatch;
    scenario.noise = o.noise;
    scenario.disturbance = o.disturbance;
    scenario.setpoint = o.setpoint;
    if o.torque_limits {
        let efforts: Vec<Option<f64>> =
            desc.joints.iter().filter(|j| j.kind.is_actuated()).map(|j| j.limits.effort).collect();
        let mut lim = [0.0; DOF];
        for (i, (l, e)) in lim.iter_mut().zip(&efforts).enumerate() {
            *l = e.ok_or_else(|| {
                option_error(
                    "--torque-limits",
                    format!("joint {} of the robot file has no effort limit", i + 1),
                    "give every joint an effort in the robot file, or drop --torque-limits",
                )
            })?;
        }
        scenario.torque_limits = Some(lim);
    }
    std::fs::create_dir_all(&o.out).map_err(|source| Error::Write { path: o.out.clone(), source })?;
    let tree = desc.to_reference();

    let steps = scenario.steps() + 1;
    let bar = std::io::stderr().is_terminal().then(|| {
        let b = indicatif::ProgressBar::new((steps * laws.len()) as u64);
        b.set_style(
            indicatif::ProgressStyle::with_template("{msg:16} [{bar:40}] {percent:>3}% {eta}")
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        b
    });
    let mut traces: Vec<Trace> = Vec::new();
    for &law in &laws {
        if let Some(b) = &bar {
            b.set_message(law.label());
        }
        let trace = super::run(&tree, &scenario, law, &mut |k| {
            if let Some(b) = &bar {
                if k % 100 == 0 {
                    b.set_position((traces.len() * steps + k) as u64);
                }
            }
        })?;
        traces.push(trace);
    }
    if let Some(b) = bar {
        b.finish_and_clear();
    }

    let metrics: Vec<Metrics> = traces.iter().map(Metrics::of).collect();
    let mut table = format!(
        "Scenario: {} s at dt = {} s (plant RK4 at {} s), {}, mismatch ×{}, noise σ = {}, torque limits {}, {}.\n\n",
        scenario.duration,
        scenario.dt,
        scenario.dt / scenario.substeps as f64,
        if scenario.setpoint { "set-point q_ref(0)" } else { "sinusoid references" },
        scenario.mismatch,
        scenario.noise,
        if scenario.torque_limits.is_some() { "on (robot file efforts, at the actuator)" } else { "off" },
        if scenario.disturbance { "seed disturbance on" } else { "no disturbance" },
    );
    if let Some(note) = &mismatch_note {
        table.push_str(note);
    }
    table.push_str(&output::table(&metrics, scenario.duration));
    for t in &traces {
        if t.bad_steps > 0 {
            table.push_str(&format!("\n{}: {} steps fell back to the safe torque.\n", t.law.label(), t.bad_steps));
        }
    }
    print!("{table}");
    let csv_path = o.out.join("simulate.csv");
    write(&csv_path, &output::csv(&traces))?;
    let md_path = o.out.join("simulate.md");
    write(&md_path, &table)?;
    println!("\nwrote {}\nwrote {}", csv_path.display(), md_path.display());
    if output::register_font() {
        let files = output::plots(&traces, &o.out)
            .map_err(|e| anyhow::anyhow!("{}: cannot draw the plots: {e}", o.out.display()))?;
        for f in files {
            println!("wrote {}", f.display());
        }
    } else {
        println!(
            "note: no TrueType font found (tried DejaVu Sans, Liberation Sans, Arial): plots skipped; \
             set ARMGEN_FONT=/path/to/font.ttf to draw them"
        );
    }
    Ok(())
}
