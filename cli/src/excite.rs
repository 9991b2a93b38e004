//! `armgen excite`: an excitation trajectory for parameter identification.
//!
//! Per joint j a finite Fourier series (Swevers et al., 1997) with fundamental ω = 2π f:
//! `q_j(t) = q0_j + Σ_l [a_jl / (l ω) sin(l ω t) − b_jl / (l ω) cos(l ω t)]`, l = 1…H, so
//! `q̇_j = Σ_l a_jl cos(l ω t) + b_jl sin(l ω t)`. The coefficients are projected so that
//! `Σ_l a_jl = 0` and `Σ_l l b_jl = 0`: the trajectory starts (and, when the duration is a whole
//! number of periods 1/f, ends) at rest, with zero velocity and acceleration.
//!
//! Limits are met by **projection**, not penalty: after the end conditions, each joint's
//! oscillating part is scaled down (never up) until its speed stays within 95% of the robot file's
//! velocity limit (`--max-velocity` where the file gives none), its acceleration within
//! `--max-acceleration`, and its excursion within 95% of the joint's position range; then q0 is
//! placed inside what is left of the range. Every candidate the optimiser tries is therefore
//! feasible (checked on a grid of the duration at 1 ms or finer, plus the sample times), and the
//! cost is the optimisation target only.
//!
//! Cost: log of the condition number of the base regressor Y_b stacked on a subsample of the
//! trajectory (the columns of the reference regressor that the base parameters are based on,
//! see [`crate::identify::robot::Robot::base_regressor`]), from the eigenvalues of Y_bᵀ Y_b.
//! With `--payload LINK`, the same of the ten columns of a payload fixed to LINK instead
//! ([`crate::identify::payload::Attachment::columns`]; unscaled, as for Y_b), for
//! `armgen identify --payload`.
//! Optimiser: random starts (seeded), then a compass (pattern) search with step halving, for a
//! fixed number of cost evaluations: deterministic for a seed, independent of the machine's
//! speed.

use crate::identify::payload::{self, Attachment};
use crate::identify::robot::Robot;
use armgen::error::Error;
use nalgebra::{DMatrix, DVector};
use rand::{Rng, SeedableRng};
use std::fmt::Write as _;
use std::path::PathBuf;

/// The options of `armgen excite`.
#[derive(Clone, Debug, clap::Args)]
pub struct Options {
    /// Robot description: a .urdf file or a DH table (.toml).
    pub robot: PathBuf,
    /// Output CSV.
    #[arg(long)]
    pub out: PathBuf,
    /// Duration (s).
    #[arg(long, default_value_t = 10.0)]
    pub duration: f64,
    /// Harmonics per joint.
    #[arg(long, default_value_t = 5)]
    pub harmonics: usize,
    /// Fundamental frequency (Hz); the trajectory starts at rest, and ends at rest when the
    /// duration is a whole number of periods.
    #[arg(long, default_value_t = 0.1)]
    pub base_frequency: f64,
    /// Sample time of the CSV (s).
    #[arg(long, default_value_t = 0.001)]
    pub dt: f64,
    /// Acceleration bound of every joint (rad/s² or m/s²).
    #[arg(long, default_value_t = 10.0)]
    pub max_acceleration: f64,
    /// Velocity bound of joints whose robot file gives none (rad/s or m/s).
    #[arg(long, default_value_t = 2.0)]
    pub max_velocity: f64,
    /// Seed of the random starts (same seed, same trajectory).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Cost evaluations of the optimiser.
    #[arg(long, default_value_t = 5000)]
    pub evaluations: usize,
    /// Samples of the trajectory the regressor is stacked on for the condition number.
    #[arg(long, default_value_t = 60)]
    pub points: usize,
    /// Fail (writing nothing) when the optimised trajectory's condition number is above this.
    #[arg(long, default_value_t = MAX_CONDITION)]
    pub max_condition: f64,
    /// Drive file (TOML: joint armature and friction). Default: `<robot stem>.drive.toml`
    /// next to the robot file if it exists.
    #[arg(long, value_name = "FILE")]
    pub drive: Option<PathBuf>,
    /// What to do with a link inertia that violates the triangle inequality, as `generate
    /// --inertia`: strict, balance or accept (default: negligible violations balanced, others
    /// refused).
    #[arg(long, value_name = "strict|balance|accept")]
    pub inertia: Option<String>,
    /// Plan for identifying a payload fixed to this link (`armgen identify --payload LINK`):
    /// minimise the condition number of the payload's ten regressor columns instead of the base
    /// regressor's.
    #[arg(long, value_name = "LINK")]
    pub payload: Option<String>,
}

/// A Fourier trajectory: per joint q0 and H pairs (a, b).
#[derive(Clone, Debug)]
pub struct Fourier {
    /// ω = 2π f (rad/s).
    pub omega: f64,
    /// Per joint q0.
    pub q0: Vec<f64>,
    /// Per joint H values a_l.
    pub a: Vec<Vec<f64>>,
    /// Per joint H values b_l.
    pub b: Vec<Vec<f64>>,
}

impl Fourier {
    /// q, q̇, q̈ of joint j at time t.
    pub fn joint(&self, j: usize, t: f64) -> (f64, f64, f64) {
        let (mut q, mut qd, mut qdd) = (self.q0[j], 0.0, 0.0);
        for l in 0..self.a[j].len() {
            let w = self.omega * (l + 1) as f64;
            let (s, c) = (w * t).sin_cos();
            let (a, b) = (self.a[j][l], self.b[j][l]);
            q += a / w * s - b / w * c;
            qd += a * c + b * s;
            qdd += -a * w * s + b * w * c;
        }
        (q, qd, qdd)
    }

    /// q, q̇, q̈ of every joint at time t.
    pub fn state(&self, t: f64) -> [DVector<f64>; 3] {
        let s: Vec<(f64, f64, f64)> = (0..self.q0.len()).map(|j| self.joint(j, t)).collect();
        [
            DVector::from_iterator(s.len(), s.iter().map(|v| v.0)),
            DVector::from_iterator(s.len(), s.iter().map(|v| v.1)),
            DVector::from_iterator(s.len(), s.iter().map(|v| v.2)),
        ]
    }
}

/// What [`run`] found.
#[derive(Clone, Debug)]
pub struct Summary {
    /// Condition number of the stacked base regressor at the (feasible) random start.
    pub cond_start: f64,
    /// After optimisation.
    pub cond: f64,
    /// Cost evaluations made.
    pub evaluations: usize,
    /// Wall time (s).
    pub seconds: f64,
    /// Rows written.
    pub rows: usize,
    /// The trajectory.
    pub trajectory: Fourier,
}

fn option_error(option: &str, problem: String, fix: &str) -> anyhow::Error {
    Error::Option { option: option.into(), problem, fix: fix.into() }.into()
}

/// Default `--max-condition`: an optimised trajectory of a bundled arm reaches a few tens; one
/// past this identifies some base parameter with errors amplified beyond use.
pub const MAX_CONDITION: f64 = 1e4;
/// Most rows of the CSV (it is written as it is computed, never held in memory).
pub const MAX_ROWS: f64 = 1e6;
/// Most work of the optimiser, in units of one joint's Fourier series at one time (the grid of
/// the limit checks) or a fiftieth of one regressor row (the stacked points); a bundled arm's
/// default run is below 1e9. About 10 minutes on one core of a laptop.
pub const MAX_WORK: f64 = 1.5e10;

/// The ranges of the options: (option, value, low, high, example).
const RANGES: [(&str, f64, f64, &str); 3] = [
    ("--duration", 1e-3, 1e5, "--duration 10"),
    ("--max-acceleration", 1e-3, 1e5, "--max-acceleration 10"),
    ("--max-velocity", 1e-3, 1e4, "--max-velocity 2"),
];

/// `x` for a message: plain for ordinary magnitudes, `1e300`-style otherwise.
pub fn num(x: f64) -> String {
    if x != 0.0 && x.is_finite() && !(1e-4..1e6).contains(&x.abs()) {
        format!("{x:e}")
    } else {
        format!("{x}")
    }
}

/// The optimiser's work (see [`MAX_WORK`]) for `o` on a robot of `dof` joints.
fn work(o: &Options, dof: usize) -> f64 {
    let grid = (window(o) / 0.01).ceil() + 1.0;
    o.evaluations as f64 * dof as f64 * (grid * o.harmonics as f64 + 50.0 * o.points as f64 * dof as f64)
}

/// The time window the limits are checked and the regressor stacked on: the trajectory is
/// periodic, so one period (or the whole duration when it is shorter) holds all of it.
fn window(o: &Options) -> f64 {
    o.duration.min(1.0 / o.base_frequency)
}

fn check_options(o: &Options) -> anyhow::Result<()> {
    let values = [o.duration, o.max_acceleration, o.max_velocity];
    for ((name, lo, hi, example), v) in RANGES.iter().zip(values) {
        if !(v.is_finite() && v >= *lo && v <= *hi) {
            return Err(option_error(
                name,
                format!("{} is not in [{}, {}]", num(v), num(*lo), num(*hi)),
                &format!("give a value in that range, e.g. {example}"),
            ));
        }
    }
    if !(o.dt.is_finite() && o.dt >= 1e-6 && o.dt <= o.duration / 100.0) {
        return Err(option_error(
            "--dt",
            format!(
                "{} s is not in [1e-6 s, duration / 100 = {} s] (the CSV needs at least 100 rows)",
                num(o.dt),
                num(o.duration / 100.0)
            ),
            "give the sample time in s, e.g. --dt 0.001",
        ));
    }
    if o.harmonics == 0 || o.harmonics > 50 {
        return Err(option_error("--harmonics", format!("{} is not in 1..=50", o.harmonics), "e.g. --harmonics 5"));
    }
    // At least one whole period in the duration, and 20 samples per period of the highest
    // harmonic (else the limit checks and the CSV miss its peaks).
    let (f_lo, f_hi) = (1.0 / o.duration, 0.05 / (o.dt.min(1e-3) * o.harmonics as f64));
    if !(o.base_frequency.is_finite() && o.base_frequency * o.duration >= 1.0 - 1e-9 && o.base_frequency <= f_hi) {
        return Err(option_error(
            "--base-frequency",
            format!(
                "{} Hz is not in [1 / duration, 1 / (20 harmonics min(dt, 1 ms))] = [{}, {}] Hz: the duration must hold a whole period, \
                 and a period of the highest harmonic 20 samples",
                num(o.base_frequency),
                num(f_lo),
                num(f_hi)
            ),
            "e.g. --base-frequency 0.1 with --duration 10 (or a longer --duration for a lower frequency)",
        ));
    }
    if o.duration / o.dt > MAX_ROWS {
        return Err(option_error(
            "--duration / --dt",
            format!("{} s at {} s gives more than {} rows", num(o.duration), num(o.dt), num(MAX_ROWS)),
            "use a larger --dt or a shorter --duration",
        ));
    }
    if !(2..=100_000).contains(&o.points) {
        return Err(option_error("--points", format!("{} is not in 2..=100000", o.points), "e.g. --points 60"));
    }
    if !(1..=1_000_000).contains(&o.evaluations) {
        return Err(option_error(
            "--evaluations",
            format!("{} is not in 1..=1000000", o.evaluations),
            "e.g. --evaluations 5000",
        ));
    }
    if !(o.max_condition.is_finite() && o.max_condition > 1.0) {
        return Err(option_error(
            "--max-condition",
            format!("{} is not a number above 1", num(o.max_condition)),
            &format!("e.g. --max-condition {}", num(MAX_CONDITION)),
        ));
    }
    Ok(())
}

/// The problem: robot, limits, sample times.
struct Problem<'a> {
    robot: &'a Robot,
    /// The payload whose ten columns are conditioned instead of the base regressor.
    payload: Option<&'a Attachment>,
    omega: f64,
    harmonics: usize,
    /// Times where the limits are checked.
    grid: Vec<f64>,
    /// Times where the regressor is stacked.
    points: Vec<f64>,
    pos: Vec<Option<(f64, f64)>>,
    vel: Vec<f64>,
    acc: f64,
}

/// Margin kept inside the position range and the velocity limit.
const MARGIN: f64 = 0.95;

impl Problem<'_> {
    fn width(&self) -> usize {
        1 + 2 * self.harmonics
    }

    /// The feasible trajectory of the optimisation vector `x` (per joint: q0's placement, then
    /// H values a, H values b).
    fn decode(&self, x: &[f64]) -> Fourier {
        let n = self.robot.dof();
        let h = self.harmonics;
        let w = self.width();
        let mut f = Fourier { omega: self.omega, q0: vec![0.0; n], a: vec![vec![0.0; h]; n], b: vec![vec![0.0; h]; n] };
        for j in 0..n {
            let xs = &x[j * w..(j + 1) * w];
            let mut a = xs[1..1 + h].to_vec();
            let mut b = xs[1 + h..].to_vec();
            // Rest at t = 0: Σ a_l = 0 and Σ l b_l = 0 (orthogonal projections).
            let ma = a.iter().sum::<f64>() / h as f64;
            a.iter_mut().for_each(|v| *v -= ma);
            let l2: f64 = (1..=h).map(|l| (l * l) as f64).sum();
            let mb = (1..=h).zip(&b).map(|(l, v)| l as f64 * v).sum::<f64>() / l2;
            b.iter_mut().enumerate().for_each(|(l, v)| *v -= mb * (l + 1) as f64);
            f.a[j] = a;
            f.b[j] = b;
            f.q0[j] = 0.0;
            // Extremes of the oscillating part on the grid.
            let (mut lo, mut hi, mut vmax, mut amax) = (f64::MAX, f64::MIN, 0.0f64, 0.0f64);
            for &t in self.grid.iter().chain(&self.points) {
                let (q, qd, qdd) = f.joint(j, t);
                lo = lo.min(q);
                hi = hi.max(q);
                vmax = vmax.max(qd.abs());
                amax = amax.max(qdd.abs());
            }
            let mut s = 1.0f64;
            if vmax > 0.0 {
                s = s.min(MARGIN * self.vel[j] / vmax);
            }
            if amax > 0.0 {
                s = s.min(self.acc / amax);
            }
            if let Some((plo, phi)) = self.pos[j] {
                let span = MARGIN * (phi - plo);
                if hi - lo > 0.0 {
                    s = s.min(span / (hi - lo));
                }
            }
            f.a[j].iter_mut().chain(f.b[j].iter_mut()).for_each(|v| *v *= s);
            let (lo, hi) = (lo * s, hi * s);
            let place = 0.5 * (1.0 + xs[0].tanh()); // in (0, 1)
            f.q0[j] = match self.pos[j] {
                Some((plo, phi)) => {
                    let mid = 0.5 * (plo + phi);
                    let half = 0.5 * MARGIN * (phi - plo);
                    // q0 + [lo, hi] within [mid - half, mid + half].
                    let (q0min, q0max) = (mid - half - lo, mid + half - hi);
                    if q0max > q0min {
                        q0min + place * (q0max - q0min)
                    } else {
                        0.5 * (q0min + q0max)
                    }
                }
                None => 0.0,
            };
        }
        f
    }

    /// log cond(Y_b) stacked on the sample points.
    fn cost(&self, f: &Fourier) -> f64 {
        let nb = if self.payload.is_some() { payload::NAMES.len() } else { self.robot.params.base_count() };
        let mut gram = DMatrix::<f64>::zeros(nb, nb);
        for &t in &self.points {
            let [q, qd, qdd] = f.state(t);
            let yb = match self.payload {
                Some(a) => a.columns(&self.robot.reference.regressor(&q, &qd, &qdd)),
                None => self.robot.base_regressor(&q, &qd, &qdd),
            };
            gram += yb.transpose() * &yb;
        }
        let ev = gram.symmetric_eigenvalues();
        let (mn, mx) = (
            armgen_runtime::compare::min_of(ev.iter()),
            armgen_runtime::compare::nan_max(0.0, armgen_runtime::compare::max_of(ev.iter())),
        );
        if mn.is_nan() || mx.is_nan() || mn <= mx * 1e-28 {
            return 14.0 * std::f64::consts::LN_10; // rank-deficient: cond ≥ 1e14
        }
        0.5 * (mx / mn).ln()
    }
}

/// Condition number of the stacked base regressor of trajectory `f` on `points` samples evenly
/// spread over `duration`, or over one period when that is shorter (the cost `excite`
/// minimises, as a number).
pub fn condition_number(robot: &Robot, f: &Fourier, duration: f64, points: usize) -> f64 {
    let p = Problem {
        robot,
        payload: None,
        omega: f.omega,
        harmonics: f.a.first().map_or(0, Vec::len),
        grid: vec![],
        points: (0..points).map(|i| duration.min(std::f64::consts::TAU / f.omega) * i as f64 / points as f64).collect(),
        pos: vec![],
        vel: vec![],
        acc: 0.0,
    };
    p.cost(f).exp()
}

/// Optimises the trajectory of `o` on the loaded `robot` (no file written).
pub fn optimise(robot: &Robot, o: &Options) -> anyhow::Result<Summary> {
    check_options(o)?;
    let t0 = std::time::Instant::now();
    let n = robot.dof();
    let w = work(o, n);
    if w > MAX_WORK {
        return Err(option_error(
            "--evaluations / --points",
            format!(
                "{} evaluations of {} points on {n} joints are {} units of work, more than the limit of {} (about 10 minutes)",
                o.evaluations,
                o.points,
                num(w),
                num(MAX_WORK)
            ),
            "lower --evaluations or --points (the defaults, 5000 and 60, reach a condition number of a few tens on the bundled arms)",
        ));
    }
    let step = o.dt.min(1e-3);
    let span = window(o);
    let steps = (span / step).ceil() as usize;
    let grid = (0..=steps).map(|i| (i as f64 * step).min(span)).collect();
    let points = (0..o.points).map(|i| span * (i as f64 + 0.5) / o.points as f64).collect();
    let vel = robot.velocity_limits().iter().map(|v| v.unwrap_or(o.max_velocity)).collect();
    let attachment = o.payload.as_deref().map(|l| payload::attachment(robot, &o.robot, l, "--payload")).transpose()?;
    let p = Problem {
        robot,
        payload: attachment.as_ref(),
        omega: 2.0 * std::f64::consts::PI * o.base_frequency,
        harmonics: o.harmonics,
        grid,
        points,
        pos: robot.position_limits(),
        vel,
        acc: o.max_acceleration,
    };
    // A coarser grid during the search (every 10 ms), the full one for the result.
    let coarse = Problem { grid: p.grid.iter().step_by(((0.01 / step) as usize).max(1)).copied().collect(), ..p };
    let dim = n * coarse.width();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(o.seed);
    let mut evals = 0usize;
    let eval = |x: &[f64], evals: &mut usize| {
        *evals += 1;
        coarse.cost(&coarse.decode(x))
    };
    let random =
        |rng: &mut rand_chacha::ChaCha8Rng| (0..dim).map(|_| rng.random_range(-1.0..1.0)).collect::<Vec<f64>>();
    let start = random(&mut rng);
    let cost_start = eval(&start, &mut evals);
    let (mut best, mut best_cost) = (start, cost_start);
    let starts = (o.evaluations / 10).clamp(1, 32);
    for _ in 1..starts {
        let x = random(&mut rng);
        let c = eval(&x, &mut evals);
        if c < best_cost {
            (best, best_cost) = (x, c);
        }
    }
    // Compass search: every coordinate ± step, step halved after a sweep without improvement.
    let mut h = 0.5;
    let mut next_report = o.evaluations.div_ceil(5);
    let mut last_report = std::time::Instant::now();
    let mut order: Vec<usize> = (0..dim).collect();
    'search: while evals < o.evaluations && h > 1e-4 {
        let mut improved = false;
        // A seeded shuffle of the coordinates per sweep.
        for i in (1..order.len()).rev() {
            order.swap(i, rng.random_range(0..=i));
        }
        for &k in &order {
            for sign in [1.0, -1.0] {
                if evals >= o.evaluations {
                    break 'search;
                }
                let mut x = best.clone();
                x[k] += sign * h;
                let c = eval(&x, &mut evals);
                if c < best_cost {
                    (best, best_cost) = (x, c);
                    improved = true;
                    break;
                }
            }
        }
        if !improved {
            h *= 0.5;
        }
        if evals >= next_report || last_report.elapsed().as_secs_f64() > 5.0 {
            let left = t0.elapsed().as_secs_f64() * (o.evaluations - evals.min(o.evaluations)) as f64 / evals as f64;
            eprintln!(
                "excite: {evals}/{} evaluations, condition number {:.4}, at most {left:.0} s left",
                o.evaluations,
                best_cost.exp()
            );
            while next_report <= evals {
                next_report += o.evaluations.div_ceil(5);
            }
            last_report = std::time::Instant::now();
        }
    }
    let full = Problem { grid: (0..=steps).map(|i| (i as f64 * step).min(span)).collect(), ..coarse };
    let start_traj = full.decode(&random(&mut rand_chacha::ChaCha8Rng::seed_from_u64(o.seed)));
    let traj = full.decode(&best);
    let cond_start = full.cost(&start_traj).exp();
    let cond = full.cost(&traj).exp();
    let rows = (o.duration / o.dt + 1e-9).floor() as usize + 1;
    Ok(Summary { cond_start, cond, evaluations: evals, seconds: t0.elapsed().as_secs_f64(), rows, trajectory: traj })
}

/// The CSV of a trajectory: `t, q_<joint>…, qd_<joint>…, qdd_<joint>…`, one row per dt.
pub fn csv(joints: &[String], f: &Fourier, duration: f64, dt: f64) -> String {
    let mut out = Vec::new();
    let _ = write_csv(&mut out, joints, f, duration, dt);
    String::from_utf8(out).unwrap_or_default()
}

/// [`csv`] into a writer, row by row (the excitation CSV is never held in memory whole).
pub fn write_csv(
    out: &mut dyn std::io::Write,
    joints: &[String],
    f: &Fourier,
    duration: f64,
    dt: f64,
) -> std::io::Result<()> {
    let mut line = String::from("t");
    for p in ["q", "qd", "qdd"] {
        for j in joints {
            let _ = write!(line, ",{p}_{j}");
        }
    }
    line.push('\n');
    out.write_all(line.as_bytes())?;
    let rows = (duration / dt + 1e-9).floor() as usize + 1;
    for i in 0..rows {
        line.clear();
        let t = i as f64 * dt;
        let s = f.state(t);
        let _ = write!(line, "{t}");
        for v in &s {
            for x in v.iter() {
                let _ = write!(line, ",{x}");
            }
        }
        line.push('\n');
        out.write_all(line.as_bytes())?;
    }
    Ok(())
}

/// `armgen excite`: optimise, write the CSV, print the condition numbers.
pub fn run(o: &Options) -> anyhow::Result<Summary> {
    check_options(o)?;
    let robot = Robot::load_with(&o.robot, o.drive.as_deref(), o.inertia.as_deref())?;
    if let Some(link) = &o.payload {
        // The link checked before the optimisation (an unknown one is an error, not minutes later).
        payload::attachment(&robot, &o.robot, link, "--payload")?;
    }
    for name in robot.joints() {
        if name.contains(',') || name.contains('"') || name.contains('\n') {
            anyhow::bail!(
                "{}: joint \"{}\" has a character (comma, quote or line break) that a CSV header cannot hold; rename the joint",
                o.robot.display(),
                name.escape_debug()
            );
        }
    }
    let target = match &o.payload {
        Some(link) => format!("the 10 parameters of a payload on link \"{link}\""),
        None => format!("{} base parameters", robot.params.base_count()),
    };
    eprintln!(
        "excite: {} ({} DOF, {target}), {} harmonics at {} Hz, {} s",
        o.robot.display(),
        robot.dof(),
        o.harmonics,
        o.base_frequency,
        o.duration
    );
    armgen::files::check_output(&o.out)?;
    let s = optimise(&robot, o)?;
    if s.cond.partial_cmp(&o.max_condition) != Some(std::cmp::Ordering::Less) {
        return Err(option_error(
            "--max-condition",
            format!(
                "the optimised trajectory's condition number is {}, above {} (unoptimised start {}): data along it would leave some {} unidentified; {} not written",
                num(s.cond),
                num(o.max_condition),
                num(s.cond_start),
                if o.payload.is_some() { "payload parameter" } else { "base parameter" },
                o.out.display()
            ),
            "give the optimiser more room: the defaults of --duration, --base-frequency, --max-acceleration and --max-velocity, more --evaluations, or wider joint limits; raise --max-condition only if you mean it",
        ));
    }
    let joints = robot.joints();
    armgen::files::write_stream(&o.out, |w| write_csv(w, &joints, &s.trajectory, o.duration, o.dt))?;
    println!(
        "excite: {}condition number {:.4e} (unoptimised start {:.4e}) after {} evaluations in {:.1} s; wrote {} rows to {}",
        if o.payload.is_some() { "payload " } else { "" },
        s.cond,
        s.cond_start,
        s.evaluations,
        s.seconds,
        s.rows,
        o.out.display()
    );
    Ok(s)
}

/// Writes `text` to `path` through a temporary file in the same folder (no half-written file;
/// a special file in the way is refused; a new file gets mode 0644): [`armgen::files::write_all`].
pub fn write_file(path: &std::path::Path, text: &str) -> anyhow::Result<()> {
    armgen::files::write_all(&[(path.to_path_buf(), text.as_bytes())])?;
    Ok(())
}
