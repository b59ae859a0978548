//! The bin-picking cell (Sect. 5.3, docs/design.md §5) and collision checking of the KUKA LWR 4
//! against it.
//!
//! The robot is a chain of capsules between the points of [`Lwr4::frames`](super::kuka::Lwr4::frames)
//! (base column, upper arm, forearm, hand); the cell is a table (the half-space below its top),
//! a ceiling (the half-space above it) and an open bin built from five axis-aligned boxes (floor
//! and four walls). Half-spaces are handled exactly by hand. The yes/no test ([`Cell::collides`])
//! rejects by bounding boxes, then decides by an exact hand-written distance of the capsule's
//! axis to the box, leaving to parry3d-f64's `intersection_test` only pairs within 1 µm of
//! touching; the signed distance ([`Cell::clearance`]) goes through parry3d's `contact`.
//! Self-collision is not checked.

use parry3d_f64::math::{Pose, Vector};
use parry3d_f64::query;
use parry3d_f64::shape::{Capsule, Cuboid};

use super::geometry::{norm, sub};
use super::kuka::FRAME_COUNT;

/// An axis-aligned box obstacle, by its corners in world coordinates (metres).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BoxObstacle {
    /// Corner with the smallest coordinates.
    pub min: [f64; 3],
    /// Corner with the largest coordinates.
    pub max: [f64; 3],
}

impl BoxObstacle {
    /// Signed distance from `p` to the box: positive outside, negative inside.
    pub fn signed_distance(&self, p: [f64; 3]) -> f64 {
        let mut outside = 0.0;
        let mut inside = f64::NEG_INFINITY;
        for k in 0..3 {
            let d = (self.min[k] - p[k]).max(p[k] - self.max[k]);
            outside += d.max(0.0).powi(2);
            inside = inside.max(d);
        }
        if inside > 0.0 { outside.sqrt() } else { inside }
    }
}

/// Capsule radii of the arm, in metres. Every capsule runs between frame origins of
/// [`Lwr4::frames`](super::kuka::Lwr4::frames); frames 1, 2 coincide with the shoulder, 3, 4 with
/// the elbow and 5..7 with the wrist.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ArmCapsules {
    /// Base column, from the table top straight up to the shoulder (frame 0): 0.08.
    pub base_column: f64,
    /// Upper arm, shoulder (frame 0) → elbow (frame 3): 0.065.
    pub upper_arm: f64,
    /// Forearm, elbow (frame 3) → wrist (frame 5): 0.05.
    pub forearm: f64,
    /// Hand, from the wrist (frame 5) towards the tool point (frame 8): 0.04. Its rounded end
    /// *is* the tool point (the axis stops one radius short of it), as a gripper's fingertips
    /// are, so that the tool can reach an object 4 cm above the floor without touching it.
    pub hand: f64,
}

impl ArmCapsules {
    /// The radii of docs/design.md §5.
    pub fn paper() -> Self {
        ArmCapsules {
            base_column: 0.08,
            upper_arm: 0.065,
            forearm: 0.05,
            hand: 0.04,
        }
    }

    /// The three moving links as `(start, end, radius)`, from the frames of one posture.
    fn links(&self, frames: &[[f64; 3]; FRAME_COUNT]) -> [([f64; 3], [f64; 3], f64); 3] {
        [
            (frames[0], frames[3], self.upper_arm),
            (frames[3], frames[5], self.forearm),
            (
                frames[5],
                hand_end(frames[5], frames[FRAME_COUNT - 1], self.hand),
                self.hand,
            ),
        ]
    }
}

/// End of the hand capsule's axis: `radius` short of the tool point along the hand (the wrist
/// itself if the hand is shorter than that).
fn hand_end(wrist: [f64; 3], tool: [f64; 3], radius: f64) -> [f64; 3] {
    let d = sub(tool, wrist);
    let len = norm(d);
    let keep = if len > radius {
        1.0 - radius / len
    } else {
        0.0
    };
    std::array::from_fn(|k| wrist[k] + keep * d[k])
}

impl Default for ArmCapsules {
    fn default() -> Self {
        ArmCapsules::paper()
    }
}

/// The bin-picking cell: table, ceiling, bin, and the robot's capsules.
#[derive(Clone, Debug)]
pub struct Cell {
    /// Height of the table top (the robot's mount is on it, at the origin): everything below
    /// is solid.
    pub table_z: f64,
    /// Height of the ceiling: everything above is solid.
    pub ceiling_z: f64,
    /// The robot's capsules.
    pub arm: ArmCapsules,
    inner: BoxObstacle,
    /// The smallest box around all of `boxes`.
    outer: BoxObstacle,
    boxes: Vec<BoxObstacle>,
    shapes: Vec<(Pose, Cuboid)>,
}

impl Cell {
    /// The layout of docs/design.md §5, in metres: table top z = 0, mount at the origin (shoulder
    /// at (0, 0, 0.31)); ceiling z = 0.78; a 30 × 30 × 30 cm bin whose inner cuboid is
    /// x ∈ [0.33, 0.63], y ∈ [−0.15, 0.15], z ∈ [0.01, 0.31], with walls and floor 0.01 thick:
    /// the floor spans x ∈ [0.32, 0.64], y ∈ [−0.16, 0.16], z ∈ [0, 0.01] on the table; the walls
    /// rise from the table to the rim at z = 0.31, the x walls over the full width
    /// y ∈ [−0.16, 0.16], the y walls between them. Capsules are [`ArmCapsules::paper`].
    pub fn paper() -> Self {
        let inner = BoxObstacle {
            min: [0.33, -0.15, 0.01],
            max: [0.63, 0.15, 0.31],
        };
        Cell::with_bin(0.0, 0.78, inner, 0.01, ArmCapsules::paper())
    }

    /// A cell with the given table and ceiling heights and a bin of inner cuboid `inner` whose
    /// floor sits on the table and whose walls and floor are `wall` thick.
    fn with_bin(
        table_z: f64,
        ceiling_z: f64,
        inner: BoxObstacle,
        wall: f64,
        arm: ArmCapsules,
    ) -> Self {
        let (lo, hi) = (inner.min, inner.max);
        let (x0, x1) = (lo[0] - wall, hi[0] + wall);
        let (y0, y1) = (lo[1] - wall, hi[1] + wall);
        let (z0, z1) = (lo[2] - wall, hi[2]);
        let b = |min, max| BoxObstacle { min, max };
        let boxes = vec![
            b([x0, y0, z0], [x1, y1, lo[2]]),       // floor
            b([x0, y0, z0], [lo[0], y1, z1]),       // wall at small x
            b([hi[0], y0, z0], [x1, y1, z1]),       // wall at large x
            b([lo[0], y0, z0], [hi[0], lo[1], z1]), // wall at small y
            b([lo[0], hi[1], z0], [hi[0], y1, z1]), // wall at large y
        ];
        let shapes = boxes
            .iter()
            .map(|b| {
                let c = |k: usize| 0.5 * (b.min[k] + b.max[k]);
                let h = |k: usize| 0.5 * (b.max[k] - b.min[k]);
                (
                    Pose::translation(c(0), c(1), c(2)),
                    Cuboid::new(Vector::new(h(0), h(1), h(2))),
                )
            })
            .collect();
        let outer = BoxObstacle {
            min: std::array::from_fn(|k| boxes.iter().map(|b| b.min[k]).fold(f64::MAX, f64::min)),
            max: std::array::from_fn(|k| boxes.iter().map(|b| b.max[k]).fold(f64::MIN, f64::max)),
        };
        Cell {
            table_z,
            ceiling_z,
            arm,
            inner,
            outer,
            boxes,
            shapes,
        }
    }

    /// The bin's box obstacles: floor, then the walls at small x, large x, small y, large y.
    pub fn boxes(&self) -> &[BoxObstacle] {
        &self.boxes
    }

    /// Minimum and maximum corners of the bin's inner cuboid.
    pub fn bin_inner(&self) -> ([f64; 3], [f64; 3]) {
        (self.inner.min, self.inner.max)
    }

    /// Whether `p` lies in the bin's inner cuboid (boundary included).
    pub fn in_bin(&self, p: [f64; 3]) -> bool {
        (0..3).all(|k| self.inner.min[k] <= p[k] && p[k] <= self.inner.max[k])
    }

    /// The base column, from the table top up to the shoulder, as `(start, end, radius)`.
    fn column(&self, frames: &[[f64; 3]; FRAME_COUNT]) -> ([f64; 3], [f64; 3], f64) {
        let s = frames[0];
        ([s[0], s[1], self.table_z], s, self.arm.base_column)
    }

    /// The robot's capsules in posture `frames` as `(start, end, radius)`, exactly as they are
    /// checked: the base column from the table up to the shoulder, then the upper arm, the
    /// forearm and the hand (for figures and reports).
    pub fn capsules(&self, frames: &[[f64; 3]; FRAME_COUNT]) -> [([f64; 3], [f64; 3], f64); 4] {
        let [upper, fore, hand] = self.arm.links(frames);
        [self.column(frames), upper, fore, hand]
    }

    /// Minimum signed distance, in metres, between the robot's capsules (posture given by the
    /// points of `Lwr4::frames`) and every obstacle: negative = penetration depth.
    ///
    /// The base column is checked against the bin and the ceiling only (it stands on the
    /// table); the arm's links against everything. Self-collision is not considered.
    pub fn clearance(&self, frames: &[[f64; 3]; FRAME_COUNT]) -> f64 {
        let column = self.column(frames);
        let mut best = self.capsule_clearance(column, false);
        for link in self.arm.links(frames) {
            best = best.min(self.capsule_clearance(link, true));
        }
        best
    }

    /// Whether any capsule touches or penetrates an obstacle; same pairs as [`Cell::clearance`].
    pub fn collides(&self, frames: &[[f64; 3]; FRAME_COUNT]) -> bool {
        self.link_clearances(frames).is_none()
    }

    /// [`Cell::collides`] with, when nothing collides, a lower bound of the clearance (metres) of
    /// each moving link (upper arm, forearm, hand): `None` exactly when [`Cell::collides`] is
    /// true. The bounds let a rollout skip the checks of postures that move no link that far
    /// (see `BinPicking::path_is_free`).
    pub(super) fn link_clearances(&self, frames: &[[f64; 3]; FRAME_COUNT]) -> Option<[f64; 3]> {
        let column = self.column(frames);
        let links = self.arm.links(frames);
        // The half-spaces first, for every capsule: they are two comparisons each and find most
        // collisions (the elbow in the ceiling, the hand in the table) before any box is tried.
        let column_clear = self.half_space_clearance(column, false)?;
        let mut clear = [0.0; 3];
        for (c, &link) in clear.iter_mut().zip(&links) {
            *c = self.half_space_clearance(link, true)?;
        }
        self.box_clearance(column, column_clear)?;
        for (c, &link) in clear.iter_mut().zip(&links) {
            *c = self.box_clearance(link, *c)?;
        }
        Some(clear)
    }

    fn capsule_clearance(&self, (a, b, r): ([f64; 3], [f64; 3], f64), table: bool) -> f64 {
        let mut best = self.ceiling_z - (a[2].max(b[2]) + r);
        if table {
            best = best.min(a[2].min(b[2]) - r - self.table_z);
        }
        let capsule = Capsule::new(Vector::from(a), Vector::from(b), r);
        for (pose, cuboid) in &self.shapes {
            // With a prediction larger than the cell, parry reports every pair's signed distance,
            // except that it reports no contact for some pairs within about 1 µm of touching
            // (found by the MuJoCo check, `mujoco_bin_check.py --boundary`); then the two are
            // apart, and the distance query measures how far.
            match query::contact(&Pose::IDENTITY, &capsule, pose, cuboid, 1e3) {
                Ok(Some(c)) => best = best.min(c.dist),
                _ => {
                    if let Ok(d) = query::distance(&Pose::IDENTITY, &capsule, pose, cuboid) {
                        best = best.min(d.distance);
                    }
                }
            }
        }
        best
    }

    /// `None` if the capsule `(a, b, r)` touches an obstacle (the table only if `table`), else
    /// a lower bound of its clearance in metres: exact for the half-spaces and the boxes near
    /// it, the gap between bounding boxes for the others.
    /// `None` if the capsule `(a, b, r)` touches the ceiling or (if `table`) the table, else its
    /// distance from them in metres.
    #[inline]
    fn half_space_clearance(
        &self,
        (a, b, r): ([f64; 3], [f64; 3], f64),
        table: bool,
    ) -> Option<f64> {
        let (top, bottom) = (a[2].max(b[2]) + r, a[2].min(b[2]) - r);
        if top >= self.ceiling_z || (table && bottom <= self.table_z) {
            return None;
        }
        let clear = self.ceiling_z - top;
        Some(if table {
            clear.min(bottom - self.table_z)
        } else {
            clear
        })
    }

    /// `None` if the capsule `(a, b, r)` touches a box of the bin, else the smaller of `clear`
    /// and a lower bound of its distance from the boxes in metres: exact for the boxes near it,
    /// the gap between bounding boxes for the others.
    fn box_clearance(&self, (a, b, r): ([f64; 3], [f64; 3], f64), clear: f64) -> Option<f64> {
        // The axis's bounding box, and the capsule's.
        let (amin, amax): ([f64; 3], [f64; 3]) = (
            std::array::from_fn(|k| a[k].min(b[k])),
            std::array::from_fn(|k| a[k].max(b[k])),
        );
        let lo: [f64; 3] = std::array::from_fn(|k| amin[k] - r);
        let hi: [f64; 3] = std::array::from_fn(|k| amax[k] + r);
        // The boxes are all at the same radius from the axis, so the smallest squared distance
        // of the axis (exact, or a bounding-box gap below it) needs one square root at the end.
        let clear_of = |axis_sq: f64| clear.min(axis_sq.sqrt() - r);
        // Exact rejection of the whole bin at once (every box lies in `outer`): the base column
        // and the upper arm are far from the bin in most postures.
        if separated(&lo, &hi, &self.outer) {
            return Some(clear_of(gap_sq(&amin, &amax, &self.outer)));
        }
        let mut axis_sq = f64::INFINITY;
        let mut capsule = None;
        for (bx, (pose, cuboid)) in self.boxes.iter().zip(&self.shapes) {
            // Exact rejection: the capsule's bounding box misses the obstacle.
            if separated(&lo, &hi, bx) {
                axis_sq = axis_sq.min(gap_sq(&amin, &amax, bx));
                continue;
            }
            // The exact distance of the axis decides unless it is within `NEAR_TOUCH` of the
            // radius; only then parry's test (the reference of every verdict) is asked.
            let d2 = segment_box_distance_sq(a, b, bx);
            if d2 <= (r + NEAR_TOUCH) * (r + NEAR_TOUCH) {
                if r > NEAR_TOUCH && d2 < (r - NEAR_TOUCH) * (r - NEAR_TOUCH) {
                    return None;
                }
                let capsule = capsule
                    .get_or_insert_with(|| Capsule::new(Vector::from(a), Vector::from(b), r));
                if query::intersection_test(&Pose::IDENTITY, &*capsule, pose, cuboid)
                    .map_or(true, |i| i.intersecting)
                {
                    return None;
                }
            }
            axis_sq = axis_sq.min(d2);
        }
        Some(clear_of(axis_sq))
    }
}

/// Whether the box `[lo, hi]` and `bx` are apart along some axis (strictly).
#[inline]
fn separated(lo: &[f64; 3], hi: &[f64; 3], bx: &BoxObstacle) -> bool {
    (0..3).any(|k| lo[k] > bx.max[k] || hi[k] < bx.min[k])
}

/// Squared distance between the box `[lo, hi]` and `bx` (0 if they overlap): a lower bound of
/// the squared distance between anything inside them.
#[inline]
fn gap_sq(lo: &[f64; 3], hi: &[f64; 3], bx: &BoxObstacle) -> f64 {
    let mut sum = 0.0;
    for k in 0..3 {
        let e = (lo[k] - bx.max[k]).max(bx.min[k] - hi[k]).max(0.0);
        sum += e * e;
    }
    sum
}

/// Band around a capsule's radius, in metres, in which [`Cell::collides`] leaves the verdict to
/// parry3d: outside it the hand-written distance [`segment_box_distance_sq`] (within 1e-9 m of
/// parry's, see the tests) cannot disagree with parry's test, so verdicts stay those of parry.
const NEAR_TOUCH: f64 = 1e-6;

/// Squared distance from the segment `a`–`b` to the box `bx` (0 if they meet), exact up to
/// rounding.
///
/// Along the segment `p(t) = a + t (b − a)`, `t ∈ [0, 1]`, the squared distance to the box is
/// convex and piecewise quadratic, with pieces delimited where `p(t)` crosses one of the box's
/// six face planes. On each piece the minimum of its quadratic, clamped to the piece, is a
/// candidate; the smallest candidate's distance, measured from its point, is the answer.
/// With it, [`Cell::collides`] checks 130 postures in 19.6 µs instead of 38.6 µs with parry's
/// capsule–cuboid `intersection_test` (GJK) for every pair the bounding boxes do not separate
/// (bench `collisions`, one thread; the hand-written test alone was 8.9 µs, the rest is the
/// clearance bounds that let rollouts skip most postures).
pub(super) fn segment_box_distance_sq(a: [f64; 3], b: [f64; 3], bx: &BoxObstacle) -> f64 {
    let d = sub(b, a);
    // Piece boundaries: 0, the crossings inside (0, 1) (at most two per axis), 1.
    let mut ts = [0.0; 8];
    let mut n = 1;
    for k in 0..3 {
        if d[k] != 0.0 {
            for plane in [bx.min[k], bx.max[k]] {
                let t = (plane - a[k]) / d[k];
                if t > 0.0 && t < 1.0 {
                    ts[n] = t;
                    n += 1;
                }
            }
        }
    }
    ts[n] = 1.0;
    n += 1;
    // Insertion sort of at most six crossings.
    for i in 2..n - 1 {
        let mut j = i;
        while j > 1 && ts[j - 1] > ts[j] {
            ts.swap(j - 1, j);
            j -= 1;
        }
    }
    let mut best = f64::INFINITY;
    for w in ts[..n].windows(2) {
        let (t0, t1) = (w[0], w[1]);
        let mid = 0.5 * (t0 + t1);
        // The quadratic Σ (c_k + t d_k)² over the axes on which the piece lies outside the slab.
        let (mut qa, mut qb) = (0.0, 0.0);
        for k in 0..3 {
            let p = a[k] + mid * d[k];
            let c = if p < bx.min[k] {
                a[k] - bx.min[k]
            } else if p > bx.max[k] {
                a[k] - bx.max[k]
            } else {
                continue;
            };
            qa += d[k] * d[k];
            qb += c * d[k];
        }
        let t = if qa > 0.0 {
            (-qb / qa).max(t0).min(t1)
        } else {
            t0
        };
        let p = std::array::from_fn(|k| a[k] + t * d[k]);
        best = best.min(point_box_distance_sq(p, bx));
        if best == 0.0 {
            break;
        }
    }
    best
}

/// Squared distance from `p` to the box `bx` (0 inside).
#[inline]
fn point_box_distance_sq(p: [f64; 3], bx: &BoxObstacle) -> f64 {
    let mut sum = 0.0;
    for k in 0..3 {
        let e = (bx.min[k] - p[k]).max(p[k] - bx.max[k]).max(0.0);
        sum += e * e;
    }
    sum
}

impl Default for Cell {
    fn default() -> Self {
        Cell::paper()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tasks::bin_picking::kuka::{DOF, IkParams, JOINT_LIMITS, Lwr4, SHOULDER_HEIGHT};
    use parry3d_f64::shape::Segment;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn robot() -> Lwr4 {
        Lwr4::in_cell(SHOULDER_HEIGHT).unwrap()
    }

    fn deg(q: [f64; DOF]) -> [f64; DOF] {
        q.map(f64::to_radians)
    }

    const START: [f64; DOF] = [90.0, -40.0, 0.0, 40.0, 0.0, -50.0, 0.0];

    fn random_posture(rng: &mut ChaCha8Rng) -> [f64; DOF] {
        std::array::from_fn(|i| rng.random_range(JOINT_LIMITS[i].0..JOINT_LIMITS[i].1))
    }

    fn lerp(a: [f64; 3], b: [f64; 3], t: f64) -> [f64; 3] {
        std::array::from_fn(|k| a[k] + t * (b[k] - a[k]))
    }

    /// Independent estimate: the capsule axis sampled every ≤ 0.5 mm, point distances to the
    /// half-spaces and boxes, minus the radius. Exact up to the sampling step while separated.
    fn brute_capsule(cell: &Cell, (a, b, r): ([f64; 3], [f64; 3], f64), table: bool) -> f64 {
        let len = (0..3).map(|k| (b[k] - a[k]).powi(2)).sum::<f64>().sqrt();
        let n = (len / 5e-4).ceil().max(1.0) as usize;
        let mut best = f64::INFINITY;
        for i in 0..=n {
            let p = lerp(a, b, i as f64 / n as f64);
            best = best.min(cell.ceiling_z - p[2]);
            if table {
                best = best.min(p[2] - cell.table_z);
            }
            for bx in cell.boxes() {
                best = best.min(bx.signed_distance(p));
            }
        }
        best - r
    }

    fn brute_clearance(cell: &Cell, frames: &[[f64; 3]; FRAME_COUNT]) -> f64 {
        let mut best = brute_capsule(cell, cell.column(frames), false);
        for link in cell.arm.links(frames) {
            best = best.min(brute_capsule(cell, link, true));
        }
        best
    }

    #[test]
    fn bin_cell_layout_matches_spec() {
        let cell = Cell::paper();
        assert_eq!(cell.bin_inner(), ([0.33, -0.15, 0.01], [0.63, 0.15, 0.31]));
        assert!(cell.in_bin([0.48, 0.0, 0.16]));
        assert!(!cell.in_bin([0.48, 0.0, 0.32]));
        assert!(!cell.in_bin([0.32, 0.0, 0.16]));
        // Every wall is 1 cm thick, floor on the table, rim at the inner top.
        for bx in cell.boxes() {
            let thin = (0..3)
                .map(|k| bx.max[k] - bx.min[k])
                .fold(f64::MAX, f64::min);
            assert!((thin - 0.01).abs() < 1e-12, "{bx:?}");
            assert_eq!(bx.min[2], 0.0);
        }
        // Points just inside the bin are free, points in the walls are not.
        assert!(
            cell.boxes()
                .iter()
                .all(|b| b.signed_distance([0.48, 0.0, 0.16]) > 0.0)
        );
        assert!(cell.boxes()[4].signed_distance([0.48, 0.155, 0.2]) < 0.0);
    }

    #[test]
    fn bin_cell_start_posture_is_free() {
        let cell = Cell::paper();
        let frames = robot().frames(&deg(START)).unwrap();
        let c = cell.clearance(&frames);
        eprintln!(
            "start posture: clearance {c:.4}, tool {:?}",
            frames[FRAME_COUNT - 1]
        );
        assert!(c > 0.0, "clearance {c}");
        assert!(!cell.collides(&frames));
    }

    #[test]
    fn bin_cell_straight_up_hits_the_ceiling() {
        let cell = Cell::paper();
        let frames = robot().frames(&[0.0; DOF]).unwrap();
        assert!((frames[FRAME_COUNT - 1][2] - (0.31 + 0.893)).abs() < 1e-12);
        assert!(cell.collides(&frames));
        // The hand's rounded end is the tool point itself.
        let expected = 0.78 - (0.31 + 0.893);
        assert!((cell.clearance(&frames) - expected).abs() < 1e-9);
    }

    #[test]
    fn bin_cell_forearm_through_a_wall_collides() {
        let (cell, robot) = (Cell::paper(), robot());
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let mut found = 0;
        for _ in 0..200_000 {
            let frames = robot.frames(&random_posture(&mut rng)).unwrap();
            let [upper, fore, hand] = cell.arm.links(&frames);
            // The forearm's axis itself passes through a wall, nothing else touches anything.
            let walls = &cell.boxes()[1..];
            let through = (0..=200).any(|i| {
                let p = lerp(fore.0, fore.1, i as f64 / 200.0);
                walls.iter().any(|w| w.signed_distance(p) < 0.0)
            });
            if !through
                || brute_capsule(&cell, upper, true) <= 0.0
                || brute_capsule(&cell, hand, true) <= 0.0
                || brute_capsule(&cell, cell.column(&frames), false) <= 0.0
            {
                continue;
            }
            assert!(cell.collides(&frames), "{frames:?}");
            assert!(cell.clearance(&frames) < 0.0);
            found += 1;
            if found == 5 {
                return;
            }
        }
        panic!("found only {found} postures with the forearm through a wall");
    }

    /// Position-only IK to the bin centre, first to a point above the bin and then down.
    ///
    /// From the start posture of docs/design.md §5 (joint 1 at 90°, the arm comes over the +y wall)
    /// the forearm ends within ±2 mm of the +y wall's rim (clearance +0.6 mm to −2.2 mm for
    /// intermediate heights 0.40..0.70 m), so that route is not asserted; started in the x–z
    /// plane (joint 1 at 0, elbow up) the arm comes in over the robot-side wall with 5.5 cm to
    /// spare (an intermediate point at 0.65 m already puts the elbow into the ceiling).
    #[test]
    fn bin_cell_tool_at_bin_centre_by_ik() {
        let (cell, robot) = (Cell::paper(), robot());
        let params = IkParams {
            restarts: 0,
            ..IkParams::default()
        };
        let q0 = deg([0.0, -30.0, 0.0, 80.0, 0.0, -60.0, 0.0]);
        for h in [0.45, 0.55] {
            let above = robot.ik([0.48, 0.0, h], &q0, &params).unwrap();
            assert!(above.converged, "{above:?}");
            assert!(!cell.collides(&robot.frames(&above.q).unwrap()));
            let sol = robot.ik([0.48, 0.0, 0.16], &above.q, &params).unwrap();
            assert!(sol.converged, "{sol:?}");
            let frames = robot.frames(&sol.q).unwrap();
            let c = cell.clearance(&frames);
            eprintln!("above at {h}: clearance {c:.4}");
            assert!(
                c > 0.02 && !cell.collides(&frames),
                "clearance {c}, q {:?}",
                sol.q
            );
            assert!(cell.in_bin(frames[FRAME_COUNT - 1]));
        }
    }

    #[test]
    fn bin_cell_clearance_matches_point_sampling() {
        let (cell, robot) = (Cell::paper(), robot());
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let (mut near, mut tried, mut worst) = (0, 0, 0.0f64);
        while tried < 40 {
            let frames = robot.frames(&random_posture(&mut rng)).unwrap();
            let (c, brute) = (cell.clearance(&frames), brute_clearance(&cell, &frames));
            assert_eq!(cell.collides(&frames), c <= 0.0, "clearance {c}");
            if brute < 0.0 {
                // Penetration depth and sampled depth differ in general; the sign must agree.
                assert!(c < 2e-3, "clearance {c}, sampled {brute}");
                continue;
            }
            tried += 1;
            assert!((c - brute).abs() < 2e-3, "clearance {c}, sampled {brute}");
            worst = worst.max((c - brute).abs());
            // Count the cases decided by a bin box rather than a half-space.
            let box_only = cell.arm.links(&frames).iter().all(|&(a, b, r)| {
                cell.ceiling_z - a[2].max(b[2]) - r > c + 1e-9 && a[2].min(b[2]) - r > c + 1e-9
            });
            if box_only {
                near += 1;
            }
        }
        eprintln!("{tried} separated postures, {near} decided by a bin box, max |Δ| {worst:.2e}");
        assert!(near > 0, "no random posture was closest to the bin");
    }

    /// The hand-written segment–box distance against parry3d on 100,000 random capsule–box
    /// pairs: the same verdict as parry's capsule–cuboid test (touching or not) and the same
    /// distance of the axis as parry's segment–cuboid distance within 1e-9 m.
    #[test]
    fn bin_segment_box_distance_matches_parry() {
        let mut rng = ChaCha8Rng::seed_from_u64(2017);
        let (mut hits, mut worst) = (0, 0.0f64);
        let pairs = 100_000;
        for i in 0..pairs {
            // Boxes of the cell and random ones (thin plates to cubes), segments around them
            // (some degenerate, some axis-parallel), radii of the arm's capsules.
            let bx = if i % 2 == 0 {
                Cell::paper().boxes()[i / 2 % 5]
            } else {
                let c: [f64; 3] = std::array::from_fn(|_| rng.random_range(-0.5..0.5));
                let h: [f64; 3] = std::array::from_fn(|_| rng.random_range(0.002..0.3));
                BoxObstacle {
                    min: std::array::from_fn(|k| c[k] - h[k]),
                    max: std::array::from_fn(|k| c[k] + h[k]),
                }
            };
            let around = |rng: &mut ChaCha8Rng| -> [f64; 3] {
                std::array::from_fn(|k| rng.random_range(bx.min[k] - 0.4..bx.max[k] + 0.4))
            };
            let a = around(&mut rng);
            let mut b = match i % 10 {
                0 => a,
                1 => {
                    let mut b = a;
                    b[i / 10 % 3] += rng.random_range(-0.5..0.5);
                    b
                }
                _ => around(&mut rng),
            };
            if i % 10 == 2 {
                b = lerp(a, b, 0.01);
            }
            let r = [0.04, 0.05, 0.065, 0.08][i % 4];
            let mine = segment_box_distance_sq(a, b, &bx).sqrt();
            let c = |k: usize| 0.5 * (bx.min[k] + bx.max[k]);
            let h = |k: usize| 0.5 * (bx.max[k] - bx.min[k]);
            let pose = Pose::translation(c(0), c(1), c(2));
            let cuboid = Cuboid::new(Vector::new(h(0), h(1), h(2)));
            let capsule = Capsule::new(Vector::from(a), Vector::from(b), r);
            let hit = query::intersection_test(&Pose::IDENTITY, &capsule, &pose, &cuboid)
                .unwrap()
                .intersecting;
            assert_eq!(
                mine <= r,
                hit,
                "pair {i}: {a:?} {b:?} r {r} {bx:?}, distance {mine}"
            );
            // parry's capsule distance is GJK's, within about 1e-8 m; its distance of the
            // capsule's axis (a segment) to the cuboid is exact, and the capsule's is that
            // minus the radius.
            let axis = Segment::new(Vector::from(a), Vector::from(b));
            let theirs = query::distance(&Pose::IDENTITY, &axis, &pose, &cuboid)
                .unwrap()
                .distance;
            let dev = (mine - theirs).abs();
            assert!(dev < 1e-9, "pair {i}: {mine} vs {theirs}");
            worst = worst.max(dev);
            hits += hit as usize;
        }
        eprintln!("{hits} of {pairs} pairs touch, max |Δ| {worst:.1e} m");
        assert!(hits > pairs / 10 && hits < pairs * 9 / 10);
    }

    /// The collision test of the first version: parry3d for every pair the bounding boxes do
    /// not separate.
    fn collides_parry(cell: &Cell, frames: &[[f64; 3]; FRAME_COUNT]) -> bool {
        let capsule_collides = |(a, b, r): ([f64; 3], [f64; 3], f64), table: bool| {
            if a[2].max(b[2]) + r >= cell.ceiling_z || (table && a[2].min(b[2]) - r <= cell.table_z)
            {
                return true;
            }
            let capsule = Capsule::new(Vector::from(a), Vector::from(b), r);
            cell.shapes.iter().any(|(pose, cuboid)| {
                query::intersection_test(&Pose::IDENTITY, &capsule, pose, cuboid)
                    .map_or(true, |i| i.intersecting)
            })
        };
        capsule_collides(cell.column(frames), false)
            || cell
                .arm
                .links(frames)
                .into_iter()
                .any(|link| capsule_collides(link, true))
    }

    /// [`Cell::collides`] gives parry's verdict on random postures and on postures reaching into
    /// the bin (where the hand and the forearm pass close to the walls).
    #[test]
    fn bin_cell_collides_matches_parry() {
        let (cell, robot) = (Cell::paper(), robot());
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let start = deg(START);
        let params = IkParams {
            restarts: 0,
            ..IkParams::default()
        };
        let mut hits = 0;
        for i in 0..20_000 {
            let q = if i % 4 == 0 {
                let t = [
                    rng.random_range(0.3..0.66),
                    rng.random_range(-0.18..0.18),
                    rng.random_range(0.0..0.4),
                ];
                robot.ik(t, &start, &params).unwrap().q
            } else {
                random_posture(&mut rng)
            };
            let frames = robot.frames(&q).unwrap();
            let verdict = cell.collides(&frames);
            assert_eq!(verdict, collides_parry(&cell, &frames), "{q:?}");
            hits += verdict as usize;
            // The clearances that let rollouts skip checks are lower bounds (parry's distances
            // are GJK's, within about 1e-8 m).
            if let Some(bounds) = cell.link_clearances(&frames) {
                for (link, bound) in cell.arm.links(&frames).into_iter().zip(bounds) {
                    let exact = cell.capsule_clearance(link, true);
                    assert!(bound <= exact + 1e-7, "{q:?}: {bound} > {exact}");
                    assert!(bound > 0.0);
                }
            }
        }
        eprintln!("{hits} of 20000 postures collide");
    }

    /// A posture whose upper arm is 0.27 µm from the wall at small x, for which parry's
    /// `contact` reports no contact at all: the clearance must still be that distance (it was
    /// 5.3 mm, the next obstacle's).
    #[test]
    fn bin_cell_clearance_at_a_near_touch_parry_misses() {
        let (cell, robot) = (Cell::paper(), robot());
        let q = [
            0x40043a6903a2c9ad,
            0x3ff771cc00ca6ea8,
            0x400356376f1b1cd5,
            0x3fed6521764a5916,
            0x3fc3a26414502bf0,
            0xbff804afd9bb3781,
            0x400128a0e154cb8e,
        ]
        .map(f64::from_bits);
        let frames = robot.frames(&q).unwrap();
        let c = cell.clearance(&frames);
        assert!((c - 2.7085e-7).abs() < 1e-10, "clearance {c}");
        assert!(!cell.collides(&frames));
    }

    /// Timing, run with `cargo test --release -p skill-babbling --lib bin_cell_timing -- --ignored --nocapture`.
    #[test]
    #[ignore]
    fn bin_cell_timing() {
        let (cell, robot) = (Cell::paper(), robot());
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut postures: Vec<_> = (0..1000)
            .map(|_| robot.frames(&random_posture(&mut rng)).unwrap())
            .collect();
        // Postures near the bin (tool inside it), the case that matters during babbling.
        let params = IkParams::default();
        for i in 0..200 {
            let t = [
                0.40 + 0.16 * (i % 5) as f64 / 4.0,
                -0.08 + 0.04 * (i % 5) as f64,
                0.06 + 0.001 * i as f64,
            ];
            let sol = robot.ik(t, &deg(START), &params).unwrap();
            postures.push(robot.frames(&sol.q).unwrap());
        }
        let reps = 200;
        for (name, set) in [("random", &postures[..1000]), ("in bin", &postures[1000..])] {
            let t = std::time::Instant::now();
            let mut hits = 0usize;
            for _ in 0..reps {
                for f in set {
                    hits += std::hint::black_box(cell.collides(std::hint::black_box(f))) as usize;
                }
            }
            let per = t.elapsed().as_secs_f64() / (reps * set.len()) as f64;
            let t = std::time::Instant::now();
            let mut acc = 0.0;
            for _ in 0..reps / 10 {
                for f in set {
                    acc += std::hint::black_box(cell.clearance(std::hint::black_box(f)));
                }
            }
            let per_c = t.elapsed().as_secs_f64() / (reps / 10 * set.len()) as f64;
            println!(
                "{name}: collides {:.3} us, clearance {:.3} us, colliding {:.1} % ({acc:.1})",
                per * 1e6,
                per_c * 1e6,
                100.0 * hits as f64 / (reps * set.len()) as f64
            );
        }
    }
}
