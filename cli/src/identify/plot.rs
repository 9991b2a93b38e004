//! The identification report's plot: measured against predicted torque, one panel per joint
//! (drawn by the figure code of `simulate`).

use crate::simulate::output::{draw_panels, Line, Panel};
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
    let rows = if n > 1 { n.div_ceil(2) } else { 1 };
    // At most about 2000 points per line.
    let step = (t.len() / 2000).max(1);
    let line = |name: &str, color: RGBColor, f: &dyn Fn(usize) -> f64| Line {
        name: name.into(),
        color,
        points: (0..t.len()).step_by(step).map(|i| (t[i], f(i))).collect(),
    };
    let panels: Vec<Panel> = joints
        .iter()
        .enumerate()
        .map(|(j, name)| Panel {
            title: name.clone(),
            y_label: "torque".into(),
            lines: vec![
                line("measured", BLACK, &|i| tau[i][j]),
                line("predicted", RGBColor(214, 39, 40), &|i| pred[i][j]),
            ],
        })
        .collect();
    let root = BitMapBackend::new(path, (1400, 300 * rows as u32 + 40)).into_drawing_area();
    draw_panels(root, "Measured vs predicted torque (consistent identified model)", &panels)
}
