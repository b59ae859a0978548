//! Demonstrations and their via points (Sect. 5.2 of the paper, SPEC 3).
//!
//! The via points of a demonstration are the interior minima of its speed with the largest
//! prominence ("minimum velocity criterion"). Prominence is taken as in signal processing, on
//! the speed turned upside down: from a minimum, walk left until the speed drops below the
//! minimum's (or the signal ends) and take the highest speed passed; the same to the right;
//! the prominence is the lower of the two heights minus the minimum. A dip on the way into a
//! deeper valley thus counts only as deep as it stands out, not by how low it is.
//!
//! The built-in demonstrations (the tool needs no data files) are analytic curves in the
//! style of the paper's Fig. 9, K = 150 samples from (−1, 0) to (0, 0). Each is one smooth,
//! tangent-continuous path traversed rest to rest between consecutive via points with the
//! minimum-jerk timing `s(t) = 10t³ − 15t⁴ + 6t⁵`: the path has no corners, yet the motion
//! comes to rest exactly at the via points, which are therefore exact speed minima.
//!
//! | shape | via points (step: position) |
//! |-------|-----------------------------|
//! | arc   | 75: (−0.5, 0.5) |
//! | S     | 37: (−0.75, 0.4), 112: (−0.25, −0.4) |
//! | M     | 41: (−0.8, 0.6), 75: (−0.5, 0.2), 108: (−0.2, 0.6) |
//!
//! The steps split the 149 steps in proportion to the path length between via points, so that
//! all segments reach about the same peak speed.

use crate::error::{Error, Result, check};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
use std::fmt;
use std::str::FromStr;

/// A via point: where the demonstration is at a given step.
#[derive(Clone, Debug, PartialEq)]
pub struct ViaPoint {
    /// The 0-based step k_i at which the motion is to pass the point.
    pub step: usize,
    /// The demonstration's position at that step.
    pub position: Vec<f64>,
}

/// An interior local minimum of a signal.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Minimum {
    /// Its index (for a flat run of equal values, the middle of the run, rounded down).
    pub step: usize,
    /// How far it lies below the lower of its two bounding heights; see the [module docs](self).
    pub prominence: f64,
}

/// The speed `‖u_{k+1} − u_{k−1}‖ / 2` at every sample (one-sided differences at the two ends),
/// then averaged over a window of `2·smoothing + 1` samples (shortened at the ends) unless
/// `smoothing` is 0. Recorded data need a little smoothing, or jitter makes minima everywhere.
pub fn speed(demo: &[Vec<f64>], smoothing: usize) -> Result<Vec<f64>> {
    check_demo(demo)?;
    let k = demo.len();
    let dist = |a: &[f64], b: &[f64]| {
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - y).powi(2))
            .sum::<f64>()
            .sqrt()
    };
    let raw: Vec<f64> = (0..k)
        .map(|j| match j {
            0 => dist(&demo[1], &demo[0]),
            _ if j == k - 1 => dist(&demo[k - 1], &demo[k - 2]),
            _ => 0.5 * dist(&demo[j + 1], &demo[j - 1]),
        })
        .collect();
    if smoothing == 0 {
        return Ok(raw);
    }
    Ok((0..k)
        .map(|j| {
            let window = &raw[j.saturating_sub(smoothing)..(j + smoothing + 1).min(k)];
            window.iter().sum::<f64>() / window.len() as f64
        })
        .collect())
}

/// All interior local minima of `signal` with their prominence, in index order.
///
/// An interior minimum is a sample, or a flat run of equal samples, with strictly higher
/// neighbours on both sides; the first and last samples never are. NaN compares as nothing,
/// so a signal containing NaN may hide minima next to it.
pub fn minima(signal: &[f64]) -> Vec<Minimum> {
    let n = signal.len();
    let mut found = Vec::new();
    let mut i = 1;
    while i + 1 < n {
        if signal[i] < signal[i - 1] {
            let mut end = i;
            while end + 1 < n && signal[end + 1] == signal[i] {
                end += 1;
            }
            if end + 1 < n && signal[end + 1] > signal[i] {
                found.push(Minimum {
                    step: (i + end) / 2,
                    prominence: prominence(signal, i, end),
                });
            }
            i = end + 1;
        } else {
            i += 1;
        }
    }
    found
}

/// Prominence of the minimum occupying `signal[first..=last]` (a flat run or one sample).
fn prominence(signal: &[f64], first: usize, last: usize) -> f64 {
    let value = signal[first];
    let left = signal[..first]
        .iter()
        .rev()
        .take_while(|&&s| s >= value)
        .fold(value, |m, &s| m.max(s));
    let right = signal[last + 1..]
        .iter()
        .take_while(|&&s| s >= value)
        .fold(value, |m, &s| m.max(s));
    left.min(right) - value
}

/// The `count` interior minima of `signal` with the largest prominence, in index order; ties
/// in prominence go to the earlier minimum. Fails if `count` is 0 or there are fewer minima.
pub fn prominent_minima(signal: &[f64], count: usize) -> Result<Vec<Minimum>> {
    check::at_least("via points", count, 1)?;
    let mut found = minima(signal);
    if found.len() < count {
        return Err(Error::setting(
            "via points",
            count,
            format!(
                "at most {}: the speed has only {} interior minima",
                found.len(),
                found.len()
            ),
        ));
    }
    // A stable sort keeps index order among equal prominences.
    found.sort_by(|a, b| b.prominence.total_cmp(&a.prominence));
    found.truncate(count);
    found.sort_by_key(|m| m.step);
    Ok(found)
}

/// The `count` via points of a demonstration: the [`prominent_minima`] of its [`speed`] with
/// the given smoothing, in time order.
///
/// Fails on a demonstration of fewer than 3 samples, ragged or non-finite samples, `count` = 0,
/// or a speed with fewer than `count` interior minima.
pub fn via_points(demo: &[Vec<f64>], count: usize, smoothing: usize) -> Result<Vec<ViaPoint>> {
    check::at_least("via points", count, 1)?;
    Ok(prominent_minima(&speed(demo, smoothing)?, count)?
        .into_iter()
        .map(|m| ViaPoint {
            step: m.step,
            position: demo[m.step].clone(),
        })
        .collect())
}

fn check_demo(demo: &[Vec<f64>]) -> Result<()> {
    if demo.len() < 3 {
        return Err(Error::setting(
            "demonstration length K",
            demo.len(),
            "at least 3 samples (a speed with an interior)",
        ));
    }
    check::samples("demonstration", demo)?;
    Ok(())
}

/// K of the built-in demonstrations (Sect. 5.2).
pub const DEMO_LEN: usize = 150;

/// The built-in demonstrations, after the paper's Fig. 9; see the [module docs](self).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Shape {
    /// A half circle over (−0.5, 0.5): one via point.
    Arc,
    /// A sideways S of two half ellipses, up then down: two via points.
    S,
    /// An M with rounded tops: three via points.
    M,
}

impl Shape {
    /// Every shape, in the paper's order.
    pub const ALL: [Shape; 3] = [Shape::Arc, Shape::S, Shape::M];

    /// The name as parsed by [`FromStr`]: "arc", "s" or "m".
    pub fn name(self) -> &'static str {
        match self {
            Shape::Arc => "arc",
            Shape::S => "s",
            Shape::M => "m",
        }
    }

    /// Via points V of the shape (1, 2, 3).
    pub fn via_count(self) -> usize {
        self.knots().len() - 2
    }

    /// The via points the demonstration was designed through (the table in the
    /// [module docs](self)); [`via_points`] finds exactly these steps on [`builtin_demo`].
    pub fn designed_via_points(self) -> Vec<ViaPoint> {
        let knots = self.knots();
        knots[1..knots.len() - 1]
            .iter()
            .map(|&(step, sigma)| ViaPoint {
                step,
                position: self.path(sigma).to_vec(),
            })
            .collect()
    }

    /// (step, path parameter σ) of the start, the via points and the end.
    fn knots(self) -> &'static [(usize, f64)] {
        match self {
            Shape::Arc => &[(0, 0.0), (75, 0.5), (149, 1.0)],
            Shape::S => &[(0, 0.0), (37, 0.25), (112, 0.75), (149, 1.0)],
            Shape::M => &[(0, 0.0), (41, 0.2), (75, 0.5), (108, 0.8), (149, 1.0)],
        }
    }

    /// The path at σ ∈ [0, 1]: smooth, tangent-continuous, from (−1, 0) to (0, 0), and with a
    /// non-zero tangent everywhere, so that the timing alone decides where the motion rests.
    fn path(self, sigma: f64) -> [f64; 2] {
        match self {
            Shape::Arc => {
                let a = PI * sigma;
                [-0.5 - 0.5 * a.cos(), 0.5 * a.sin()]
            }
            Shape::S => {
                // Two half ellipses (semi-axes 0.25, 0.4) meeting at (−0.5, 0), where both
                // run straight down.
                let a = 2.0 * PI * sigma;
                let x = if sigma <= 0.5 {
                    -0.75 - 0.25 * a.cos()
                } else {
                    -0.25 + 0.25 * a.cos()
                };
                [x, 0.4 * a.sin()]
            }
            Shape::M => {
                // x advances uniformly; y rises steeply to the tops at 0.6, dips to 0.2 in the
                // middle, with a horizontal tangent at every via point.
                let blend = |t: f64| 0.5 * (1.0 - (PI * t).cos());
                let y = if sigma <= 0.2 {
                    0.6 * (0.5 * PI * sigma / 0.2).sin()
                } else if sigma <= 0.5 {
                    0.6 - 0.4 * blend((sigma - 0.2) / 0.3)
                } else if sigma <= 0.8 {
                    0.2 + 0.4 * blend((sigma - 0.5) / 0.3)
                } else {
                    0.6 * (0.5 * PI * (1.0 - sigma) / 0.2).sin()
                };
                [-1.0 + sigma, y]
            }
        }
    }
}

impl fmt::Display for Shape {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Shape {
    type Err = Error;

    /// "arc", "s" or "m", in any letter case.
    fn from_str(s: &str) -> Result<Self> {
        Shape::ALL
            .into_iter()
            .find(|shape| shape.name().eq_ignore_ascii_case(s))
            .ok_or_else(|| {
                Error::setting("shape", format!("{s:?}"), "one of \"arc\", \"s\", \"m\"")
            })
    }
}

/// The built-in demonstration of `shape`: [`DEMO_LEN`] samples of (x, y) from (−1, 0) to
/// (0, 0), at rest at the start, the end and every designed via point.
pub fn builtin_demo(shape: Shape) -> Vec<Vec<f64>> {
    let min_jerk = |t: f64| t * t * t * (10.0 + t * (-15.0 + 6.0 * t));
    let mut demo = Vec::with_capacity(DEMO_LEN);
    for seg in shape.knots().windows(2) {
        let ((k0, s0), (k1, s1)) = (seg[0], seg[1]);
        // Each segment starts at its first knot; the last one also includes the end.
        let last = if k1 == DEMO_LEN - 1 { k1 } else { k1 - 1 };
        for k in k0..=last {
            let t = (k - k0) as f64 / (k1 - k0) as f64;
            demo.push(shape.path(s0 + (s1 - s0) * min_jerk(t)).to_vec());
        }
    }
    demo
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: &[f64], b: &[f64]) -> bool {
        a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-12)
    }

    #[test]
    fn demos_run_from_minus_one_to_the_origin_in_150_samples() {
        for shape in Shape::ALL {
            let demo = builtin_demo(shape);
            assert_eq!(demo.len(), DEMO_LEN, "{shape}");
            assert!(close(&demo[0], &[-1.0, 0.0]), "{shape}: {:?}", demo[0]);
            assert!(close(&demo[DEMO_LEN - 1], &[0.0, 0.0]), "{shape}");
            assert!(demo.iter().all(|u| u.len() == 2));
        }
    }

    #[test]
    fn designed_via_points_are_the_table_in_the_docs() {
        let table: [&[(usize, [f64; 2])]; 3] = [
            &[(75, [-0.5, 0.5])],
            &[(37, [-0.75, 0.4]), (112, [-0.25, -0.4])],
            &[(41, [-0.8, 0.6]), (75, [-0.5, 0.2]), (108, [-0.2, 0.6])],
        ];
        for (shape, expected) in Shape::ALL.into_iter().zip(table) {
            let designed = shape.designed_via_points();
            assert_eq!(designed.len(), shape.via_count());
            assert_eq!(designed.len(), expected.len());
            for (v, (step, pos)) in designed.iter().zip(expected) {
                assert_eq!(v.step, *step, "{shape}");
                assert!(close(&v.position, pos), "{shape}: {:?}", v.position);
            }
        }
    }

    #[test]
    fn via_points_of_the_builtin_demos_are_the_designed_ones() {
        for shape in Shape::ALL {
            let demo = builtin_demo(shape);
            let designed = shape.designed_via_points();
            let found = via_points(&demo, shape.via_count(), 0).unwrap();
            let steps: Vec<usize> = found.iter().map(|v| v.step).collect();
            let want: Vec<usize> = designed.iter().map(|v| v.step).collect();
            assert_eq!(steps, want, "{shape}");
            for (f, d) in found.iter().zip(&designed) {
                assert!(close(&f.position, &d.position), "{shape}");
                assert_eq!(f.position, demo[f.step]);
            }
            // Light smoothing, as for recorded data, keeps them within a step: a window over
            // a minimum between segments of unequal duration leans to the slower side.
            for smoothing in [1, 2] {
                let found = via_points(&demo, shape.via_count(), smoothing).unwrap();
                for (f, step) in found.iter().zip(&want) {
                    assert!(
                        f.step.abs_diff(*step) <= 1,
                        "{shape}, {smoothing}: {found:?}"
                    );
                }
            }
        }
    }

    #[test]
    fn asking_for_more_via_points_than_minima_fails() {
        // The designed via points are the only interior minima: no stray ones in a segment.
        for shape in Shape::ALL {
            let demo = builtin_demo(shape);
            let n = shape.via_count();
            assert_eq!(minima(&speed(&demo, 0).unwrap()).len(), n, "{shape}");
            let err = via_points(&demo, n + 1, 0).unwrap_err().to_string();
            assert!(err.contains(&format!("only {n} interior minima")), "{err}");
        }
        assert!(via_points(&builtin_demo(Shape::S), 0, 0).is_err());
    }

    #[test]
    fn prominence_picks_the_most_prominent_minima_not_the_lowest() {
        //            0    1    2    3    4    5    6    7    8    9    10    11    12
        let s = [
            3.0, 2.0, 0.5, 0.6, 0.4, 3.0, 1.5, 3.0, 0.2, 0.3, 0.25, 0.35, 3.0,
        ];
        let found = minima(&s);
        let expected = [(2, 0.1), (4, 2.6), (6, 1.5), (8, 2.8), (10, 0.05)];
        assert_eq!(found.len(), expected.len());
        for (m, (step, p)) in found.iter().zip(expected) {
            assert_eq!(m.step, step);
            assert!((m.prominence - p).abs() < 1e-12, "{m:?}");
        }
        // The three most prominent, in time order, are 4, 6 and 8, although 10 and 2 lie
        // lower than 6; asking for all five returns them all, for six fails.
        let top: Vec<usize> = prominent_minima(&s, 3)
            .unwrap()
            .iter()
            .map(|m| m.step)
            .collect();
        assert_eq!(top, [4, 6, 8]);
        assert_eq!(prominent_minima(&s, 5).unwrap(), found);
        assert!(prominent_minima(&s, 6).is_err());
        assert!(prominent_minima(&s, 0).is_err());
    }

    #[test]
    fn flat_minima_take_the_middle_and_edges_are_never_minima() {
        let found = minima(&[2.0, 1.0, 1.0, 1.0, 2.0]);
        assert_eq!(
            found,
            [Minimum {
                step: 2,
                prominence: 1.0
            }]
        );
        assert!(minima(&[0.0, 1.0, 2.0, 1.0, 0.0]).is_empty());
        assert!(minima(&[1.0, 0.5, 0.5]).is_empty());
    }

    #[test]
    fn bad_demonstrations_are_rejected() {
        assert!(via_points(&[vec![0.0], vec![1.0]], 1, 0).is_err());
        let mut demo = builtin_demo(Shape::Arc);
        demo[3] = vec![0.0];
        assert!(via_points(&demo, 1, 0).is_err());
        let mut demo = builtin_demo(Shape::Arc);
        demo[3][0] = f64::NAN;
        let err = via_points(&demo, 1, 0).unwrap_err().to_string();
        assert!(err.contains("sample 3"), "{err}");
    }

    #[test]
    fn shapes_parse_from_their_names() {
        for shape in Shape::ALL {
            assert_eq!(shape.name().parse::<Shape>().unwrap(), shape);
            assert_eq!(shape.to_string(), shape.name());
        }
        assert_eq!("M".parse::<Shape>().unwrap(), Shape::M);
        let err = "w".parse::<Shape>().unwrap_err().to_string();
        assert!(err.contains("\"arc\", \"s\", \"m\""), "{err}");
        let s: Shape = serde_json::from_str("\"s\"").unwrap();
        assert_eq!(s, Shape::S);
    }
}
