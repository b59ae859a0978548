//! Coverage measures of the planar-arm experiments (Sect. 4.2.1 and 4.3, docs/design.md §3).
//!
//! - [`alpha_shape_area`]: the area of the alpha shape of a 2-D point set, the summed area of the
//!   Delaunay triangles whose circumradius is below the alpha radius, holes left open.
//! - [`reach_coverage`]: the coverage of Sect. 4.2.1, the alpha-shape area of the test targets
//!   that are reached over the alpha-shape area of all test targets.
//! - [`WorkspaceCoverage`]: the workspace-model coverage of Sect. 4.3 (Fig. 7), the share of a
//!   dense sample of the true workspace that lies within γ of a prototype.
//!
//! All of them only read their inputs and draw no random numbers.

// Without the `coverage` feature the module docs name the alpha-shape functions, which are not
// compiled then.
#![cfg_attr(not(feature = "coverage"), allow(rustdoc::broken_intra_doc_links))]

use crate::core::WorkspaceModel;
use crate::error::{Error, Result, check};
#[cfg(feature = "coverage")]
use spade::{DelaunayTriangulation, Point2, Triangulation};

/// Area of the alpha shape of `points` for the alpha RADIUS `alpha_radius` (in the units of the
/// points; the `alphashape` Python package's parameter is its inverse, `alpha = 1 / R`).
///
/// Convention (Edelsbrunner & Mücke; Lundgren's `alphavol`, the alpha-shape code the paper
/// cites): the sum of the areas of the Delaunay triangles of `points` whose circumradius is
/// strictly below `alpha_radius`. Holes and gaps that the kept triangles enclose stay open
/// (unlike the `alphashape` package's polygon area, which fills them); with an alpha radius
/// larger than every circumradius the result is the area of the convex hull.
///
/// Degenerate sets have area 0, never an error: fewer than 3 distinct points, or all of them on
/// one line. Duplicate points count once. Where four or more points lie on one circle the
/// Delaunay triangulation is not unique, but every choice splits the same polygon into
/// triangles of the same circumradius, so the area does not depend on it.
///
/// The triangulation ([`spade`], with robust predicates) runs on the points scaled by a power of
/// two, which is exact, so that coordinates of any finite magnitude are accepted.
///
/// Fails with [`Error::InvalidSetting`] if a point is not finite, or if `alpha_radius` is not a
/// finite number > 0.
///
/// Only with the `coverage` feature (the triangulation is `spade`'s).
#[cfg(feature = "coverage")]
pub fn alpha_shape_area(points: &[[f64; 2]], alpha_radius: f64) -> Result<f64> {
    Ok(alpha_triangles(points, alpha_radius)?.area)
}

/// What [`alpha_shape_area`] found: the area and how many triangles made it.
#[cfg(feature = "coverage")]
#[derive(Clone, Copy, Debug, PartialEq)]
struct AlphaTriangles {
    /// Summed area of the kept triangles.
    area: f64,
    /// Delaunay triangles with circumradius below the alpha radius.
    kept: usize,
    /// All Delaunay triangles.
    total: usize,
}

#[cfg(feature = "coverage")]
fn alpha_triangles(points: &[[f64; 2]], alpha_radius: f64) -> Result<AlphaTriangles> {
    check::positive("alpha radius", alpha_radius)?;
    if let Some(p) = points
        .iter()
        .find(|p| !(p[0].is_finite() && p[1].is_finite()))
    {
        return Err(Error::setting(
            "alpha-shape point",
            format!("{p:?}"),
            "finite coordinates",
        ));
    }
    let none = AlphaTriangles {
        area: 0.0,
        kept: 0,
        total: 0,
    };
    if points.len() < 3 {
        return Ok(none);
    }
    let max_abs = points
        .iter()
        .flat_map(|p| p.iter().map(|v| v.abs()))
        .fold(0.0, f64::max);
    if max_abs == 0.0 {
        return Ok(none);
    }
    // Scale by 2^-e so that the largest coordinate lies near 1: spade accepts magnitudes in
    // [2^-142, 2^201] (or 0), and a power of two changes no digit. What is still below 2^-142
    // after scaling (that far below the largest coordinate it is lost in any sum with it) is
    // flushed to 0.
    let e = max_abs.log2().round() as i32;
    let flush = |v: f64| {
        if v.abs() < spade::MIN_ALLOWED_VALUE {
            0.0
        } else {
            v
        }
    };
    let scaled: Vec<Point2<f64>> = points
        .iter()
        .map(|p| Point2::new(flush(times_pow2(p[0], -e)), flush(times_pow2(p[1], -e))))
        .collect();
    let alpha = times_pow2(alpha_radius, -e);
    let dt = DelaunayTriangulation::<Point2<f64>>::bulk_load(scaled).map_err(|err| {
        // Unreachable: every coordinate is finite and within spade's range after scaling.
        Error::setting("alpha-shape point", format!("{err:?}"), "within range")
    })?;

    let alpha2 = alpha * alpha;
    let (mut area, mut kept, mut total) = (0.0, 0, 0);
    for face in dt.inner_faces() {
        total += 1;
        let [p0, p1, p2] = face.positions();
        let (ax, ay) = (p1.x - p0.x, p1.y - p0.y);
        let (bx, by) = (p2.x - p0.x, p2.y - p0.y);
        let cross = ax * by - ay * bx;
        // R = |a|·|b|·|a − b| / (2·|cross|), compared squared; a flat face (cross = 0) has an
        // infinite circumradius and is never kept.
        let (a2, b2) = (ax * ax + ay * ay, bx * bx + by * by);
        let c2 = (ax - bx) * (ax - bx) + (ay - by) * (ay - by);
        if cross != 0.0 && a2 * b2 * c2 / (4.0 * cross * cross) < alpha2 {
            kept += 1;
            area += 0.5 * cross.abs();
        }
    }
    Ok(AlphaTriangles {
        area: times_pow2(area, 2 * e),
        kept,
        total,
    })
}

/// `v · 2^e`, exact unless the result overflows or leaves the normal range; in steps, so that
/// no factor itself overflows.
#[cfg(feature = "coverage")]
fn times_pow2(mut v: f64, mut e: i32) -> f64 {
    while e != 0 {
        let step = e.clamp(-1000, 1000);
        v *= 2f64.powi(step);
        e -= step;
    }
    v
}

/// The coverage of a test set (Sect. 4.2.1): the alpha-shape area ([`alpha_shape_area`]) of
/// the targets reached with an error strictly below `threshold` (10 cm in the paper), divided
/// by the alpha-shape area of all `targets`.
///
/// `errors[i]` is the reaching error of `targets[i]` (e.g. from
/// [`crate::evaluation::metrics::reaching_errors`]); a NaN or infinite error counts as not reached. The
/// paper's alpha radius is 0.9 × the test grid spacing ([`crate::evaluation::TestSet`]'s
/// `spacing`): the two halves of a grid cell have circumradius 0.71 spacings and are kept,
/// triangles bridging a missing point have at least 1 spacing and are not, so 1 means that
/// every part of the region the targets span is reached. For targets on a square grid with that
/// radius the value lies in [0, 1]; for scattered targets the alpha shape of a subset can bridge
/// what the full set leaves open, and the value is not clamped.
///
/// Fewer than 3 targets reached (or all reached on one line) give `Ok(0.0)`.
///
/// Fails if `targets` and `errors` differ in length or a target is not 2-D
/// ([`Error::Dimension`]); if `threshold` is not a finite number > 0, a target not finite or
/// `alpha_radius` not a finite number > 0 ([`Error::InvalidSetting`]); and if the alpha shape of
/// all targets has no area (fewer than 3 targets, all on a line, or a radius too small for their
/// spacing), where the ratio would be undefined ([`Error::InvalidSetting`] on the alpha radius).
///
/// Only with the `coverage` feature (the triangulation is `spade`'s).
#[cfg(feature = "coverage")]
pub fn reach_coverage<T: AsRef<[f64]>>(
    targets: &[T],
    errors: &[f64],
    threshold: f64,
    alpha_radius: f64,
) -> Result<f64> {
    if errors.len() != targets.len() {
        return Err(Error::dimension(
            "reaching errors (one per target)",
            targets.len(),
            errors.len(),
        ));
    }
    check::positive("coverage threshold", threshold)?;
    let mut all = Vec::with_capacity(targets.len());
    for t in targets {
        match *t.as_ref() {
            [x, y] => all.push([x, y]),
            ref other => return Err(Error::dimension("coverage target", 2, other.len())),
        }
    }
    let total = alpha_shape_area(&all, alpha_radius)?;
    if total <= 0.0 {
        return Err(Error::setting(
            "alpha radius",
            alpha_radius,
            format!(
                "large enough that the alpha shape of the {} test targets has an area > 0 \
                 (it has none: fewer than 3 targets, all on a line, or a radius below about \
                 0.71 × their spacing)",
                all.len()
            ),
        ));
    }
    let reached: Vec<[f64; 2]> = all
        .iter()
        .zip(errors)
        .filter(|&(_, &e)| e < threshold)
        .map(|(&p, _)| p)
        .collect();
    Ok(alpha_shape_area(&reached, alpha_radius)? / total)
}

/// The workspace-model coverage of Sect. 4.3 (Fig. 7) for one arm: the share of its true
/// workspace that lies within γ of a prototype.
///
/// The true workspace is represented by a dense, deterministic, uniform sample of it, e.g. the
/// centres of the cells of the reachable-set raster from which
/// [`crate::tasks::planar_arm`] builds its test sets. It is built once per arm; [`share`]
/// then costs one pass over the sample with a bucket grid of the prototypes.
///
/// [`share`]: WorkspaceCoverage::share
#[derive(Clone, Debug, PartialEq)]
pub struct WorkspaceCoverage {
    points: Vec<[f64; 2]>,
}

/// At most this many buckets per axis, and about this many per prototype in all: bounds the
/// bucket grid's memory whatever γ and the spread of the prototypes.
const MAX_BUCKETS_PER_AXIS: f64 = 4096.0;
/// See [`MAX_BUCKETS_PER_AXIS`].
const BUCKETS_PER_PROTOTYPE: f64 = 4.0;

impl WorkspaceCoverage {
    /// A coverage measure over `points`: a dense uniform sample of the true workspace (each point
    /// stands for an equal area of it), such as the centres of the reachable cells of a raster.
    ///
    /// Fails with [`Error::InvalidSetting`] if `points` is empty or a point is not finite.
    pub fn from_points(points: Vec<[f64; 2]>) -> Result<Self> {
        check::at_least("workspace sample size", points.len(), 1)?;
        if let Some(p) = points
            .iter()
            .find(|p| !(p[0].is_finite() && p[1].is_finite()))
        {
            return Err(Error::setting(
                "workspace sample point",
                format!("{p:?}"),
                "finite coordinates",
            ));
        }
        Ok(WorkspaceCoverage { points })
    }

    /// The sample of the workspace.
    pub fn points(&self) -> &[[f64; 2]] {
        &self.points
    }

    /// The share (in [0, 1]) of the sample that lies within `gamma` of some prototype: at a
    /// Euclidean distance `≤ gamma`, the rule by which [`crate::core::Prototypes`] contains a
    /// point.
    ///
    /// Defined for every input, as the plain rule gives it: no prototype, a NaN or negative
    /// `gamma` give 0; non-finite prototypes cover nothing; `gamma = ∞` covers everything as
    /// soon as one prototype is finite.
    ///
    /// The prototypes are sorted into a uniform grid of buckets of side `gamma` (coarser only if
    /// that would make the grid much larger than the number of prototypes), so that each
    /// sample point checks the prototypes of the buckets that its γ-disk touches, and stops at
    /// the first within reach.
    pub fn share(&self, prototypes: &[[f64; 2]], gamma: f64) -> f64 {
        let covered = match Buckets::new(prototypes, gamma) {
            Some(b) => {
                // Neighbouring sample points (consecutive in a raster) are mostly covered by
                // the same prototype: try the last one found first.
                let mut last = None;
                self.points
                    .iter()
                    .filter(|p| {
                        if last.is_some_and(|q| within(p, &q, b.gamma2)) {
                            return true;
                        }
                        match b.covering(p) {
                            Some(q) => {
                                last = Some(q);
                                true
                            }
                            None => false,
                        }
                    })
                    .count()
            }
            None if gamma == f64::INFINITY
                && prototypes
                    .iter()
                    .any(|q| q[0].is_finite() && q[1].is_finite()) =>
            {
                self.points.len()
            }
            None if gamma >= 0.0 => self
                .points
                .iter()
                .filter(|p| within_brute_force(p, prototypes, gamma))
                .count(),
            None => 0,
        };
        covered as f64 / self.points.len() as f64
    }

    /// [`WorkspaceCoverage::share`] for the prototypes of a workspace model.
    ///
    /// Fails with [`Error::Dimension`] unless the model's task space is 2-D.
    pub fn share_of_model(&self, model: &dyn WorkspaceModel, gamma: f64) -> Result<f64> {
        if model.dim() != 2 {
            return Err(Error::dimension("workspace model", 2, model.dim()));
        }
        let prototypes: Vec<[f64; 2]> = (0..model.len())
            .map(|i| {
                let p = model.prototype(i);
                [p[0], p[1]]
            })
            .collect();
        Ok(self.share(&prototypes, gamma))
    }
}

/// Whether some prototype lies within `gamma` of `p`, checking them all (the definition of
/// [`WorkspaceCoverage::share`]; also its fallback where no bucket grid fits).
fn within_brute_force(p: &[f64; 2], prototypes: &[[f64; 2]], gamma: f64) -> bool {
    let g2 = gamma * gamma;
    prototypes.iter().any(|q| within(p, q, g2))
}

/// The one distance test, shared by the bucket grid and the brute force so that both agree to
/// the bit.
#[inline]
fn within(p: &[f64; 2], q: &[f64; 2], gamma2: f64) -> bool {
    let (dx, dy) = (p[0] - q[0], p[1] - q[1]);
    dx * dx + dy * dy <= gamma2
}

/// The finite prototypes in a uniform grid of square buckets (compressed rows: the prototypes
/// of bucket `b` are `sorted[start[b]..start[b + 1]]`).
struct Buckets {
    /// γ with room for rounding, for the bucket ranges: a prototype that passes the distance
    /// test always lies in them.
    reach: f64,
    gamma2: f64,
    /// Lower corner of bucket (0, 0): the prototypes' lower bounds.
    lo: [f64; 2],
    /// Upper bounds of the prototypes.
    hi: [f64; 2],
    /// 1 / bucket side (the side is ≥ γ).
    inv_side: f64,
    nx: usize,
    ny: usize,
    start: Vec<u32>,
    sorted: Vec<[f64; 2]>,
}

impl Buckets {
    /// `None` where no grid is needed or none fits: no finite prototype, `gamma` not a finite
    /// number ≥ 0, or prototypes spread so widely that the bucket arithmetic would overflow.
    fn new(prototypes: &[[f64; 2]], gamma: f64) -> Option<Self> {
        if !(gamma.is_finite() && gamma >= 0.0) {
            return None;
        }
        let finite: Vec<[f64; 2]> = prototypes
            .iter()
            .copied()
            .filter(|q| q[0].is_finite() && q[1].is_finite())
            .collect();
        if finite.is_empty() || finite.len() >= u32::MAX as usize {
            return None;
        }
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for q in &finite {
            for k in 0..2 {
                lo[k] = lo[k].min(q[k]);
                hi[k] = hi[k].max(q[k]);
            }
        }
        let (wx, wy) = (hi[0] - lo[0], hi[1] - lo[1]);
        let side = gamma
            .max(wx / MAX_BUCKETS_PER_AXIS)
            .max(wy / MAX_BUCKETS_PER_AXIS)
            .max((wx * wy / (BUCKETS_PER_PROTOTYPE * finite.len() as f64)).sqrt());
        // All prototypes on one spot with γ = 0: any side gives a single bucket.
        let side = if side > 0.0 { side } else { 1.0 };
        if !(side.is_finite() && (1.0 / side).is_finite() && wx.is_finite() && wy.is_finite()) {
            return None;
        }
        let nx = (wx / side).floor() as usize + 1;
        let ny = (wy / side).floor() as usize + 1;
        let magnitude = lo.iter().chain(&hi).fold(0.0, |m: f64, v| m.max(v.abs()));
        let mut b = Buckets {
            reach: gamma + 1e-9 * (gamma + magnitude),
            gamma2: gamma * gamma,
            lo,
            hi,
            inv_side: 1.0 / side,
            nx,
            ny,
            start: vec![0; nx * ny + 1],
            sorted: vec![[0.0; 2]; finite.len()],
        };
        // Counting sort of the prototypes by bucket.
        let cells: Vec<usize> = finite
            .iter()
            .map(|q| b.index(q[1], b.lo[1], b.ny) * nx + b.index(q[0], b.lo[0], b.nx))
            .collect();
        for &c in &cells {
            b.start[c + 1] += 1;
        }
        for c in 0..nx * ny {
            b.start[c + 1] += b.start[c];
        }
        let mut next = b.start.clone();
        for (q, &c) in finite.iter().zip(&cells) {
            b.sorted[next[c] as usize] = *q;
            next[c] += 1;
        }
        Some(b)
    }

    /// Bucket index along one axis of coordinate `v` (grid origin `lo`, `n` buckets), clamped.
    #[inline]
    fn index(&self, v: f64, lo: f64, n: usize) -> usize {
        // A negative or NaN quotient casts to 0, a huge one saturates.
        (((v - lo) * self.inv_side) as usize).min(n - 1)
    }

    /// A prototype within γ of `p`, if any.
    #[inline]
    fn covering(&self, p: &[f64; 2]) -> Option<[f64; 2]> {
        let g = self.reach;
        if p[0] < self.lo[0] - g
            || p[0] > self.hi[0] + g
            || p[1] < self.lo[1] - g
            || p[1] > self.hi[1] + g
        {
            return None;
        }
        // The buckets that the square [p − γ, p + γ] touches (a little wider, for rounding): at
        // most 3 per axis (side ≥ γ).
        let (x0, x1) = (
            self.index(p[0] - g, self.lo[0], self.nx),
            self.index(p[0] + g, self.lo[0], self.nx),
        );
        let (y0, y1) = (
            self.index(p[1] - g, self.lo[1], self.ny),
            self.index(p[1] + g, self.lo[1], self.ny),
        );
        for iy in y0..=y1 {
            let row = iy * self.nx;
            let (a, b) = (
                self.start[row + x0] as usize,
                self.start[row + x1 + 1] as usize,
            );
            // Buckets x0..=x1 of a row are contiguous in `sorted`.
            if let Some(q) = self.sorted[a..b].iter().find(|q| within(p, q, self.gamma2)) {
                return Some(*q);
            }
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::Prototypes;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;
    #[cfg(feature = "coverage")]
    use std::path::Path;

    /// The alpha-shape reference data kept in the crate (see `tests/data/README.md`).
    #[cfg(feature = "coverage")]
    const ALPHA_DIR: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/alpha_shapes/");

    #[cfg(feature = "coverage")]
    fn read_reference(name: &str) -> String {
        let path = Path::new(ALPHA_DIR).join(name);
        std::fs::read_to_string(&path).unwrap_or_else(|e| {
            panic!(
                "cannot read the reference data {} ({e}): it belongs in the crate's \
                 tests/data/alpha_shapes",
                path.display()
            )
        })
    }

    /// The `x`, `y` columns of a reference CSV (header line first, comma-separated).
    #[cfg(feature = "coverage")]
    fn read_points(name: &str) -> Vec<[f64; 2]> {
        let text = read_reference(name);
        let mut lines = text.lines();
        let header: Vec<&str> = lines
            .next()
            .expect("a header line")
            .split(',')
            .map(str::trim)
            .collect();
        let col = |c: &str| {
            header
                .iter()
                .position(|h| *h == c)
                .unwrap_or_else(|| panic!("{name}: no column `{c}` in {header:?}"))
        };
        let (ix, iy) = (col("x"), col("y"));
        lines
            .filter(|l| !l.trim().is_empty())
            .enumerate()
            .map(|(k, l)| {
                let fields: Vec<&str> = l.split(',').collect();
                assert_eq!(fields.len(), header.len(), "{name}: row {k}");
                let parse = |i: usize| -> f64 {
                    fields[i]
                        .trim()
                        .parse()
                        .unwrap_or_else(|e| panic!("{name}: row {k}: {:?}: {e}", fields[i]))
                };
                [parse(ix), parse(iy)]
            })
            .collect()
    }

    /// One reference case of `alpha_areas.json`.
    #[cfg(feature = "coverage")]
    struct RefCase {
        set: &'static str,
        radius: f64,
        /// `triangle_union_area`.
        area: f64,
        /// `n_delaunay_triangles_kept`.
        kept: usize,
        /// `n_delaunay_triangles_total`.
        total: usize,
        points: Vec<[f64; 2]>,
    }

    /// Every reference case: two point sets × three alpha radii.
    #[cfg(feature = "coverage")]
    fn reference_cases() -> Vec<RefCase> {
        let json: serde_json::Value =
            serde_json::from_str(&read_reference("alpha_areas.json")).expect("valid JSON");
        let mut cases = Vec::new();
        for (set, file) in [
            ("arm10", "arm10_points.csv"),
            ("annulus", "annulus_points.csv"),
        ] {
            let points = read_points(file);
            let entry = &json[set];
            let areas = entry["triangle_union_area"]
                .as_object()
                .unwrap_or_else(|| panic!("{set}: no triangle_union_area"));
            assert_eq!(areas.len(), 3, "{set}: three radii");
            let total = entry["n_delaunay_triangles_total"].as_u64().unwrap() as usize;
            for (key, area) in areas {
                cases.push(RefCase {
                    set,
                    radius: key.parse().expect("radius key"),
                    area: area.as_f64().unwrap(),
                    kept: entry["n_delaunay_triangles_kept"][key].as_u64().unwrap() as usize,
                    total,
                    points: points.clone(),
                });
            }
        }
        cases
    }

    #[cfg(feature = "coverage")]
    #[test]
    fn alpha_areas_match_the_reference() {
        let cases = reference_cases();
        assert_eq!(cases.len(), 6);
        assert_eq!(cases[0].points.len(), 300, "arm10 has 300 points");
        assert_eq!(cases[3].points.len(), 500, "annulus has 500 points");
        for c in &cases {
            let (set, radius, want) = (c.set, c.radius, c.area);
            let got = alpha_triangles(&c.points, radius).unwrap();
            let rel = (got.area - want).abs() / want;
            println!(
                "{set} R={radius}: area {} vs {want} (rel. error {rel:.2e}), kept {} of {}",
                got.area, got.kept, got.total
            );
            assert!(rel < 1e-9, "{set} R={radius}: {} vs {want}", got.area);
            assert_eq!((got.kept, got.total), (c.kept, c.total), "{set} R={radius}");
            assert_eq!(alpha_shape_area(&c.points, radius).unwrap(), got.area);
        }
    }

    #[cfg(feature = "coverage")]
    #[test]
    fn alpha_area_is_invariant_under_scale_and_order() {
        let case = reference_cases().swap_remove(4);
        let (radius, want) = (case.radius, case.area);
        let mut points = read_points("annulus_points.csv");
        points.reverse();
        let got = alpha_shape_area(&points, radius).unwrap();
        assert!((got - want).abs() < 1e-9 * want);
        for e in [-600, -100, 100, 600] {
            let s = times_pow2(1.0, e);
            let moved: Vec<[f64; 2]> = points.iter().map(|p| [p[0] * s, p[1] * s]).collect();
            let area = alpha_shape_area(&moved, radius * s).unwrap();
            assert_eq!(area, times_pow2(got, 2 * e), "scale 2^{e}");
        }
    }

    #[cfg(feature = "coverage")]
    #[test]
    fn unit_square() {
        let square = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
        // Both halves have circumradius √2/2 ≈ 0.7071.
        assert_eq!(alpha_shape_area(&square, 10.0).unwrap(), 1.0);
        let r = std::f64::consts::FRAC_1_SQRT_2;
        assert_eq!(alpha_shape_area(&square, r * (1.0 + 1e-9)).unwrap(), 1.0);
        assert_eq!(alpha_shape_area(&square, r * (1.0 - 1e-9)).unwrap(), 0.0);
        assert_eq!(alpha_shape_area(&square, 1e-3).unwrap(), 0.0);
        // Strictly below: (−1, 0), (1, 0), (0, 1) has circumradius exactly 1.
        let tri = [[-1.0, 0.0], [1.0, 0.0], [0.0, 1.0]];
        assert_eq!(alpha_shape_area(&tri, 1.0).unwrap(), 0.0);
        assert_eq!(alpha_shape_area(&tri, 1.0 + 1e-15).unwrap(), 1.0);
        // Duplicates count once.
        let doubled: Vec<[f64; 2]> = square.iter().chain(&square).copied().collect();
        assert_eq!(alpha_shape_area(&doubled, 10.0).unwrap(), 1.0);
        // A square far from the origin, and tiny and huge ones.
        let far: Vec<[f64; 2]> = square.iter().map(|p| [p[0] + 1e6, p[1] - 1e6]).collect();
        assert_eq!(alpha_shape_area(&far, 10.0).unwrap(), 1.0);
        for s in [1e-200, 1e-100, 1e100, 1e150] {
            let scaled: Vec<[f64; 2]> = square.iter().map(|p| [p[0] * s, p[1] * s]).collect();
            let area = alpha_shape_area(&scaled, s).unwrap();
            assert!((area - s * s).abs() <= 1e-12 * s * s, "side {s}: {area}");
        }
    }

    #[cfg(feature = "coverage")]
    #[test]
    fn grid_area_and_holes() {
        // An 11 × 11 grid of spacing 0.1 with the paper's radius: the full 1 × 1 square.
        let grid: Vec<[f64; 2]> = (0..121)
            .map(|k| [(k % 11) as f64 * 0.1, (k / 11) as f64 * 0.1])
            .collect();
        let area = alpha_shape_area(&grid, 0.09).unwrap();
        assert!((area - 1.0).abs() < 1e-12, "{area}");
        // One point removed opens a hole: the diamond of its four neighbours (0.02), whose two
        // triangles have circumradius 1 spacing.
        let holed: Vec<[f64; 2]> = grid
            .iter()
            .enumerate()
            .filter(|&(k, _)| k != 5 * 11 + 5)
            .map(|(_, &p)| p)
            .collect();
        let area = alpha_shape_area(&holed, 0.09).unwrap();
        assert!((area - 0.98).abs() < 1e-12, "{area}");
        // A radius of several spacings bridges it again.
        let area = alpha_shape_area(&holed, 0.5).unwrap();
        assert!((area - 1.0).abs() < 1e-12, "{area}");
    }

    #[cfg(feature = "coverage")]
    #[test]
    fn degenerate_sets_have_no_area() {
        let r = 1.0;
        assert_eq!(alpha_shape_area(&[], r).unwrap(), 0.0);
        assert_eq!(alpha_shape_area(&[[0.5, 0.5]], r).unwrap(), 0.0);
        assert_eq!(alpha_shape_area(&[[0.0, 0.0], [1.0, 1.0]], r).unwrap(), 0.0);
        assert_eq!(alpha_shape_area(&[[0.0, 0.0]; 5], r).unwrap(), 0.0);
        assert_eq!(alpha_shape_area(&[[2.0, -3.0]; 7], r).unwrap(), 0.0);
        let two = [[0.0, 0.0], [1.0, 0.0], [0.0, 0.0], [1.0, 0.0]];
        assert_eq!(alpha_shape_area(&two, r).unwrap(), 0.0);
        let line: Vec<[f64; 2]> = (0..50)
            .map(|k| [0.1 * k as f64, 0.3 * k as f64 - 1.0])
            .collect();
        assert_eq!(alpha_shape_area(&line, 1e6).unwrap(), 0.0);
        let axis: Vec<[f64; 2]> = (0..50).map(|k| [0.0, k as f64]).collect();
        assert_eq!(alpha_shape_area(&axis, 1e6).unwrap(), 0.0);
        // A triangle is not degenerate.
        let tri = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]];
        assert_eq!(alpha_shape_area(&tri, 1.0).unwrap(), 0.5);
        // Coordinates far below the others' magnitude are flushed, not rejected.
        let tiny = [[0.0, 0.0], [1.0, 1e-300], [0.0, 1.0]];
        assert_eq!(alpha_shape_area(&tiny, 1.0).unwrap(), 0.5);
    }

    #[cfg(feature = "coverage")]
    #[test]
    fn bad_inputs_are_rejected() {
        let tri = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]];
        for r in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            assert!(
                matches!(alpha_shape_area(&tri, r), Err(Error::InvalidSetting { .. })),
                "radius {r}"
            );
        }
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let pts = [[0.0, 0.0], [1.0, bad], [0.0, 1.0]];
            assert!(matches!(
                alpha_shape_area(&pts, 1.0),
                Err(Error::InvalidSetting { .. })
            ));
            // Even where the set would be degenerate anyway.
            assert!(alpha_shape_area(&[[bad, 0.0]], 1.0).is_err());
        }
    }

    /// An `n × n` grid of spacing 0.1 as test targets.
    #[cfg(feature = "coverage")]
    fn target_grid(n: usize) -> Vec<Vec<f64>> {
        (0..n * n)
            .map(|k| vec![(k % n) as f64 * 0.1, (k / n) as f64 * 0.1])
            .collect()
    }

    #[cfg(feature = "coverage")]
    #[test]
    fn reach_coverage_counts_the_reached_area() {
        let targets = target_grid(11);
        let alpha = 0.9 * 0.1;
        let all = vec![0.0; targets.len()];
        assert_eq!(reach_coverage(&targets, &all, 0.1, alpha).unwrap(), 1.0);
        let none = vec![0.5; targets.len()];
        assert_eq!(reach_coverage(&targets, &none, 0.1, alpha).unwrap(), 0.0);
        // Columns 0..=5 of 0..=10 reached: half the square.
        let half: Vec<f64> = (0..targets.len())
            .map(|k| if k % 11 <= 5 { 0.02 } else { 0.3 })
            .collect();
        let c = reach_coverage(&targets, &half, 0.1, alpha).unwrap();
        assert!((c - 0.5).abs() < 1e-12, "{c}");
        // The threshold is strict, and failed reaches (NaN, ∞) are not reached.
        let at: Vec<f64> = (0..targets.len())
            .map(|k| match k % 11 {
                0..=5 => 0.0,
                6 => 0.1,
                7 => f64::NAN,
                _ => f64::INFINITY,
            })
            .collect();
        let c2 = reach_coverage(&targets, &at, 0.1, alpha).unwrap();
        assert_eq!(c2, c);
        // An unreached target in the middle leaves a hole: the diamond of its neighbours.
        let mut one = all.clone();
        one[5 * 11 + 5] = 1.0;
        let c = reach_coverage(&targets, &one, 0.1, alpha).unwrap();
        assert!((c - 0.98).abs() < 1e-12, "{c}");
        // Fewer than 3 reached: nothing covered.
        let mut two = none.clone();
        two[0] = 0.0;
        two[1] = 0.0;
        assert_eq!(reach_coverage(&targets, &two, 0.1, alpha).unwrap(), 0.0);
        // Arrays work as well as vectors.
        let arrays: Vec<[f64; 2]> = targets.iter().map(|t| [t[0], t[1]]).collect();
        assert_eq!(
            reach_coverage(&arrays, &half, 0.1, alpha).unwrap(),
            reach_coverage(&targets, &half, 0.1, alpha).unwrap()
        );
    }

    #[cfg(feature = "coverage")]
    #[test]
    fn paper_test_set_is_covered_when_all_reached() {
        use crate::tasks::planar_arm::{PlanarArm, reaching_targets};
        let set = reaching_targets(&PlanarArm::paper(10).unwrap(), 0.05, 76).unwrap();
        let alpha = 0.9 * set.spacing;
        let all = vec![0.0; 76];
        assert_eq!(reach_coverage(&set.targets, &all, 0.1, alpha).unwrap(), 1.0);
        // The set's alpha shape is the union of its grid cells: 76 points give well over 50
        // half-cells.
        let pts: Vec<[f64; 2]> = set.targets.iter().map(|t| [t[0], t[1]]).collect();
        let area = alpha_shape_area(&pts, alpha).unwrap();
        let cells = area / (set.spacing * set.spacing);
        assert!(cells > 40.0 && cells < 76.0, "{cells} grid cells");
        // Any one target missed loses area, and never more than its neighbourhood (4 cells).
        for k in 0..76 {
            let mut e = all.clone();
            e[k] = 1.0;
            let c = reach_coverage(&set.targets, &e, 0.1, alpha).unwrap();
            assert!(c < 1.0 && c >= 1.0 - 4.0 / cells - 1e-12, "target {k}: {c}");
        }
    }

    #[cfg(feature = "coverage")]
    #[test]
    fn reach_coverage_rejects_bad_inputs() {
        let targets = target_grid(4);
        let ok = vec![0.0; 16];
        assert!(matches!(
            reach_coverage(&targets, &ok[..15], 0.1, 0.09),
            Err(Error::Dimension { .. })
        ));
        let mut bad = targets.clone();
        bad[3] = vec![0.1, 0.2, 0.3];
        assert!(matches!(
            reach_coverage(&bad, &ok, 0.1, 0.09),
            Err(Error::Dimension { .. })
        ));
        for t in [0.0, -0.1, f64::NAN, f64::INFINITY] {
            assert!(reach_coverage(&targets, &ok, t, 0.09).is_err(), "{t}");
        }
        for r in [0.0, f64::NAN] {
            assert!(reach_coverage(&targets, &ok, 0.1, r).is_err(), "{r}");
        }
        // The full set has no area: too small a radius, too few or collinear targets.
        for (targets, r) in [
            (target_grid(4), 0.05),
            (target_grid(1), 0.09),
            (vec![vec![0.0, 0.0], vec![0.1, 0.1], vec![0.2, 0.2]], 1.0),
        ] {
            let errors = vec![0.0; targets.len()];
            assert!(
                matches!(
                    reach_coverage(&targets, &errors, 0.1, r),
                    Err(Error::InvalidSetting { .. })
                ),
                "{targets:?}"
            );
        }
    }

    #[test]
    fn share_on_a_line() {
        // Points i/64 on [0, 1]; one prototype at 0.5 with γ = 8/64 covers i = 24..=40 (the
        // ends at distance exactly γ included).
        let line: Vec<[f64; 2]> = (0..=64).map(|i| [i as f64 / 64.0, 0.0]).collect();
        let cov = WorkspaceCoverage::from_points(line).unwrap();
        let gamma = 0.125;
        assert_eq!(cov.share(&[[0.5, 0.0]], gamma), 17.0 / 65.0);
        assert_eq!(cov.share(&[[0.5, 0.0]], gamma * 0.999), 15.0 / 65.0);
        // Off the line by 3/64 the reach along it is √(8² − 3²)/64 = 7.4/64: i = 25..=39.
        assert_eq!(cov.share(&[[0.5, 3.0 / 64.0]], gamma), 15.0 / 65.0);
        assert_eq!(cov.share(&[[0.5, 0.2]], gamma), 0.0);
        assert_eq!(cov.share(&[], gamma), 0.0);
        assert_eq!(cov.share(&[[0.0, 0.0], [1.0, 0.0]], 0.5), 1.0);
        // Overlapping prototypes count each point once.
        assert_eq!(cov.share(&[[0.5, 0.0], [0.5, 0.0]], gamma), 17.0 / 65.0);
        // Edge values of γ.
        assert_eq!(cov.share(&[[0.5, 0.0]], 0.0), 1.0 / 65.0);
        assert_eq!(cov.share(&[[0.5, 0.0]], f64::INFINITY), 1.0);
        assert_eq!(cov.share(&[[0.5, 0.0]], f64::NAN), 0.0);
        assert_eq!(cov.share(&[[0.5, 0.0]], -1.0), 0.0);
        assert_eq!(cov.share(&[[f64::NAN, 0.0]], f64::INFINITY), 0.0);
        assert_eq!(
            cov.share(&[[f64::NAN, 0.0], [0.5, 0.0]], gamma),
            17.0 / 65.0
        );
    }

    #[test]
    fn share_matches_brute_force() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let points: Vec<[f64; 2]> = (0..4000)
            .map(|_| [rng.random_range(-1.0..1.0), rng.random_range(-0.5..1.0)])
            .collect();
        let cov = WorkspaceCoverage::from_points(points.clone()).unwrap();
        let brute = |protos: &[[f64; 2]], gamma: f64| {
            points
                .iter()
                .filter(|p| within_brute_force(p, protos, gamma))
                .count() as f64
                / points.len() as f64
        };
        let mut checked = 0;
        for n in [1, 2, 7, 60, 300, 1000] {
            let mut protos: Vec<[f64; 2]> = (0..n)
                .map(|_| [rng.random_range(-1.2..1.2), rng.random_range(-0.7..1.2)])
                .collect();
            if n == 60 {
                // A tight cluster and a far outlier stretch the bucket grid.
                protos.iter_mut().take(50).for_each(|q| {
                    *q = [0.3 + 1e-3 * q[0], 0.2 + 1e-3 * q[1]];
                });
                protos.push([1e4, -3e3]);
            }
            if n == 7 {
                protos.push([f64::NAN, 0.0]);
                protos.push([0.1, f64::INFINITY]);
            }
            for gamma in [0.0, 1e-3, 0.02, 0.1, 0.3, 2.0, 1e3] {
                let want = brute(&protos, gamma);
                assert_eq!(cov.share(&protos, gamma), want, "{n} prototypes, γ {gamma}");
                checked += usize::from(want > 0.0 && want < 1.0);
            }
        }
        assert!(
            checked >= 12,
            "too few cases strictly between 0 and 1: {checked}"
        );
    }

    #[test]
    fn share_of_a_workspace_model() {
        let points: Vec<[f64; 2]> = (0..=64).map(|i| [i as f64 / 64.0, 0.0]).collect();
        let cov = WorkspaceCoverage::from_points(points).unwrap();
        let mut model = Prototypes::new(2, 0.125).unwrap();
        assert_eq!(cov.share_of_model(&model, 0.125).unwrap(), 0.0);
        model.insert(&[0.5, 0.0]).unwrap();
        model.insert(&[0.0, 0.0]).unwrap();
        let want = cov.share(&[[0.5, 0.0], [0.0, 0.0]], 0.125);
        assert_eq!(cov.share_of_model(&model, 0.125).unwrap(), want);
        assert_eq!(want, 26.0 / 65.0);
        let flat = Prototypes::new(1, 0.1).unwrap();
        assert!(matches!(
            cov.share_of_model(&flat, 0.1),
            Err(Error::Dimension { .. })
        ));
    }

    #[test]
    fn from_points_rejects_bad_samples() {
        assert!(WorkspaceCoverage::from_points(Vec::new()).is_err());
        assert!(WorkspaceCoverage::from_points(vec![[0.0, f64::NAN]]).is_err());
        assert!(WorkspaceCoverage::from_points(vec![[f64::INFINITY, 0.0]]).is_err());
        let ok = WorkspaceCoverage::from_points(vec![[0.0, 0.0]]).unwrap();
        assert_eq!(ok.points(), &[[0.0, 0.0]]);
    }

    /// Timing of the use case (run with `--release --ignored --nocapture`): about 100 000
    /// points on a workspace-like region, 300 or 1000 prototypes, γ = 0.1.
    #[test]
    #[ignore = "timing, not a check"]
    fn share_timing() {
        let side = 400;
        let points: Vec<[f64; 2]> = (0..side * side)
            .map(|k| {
                [
                    -1.0 + 2.0 * ((k % side) as f64 + 0.5) / side as f64,
                    -1.0 + 2.0 * ((k / side) as f64 + 0.5) / side as f64,
                ]
            })
            .filter(|p| {
                let r = p[0].hypot(p[1]);
                (0.1..=1.0).contains(&r) && p[1] > -0.6
            })
            .collect();
        let cov = WorkspaceCoverage::from_points(points.clone()).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let mut cases = Vec::new();
        for n in [300, 1000] {
            // Spread over the workspace; then only over its upper-right quarter.
            let spread: Vec<[f64; 2]> = (0..n)
                .map(|_| points[rng.random_range(0..points.len())])
                .collect();
            let part: Vec<[f64; 2]> = spread.iter().map(|p| [p[0].abs(), p[1].abs()]).collect();
            cases.push((format!("{n} spread"), spread));
            cases.push((format!("{n} in one quarter"), part));
        }
        for n in [30, 100] {
            let few = (0..n)
                .map(|_| points[rng.random_range(0..points.len())])
                .collect();
            cases.push((format!("{n} spread"), few));
        }
        for (name, protos) in &cases {
            let reps = 50;
            let t = std::time::Instant::now();
            let mut s = 0.0;
            for _ in 0..reps {
                s = cov.share(std::hint::black_box(protos), 0.1);
            }
            let per = t.elapsed() / reps;
            let t = std::time::Instant::now();
            let b = cov
                .points()
                .iter()
                .filter(|p| within_brute_force(p, protos, 0.1))
                .count() as f64
                / cov.points().len() as f64;
            let brute = t.elapsed();
            assert_eq!(b, s);
            println!(
                "{} points, {name} prototypes: share {b:.4} in {per:?} (brute force {brute:?})",
                cov.points().len(),
            );
        }
    }
}
