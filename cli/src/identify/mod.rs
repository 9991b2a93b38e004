//! `armgen identify`: fit the dynamic parameters of a robot to logged motion and torque.
//!
//! Pipeline: the robot file (the nominal model and the regrouping K of its base parameters,
//! [`robot`]) → one or more measurement CSVs ([`data`]: columns by joint name, missing
//! derivatives by a zero-phase filter, each log on its own; every log with the same used
//! columns) → the base regressor per sample, stacked over the logs → two-step weighted least squares and a
//! physically consistent standard set ([`fit`]) → files ([`mod@write`] and the report below):
//! `identified.toml`, the robot file with the consistent inertials written back
//! (`<stem>.identified.urdf`, or `<stem>.identified.toml` for a DH table), the drive file
//! `<stem>.identified.drive.toml` beside it (found by default when that robot file is loaded), and
//! `report.md` with `torque.png`. Held-out logs (`--validate`) are read the same way and not
//! fitted: the report gives the models' residuals on them, `validate.png` the prediction. The written robot file is loaded again and its base parameters
//! compared with the consistent set before the command succeeds.

pub mod data;
pub mod fit;
pub mod payload;
#[cfg(feature = "simulate")]
mod plot;
pub mod robot;
pub mod write;

use nalgebra::{DMatrix, DVector};
use robot::Robot;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The options of `armgen identify`.
#[derive(Clone, Debug, clap::Args)]
pub struct Options {
    /// Nominal robot description: a .urdf file or a DH table (.toml).
    pub robot: PathBuf,
    /// The measurement CSV(s): one or more logs, fitted together (each one read, filtered and
    /// differentiated on its own; all with the same used columns).
    #[arg(required = true, num_args = 1.., value_name = "DATA.csv")]
    pub data: Vec<PathBuf>,
    /// Held-out logs: read exactly as the fit logs, not fitted; the report gives the residuals
    /// of the models on them and validate.png. `--validate a.csv b.csv` or `--validate a.csv
    /// --validate b.csv`.
    #[arg(long, num_args = 1.., value_name = "FILE.csv", action = clap::ArgAction::Append)]
    pub validate: Vec<PathBuf>,
    /// Output folder.
    #[arg(long)]
    pub out: PathBuf,
    /// Cut-off (Hz) of the zero-phase low-pass filter used when velocities or accelerations
    /// are computed from q (q and tau are then filtered).
    #[arg(long, default_value_t = 5.0)]
    pub cutoff: f64,
    /// Newton steps (at most) of the consistent fit (an interior-point method).
    #[arg(long, default_value_t = 500)]
    pub iterations: usize,
    /// Drive file of the nominal robot. Default: `<robot stem>.drive.toml` next to it if it
    /// exists.
    #[arg(long, value_name = "FILE")]
    pub drive: Option<PathBuf>,
    /// What to do with a link inertia that violates the triangle inequality, as `generate
    /// --inertia`: strict, balance or accept (default: negligible violations balanced, others
    /// refused).
    #[arg(long, value_name = "strict|balance|accept")]
    pub inertia: Option<String>,
}

/// The numbers of a finished identification.
#[derive(Clone, Debug)]
pub struct Summary {
    /// Samples used.
    pub samples: usize,
    /// Base parameters.
    pub nbase: usize,
    /// θ̂ of the weighted least squares.
    pub theta: Vec<f64>,
    /// Its standard errors.
    pub std_error: Vec<f64>,
    /// θ of the consistent standard set (K π_c).
    pub theta_consistent: Vec<f64>,
    /// The consistent standard parameters π_c.
    pub pi: Vec<f64>,
    /// Relative RMS torque residual of θ̂ (all joints).
    pub residual: f64,
    /// The same of the consistent set.
    pub residual_consistent: f64,
    /// The same of the nominal model.
    pub residual_nominal: f64,
    /// Condition number of the stacked base regressor.
    pub cond: f64,
    /// Residuals of every fit log on its own (in the order given).
    pub logs: Vec<LogResiduals>,
    /// Residuals of every held-out log (`--validate`).
    pub held_out: Vec<LogResiduals>,
    /// Relative RMS torque residual of θ̂ on all held-out logs together (`None` without any).
    pub held_out_residual: Option<f64>,
    /// The same of the consistent set.
    pub held_out_residual_consistent: Option<f64>,
    /// The same of the nominal model.
    pub held_out_residual_nominal: Option<f64>,
    /// Files written.
    pub files: Vec<PathBuf>,
}

fn rms(v: impl Iterator<Item = f64>) -> f64 {
    let (s, n) = v.fold((0.0, 0usize), |(s, n), x| (s + x * x, n + 1));
    if n == 0 {
        0.0
    } else {
        (s / n as f64).sqrt()
    }
}

/// One log of `armgen identify` (fitted or held out): its samples and their base regressors.
struct Log {
    path: PathBuf,
    d: data::Data,
    yb: Vec<DMatrix<f64>>,
}

/// Residuals of one log (or of several pooled): per joint and for all joints together, the torque
/// RMS and the RMS of τ − Y θ for the nominal model, the least-squares θ̂ and the consistent set
/// (absolute, in the torque units of the robot file).
#[derive(Clone, Debug)]
pub struct LogResiduals {
    /// The log (as given on the command line).
    pub file: PathBuf,
    /// Its samples.
    pub samples: usize,
    /// Per joint torque RMS.
    pub torque_rms: Vec<f64>,
    /// Per joint residual RMS of the nominal model.
    pub nominal: Vec<f64>,
    /// Per joint residual RMS of θ̂.
    pub least_squares: Vec<f64>,
    /// Per joint residual RMS of the consistent set.
    pub consistent: Vec<f64>,
    /// All joints: torque RMS, residual RMS of the nominal model, θ̂ and the consistent set.
    pub all: [f64; 4],
}

impl LogResiduals {
    /// The relative RMS torque residual (all joints) of the nominal model, θ̂ and the consistent set.
    pub fn relative(&self) -> [f64; 3] {
        [self.all[1] / self.all[0], self.all[2] / self.all[0], self.all[3] / self.all[0]]
    }

    fn of(file: PathBuf, tau: &[Vec<f64>], preds: [&[DVector<f64>]; 3]) -> Self {
        let n = tau.first().map_or(0, Vec::len);
        let res = |p: &[DVector<f64>], j: Option<usize>| {
            rms(tau
                .iter()
                .zip(p)
                .flat_map(|(t, p)| (0..n).filter(move |&k| j.is_none_or(|j| j == k)).map(move |k| t[k] - p[k])))
        };
        let per = |p: &[DVector<f64>]| (0..n).map(|j| res(p, Some(j))).collect::<Vec<f64>>();
        LogResiduals {
            file,
            samples: tau.len(),
            torque_rms: (0..n).map(|j| rms(tau.iter().map(|t| t[j]))).collect(),
            nominal: per(preds[0]),
            least_squares: per(preds[1]),
            consistent: per(preds[2]),
            all: [
                rms(tau.iter().flat_map(|t| t.iter().copied())),
                res(preds[0], None),
                res(preds[1], None),
                res(preds[2], None),
            ],
        }
    }

    fn values(&self) -> impl Iterator<Item = f64> + '_ {
        self.torque_rms
            .iter()
            .chain(&self.nominal)
            .chain(&self.least_squares)
            .chain(&self.consistent)
            .chain(&self.all)
            .copied()
    }
}

/// The paths of `logs` joined for messages.
fn names(logs: &[Log]) -> String {
    logs.iter().map(|l| l.path.display().to_string()).collect::<Vec<_>>().join(", ")
}

/// The times of `logs` one after another (each later log shifted to start one of its
/// predecessor's mean steps after the predecessor's end), for the plots.
fn joined_times(logs: &[Log]) -> Vec<f64> {
    let mut out: Vec<f64> = Vec::new();
    for l in logs {
        let t = &l.d.t;
        let shift = match (out.last(), t.first()) {
            (Some(&end), Some(&first)) => {
                let step = (t[t.len() - 1] - first) / (t.len().max(2) - 1) as f64;
                end + step - first
            }
            _ => 0.0,
        };
        out.extend(t.iter().map(|x| x + shift));
    }
    out
}

/// Reads and parses every log of `paths` (fit logs first, then held-out ones): each one on its
/// own (the filter and the differences never cross from one log to the next), the same file
/// twice refused, every log's used columns those of the first.
fn read_logs(o: &Options, joints: &[String], min_samples: usize) -> anyhow::Result<(Vec<Log>, Vec<Log>)> {
    let mut seen: Vec<(PathBuf, &Path, bool)> = Vec::new();
    let mut fit = Vec::new();
    let mut held = Vec::new();
    let single = o.data.len() == 1;
    for (path, held_out) in o.data.iter().map(|p| (p, false)).chain(o.validate.iter().map(|p| (p, true))) {
        let text = data::read(path)?;
        let canonical = std::fs::canonicalize(path).map_err(|e| {
            armgen::error::Error::robot(
                path,
                "path",
                format!("cannot resolve the path: {e}"),
                "give an existing log file",
            )
        })?;
        if let Some((_, first, first_held)) = seen.iter().find(|(c, _, _)| *c == canonical) {
            let (problem, fix) = match (*first_held, held_out) {
                (false, false) => (
                    format!("the same file as the fit log {} (given twice)", first.display()),
                    "give every log once".to_string(),
                ),
                (true, true) => (
                    format!("the same file as the held-out log {} (given twice)", first.display()),
                    "give every held-out log once".to_string(),
                ),
                _ => (
                    format!(
                        "the same file is a fit log and a held-out log (--validate) ({} and {})",
                        first.display(),
                        path.display()
                    ),
                    "validate on a log that is not fitted: drop it from the fit logs or from --validate".to_string(),
                ),
            };
            return Err(armgen::error::Error::robot(path, "log", problem, fix).into());
        }
        seen.push((canonical, path.as_path(), held_out));
        // One fit log: the minimum-samples rule on it, as always; several: on their total (below).
        let min = if !held_out && single { min_samples } else { data::MIN_ROWS };
        let d = data::parse(path, &text, joints, min, o.cutoff)?;
        let log = Log { path: path.clone(), d, yb: Vec::new() };
        if held_out {
            held.push(log);
        } else {
            fit.push(log);
        }
    }
    // The same used columns everywhere: a log without qd_/qdd_ is filtered, one with them is not,
    // and their torques would not be comparable.
    if let Some(first) = fit.first() {
        for other in fit.iter().skip(1).chain(&held) {
            if other.d.used != first.d.used {
                let only = |a: &Log, b: &Log| {
                    a.d.used.iter().filter(|c| !b.d.used.contains(c)).cloned().collect::<Vec<String>>()
                };
                let (extra, lacking) = (only(other, first), only(first, other));
                let mut what = Vec::new();
                if !extra.is_empty() {
                    what.push(format!("has column(s) {} that {} has not", extra.join(", "), first.path.display()));
                }
                if !lacking.is_empty() {
                    what.push(format!("lacks column(s) {} that {} has", lacking.join(", "), first.path.display()));
                }
                return Err(armgen::error::Error::robot(
                    &other.path,
                    "columns",
                    format!(
                        "{}; logs identified or validated together must use the same columns (a log without every qd_/qdd_ is filtered, one with them is not, so their torques would not be comparable)",
                        what.join(" and ")
                    ),
                    "give qd_ and qdd_ for every joint in every log, or in none (drop those columns)",
                )
                .into());
            }
        }
    }
    let total: usize = fit.iter().map(|l| l.d.t.len()).sum();
    if !single && total < min_samples {
        return Err(armgen::error::Error::robot(
            &fit[0].path,
            "samples",
            format!(
                "{total} samples in the {} logs {}, too few for the fit (at least {min_samples} are needed for its parameters)",
                fit.len(),
                names(&fit)
            ),
            "log a longer excitation (armgen excite) or sample faster",
        )
        .into());
    }
    Ok((fit, held))
}

/// Refuses sample `i` of `d` (read from `path`) when a joint's q is far outside its range: a unit
/// or offset error (the model is not valid there).
fn check_range(
    robot: &Robot,
    o: &Options,
    joints: &[String],
    path: &Path,
    d: &data::Data,
    i: usize,
) -> anyhow::Result<()> {
    for (j, lim) in robot.position_limits().iter().enumerate() {
        if let Some((lo, hi)) = *lim {
            let slack = 0.05 * (hi - lo) + 1e-3;
            if !(d.q[i][j] >= lo - slack && d.q[i][j] <= hi + slack) {
                return Err(armgen::error::Error::robot(
                    path,
                    format!("row {}, column \"q_{}\"", d.lines[i], joints[j]),
                    format!(
                        "q = {} is outside the joint's range [{lo}, {hi}] of {} by more than 5% of the range",
                        crate::excite::num(d.q[i][j]),
                        o.robot.display()
                    ),
                    "check the units (rad, m), the zero offset and the joint order of the log",
                )
                .at(Some(armgen::error::Location { line: d.lines[i] as u32, column: 1 }))
                .into());
            }
        }
    }
    Ok(())
}

/// The base regressor of every sample of `log`, with the joint-range and overflow checks.
fn regressors(robot: &Robot, o: &Options, joints: &[String], log: &mut Log) -> anyhow::Result<()> {
    let d = &log.d;
    let ns = d.t.len();
    let mut yb = Vec::with_capacity(ns);
    for i in 0..ns {
        check_range(robot, o, joints, &log.path, d, i)?;
        let q = DVector::from_column_slice(&d.q[i]);
        let qd = DVector::from_column_slice(&d.qd[i]);
        let qdd = DVector::from_column_slice(&d.qdd[i]);
        let y = robot.base_regressor(&q, &qd, &qdd);
        if y.iter().any(|v| !v.is_finite()) {
            anyhow::bail!(
                "{}:{}: row {}: the regressor overflows at this sample (q, qd, qdd too large for the model)\n  fix: check the units and the logging of that row",
                log.path.display(),
                d.lines[i],
                d.lines[i]
            );
        }
        yb.push(y);
        if ns >= 1000 && (i + 1) % (ns / 4) == 0 {
            eprintln!("identify:   {}/{ns} samples", i + 1);
        }
    }
    log.yb = yb;
    Ok(())
}

/// Runs `armgen identify`.
pub fn run(o: &Options) -> anyhow::Result<Summary> {
    let t0 = std::time::Instant::now();
    if !(1..=100_000).contains(&o.iterations) {
        return Err(armgen::error::Error::Option {
            option: "--iterations".into(),
            problem: format!("{} is not in 1..=100000", o.iterations),
            fix: "e.g. --iterations 500".into(),
        }
        .into());
    }
    if o.data.is_empty() {
        return Err(armgen::error::Error::Option {
            option: "DATA".into(),
            problem: "no measurement log given".into(),
            fix: "give one or more CSV logs after the robot file".into(),
        }
        .into());
    }
    let robot = Robot::load_with(&o.robot, o.drive.as_deref(), o.inertia.as_deref())?;
    let joints = robot.joints();
    let n = robot.dof();
    let nb = robot.params.base_count();
    let np = robot.params.count();
    let stem = o.robot.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "robot".into());
    eprintln!("identify: {} ({n} DOF, {nb} base parameters of {np})", o.robot.display());
    // Every output path is checked before the work (a FIFO or folder in the way is refused).
    let mut checked = vec!["identified.toml", "report.md", "torque.png"];
    if !o.validate.is_empty() {
        checked.push("validate.png");
    }
    for name in checked {
        armgen::files::check_output(&o.out.join(name))?;
    }
    let min_samples = (2 * nb).div_ceil(n).max(3);
    let (mut logs, mut held) = read_logs(o, &joints, min_samples)?;
    let several = logs.len() > 1 || !held.is_empty();
    let mut data_notes: Vec<String> = Vec::new();
    for l in logs.iter().chain(&held) {
        for note in &l.d.notes {
            let note = if several && note.starts_with("ignored columns") {
                format!("{}: {note}", l.path.display())
            } else {
                note.clone()
            };
            if !data_notes.contains(&note) {
                data_notes.push(note);
            }
        }
    }
    for note in &data_notes {
        eprintln!("identify: {note}");
    }
    let ns: usize = logs.iter().map(|l| l.d.t.len()).sum();
    let data_names = names(&logs);
    eprintln!("identify: {ns} samples from {data_names}; building the base regressor");
    for l in logs.iter_mut().chain(held.iter_mut()) {
        regressors(&robot, o, &joints, l)?;
    }
    let yb: Vec<DMatrix<f64>> = logs.iter().flat_map(|l| l.yb.iter().cloned()).collect();
    let tau: Vec<Vec<f64>> = logs.iter().flat_map(|l| l.d.tau.iter().cloned()).collect();
    let base_names = robot.params.describe();
    let based_on: Vec<String> = robot.params.base.iter().map(|&j| robot.params.names[j].clone()).collect();
    let w = fit::wls(&yb, &tau, &based_on).map_err(|e| {
        anyhow::anyhow!(
            "{data_names}: the data do not excite every base parameter (condition number {:.1e}); least excited: {}\n  fix: log a richer motion, e.g. along a trajectory from `armgen excite {}`",
            e.cond,
            e.names.join(", "),
            o.robot.display()
        )
    })?;
    eprintln!("identify: weighted least squares done (condition number {:.3e}); consistent fit", w.cond);
    // Consistent standard parameters.
    let k = DMatrix::from_row_slice(nb, np, &robot.params.map);
    let pi0 = robot.reference.standard_parameters();
    let problem = fit::Consistent::new(&k, &w.theta, &w.information, &pi0, n);
    let (pi, iters) = problem.solve(o.iterations, |it, cost| {
        eprintln!("identify:   consistent fit: {it} Newton steps, cost {cost:.6e}");
    });
    let theta_c = &k * &pi;
    let misfit = problem.misfit(&pi);
    // Torque residuals: of every fit log, of them all, of every held-out log and of them all.
    let theta_0 = DVector::from_column_slice(&robot.params.base_values);
    let predict = |yb: &[DMatrix<f64>], theta: &DVector<f64>| yb.iter().map(|y| y * theta).collect::<Vec<_>>();
    let predictions = |yb: &[DMatrix<f64>]| [predict(yb, &theta_0), predict(yb, &w.theta), predict(yb, &theta_c)];
    let residuals_of = |logs: &[Log]| -> Vec<LogResiduals> {
        logs.iter()
            .map(|l| {
                let [p0, pu, pc] = predictions(&l.yb);
                LogResiduals::of(l.path.clone(), &l.d.tau, [&p0, &pu, &pc])
            })
            .collect()
    };
    let [pred_0, pred_u, pred_c] = predictions(&yb);
    let pooled = LogResiduals::of(o.data[0].clone(), &tau, [&pred_0, &pred_u, &pred_c]);
    let (joint_rms, res_0, res_u, res_c) =
        (&pooled.torque_rms, &pooled.nominal, &pooled.least_squares, &pooled.consistent);
    let [tau_rms, all_0, all_u, all_c] = pooled.all;
    let log_res = residuals_of(&logs);
    let held_res = residuals_of(&held);
    let held_yb: Vec<DMatrix<f64>> = held.iter().flat_map(|l| l.yb.iter().cloned()).collect();
    let held_tau: Vec<Vec<f64>> = held.iter().flat_map(|l| l.d.tau.iter().cloned()).collect();
    let [held_0, held_u, held_c] = predictions(&held_yb);
    let held_pooled =
        (!held.is_empty()).then(|| LogResiduals::of(o.validate[0].clone(), &held_tau, [&held_0, &held_u, &held_c]));
    // Every number written must be finite (a NaN is no TOML value, an infinity no estimate).
    let finite = |what: &str, v: &mut dyn Iterator<Item = f64>| -> anyhow::Result<()> {
        for x in v {
            if !x.is_finite() {
                anyhow::bail!(
                    "{data_names}: the fit gives a non-finite {what} (overflow or a degenerate log); nothing was written\n  fix: check the log's units and values (torques, accelerations), or log a richer motion (armgen excite {})",
                    o.robot.display()
                )
            }
        }
        Ok(())
    };
    finite("base parameter", &mut w.theta.iter().copied())?;
    finite("standard error", &mut w.std_error.iter().copied())?;
    finite("consistent parameter", &mut pi.iter().copied().chain(theta_c.iter().copied()))?;
    finite(
        "fit statistic",
        &mut [w.cond, w.cond_scaled, tau_rms, all_u, all_c, all_0, misfit, problem.fit_weight]
            .into_iter()
            .chain(w.sigma.iter().copied())
            .chain(log_res.iter().flat_map(LogResiduals::values)),
    )?;
    // A held-out log's torques are not part of the fit: an overflow there is that log's.
    for r in &held_res {
        if r.values().any(|x| !x.is_finite()) {
            anyhow::bail!(
                "{}: the residuals of this held-out log are not finite (overflow); nothing was written\n  fix: check the log's units and values (torques, accelerations)",
                r.file.display()
            );
        }
    }
    // Files: every one in memory first (the written robot file read back from a scratch
    // folder), then all written at once.
    let scratch = tempfile::tempdir().map_err(|e| anyhow::anyhow!("cannot create a temporary folder: {e}"))?;
    let mut outputs: Vec<(PathBuf, Vec<u8>)> = Vec::new();
    let mut files = Vec::new();
    let mut notes: Vec<String> = data_notes.clone();
    let robot_text = String::from_utf8(armgen::files::read_regular(
        &o.robot,
        "robot file",
        armgen::front::MAX_INPUT_BYTES,
        "give the robot description itself",
    )?)?;
    let ext = o.robot.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
    let pis: Vec<f64> = pi.iter().copied().collect();
    let written_robot = match ext.as_str() {
        "urdf" => {
            let (t, mut ns) = write::urdf(&o.robot, &robot_text, &robot.checked.desc, &joints, &pis)?;
            notes.append(&mut ns);
            Some((o.out.join(format!("{stem}.identified.urdf")), t))
        }
        "toml" => {
            Some((o.out.join(format!("{stem}.identified.toml")), write::dh(&o.robot, &robot_text, &joints, &pis)?))
        }
        _ => {
            notes.push(format!(
                "{}: writing identified inertials back is done for URDF and DH files only; identified.toml and the drive file hold the parameters",
                o.robot.display()
            ));
            None
        }
    };
    let velocity_scales: Vec<f64> = robot.reference.drives().iter().map(|d| d.velocity_scale).collect();
    let drive_name = format!("{stem}.identified.drive.toml");
    let drive_path = o.out.join(&drive_name);
    let drive_text = write::drive(&joints, &pis, &velocity_scales, &data_names);
    let scratch_drive = scratch.path().join(&drive_name);
    std::fs::write(&scratch_drive, &drive_text).map_err(|e| anyhow::anyhow!("{}: {e}", scratch_drive.display()))?;
    outputs.push((drive_path.clone(), drive_text.into_bytes()));
    files.push(drive_path.clone());
    if let Some((path, t)) = &written_robot {
        let scratch_robot = scratch.path().join(path.file_name().unwrap_or_default());
        std::fs::write(&scratch_robot, t).map_err(|e| anyhow::anyhow!("{}: {e}", scratch_robot.display()))?;
        outputs.push((path.clone(), t.clone().into_bytes()));
        files.push(path.clone());
        // Read it back: its base parameters must be the consistent set's.
        let back = Robot::load_with(&scratch_robot, Some(&scratch_drive), o.inertia.as_deref()).map_err(|e| {
            anyhow::anyhow!("{}: the written robot file does not load (a bug in armgen): {e:#}", path.display())
        })?;
        let theta_back = &k * back.reference.standard_parameters();
        let worst = armgen_runtime::compare::max_abs_of(
            (0..nb).map(|b| (theta_back[b] - theta_c[b]).abs() / theta_c[b].abs().max(w.std_error[b]).max(1e-12)),
        );
        if worst.partial_cmp(&1e-6) != Some(std::cmp::Ordering::Less) {
            anyhow::bail!(
                "{}: read back, its base parameters differ from the identified ones by {worst:.2e} (relative); a bug in armgen",
                path.display()
            );
        }
    }
    // identified.toml
    let mut toml_text = String::new();
    let _ = writeln!(toml_text, "# armgen identify: base parameters, drive train and fit statistics.");
    let _ = writeln!(
        toml_text,
        "# Conventions: the base parameters of `armgen generate` (<name>_base_params, same order)."
    );
    let _ = writeln!(toml_text, "robot = {}", write::toml_string(&o.robot.display().to_string()));
    let list = |v: &[String]| format!("[{}]", v.join(", "));
    if logs.len() == 1 {
        let _ = writeln!(toml_text, "data = {}", write::toml_string(&o.data[0].display().to_string()));
    } else {
        let quoted: Vec<String> = logs.iter().map(|l| write::toml_string(&l.path.display().to_string())).collect();
        let _ = writeln!(toml_text, "data = {}", list(&quoted));
        let counts: Vec<String> = logs.iter().map(|l| l.d.t.len().to_string()).collect();
        let _ = writeln!(toml_text, "data_samples = {} # per log, in the order of data", list(&counts));
    }
    let _ = writeln!(toml_text, "samples = {ns}");
    if !held.is_empty() {
        let quoted: Vec<String> = held.iter().map(|l| write::toml_string(&l.path.display().to_string())).collect();
        let _ = writeln!(toml_text, "held_out = {} # --validate logs, not fitted", list(&quoted));
    }
    let _ = writeln!(toml_text, "\n[fit]");
    let _ = writeln!(toml_text, "condition_number = {:?}", w.cond);
    let _ = writeln!(toml_text, "condition_number_column_scaled = {:?}", w.cond_scaled);
    let _ = writeln!(toml_text, "torque_rms = {:?}", tau_rms);
    let _ = writeln!(toml_text, "residual_rms_least_squares = {:?}", all_u);
    let _ = writeln!(toml_text, "residual_rms_consistent = {:?}", all_c);
    let _ = writeln!(toml_text, "residual_rms_nominal = {:?}", all_0);
    let _ = writeln!(toml_text, "consistent_misfit_chi2 = {:?} # (K pi - theta)' C^-1 (K pi - theta)", misfit);
    let _ = writeln!(toml_text, "consistent_newton_steps = {iters}");
    let _ = writeln!(toml_text, "consistent_fit_weight = {:?}", problem.fit_weight);
    let _ = writeln!(toml_text, "joint_sigma = {:?}", w.sigma);
    let log_table = |text: &mut String, table: &str, r: &LogResiduals| {
        let _ = writeln!(text, "\n[[{table}]]");
        let _ = writeln!(text, "file = {}", write::toml_string(&r.file.display().to_string()));
        let _ = writeln!(text, "samples = {}", r.samples);
        let _ = writeln!(text, "torque_rms = {:?}", r.all[0]);
        let _ = writeln!(text, "residual_rms_nominal = {:?}", r.all[1]);
        let _ = writeln!(text, "residual_rms_least_squares = {:?}", r.all[2]);
        let _ = writeln!(text, "residual_rms_consistent = {:?}", r.all[3]);
    };
    if logs.len() > 1 {
        for r in &log_res {
            log_table(&mut toml_text, "log", r);
        }
    }
    for r in &held_res {
        log_table(&mut toml_text, "held_out_log", r);
    }
    for (b, line) in base_names.iter().enumerate() {
        let _ = writeln!(toml_text, "\n[[base]]");
        let _ = writeln!(toml_text, "index = {b}");
        let _ = writeln!(toml_text, "based_on = {}", write::toml_string(&based_on[b]));
        let _ = writeln!(toml_text, "combination = {}", write::toml_string(line));
        let _ = writeln!(toml_text, "nominal = {:?}", robot.params.base_values[b]);
        let _ = writeln!(toml_text, "value = {:?}", w.theta[b]);
        let _ = writeln!(toml_text, "std_error = {:?}", w.std_error[b]);
        let rel = 100.0 * w.std_error[b] / w.theta[b].abs();
        if rel.is_finite() {
            let _ = writeln!(toml_text, "relative_std_percent = {rel:?}");
        } else {
            let _ = writeln!(toml_text, "# relative_std_percent: undefined (the value is 0)");
        }
        let _ = writeln!(toml_text, "consistent = {:?}", theta_c[b]);
    }
    for (j, name) in joints.iter().enumerate() {
        let at = 10 * n + 4 * j;
        let _ = writeln!(toml_text, "\n[drive.{}]", write::toml_key(name));
        for (q, key) in ["armature", "viscous", "coulomb", "offset"].iter().enumerate() {
            let _ = writeln!(toml_text, "{key} = {:?}", pi[at + q]);
        }
    }
    let _ = writeln!(toml_text, "\n# The consistent standard parameters (order of <name>_params).");
    for (i, name) in robot.params.names.iter().enumerate() {
        let _ = writeln!(
            toml_text,
            "[[standard]]\nname = {}\nnominal = {:?}\nconsistent = {:?}",
            write::toml_string(name),
            pi0[i],
            pi[i]
        );
    }
    let toml_path = o.out.join("identified.toml");
    outputs.push((toml_path.clone(), toml_text.into_bytes()));
    files.push(toml_path);
    // Plots (drawn in the scratch folder, written with the others): the fit logs and the held-out
    // ones, each set one log after another in time.
    let mut plot_lines: Vec<String> = Vec::new();
    let mut plot = |name: &str, what: &str, set: &[Log], tau: &[Vec<f64>], pred: &[DVector<f64>]| {
        if set.is_empty() {
            plot_lines.push(String::new());
            return;
        }
        #[cfg(feature = "simulate")]
        {
            let png = scratch.path().join(name);
            let t = joined_times(set);
            match plot::torques(&png, &joints, &t, tau, pred)
                .and_then(|()| std::fs::read(&png).map_err(|e| format!("{}: {e}", o.out.join(name).display())))
            {
                Ok(bytes) => {
                    outputs.push((o.out.join(name), bytes));
                    files.push(o.out.join(name));
                    let joined = if set.len() > 1 { ", the logs one after another" } else { "" };
                    plot_lines.push(format!("![measured vs predicted torque{what}{joined}]({name})\n"));
                }
                Err(e) => {
                    let which = if name == "torque.png" { String::new() } else { format!(" ({name})") };
                    notes.push(format!("no plot{which}: {e}"));
                    plot_lines.push(String::new());
                }
            }
        }
        #[cfg(not(feature = "simulate"))]
        {
            let _ = (what, tau, pred, joined_times);
            let which = if name == "torque.png" { String::new() } else { format!(" ({name})") };
            notes.push(format!("no plot{which}: built without the `simulate` feature (plotters)"));
            plot_lines.push(String::new());
        }
    };
    plot("torque.png", "", &logs, &tau, &pred_c);
    plot("validate.png", " on the held-out logs", &held, &held_tau, &held_c);
    // report.md
    let mut rep = String::new();
    let _ = writeln!(rep, "# Identification of {}\n", o.robot.display());
    if logs.len() == 1 {
        let _ =
            writeln!(rep, "Data: {} ({ns} samples). Base parameters: {nb} of {np} standard ones.", o.data[0].display());
    } else {
        let _ = writeln!(
            rep,
            "Data: {} logs fitted together ({ns} samples; each filtered and differentiated on its own). Base parameters: {nb} of {np} standard ones.",
            logs.len()
        );
    }
    let _ = writeln!(
        rep,
        "Condition number of the stacked base regressor: {:.4e} (columns scaled: {:.4e}).\n",
        w.cond, w.cond_scaled
    );
    if logs.len() > 1 {
        let _ =
            writeln!(rep, "| log | samples | torque RMS | residual RMS, least squares | consistent | nominal model |");
        let _ = writeln!(rep, "|---|---:|---:|---:|---:|---:|");
        for r in &log_res {
            let [rel0, relu, relc] = r.relative();
            let _ = writeln!(
                rep,
                "| `{}` | {} | {:.4e} | {:.4e} ({:.2}%) | {:.4e} ({:.2}%) | {:.4e} ({:.2}%) |",
                r.file.display().to_string().replace('|', "\\|"),
                r.samples,
                r.all[0],
                r.all[2],
                100.0 * relu,
                r.all[3],
                100.0 * relc,
                r.all[1],
                100.0 * rel0
            );
        }
        let _ = writeln!(rep);
    }
    let _ = writeln!(rep, "| joint | torque RMS | residual RMS, least squares | consistent | nominal model |");
    let _ = writeln!(rep, "|---|---:|---:|---:|---:|");
    for j in 0..n {
        let _ = writeln!(
            rep,
            "| {} | {:.4e} | {:.4e} ({:.2}%) | {:.4e} ({:.2}%) | {:.4e} ({:.2}%) |",
            joints[j],
            joint_rms[j],
            res_u[j],
            100.0 * res_u[j] / joint_rms[j],
            res_c[j],
            100.0 * res_c[j] / joint_rms[j],
            res_0[j],
            100.0 * res_0[j] / joint_rms[j]
        );
    }
    let pct = |x: f64| 100.0 * x / tau_rms;
    let _ = writeln!(
        rep,
        "| all | {tau_rms:.4e} | {all_u:.4e} ({:.2}%) | {all_c:.4e} ({:.2}%) | {all_0:.4e} ({:.2}%) |\n",
        pct(all_u),
        pct(all_c),
        pct(all_0)
    );
    let _ = writeln!(
        rep,
        "Cost of physical consistency: the consistent set's residual RMS is {:+.3}% of the least-squares one's; its misfit (K π − θ̂)ᵀ C⁻¹ (K π − θ̂) is {misfit:.3} (in squared standard errors, over {nb} base parameters).\n",
        100.0 * (all_c / all_u - 1.0)
    );
    rep.push_str(&plot_lines[0]);
    if !held.is_empty() {
        let _ = writeln!(rep, "\n## Held-out logs\n");
        let _ = writeln!(
            rep,
            "Not used in the fit; read, filtered and differentiated exactly as the fit logs. Residual RMS of τ − Y θ (and in % of the joint's torque RMS).\n"
        );
        for r in &held_res {
            let _ = writeln!(rep, "`{}` ({} samples):\n", r.file.display(), r.samples);
            let _ = writeln!(rep, "| joint | torque RMS | nominal model | least squares | consistent |");
            let _ = writeln!(rep, "|---|---:|---:|---:|---:|");
            let cell = |x: f64, of: f64| format!("{x:.4e} ({:.2}%)", 100.0 * x / of);
            for (j, joint) in joints.iter().enumerate() {
                let _ = writeln!(
                    rep,
                    "| {} | {:.4e} | {} | {} | {} |",
                    joint,
                    r.torque_rms[j],
                    cell(r.nominal[j], r.torque_rms[j]),
                    cell(r.least_squares[j], r.torque_rms[j]),
                    cell(r.consistent[j], r.torque_rms[j])
                );
            }
            let _ = writeln!(
                rep,
                "| all joints | {:.4e} | {} | {} | {} |\n",
                r.all[0],
                cell(r.all[1], r.all[0]),
                cell(r.all[2], r.all[0]),
                cell(r.all[3], r.all[0])
            );
        }
        if let (Some(p), true) = (&held_pooled, held.len() > 1) {
            let [r0, ru, rc] = p.relative();
            let _ = writeln!(
                rep,
                "All held-out logs together ({} samples): nominal {:.2}%, least squares {:.2}%, consistent {:.2}%.\n",
                p.samples,
                100.0 * r0,
                100.0 * ru,
                100.0 * rc
            );
        }
        rep.push_str(&plot_lines[1]);
    }
    let _ = writeln!(rep, "\n| # | base parameter | nominal | identified | std. error | rel. std. dev. | consistent |");
    let _ = writeln!(rep, "|---:|---|---:|---:|---:|---:|---:|");
    for b in 0..nb {
        let _ = writeln!(
            rep,
            "| {b} | `{}` | {:.5e} | {:.5e} | {:.2e} | {:.2}% | {:.5e} |",
            base_names[b].replace('|', "\\|"),
            robot.params.base_values[b],
            w.theta[b],
            w.std_error[b],
            100.0 * w.std_error[b] / w.theta[b].abs(),
            theta_c[b]
        );
    }
    if !notes.is_empty() {
        let _ = writeln!(rep, "\nNotes:");
        for note in &notes {
            let _ = writeln!(rep, "- {note}");
        }
    }
    let rep_path = o.out.join("report.md");
    outputs.push((rep_path.clone(), rep.into_bytes()));
    files.push(rep_path);
    let set: Vec<(PathBuf, &[u8])> = outputs.iter().map(|(p, b)| (p.clone(), b.as_slice())).collect();
    armgen::files::write_all(&set)?;
    for note in &notes {
        eprintln!("identify: {note}");
    }
    let held_line = held_pooled.as_ref().map_or(String::new(), |p| {
        let [r0, _, rc] = p.relative();
        format!(
            "; held-out residual {:.2}% (consistent set; nominal {:.2}%) on {} samples",
            100.0 * rc,
            100.0 * r0,
            p.samples
        )
    });
    println!(
        "identify: {nb} base parameters from {ns} samples, cond {:.3e}; torque residual {:.2}% RMS (consistent set {:.2}%, nominal {:.2}%){held_line} in {:.1} s; wrote {}",
        w.cond,
        pct(all_u),
        pct(all_c),
        pct(all_0),
        t0.elapsed().as_secs_f64(),
        files.iter().map(|f| f.display().to_string()).collect::<Vec<_>>().join(", ")
    );
    let held_rel = held_pooled.as_ref().map(LogResiduals::relative);
    Ok(Summary {
        samples: ns,
        nbase: nb,
        theta: w.theta.iter().copied().collect(),
        std_error: w.std_error.iter().copied().collect(),
        theta_consistent: theta_c.iter().copied().collect(),
        pi: pis,
        residual: all_u / tau_rms,
        residual_consistent: all_c / tau_rms,
        residual_nominal: all_0 / tau_rms,
        cond: w.cond,
        logs: log_res,
        held_out: held_res,
        held_out_residual: held_rel.map(|r| r[1]),
        held_out_residual_consistent: held_rel.map(|r| r[2]),
        held_out_residual_nominal: held_rel.map(|r| r[0]),
        files,
    })
}

/// The base parameters of the robot file `path` (with its default or given drive file).
pub fn base_values(path: &Path, drive: Option<&Path>) -> anyhow::Result<Vec<f64>> {
    Ok(Robot::load(path, drive)?.params.base_values)
}
