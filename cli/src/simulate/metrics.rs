//! The numbers a trace is condensed into: tracking errors, settling times, peak torque and
//! velocity, the observer's error.

use super::*;

/// Summary numbers of one trace. "After 1 s" means samples with t ≥ 1 s.
#[derive(Clone, Debug)]
pub struct Metrics {
    /// The law.
    pub law: Law,
    /// RMS over time of the Euclidean error norm ‖e(t)‖ (rad), whole run.
    pub rms_e: f64,
    /// Max of ‖e(t)‖, whole run.
    pub max_e: f64,
    /// RMS of ‖e(t)‖ for t ≥ 1 s (NaN when the run is shorter).
    pub rms_e_1s: f64,
    /// Max of ‖e(t)‖ for t ≥ 1 s (NaN when the run is shorter).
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
            // NaN (reported as n/a, JSON null) when the run is shorter than 1 s.
            max_e_1s: if after(1.0).next().is_some() { max(&mut after(1.0).map(en)) } else { f64::NAN },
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
