//! Top-down plots of robot-navigation episodes (`robot-nav`, `robot-nav-discrete`): the arena,
//! its obstacles, the goal, the path, the robot's body and laser rays at a few steps — one
//! picture ([`episode`]) or a strip of frames of one episode ([`strip`]), as PNG or SVG.
//!
//! The scene is rebuilt from the env id, its TOML config and the trajectory's first state:
//! the env state holds the goal and the procedural layout's seed, and a fixed map comes from
//! the config. The rays are recomputed with the env's lidar (without its noise). A trajectory
//! that runs through an obstacle of the rebuilt arena was recorded with another map, and is
//! refused rather than drawn wrong.

use crate::plot::register_font;
use anyhow::{anyhow, bail, Context, Result};
use plotters::coord::Shift;
use plotters::prelude::*;
use regulus::env::robot::{Arena, RobotNav};
use regulus::env::Env;
use regulus::policy::Trajectory;
use std::path::Path;

/// Steps at which [`episode_with_config`] draws the laser rays (evenly spread, first and last included).
const RAY_FRAMES: usize = 4;

/// Draws one episode top-down; `config` is the env's TOML config (as given to
/// `make_with_config`; empty for the defaults).
pub fn episode_with_config(
    path: &Path,
    title: &str,
    env: &dyn Env,
    config: &str,
    trajectory: &Trajectory,
) -> Result<()> {
    let scene = Scene::rebuild(env, config, trajectory)?;
    let last = scene.poses.len() - 1;
    let rays = (0..RAY_FRAMES).map(|k| k * last / (RAY_FRAMES - 1)).collect();
    let caption = format!("{title} — {}", scene.summary(trajectory));
    render(path, &Picture { scene, caption, frames: vec![last], rays, width: 900 })
}

/// Draws `frames` snapshots of one episode side by side (a PNG or SVG strip): each shows the
/// path so far, the robot and its laser rays at that step.
pub fn strip(
    path: &Path,
    title: &str,
    env: &dyn Env,
    config: &str,
    trajectory: &Trajectory,
    frames: usize,
) -> Result<()> {
    if frames == 0 {
        bail!("a strip needs at least one frame");
    }
    let scene = Scene::rebuild(env, config, trajectory)?;
    let last = scene.poses.len() - 1;
    let frames = frames.min(last + 1);
    let steps = (0..frames).map(|k| if frames == 1 { last } else { k * last / (frames - 1) }).collect();
    let caption = format!("{title} — {}", scene.summary(trajectory));
    render(path, &Picture { scene, caption, frames: steps, rays: vec![], width: 360 })
}

fn plot_err<E: std::fmt::Debug>(e: E) -> anyhow::Error {
    anyhow!("plotting failed: {e:?}")
}

/// A titled row of panels of one scene: panel k shows the path up to pose `frames[k]`; a
/// single panel gets the rays at `rays` and a legend, strip panels the rays at their own pose.
struct Picture {
    scene: Scene,
    caption: String,
    frames: Vec<usize>,
    rays: Vec<usize>,
    width: u32,
}

impl Picture {
    fn size(&self) -> (u32, u32) {
        let (w, h) = self.scene.pixels(self.width);
        (w * self.frames.len() as u32, h + 40)
    }

    fn paint<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()> {
        root.fill(&WHITE).map_err(plot_err)?;
        let root = root.titled(&self.caption, ("sans-serif", 20)).map_err(plot_err)?;
        let single = self.frames.len() == 1;
        for (area, &k) in root.split_evenly((1, self.frames.len())).iter().zip(&self.frames) {
            let rays = if single { self.rays.clone() } else { vec![k] };
            self.scene.draw(area, k, &rays, single)?;
        }
        Ok(())
    }
}

/// Renders `picture` into `path` (PNG or SVG by extension) through a temporary file.
fn render(path: &Path, picture: &Picture) -> Result<()> {
    register_font();
    let ext = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
    let path = &regulus::files::destination(path)
        .with_context(|| format!("cannot write the plot to {}", path.display()))?;
    let temp = regulus::files::temp_sibling(path);
    let size = picture.size();
    match ext.as_deref() {
        Some("png") => {
            let root = BitMapBackend::new(&temp, size).into_drawing_area();
            picture.paint(&root)?;
            root.present().map_err(|e| anyhow!("could not write {}: {e}", path.display()))?;
        }
        Some("svg") => {
            let root = SVGBackend::new(&temp, size).into_drawing_area();
            picture.paint(&root)?;
            root.present().map_err(|e| anyhow!("could not write {}: {e}", path.display()))?;
        }
        _ => bail!("cannot tell the plot format of {}: use a .png or .svg file name", path.display()),
    }
    regulus::files::commit(&temp, path)
        .with_context(|| format!("could not move the output into {}", path.display()))
}

/// What an episode plot shows, rebuilt from the env and the trajectory.
struct Scene {
    nav: RobotNav,
    arena: Arena,
    goal: [f64; 2],
    /// The pose (x, y, heading) after the reset and after every step.
    poses: Vec<[f64; 3]>,
    collided: bool,
}

impl Scene {
    fn rebuild(env: &dyn Env, config: &str, trajectory: &Trajectory) -> Result<Self> {
        let id = env.id();
        if !id.starts_with("robot-nav") {
            bail!("{id} is not a robot-navigation env; the top-down plot is for robot-nav and robot-nav-discrete");
        }
        let nav = RobotNav::from_config(id, config)?;
        if nav.state_names() != env.state_names() {
            bail!(
                "{id} with the given config has the state ({}), but the trajectory's env has ({}); pass the config the episode ran with",
                nav.state_names().join(", "),
                env.state_names().join(", ")
            );
        }
        let (arena, goal) = nav.scene_of(&trajectory.initial_state)?;
        let pose = |s: &[f64]| [s[0], s[1], s[2]];
        let mut poses = vec![pose(&trajectory.initial_state)];
        poses.extend(trajectory.steps.iter().map(|s| pose(&s.state)));
        let radius = nav.config().plant.radius;
        let goal_radius = nav.config().task.goal_radius;
        // Every pose before the last must be collision-free, and a terminal last pose must be a
        // collision or an arrival, in the rebuilt scene; otherwise the map is not the episode's.
        let last = poses.len() - 1;
        let collides = |p: &[f64; 3]| arena.collides([p[0], p[1]], radius);
        if let Some(k) = poses[..last].iter().position(collides) {
            bail!(
                "the trajectory collides with map `{}` at step {k} without terminating: it was recorded on another map; pass the env config it ran with",
                arena.name()
            );
        }
        let collided = collides(&poses[last]);
        if trajectory.steps.last().is_some_and(|s| s.terminated) {
            let arrived = (poses[last][0] - goal[0]).hypot(poses[last][1] - goal[1]) < goal_radius;
            if !collided && !arrived {
                bail!("the episode terminated at a pose that neither collides nor arrives in map `{}`: it was recorded on another map", arena.name());
            }
        }
        Ok(Self { nav, arena, goal, poses, collided })
    }

    fn summary(&self, trajectory: &Trajectory) -> String {
        let steps = trajectory.steps.len();
        let end = match trajectory.steps.last() {
            Some(s) if s.terminated && self.collided => "collided",
            Some(s) if s.terminated => "arrived",
            Some(s) if s.truncated => "time limit",
            _ => "stopped",
        };
        format!("{end} after {steps} steps, return {:.2}", trajectory.total_reward())
    }

    /// Image size for a panel about `width` pixels wide, keeping the arena's aspect ratio.
    fn pixels(&self, width: u32) -> (u32, u32) {
        let [x0, y0, x1, y1] = self.arena.bounds();
        let inner = width.saturating_sub(70) as f64;
        let height = (inner * (y1 - y0) / (x1 - x0)).clamp(120.0, 3000.0) as u32 + 70;
        (width, height)
    }

    /// Draws the scene with the path up to pose `upto`, rays at the poses in `rays`.
    fn draw<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        upto: usize,
        rays: &[usize],
        legend: bool,
    ) -> Result<()> {
        let [x0, y0, x1, y1] = self.arena.bounds();
        let pad = 0.03 * (x1 - x0).max(y1 - y0);
        let mut chart = ChartBuilder::on(area)
            .margin(10)
            .x_label_area_size(30)
            .y_label_area_size(40)
            .caption(format!("step {upto}"), ("sans-serif", 14))
            .build_cartesian_2d((x0 - pad)..(x1 + pad), (y0 - pad)..(y1 + pad))
            .map_err(plot_err)?;
        chart
            .configure_mesh()
            .x_desc("x [m]")
            .y_desc("y [m]")
            .light_line_style(WHITE.mix(0.0))
            .label_style(("sans-serif", 12))
            .draw()
            .map_err(plot_err)?;
        let wall = RGBColor(40, 40, 40);
        let obstacle = RGBColor(120, 120, 120);
        chart
            .draw_series(std::iter::once(Rectangle::new([(x0, y0), (x1, y1)], wall.stroke_width(3))))
            .map_err(plot_err)?;
        for c in self.arena.circles() {
            chart
                .draw_series(std::iter::once(Polygon::new(disc(c.center, c.radius), obstacle.filled())))
                .map_err(plot_err)?;
        }
        for r in self.arena.rects() {
            let corners: Vec<(f64, f64)> = r.corners().iter().map(|p| (p[0], p[1])).collect();
            chart.draw_series(std::iter::once(Polygon::new(corners, obstacle.filled()))).map_err(plot_err)?;
        }
        let goal_radius = self.nav.config().task.goal_radius;
        let green = RGBColor(30, 150, 60);
        chart
            .draw_series(std::iter::once(Polygon::new(
                disc(self.goal, goal_radius),
                green.mix(0.35).filled(),
            )))
            .map_err(plot_err)?
            .label("goal")
            .legend(move |(x, y)| Circle::new((x + 10, y), 5, green.mix(0.5).filled()));
        // Laser rays: beam ends at the recomputed (noiseless) ranges.
        let lidar = self.nav.lidar();
        let mut ranges = vec![0.0; lidar.beams()];
        let ray_color = RGBColor(230, 120, 30);
        for (n, &k) in rays.iter().enumerate() {
            let p = self.poses[k];
            lidar.scan(&self.arena, p, &mut ranges);
            let segments: Vec<PathElement<(f64, f64)>> = lidar
                .angles()
                .iter()
                .zip(&ranges)
                .map(|(a, r)| {
                    let (s, c) = (p[2] + a).sin_cos();
                    PathElement::new(vec![(p[0], p[1]), (p[0] + r * c, p[1] + r * s)], ray_color.mix(0.6))
                })
                .collect();
            let series = chart.draw_series(segments).map_err(plot_err)?;
            if n == 0 && legend {
                series.label("laser rays").legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], ray_color.stroke_width(2))
                });
            }
        }
        let blue = RGBColor(30, 90, 200);
        let path: Vec<(f64, f64)> = self.poses[..=upto].iter().map(|p| (p[0], p[1])).collect();
        chart
            .draw_series(LineSeries::new(path, blue.stroke_width(2)))
            .map_err(plot_err)?
            .label("path")
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], blue.stroke_width(2)));
        // The body at the start (outline) and at `upto` (filled: red on collision), with headings.
        let radius = self.nav.config().plant.radius;
        let end_color = if upto + 1 == self.poses.len() && self.collided { RED } else { blue };
        for (k, filled) in [(0, false), (upto, true)] {
            let p = self.poses[k];
            let mut body = disc([p[0], p[1]], radius);
            if filled {
                chart
                    .draw_series(std::iter::once(Polygon::new(body, end_color.mix(0.7).filled())))
                    .map_err(plot_err)?;
            } else {
                body.push(body[0]);
                chart.draw_series(std::iter::once(PathElement::new(body, BLACK))).map_err(plot_err)?;
            }
            let tip = (p[0] + 1.6 * radius * p[2].cos(), p[1] + 1.6 * radius * p[2].sin());
            chart
                .draw_series(std::iter::once(PathElement::new(
                    vec![(p[0], p[1]), tip],
                    BLACK.stroke_width(2),
                )))
                .map_err(plot_err)?;
        }
        if legend {
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .label_font(("sans-serif", 13))
                .draw()
                .map_err(plot_err)?;
        }
        Ok(())
    }
}

/// A disc as a 48-gon.
fn disc(center: [f64; 2], radius: f64) -> Vec<(f64, f64)> {
    (0..48)
        .map(|k| {
            let a = k as f64 * std::f64::consts::TAU / 48.0;
            (center[0] + radius * a.cos(), center[1] + radius * a.sin())
        })
        .collect()
}
