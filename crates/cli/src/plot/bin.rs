//! The bin-picking figures (paper Sect. 5.3, Figs. 12-14): the cell with the demonstration, the
//! tool-point paths of the baseline and of a learned skill to the 64 test targets, and the
//! learning curves of reaching error and collision-free share.
//!
//! Drawn with the conventions of the figures module: SVG and PNG through [`save`], the embedded
//! DejaVu font, metres on the axes of the geometric figures (equal scales on both axes).

use super::common::{Figure, draw_legend, plot_err, save};
use anyhow::{Result, bail};
use plotters::coord::Shift;
use plotters::coord::ranged1d::ValueFormatter;
use plotters::coord::types::RangedCoordf64;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use skill_babbling::core::{InverseModel, Plant};
use skill_babbling::evaluation::metrics::{execute, percentile};
use skill_babbling::evaluation::{Evaluation, MetricKey};
use skill_babbling::tasks::bin_picking::BinPicking;
use skill_babbling::tasks::bin_picking::cell::Cell;
use skill_babbling::tasks::bin_picking::kuka::FRAME_COUNT;
use std::path::{Path, PathBuf};

/// Blue of the demonstration and of the collision-free paths (first series colour of plot.rs).
const BLUE: RGBColor = RGBColor(0, 114, 178);
/// Orange of the learned skill's curves.
const ORANGE: RGBColor = RGBColor(213, 94, 0);
/// Red of colliding paths.
const COLLIDING: RGBColor = RGBColor(220, 20, 20);
/// Bin walls seen edge-on.
const WALL: RGBColor = RGBColor(110, 110, 110);
/// Table top.
const TABLE: RGBColor = RGBColor(140, 100, 60);
/// Ceiling.
const CEILING: RGBColor = RGBColor(60, 60, 60);

/// Outer margin of a geometric panel, in pixels.
const MARGIN: u32 = 10;
/// Height of a geometric panel's x label area, in pixels.
const X_LABELS: u32 = 40;
/// Width of a geometric panel's y label area, in pixels.
const Y_LABELS: u32 = 56;

/// A projection of the cell onto a plane through two world axes.
#[derive(Clone, Copy, Debug, PartialEq)]
enum View {
    /// Side view: x (away from the robot) horizontal, z (up) vertical.
    Side,
    /// Top view: x horizontal, y (the robot's left) vertical.
    Top,
}

impl View {
    /// The point's coordinates in the view's plane.
    fn project(self, p: [f64; 3]) -> (f64, f64) {
        match self {
            View::Side => (p[0], p[2]),
            View::Top => (p[0], p[1]),
        }
    }

    /// The view's name, for titles.
    fn name(self) -> &'static str {
        match self {
            View::Side => "side view (x–z)",
            View::Top => "top view (x–y)",
        }
    }

    /// Label of the vertical axis.
    fn y_label(self) -> &'static str {
        match self {
            View::Side => "z [m]",
            View::Top => "y [m]",
        }
    }
}

/// A 2-D bounding box `(x0, x1, y0, y1)` that grows to hold points.
#[derive(Clone, Copy, Debug)]
struct Bounds(f64, f64, f64, f64);

impl Bounds {
    /// Holds nothing yet.
    fn empty() -> Self {
        Bounds(
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        )
    }

    /// Grows to hold `(x, y)` with `pad` around it (non-finite points are ignored).
    fn add(&mut self, (x, y): (f64, f64), pad: f64) {
        if x.is_finite() && y.is_finite() {
            self.0 = self.0.min(x - pad);
            self.1 = self.1.max(x + pad);
            self.2 = self.2.min(y - pad);
            self.3 = self.3.max(y + pad);
        }
    }

    /// The box grown by `pad` and widened in one direction so that one metre has the same
    /// length in pixels on both axes of a plotting area of `(w, h)` pixels.
    fn equal_aspect(self, pad: f64, (w, h): (u32, u32)) -> (f64, f64, f64, f64) {
        let (mut x0, mut x1, mut y0, mut y1) =
            (self.0 - pad, self.1 + pad, self.2 - pad, self.3 + pad);
        let (w, h) = (f64::from(w.max(1)), f64::from(h.max(1)));
        let (dx, dy) = (x1 - x0, y1 - y0);
        if dx / w > dy / h {
            let grow = 0.5 * (dx * h / w - dy);
            y0 -= grow;
            y1 += grow;
        } else {
            let grow = 0.5 * (dy * w / h - dx);
            x0 -= grow;
            x1 += grow;
        }
        (x0, x1, y0, y1)
    }
}

/// The bounds of the cell in a view: the bin, and in the side view table and ceiling.
fn cell_bounds(cell: &Cell, view: View) -> Bounds {
    let mut b = Bounds::empty();
    for bx in cell.boxes() {
        b.add(view.project(bx.min), 0.0);
        b.add(view.project(bx.max), 0.0);
    }
    if view == View::Side {
        b.add((b.0, cell.table_z), 0.0);
        b.add((b.0, cell.ceiling_z), 0.0);
    }
    b
}

/// A point of a 2-D view.
type Point = (f64, f64);

/// A chart in metres on both axes.
type Chart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// A chart of `view` on `area` (title drawn above it) showing `bounds` at equal scales.
fn geometric_chart<'a, DB>(
    area: &DrawingArea<DB, Shift>,
    title: &str,
    view: View,
    bounds: Bounds,
) -> Result<Chart<'a, DB>>
where
    DB: DrawingBackend + 'a,
    DB::ErrorType: 'static,
{
    let rest = area.titled(title, ("sans-serif", 16)).map_err(plot_err)?;
    let (w, h) = rest.dim_in_pixel();
    let plot_size = (
        w.saturating_sub(2 * MARGIN + Y_LABELS),
        h.saturating_sub(2 * MARGIN + X_LABELS),
    );
    let (x0, x1, y0, y1) = bounds.equal_aspect(0.03, plot_size);
    let mut chart = ChartBuilder::on(&rest)
        .margin(MARGIN)
        .x_label_area_size(X_LABELS)
        .y_label_area_size(Y_LABELS)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(plot_err)?;
    chart
        .configure_mesh()
        .x_desc("x [m]")
        .y_desc(view.y_label())
        .x_label_formatter(&|v| format!("{v:.1}"))
        .y_label_formatter(&|v| format!("{v:.1}"))
        .label_style(("sans-serif", 12))
        .axis_desc_style(("sans-serif", 13))
        .light_line_style(WHITE.mix(0.0))
        .bold_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(plot_err)?;
    Ok(chart)
}

/// Table and ceiling (side view only), and the bin's floor and walls as filled rectangles:
/// solid where a box is seen edge-on (a wall cut by the view), light where seen face-on.
fn draw_cell<DB>(chart: &mut Chart<'_, DB>, cell: &Cell, view: View) -> Result<()>
where
    DB: DrawingBackend,
    DB::ErrorType: 'static,
{
    let (x0, x1) = (chart.x_range().start, chart.x_range().end);
    let (y0, y1) = (chart.y_range().start, chart.y_range().end);
    if view == View::Side {
        // Solid below the table and above the ceiling, lightly shaded.
        chart
            .draw_series([
                Rectangle::new([(x0, y0), (x1, cell.table_z)], TABLE.mix(0.18).filled()),
                Rectangle::new([(x0, cell.ceiling_z), (x1, y1)], CEILING.mix(0.14).filled()),
            ])
            .map_err(plot_err)?;
        for (z, colour) in [(cell.table_z, TABLE), (cell.ceiling_z, CEILING)] {
            chart
                .draw_series(LineSeries::new([(x0, z), (x1, z)], colour.stroke_width(3)))
                .map_err(plot_err)?;
        }
    }
    // Face-on boxes first, so that the edge-on walls are drawn over them.
    let rects: Vec<(Point, Point, bool)> = cell
        .boxes()
        .iter()
        .map(|b| {
            let (a, c) = (view.project(b.min), view.project(b.max));
            let edge_on = (c.0 - a.0).min(c.1 - a.1) < 0.03;
            (a, c, edge_on)
        })
        .collect();
    for edge_on in [false, true] {
        let style = if edge_on {
            WALL.filled()
        } else {
            WALL.mix(0.12).filled()
        };
        chart
            .draw_series(
                rects
                    .iter()
                    .filter(|r| r.2 == edge_on)
                    .map(|&(a, c, _)| Rectangle::new([a, c], style)),
            )
            .map_err(plot_err)?;
    }
    Ok(())
}

/// Legend entries of the cell (for [`draw_cell`]): table, ceiling, bin.
fn cell_legend<DB>(chart: &mut Chart<'_, DB>) -> Result<()>
where
    DB: DrawingBackend,
    DB::ErrorType: 'static,
{
    for (label, colour) in [("table top", TABLE), ("ceiling", CEILING)] {
        legend_line(chart, label, colour, 3)?;
    }
    chart
        .draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())
        .map_err(plot_err)?
        .label("bin: walls, floor (1 cm)")
        .legend(|(x, y)| Rectangle::new([(x, y - 5), (x + 22, y + 5)], WALL.filled()));
    Ok(())
}

/// A legend entry (an empty series) drawn as a line of `colour`.
fn legend_line<DB>(
    chart: &mut Chart<'_, DB>,
    label: &str,
    colour: RGBColor,
    width: u32,
) -> Result<()>
where
    DB: DrawingBackend,
    DB::ErrorType: 'static,
{
    chart
        .draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())
        .map_err(plot_err)?
        .label(label)
        .legend(move |(x, y)| {
            PathElement::new(vec![(x, y), (x + 22, y)], colour.stroke_width(width))
        });
    Ok(())
}

/// The outline of a capsule `(a, b, r)` projected onto a view: a 2-D stadium.
fn stadium(a: (f64, f64), b: (f64, f64), r: f64) -> Vec<(f64, f64)> {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let theta = dy.atan2(dx);
    let half = std::f64::consts::PI / 2.0;
    let n = 16;
    let arc = |c: (f64, f64), from: f64| {
        (0..=n).map(move |i| {
            let t = from + std::f64::consts::PI * i as f64 / n as f64;
            (c.0 + r * t.cos(), c.1 + r * t.sin())
        })
    };
    arc(b, theta - half).chain(arc(a, theta + half)).collect()
}

/// A stick figure of the robot: capsule outlines (lightly filled) and the polyline
/// shoulder–elbow–wrist–tool with the base column, in `colour`.
fn draw_robot<DB>(
    chart: &mut Chart<'_, DB>,
    cell: &Cell,
    frames: &[[f64; 3]; FRAME_COUNT],
    view: View,
    colour: RGBColor,
) -> Result<()>
where
    DB: DrawingBackend,
    DB::ErrorType: 'static,
{
    for (k, (a, b, r)) in cell.capsules(frames).into_iter().enumerate() {
        let (pa, pb) = (view.project(a), view.project(b));
        // The base column stands on the table: a cylinder, drawn without the rounded ends of
        // its collision capsule (which reach below the table and just above the shoulder).
        let outline = if k == 0 && view == View::Side {
            vec![
                (pa.0 - r, pa.1),
                (pa.0 + r, pa.1),
                (pb.0 + r, pb.1),
                (pb.0 - r, pb.1),
            ]
        } else {
            stadium(pa, pb, r)
        };
        chart
            .draw_series(std::iter::once(Polygon::new(
                outline.clone(),
                colour.mix(0.10).filled(),
            )))
            .map_err(plot_err)?;
        let mut closed = outline;
        closed.push(closed[0]);
        chart
            .draw_series(LineSeries::new(closed, colour.mix(0.6).stroke_width(1)))
            .map_err(plot_err)?;
    }
    let s = frames[0];
    let column = [[s[0], s[1], cell.table_z], s];
    let stick = [frames[0], frames[3], frames[5], frames[frames.len() - 1]];
    for line in [&column[..], &stick[..]] {
        chart
            .draw_series(LineSeries::new(
                line.iter().map(|&p| view.project(p)),
                colour.stroke_width(2),
            ))
            .map_err(plot_err)?;
    }
    chart
        .draw_series(
            stick
                .iter()
                .map(|&p| Circle::new(view.project(p), 3, colour.filled())),
        )
        .map_err(plot_err)?;
    Ok(())
}

/// Fig. 12: the cell, the demonstration's tool path and way points, and the robot at some of
/// the demonstration's postures, in two views.
struct CellFigure<'t> {
    task: &'t BinPicking,
    /// Frames (`Lwr4::frames`) of the postures drawn, start first, goal last.
    postures: Vec<[[f64; 3]; FRAME_COUNT]>,
}

impl Figure for CellFigure<'_> {
    fn size(&self) -> (u32, u32) {
        (1200, 600)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        let cell = self.task.cell();
        let demo = self.task.demo();
        let root = root
            .titled(
                "Bin picking: the cell and the collision-free demonstration",
                ("sans-serif", 20),
            )
            .map_err(plot_err)?;
        let areas = root.split_evenly((1, 2));
        let n = self.postures.len();
        // Light grey at the start to black at the goal.
        let shade = |k: usize| {
            let t = if n > 1 {
                k as f64 / (n - 1) as f64
            } else {
                1.0
            };
            let v = (185.0 - 165.0 * t) as u8;
            RGBColor(v, v, v)
        };
        for (view, area) in [View::Side, View::Top].into_iter().zip(areas) {
            let mut bounds = cell_bounds(cell, view);
            for frames in &self.postures {
                for (a, b, r) in cell.capsules(frames) {
                    bounds.add(view.project(a), r);
                    bounds.add(view.project(b), r);
                }
            }
            let title = format!(
                "{} — demonstration (K = {})",
                view.name(),
                demo.joints.len()
            );
            let mut chart = geometric_chart(&area, &title, view, bounds)?;
            draw_cell(&mut chart, cell, view)?;
            for (k, frames) in self.postures.iter().enumerate() {
                draw_robot(&mut chart, cell, frames, view, shade(k))?;
            }
            chart
                .draw_series(LineSeries::new(
                    demo.tool_path.iter().map(|&p| view.project(p)),
                    BLUE.stroke_width(3),
                ))
                .map_err(plot_err)?;
            chart
                .draw_series(
                    demo.way_points
                        .iter()
                        .map(|&p| Circle::new(view.project(p), 5, BLACK.stroke_width(2))),
                )
                .map_err(plot_err)?;
            if view == View::Side {
                continue;
            }
            // One legend for both views, where the top view has room.
            cell_legend(&mut chart)?;
            legend_line(&mut chart, "demonstration: tool path", BLUE, 3)?;
            chart
                .draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())
                .map_err(plot_err)?
                .label("way points")
                .legend(|(x, y)| Circle::new((x + 11, y), 5, BLACK.stroke_width(2)));
            let (first, last) = (shade(0), shade(n.saturating_sub(1)));
            chart
                .draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())
                .map_err(plot_err)?
                .label("robot: start (light) to goal (dark)")
                .legend(move |(x, y)| {
                    EmptyElement::at((x, y))
                        + PathElement::new(vec![(0, 0), (10, 0)], first.stroke_width(3))
                        + PathElement::new(vec![(12, 0), (22, 0)], last.stroke_width(3))
                });
            draw_legend(&mut chart, SeriesLabelPosition::UpperRight, 13)?;
        }
        Ok(())
    }
}

/// Fig. 12 (`fig12-bin-cell.svg`/`.png` in `dir`): the bin-picking cell (table, ceiling, bin)
/// in a side and a top view, with the robot at the start, at the demonstration's intermediate
/// way points and at the goal, and the demonstration's tool path and way points.
pub fn fig12(task: &BinPicking, dir: &Path) -> Result<Vec<PathBuf>> {
    let demo = task.demo();
    let robot = task.robot();
    if demo.joints.is_empty() {
        bail!("the bin-picking demonstration has no samples");
    }
    // Start, the samples closest to the intermediate way points, goal.
    let mut picks = vec![0];
    let inner = demo.way_points.len().saturating_sub(1);
    for w in demo.way_points.iter().take(inner).skip(1) {
        let dist = |p: &[f64; 3]| (0..3).map(|k| (p[k] - w[k]).powi(2)).sum::<f64>();
        let nearest = (0..demo.tool_path.len())
            .min_by(|&i, &j| dist(&demo.tool_path[i]).total_cmp(&dist(&demo.tool_path[j])));
        if let Some(i) = nearest {
            picks.push(i);
        }
    }
    picks.push(demo.joints.len() - 1);
    picks.dedup();
    let postures = picks
        .iter()
        .map(|&i| Ok(robot.frames(&demo.joints[i])?))
        .collect::<Result<Vec<_>>>()?;
    std::fs::create_dir_all(dir)?;
    save(&CellFigure { task, postures }, &dir.join("fig12-bin-cell"))
}

/// The motions of one inverse model to every test target.
struct Motions {
    label: String,
    /// Tool-point path and whether the motion was feasible, per target.
    paths: Vec<(Vec<[f64; 3]>, bool)>,
}

impl Motions {
    /// Executes `model` for every test target of `task`.
    fn of(task: &BinPicking, model: &dyn InverseModel, label: &str) -> Result<Self> {
        if model.input_dim() != task.outcome_dim() || model.output_dim() != task.action_dim() {
            bail!(
                "the {label} model maps {} to {} values; the bin-picking task needs {} to {}",
                model.input_dim(),
                model.output_dim(),
                task.outcome_dim(),
                task.action_dim()
            );
        }
        let set = task.test_set();
        let mut action = vec![0.0; model.output_dim()];
        let mut paths = Vec::with_capacity(set.targets.len());
        for target in &set.targets {
            let rollout = execute(task, model, target, &mut action);
            let Some(traj) = rollout.trajectory.as_ref() else {
                bail!("the bin-picking rollout returned no trajectory");
            };
            paths.push((task.tool_path(traj), rollout.feasible));
        }
        Ok(Motions {
            label: label.into(),
            paths,
        })
    }

    /// Number of feasible (collision-free) motions.
    fn free(&self) -> usize {
        self.paths.iter().filter(|p| p.1).count()
    }
}

/// Fig. 13: tool paths of two models, one column each, side view above top view.
struct PathFigure<'t> {
    task: &'t BinPicking,
    columns: [Motions; 2],
}

impl Figure for PathFigure<'_> {
    fn size(&self) -> (u32, u32) {
        (1100, 1000)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        let cell = self.task.cell();
        let targets = self.task.test_set().targets;
        let start = self.task.robot().frames(&self.task.demo().joints[0])?;
        let root = root
            .titled(
                &format!(
                    "Tool-point paths to the {} test targets (red: collision or joint range \
                     violated)",
                    targets.len()
                ),
                ("sans-serif", 20),
            )
            .map_err(plot_err)?;
        let areas = root.split_evenly((2, 2));
        for (row, view) in [View::Side, View::Top].into_iter().enumerate() {
            // The same ranges in both columns, for comparison.
            let mut bounds = cell_bounds(cell, view);
            for (a, b, r) in cell.capsules(&start) {
                bounds.add(view.project(a), r);
                bounds.add(view.project(b), r);
            }
            for m in &self.columns {
                for p in m.paths.iter().flat_map(|p| p.0.iter()) {
                    bounds.add(view.project(*p), 0.0);
                }
            }
            for (col, m) in self.columns.iter().enumerate() {
                let title = format!(
                    "{}: {}/{} collision-free — {}",
                    m.label,
                    m.free(),
                    m.paths.len(),
                    view.name()
                );
                let mut chart = geometric_chart(&areas[2 * row + col], &title, view, bounds)?;
                draw_cell(&mut chart, cell, view)?;
                draw_robot(&mut chart, cell, &start, view, RGBColor(175, 175, 175))?;
                // Collision-free paths first, colliding ones over them.
                for feasible in [true, false] {
                    let style = if feasible {
                        BLUE.mix(0.7).stroke_width(1)
                    } else {
                        COLLIDING.mix(0.8).stroke_width(1)
                    };
                    for (path, _) in m.paths.iter().filter(|p| p.1 == feasible) {
                        let pts = path
                            .iter()
                            .map(|&p| view.project(p))
                            .filter(|p| p.0.is_finite() && p.1.is_finite());
                        chart
                            .draw_series(LineSeries::new(pts, style))
                            .map_err(plot_err)?;
                    }
                }
                chart
                    .draw_series(
                        targets.iter().map(|t| {
                            Circle::new(view.project([t[0], t[1], t[2]]), 2, BLACK.filled())
                        }),
                    )
                    .map_err(plot_err)?;
                if row == 0 && col == 0 {
                    legend_line(&mut chart, "collision-free", BLUE, 2)?;
                    legend_line(&mut chart, "colliding", COLLIDING, 2)?;
                    legend_line(&mut chart, "start posture", RGBColor(175, 175, 175), 2)?;
                    chart
                        .draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())
                        .map_err(plot_err)?
                        .label("test targets")
                        .legend(|(x, y)| Circle::new((x + 11, y), 2, BLACK.filled()));
                    draw_legend(&mut chart, SeriesLabelPosition::UpperRight, 12)?;
                }
            }
        }
        Ok(())
    }
}

/// Fig. 13 (`fig13-bin-paths.svg`/`.png` in `dir`): the tool-point paths of the motions that
/// `baseline` (left) and `learned` (right) generate for the 64 test targets, in a side and a
/// top view; collision-free paths blue, infeasible ones (`!rollout.feasible`: a collision or a
/// joint range left at some step) red; the titles count the collision-free motions.
pub fn fig13(
    task: &BinPicking,
    baseline: &dyn InverseModel,
    learned: &dyn InverseModel,
    dir: &Path,
) -> Result<Vec<PathBuf>> {
    let columns = [
        Motions::of(task, baseline, "baseline")?,
        Motions::of(task, learned, "learned")?,
    ];
    std::fs::create_dir_all(dir)?;
    save(&PathFigure { task, columns }, &dir.join("fig13-bin-paths"))
}

/// One panel of Fig. 14: `(episode, median, p25, p75)` over trials, and the baseline's value.
struct CurvePanel {
    title: String,
    y_label: String,
    log_y: bool,
    points: Vec<(f64, f64, f64, f64)>,
    baseline: Option<f64>,
    trials: usize,
    legend: SeriesLabelPosition,
}

/// Fig. 14: learning curves, panels side by side.
struct CurveFigure {
    panels: Vec<CurvePanel>,
}

/// A tick label: as many decimals as the value's leading digit needs, trailing zeros removed.
fn tick(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let decimals = (-v.abs().log10().floor()).max(0.0) as usize;
    let s = format!("{v:.decimals$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').into()
    } else {
        s
    }
}

/// A label for a log axis at 1, 2 and 5 times a power of ten only (the axis has grid lines at
/// every integer multiple, whose labels would overlap).
fn log_tick(v: f64) -> String {
    if !(v > 0.0 && v.is_finite()) {
        return String::new();
    }
    let mantissa = v / 10f64.powf(v.log10().floor());
    let m = mantissa.round();
    if (mantissa - m).abs() < 1e-6 && [1.0, 2.0, 5.0].contains(&m) {
        tick(v)
    } else {
        String::new()
    }
}

/// Draws one learning-curve panel: axes, 25-75 % band, median line, dashed baseline, legend;
/// `(x0, x1)` is the episode range of the baseline line.
fn draw_curves<'a, DB, Y>(
    chart: &mut ChartContext<'a, DB, Cartesian2d<LogCoord<f64>, Y>>,
    panel: &CurvePanel,
    (x0, x1): (f64, f64),
) -> Result<()>
where
    DB: DrawingBackend + 'a,
    DB::ErrorType: 'static,
    Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    chart
        .configure_mesh()
        .x_desc("episode (log scale)")
        .y_desc(&panel.y_label)
        .x_label_formatter(&|v| log_tick(*v))
        .y_label_formatter(&|v| {
            if panel.log_y { log_tick(*v) } else { tick(*v) }
        })
        // Enough for the minor ticks (2, …, 9 × 10^k) of a log axis over a few decades.
        .y_labels(if panel.log_y { 30 } else { 11 })
        .label_style(("sans-serif", 13))
        .axis_desc_style(("sans-serif", 14))
        .light_line_style(WHITE.mix(0.0))
        .draw()
        .map_err(plot_err)?;
    let pts = &panel.points;
    let outline: Vec<(f64, f64)> = pts
        .iter()
        .map(|p| (p.0, p.3))
        .chain(pts.iter().rev().map(|p| (p.0, p.2)))
        .collect();
    let band = chart
        .draw_series(std::iter::once(Polygon::new(outline, ORANGE.mix(0.25))))
        .map_err(plot_err)?;
    // With one trial the band collapses onto the median: no legend entry then.
    if panel.trials > 1 {
        band.label("25-75 % over trials").legend(|(x, y)| {
            Rectangle::new([(x, y - 5), (x + 22, y + 5)], ORANGE.mix(0.25).filled())
        });
    }
    let trials = panel.trials;
    chart
        .draw_series(LineSeries::new(
            pts.iter().map(|p| (p.0, p.1)),
            ORANGE.stroke_width(2),
        ))
        .map_err(plot_err)?
        .label(format!(
            "skill babbling (median of {trials} trial{})",
            if trials == 1 { "" } else { "s" }
        ))
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 22, y)], ORANGE.stroke_width(2)));
    if let Some(b) = panel.baseline {
        chart
            .draw_series(DashedLineSeries::new(
                [(x0, b), (x1, b)],
                8,
                5,
                BLUE.stroke_width(2),
            ))
            .map_err(plot_err)?
            .label("baseline (DMP + IK goal)")
            .legend(|(x, y)| {
                DashedPathElement::new(vec![(x, y), (x + 22, y)], 6, 4, BLUE.stroke_width(2))
            });
    }
    draw_legend(chart, panel.legend.clone(), 13)?;
    Ok(())
}

impl Figure for CurveFigure {
    fn size(&self) -> (u32, u32) {
        (560 * self.panels.len() as u32, 440)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        let areas = root.split_evenly((1, self.panels.len()));
        for (panel, area) in self.panels.iter().zip(areas) {
            let pts = &panel.points;
            if pts.is_empty() {
                bail!("no data for the panel `{}`", panel.title);
            }
            let x0 = pts[0].0;
            let x1 = pts[pts.len() - 1].0.max(x0 * 1.5);
            let mut builder = ChartBuilder::on(&area);
            builder
                .caption(&panel.title, ("sans-serif", 17))
                .margin(14)
                .x_label_area_size(42)
                .y_label_area_size(66);
            let x_range = (x0..x1 * 1.05).log_scale();
            if panel.log_y {
                let values = pts
                    .iter()
                    .flat_map(|p| [p.1, p.2, p.3])
                    .chain(panel.baseline)
                    .filter(|v| v.is_finite() && *v > 0.0);
                let (lo, hi) =
                    values.fold((f64::INFINITY, 0.0f64), |(a, b), v| (a.min(v), b.max(v)));
                let (lo, hi) = if lo <= hi { (lo, hi) } else { (1e-3, 1.0) };
                // Whole decades (plotters puts the minor ticks of a log axis only above its
                // first power of ten), a little wider so that rounding in plotters cannot skip
                // the first or the last.
                let lo = 10f64.powf((lo / 1.2).log10().floor()) * (1.0 - 1e-6);
                let hi = 10f64.powf((hi * 1.2).log10().ceil()) * (1.0 + 1e-6);
                let mut chart = builder
                    .build_cartesian_2d(x_range, (lo..hi).log_scale())
                    .map_err(plot_err)?;
                draw_curves(&mut chart, panel, (x0, x1 * 1.05))?;
            } else {
                let mut chart = builder
                    .build_cartesian_2d(x_range, 0.0..105.0)
                    .map_err(plot_err)?;
                draw_curves(&mut chart, panel, (x0, x1 * 1.05))?;
            }
        }
        Ok(())
    }
}

/// Median and quartiles over trials of `value` at every evaluated episode ≥ 1, as
/// `(episode, median, p25, p75)`; non-finite values (and, for a log axis, values ≤ 0) are left
/// out, episodes without any value too.
fn over_trials(
    trials: &[Vec<Evaluation>],
    value: &dyn Fn(&Evaluation) -> Option<f64>,
    positive: bool,
) -> Vec<(f64, f64, f64, f64)> {
    let mut episodes: Vec<u64> = trials.iter().flatten().map(|e| e.episode).collect();
    episodes.sort_unstable();
    episodes.dedup();
    episodes
        .into_iter()
        // Episode 0 (the untrained model: the demonstration's DMP for every target) has no
        // place on a logarithmic episode axis; plotting it at the first tick would put two
        // different models at one abscissa, so the curves start at the first evaluation after
        // training began (episode 100 with the default schedule).
        .filter(|&ep| ep >= 1)
        .filter_map(|ep| {
            let mut v: Vec<f64> = trials
                .iter()
                .filter_map(|t| t.iter().find(|e| e.episode == ep))
                .filter_map(value)
                .filter(|v| v.is_finite() && (!positive || *v > 0.0))
                .collect();
            if v.is_empty() {
                return None;
            }
            v.sort_unstable_by(f64::total_cmp);
            Some((
                ep as f64,
                percentile(&v, 0.5),
                percentile(&v, 0.25),
                percentile(&v, 0.75),
            ))
        })
        .collect()
}

/// Median reaching error of an evaluation's first test set, in cm.
fn median_error_cm(e: &Evaluation) -> Option<f64> {
    e.sets.first().map(|s| 100.0 * s.error.median)
}

/// Share of collision-free motions on an evaluation's first test set, in %.
fn collision_free_percent(e: &Evaluation) -> Option<f64> {
    e.sets
        .first()
        .and_then(|s| s.rollout_metrics.get(&MetricKey::COLLISION_FREE))
        .map(|v| 100.0 * v)
}

/// Fig. 14 (`fig14-bin-learning.svg`/`.png` in `dir`): the reaching error (left: median over
/// trials of each trial's median error on the first test set, in cm, log scale) and the share of
/// collision-free motions (right, %) against episodes (log scale, from the first evaluation
/// after episode 0), with 25-75 % bands over trials; `trials` holds one evaluation history per
/// trial (`Evaluator::history`, with the `collision_free` rollout metric). The baseline, when
/// given, is a dashed horizontal line in both panels.
pub fn fig14(
    trials: &[Vec<Evaluation>],
    baseline: Option<&Evaluation>,
    dir: &Path,
) -> Result<Vec<PathBuf>> {
    if trials.iter().all(|t| t.is_empty()) {
        bail!("no evaluations for the bin-picking learning curves");
    }
    if !trials
        .iter()
        .flatten()
        .any(|e| collision_free_percent(e).is_some())
    {
        bail!(
            "the evaluations hold no `{}` rollout metric",
            MetricKey::COLLISION_FREE
        );
    }
    let n = trials.iter().filter(|t| !t.is_empty()).count();
    let name = trials
        .iter()
        .flatten()
        .find_map(|e| e.sets.first())
        .map_or_else(String::new, |s| format!(" ({})", s.name));
    let panels = vec![
        CurvePanel {
            title: format!("Reaching error{name}"),
            y_label: "median reaching error [cm] (log scale)".into(),
            log_y: true,
            points: over_trials(trials, &median_error_cm, true),
            baseline: baseline
                .and_then(median_error_cm)
                .filter(|v| v.is_finite() && *v > 0.0),
            trials: n,
            legend: SeriesLabelPosition::MiddleRight,
        },
        CurvePanel {
            title: format!("Collision-free motions{name}"),
            y_label: "collision-free motions [%]".into(),
            log_y: false,
            points: over_trials(trials, &collision_free_percent, false),
            baseline: baseline
                .and_then(collision_free_percent)
                .filter(|v| v.is_finite()),
            trials: n,
            legend: SeriesLabelPosition::LowerRight,
        },
    ];
    std::fs::create_dir_all(dir)?;
    save(&CurveFigure { panels }, &dir.join("fig14-bin-learning"))
}
