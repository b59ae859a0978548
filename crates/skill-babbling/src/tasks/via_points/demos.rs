//! Demonstrations and their via points (Sect. 5.2 of the paper, docs/design.md §4).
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
//!
//! How via points are found in a demonstration is in [`extraction`](super::extraction).

use super::extraction::ViaPoint;
use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
use std::fmt;
use std::str::FromStr;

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
    /// [module docs](self)); [`via_points`](super::via_points) finds exactly these steps on
    /// [`builtin_demo`].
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
    use crate::tasks::via_points::extraction::via_points;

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
            let found = via_points(&demo, None, 0).unwrap();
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
                let found = via_points(&demo, None, smoothing).unwrap();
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
