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
mod metrics;
pub mod output;
mod plant;
mod scenario;
mod tuning;

pub use metrics::*;
pub use plant::*;
pub use scenario::*;
pub use tuning::*;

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
