//! Figures as data: what a study wants drawn, independent of how it is drawn (the CLI renders
//! them with plotters), so the library stays free of a plotting backend.

use serde::Serialize;

/// One curve, optionally with a shaded band (lower, upper) at each point.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Curve {
    /// Legend label.
    pub label: String,
    /// (x, y) points.
    pub points: Vec<(f64, f64)>,
    /// (lower, upper) per point, e.g. a confidence interval across seeds.
    pub band: Option<Vec<(f64, f64)>>,
}

impl Curve {
    /// A curve without a band.
    pub fn new(label: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Self { label: label.into(), points, band: None }
    }

    /// The mean of several seeds' curves at the x values all of them share, with the 95 %
    /// band of that mean ([`super::seeds::mean_curve`]), labelled `label (n seeds)`.
    pub fn banded(label: &str, curves: &[Vec<(f64, f64)>]) -> Self {
        let m = super::seeds::mean_curve(curves);
        Self { label: format!("{label} ({} seeds)", curves.len()), points: m.points, band: Some(m.band) }
    }
}

/// One panel: curves sharing a y axis.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Panel {
    /// Y-axis label.
    pub y_label: String,
    /// Logarithmic y axis (non-positive values are left out).
    pub log_y: bool,
    /// The curves.
    pub curves: Vec<Curve>,
}

/// A figure: panels stacked over one x axis, saved as `file` (relative to the report).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Figure {
    /// File name relative to the report directory, e.g. `figures/roa_pendulum.png`.
    pub file: String,
    /// Title.
    pub title: String,
    /// X-axis label.
    pub x_label: String,
    /// The panels, top to bottom.
    pub panels: Vec<Panel>,
}
