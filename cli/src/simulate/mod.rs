//! `armgen simulate`: the controllers armgen generates, in closed loop with the numeric reference
//! dynamics of the same robot — the bundled sagittarius arm on the seed experiment
//! (`EXPERIMENT.md`: references, initial state, disturbance, 1 ms, 5 s) by default, or any robot
//! file and controller spec.
//!
//! Pure core: [`Setup`] generates the controllers at run time (the robot's spec, designed and
//! traced exactly as `armgen generate` does), [`Scenario`] says what to simulate, [`run`]
//! returns a [`Trace`] per controller, [`Metrics::of`] condenses a trace into numbers. Writing
//! files (CSV, JSON, Markdown, plots) is in [`output`].
//!
//! # Controller
//! Each law is stepped through [`armgen::control::run::Stepper`]: the generated kernel and its
//! step plan interpreted as scheduled, i.e. the operations the emitted C and Rust perform, in
//! their order (`tests/simulate.rs` checks it against the committed generated Rust of the
//! bundled arm). It is stepped once per `dt` with the (optionally noisy) measured state at the
//! sample instant; its torque is applied `delay` samples later and held for one sample.
//!
//! # Plant and integrator
//! The plant is the reference articulated-body forward dynamics
//! ([`armgen_runtime::reference::Model::forward_dynamics`]) of the robot file, optionally with
//! masses and inertias scaled by `mass_scale` (the controller keeps its nominal model), driven by
//! `u + d(t)`, with `u` clipped at the limits the controllers were generated with. It is
//! integrated with classic fixed-step RK4 at `dt / substeps` (default 0.1 ms). A fixed step is
//! chosen over an adaptive one because the input is a zero-order hold, constant over each
//! controller sample: the right-hand side is smooth inside a sample and only changes at the
//! sample instants, which a fixed step aligned to the samples never straddles. The energy test
//! (`tests/simulate.rs`) measures the integrator's error.
//!
//! # Divergence
//! A run stops when the plant state is non-finite or leaves [`DIVERGED_ERROR`] /
//! [`DIVERGED_VELOCITY`]; its trace records when, and the other controllers still run.

pub mod cli;
pub mod output;

use armgen::control::run::Stepper;
use armgen::control::{design::Design, ControlUnit, Kind};
use armgen::generate::Checked;
use armgen_runtime::reference::{Model, Tree};
use nalgebra::{DVector, Vector3};
use rand::{Rng, SeedableRng};
use std::collections::VecDeque;

/// Degrees of freedom of the bundled arm (sagittarius).
pub const DOF: usize = 6;

/// A run is taken as diverged once any |e_i| exceeds this (rad or m).
pub const DIVERGED_ERROR: f64 = 1e3;
/// A run is taken as diverged once any |q̇_i| exceeds this (rad/s or m/s).
pub const DIVERGED_VELOCITY: f64 = 1e4;

/// A control law: the generator's handle of it (the laws are listed in
/// [`armgen::control::registry::LAWS`]; `--laws` takes their ids).
pub type Law = Kind;

/// The first of `laws` whose step exposes a disturbance estimate (HOFA + NDO), the law the
/// baselines are matched to and the observer plots show.
pub fn observer_law(setup: &Setup, laws: &[Law]) -> Option<Law> {
    laws.iter().copied().find(|&l| setup.law(l).is_some_and(|g| g.step.estimate.is_some()))
}

/// The robot, its plant tree and its controllers generated at run time.
pub struct Setup {
    /// The checked robot (description and derivation model).
    pub robot: Checked,
    /// The plant's reference tree (nominal).
    pub tree: Tree,
    /// The controller design.
    pub design: Design,
    /// The traced controllers.
    pub unit: ControlUnit,
    /// Wall time the design and tracing took (s).
    pub generation_s: f64,
}

impl Setup {
    /// Designs and traces the controllers of `spec` for `robot`. With `torque_limits`, the spec's
    /// limits are replaced by the robot file's efforts, so the controllers clip (and their
    /// observer sees) exactly what the plant is given.
    pub fn new(robot: Checked, mut spec: armgen::control::spec::Spec, torque_limits: bool) -> anyhow::Result<Setup> {
        let t0 = std::time::Instant::now();
        if torque_limits {
            spec.torque_limits = armgen::control::spec::TorqueLimits::Robot;
        }
        let reference = robot.reference()?;
        let design = armgen::control::design::design(&spec, &robot.model, &reference, &robot.desc.source)?;
        let unit = ControlUnit::new(&robot.model, &design, "simulate", String::new());
        let tree = robot.desc.to_reference();
        Ok(Setup { robot, tree, design, unit, generation_s: t0.elapsed().as_secs_f64() })
    }

    /// The bundled sagittarius arm with its committed spec (`urdf/sagittarius.control.toml`).
    pub fn bundled(torque_limits: bool) -> anyhow::Result<Setup> {
        let (robot, spec) = cli::bundled()?;
        Setup::new(robot, spec, torque_limits)
    }

    /// Degrees of freedom.
    pub fn dof(&self) -> usize {
        self.robot.model.dof()
    }

    /// The generated law, if the spec designs it.
    pub fn law(&self, law: Law) -> Option<&armgen::control::Law> {
        self.unit.laws.iter().find(|l| l.kind == law)
    }
}

/// The reference trajectory: q_ref,i(t) = offset_i + amp_i cos(w t) for even i, sin for odd i.
#[derive(Clone, Debug)]
pub struct Reference {
    /// Offset per joint.
    pub offset: Vec<f64>,
    /// Amplitude per joint.
    pub amp: Vec<f64>,
    /// Angular frequency (rad/s).
    pub w: f64,
}

/// What to simulate. [`Scenario::seed`] is the seed experiment.
#[derive(Clone, Debug)]
pub struct Scenario {
    /// Simulated time (s).
    pub duration: f64,
    /// Controller sample time (s); the controllers were designed for the spec's dt.
    pub dt: f64,
    /// RK4 steps per controller sample.
    pub substeps: usize,
    /// Plant masses and inertias = nominal × this factor (1 = exact model).
    pub mass_scale: f64,
    /// Samples of actuation delay: the command of sample k is applied over sample k + delay
    /// (zero torque before the first one arrives).
    pub delay: usize,
    /// Standard deviation of the Gaussian noise added to measured q (rad) and q̇ (rad/s).
    pub noise: f64,
    /// Seed of the noise generator (runs are deterministic).
    pub noise_seed: u64,
    /// Disturbance d_i(t) = amp_i sin(6 t) (first `cos_from` joints) or amp_i cos(6 t) (the rest).
    pub disturbance: Vec<f64>,
    /// Joints from this index on have a cosine disturbance.
    pub cos_from: usize,
    /// Clip the applied torque at these limits (the controllers' own limits).
    pub torque_limits: Option<Vec<f64>>,
    /// Hold the reference at q_ref(0) with zero velocity (set-point regulation).
    pub setpoint: bool,
    /// Rate-limit the reference the controller sees to these speeds (rad/s or m/s per joint),
    /// starting from the measured q(0): a reference prefilter against the torque spike of a large
    /// initial error. `None`: the reference as is.
    pub velocity_limit: Option<Vec<f64>>,
    /// Plant gravity (root frame, m/s²); `None` keeps the robot file's.
    pub gravity: Option<[f64; 3]>,
    /// The reference.
    pub reference: Reference,
    /// Initial joint positions.
    pub q0: Vec<f64>,
    /// Initial joint velocities.
    pub qd0: Vec<f64>,
}

impl Scenario {
    /// The seed experiment: 5 s at 1 ms, exact model, no noise, disturbance on, no limits,
    /// sinusoid references, q(0) = [0.2, -2, -1.5, 2.5, 3, -1], q̇(0) = 0.
    pub fn seed() -> Scenario {
        Scenario {
            duration: 5.0,
            dt: 1e-3,
            substeps: 10,
            mass_scale: 1.0,
            delay: 0,
            noise: 0.0,
            noise_seed: 1,
            disturbance: vec![20.0, 40.0, 10.0, 2.0, 0.5, 0.1],
            cos_from: 3,
            torque_limits: None,
            setpoint: false,
            velocity_limit: None,
            gravity: None,
            reference: Reference { offset: vec![0.0; DOF], amp: vec![0.1, 0.3, 0.5, 0.7, 0.9, 1.5], w: 0.6 },
            q0: vec![0.2, -2.0, -1.5, 2.5, 3.0, -1.0],
            qd0: vec![0.0; DOF],
        }
    }

    /// The scenario for `robot`: the seed experiment for the bundled arm (a 6-DOF robot named
    /// sagittarius), else a generic one of the same shape — per joint a sinusoid of amplitude
    /// 0.3 (or a quarter of the joint's range, if smaller) about the middle of its range (0
    /// without limits), q(0) = q_ref(0) + 0.2 (alternating sign, within the limits), and a
    /// disturbance of 5% of the joint's effort limit (1 N m without one) at 6 rad/s.
    pub fn for_robot(robot: &Checked, dt: f64) -> Scenario {
        let mut sc = Scenario::seed();
        sc.dt = dt;
        let n = robot.model.dof();
        if n == DOF && robot.desc.name == "sagittarius" {
            return sc;
        }
        let mut offset = vec![0.0; n];
        let mut amp = vec![0.3f64; n];
        let mut q0 = vec![0.0; n];
        let mut dist = vec![1.0; n];
        for (i, b) in robot.model.bodies.iter().enumerate() {
            let l = &b.limits;
            if let (Some(lo), Some(hi)) = (l.lower, l.upper) {
                if lo.is_finite() && hi.is_finite() && hi > lo {
                    offset[i] = 0.5 * (lo + hi);
                    amp[i] = amp[i].min(0.25 * (hi - lo));
                }
            }
            let r0 = offset[i] + if i % 2 == 0 { amp[i] } else { 0.0 };
            let step = if i % 2 == 0 { 0.2 } else { -0.2 };
            q0[i] = match (l.lower, l.upper) {
                (Some(lo), Some(hi)) if lo.is_finite() && hi.is_finite() => (r0 + step).clamp(lo, hi),
                _ => r0 + step,
            };
            if let Some(e) = l.effort.filter(|e| e.is_finite() && *e > 0.0) {
                dist[i] = 0.05 * e;
            }
        }
        sc.reference = Reference { offset, amp, w: 0.6 };
        sc.q0 = q0;
        sc.qd0 = vec![0.0; n];
        sc.disturbance = dist;
        sc.cos_from = n;
        sc
    }

    /// Degrees of freedom.
    pub fn dof(&self) -> usize {
        self.q0.len()
    }

    /// The reference (q_ref, q̇_ref, q̈_ref) at time `t` (before any velocity limiting).
    pub fn reference(&self, t: f64) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let n = self.dof();
        let t = if self.setpoint { 0.0 } else { t };
        let r = &self.reference;
        let (s, c) = (r.w * t).sin_cos();
        let (mut q, mut qd, mut qdd) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        for i in 0..n {
            // Joints 1, 3, 5, … follow a cosine, 2, 4, 6, … a sine.
            let (p, v, a) = if i % 2 == 0 { (c, -r.w * s, -r.w * r.w * c) } else { (s, r.w * c, -r.w * r.w * s) };
            q[i] = r.offset[i] + r.amp[i] * p;
            if !self.setpoint {
                qd[i] = r.amp[i] * v;
                qdd[i] = r.amp[i] * a;
            }
        }
        (q, qd, qdd)
    }

    /// The disturbance d(t) (N m).
    pub fn disturbance(&self, t: f64) -> Vec<f64> {
        let (s, c) = (6.0 * t).sin_cos();
        self.disturbance.iter().enumerate().map(|(i, a)| a * if i < self.cos_from { s } else { c }).collect()
    }

    /// Turns the disturbance off.
    pub fn no_disturbance(&mut self) {
        self.disturbance.iter_mut().for_each(|d| *d = 0.0);
    }

    /// Number of controller samples after t = 0.
    pub fn steps(&self) -> usize {
        (self.duration / self.dt).round() as usize
    }
}

/// The plant: reference forward dynamics integrated by fixed-step RK4.
pub struct Plant {
    /// The (possibly mismatched) model.
    pub model: Model,
    /// Joint positions (rad).
    pub q: DVector<f64>,
    /// Joint velocities (rad/s).
    pub qd: DVector<f64>,
}

impl Plant {
    /// A plant from a reference tree, masses and inertias scaled by `mass_scale`.
    pub fn new(tree: &Tree, mass_scale: f64, gravity: Option<[f64; 3]>) -> anyhow::Result<Plant> {
        let mut tree = tree.clone();
        for l in &mut tree.links {
            l.mass *= mass_scale;
            l.inertia *= mass_scale;
        }
        let mut model = Model::new(&tree)?;
        if let Some(g) = gravity {
            model.set_gravity(Vector3::new(g[0], g[1], g[2]));
        }
        let n = model.dof();
        Ok(Plant { model, q: DVector::zeros(n), qd: DVector::zeros(n) })
    }

    /// One RK4 step of length `h` from time `t`: applied torque `u` held constant, plus `d(t)`
    /// evaluated at each stage time.
    pub fn rk4(&mut self, t: f64, h: f64, u: &DVector<f64>, d: &dyn Fn(f64) -> DVector<f64>) {
        let f = |t: f64, q: &DVector<f64>, qd: &DVector<f64>| self.model.forward_dynamics(q, qd, &(u + d(t)));
        let (q0, v0) = (&self.q, &self.qd);
        let a1 = f(t, q0, v0);
        let (q2, v2) = (q0 + v0 * (h / 2.0), v0 + &a1 * (h / 2.0));
        let a2 = f(t + h / 2.0, &q2, &v2);
        let (q3, v3) = (q0 + &v2 * (h / 2.0), v0 + &a2 * (h / 2.0));
        let a3 = f(t + h / 2.0, &q3, &v3);
        let (q4, v4) = (q0 + &v3 * h, v0 + &a3 * h);
        let a4 = f(t + h, &q4, &v4);
        let q = q0 + (v0 + &v2 * 2.0 + &v3 * 2.0 + &v4) * (h / 6.0);
        let qd = v0 + (&a1 + &a2 * 2.0 + &a3 * 2.0 + &a4) * (h / 6.0);
        self.q = q;
        self.qd = qd;
    }

    /// Kinetic plus potential energy (J).
    pub fn energy(&self) -> f64 {
        self.model.kinetic_energy(&self.q, &self.qd) + self.model.potential_energy(&self.q)
    }
}

/// One controller sample of a run (all at the sample instant t_k).
#[derive(Clone, Debug)]
pub struct Sample {
    /// Time (s).
    pub t: f64,
    /// True joint positions.
    pub q: Vec<f64>,
    /// True joint velocities.
    pub qd: Vec<f64>,
    /// Reference positions (as the controller saw them).
    pub q_ref: Vec<f64>,
    /// Tracking error e = q − q_ref (true state, against the unfiltered reference).
    pub e: Vec<f64>,
    /// True disturbance d(t_k).
    pub d: Vec<f64>,
    /// The controller's disturbance estimate (zero for laws without an observer).
    pub d_hat: Vec<f64>,
    /// HOFA's split: compensation and feed-forward u_c (HOFA only).
    pub u_c: Option<Vec<f64>>,
    /// HOFA's split: state feedback u_f (HOFA only).
    pub u_f: Option<Vec<f64>>,
    /// The command u the controller returned.
    pub u: Vec<f64>,
}

/// The samples of one law's run.
#[derive(Clone, Debug)]
pub struct Trace {
    /// The law.
    pub law: Law,
    /// One sample per controller step, t = 0, dt, …, duration (fewer if it diverged).
    pub samples: Vec<Sample>,
    /// Number of steps whose status was not OK (non-finite input/result).
    pub bad_steps: usize,
    /// Number of steps that clipped a command.
    pub saturated_steps: usize,
    /// Time at which the closed loop diverged (see the module docs), if it did.
    pub diverged: Option<f64>,
    /// True when the law's step exposes a disturbance estimate (`d_hat` of the samples).
    pub estimates: bool,
}

/// Runs one law on the scenario. `progress` is called after each controller sample with the
/// sample index. Errors if the spec does not design the law or the scenario does not fit the robot.
pub fn run(setup: &Setup, scenario: &Scenario, law: Law, progress: &mut dyn FnMut(usize)) -> anyhow::Result<Trace> {
    let n = setup.dof();
    anyhow::ensure!(scenario.dof() == n, "the scenario has {} joints, the robot {n}", scenario.dof());
    let generated = setup.law(law).ok_or_else(|| {
        anyhow::anyhow!(
            "the controller spec designs no {} controller (add its [{}] section)",
            law.label(),
            law.spec_key()
        )
    })?;
    let mut plant = Plant::new(&setup.tree, scenario.mass_scale, scenario.gravity)?;
    plant.q = DVector::from_column_slice(&scenario.q0);
    plant.qd = DVector::from_column_slice(&scenario.qd0);
    let mut ctl = Stepper::new(&setup.unit, generated);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(scenario.noise_seed);
    let mut gauss = || {
        // Box–Muller.
        let u1: f64 = 1.0 - rng.random::<f64>();
        let u2: f64 = rng.random::<f64>();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    };
    let steps = scenario.steps();
    let h = scenario.dt / scenario.substeps as f64;
    let dist = |t: f64| DVector::from_vec(scenario.disturbance(t));
    let mut samples = Vec::with_capacity(steps + 1);
    let (mut bad_steps, mut saturated_steps) = (0, 0);
    let mut pipeline: VecDeque<DVector<f64>> = (0..scenario.delay).map(|_| DVector::zeros(n)).collect();
    let mut filtered: Option<Vec<f64>> = None;
    let mut caught = vec![false; n];
    let mut diverged = None;
    for k in 0..=steps {
        let t = k as f64 * scenario.dt;
        let (mut qr, mut qdr, mut qddr) = scenario.reference(t);
        let qr_true = qr.clone();
        let q: Vec<f64> = plant.q.iter().copied().collect();
        let qd: Vec<f64> = plant.qd.iter().copied().collect();
        let (mut qm, mut qdm) = (q.clone(), qd.clone());
        if scenario.noise > 0.0 {
            for i in 0..n {
                qm[i] += scenario.noise * gauss();
                qdm[i] += scenario.noise * gauss();
            }
        }
        if let Some(vmax) = &scenario.velocity_limit {
            // The prefiltered reference starts at the measured q(0) and moves toward q_ref at
            // vmax; a joint that has caught up follows q_ref from then on.
            let r = filtered.get_or_insert_with(|| qm.clone());
            for i in 0..n {
                if caught[i] {
                    continue;
                }
                let gap = qr[i] - r[i];
                let reach = vmax[i] * scenario.dt;
                if k > 0 && gap.abs() <= reach {
                    caught[i] = true;
                    continue;
                }
                if k > 0 {
                    r[i] += reach * gap.signum();
                }
                qr[i] = r[i];
                qdr[i] = if k > 0 { vmax[i] * gap.signum() } else { 0.0 };
                qddr[i] = 0.0;
            }
        }
        let (u, status) = ctl.step(&qm, &qdm, &qr, &qdr, &qddr);
        if status.nonfinite() {
            bad_steps += 1;
        }
        if status.saturated() {
            saturated_steps += 1;
        }
        let d_hat = ctl.estimate().map_or_else(|| vec![0.0; n], <[f64]>::to_vec);
        let split = ctl.split([&qm, &qdm, &qr, &qdr, &qddr], &d_hat);
        let (u_c, u_f) = match split {
            Some((c, f)) => (Some(c), Some(f)),
            None => (None, None),
        };
        let e: Vec<f64> = (0..n).map(|i| q[i] - qr_true[i]).collect();
        let out_of = |v: &[f64], bound: f64| v.iter().any(|x| !x.is_finite() || x.abs() > bound);
        let gone = out_of(&e, DIVERGED_ERROR) || out_of(&qd, DIVERGED_VELOCITY);
        samples.push(Sample { t, q, qd, q_ref: qr, e, d: scenario.disturbance(t), d_hat, u_c, u_f, u: u.clone() });
        progress(k);
        if gone {
            diverged = Some(t);
            break;
        }
        if k == steps {
            break;
        }
        pipeline.push_back(DVector::from_vec(u));
        let mut applied = pipeline.pop_front().unwrap_or_else(|| DVector::zeros(n));
        if let Some(lim) = &scenario.torque_limits {
            for i in 0..n {
                applied[i] = applied[i].clamp(-lim[i], lim[i]);
            }
        }
        for j in 0..scenario.substeps {
            plant.rk4(t + j as f64 * h, h, &applied, &dist);
        }
    }
    let estimates = generated.step.estimate.is_some();
    Ok(Trace { law, samples, bad_steps, saturated_steps, diverged, estimates })
}

/// Summary numbers of one trace. "After 1 s" means samples with t ≥ 1 s.
#[derive(Clone, Debug)]
pub struct Metrics {
    /// The law.
    pub law: Law,
    /// RMS over time of the Euclidean error norm ‖e(t)‖ (rad), whole run.
    pub rms_e: f64,
    /// Max of ‖e(t)‖, whole run.
    pub max_e: f64,
    /// RMS of ‖e(t)‖ for t ≥ 1 s.
    pub rms_e_1s: f64,
    /// Max of ‖e(t)‖ for t ≥ 1 s.
    pub max_e_1s: f64,
    /// RMS of ‖e(t)‖ for t ≥ 2 s (the steady state of the tests).
    pub rms_e_2s: f64,
    /// 2% settling time per joint: the first sample time after which |e_i| stays within
    /// 2% of |e_i(0)| to the end of the run; `None` if it is outside the band at the last sample
    /// (or e_i(0) = 0).
    pub settling: Vec<Option<f64>>,
    /// Peak |u_i| over all joints and samples (N m).
    pub peak_u: f64,
    /// RMS of ‖d − d̂‖ for t ≥ 1 s (N m); `None` for laws without an observer.
    pub rms_obs_1s: Option<f64>,
    /// Peak |q̇_i| per joint over the run (rad/s or m/s).
    pub peak_qd: Vec<f64>,
    /// When the run diverged.
    pub diverged: Option<f64>,
}

/// Euclidean norm.
pub fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

fn rms(it: impl Iterator<Item = f64>) -> f64 {
    let (s, n) = it.fold((0.0, 0usize), |(s, n), x| (s + x * x, n + 1));
    if n == 0 {
        f64::NAN
    } else {
        (s / n as f64).sqrt()
    }
}

/// 2% settling time of joint `i` (see [`Metrics::settling`]).
pub fn settling_time(samples: &[Sample], i: usize) -> Option<f64> {
    let band = 0.02 * samples.first()?.e[i].abs();
    if band == 0.0 {
        return None;
    }
    let last_out = samples.iter().rposition(|s| s.e[i].abs() > band)?;
    samples.get(last_out + 1).map(|s| s.t)
}

impl Metrics {
    /// The metrics of a trace (of a diverged trace: over the samples before divergence, no
    /// settling).
    pub fn of(trace: &Trace) -> Metrics {
        let s = &trace.samples;
        let n = s.first().map_or(0, |x| x.e.len());
        let after = |t0: f64| s.iter().filter(move |x| x.t >= t0 - 1e-9);
        let en = |x: &Sample| norm(&x.e);
        let max = |it: &mut dyn Iterator<Item = f64>| it.fold(0.0f64, armgen_runtime::compare::nan_max);
        let settling = (0..n).map(|i| if trace.diverged.is_some() { None } else { settling_time(s, i) }).collect();
        let rms_obs_1s = trace.estimates.then(|| {
            rms(after(1.0).map(|x| {
                let err: Vec<f64> = (0..n).map(|i| x.d[i] - x.d_hat[i]).collect();
                norm(&err)
            }))
        });
        Metrics {
            law: trace.law,
            rms_e: rms(s.iter().map(en)),
            max_e: max(&mut s.iter().map(en)),
            rms_e_1s: rms(after(1.0).map(en)),
            max_e_1s: max(&mut after(1.0).map(en)),
            rms_e_2s: rms(after(2.0).map(en)),
            settling,
            peak_u: max(&mut s.iter().flat_map(|x| x.u.iter().map(|u| u.abs()))),
            rms_obs_1s,
            peak_qd: (0..n).map(|i| max(&mut s.iter().map(|x| x.qd[i].abs()))).collect(),
            diverged: trace.diverged,
        }
    }

    /// The slowest joint's settling time (`None` if a joint did not settle).
    pub fn settling_all(&self) -> Option<f64> {
        self.settling.iter().try_fold(0.0f64, |acc, s| s.map(|v| armgen_runtime::compare::nan_max(acc, v)))
    }
}

/// Standard deviation of the measurement noise of the "noise" scenario (rad, rad/s).
pub const SCENARIO_NOISE: f64 = 1e-3;

/// The scenario table's variants of `base`: (name, scenario) — as given, no disturbance,
/// measurement noise σ = [`SCENARIO_NOISE`], plant mass ×0.5 and ×2, one sample of actuation delay.
pub fn scenario_variants(base: &Scenario) -> Vec<(&'static str, Scenario)> {
    let v = |f: &dyn Fn(&mut Scenario)| {
        let mut s = base.clone();
        f(&mut s);
        s
    };
    vec![
        ("seed experiment", base.clone()),
        ("no disturbance", v(&|s| s.no_disturbance())),
        ("noise σ = 1e-3", v(&|s| s.noise = SCENARIO_NOISE)),
        ("plant mass ×0.5", v(&|s| s.mass_scale = 0.5)),
        ("plant mass ×2", v(&|s| s.mass_scale = 2.0)),
        ("one sample delay", v(&|s| s.delay = 1)),
    ]
}

/// Runs every law on every [`scenario_variants`] of `base`: one (scenario name, metrics) row each.
pub fn scenarios(setup: &Setup, base: &Scenario, laws: &[Law]) -> anyhow::Result<Vec<(String, Vec<Metrics>)>> {
    let mut rows = Vec::new();
    for (name, sc) in scenario_variants(base) {
        let mut ms = Vec::new();
        for &law in laws {
            ms.push(Metrics::of(&run(setup, &sc, law, &mut |_| {})?));
        }
        rows.push((name.to_string(), ms));
    }
    Ok(rows)
}

/// How one baseline's gains were scaled so that its peak torque matches another law's
/// ([`equal_peak`]).
#[derive(Clone, Debug)]
pub struct PeakMatch {
    /// The scaled law (PD or backstepping).
    pub law: Law,
    /// The bandwidth factor α.
    pub alpha: f64,
    /// Its peak |u| with the spec's gains (N m; infinite if that run diverged).
    pub peak_before: f64,
    /// Its peak |u| with the scaled gains (N m).
    pub peak: f64,
    /// The peak it was matched to (N m).
    pub target: f64,
    /// The law whose peak was matched.
    pub to: Law,
    /// How the gains were scaled ([`armgen::control::law::LawSpec::scaled`]).
    pub how: &'static str,
}

impl PeakMatch {
    /// One line saying what was chosen and why.
    pub fn note(&self) -> String {
        let how = self.how;
        format!(
            "{}: gains scaled by bandwidth factor α = {:.4} ({how}: every closed-loop rate × α, damping kept) so \
             that its peak |u| is {}'s on the base scenario: {:.1} → {:.1} N m (target {:.1} N m)",
            self.law.label(),
            self.alpha,
            self.to.label(),
            self.peak_before,
            self.peak,
            self.target
        )
    }
}

/// `spec` with `law`'s gains scaled by the bandwidth factor `alpha` (every closed-loop rate × α,
/// damping kept; the law says how, [`armgen::control::law::LawSpec::scaled`]) and how; `None` for
/// a law whose gains do not scale that way, or that the spec lacks.
pub fn scale_gains(
    spec: &armgen::control::spec::Spec,
    law: Law,
    alpha: f64,
) -> Option<(armgen::control::spec::Spec, &'static str)> {
    spec.scaled(law, alpha)
}

/// Largest bandwidth factor searched by [`equal_peak`] (and the inverse the smallest).
pub const PEAK_ALPHA_RANGE: f64 = 1024.0;
/// [`equal_peak`] stops when the peak is within this relative distance of the target.
pub const PEAK_TOLERANCE: f64 = 2e-3;

fn peak_of(setup: &Setup, scenario: &Scenario, law: Law) -> anyhow::Result<f64> {
    let m = Metrics::of(&run(setup, scenario, law, &mut |_| {})?);
    Ok(if m.diverged.is_some() || !m.peak_u.is_finite() { f64::INFINITY } else { m.peak_u })
}

impl Setup {
    /// The same robot with the controllers of another spec.
    pub fn redesign(&self, spec: &armgen::control::spec::Spec, torque_limits: bool) -> anyhow::Result<Setup> {
        Setup::new(self.robot.clone(), spec.clone(), torque_limits)
    }
}

/// Chooses the PD and backstepping gains for a comparison at equal peak torque: each baseline's
/// gains are scaled by one bandwidth factor α ([`scale_gains`]) found by bisection in log α
/// (each probe is a full run of `scenario`) so that its peak |u| equals the peak of `to`
/// (HOFA+NDO by default) on `scenario`, within [`PEAK_TOLERANCE`]. A diverged probe counts as an
/// infinite peak. Returns the spec with the chosen gains and what was chosen.
pub fn equal_peak(
    setup: &Setup,
    spec: &armgen::control::spec::Spec,
    torque_limits: bool,
    scenario: &Scenario,
    to: Law,
    laws: &[Law],
) -> anyhow::Result<(armgen::control::spec::Spec, Vec<PeakMatch>)> {
    let target = peak_of(setup, scenario, to)?;
    if !target.is_finite() {
        anyhow::bail!("{} diverges on the base scenario: there is no peak torque to match", to.label());
    }
    let mut spec = spec.clone();
    let mut chosen = Vec::new();
    for &law in laws.iter().filter(|&&l| l != to) {
        let Some((_, how)) = scale_gains(&spec, law, 1.0) else { continue };
        if setup.law(law).is_none() {
            continue;
        }
        let probe = |alpha: f64| -> anyhow::Result<f64> {
            let s = scale_gains(&spec, law, alpha).map_or_else(|| spec.clone(), |(s, _)| s);
            peak_of(&setup.redesign(&s, torque_limits)?, scenario, law)
        };
        let before = peak_of(setup, scenario, law)?;
        let close = |p: f64| (p / target - 1.0).abs() < PEAK_TOLERANCE;
        // Bracket: `lo` gives a peak at most the target, `hi` one above it.
        let (mut lo, mut hi) = (1.0f64, 1.0f64);
        let mut best;
        if close(before) {
            chosen.push(PeakMatch { law, alpha: 1.0, peak_before: before, peak: before, target, to, how });
            continue;
        }
        if before > target {
            loop {
                lo /= 2.0;
                if lo < 1.0 / PEAK_ALPHA_RANGE {
                    anyhow::bail!(
                        "{}: no gain scale in [1/{PEAK_ALPHA_RANGE}, 1] brings its peak torque down to {target:.1} N m",
                        law.label()
                    );
                }
                let p = probe(lo)?;
                best = (lo, p);
                if p <= target {
                    break;
                }
                hi = lo;
            }
        } else {
            loop {
                hi *= 2.0;
                if hi > PEAK_ALPHA_RANGE {
                    anyhow::bail!(
                        "{}: no gain scale in [1, {PEAK_ALPHA_RANGE}] raises its peak torque to {target:.1} N m",
                        law.label()
                    );
                }
                let p = probe(hi)?;
                best = (hi, p);
                if p > target {
                    break;
                }
                lo = hi;
            }
        }
        for _ in 0..40 {
            if close(best.1) {
                break;
            }
            let mid = (lo * hi).sqrt();
            let p = probe(mid)?;
            best = (mid, p);
            if p <= target {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        if !close(best.1) {
            // The peak jumps across the target (e.g. the probe between diverges): keep the
            // largest α that stays below it.
            best = (lo, probe(lo)?);
        }
        spec = scale_gains(&spec, law, best.0).map_or(spec, |(s, _)| s);
        chosen.push(PeakMatch { law, alpha: best.0, peak_before: before, peak: best.1, target, to, how });
    }
    Ok((spec, chosen))
}

/// The margins of `law`'s controller along `scenario`'s reference: the loop linearised at
/// `points` instants spread over the run (reference frozen at each, [`armgen::control::margins::compute_along`]).
pub fn margins_along(
    setup: &Setup,
    scenario: &Scenario,
    law: Law,
    points: usize,
) -> anyhow::Result<Option<armgen::control::margins::Margins>> {
    let reference = setup.robot.reference()?;
    let at: Vec<_> = (0..points.max(1))
        .map(|k| {
            let t = scenario.duration * k as f64 / points.max(1) as f64;
            let (q, qd, qdd) = scenario.reference(t);
            (DVector::from_vec(q), DVector::from_vec(qd), DVector::from_vec(qdd))
        })
        .collect();
    Ok(setup.design.margins_along(&reference, law, &at))
}
