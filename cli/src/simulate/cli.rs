//! The `armgen simulate` command: options → robot, spec and controllers (generated at run time)
//! → scenario → runs → files and the printed table.

use super::{output, Law, Metrics, Scenario, Setup, Trace};
use armgen::control::spec::Spec;
use armgen::error::Error;
use armgen::generate::Checked;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};

/// The bundled arm's DH table, as committed (the default robot).
const BUNDLED: &str = include_str!("../../../urdf/sagittarius.toml");
/// Where [`BUNDLED`] lives in the repository (for messages).
const BUNDLED_PATH: &str = "urdf/sagittarius.toml";
/// The bundled arm's controller spec (the seed's gains).
const BUNDLED_SPEC: &str = include_str!("../../../urdf/sagittarius.control.toml");
/// Where [`BUNDLED_SPEC`] lives in the repository.
const BUNDLED_SPEC_PATH: &str = "urdf/sagittarius.control.toml";

/// The command-line options of `armgen simulate`.
#[derive(Clone, Debug)]
pub struct Options {
    /// Robot file; `None` = the bundled arm.
    pub robot: Option<PathBuf>,
    /// Controller spec file (`*.toml`, or an existing file), or a comma-separated list of law
    /// names (the older form, same as `laws`); `None` = the robot's spec.
    pub controller: Option<String>,
    /// Comma-separated law names; `None` = every law the spec designs.
    pub laws: Option<String>,
    /// Simulated time (s).
    pub duration: f64,
    /// Controller sample time (s); `None` = the spec's dt.
    pub dt: Option<f64>,
    /// Output folder.
    pub out: PathBuf,
    /// Plant mass/inertia scale.
    pub mass_scale: f64,
    /// Samples of actuation delay.
    pub delay: usize,
    /// Measurement noise σ.
    pub noise: f64,
    /// Disturbance on.
    pub disturbance: bool,
    /// Generate the controllers with the robot file's efforts as limits and clip the plant there.
    pub torque_limits: bool,
    /// Rate-limit the reference at the robot file's velocity limits.
    pub velocity_limit: bool,
    /// Constant reference.
    pub setpoint: bool,
    /// Run the scenario table ([`super::scenarios`]) instead of one scenario.
    pub scenarios: bool,
    /// Scale the PD and backstepping gains so that their peak torque on the (base) scenario is
    /// HOFA + NDO's ([`super::equal_peak`]).
    pub equal_peak_torque: bool,
}

fn option_error(option: &str, problem: String, fix: &str) -> anyhow::Error {
    Error::Option { option: option.into(), problem, fix: fix.into() }.into()
}

fn parse_laws(spec: Option<&str>, option: &str) -> anyhow::Result<Option<Vec<Law>>> {
    let Some(spec) = spec else { return Ok(None) };
    let mut laws = Vec::new();
    for part in spec.split(',').filter(|p| !p.trim().is_empty()) {
        let law = Law::of(part).ok_or_else(|| {
            option_error(
                option,
                format!("unknown controller \"{}\" (and no such spec file)", part.trim()),
                &format!("use a comma-separated list of {}, or a controller spec file (.toml)", Law::names()),
            )
        })?;
        if !laws.contains(&law) {
            laws.push(law);
        }
    }
    if laws.is_empty() {
        return Err(option_error(option, "no controller named".into(), "e.g. --laws hofa,backstepping"));
    }
    Ok(Some(laws))
}

/// The bundled arm and its committed spec.
pub fn bundled() -> anyhow::Result<(Checked, Spec)> {
    let desc = armgen::front::dh::parse(Path::new(BUNDLED_PATH), BUNDLED)?;
    let robot = Checked::new(desc)?;
    let spec = Spec::parse(BUNDLED_SPEC, Path::new(BUNDLED_SPEC_PATH), &robot.model)?;
    Ok((robot, spec))
}

/// `ROBOT.control.toml` beside `ROBOT.{urdf,toml}`, if it exists.
fn spec_beside(robot: &Path) -> Option<PathBuf> {
    let stem = robot.file_stem()?.to_str()?;
    let p = robot.with_file_name(format!("{stem}.control.toml"));
    p.is_file().then_some(p)
}

/// The robot and spec the options name: `--robot` (default the bundled arm) and `--controller
/// SPEC` (default the robot's `NAME.control.toml` beside it, else armgen's default spec).
fn robot_and_spec(o: &Options, spec_file: Option<&Path>) -> anyhow::Result<(Checked, Spec, String)> {
    match (&o.robot, spec_file) {
        (None, None) => {
            let (r, s) = bundled()?;
            Ok((r, s, BUNDLED_SPEC_PATH.into()))
        }
        (robot, spec) => {
            let robot = match robot {
                Some(p) => armgen::Config::new(p).load()?,
                None => bundled()?.0,
            };
            let spec_path = spec.map(Path::to_path_buf).or_else(|| o.robot.as_deref().and_then(spec_beside));
            match spec_path {
                Some(p) => {
                    let s = Spec::load(&p, &robot.model)?;
                    Ok((robot, s, p.display().to_string()))
                }
                None => Ok((robot, Spec::default_spec(), "armgen's default spec".into())),
            }
        }
    }
}

/// Smallest accepted controller sample time (s).
pub const MIN_DT: f64 = 1e-6;
/// Most samples simulated per controller (each is kept for the CSV and the plots).
pub const MAX_STEPS: usize = 200_000;
/// Largest accepted actuation delay (samples).
pub const MAX_DELAY: usize = 1000;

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
    if !(o.mass_scale.is_finite() && o.mass_scale > 0.0) {
        return Err(option_error(
            "--mass-scale",
            format!("{} is not a positive factor", o.mass_scale),
            "e.g. --mass-scale 0.5 (plant masses and inertias halved)",
        ));
    }
    if o.delay > MAX_DELAY {
        return Err(option_error(
            "--delay",
            format!("{} samples is more than {MAX_DELAY}", o.delay),
            "give the actuation delay in samples, e.g. --delay 1",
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

/// Writes every file of `files` at once ([`armgen::files::write_all`]: nothing is written if one
/// cannot be).
fn write(files: &[(PathBuf, Vec<u8>)]) -> anyhow::Result<()> {
    let set: Vec<(PathBuf, &[u8])> = files.iter().map(|(p, b)| (p.clone(), b.as_slice())).collect();
    armgen::files::write_all(&set)?;
    Ok(())
}

/// Refuses, before any work, an output path with a folder or special file in the way.
fn check_outputs(dir: &Path, names: &[&str]) -> anyhow::Result<()> {
    for n in names {
        armgen::files::check_output(&dir.join(n))?;
    }
    Ok(())
}

/// Runs the command.
pub fn run(o: &Options) -> anyhow::Result<()> {
    validate(o)?;
    // --controller: a spec file, or (the older form) law names.
    let (spec_file, mut laws) = match o.controller.as_deref() {
        Some(c) if c.ends_with(".toml") || Path::new(c).is_file() => (Some(PathBuf::from(c)), None),
        Some(c) => (None, parse_laws(Some(c), "--controller")?),
        None => (None, None),
    };
    if let Some(l) = parse_laws(o.laws.as_deref(), "--laws")? {
        laws = Some(l);
    }
    let (robot, spec, spec_label) = robot_and_spec(o, spec_file.as_deref())?;
    let robot_label = o.robot.as_ref().map_or(BUNDLED_PATH.to_string(), |p| p.display().to_string());
    let n = robot.model.dof();
    let velocity = if o.velocity_limit {
        let mut v = Vec::with_capacity(n);
        for b in &robot.model.bodies {
            match b.limits.velocity {
                Some(x) if x.is_finite() && x > 0.0 => v.push(x),
                _ => {
                    return Err(option_error(
                        "--velocity-limit",
                        format!("joint \"{}\" of {robot_label} has no velocity limit", b.joint),
                        "give every joint a velocity limit in the robot file, or drop --velocity-limit",
                    ))
                }
            }
        }
        Some(v)
    } else {
        None
    };
    if o.torque_limits {
        if let Some(b) = robot.model.bodies.iter().find(|b| !b.limits.effort.is_some_and(|e| e.is_finite() && e > 0.0))
        {
            return Err(option_error(
                "--torque-limits",
                format!("joint \"{}\" of {robot_label} has no effort limit", b.joint),
                "give every joint an effort in the robot file, or drop --torque-limits",
            ));
        }
    }
    let spec_kept = o.equal_peak_torque.then(|| spec.clone());
    let mut setup = Setup::new(robot, spec, o.torque_limits)?;
    eprintln!(
        "generated the controllers of {robot_label} from {spec_label} in {:.2} s (run through the IR interpreter)",
        setup.generation_s
    );
    let laws: Vec<Law> = match laws {
        Some(l) => {
            if let Some(missing) = l.iter().find(|l| setup.law(**l).is_none()) {
                return Err(option_error(
                    "--laws",
                    format!("{spec_label} designs no {} controller", missing.label()),
                    &format!("add its [{}] section to the spec, or leave it out", missing.spec_key()),
                ));
            }
            l
        }
        None => Law::all().filter(|l| setup.law(*l).is_some()).collect(),
    };
    let design_dt = setup.design.dt;
    if o.scenarios {
        check_outputs(&o.out, &["scenarios.md", "scenarios.json"])?;
        let mut base = Scenario::for_robot(&setup.robot, design_dt);
        base.duration = o.duration;
        base.velocity_limit = velocity;
        let peak_notes = match &spec_kept {
            Some(spec) => match_peaks(&mut setup, spec, o.torque_limits, &base, &laws)?,
            None => String::new(),
        };
        let margin_notes = margins_notes(&setup, &base, &laws)?;
        let t0 = std::time::Instant::now();
        let rows = super::scenarios(&setup, &base, &laws)?;
        eprintln!("simulated {} runs in {:.2} s", rows.len() * laws.len(), t0.elapsed().as_secs_f64());
        let md = format!(
            "Scenarios: {robot_label} with {spec_label}, {} s at dt = {} s each.\n\n{peak_notes}{}\n{margin_notes}",
            base.duration,
            base.dt,
            output::scenario_table(&rows)
        );
        print!("{md}");
        let md_path = o.out.join("scenarios.md");
        let json_path = o.out.join("scenarios.json");
        write(&[(md_path.clone(), md.into_bytes()), (json_path.clone(), output::scenario_json(&rows).into_bytes())])?;
        println!("\nwrote {}\nwrote {}", md_path.display(), json_path.display());
        return Ok(());
    }
    let mut scenario = Scenario::for_robot(&setup.robot, design_dt);
    scenario.duration = o.duration;
    if let Some(dt) = o.dt {
        scenario.dt = dt;
    }
    // The controllers' observer discretisation and gain ramps assume their design period:
    // another --dt is a sample-period mismatch experiment, and says so up front.
    let mismatch_note = ((scenario.dt - design_dt).abs() > 1e-12 * design_dt).then(|| {
        let note = format!(
            "Sample-period mismatch: the controllers were designed for dt = {design_dt} s \
             ({spec_label}; their observer step and gain ramps assume it) and run here every {} s. \
             To study another rate, set dt in the spec.\n\n",
            scenario.dt
        );
        eprintln!("note: {}", note.trim_end());
        note
    });
    scenario.mass_scale = o.mass_scale;
    scenario.delay = o.delay;
    scenario.noise = o.noise;
    if !o.disturbance {
        scenario.no_disturbance();
    }
    scenario.setpoint = o.setpoint;
    scenario.velocity_limit = velocity;
    if setup.design.limits.iter().any(|l| l.is_finite()) {
        scenario.torque_limits = Some(setup.design.limits.clone());
    }
    check_outputs(&o.out, &["simulate.csv", "simulate.md", "simulate.json"])?;
    let peak_notes = match &spec_kept {
        Some(spec) => match_peaks(&mut setup, spec, o.torque_limits, &scenario, &laws)?,
        None => String::new(),
    };
    let margin_notes = margins_notes(&setup, &scenario, &laws)?;

    let steps = scenario.steps() + 1;
    let bar = std::io::stderr().is_terminal().then(|| {
        let b = indicatif::ProgressBar::new((steps * laws.len()) as u64);
        b.set_style(
            indicatif::ProgressStyle::with_template("{msg:16} [{bar:40}] {percent:>3}% {eta}")
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        b
    });
    let t0 = std::time::Instant::now();
    let mut traces: Vec<Trace> = Vec::new();
    for &law in &laws {
        if let Some(b) = &bar {
            b.set_message(law.label());
        }
        let trace = super::run(&setup, &scenario, law, &mut |k| {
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
    eprintln!("simulated {} controllers in {:.2} s", laws.len(), t0.elapsed().as_secs_f64());

    let metrics: Vec<Metrics> = traces.iter().map(Metrics::of).collect();
    let limits = if scenario.torque_limits.is_some() {
        "on (the controllers are generated with these limits: their observers see the applied torque)"
    } else {
        "off"
    };
    let mut table = format!(
        "Scenario: {robot_label} with {spec_label}; {} s at dt = {} s (plant RK4 at {} s), {}{}, plant mass ×{}, \
         actuation delay {} samples, noise σ = {}, torque limits {limits}, {}.\n\n",
        scenario.duration,
        scenario.dt,
        scenario.dt / scenario.substeps as f64,
        if scenario.setpoint { "set-point q_ref(0)" } else { "sinusoid references" },
        if scenario.velocity_limit.is_some() { " rate-limited at the robot file's velocities" } else { "" },
        scenario.mass_scale,
        scenario.delay,
        scenario.noise,
        if scenario.disturbance.iter().any(|d| *d != 0.0) { "disturbance on" } else { "no disturbance" },
    );
    if let Some(note) = &mismatch_note {
        table.push_str(note);
    }
    table.push_str(&peak_notes);
    table.push_str(&output::table(&metrics, scenario.duration, scenario.dt));
    if let Some(note) = velocity_note(&setup, &metrics) {
        eprintln!("warning: {note}");
        table.push_str(&format!("\n{note}\n"));
    }
    table.push('\n');
    table.push_str(&margin_notes);
    for t in &traces {
        if t.bad_steps > 0 {
            table.push_str(&format!("\n{}: {} steps fell back to the safe torque.\n", t.law.label(), t.bad_steps));
        }
    }
    print!("{table}");
    let mut files = vec![
        (o.out.join("simulate.csv"), output::csv(&traces).into_bytes()),
        (o.out.join("simulate.md"), table.into_bytes()),
        (o.out.join("simulate.json"), output::json(&metrics).into_bytes()),
    ];
    if output::register_font() {
        // Drawn in a scratch folder, then written with the others.
        let scratch = tempfile::tempdir().map_err(|e| anyhow::anyhow!("cannot create a temporary folder: {e}"))?;
        let drawn = output::plots(&traces, scratch.path())
            .map_err(|e| anyhow::anyhow!("{}: cannot draw the plots: {e}; nothing was written", o.out.display()))?;
        for f in drawn {
            let name = f.file_name().unwrap_or_default();
            let target = o.out.join(name);
            let bytes = std::fs::read(&f)
                .map_err(|e| anyhow::anyhow!("{}: cannot draw the plot: {e}; nothing was written", target.display()))?;
            files.push((target, bytes));
        }
    } else {
        println!(
            "note: no TrueType font found (tried DejaVu Sans, Liberation Sans, Arial): plots skipped; \
             set ARMGEN_FONT=/path/to/font.ttf to draw them"
        );
    }
    write(&files)?;
    println!();
    for (f, _) in &files {
        println!("wrote {}", f.display());
    }
    Ok(())
}

/// Rebuilds `setup` with PD and backstepping gains at HOFA + NDO's peak torque on `scenario`;
/// returns the Markdown lines saying what was chosen (also printed on stderr).
fn match_peaks(
    setup: &mut Setup,
    spec: &Spec,
    torque_limits: bool,
    scenario: &super::Scenario,
    laws: &[Law],
) -> anyhow::Result<String> {
    let Some(to) = super::observer_law(setup, &Law::all().collect::<Vec<_>>()) else {
        return Err(option_error(
            "--equal-peak-torque",
            "the spec designs no HOFA + NDO controller, whose peak torque the baselines are matched to".into(),
            "drop --equal-peak-torque, or use a spec with a [hofa] section",
        ));
    };
    let t0 = std::time::Instant::now();
    let (scaled, chosen) = super::equal_peak(setup, spec, torque_limits, scenario, to, laws)?;
    *setup = setup.redesign(&scaled, torque_limits)?;
    let mut out = String::from("Equal peak torque (`--equal-peak-torque`):\n\n");
    for c in &chosen {
        eprintln!("{}", c.note());
        out.push_str(&format!("- {}\n", c.note()));
    }
    eprintln!("matched the peak torques in {:.2} s", t0.elapsed().as_secs_f64());
    out.push('\n');
    Ok(out)
}

/// Instants along the reference at which the margins are computed.
pub const MARGIN_POINTS: usize = 8;

/// The Markdown lines of every law's margins along `scenario`'s reference.
fn margins_notes(setup: &Setup, scenario: &super::Scenario, laws: &[Law]) -> anyhow::Result<String> {
    let mut out = format!(
        "Margins along the reference ({MARGIN_POINTS} instants over the run, reference frozen at each; \
         `armgen generate` prints the ones at fixed operating points within the joint limits, so the two can differ; \
         each line names its worst point):\n\n"
    );
    for &law in laws {
        if let Some(m) = super::margins_along(setup, scenario, law, MARGIN_POINTS)? {
            out.push_str(&format!("- {}\n", m.note()));
        }
    }
    Ok(out)
}

/// When a HOFA + NDO run moved faster than the velocity range its observer's Lyapunov check was
/// made for (`observer.max_velocity`), a note saying by how much.
fn velocity_note(setup: &Setup, metrics: &[Metrics]) -> Option<String> {
    let law = super::observer_law(setup, &metrics.iter().map(|m| m.law).collect::<Vec<_>>())?;
    let vmax = &setup.design.get(law)?.design.velocity_bound()?.to_vec();
    let m = metrics.iter().find(|m| m.law == law)?;
    let over: Vec<String> = m
        .peak_qd
        .iter()
        .zip(vmax)
        .enumerate()
        .filter(|(_, (p, v))| **p > **v)
        .map(|(i, (p, v))| format!("joint {}: {p:.2} > {v:.2}", i + 1))
        .collect();
    (!over.is_empty()).then(|| {
        format!(
            "Observer velocity range: HOFA+NDO's run reached |q̇| beyond the range its observer's check \
             (2 c m_p − Ṁ(q, q̇) ≻ 0) was made for ({}); the check does not cover this run. Give \
             [observer] max_velocity the speeds the run reaches and regenerate.",
            over.join(", ")
        )
    })
}
