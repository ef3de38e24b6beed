//! Plots with plotters, in the style of thesis Figs. 18–20: one panel per state variable and
//! one for the action, over time.

use crate::files;
use anyhow::{anyhow, bail, Result};
use plotters::coord::Shift;
use plotters::prelude::*;
use regulus::agent::Trajectory;
use regulus::env::Env;
use std::path::Path;
use std::sync::Once;

static FONT: Once = Once::new();

/// Registers the bundled DejaVu Sans as the sans-serif font (no system fonts needed).
pub(crate) fn register_font() {
    FONT.call_once(|| {
        let bytes: &'static [u8] = include_bytes!("../assets/DejaVuSans.ttf");
        // Registration only fails on a malformed font, and the bundled one is well formed.
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, bytes);
    });
}

/// One curve of a panel.
pub struct Series<'a> {
    /// Legend label.
    pub label: String,
    /// (x, y) points.
    pub points: &'a [(f64, f64)],
}

/// A panel: a title, a y label and curves.
pub struct Panel<'a> {
    /// Y-axis label.
    pub y_label: String,
    /// The curves.
    pub series: Vec<Series<'a>>,
}

/// Draws `panels` stacked vertically into `path` (PNG or SVG), atomically.
pub fn panels(path: &Path, title: &str, x_label: &str, panels: &[Panel<'_>]) -> Result<()> {
    register_font();
    let ext = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
    let temp = files::temp_path(path);
    let height = 60 + 220 * panels.len() as u32;
    match ext.as_deref() {
        Some("png") => {
            let root = BitMapBackend::new(&temp, (1000, height)).into_drawing_area();
            draw(&root, title, x_label, panels)?;
            root.present().map_err(|e| anyhow!("could not write {}: {e}", path.display()))?;
        }
        Some("svg") => {
            let root = SVGBackend::new(&temp, (1000, height)).into_drawing_area();
            draw(&root, title, x_label, panels)?;
            root.present().map_err(|e| anyhow!("could not write {}: {e}", path.display()))?;
        }
        _ => bail!("cannot tell the plot format of {}: use a .png or .svg file name", path.display()),
    }
    files::commit(&temp, path)
}

fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    x_label: &str,
    panels: &[Panel<'_>],
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("plotting failed: {e:?}");
    root.fill(&WHITE).map_err(err)?;
    let root = root.titled(title, ("sans-serif", 24)).map_err(err)?;
    let areas = root.split_evenly((panels.len(), 1));
    for (area, panel) in areas.iter().zip(panels) {
        let all = panel.series.iter().flat_map(|s| s.points.iter());
        let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
        for &(x, y) in all {
            if x.is_finite() && y.is_finite() {
                x0 = x0.min(x);
                x1 = x1.max(x);
                y0 = y0.min(y);
                y1 = y1.max(y);
            }
        }
        if x0 > x1 {
            (x0, x1, y0, y1) = (0.0, 1.0, -1.0, 1.0);
        }
        if x1 - x0 < 1e-12 {
            x1 = x0 + 1.0;
        }
        let pad = ((y1 - y0) * 0.05).max(1e-6);
        let mut chart = ChartBuilder::on(area)
            .margin(8)
            .x_label_area_size(36)
            .y_label_area_size(70)
            .build_cartesian_2d(x0..x1, (y0 - pad)..(y1 + pad))
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc(x_label)
            .y_desc(panel.y_label.as_str())
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(err)?;
        for (k, series) in panel.series.iter().enumerate() {
            let color = Palette99::pick(k).to_rgba();
            chart
                .draw_series(LineSeries::new(series.points.iter().copied(), color.stroke_width(2)))
                .map_err(err)?
                .label(series.label.as_str())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2)));
        }
        if panel.series.len() > 1 {
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .label_font(("sans-serif", 14))
                .draw()
                .map_err(err)?;
        }
    }
    Ok(())
}

/// Plots every state variable and every action of `trajectory` over time.
pub fn trajectory(path: &Path, title: &str, env: &dyn Env, trajectory: &Trajectory) -> Result<()> {
    let plant = env.plant();
    let unit = |i: usize, states: bool| -> String {
        plant
            .map(|p| if states { p.states()[i].unit } else { p.actions()[i].unit })
            .map(|u| format!(" [{u}]"))
            .unwrap_or_default()
    };
    let mut columns: Vec<(String, Vec<(f64, f64)>)> = Vec::new();
    for (i, name) in env.state_names().iter().enumerate() {
        let mut points = vec![(0.0, trajectory.initial_state[i])];
        points.extend(trajectory.steps.iter().map(|s| (s.time, s.state[i])));
        columns.push((format!("{name}{}", unit(i, true)), points));
    }
    for (j, name) in env.action_names().iter().enumerate() {
        // The action is held over each interval: draw it as a step function.
        let mut points = Vec::with_capacity(2 * trajectory.steps.len());
        for s in &trajectory.steps {
            points.push((s.time - env.dt(), s.action[j]));
            points.push((s.time, s.action[j]));
        }
        columns.push((format!("{name}{}", unit(j, false)), points));
    }
    let panels_: Vec<Panel<'_>> = columns
        .iter()
        .map(|(label, points)| Panel {
            y_label: label.clone(),
            series: vec![Series { label: label.clone(), points }],
        })
        .collect();
    panels(path, title, "t [s]", &panels_)
}

/// Reads columns `x` and `y` of a CSV file with a header line; missing files give no points.
fn csv_columns(path: &Path, x: &str, y: &str) -> Result<Vec<(f64, f64)>> {
    let Ok(text) = std::fs::read_to_string(path) else { return Ok(Vec::new()) };
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or_default().split(',').collect();
    let find = |name: &str| {
        header
            .iter()
            .position(|h| *h == name)
            .ok_or_else(|| anyhow!("{} has no column {name}", path.display()))
    };
    let (ix, iy) = (find(x)?, find(y)?);
    Ok(lines
        .filter_map(|l| {
            let cols: Vec<&str> = l.split(',').collect();
            Some((cols.get(ix)?.parse().ok()?, cols.get(iy)?.parse().ok()?))
        })
        .collect())
}

/// Draws `training.png` in a run directory: episode and evaluation returns, the loss and the
/// mean Q of the sampled batches (the thesis's instability diagnostic, Figs. 11–13).
pub fn training_curves(dir: &Path) -> Result<()> {
    let episodes = csv_columns(&dir.join("episodes.csv"), "step", "return")?;
    let evals = csv_columns(&dir.join("evaluations.csv"), "step", "mean_return")?;
    let loss = csv_columns(&dir.join("updates.csv"), "step", "loss")?;
    let mean_q = csv_columns(&dir.join("updates.csv"), "step", "mean_q")?;
    let mut returns = vec![Series { label: "training episode".into(), points: &episodes }];
    if !evals.is_empty() {
        returns.push(Series { label: "deterministic evaluation".into(), points: &evals });
    }
    let panels_ = [
        Panel { y_label: "return".into(), series: returns },
        Panel { y_label: "loss".into(), series: vec![Series { label: "loss".into(), points: &loss }] },
        Panel {
            y_label: "mean Q of batch".into(),
            series: vec![Series { label: "mean Q".into(), points: &mean_q }],
        },
    ];
    panels(&dir.join("training.png"), &format!("training — {}", dir.display()), "env step", &panels_)
}
