//! Plots with plotters, in the style of thesis Figs. 18–20: one panel per state variable and
//! one for the action, over time.

use anyhow::{anyhow, bail, Context, Result};
use plotters::coord::Shift;
use plotters::prelude::*;
use regulus::env::Env;
use regulus::policy::Trajectory;
use regulus::study::figure::{self, Figure};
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
    let panels = panels
        .iter()
        .map(|p| figure::Panel {
            y_label: p.y_label.clone(),
            log_y: false,
            curves: p.series.iter().map(|s| figure::Curve::new(s.label.clone(), s.points.to_vec())).collect(),
        })
        .collect();
    let fig = Figure { file: String::new(), title: title.into(), x_label: x_label.into(), panels };
    draw_figure(path, &fig)
}

/// Draws a study's figure into `path` (PNG or SVG), atomically.
pub fn draw_figure(path: &Path, fig: &Figure) -> Result<()> {
    register_font();
    let ext = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
    let path = &regulus::files::destination(path)
        .with_context(|| format!("cannot write the plot to {}", path.display()))?;
    let temp = regulus::files::temp_sibling(path);
    let height = 60 + 220 * fig.panels.len() as u32;
    match ext.as_deref() {
        Some("png") => {
            let root = BitMapBackend::new(&temp, (1000, height)).into_drawing_area();
            draw(&root, fig)?;
            root.present().map_err(|e| anyhow!("could not write {}: {e}", path.display()))?;
        }
        Some("svg") => {
            let root = SVGBackend::new(&temp, (1000, height)).into_drawing_area();
            draw(&root, fig)?;
            root.present().map_err(|e| anyhow!("could not write {}: {e}", path.display()))?;
        }
        _ => bail!("cannot tell the plot format of {}: use a .png or .svg file name", path.display()),
    }
    regulus::files::commit(&temp, path)
        .with_context(|| format!("could not move the output into {}", path.display()))
}

/// y as drawn: log10 on a log axis, where non-positive values have no place (None).
fn shown(y: f64, log: bool) -> Option<f64> {
    match (log, y.is_finite()) {
        (_, false) => None,
        (true, _) if y <= 0.0 => None,
        (true, _) => Some(y.log10()),
        (false, _) => Some(y),
    }
}

fn draw<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, fig: &Figure) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("plotting failed: {e:?}");
    root.fill(&WHITE).map_err(err)?;
    let root = root.titled(&fig.title, ("sans-serif", 22)).map_err(err)?;
    let areas = root.split_evenly((fig.panels.len().max(1), 1));
    for (area, panel) in areas.iter().zip(&fig.panels) {
        let log = panel.log_y;
        let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
        let mut extend = |x: f64, y: f64| {
            if let (true, Some(y)) = (x.is_finite(), shown(y, log)) {
                x0 = x0.min(x);
                x1 = x1.max(x);
                y0 = y0.min(y);
                y1 = y1.max(y);
            }
        };
        for c in &panel.curves {
            c.points.iter().for_each(|&(x, y)| extend(x, y));
            for (&(x, _), &(lo, hi)) in c.points.iter().zip(c.band.iter().flatten()) {
                extend(x, lo);
                extend(x, hi);
            }
        }
        if x0 > x1 {
            (x0, x1, y0, y1) = (0.0, 1.0, -1.0, 1.0);
        }
        if x1 - x0 < 1e-12 {
            x1 = x0 + 1.0;
        }
        // A flat series (a success rate of 0 throughout) gets a readable span around it.
        let pad =
            if y1 - y0 > 1e-9 * y0.abs().max(1.0) { (y1 - y0) * 0.05 } else { (0.1 * y0.abs()).max(0.5) };
        let mut chart = ChartBuilder::on(area)
            .margin(8)
            .x_label_area_size(36)
            .y_label_area_size(70)
            .build_cartesian_2d(x0..x1, (y0 - pad)..(y1 + pad))
            .map_err(err)?;
        let y_desc = if log { format!("log10 {}", panel.y_label) } else { panel.y_label.clone() };
        chart
            .configure_mesh()
            .x_desc(fig.x_label.as_str())
            .y_desc(y_desc)
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(err)?;
        for (k, curve) in panel.curves.iter().enumerate() {
            let color = Palette99::pick(k).to_rgba();
            if let Some(band) = &curve.band {
                let upper = curve.points.iter().zip(band).filter_map(|(p, b)| Some((p.0, shown(b.1, log)?)));
                let lower =
                    curve.points.iter().zip(band).rev().filter_map(|(p, b)| Some((p.0, shown(b.0, log)?)));
                let outline: Vec<(f64, f64)> = upper.chain(lower).collect();
                chart
                    .draw_series(std::iter::once(Polygon::new(outline, color.mix(0.2).filled())))
                    .map_err(err)?;
            }
            let points: Vec<(f64, f64)> =
                curve.points.iter().filter_map(|&(x, y)| Some((x, shown(y, log)?))).collect();
            chart
                .draw_series(LineSeries::new(points, color.stroke_width(2)))
                .map_err(err)?
                .label(curve.label.as_str())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2)));
        }
        if panel.curves.len() > 1 {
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
