//! The fixed test targets of the planar arms and a dense sample of their workspace, both from a
//! raster of the reachable set.
//!
//! The test targets follow docs/design.md §3: the reachable set is estimated by sampling the
//! kinematics with a private fixed-seed generator (never the run's), rastered, and a square grid
//! is kept where it lies at least a margin inside that raster, with the grid spacing chosen so
//! that exactly the requested number of points remain.

use super::PlanarArm;
use crate::core::{Monitor, Unwatched};
use crate::error::{Error, Result, check};
use crate::evaluation::TestSet;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::PI;
use std::sync::{Arc, Mutex, PoisonError};

/// The test targets of docs/design.md §3 for `arm`: the points of a square grid that lie more than `margin`
/// inside the reachable set, with the spacing chosen so that exactly `count` points remain.
///
/// The reachable set is rastered with cells of reach/400 (2.5 mm for the 1 m paper arms) from
/// about 0.5 million postures of a private fixed-seed generator; a point's depth is its distance
/// to the nearest unreachable cell, interpolated between cell centres. The grid is axis-aligned
/// and anchored on the centroid `c` of the region deeper than `margin`: its points are
/// `c + s·(i + 0.207…, j + 0.309…)` for integers `i, j` (the offsets keep symmetric points from
/// crossing the margin together, which would make counts jump over `count`). Spacings `s` are
/// scanned from coarse to fine in relative steps of 2·10⁻⁴ (bisected where the count changes by
/// more than one), and the middle of the longest run of spacings that leaves exactly `count`
/// points is taken, so that the set does not hinge on one point at the margin. Targets are
/// ordered by row (ascending y), then by x.
///
/// Fails if `margin` is negative or leaves no point, if `count` is 0, or if no spacing gives
/// exactly `count` points. Deterministic: the same arm gives the same set on every call.
pub fn reaching_targets(arm: &PlanarArm, margin: f64, count: usize) -> Result<TestSet> {
    check::non_negative("test target margin", margin)?;
    check::at_least("test target count", count, 1)?;
    ReachRaster::new(arm, &Unwatched)?.grid_targets(margin, count)
}

/// The two 76-target sets of the paper's planar-arm figures: margin 5 cm (primary) and 10 cm.
pub fn paper_test_sets(arm: &PlanarArm) -> Result<Vec<TestSet>> {
    let raster = ReachRaster::new(arm, &Unwatched)?;
    Ok(vec![
        raster.grid_targets(0.05, 76)?,
        raster.grid_targets(0.10, 76)?,
    ])
}

/// An arm's sampled reachable workspace, from one raster: the test sets of docs/design.md §3 and a
/// dense sample of the true workspace for the workspace-model coverage of Sect. 4.3.
#[derive(Clone, Debug)]
pub struct ArmWorkspace {
    /// The two 76-target sets, as [`paper_test_sets`].
    pub test_sets: Vec<TestSet>,
    /// Centres of the reachable raster cells, every second cell per direction (5 mm apart for
    /// the paper arms: the covered share then differs from the full raster's by far less than
    /// a percent, at a quarter of the cost).
    pub points: Vec<[f64; 2]>,
}

/// The test sets and the workspace sample of `arm`, from one raster. The raster of a long arm
/// takes a while (about a minute for 1000 joints), so it stops early with
/// [`Error::Cancelled`] once `monitor` asks.
///
/// The result depends on the arm alone, so the process keeps the latest [`CACHED_ARMS`] arms'
/// workspaces and hands out copies: a study runs many trials of the same arms (the scaling
/// study 20 of each of 5 arms), and rastering took 0.11 s for 10 joints to 0.40 s for 50,
/// about a third of the scaling study's run time. Trials that start together wait for the one
/// that rasters their arm.
pub fn paper_workspace(arm: &PlanarArm, monitor: &dyn Monitor) -> Result<ArmWorkspace> {
    let slot = {
        let mut cache = WORKSPACES.lock().unwrap_or_else(PoisonError::into_inner);
        match cache.iter().find(|(a, _)| a == arm) {
            Some((_, slot)) => Arc::clone(slot),
            None => {
                if cache.len() == CACHED_ARMS {
                    cache.remove(0);
                }
                let slot = Arc::new(Mutex::new(None));
                cache.push((arm.clone(), Arc::clone(&slot)));
                slot
            }
        }
    };
    // A panic while rastering leaves the slot empty, so a poisoned lock is still usable.
    let mut cached = slot.lock().unwrap_or_else(PoisonError::into_inner);
    if let Some(ws) = &*cached {
        return Ok(ws.clone());
    }
    let ws = rasterise_workspace(arm, monitor)?;
    *cached = Some(ws.clone());
    Ok(ws)
}

/// How many arms' workspaces [`paper_workspace`] keeps (about 1.2 MB each for the paper arms).
pub const CACHED_ARMS: usize = 16;

/// One slot per arm, filled by the first caller; see [`paper_workspace`].
type WorkspaceSlot = Arc<Mutex<Option<ArmWorkspace>>>;

/// The arms whose workspaces [`paper_workspace`] has rastered, oldest first.
static WORKSPACES: Mutex<Vec<(PlanarArm, WorkspaceSlot)>> = Mutex::new(Vec::new());

/// [`paper_workspace`] without the cache.
fn rasterise_workspace(arm: &PlanarArm, monitor: &dyn Monitor) -> Result<ArmWorkspace> {
    let raster = ReachRaster::new(arm, monitor)?;
    let test_sets = vec![
        raster.grid_targets(0.05, 76)?,
        raster.grid_targets(0.10, 76)?,
    ];
    let mut points = Vec::new();
    for iy in (0..raster.n).step_by(2) {
        for ix in (0..raster.n).step_by(2) {
            if raster.depth[iy * raster.n + ix] > 0.0 {
                let c = |i: usize| -raster.half + (i as f64 + 0.5) * raster.cell;
                points.push([c(ix), c(iy)]);
            }
        }
    }
    Ok(ArmWorkspace { test_sets, points })
}

/// The 41 test heights of Sect. 4.1, evenly spaced in [−1, 1] m (each a 1-element target).
pub fn height_targets() -> TestSet {
    const N: usize = 41;
    let step = 2.0 / (N - 1) as f64;
    TestSet {
        // −1 + 2k/40 rather than −1 + k·step, so that both ends are exactly ±1.
        targets: (0..N)
            .map(|k| vec![-1.0 + 2.0 * k as f64 / (N - 1) as f64])
            .collect(),
        spacing: step,
        margin: 0.0,
        name: "heights41".into(),
        point_dim: None,
    }
}

/// "margin5cm" for 0.05; fractional centimetres keep up to 3 decimals ("margin2.5cm").
fn margin_name(margin: f64) -> String {
    let cm = (margin * 100.0 * 1000.0).round() / 1000.0;
    format!("margin{cm}cm")
}

/// Raster cells across the arm's reach (cell = reach / 400: 2.5 mm for the 1 m paper arms).
const CELLS_PER_REACH: f64 = 400.0;
/// Seed of the private generator of the kinematics samples (any constant: the sets must not
/// depend on a run's seed).
const SAMPLE_SEED: u64 = 0x5b1b_b11e_a7a5_e7c0;
/// Joint angles are drawn from 2^12 levels per range, both limits included, so that each joint
/// costs one table look-up and a complex product instead of a `sin_cos`.
const LEVEL_BITS: u32 = 12;
/// Kinematics samples: a base (the interior) plus some per joint after the first (the boundary
/// families grow with the joints). Against 20 to 100 times as many samples, the area lying 5 cm
/// inside differs by < 0.1 % for 2 to 50 joints, i.e. the boundary by well under a cell.
const SAMPLES_BASE: usize = 400_000;
/// See [`SAMPLES_BASE`].
const SAMPLES_PER_JOINT: usize = 10_000;
/// Largest enclosed gap of the raster that is taken for a gap between samples (64 cells: 4 cm²
/// for the paper arms, whose one true hole, in front of the base of the 2-joint arm, has 12 000).
const MAX_HOLE_CELLS: usize = 64;

/// The reachable set of an arm on a square raster, with each cell's distance to the unreachable.
struct ReachRaster {
    /// Cell size.
    cell: f64,
    /// The raster covers [−half, half]² around the base.
    half: f64,
    /// Cells per side.
    n: usize,
    /// Per cell (row-major, rows along y): distance from its centre to the nearest unreachable
    /// cell's centre; 0 for unreachable cells.
    depth: Vec<f64>,
}

impl ReachRaster {
    fn new(arm: &PlanarArm, monitor: &dyn Monitor) -> Result<Self> {
        let samples = SAMPLES_BASE + SAMPLES_PER_JOINT * (arm.dof() - 1);
        ReachRaster::with_samples(arm, samples, monitor)
    }

    /// Rasters the reachable set from `samples` postures.
    ///
    /// Joint 1 rotates everything beyond it about the base, so the reachable set is the union,
    /// over the postures of joints 2..N (joint 1 at 0), of the arcs swept by their tip over joint
    /// 1's range. The tips are binned in polar coordinates, each ring is dilated by that range
    /// (exact, and it closes the gaps between samples along the arcs), and the Cartesian raster
    /// reads the rings. Only the radial direction then needs dense samples.
    fn with_samples(arm: &PlanarArm, samples: usize, monitor: &dyn Monitor) -> Result<Self> {
        let cell = arm.reach() / CELLS_PER_REACH;
        let polar = PolarMarks::sample(arm, cell, samples, monitor)?;
        Ok(ReachRaster::from_polar(arm, polar))
    }

    fn from_polar(arm: &PlanarArm, polar: PolarMarks) -> Self {
        let reach = arm.reach();
        let cell = polar.dr;
        let (lo1, hi1) = (arm.bounds.lower()[0], arm.bounds.upper()[0]);
        let rings = polar.swept(lo1, hi1);

        // Two empty cells beyond the reach on every side, so that the distance transform always
        // finds an unreachable cell and grid points never fall outside the raster.
        let half = reach + 2.0 * cell;
        let n = (2.0 * half / cell).ceil() as usize;
        let mut reachable = vec![false; n * n];
        for iy in 0..n {
            let y = -half + (iy as f64 + 0.5) * cell;
            for ix in 0..n {
                let x = -half + (ix as f64 + 0.5) * cell;
                reachable[iy * n + ix] = polar.contains(&rings, x, y);
            }
        }
        fill_small_holes(&mut reachable, n, MAX_HOLE_CELLS);
        ReachRaster {
            cell,
            half,
            n,
            depth: distance_transform(&reachable, n)
                .into_iter()
                .map(|d2| d2.sqrt() * cell)
                .collect(),
        }
    }

    /// How far `(x, y)` lies inside the reachable set: the cell depths interpolated bilinearly
    /// between the four nearest cell centres, less half a cell (a centre's distance to the
    /// boundary between its nearest unreachable cell and the reachable one next to it); 0 or less
    /// outside the raster or in an unreachable cell.
    ///
    /// Interpolation makes the depth continuous, so that grid points cross the margin one at a
    /// time as the spacing changes; with the depth of the cell alone every point of a grid
    /// column would change cell at the same spacings, and counts would jump past the target.
    fn depth_at(&self, x: f64, y: f64) -> f64 {
        let u = (x + self.half) / self.cell;
        let v = (y + self.half) / self.cell;
        // The border cells are unreachable, so any reachable cell has all four neighbours.
        if !(u >= 1.0 && v >= 1.0 && u < (self.n - 1) as f64 && v < (self.n - 1) as f64) {
            return 0.0;
        }
        let n = self.n;
        if self.depth[v as usize * n + u as usize] == 0.0 {
            return 0.0;
        }
        let (u, v) = (u - 0.5, v - 0.5);
        let (i, j) = (u.floor() as usize, v.floor() as usize);
        let (tx, ty) = (u - i as f64, v - j as f64);
        let d = |i: usize, j: usize| self.depth[j * n + i];
        let below = d(i, j) + (d(i + 1, j) - d(i, j)) * tx;
        let above = d(i, j + 1) + (d(i + 1, j + 1) - d(i, j + 1)) * tx;
        below + (above - below) * ty - 0.5 * self.cell
    }

    /// The points `c + s·(i + a, j + b)` (integers `i, j`, `(a, b)` = [`GRID_OFFSET`]) in the
    /// grid's box that lie more than its margin inside, ordered by row then x; pushes them to
    /// `out` if given, returns how many.
    fn grid_points(&self, grid: &Grid, s: f64, mut out: Option<&mut Vec<Vec<f64>>>) -> usize {
        let cx = grid.centre[0] + GRID_OFFSET[0] * s;
        let cy = grid.centre[1] + GRID_OFFSET[1] * s;
        let (i0, i1) = (
            ((grid.lo[0] - cx) / s).ceil() as i64,
            ((grid.hi[0] - cx) / s).floor() as i64,
        );
        let (j0, j1) = (
            ((grid.lo[1] - cy) / s).ceil() as i64,
            ((grid.hi[1] - cy) / s).floor() as i64,
        );
        let mut found = 0;
        for j in j0..=j1 {
            for i in i0..=i1 {
                let (x, y) = (cx + i as f64 * s, cy + j as f64 * s);
                if self.depth_at(x, y) > grid.margin {
                    found += 1;
                    if let Some(o) = out.as_deref_mut() {
                        o.push(vec![x, y]);
                    }
                }
            }
        }
        found
    }

    fn grid_targets(&self, margin: f64, count: usize) -> Result<TestSet> {
        // The cells deep enough: their area sets the scale of the spacing, their centroid
        // anchors the grid, their bounding box (one cell wider) bounds the points to test.
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        let (mut deep, mut sum) = (0usize, [0.0; 2]);
        for (c, &d) in self.depth.iter().enumerate() {
            if d - 0.5 * self.cell > margin {
                let p = [
                    -self.half + ((c % self.n) as f64 + 0.5) * self.cell,
                    -self.half + ((c / self.n) as f64 + 0.5) * self.cell,
                ];
                deep += 1;
                for k in 0..2 {
                    sum[k] += p[k];
                    lo[k] = lo[k].min(p[k] - self.cell);
                    hi[k] = hi[k].max(p[k] + self.cell);
                }
            }
        }
        if deep == 0 {
            return Err(Error::setting(
                "test target margin",
                margin,
                "less than the depth of the reachable set",
            ));
        }
        let grid = Grid {
            centre: [sum[0] / deep as f64, sum[1] / deep as f64],
            lo,
            hi,
            margin,
        };
        let count_at = |s: f64| self.grid_points(&grid, s, None);

        // From about count/9 points (3 times the spacing the area suggests) on, until well past
        // `count`; every run of spacings that leaves exactly `count` points is noted.
        let s0 = (deep as f64 * self.cell * self.cell / count as f64).sqrt();
        let (s_first, s_last, ratio): (f64, f64, f64) = (3.0 * s0, s0 / 3.0, 1.0 - 2e-4);
        let mut prev = (s_first, count_at(s_first));
        let mut run = (prev.1 == count).then_some((s_first, s_first));
        let mut best: Option<(f64, f64)> = None;
        let mut steps = Vec::new();
        let mut close_run = |run: &mut Option<(f64, f64)>| {
            let longer =
                |&(first, last): &(f64, f64)| best.is_none_or(|(f, l)| first / last > f / l);
            if let Some(r) = run.take().filter(longer) {
                best = Some(r);
            }
        };
        for k in 1.. {
            let s = s_first * ratio.powi(k);
            if s < s_last || prev.1 > 2 * count + 8 {
                break;
            }
            let next = (s, count_at(s));
            steps.clear();
            refine(prev, next, &count_at, &mut steps);
            for &(si, ci) in &steps {
                if ci == count {
                    run = Some((run.map_or(si, |r| r.0), si));
                } else {
                    close_run(&mut run);
                }
            }
            prev = next;
        }
        close_run(&mut run);
        let Some((first, last)) = best else {
            return Err(Error::setting(
                "test target count",
                count,
                format!(
                    "a number of grid points that some spacing leaves at margin {margin} (try a neighbour)"
                ),
            ));
        };
        let mid = (first * last).sqrt();
        // The count can change and change back between two scanned spacings.
        let spacing = if count_at(mid) == count { mid } else { first };
        let mut targets = Vec::with_capacity(count);
        self.grid_points(&grid, spacing, Some(&mut targets));
        Ok(TestSet {
            targets,
            spacing,
            margin,
            name: margin_name(margin),
            point_dim: None,
        })
    }
}

/// Offset of the test grid from the centroid, in spacings: irrational fractions, so that no
/// symmetry of the region (about an axis or a point through the centroid, or a circle around
/// it) maps grid points onto grid points. Symmetric points would cross the margin together as
/// the spacing changes, and counts would jump over the one asked for (with the grid through
/// the centroid, the 2-joint paper arm, symmetric about the x axis, never gives 76).
const GRID_OFFSET: [f64; 2] = [0.207_106_781_186_547_5, 0.309_016_994_374_947_4];

/// Where the test grid lies and how deep its points must be.
struct Grid {
    /// The centroid of the region deep enough.
    centre: [f64; 2],
    /// Box that holds every point deep enough.
    lo: [f64; 2],
    /// See `lo`.
    hi: [f64; 2],
    margin: f64,
}

/// Pushes to `out`, by decreasing spacing, the spacings (with their counts) between `a` and `b`
/// (exclusive, `a` the larger) needed to see every count in between, then `b`: steps where the
/// count changes by more than one are bisected.
fn refine(
    a: (f64, usize),
    b: (f64, usize),
    count_at: &impl Fn(f64) -> usize,
    out: &mut Vec<(f64, usize)>,
) {
    if a.1.abs_diff(b.1) > 1 && a.0 - b.0 > 1e-12 * a.0 {
        let m = 0.5 * (a.0 + b.0);
        let mid = (m, count_at(m));
        refine(a, mid, count_at, out);
        refine(mid, b, count_at, out);
    } else {
        out.push(b);
    }
}

/// Angle levels (0 = lower limit, `2^LEVEL_BITS − 1` = upper) of joints 2..N for posture `s`.
///
/// A point on the boundary of the reachable set has every joint at a limit except those whose
/// motion moves the tip along the boundary, and those lie on the line through the tip normal to
/// it: generically a single free joint. So two thirds of the postures put every joint at a limit
/// but one uniform joint, with the limits either drawn independently or in 1 to 4 runs
/// (stretched, fully curled, curled then stretched, …: the patterns independent draws almost
/// never produce with many joints). The other third fill the interior: each joint at its lower
/// limit with probability 1/4, at its upper with 1/4, else uniform.
fn draw_posture(rng: &mut ChaCha8Rng, s: usize, level: &mut [usize]) {
    let top = (1usize << LEVEL_BITS) - 1;
    let uniform = |u: u32| (u >> (32 - LEVEL_BITS)) as usize;
    let n = level.len();
    match s % 3 {
        0 => {
            for l in level.iter_mut() {
                let u = rng.next_u32();
                *l = match u & 3 {
                    0 => 0,
                    1 => top,
                    _ => uniform(u),
                };
            }
            return;
        }
        1 => {
            for l in level.iter_mut() {
                *l = if rng.next_u32() & 1 == 0 { 0 } else { top };
            }
        }
        _ => {
            let cuts = (rng.next_u32() % 4) as usize;
            let mut ends = [n; 4];
            for e in ends.iter_mut().take(cuts) {
                *e = rng.next_u32() as usize % (n + 1);
            }
            ends[..cuts].sort_unstable();
            let mut limit = if rng.next_u32() & 1 == 0 { 0 } else { top };
            let mut start = 0;
            for &end in &ends[..=cuts] {
                level[start..end].fill(limit);
                limit = top - limit;
                start = end;
            }
        }
    }
    let free = rng.next_u32() as usize % n;
    level[free] = uniform(rng.next_u32());
}

/// Tips of the arm's postures with joint 1 at 0, binned in polar coordinates around the base.
///
/// Ring `i` holds the radii nearest to `i·dr`, angular bin `j` the angles in
/// `[−π + j·dphi, −π + (j+1)·dphi)`; lookups use the same rule, so a cell is marked when its
/// centre is within half a bin of a sample, without an outward bias.
struct PolarMarks {
    /// Ring width.
    dr: f64,
    /// Angular bin width.
    dphi: f64,
    nr: usize,
    nphi: usize,
    /// Ring-major: `marks[ir * nphi + jphi]`.
    marks: Vec<bool>,
}

impl PolarMarks {
    /// Bins the tips of `samples` postures of joints 2..N (see [`draw_posture`]) drawn from
    /// the fixed-seed generator.
    /// Polls `monitor` every few thousand samples: the samples grow with the joints, and their
    /// cost with the joints too, so a 1000-joint arm takes about a minute.
    fn sample(arm: &PlanarArm, dr: f64, samples: usize, monitor: &dyn Monitor) -> Result<Self> {
        let reach = arm.reach();
        let nr = (reach / dr).round() as usize + 2;
        // Arc of a bin at full reach ≤ one ring width.
        let nphi = ((2.0 * PI * reach / dr).ceil() as usize).max(8);
        let dphi = 2.0 * PI / nphi as f64;
        let mut marks = vec![false; nr * nphi];
        let mut mark = |x: f64, y: f64| {
            let ir = ((x.hypot(y) / dr).round() as usize).min(nr - 1);
            let jphi = (((y.atan2(x) + PI) / dphi) as usize).min(nphi - 1);
            marks[ir * nphi + jphi] = true;
        };

        let lengths = arm.lengths();
        let shape = lengths.len() - 1;
        if shape == 0 {
            mark(lengths[0], 0.0);
            return Ok(PolarMarks {
                dr,
                dphi,
                nr,
                nphi,
                marks,
            });
        }
        let levels = 1usize << LEVEL_BITS;
        // One (cos, sin) table per distinct joint range (the paper arms share one).
        let mut ranges: Vec<(f64, f64)> = Vec::new();
        let mut tables: Vec<Vec<[f64; 2]>> = Vec::new();
        let mut table_of = Vec::with_capacity(shape);
        for j in 1..=shape {
            let range = (arm.bounds.lower()[j], arm.bounds.upper()[j]);
            let t = match ranges.iter().position(|&r| r == range) {
                Some(t) => t,
                None => {
                    ranges.push(range);
                    tables.push(
                        (0..levels)
                            .map(|k| {
                                let a =
                                    range.0 + (range.1 - range.0) * k as f64 / (levels - 1) as f64;
                                let (s, c) = a.sin_cos();
                                [c, s]
                            })
                            .collect(),
                    );
                    ranges.len() - 1
                }
            };
            table_of.push(t);
        }

        let mut rng = ChaCha8Rng::seed_from_u64(SAMPLE_SEED);
        let mut level = vec![0usize; shape];
        for s in 0..samples {
            if s % 4096 == 0 {
                monitor.check_stop("the reach raster of the arm (its test targets)")?;
            }
            draw_posture(&mut rng, s, &mut level);
            let (mut c, mut sn) = (1.0, 0.0);
            let (mut x, mut y) = (lengths[0], 0.0);
            for j in 0..shape {
                let [tc, ts] = tables[table_of[j]][level[j]];
                (c, sn) = (c * tc - sn * ts, sn * tc + c * ts);
                x += lengths[j + 1] * c;
                y += lengths[j + 1] * sn;
            }
            mark(x, y);
        }
        Ok(PolarMarks {
            dr,
            dphi,
            nr,
            nphi,
            marks,
        })
    }

    /// The marks of every ring dilated by rotations in `[lo, hi]` (joint 1's range): bin `j`
    /// is set when its centre is a rotation of a marked bin's centre.
    fn swept(&self, lo: f64, hi: f64) -> Vec<bool> {
        let n = self.nphi;
        let mut out = vec![false; self.marks.len()];
        let (mut d_lo, mut d_hi) = (
            (lo / self.dphi).ceil() as i64,
            (hi / self.dphi).floor() as i64,
        );
        if d_hi < d_lo {
            // A range narrower than a bin: the rotation nearest to its middle.
            d_lo = (0.5 * (lo + hi) / self.dphi).round() as i64;
            d_hi = d_lo;
        }
        let full = d_hi - d_lo + 1 >= n as i64;
        let mut diff = vec![0i32; n + 1];
        for (ring, swept) in self.marks.chunks_exact(n).zip(out.chunks_exact_mut(n)) {
            if !ring.contains(&true) {
                continue;
            }
            if full {
                swept.fill(true);
                continue;
            }
            diff.fill(0);
            for k in (0..n).filter(|&k| ring[k]) {
                // Circular interval [k + d_lo, k + d_hi], split where it wraps.
                let a = (k as i64 + d_lo).rem_euclid(n as i64) as usize;
                let len = (d_hi - d_lo) as usize;
                if a + len < n {
                    diff[a] += 1;
                    diff[a + len + 1] -= 1;
                } else {
                    diff[a] += 1;
                    diff[n] -= 1;
                    diff[0] += 1;
                    diff[a + len + 1 - n] -= 1;
                }
            }
            let mut acc = 0;
            for (s, d) in swept.iter_mut().zip(&diff) {
                acc += d;
                *s = acc > 0;
            }
        }
        out
    }

    /// Whether the swept rings hold `(x, y)`.
    fn contains(&self, rings: &[bool], x: f64, y: f64) -> bool {
        let ir = (x.hypot(y) / self.dr).round() as usize;
        if ir >= self.nr {
            return false;
        }
        let jphi = (((y.atan2(x) + PI) / self.dphi) as usize).min(self.nphi - 1);
        rings[ir * self.nphi + jphi]
    }
}

/// Marks as reachable every enclosed component of unreachable cells (4-connected, not touching
/// the raster's edge) of at most `max_cells` cells, and returns the sizes of all enclosed ones.
///
/// Such specks are gaps between samples, not holes of the workspace, and a single one would
/// cost every grid point within the margin of it.
fn fill_small_holes(reachable: &mut [bool], n: usize, max_cells: usize) -> Vec<usize> {
    // 0 = not visited, 1 = connected to the edge, 2 = visited enclosed.
    let mut state = vec![0u8; n * n];
    let mut stack = Vec::new();
    let neighbours = |c: usize| {
        let (x, y) = (c % n, c / n);
        [
            (x > 0).then(|| c - 1),
            (x + 1 < n).then(|| c + 1),
            (y > 0).then(|| c - n),
            (y + 1 < n).then(|| c + n),
        ]
    };
    for c in 0..n * n {
        let (x, y) = (c % n, c / n);
        if (x == 0 || y == 0 || x + 1 == n || y + 1 == n) && !reachable[c] && state[c] == 0 {
            state[c] = 1;
            stack.push(c);
            while let Some(c) = stack.pop() {
                for d in neighbours(c).into_iter().flatten() {
                    if !reachable[d] && state[d] == 0 {
                        state[d] = 1;
                        stack.push(d);
                    }
                }
            }
        }
    }
    let mut sizes = Vec::new();
    let mut component = Vec::new();
    for c in 0..n * n {
        if reachable[c] || state[c] != 0 {
            continue;
        }
        component.clear();
        state[c] = 2;
        stack.push(c);
        while let Some(c) = stack.pop() {
            component.push(c);
            for d in neighbours(c).into_iter().flatten() {
                if !reachable[d] && state[d] == 0 {
                    state[d] = 2;
                    stack.push(d);
                }
            }
        }
        sizes.push(component.len());
        if component.len() <= max_cells {
            for &h in &component {
                reachable[h] = true;
            }
        }
    }
    sizes
}

/// Exact squared Euclidean distance transform (Felzenszwalb & Huttenlocher 2012) of an `n × n`
/// raster: for each cell, the squared distance in cells to the nearest `false` cell.
fn distance_transform(reachable: &[bool], n: usize) -> Vec<f64> {
    // Finite stand-in for infinity: keeps the parabola intersections free of inf − inf.
    const FAR: f64 = 1e20;
    let mut grid: Vec<f64> = reachable
        .iter()
        .map(|&r| if r { FAR } else { 0.0 })
        .collect();
    let mut f = vec![0.0; n];
    let mut d = vec![0.0; n];
    let mut v = vec![0usize; n];
    let mut z = vec![0.0; n + 1];
    for row in grid.chunks_exact_mut(n) {
        f.copy_from_slice(row);
        edt_1d(&f, &mut d, &mut v, &mut z);
        row.copy_from_slice(&d);
    }
    for col in 0..n {
        for (i, fi) in f.iter_mut().enumerate() {
            *fi = grid[i * n + col];
        }
        edt_1d(&f, &mut d, &mut v, &mut z);
        for (i, di) in d.iter().enumerate() {
            grid[i * n + col] = *di;
        }
    }
    grid
}

/// One pass of the distance transform: `d[q] = min_p (q − p)² + f[p]` (lower envelope of
/// parabolas); `v` and `z` are scratch of lengths n and n + 1.
fn edt_1d(f: &[f64], d: &mut [f64], v: &mut [usize], z: &mut [f64]) {
    let n = f.len();
    let meet = |q: usize, p: usize| {
        let (qf, pf) = (q as f64, p as f64);
        ((f[q] + qf * qf) - (f[p] + pf * pf)) / (2.0 * (qf - pf))
    };
    let mut k = 0;
    v[0] = 0;
    z[0] = f64::NEG_INFINITY;
    z[1] = f64::INFINITY;
    for q in 1..n {
        let mut s = meet(q, v[k]);
        while s <= z[k] {
            k -= 1;
            s = meet(q, v[k]);
        }
        k += 1;
        v[k] = q;
        z[k] = s;
        z[k + 1] = f64::INFINITY;
    }
    k = 0;
    for (q, dq) in d.iter_mut().enumerate() {
        while z[k + 1] < q as f64 {
            k += 1;
        }
        let dx = q as f64 - v[k] as f64;
        *dq = dx * dx + f[v[k]];
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tasks::planar_arm::ArmHeight;
    use rand::RngExt;
    use std::sync::OnceLock;

    fn norm(p: &[f64]) -> f64 {
        p.iter().map(|v| v * v).sum::<f64>().sqrt()
    }
    /// The paper's two 10-joint sets, made once for all tests.
    fn ten_joint_sets() -> &'static [TestSet] {
        static SETS: OnceLock<Vec<TestSet>> = OnceLock::new();
        SETS.get_or_init(|| paper_test_sets(&PlanarArm::paper(10).unwrap()).unwrap())
    }

    /// Whether some posture within the joint ranges puts the tip within `tol` of `target`:
    /// damped least squares projected on the joint box, from the home posture and then from
    /// random postures. Independent of the raster, so it checks the test sets from outside.
    fn reachable(arm: &PlanarArm, target: [f64; 2], tol: f64) -> bool {
        let n = arm.dof();
        let (lo, hi) = (arm.bounds().lower(), arm.bounds().upper());
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        for attempt in 0..60 {
            let mut q: Vec<f64> = if attempt == 0 {
                arm.home_posture()
            } else {
                (0..n)
                    .map(|i| lo[i] + (hi[i] - lo[i]) * rng.random_range(0.0..1.0))
                    .collect()
            };
            for _ in 0..400 {
                let p = arm.joint_positions(&q);
                let tip = p[n];
                let e = [target[0] - tip[0], target[1] - tip[1]];
                if norm(&e) < tol {
                    return true;
                }
                // Column k of the Jacobian: the tip's velocity when joint k turns.
                let mut cols: Vec<[f64; 2]> = (0..n)
                    .map(|k| [-(tip[1] - p[k][1]), tip[0] - p[k][0]])
                    .collect();
                let mut dq = vec![0.0; n];
                for _pass in 0..2 {
                    let (mut a, mut b, mut c) = (1e-4, 0.0, 1e-4);
                    for j in &cols {
                        a += j[0] * j[0];
                        b += j[0] * j[1];
                        c += j[1] * j[1];
                    }
                    let det = a * c - b * b;
                    let w = [(c * e[0] - b * e[1]) / det, (a * e[1] - b * e[0]) / det];
                    for k in 0..n {
                        dq[k] = cols[k][0] * w[0] + cols[k][1] * w[1];
                    }
                    // Joints pressed against a limit leave the system and the step is redone.
                    let mut pinned = false;
                    for k in 0..n {
                        if (q[k] <= lo[k] && dq[k] < 0.0) || (q[k] >= hi[k] && dq[k] > 0.0) {
                            cols[k] = [0.0, 0.0];
                            pinned = true;
                        }
                    }
                    if !pinned {
                        break;
                    }
                }
                let step = dq.iter().fold(0.0f64, |m, d| m.max(d.abs()));
                let scale = if step > 0.2 { 0.2 / step } else { 1.0 };
                for k in 0..n {
                    q[k] = (q[k] + scale * dq[k]).clamp(lo[k], hi[k]);
                }
            }
        }
        false
    }
    #[test]
    fn height_targets_span_minus_one_to_one() {
        let set = height_targets();
        assert_eq!(set.targets.len(), 41);
        assert!(set.targets.iter().all(|t| t.len() == 1));
        assert_eq!(set.targets[0][0], -1.0);
        assert_eq!(set.targets[40][0], 1.0);
        assert_eq!(set.targets[20][0], 0.0);
        for w in set.targets.windows(2) {
            assert!((w[1][0] - w[0][0] - 0.05).abs() < 1e-12);
        }
        assert!((set.spacing - 0.05).abs() < 1e-15);
        assert_eq!(set.margin, 0.0);
    }

    #[test]
    fn ten_joint_sets_have_76_grid_points_each() {
        let sets = ten_joint_sets();
        assert_eq!(sets.len(), 2);
        for (set, (margin, name)) in sets.iter().zip([(0.05, "margin5cm"), (0.10, "margin10cm")]) {
            assert_eq!(set.targets.len(), 76, "{name}");
            assert_eq!((set.margin, set.name.as_str()), (margin, name));
            assert!(
                set.spacing > 0.05 && set.spacing < 0.3,
                "{name}: spacing {}",
                set.spacing
            );
            // One axis-aligned square grid: all offsets are whole multiples of the spacing.
            let o = &set.targets[0];
            for t in &set.targets {
                assert_eq!(t.len(), 2);
                for k in 0..2 {
                    let steps = (t[k] - o[k]) / set.spacing;
                    assert!(
                        (steps - steps.round()).abs() < 1e-9,
                        "{name}: {t:?} off the grid"
                    );
                }
            }
            let mut sorted = set.targets.clone();
            sorted.sort_by(|a, b| a[1].total_cmp(&b[1]).then(a[0].total_cmp(&b[0])));
            sorted.dedup();
            assert_eq!(
                sorted, set.targets,
                "{name}: distinct and ordered by row, then x"
            );
        }
        // The deeper set needs a finer grid to keep 76 points.
        assert!(sets[1].spacing < sets[0].spacing);
    }

    #[test]
    fn ten_joint_targets_lie_the_margin_inside() {
        let arm = PlanarArm::paper(10).unwrap();
        // The raster locates the boundary within about a cell (2.5 mm).
        let slack = 0.005;
        for set in ten_joint_sets() {
            for t in &set.targets {
                let r = set.margin - slack;
                assert!(
                    norm(t) <= 1.0 - r,
                    "{}: {t:?} is {} from the outer reach",
                    set.name,
                    1.0 - norm(t)
                );
                assert!(
                    reachable(&arm, [t[0], t[1]], 1e-4),
                    "{}: {t:?} not reachable",
                    set.name
                );
                for k in 0..8 {
                    let a = k as f64 * PI / 4.0;
                    let p = [t[0] + r * a.cos(), t[1] + r * a.sin()];
                    assert!(
                        reachable(&arm, p, 1e-4),
                        "{}: {p:?}, {r} from {t:?}, not reachable",
                        set.name
                    );
                }
            }
        }
        // The outer boundary of a paper arm is the unit circle: the 10 cm set keeps 10 cm off it.
        let outer = ten_joint_sets()[1]
            .targets
            .iter()
            .map(|t| norm(t))
            .fold(0.0, f64::max);
        assert!(outer <= 0.9 + 0.0025, "{outer}");
    }

    #[test]
    fn the_ik_check_can_fail() {
        let arm = PlanarArm::paper(10).unwrap();
        assert!(!reachable(&arm, [1.01, 0.0], 1e-4));
        // Below the lowest stretched posture: outside the joint ranges.
        let low = -0.3 * PI - 0.1;
        assert!(!reachable(&arm, [0.9 * low.cos(), 0.9 * low.sin()], 1e-4));
        assert!(reachable(&arm, [0.5, 0.3], 1e-4));
    }

    #[test]
    fn test_sets_are_deterministic() {
        let arm = PlanarArm::paper(10).unwrap();
        let again = reaching_targets(&arm, 0.05, 76).unwrap();
        assert_eq!(again, ten_joint_sets()[0]);
        let other = reaching_targets(&arm, 0.05, 40).unwrap();
        assert_eq!(other.targets.len(), 40);
        assert!(other.spacing > again.spacing);
    }

    /// The cached workspace is the one rastered afresh, also for calls from several threads at
    /// once, and an arm with other limits gets its own.
    #[test]
    fn cached_workspaces_equal_fresh_ones() {
        let arm = PlanarArm::paper(3).unwrap();
        let fresh = rasterise_workspace(&arm, &Unwatched).unwrap();
        let copies: Vec<ArmWorkspace> = std::thread::scope(|s| {
            let calls: Vec<_> = (0..3)
                .map(|_| s.spawn(|| paper_workspace(&arm, &Unwatched).unwrap()))
                .collect();
            calls.into_iter().map(|c| c.join().unwrap()).collect()
        });
        for ws in copies {
            assert_eq!(ws.test_sets, fresh.test_sets);
            assert_eq!(ws.points, fresh.points);
        }
        let mut narrow = arm.clone();
        narrow.bounds =
            crate::core::ActionBounds::new(vec![-0.2, 0.0, 0.0], vec![0.2, 1.0, 1.0]).unwrap();
        let other = paper_workspace(&narrow, &Unwatched).unwrap();
        assert!(other.points.len() < fresh.points.len());
    }

    #[test]
    fn raster_matches_known_boundaries() {
        let arm = PlanarArm::paper(10).unwrap();
        let raster = ReachRaster::new(&arm, &Unwatched).unwrap();
        let cell = raster.cell;
        // Straight ahead, the nearest boundary is the unit circle of the stretched arm.
        for r in [0.85, 0.9, 0.95, 0.99] {
            let d = raster.depth_at(r, 0.0);
            assert!((d - (1.0 - r)).abs() <= cell, "depth at ({r}, 0): {d}");
        }
        assert!(raster.depth_at(1.01, 0.0) <= 0.0);
        assert!(
            raster.depth_at(0.0, -0.5) <= 0.0,
            "nothing bends downward that far"
        );

        // Two equal links with full ranges reach the whole unit disk.
        let disk = ReachRaster::new(ArmHeight::new().arm(), &Unwatched).unwrap();
        for p in [[0.0, 0.0], [0.5, 0.3], [-0.7, -0.2], [0.0, 0.97]] {
            let want = 1.0 - norm(&p);
            let d = disk.depth_at(p[0], p[1]);
            assert!(
                (d - want).abs() <= cell,
                "disk depth at {p:?}: {d} vs {want}"
            );
        }
        // The 2-joint paper arm has a true hole in front of its base (it needs joint 1 beyond
        // ±0.3π to put the tip at (0.2, 0)): the gap filling must leave it.
        let two = ReachRaster::new(&PlanarArm::paper(2).unwrap(), &Unwatched).unwrap();
        assert!(two.depth_at(0.2, 0.0) <= 0.0);
        assert!(two.depth_at(0.9, 0.0) > 0.09);
    }

    #[test]
    fn more_samples_move_the_targets_by_less_than_a_millimetre() {
        let arm = PlanarArm::paper(10).unwrap();
        let samples = SAMPLES_BASE + SAMPLES_PER_JOINT * 9;
        let fine = ReachRaster::with_samples(&arm, 4 * samples, &Unwatched).unwrap();
        for set in ten_joint_sets() {
            let other = fine.grid_targets(set.margin, 76).unwrap();
            assert_eq!(other.targets.len(), 76);
            let moved = set
                .targets
                .iter()
                .zip(&other.targets)
                .map(|(a, b)| norm(&[a[0] - b[0], a[1] - b[1]]));
            let moved = moved.fold(0.0, f64::max);
            assert!(moved < 1e-3, "{}: a target moved by {moved}", set.name);
        }
    }

    #[test]
    fn reaching_targets_rejects_bad_requests() {
        let arm = PlanarArm::paper(3).unwrap();
        for (margin, count) in [(-0.01, 76), (f64::NAN, 76), (0.05, 0), (2.0, 76)] {
            assert!(
                matches!(
                    reaching_targets(&arm, margin, count),
                    Err(Error::InvalidSetting { .. })
                ),
                "margin {margin}, count {count}"
            );
        }
    }

    #[test]
    fn names_and_serde() {
        assert_eq!(margin_name(0.05), "margin5cm");
        assert_eq!(margin_name(0.10), "margin10cm");
        assert_eq!(margin_name(0.025), "margin2.5cm");
        let set = &ten_joint_sets()[0];
        let json = serde_json::to_string(set).unwrap();
        let back: TestSet = serde_json::from_str(&json).unwrap();
        assert_eq!(&back, set);
    }

    #[test]
    fn distance_transform_is_exact() {
        let n = 23;
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let grid: Vec<bool> = (0..n * n).map(|_| rng.random_range(0..10) != 0).collect();
        let d2 = distance_transform(&grid, n);
        for (c, &d) in d2.iter().enumerate() {
            let (x, y) = ((c % n) as i64, (c / n) as i64);
            let brute = (0..n * n)
                .filter(|&o| !grid[o])
                .map(|o| {
                    let (ox, oy) = ((o % n) as i64, (o / n) as i64);
                    ((x - ox).pow(2) + (y - oy).pow(2)) as f64
                })
                .fold(f64::INFINITY, f64::min);
            assert_eq!(d, brute, "cell ({x}, {y})");
        }
    }

    #[test]
    fn only_small_enclosed_gaps_are_filled() {
        // A 12×12 raster: a reachable block with a 1-cell gap, a 3×3 gap and a notch open to
        // the outside.
        let n = 12;
        let mut grid = vec![false; n * n];
        for y in 1..11 {
            for x in 1..11 {
                grid[y * n + x] = true;
            }
        }
        grid[3 * n + 3] = false;
        for y in 6..9 {
            for x in 6..9 {
                grid[y * n + x] = false;
            }
        }
        for x in 1..4 {
            grid[9 * n + x] = false;
            grid[10 * n + x] = false;
        }
        let before = grid.clone();
        let mut sizes = fill_small_holes(&mut grid, n, 4);
        sizes.sort_unstable();
        assert_eq!(sizes, vec![1, 9]);
        assert!(grid[3 * n + 3], "the speck is filled");
        assert!(!grid[7 * n + 7], "the 9-cell hole is kept");
        assert!(!grid[9 * n + 2], "the notch is open to the outside");
        let changed = grid.iter().zip(&before).filter(|(a, b)| a != b).count();
        assert_eq!(changed, 1);
    }
}
