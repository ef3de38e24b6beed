//! The noise × γ phase diagram of `regulus study gridworld-noise-gamma`: one coloured cell per
//! swept point, one colour per behaviour of the optimal policy.

use anyhow::{anyhow, bail, Context, Result};
use plotters::prelude::*;
use regulus::study::noise_gamma::NoiseGamma;
use std::path::Path;

const COLOURS: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
];

/// Draws the sweep into `path` (PNG or SVG), atomically.
pub fn phase_diagram(path: &Path, result: &NoiseGamma) -> Result<()> {
    crate::plot::register_font();
    let ext = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
    let path = &regulus::files::destination(path)
        .with_context(|| format!("cannot write the plot to {}", path.display()))?;
    let temp = regulus::files::temp_sibling(path);
    match ext.as_deref() {
        Some("png") => {
            let root = BitMapBackend::new(&temp, (900, 640)).into_drawing_area();
            draw(&root, result)?;
            root.present().map_err(|e| anyhow!("could not write {}: {e}", path.display()))?;
        }
        Some("svg") => {
            let root = SVGBackend::new(&temp, (900, 640)).into_drawing_area();
            draw(&root, result)?;
            root.present().map_err(|e| anyhow!("could not write {}: {e}", path.display()))?;
        }
        _ => bail!("cannot tell the plot format of {}: use a .png or .svg file name", path.display()),
    }
    regulus::files::commit(&temp, path)
        .with_context(|| format!("could not move the output into {}", path.display()))
}

/// Half the spacing of the sorted distinct `values` around each (the cells' half-widths).
fn spans(mut values: Vec<f64>) -> Vec<(f64, f64, f64)> {
    values.sort_by(f64::total_cmp);
    values.dedup();
    (0..values.len())
        .map(|i| {
            let left = if i > 0 { (values[i] - values[i - 1]) / 2.0 } else { f64::NAN };
            let right = if i + 1 < values.len() { (values[i + 1] - values[i]) / 2.0 } else { f64::NAN };
            let (l, r) =
                (if left.is_nan() { right } else { left }, if right.is_nan() { left } else { right });
            let (l, r) = (if l.is_nan() { 0.5 } else { l }, if r.is_nan() { 0.5 } else { r });
            (values[i], values[i] - l, values[i] + r)
        })
        .collect()
}

fn draw<DB: DrawingBackend>(root: &DrawingArea<DB, plotters::coord::Shift>, result: &NoiseGamma) -> Result<()>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(|e| anyhow!("{e}"))?;
    let noises = spans(result.points.iter().map(|p| p.noise).collect());
    let gammas = spans(result.points.iter().map(|p| p.gamma).collect());
    let (x0, x1) = (noises.first().map_or(0.0, |s| s.1), noises.last().map_or(1.0, |s| s.2));
    let (y0, y1) = (gammas.first().map_or(0.0, |s| s.1), gammas.last().map_or(1.0, |s| s.2));
    let mut chart = ChartBuilder::on(root)
        .caption("optimal policy from the start: noise × γ", ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(44)
        .y_label_area_size(54)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(|e| anyhow!("{e}"))?;
    chart.configure_mesh().x_desc("noise").y_desc("γ").disable_mesh().draw().map_err(|e| anyhow!("{e}"))?;
    let legend = result.behaviours();
    for (k, behaviour) in legend.iter().enumerate() {
        let colour = COLOURS[k % COLOURS.len()];
        let cells = result.points.iter().filter(|p| p.behaviour == *behaviour).map(|p| {
            let nx = noises.iter().find(|s| s.0 == p.noise).expect("a swept noise");
            let gy = gammas.iter().find(|s| s.0 == p.gamma).expect("a swept γ");
            Rectangle::new([(nx.1, gy.1), (nx.2, gy.2)], colour.filled())
        });
        chart
            .draw_series(cells)
            .map_err(|e| anyhow!("{e}"))?
            .label(behaviour.describe())
            .legend(move |(x, y)| Rectangle::new([(x, y - 6), (x + 14, y + 6)], colour.filled()));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .position(SeriesLabelPosition::LowerRight)
        .label_font(("sans-serif", 15))
        .draw()
        .map_err(|e| anyhow!("{e}"))?;
    Ok(())
}
