//! `armgen identify`: fit the dynamic parameters of a robot to logged motion and torque.
//!
//! Pipeline: the robot file (the nominal model and the regrouping K of its base parameters,
//! [`robot`]) → the measurement CSV ([`data`]: columns by joint name, missing derivatives by a
//! zero-phase filter) → the base regressor per sample → two-step weighted least squares and a
//! physically consistent standard set ([`fit`]) → files ([`mod@write`] and the report below):
//! `identified.toml`, the robot file with the consistent inertials written back
//! (`<stem>.identified.urdf`, or `<stem>.identified.toml` for a DH table), the drive file
//! `<stem>.identified.drive.toml` beside it (found by default when that robot file is loaded), and
//! `report.md` with `torque.png`. The written robot file is loaded again and its base parameters
//! compared with the consistent set before the command succeeds.

pub mod data;
pub mod fit;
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
    /// The measurement CSV.
    pub data: PathBuf,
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
    let robot = Robot::load_with(&o.robot, o.drive.as_deref(), o.inertia.as_deref())?;
    let joints = robot.joints();
    let n = robot.dof();
    let nb = robot.params.base_count();
    let np = robot.params.count();
    let stem = o.robot.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "robot".into());
    eprintln!("identify: {} ({n} DOF, {nb} base parameters of {np})", o.robot.display());
    // Every output path is checked before the work (a FIFO or folder in the way is refused).
    for name in ["identified.toml", "report.md", "torque.png"] {
        armgen::files::check_output(&o.out.join(name))?;
    }
    let text = data::read(&o.data)?;
    let min_samples = (2 * nb).div_ceil(n).max(3);
    let d = data::parse(&o.data, &text, &joints, min_samples, o.cutoff)?;
    let ns = d.t.len();
    for note in &d.notes {
        eprintln!("identify: {note}");
    }
    eprintln!("identify: {ns} samples from {}; building the base regressor", o.data.display());
    let mut yb = Vec::with_capacity(ns);
    let limits = robot.position_limits();
    for i in 0..ns {
        // q far outside the joint's range: a unit or offset error (the model is not valid there).
        for (j, lim) in limits.iter().enumerate() {
            if let Some((lo, hi)) = *lim {
                let slack = 0.05 * (hi - lo) + 1e-3;
                if !(d.q[i][j] >= lo - slack && d.q[i][j] <= hi + slack) {
                    return Err(armgen::error::Error::robot(
                        &o.data,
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
        let q = DVector::from_column_slice(&d.q[i]);
        let qd = DVector::from_column_slice(&d.qd[i]);
        let qdd = DVector::from_column_slice(&d.qdd[i]);
        let y = robot.base_regressor(&q, &qd, &qdd);
        if y.iter().any(|v| !v.is_finite()) {
            anyhow::bail!(
                "{}:{}: row {}: the regressor overflows at this sample (q, qd, qdd too large for the model)\n  fix: check the units and the logging of that row",
                o.data.display(),
                d.lines[i],
                d.lines[i]
            );
        }
        yb.push(y);
        if ns >= 1000 && (i + 1) % (ns / 4) == 0 {
            eprintln!("identify:   {}/{ns} samples", i + 1);
        }
    }
    let base_names = robot.params.describe();
    let based_on: Vec<String> = robot.params.base.iter().map(|&j| robot.params.names[j].clone()).collect();
    let w = fit::wls(&yb, &d.tau, &based_on).map_err(|e| {
        anyhow::anyhow!(
            "{}: the data do not excite every base parameter (condition number {:.1e}); least excited: {}\n  fix: log a richer motion, e.g. along a trajectory from `armgen excite {}`",
            o.data.display(),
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
    // Torque residuals.
    let predict = |theta: &DVector<f64>| yb.iter().map(|y| y * theta).collect::<Vec<DVector<f64>>>();
    let pred_u = predict(&w.theta);
    let pred_c = predict(&theta_c);
    let pred_0 = predict(&DVector::from_column_slice(&robot.params.base_values));
    let tau_rms = rms(d.tau.iter().flat_map(|t| t.iter().copied()));
    let res = |p: &[DVector<f64>], j: Option<usize>| {
        rms(d
            .tau
            .iter()
            .zip(p)
            .flat_map(|(t, p)| (0..n).filter(move |&k| j.is_none_or(|j| j == k)).map(move |k| t[k] - p[k])))
    };
    let joint_rms: Vec<f64> = (0..n).map(|j| rms(d.tau.iter().map(|t| t[j]))).collect();
    let res_u: Vec<f64> = (0..n).map(|j| res(&pred_u, Some(j))).collect();
    let res_c: Vec<f64> = (0..n).map(|j| res(&pred_c, Some(j))).collect();
    let res_0: Vec<f64> = (0..n).map(|j| res(&pred_0, Some(j))).collect();
    let (all_u, all_c, all_0) = (res(&pred_u, None), res(&pred_c, None), res(&pred_0, None));
    // Every number written must be finite (a NaN is no TOML value, an infinity no estimate).
    let finite = |what: &str, v: &mut dyn Iterator<Item = f64>| -> anyhow::Result<()> {
        for x in v {
            if !x.is_finite() {
                anyhow::bail!(
                    "{}: the fit gives a non-finite {what} (overflow or a degenerate log); nothing was written\n  fix: check the log's units and values (torques, accelerations), or log a richer motion (armgen excite {})",
                    o.data.display(),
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
            .chain(w.sigma.iter().copied()),
    )?;
    // Files: every one in memory first (the written robot file read back from a scratch
    // folder), then all written at once.
    let scratch = tempfile::tempdir().map_err(|e| anyhow::anyhow!("cannot create a temporary folder: {e}"))?;
    let mut outputs: Vec<(PathBuf, Vec<u8>)> = Vec::new();
    let mut files = Vec::new();
    let mut notes: Vec<String> = d.notes.clone();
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
    let drive_text = write::drive(&joints, &pis, &velocity_scales, &o.data.display().to_string());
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
    let _ = writeln!(toml_text, "data = {}", write::toml_string(&o.data.display().to_string()));
    let _ = writeln!(toml_text, "samples = {ns}");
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
    // Plot (drawn in the scratch folder, written with the others).
    #[cfg(feature = "simulate")]
    let plot_line = {
        let png = scratch.path().join("torque.png");
        match plot::torques(&png, &joints, &d.t, &d.tau, &pred_c)
            .and_then(|()| std::fs::read(&png).map_err(|e| format!("{}: {e}", o.out.join("torque.png").display())))
        {
            Ok(bytes) => {
                outputs.push((o.out.join("torque.png"), bytes));
                files.push(o.out.join("torque.png"));
                "![measured vs predicted torque](torque.png)\n".to_string()
            }
            Err(e) => {
                notes.push(format!("no plot: {e}"));
                String::new()
            }
        }
    };
    #[cfg(not(feature = "simulate"))]
    let plot_line = {
        notes.push("no plot: built without the `simulate` feature (plotters)".into());
        String::new()
    };
    // report.md
    let mut rep = String::new();
    let _ = writeln!(rep, "# Identification of {}\n", o.robot.display());
    let _ = writeln!(rep, "Data: {} ({ns} samples). Base parameters: {nb} of {np} standard ones.", o.data.display());
    let _ = writeln!(
        rep,
        "Condition number of the stacked base regressor: {:.4e} (columns scaled: {:.4e}).\n",
        w.cond, w.cond_scaled
    );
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
    rep.push_str(&plot_line);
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
    println!(
        "identify: {nb} base parameters from {ns} samples, cond {:.3e}; torque residual {:.2}% RMS (consistent set {:.2}%, nominal {:.2}%) in {:.1} s; wrote {}",
        w.cond,
        pct(all_u),
        pct(all_c),
        pct(all_0),
        t0.elapsed().as_secs_f64(),
        files.iter().map(|f| f.display().to_string()).collect::<Vec<_>>().join(", ")
    );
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
        files,
    })
}

/// The base parameters of the robot file `path` (with its default or given drive file).
pub fn base_values(path: &Path, drive: Option<&Path>) -> anyhow::Result<Vec<f64>> {
    Ok(Robot::load(path, drive)?.params.base_values)
}
