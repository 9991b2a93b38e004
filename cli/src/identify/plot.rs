//! The identification report's plot: measured against predicted torque, one panel per joint.

use nalgebra::DVector;
use plotters::prelude::*;
use std::path::Path;

/// Draws `torque.png`: per joint the measured τ and the consistent model's prediction.
pub fn torques(
    path: &Path,
    joints: &[String],
    t: &[f64],
    tau: &[Vec<f64>],
    pred: &[DVector<f64>],
) -> Result<(), String> {
    if !crate::simulate::output::register_font() {
        return Err("no sans-serif font found (set ARMGEN_FONT to a TTF file)".into());
    }
    let n = joints.len();
    let cols = if n > 1 { 2 } else { 1 };
    let rows = n.div_ceil(cols);
    let root = BitMapBackend::new(path, (1400, 300 * rows as u32 + 40)).into_drawing_area();
    let e = |x: DrawingAreaErrorKind<_>| x.to_string();
    root.fill(&WHITE).map_err(e)?;
    let root =
        root.titled("Measured vs predicted torque (consistent identified model)", ("sans-serif", 24)).map_err(e)?;
    let step = (t.len() / 2000).max(1);
    for (j, area) in root.split_evenly((rows, cols)).iter().enumerate().take(n) {
        let meas: Vec<(f64, f64)> = (0..t.len()).step_by(step).map(|i| (t[i], tau[i][j])).collect();
        let model: Vec<(f64, f64)> = (0..t.len()).step_by(step).map(|i| (t[i], pred[i][j])).collect();
        let (y0, y1) = meas.iter().chain(&model).fold((f64::MAX, f64::MIN), |(a, b), p| (a.min(p.1), b.max(p.1)));
        if !(y0.is_finite() && y1.is_finite()) {
            continue;
        }
        let pad = ((y1 - y0) * 0.05).max(1e-9);
        let (x0, x1) = (t[0], t[t.len() - 1]);
        let mut chart = ChartBuilder::on(area)
            .caption(joints[j].as_str(), ("sans-serif", 16))
            .margin(8)
            .x_label_area_size(30)
            .y_label_area_size(60)
            .build_cartesian_2d(x0..x1, (y0 - pad)..(y1 + pad))
            .map_err(e)?;
        chart.configure_mesh().x_desc("t (s)").y_desc("torque").label_style(("sans-serif", 12)).draw().map_err(e)?;
        chart
            .draw_series(LineSeries::new(meas, BLACK.stroke_width(1)))
            .map_err(e)?
            .label("measured")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], BLACK.stroke_width(2)));
        let red = RGBColor(214, 39, 40);
        chart
            .draw_series(LineSeries::new(model, red.stroke_width(1)))
            .map_err(e)?
            .label("predicted")
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], red.stroke_width(2)));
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
