//! Comparisons that retune the baselines: gains scaled to an equal peak torque, and the margins
//! along a scenario's reference.

use super::*;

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
