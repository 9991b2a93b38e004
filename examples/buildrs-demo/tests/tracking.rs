//! The generated HOFA controller with its disturbance observer, built by build.rs from
//! panda.control.toml, tracking a reference on the simulated Panda under an unknown constant
//! external torque; the generated computed-torque law (the same feedback without the observer)
//! for contrast.

use armgen_runtime::compare::{max_abs_of, nan_max};
use armgen_runtime::control::Controller;
use buildrs_demo::panda::{Panda, DOF};
use buildrs_demo::panda_control::{ct::Ct, hofa::Hofa};
use buildrs_demo::{track, State, PANDA_READY};

const AMPLITUDE: f64 = 0.2; // rad
const OMEGA: f64 = 2.0 * std::f64::consts::PI * 0.25; // rad/s
/// External joint torque (N m), inside the torque limits (87 N m joints 1-4, 12 N m 5-7).
const D: [f64; DOF] = [5.0, -8.0, 4.0, 6.0, 1.0, -1.0, 0.5];

fn reference(t: f64) -> [[f64; DOF]; 3] {
    let phase = |i: usize| OMEGA * t + i as f64;
    [
        core::array::from_fn(|i| PANDA_READY[i] + AMPLITUDE * phase(i).sin()),
        core::array::from_fn(|i| AMPLITUDE * OMEGA * phase(i).cos()),
        core::array::from_fn(|i| -AMPLITUDE * OMEGA * OMEGA * phase(i).sin()),
    ]
}

fn on_reference() -> State<DOF> {
    let [q, qd, _] = reference(0.0);
    State { q, qd }
}

/// Runs controller `C` for `seconds`; returns the largest tracking error over the last second
/// and the final disturbance estimate.
fn run<C: Controller<DOF>>(seconds: f64) -> (f64, [f64; DOF]) {
    let steps = (seconds / C::DT).round() as usize;
    let mut late_error = 0.0f64;
    let (_, state) = track::<Panda, C, DOF>(on_reference(), steps, reference, &D, |k, t, s, _, _, status| {
        assert!(status.is_ok(), "{} step {k}: status {status:?}", C::NAME);
        if t >= seconds - 1.0 {
            let [q_ref, ..] = reference(t);
            late_error = nan_max(late_error, max_abs_of((0..DOF).map(|i| s.q[i] - q_ref[i])));
        }
    });
    (late_error, C::disturbance_estimate(&state))
}

#[test]
fn hofa_observer_estimates_the_disturbance_and_the_arm_tracks() {
    let (error, d_hat) = run::<Hofa>(6.0);
    let estimate_error = max_abs_of((0..DOF).map(|i| d_hat[i] - D[i]));
    println!("hofa: max |q - q_ref| over the last second {error:.2e} rad, max |d_hat - d| {estimate_error:.2e} N m");
    assert!(estimate_error < 2e-2, "d_hat = {d_hat:?}, d = {D:?}");
    assert!(error < 5e-4, "tracking error {error:e} rad");
}

#[test]
fn without_the_observer_the_disturbance_leaves_a_tracking_error() {
    // Computed torque is HOFA's feedback without d_hat: the closed loop is ë + 30 ė + 200 e =
    // M(q)⁻¹ d, so the error settles near M⁻¹ d / 200, far above HOFA's.
    let (ct_error, ct_d_hat) = run::<Ct>(6.0);
    let (hofa_error, _) = run::<Hofa>(6.0);
    println!("ct: max |q - q_ref| over the last second {ct_error:.2e} rad (hofa {hofa_error:.2e} rad)");
    assert_eq!(ct_d_hat, [0.0; DOF], "computed torque has no observer");
    assert!(ct_error > 1e-3, "{ct_error:e}");
    assert!(ct_error > 100.0 * hofa_error, "ct {ct_error:e} vs hofa {hofa_error:e}");
}
