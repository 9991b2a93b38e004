//! Writers of `armgen simulate`: the CSV of every time series, the Markdown table, the plots
//! (SVG and PNG, plotters).

use super::{Law, Metrics, Trace};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The CSV of all traces: one row per law and sample; `u_c`, `u_f` are empty for laws that do
/// not split their torque.
pub fn csv(traces: &[Trace]) -> String {
    let n = traces.iter().flat_map(|t| t.samples.first()).next().map_or(0, |s| s.q.len());
    let mut out = String::from("controller,t");
    for col in ["q", "q_ref", "e", "d", "d_hat", "u_f", "u_c", "u"] {
        for i in 1..=n {
            let _ = write!(out, ",{col}{i}");
        }
    }
    out.push('\n');
    let none = vec![f64::NAN; n];
    for tr in traces {
        for s in &tr.samples {
            let _ = write!(out, "{},{}", tr.law.id(), s.t);
            for (v, present) in [
                (&s.q, true),
                (&s.q_ref, true),
                (&s.e, true),
                (&s.d, true),
                (&s.d_hat, true),
                (s.u_f.as_ref().unwrap_or(&none), s.u_f.is_some()),
                (s.u_c.as_ref().unwrap_or(&none), s.u_c.is_some()),
                (&s.u, true),
            ] {
                for x in v {
                    if present {
                        let _ = write!(out, ",{x:e}");
                    } else {
                        out.push(',');
                    }
                }
            }
            out.push('\n');
        }
    }
    out
}

/// A number for JSON (`null` when not finite).
fn jnum(x: f64) -> serde_json::Value {
    serde_json::Number::from_f64(x).map_or(serde_json::Value::Null, serde_json::Value::Number)
}

/// `simulate.json`: one object per controller with `controller`, `rms_error`,
/// `rms_error_after_1s`, `max_error_after_1s` (rad, of ‖e‖), `settling_s` (the slowest joint's
/// 2% settling time, `null` if one did not settle), `settling_s_per_joint`, `peak_torque` (N m),
/// `peak_velocity_per_joint` (rad/s or m/s),
/// `diverged` (bool) and `diverged_at_s` (`null` unless diverged).
pub fn json(metrics: &[Metrics]) -> String {
    let rows: Vec<serde_json::Value> = metrics
        .iter()
        .map(|m| {
            serde_json::json!({
                "controller": m.law.id(),
                "rms_error": jnum(m.rms_e),
                "rms_error_after_1s": jnum(m.rms_e_1s),
                "max_error_after_1s": jnum(m.max_e_1s),
                "settling_s": m.settling_all().map_or(serde_json::Value::Null, jnum),
                "settling_s_per_joint": m.settling.iter().map(|s| s.map_or(serde_json::Value::Null, jnum)).collect::<Vec<_>>(),
                "peak_torque": jnum(m.peak_u),
                "peak_velocity_per_joint": m.peak_qd.iter().map(|v| jnum(*v)).collect::<Vec<_>>(),
                "diverged": m.diverged.is_some(),
                "diverged_at_s": m.diverged.map_or(serde_json::Value::Null, jnum),
            })
        })
        .collect();
    let mut text = serde_json::to_string_pretty(&serde_json::Value::Array(rows)).unwrap_or_default();
    text.push('\n');
    text
}

/// `x` as `{:.3e}`, or `n/a` when it is not a number (a "t ≥ 1 s" column of a shorter run).
fn e3(x: f64) -> String {
    if x.is_finite() {
        format!("{x:.3e}")
    } else {
        "n/a".into()
    }
}

fn fmt_opt(x: Option<f64>, digits: usize) -> String {
    x.map_or_else(|| "not settled".to_string(), |v| format!("{v:.digits$}"))
}

/// The Markdown comparison table (settling times in s, errors in rad, torques in N m); a
/// diverged run's row says when it diverged.
pub fn table(metrics: &[Metrics], duration: f64, dt: f64) -> String {
    let n = metrics.first().map_or(0, |m| m.settling.len());
    let mut out = format!(
        "| controller | RMS ‖e‖ | max ‖e‖ | RMS ‖e‖ t≥1 s | max ‖e‖ t≥1 s | 2% settling J1–J{n} (s) | peak \\|u\\| (N m) | RMS ‖d−d̂‖ t≥1 s (N m) |\n\
         |---|---:|---:|---:|---:|---|---:|---:|\n",
    );
    for m in metrics {
        if let Some(t) = m.diverged {
            let _ = writeln!(out, "| {} | diverged at t = {t:.3} s | | | | | | |", m.law.label());
            continue;
        }
        let settle: Vec<String> = m.settling.iter().map(|s| fmt_opt(*s, 3)).collect();
        let _ = writeln!(
            out,
            "| {} | {} | {} | {} | {} | {} | {:.1} | {} |",
            m.law.label(),
            e3(m.rms_e),
            e3(m.max_e),
            e3(m.rms_e_1s),
            e3(m.max_e_1s),
            settle.join(" / "),
            m.peak_u,
            m.rms_obs_1s.map_or_else(|| "—".to_string(), e3),
        );
    }
    let _ = write!(
        out,
        "\n‖e‖: Euclidean norm of the {n} joint errors (rad) at each {dt} s sample, over {duration} s. \
         Settling: first time after which |e_i| stays within 2% of |e_i(0)| until the end of the run.\n"
    );
    if duration < 1.0 {
        let _ = writeln!(out, "The t≥1 s columns are n/a (null in simulate.json): the run is shorter than 1 s.");
    }
    out
}

/// The scenario table: per scenario and controller, RMS ‖e‖ after 1 s, the slowest joint's 2%
/// settling time and the peak |u| (or when it diverged).
pub fn scenario_table(rows: &[(String, Vec<Metrics>)]) -> String {
    let mut out = String::from(
        "| scenario | controller | RMS ‖e‖ t≥1 s (rad) | settling, slowest joint (s) | peak \\|u\\| (N m) |\n|---|---|---:|---:|---:|\n",
    );
    for (name, ms) in rows {
        for m in ms {
            if let Some(t) = m.diverged {
                let _ = writeln!(out, "| {name} | {} | diverged at t = {t:.3} s | | |", m.law.label());
            } else {
                let _ = writeln!(
                    out,
                    "| {name} | {} | {} | {} | {:.1} |",
                    m.law.label(),
                    e3(m.rms_e_1s),
                    fmt_opt(m.settling_all(), 3),
                    m.peak_u
                );
            }
        }
    }
    out.push_str(
        "\nSettling: the last joint to stay within 2% of its initial error (\"not settled\": a joint never does \
         within the run, e.g. under a persistent disturbance).\n",
    );
    out
}

/// `scenarios.json`: one object per scenario, `{"scenario", "results": [simulate.json rows]}`.
pub fn scenario_json(rows: &[(String, Vec<Metrics>)]) -> String {
    let v: Vec<serde_json::Value> = rows
        .iter()
        .map(|(name, ms)| {
            let results: serde_json::Value = serde_json::from_str(&json(ms)).unwrap_or(serde_json::Value::Null);
            serde_json::json!({ "scenario": name, "results": results })
        })
        .collect();
    let mut text = serde_json::to_string_pretty(&serde_json::Value::Array(v)).unwrap_or_default();
    text.push('\n');
    text
}

/// One line of a panel.
pub(crate) struct Line {
    pub(crate) name: String,
    pub(crate) color: RGBColor,
    pub(crate) points: Vec<(f64, f64)>,
}

/// One chart of a figure (x is time in s).
pub(crate) struct Panel {
    pub(crate) title: String,
    pub(crate) y_label: String,
    pub(crate) lines: Vec<Line>,
}

/// The colour of a law: its position in the registry picks one of the palette's.
fn color(law: Law) -> RGBColor {
    const PALETTE: [RGBColor; 6] = [
        RGBColor(214, 39, 40),
        RGBColor(44, 160, 44),
        RGBColor(31, 119, 180),
        RGBColor(255, 127, 14),
        RGBColor(140, 86, 75),
        RGBColor(23, 190, 207),
    ];
    PALETTE[law.index() % PALETTE.len()]
}

const GREY: RGBColor = RGBColor(90, 90, 90);
const PURPLE: RGBColor = RGBColor(148, 103, 189);

/// Draws `panels` in two columns under `title`; non-finite points are left out.
pub(crate) fn draw_panels<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    title: &str,
    panels: &[Panel],
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
    root.fill(&WHITE).map_err(e)?;
    let root = root.titled(title, ("sans-serif", 24)).map_err(e)?;
    let cols = if panels.len() > 1 { 2 } else { 1 };
    let rows = panels.len().div_ceil(cols);
    let areas = root.split_evenly((rows, cols));
    for (panel, area) in panels.iter().zip(areas) {
        let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
        for l in &panel.lines {
            for &(x, y) in &l.points {
                if y.is_finite() {
                    x0 = x0.min(x);
                    x1 = x1.max(x);
                    y0 = y0.min(y);
                    y1 = y1.max(y);
                }
            }
        }
        if x0 > x1 {
            continue;
        }
        let pad = ((y1 - y0) * 0.05).max(1e-12);
        let mut chart = ChartBuilder::on(&area)
            .caption(&panel.title, ("sans-serif", 16))
            .margin(8)
            .x_label_area_size(30)
            .y_label_area_size(60)
            .build_cartesian_2d(x0..x1, (y0 - pad)..(y1 + pad))
            .map_err(e)?;
        chart
            .configure_mesh()
            .x_desc("t (s)")
            .y_desc(panel.y_label.as_str())
            .label_style(("sans-serif", 12))
            .draw()
            .map_err(e)?;
        for l in &panel.lines {
            let c = l.color;
            chart
                .draw_series(LineSeries::new(l.points.iter().copied().filter(|p| p.1.is_finite()), c.stroke_width(1)))
                .map_err(e)?
                .label(l.name.as_str())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], c.stroke_width(2)));
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font(("sans-serif", 11))
            .draw()
            .map_err(e)?;
    }
    root.present().map_err(e)
}

fn series(tr: &Trace, f: impl Fn(&super::Sample) -> f64) -> Vec<(f64, f64)> {
    tr.samples.iter().map(|s| (s.t, f(s))).collect()
}

fn figures(traces: &[Trace]) -> Vec<(&'static str, String, Vec<Panel>)> {
    let mut figs = Vec::new();
    let dof = traces.iter().flat_map(|t| t.samples.first()).next().map_or(0, |s| s.q.len());
    let joint_fig = |title: &str, y: &str, f: &dyn Fn(&super::Sample, usize) -> f64, with_ref: bool| {
        (0..dof)
            .map(|i| {
                let mut lines: Vec<Line> = traces
                    .iter()
                    .map(|tr| Line {
                        name: tr.law.label().into(),
                        color: color(tr.law),
                        points: series(tr, |s| f(s, i)),
                    })
                    .collect();
                if with_ref {
                    if let Some(tr) = traces.first() {
                        lines
                            .insert(0, Line { name: "q_ref".into(), color: BLACK, points: series(tr, |s| s.q_ref[i]) });
                    }
                }
                Panel { title: format!("{title}, joint {}", i + 1), y_label: y.into(), lines }
            })
            .collect::<Vec<_>>()
    };
    figs.push(("tracking", "Tracking q_i(t) vs q_ref".to_string(), joint_fig("q", "rad", &|s, i| s.q[i], true)));
    figs.push((
        "error",
        "Tracking error e_i = q_i - q_ref,i".to_string(),
        joint_fig("e", "rad", &|s, i| s.e[i], false),
    ));
    figs.push((
        "error-norm",
        "Tracking error norm, all controllers".to_string(),
        vec![Panel {
            title: "log10 ||e(t)||".into(),
            y_label: "log10 rad".into(),
            lines: traces
                .iter()
                .map(|tr| Line {
                    name: tr.law.label().into(),
                    color: color(tr.law),
                    points: series(tr, |s| super::norm(&s.e).max(1e-16).log10()),
                })
                .collect(),
        }],
    ));
    if let Some(h) = traces.iter().find(|t| t.estimates) {
        let per_joint = |f: &dyn Fn(usize) -> Vec<Line>, title: &str, y: &str| {
            (0..dof)
                .map(|i| Panel { title: format!("{title}, joint {}", i + 1), y_label: y.into(), lines: f(i) })
                .collect::<Vec<_>>()
        };
        figs.push((
            "disturbance",
            "HOFA+NDO: disturbance d and its estimate".to_string(),
            per_joint(
                &|i| {
                    vec![
                        Line { name: "d".into(), color: BLACK, points: series(h, |s| s.d[i]) },
                        Line { name: "d_hat".into(), color: color(h.law), points: series(h, |s| s.d_hat[i]) },
                    ]
                },
                "d",
                "N m",
            ),
        ));
        figs.push((
            "observer-error",
            "HOFA+NDO: estimate error d - d_hat".to_string(),
            per_joint(
                &|i| {
                    vec![Line {
                        name: "d - d_hat".into(),
                        color: color(h.law),
                        points: series(h, |s| s.d[i] - s.d_hat[i]),
                    }]
                },
                "d - d_hat",
                "N m",
            ),
        ));
        figs.push((
            "torques",
            "HOFA+NDO: torques u_f (feedback), u_c (compensation), u = u_f + u_c".to_string(),
            per_joint(
                &|i| {
                    vec![
                        Line {
                            name: "u_f".into(),
                            color: PURPLE,
                            points: series(h, |s| s.u_f.as_ref().map_or(f64::NAN, |v| v[i])),
                        },
                        Line {
                            name: "u_c".into(),
                            color: GREY,
                            points: series(h, |s| s.u_c.as_ref().map_or(f64::NAN, |v| v[i])),
                        },
                        Line { name: "u".into(), color: color(h.law), points: series(h, |s| s.u[i]) },
                    ]
                },
                "u",
                "N m",
            ),
        ));
    }
    figs
}

/// Registers a system sans-serif font for the plots' text; false if none was found (then no
/// plot is drawn). `ARMGEN_FONT` names a TTF file to use instead.
pub fn register_font() -> bool {
    let mut candidates: Vec<PathBuf> = std::env::var_os("ARMGEN_FONT").map(PathBuf::from).into_iter().collect();
    for p in [
        "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
        "/usr/share/fonts/TTF/DejaVuSans.ttf",
        "/usr/share/fonts/dejavu/DejaVuSans.ttf",
        "/usr/share/fonts/truetype/liberation/LiberationSans-Regular.ttf",
        "/System/Library/Fonts/Supplemental/Arial.ttf",
        "/Library/Fonts/Arial.ttf",
        "C:\\Windows\\Fonts\\arial.ttf",
    ] {
        candidates.push(PathBuf::from(p));
    }
    for c in candidates {
        if let Ok(bytes) = std::fs::read(&c) {
            let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
            if plotters::style::register_font("sans-serif", FontStyle::Normal, bytes).is_ok() {
                return true;
            }
        }
    }
    false
}

/// Draws every figure into `dir` as `<name>.svg` and `<name>.png`; returns the files written.
/// Needs [`register_font`] to have succeeded.
pub fn plots(traces: &[Trace], dir: &Path) -> Result<Vec<PathBuf>, String> {
    let mut written = Vec::new();
    for (name, title, panels) in figures(traces) {
        let rows = panels.len().div_ceil(2) as u32;
        let size = if panels.len() == 1 { (1000, 600) } else { (1400, 330 * rows + 40) };
        let svg = dir.join(format!("{name}.svg"));
        draw_panels(SVGBackend::new(&svg, size).into_drawing_area(), &title, &panels)?;
        written.push(svg);
        let png = dir.join(format!("{name}.png"));
        draw_panels(BitMapBackend::new(&png, size).into_drawing_area(), &title, &panels)?;
        written.push(png);
    }
    Ok(written)
}
