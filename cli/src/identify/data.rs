//! The measurement CSV of `armgen identify` and the zero-phase differentiation of q.
//!
//! Format: a header row, then one sample per row, comma-separated; lines that are empty or start
//! with `#` are skipped. Columns by name: `t` (s), and for every moving joint of the robot
//! `q_<joint>` and `tau_<joint>` (units of the robot file: rad or m, N m or N), optionally
//! `qd_<joint>` and `qdd_<joint>`; other columns are ignored (and listed). Time must increase
//! strictly.
//!
//! A byte-order mark before the header is skipped. Bounds: the file is read only if it is a
//! regular file of at most [`MAX_BYTES`], and holds at most [`MAX_SAMPLES`] rows; a value of a
//! used column above [`MAX_MAGNITUDE`] in magnitude is refused (a unit or logging error, and it
//! would overflow the regressor), as is a torque column that is zero in every row.
//!
//! **NaN policy: refuse.** A field that is empty, `nan` or infinite is an error naming the first
//! such row and column and the number of rows that have one; the fix is to drop or interpolate
//! them (skipping would make the differentiation below mix samples across the gap).
//!
//! **Missing velocities or accelerations** are computed from q: q is low-pass filtered with a
//! 2nd-order Butterworth filter at `--cutoff` Hz run forward and then backward (zero phase: no
//! lag; the two passes square the magnitude response, −6 dB at the cut-off), then differentiated by
//! central differences: q̇ from the filtered q, q̈ from that q̇. Each log is filtered on its own,
//! extended at both ends by two periods of the cut-off: its reflection about a quadratic fitted
//! to its first (last) quarter period, so that a log starting or ending in motion (one cut from a
//! longer run) keeps its level, slope and curvature through the filter's start-up, and the
//! differences are central at its ends too (taken on the extension). Then τ is filtered with the same filter too, so that torques and
//! the regressor built from the filtered signals see the same filter. Filtering needs a uniform
//! time step (within 5%). Given columns are used as they are and nothing is filtered when every
//! joint has both `qd_` and `qdd_`.

use armgen::error::{Error, Location};
use std::collections::HashMap;
use std::path::Path;

/// Largest identification log read (64 MiB): a 6-joint log with q, q̇, q̈ and τ at 1 kHz holds
/// minutes of motion in it.
pub const MAX_BYTES: u64 = 64 << 20;
/// Most samples (rows) of a log: the base regressor of every sample is kept for the fit
/// (DOF × base parameters numbers each).
pub const MAX_SAMPLES: usize = 200_000;
/// Fewest rows of one log (central differences need three).
pub const MIN_ROWS: usize = 3;
/// Largest magnitude accepted in a used column (q, q̇, q̈, τ, t).
pub const MAX_MAGNITUDE: f64 = 1e10;

/// Reads the log at `path` for [`parse`]: a regular file of at most [`MAX_BYTES`], UTF-8.
pub fn read(path: &Path) -> anyhow::Result<String> {
    let bytes = armgen::files::read_regular(
        path,
        "identification log",
        MAX_BYTES,
        "give a shorter log (resample it, or cut it to the excitation), at most 64 MiB",
    )?;
    String::from_utf8(bytes).map_err(|e| {
        err(
            path,
            None,
            "text",
            format!("not UTF-8 text: byte {} is not valid UTF-8", e.utf8_error().valid_up_to()),
            "save the log as UTF-8 (or plain ASCII) CSV",
        )
    })
}

/// Samples read from the CSV (per joint in the robot's joint order).
#[derive(Clone, Debug)]
pub struct Data {
    /// Times (s).
    pub t: Vec<f64>,
    /// Per sample q.
    pub q: Vec<Vec<f64>>,
    /// Per sample q̇.
    pub qd: Vec<Vec<f64>>,
    /// Per sample q̈.
    pub qdd: Vec<Vec<f64>>,
    /// Per sample τ.
    pub tau: Vec<Vec<f64>>,
    /// What was computed and filtered, for the report.
    pub notes: Vec<String>,
    /// The line of the file each sample is on.
    pub lines: Vec<usize>,
    /// The used columns (`t`, then per joint `q_`, `tau_` and whichever of `qd_`, `qdd_` are
    /// given), sorted: logs fitted together must agree on them.
    pub used: Vec<String>,
    /// Whether q and τ were filtered (some q̇ or q̈ not given).
    pub filtered: bool,
}

fn err(
    path: &Path,
    line: Option<usize>,
    element: impl Into<String>,
    problem: impl Into<String>,
    fix: impl Into<String>,
) -> anyhow::Error {
    Error::robot(path, element, problem, fix).at(line.map(|l| Location { line: l as u32, column: 1 })).into()
}

/// Parses the CSV text of `path` for the joints `joints`; `min_samples` is the fewest rows the fit
/// needs; `cutoff` the filter's cut-off (Hz) where derivatives are computed.
pub fn parse(path: &Path, text: &str, joints: &[String], min_samples: usize, cutoff: f64) -> anyhow::Result<Data> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut lines = text.lines().enumerate().map(|(i, l)| (i + 1, l.trim_end_matches('\r'))).filter(|(_, l)| {
        let t = l.trim();
        !t.is_empty() && !t.starts_with('#')
    });
    let Some((hline, header)) = lines.next() else {
        return Err(err(
            path,
            None,
            "header",
            "the file has no header row",
            "start with a row such as t,q_joint1,tau_joint1,…",
        ));
    };
    let names: Vec<String> = header.split(',').map(|s| s.trim().trim_matches('"').to_string()).collect();
    let mut col: HashMap<&str, usize> = HashMap::new();
    for (i, n) in names.iter().enumerate() {
        if col.insert(n.as_str(), i).is_some() {
            return Err(err(
                path,
                Some(hline),
                format!("column \"{n}\""),
                "the column appears twice in the header",
                "keep one",
            ));
        }
    }
    let mut missing = Vec::new();
    if !col.contains_key("t") {
        missing.push("t".to_string());
    }
    for j in joints {
        for p in ["q", "tau"] {
            let c = format!("{p}_{j}");
            if !col.contains_key(c.as_str()) {
                missing.push(c);
            }
        }
    }
    if !missing.is_empty() {
        return Err(err(
            path,
            Some(hline),
            "header",
            format!("missing column(s) {}", missing.join(", ")),
            format!(
                "the robot's moving joints are {}; give t and, per joint, q_<joint> and tau_<joint> (qd_<joint>, qdd_<joint> optional)",
                joints.join(", ")
            ),
        ));
    }
    let idx = |p: &str, j: &str| col.get(format!("{p}_{j}").as_str()).copied();
    let qd_cols: Vec<Option<usize>> = joints.iter().map(|j| idx("qd", j)).collect();
    let qdd_cols: Vec<Option<usize>> = joints.iter().map(|j| idx("qdd", j)).collect();
    let mut known: Vec<usize> = vec![col["t"]];
    for j in joints {
        for p in ["q", "tau", "qd", "qdd"] {
            known.extend(idx(p, j));
        }
    }
    let mut used: Vec<String> = known.iter().map(|&i| names[i].clone()).collect();
    used.sort();
    let ignored: Vec<&str> =
        names.iter().enumerate().filter(|(i, _)| !known.contains(i)).map(|(_, n)| n.as_str()).collect();
    let mut notes = Vec::new();
    if !ignored.is_empty() {
        notes.push(format!("ignored columns: {}", ignored.join(", ")));
    }
    // Rows.
    let n = joints.len();
    let mut rows: Vec<(usize, Vec<f64>)> = Vec::new();
    let mut bad: Option<(usize, String)> = None;
    let mut bad_rows = 0usize;
    for (line, l) in lines {
        if rows.len() >= MAX_SAMPLES {
            return Err(err(
                path,
                Some(line),
                format!("row {line}"),
                format!("more than {MAX_SAMPLES} samples (the fit keeps every sample's regressor in memory)"),
                format!("give at most {MAX_SAMPLES} rows: resample the log or cut it to the excitation"),
            ));
        }
        let fields: Vec<&str> = l.split(',').collect();
        if fields.len() != names.len() {
            return Err(err(
                path,
                Some(line),
                format!("row {line}"),
                format!("{} fields, the header has {}", fields.len(), names.len()),
                "give every row one value per header column",
            ));
        }
        let mut vals = Vec::with_capacity(fields.len());
        let mut row_bad = false;
        for (c, f) in fields.iter().enumerate() {
            let f = f.trim();
            let v = if f.is_empty() {
                f64::NAN
            } else {
                f.parse::<f64>().map_err(|_| {
                    err(
                        path,
                        Some(line),
                        format!("row {line}, column \"{}\"", names[c]),
                        format!("\"{f}\" is not a number"),
                        "write a decimal number",
                    )
                })?
            };
            if v.abs() > MAX_MAGNITUDE && v.is_finite() && known.contains(&c) {
                return Err(err(
                    path,
                    Some(line),
                    format!("row {line}, column \"{}\"", names[c]),
                    format!("{v:e} is larger in magnitude than {MAX_MAGNITUDE:e}"),
                    "check the units and the logging of that column (SI units: rad, m, s, N m, N)",
                ));
            }
            if !v.is_finite() && known.contains(&c) {
                row_bad = true;
                if bad.is_none() {
                    bad = Some((line, names[c].clone()));
                }
            }
            vals.push(v);
        }
        if row_bad {
            bad_rows += 1;
        }
        rows.push((line, vals));
    }
    if let Some((line, c)) = bad {
        return Err(err(
            path,
            Some(line),
            format!("row {line}, column \"{c}\""),
            format!(
                "empty, NaN or infinite value ({bad_rows} row(s) of {} have one; such rows are refused, not skipped)",
                rows.len()
            ),
            "drop or interpolate those rows before identifying",
        ));
    }
    if rows.len() < MIN_ROWS {
        return Err(err(
            path,
            None,
            "samples",
            format!(
                "{} sample(s); every log needs at least {MIN_ROWS} rows (the differences and the filter work within one log)",
                rows.len()
            ),
            "log a longer excitation (armgen excite), or leave this log out",
        ));
    }
    if rows.len() < min_samples {
        return Err(err(
            path,
            None,
            "samples",
            format!(
                "{} samples, too few for the fit (at least {min_samples} are needed for its parameters)",
                rows.len()
            ),
            "log a longer excitation (armgen excite) or sample faster",
        ));
    }
    let tc = col["t"];
    for w in rows.windows(2) {
        if w[1].1[tc].partial_cmp(&w[0].1[tc]) != Some(std::cmp::Ordering::Greater) {
            return Err(err(
                path,
                Some(w[1].0),
                format!("row {}, column \"t\"", w[1].0),
                format!("time {} does not increase (previous row: {})", w[1].1[tc], w[0].1[tc]),
                "sort the samples by time and remove duplicates",
            ));
        }
    }
    for j in joints {
        let c = col[format!("tau_{j}").as_str()];
        if rows.iter().all(|r| r.1[c] == 0.0) {
            return Err(err(
                path,
                None,
                format!("column \"tau_{j}\""),
                "the torque is zero in every row: there is nothing to fit the parameters to",
                "log the measured joint torques (or motor currents times the torque constant) in that column",
            ));
        }
    }
    let t: Vec<f64> = rows.iter().map(|r| r.1[tc]).collect();
    let get = |c: usize| rows.iter().map(|r| r.1[c]).collect::<Vec<f64>>();
    let mut q: Vec<Vec<f64>> = (0..n).map(|j| get(col[format!("q_{}", joints[j]).as_str()])).collect();
    let mut tau: Vec<Vec<f64>> = (0..n).map(|j| get(col[format!("tau_{}", joints[j]).as_str()])).collect();
    let given = qd_cols.iter().chain(&qdd_cols).all(Option::is_some);
    let (qd, qdd): (Vec<Vec<f64>>, Vec<Vec<f64>>) = if given {
        (
            (0..n).map(|j| get(qd_cols[j].unwrap_or(0))).collect(),
            (0..n).map(|j| get(qdd_cols[j].unwrap_or(0))).collect(),
        )
    } else {
        let dt = (t[t.len() - 1] - t[0]) / (t.len() - 1) as f64;
        if let Some(w) = t.windows(2).position(|w| ((w[1] - w[0]) - dt).abs() > 0.05 * dt) {
            return Err(err(
                path,
                Some(rows[w + 1].0),
                format!("row {}, column \"t\"", rows[w + 1].0),
                format!(
                    "time step {} s differs from the mean {dt} s by more than 5%; computing the missing velocities or accelerations needs a uniform step",
                    t[w + 1] - t[w]
                ),
                "resample the log to a uniform time step, or give qd_ and qdd_ columns for every joint",
            ));
        }
        let nyquist = 0.5 / dt;
        if !(cutoff > 0.0 && cutoff < 0.9 * nyquist) {
            return Err(Error::Option {
                option: "--cutoff".into(),
                problem: format!("{cutoff} Hz is not between 0 and 90% of the Nyquist frequency ({nyquist} Hz)"),
                fix: "choose a cut-off a few times the highest frequency of the motion".into(),
            }
            .into());
        }
        let lp = Butterworth::new(cutoff * dt);
        let mut qd = Vec::new();
        let mut qdd = Vec::new();
        let len = t.len();
        for j in 0..n {
            // Differences on the extended filtered q: central ones at the log's own ends too.
            let (qf, pad) = lp.filtfilt_extended(&q[j]);
            let crop = |v: &[f64]| v[pad..pad + len].to_vec();
            q[j] = crop(&qf);
            let vf = diff(&qf, dt);
            let v = match qd_cols[j] {
                Some(c) => get(c),
                None => crop(&vf),
            };
            let a = match (qdd_cols[j], qd_cols[j]) {
                (Some(c), _) => get(c),
                (None, Some(_)) => diff(&v, dt),
                (None, None) => crop(&diff(&vf, dt)),
            };
            qd.push(v);
            qdd.push(a);
            tau[j] = lp.filtfilt(&tau[j]);
        }
        notes.push(format!(
            "velocities/accelerations not given for every joint: q and tau low-pass filtered (2nd-order Butterworth at {cutoff} Hz, forward-backward), missing ones by central differences"
        ));
        (qd, qdd)
    };
    let tr = |v: &Vec<Vec<f64>>| (0..t.len()).map(|i| (0..n).map(|j| v[j][i]).collect()).collect::<Vec<Vec<f64>>>();
    let lines = rows.iter().map(|r| r.0).collect();
    Ok(Data { q: tr(&q), qd: tr(&qd), qdd: tr(&qdd), tau: tr(&tau), t, notes, lines, used, filtered: !given })
}

/// Central differences (one-sided at the ends) of uniformly sampled `x`.
pub fn diff(x: &[f64], dt: f64) -> Vec<f64> {
    let n = x.len();
    (0..n)
        .map(|i| match i {
            0 => (x[1] - x[0]) / dt,
            i if i == n - 1 => (x[n - 1] - x[n - 2]) / dt,
            i => (x[i + 1] - x[i - 1]) / (2.0 * dt),
        })
        .collect()
}

/// The `pad` samples before `x[0]` (nearest first): `x` reflected about the quadratic p fitted by
/// least squares to its first `pad + 1` samples (at most), `p(−k) − (x[k] − p(k))`; a line
/// through x[0] where there are too few samples for a quadratic.
fn reflection(x: &[f64], pad: usize, window: usize) -> Vec<f64> {
    let w = window.min(x.len());
    if w < 4 {
        return (1..=pad).map(|k| 2.0 * x[0] - x[k.min(x.len() - 1)]).collect();
    }
    // Least squares on u = k / w (conditioning) of p(u) = c0 + c1 u + c2 u².
    let mut a = nalgebra::Matrix3::<f64>::zeros();
    let mut b = nalgebra::Vector3::<f64>::zeros();
    for (k, &v) in x.iter().take(w).enumerate() {
        let u = k as f64 / w as f64;
        let phi = nalgebra::Vector3::new(1.0, u, u * u);
        a += phi * phi.transpose();
        b += phi * v;
    }
    let Some(c) = a.cholesky().map(|ch| ch.solve(&b)) else {
        return (1..=pad).map(|k| 2.0 * x[0] - x[k.min(x.len() - 1)]).collect();
    };
    let p = |k: f64| {
        let u = k / w as f64;
        c[0] + c[1] * u + c[2] * u * u
    };
    (1..=pad)
        .map(|k| {
            let kk = k.min(x.len() - 1);
            p(-(k as f64)) - (x[kk] - p(kk as f64))
        })
        .collect()
}

/// A 2nd-order Butterworth low-pass biquad (bilinear transform, pre-warped).
#[derive(Clone, Copy, Debug)]
pub struct Butterworth {
    b: [f64; 3],
    a: [f64; 2],
    /// Samples of odd extension at each end for [`Butterworth::filtfilt`]: two periods of the
    /// cut-off (the filter's start-up has died out by then).
    pad: usize,
    /// Samples the reflection's quadratic is fitted to: a quarter period of the cut-off (the
    /// curvature at the end, not an average over the pad).
    window: usize,
}

impl Butterworth {
    /// The filter of cut-off `fc_over_fs` = cut-off / sample rate (0 < · < 0.5).
    pub fn new(fc_over_fs: f64) -> Self {
        let k = (std::f64::consts::PI * fc_over_fs).tan();
        let s2 = std::f64::consts::SQRT_2;
        let norm = 1.0 / (1.0 + s2 * k + k * k);
        let b0 = k * k * norm;
        let pad = (2.0 / fc_over_fs).ceil();
        let pad = if pad.is_finite() && pad > 0.0 { pad.min(1e6) as usize } else { 0 };
        let window = (0.25 / fc_over_fs).ceil();
        let window = if window.is_finite() && window > 0.0 { (window.min(1e6) as usize).max(5) } else { 5 };
        Butterworth {
            b: [b0, 2.0 * b0, b0],
            a: [2.0 * (k * k - 1.0) * norm, (1.0 - s2 * k + k * k) * norm],
            pad,
            window,
        }
    }

    /// One pass (direct form II transposed), started in the steady state of `x[0]`.
    pub fn pass(&self, x: &[f64]) -> Vec<f64> {
        let [b0, b1, b2] = self.b;
        let [a1, a2] = self.a;
        let x0 = x.first().copied().unwrap_or(0.0);
        let mut z2 = (b2 - a2) * x0;
        let mut z1 = (b1 - a1) * x0 + z2;
        x.iter()
            .map(|&v| {
                let y = b0 * v + z1;
                z1 = b1 * v - a1 * y + z2;
                z2 = b2 * v - a2 * y;
                y
            })
            .collect()
    }

    /// Forward then backward: zero phase. The signal is extended at both ends by its reflection
    /// about a quadratic fitted (least squares) to its first and last [`Butterworth`] pad
    /// samples, `p(−k) − (x[k] − p(k))`: a log starting or ending in motion keeps its level,
    /// slope and curvature through the filter's start-up (an odd reflection, as scipy's
    /// `filtfilt`, keeps level and slope only, and flips the acceleration at the ends).
    pub fn filtfilt(&self, x: &[f64]) -> Vec<f64> {
        let (y, pad) = self.filtfilt_extended(x);
        y[pad..pad + x.len()].to_vec()
    }

    /// [`Butterworth::filtfilt`] with the extensions kept: the filtered extended signal and the
    /// number of samples before `x[0]` (as many after its end).
    pub fn filtfilt_extended(&self, x: &[f64]) -> (Vec<f64>, usize) {
        let n = x.len();
        if n == 0 {
            return (Vec::new(), 0);
        }
        let pad = self.pad.min(n - 1);
        let mut ext = Vec::with_capacity(n + 2 * pad);
        let head = reflection(x, pad, self.window);
        ext.extend(head.iter().rev());
        ext.extend_from_slice(x);
        let rev: Vec<f64> = x.iter().rev().copied().collect();
        ext.extend(reflection(&rev, pad, self.window));
        let mut y = self.pass(&ext);
        y.reverse();
        let mut y = self.pass(&y);
        y.reverse();
        (y, pad)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn butterworth_passes_dc_and_slow_sines_without_lag_and_damps_fast_ones() {
        let dt = 1e-3;
        let lp = Butterworth::new(5.0 * dt);
        let n = 4000;
        let slow: Vec<f64> = (0..n).map(|i| (2.0 * std::f64::consts::PI * 0.5 * i as f64 * dt).sin()).collect();
        let fast: Vec<f64> = (0..n).map(|i| (2.0 * std::f64::consts::PI * 100.0 * i as f64 * dt).sin()).collect();
        let ys = lp.filtfilt(&slow);
        let yf = lp.filtfilt(&fast);
        // Interior (away from the ends): the slow sine is kept in phase, the fast one is gone.
        let worst_slow = armgen_runtime::compare::max_abs_of((500..3500).map(|i| ys[i] - slow[i]));
        let worst_fast = armgen_runtime::compare::max_abs_of((500..3500).map(|i| yf[i]));
        assert!(worst_slow < 2e-3, "slow sine changed by {worst_slow}");
        assert!(worst_fast < 1e-3, "fast sine kept {worst_fast}");
        let dc = lp.filtfilt(&[2.5; 100]);
        assert!(dc.iter().all(|v| (v - 2.5).abs() < 1e-12));
    }

    #[test]
    fn filtfilt_keeps_level_slope_and_curvature_of_a_log_cut_mid_motion() {
        // A slow sine cut where it moves fast (phase 1 rad at both ends of 2 s): the ends of the
        // filtered signal and its central differences on the extension follow the sine.
        let dt = 1e-3;
        let w = 2.0 * std::f64::consts::PI * 0.5;
        let x: Vec<f64> = (0..2000).map(|i| (w * i as f64 * dt + 1.0).sin()).collect();
        let lp = Butterworth::new(5.0 * dt);
        let (y, pad) = lp.filtfilt_extended(&x);
        let v = diff(&y, dt);
        let a = diff(&v, dt);
        let ends = (0..50).chain(1950..2000);
        let worst_q = armgen_runtime::compare::max_abs_of(ends.clone().map(|i| y[pad + i] - x[i]));
        let worst_v = armgen_runtime::compare::max_abs_of(
            ends.clone().map(|i| (v[pad + i] - w * (w * i as f64 * dt + 1.0).cos()) / w),
        );
        let worst_a = armgen_runtime::compare::max_abs_of(
            ends.map(|i| (a[pad + i] + w * w * (w * i as f64 * dt + 1.0).sin()) / (w * w)),
        );
        assert!(worst_q < 2e-3, "q at the ends off by {worst_q}");
        assert!(worst_v < 1e-2, "q̇ at the ends off by {worst_v} of its amplitude");
        assert!(worst_a < 6e-2, "q̈ at the ends off by {worst_a} of its amplitude");
        assert_eq!(lp.filtfilt(&x), y[pad..pad + x.len()].to_vec());
    }
}
