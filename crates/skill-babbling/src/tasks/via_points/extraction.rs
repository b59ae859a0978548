//! Extracting the via points of a demonstration (Sect. 5.2 of the paper): the prominent minima
//! of its speed.
//!
//! The via points of a demonstration are the interior minima of its speed that stand out
//! ("minimum velocity criterion"). Prominence is taken as in signal processing (topographic
//! prominence), on the speed turned upside down: from a minimum, walk left until the speed drops
//! below the minimum's (or the signal ends) and take the highest speed passed; the same to the
//! right; the prominence is the lower of the two heights minus the minimum. A dip on the way into
//! a deeper valley thus counts only as deep as it stands out, not by how low it is.
//!
//! **The rule** (docs/design.md §4.5). The speed is the centred difference, smoothed by a moving
//! average of `2·smoothing + 1` samples. Candidates are its interior minima at least
//! `max(1, smoothing)` samples from either end: the start and the end of the motion, where the
//! averaging window is cut short, never give a via point. The via points are then
//!
//! * with no count given, every candidate whose prominence exceeds [`PROMINENCE_FRACTION`]
//!   (4 %) of the peak speed (the largest value of the smoothed speed), so no count is needed;
//! * with a count V given (`via.count`), the V candidates of largest prominence.
//!
//! Either way they are returned in time order. The fraction is chosen so that the paper's three
//! LASA motions get their counts (Angle 1, Sshape 2, WShape 3, demonstration 0, smoothing 5) and
//! the built-in arc, S and M shapes theirs (1, 2, 3): on those the rule picks exactly the minima
//! the count picked before. Over demonstration 0 of the 30 LASA shapes, 4 % lies in the widest
//! gap between relative prominences (none in (3.4 %, 4.6 %)); docs/lasa-shapes.md lists what it
//! finds for every shape.

use crate::error::{Error, Result, check};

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

/// The fraction of the peak speed that a minimum's prominence must exceed to be a via point
/// when no count is given; see the [module docs](self) and docs/design.md §4.5.
pub const PROMINENCE_FRACTION: f64 = 0.04;

/// The via points among the interior minima of `signal`, in index order, by the rule in the
/// [module docs](self): minima closer than `max(1, margin)` samples to either end are dropped;
/// of the rest, with `count` = `None` every minimum whose prominence exceeds
/// [`PROMINENCE_FRACTION`] of the signal's maximum, with `Some(v)` the `v` of largest
/// prominence (ties go to the earlier minimum).
///
/// Fails, with an error naming `via.count`, if `count` is `Some(0)`, if there are fewer than
/// `v` candidates, or, with no count, if no candidate is prominent enough.
pub fn prominent_minima(
    signal: &[f64],
    count: Option<usize>,
    margin: usize,
) -> Result<Vec<Minimum>> {
    if let Some(v) = count {
        check::at_least("via.count", v, 1)?;
    }
    let n = signal.len();
    let margin = margin.max(1);
    let mut found: Vec<Minimum> = minima(signal)
        .into_iter()
        .filter(|m| m.step >= margin && m.step + margin < n)
        .collect();
    let Some(v) = count else {
        let peak = signal.iter().copied().fold(0.0, f64::max);
        let threshold = PROMINENCE_FRACTION * peak;
        let most = found.iter().map(|m| m.prominence).fold(0.0, f64::max);
        found.retain(|m| m.prominence > threshold);
        if found.is_empty() {
            return Err(Error::Config(no_prominent_minimum(n, margin, most, peak)));
        }
        return Ok(found);
    };
    if found.len() < v {
        return Err(Error::setting(
            "via.count",
            v,
            format!(
                "at most {}: the speed has only {} interior minima at least {margin} samples from \
                 either end (unset `via.count` to take those more prominent than {:.0} % of the \
                 peak speed)",
                found.len(),
                found.len(),
                100.0 * PROMINENCE_FRACTION
            ),
        ));
    }
    // A stable sort keeps index order among equal prominences.
    found.sort_by(|a, b| b.prominence.total_cmp(&a.prominence));
    found.truncate(v);
    found.sort_by_key(|m| m.step);
    Ok(found)
}

/// The error text for a speed without a prominent minimum.
fn no_prominent_minimum(n: usize, margin: usize, most: f64, peak: f64) -> String {
    let pct = 100.0 * PROMINENCE_FRACTION;
    let candidates = if most > 0.0 {
        format!(
            "the most prominent has a prominence of {:.1} % of the peak speed",
            100.0 * most / peak
        )
    } else {
        format!("it has no interior minimum at least {margin} samples from either end of the {n}")
    };
    format!(
        "no via point: the demonstration's speed has no minimum more prominent than {pct:.0} % \
         of its peak speed ({candidates}); set `via.count` to take that many of its most \
         prominent minima anyway, or choose another demonstration (`via.demo`)"
    )
}

/// The via points of a demonstration: the [`prominent_minima`] of its [`speed`] with the given
/// smoothing (and an edge margin of `max(1, smoothing)` samples), in time order; `count` as in
/// [`prominent_minima`] (`None`: the prominence rule, `Some(v)`: the `v` most prominent).
///
/// Fails on a demonstration of fewer than 3 samples, ragged or non-finite samples,
/// `count` = `Some(0)`, fewer minima than `count`, or (with no count) no prominent minimum.
pub fn via_points(
    demo: &[Vec<f64>],
    count: Option<usize>,
    smoothing: usize,
) -> Result<Vec<ViaPoint>> {
    if let Some(v) = count {
        check::at_least("via.count", v, 1)?;
    }
    Ok(
        prominent_minima(&speed(demo, smoothing)?, count, smoothing)?
            .into_iter()
            .map(|m| ViaPoint {
                step: m.step,
                position: demo[m.step].clone(),
            })
            .collect(),
    )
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tasks::via_points::demos::{Shape, builtin_demo};

    #[test]
    fn asking_for_more_via_points_than_minima_fails() {
        // The designed via points are the only interior minima: no stray ones in a segment.
        for shape in Shape::ALL {
            let demo = builtin_demo(shape);
            let n = shape.via_count();
            assert_eq!(minima(&speed(&demo, 0).unwrap()).len(), n, "{shape}");
            let err = via_points(&demo, Some(n + 1), 0).unwrap_err().to_string();
            assert!(err.contains(&format!("only {n} interior minima")), "{err}");
            assert!(err.contains("`via.count`"), "{err}");
        }
        let err = via_points(&builtin_demo(Shape::S), Some(0), 0).unwrap_err();
        assert!(err.to_string().contains("`via.count`"), "{err}");
    }

    #[test]
    fn the_prominence_rule_finds_the_builtin_counts_and_the_same_points_as_the_count() {
        for shape in Shape::ALL {
            let demo = builtin_demo(shape);
            for smoothing in [0, 1, 2, 5] {
                let by_rule = via_points(&demo, None, smoothing).unwrap();
                let by_count = via_points(&demo, Some(shape.via_count()), smoothing).unwrap();
                assert_eq!(by_rule, by_count, "{shape}, smoothing {smoothing}");
            }
        }
    }

    #[test]
    fn the_rule_keeps_minima_above_the_fraction_of_the_peak() {
        // Peak 10: the threshold is 0.4.
        //          0    1    2    3    4    5    6    7    8     9    10    11
        let s = [0.0, 5.0, 4.5, 5.0, 1.0, 3.0, 2.7, 3.0, 10.0, 2.0, 10.0, 0.0];
        let found = minima(&s);
        let expected = [(2, 0.5), (4, 4.0), (6, 0.3), (9, 8.0)];
        assert_eq!(found.len(), expected.len());
        for (m, (step, p)) in found.iter().zip(expected) {
            assert_eq!(m.step, step);
            assert!((m.prominence - p).abs() < 1e-12, "{m:?}");
        }
        let steps = |c, margin| -> Vec<usize> {
            prominent_minima(&s, c, margin)
                .unwrap()
                .iter()
                .map(|m| m.step)
                .collect()
        };
        assert_eq!(steps(None, 0), [2, 4, 9]);
        // A count overrides the rule: the most prominent, returned in time order.
        assert_eq!(steps(Some(1), 0), [9]);
        assert_eq!(steps(Some(2), 1), [4, 9]);
        assert_eq!(steps(Some(4), 1), [2, 4, 6, 9]);
        // The margin drops minima near the ends: 2 and 9 lie within 3 samples of them.
        assert_eq!(steps(None, 3), [4]);
        assert_eq!(steps(Some(2), 3), [4, 6]);
        let err = prominent_minima(&s, Some(3), 3).unwrap_err().to_string();
        assert!(
            err.contains("`via.count` = 3") && err.contains("at most 2"),
            "{err}"
        );
    }

    #[test]
    fn a_speed_without_a_prominent_minimum_is_an_error_naming_via_count() {
        // Minima of prominence 0.2 under a peak of 10 (2 %), and none at all.
        let flat = [0.0, 5.0, 4.8, 5.0, 10.0, 0.0];
        let err = prominent_minima(&flat, None, 1).unwrap_err().to_string();
        assert!(
            err.contains("`via.count`") && err.contains("2.0 % of the peak speed"),
            "{err}"
        );
        assert_eq!(prominent_minima(&flat, Some(1), 1).unwrap()[0].step, 2);
        let ramp = [0.0, 1.0, 2.0, 3.0, 0.0];
        let err = prominent_minima(&ramp, None, 1).unwrap_err().to_string();
        assert!(
            err.contains("no interior minimum") && err.contains("`via.count`"),
            "{err}"
        );
        // A demonstration at constant speed: a straight line at a uniform (exact) pace.
        let line: Vec<Vec<f64>> = (0..17).map(|i| vec![i as f64 / 16.0 - 1.0, 0.0]).collect();
        let err = via_points(&line, None, 0).unwrap_err().to_string();
        assert!(err.contains("no via point"), "{err}");
        assert!(via_points(&line, Some(1), 0).is_err());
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
        let top: Vec<usize> = prominent_minima(&s, Some(3), 1)
            .unwrap()
            .iter()
            .map(|m| m.step)
            .collect();
        assert_eq!(top, [4, 6, 8]);
        assert_eq!(prominent_minima(&s, Some(5), 1).unwrap(), found);
        assert!(prominent_minima(&s, Some(6), 1).is_err());
        assert!(prominent_minima(&s, Some(0), 1).is_err());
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
        assert!(via_points(&[vec![0.0], vec![1.0]], None, 0).is_err());
        let mut demo = builtin_demo(Shape::Arc);
        demo[3] = vec![0.0];
        assert!(via_points(&demo, Some(1), 0).is_err());
        let mut demo = builtin_demo(Shape::Arc);
        demo[3][0] = f64::NAN;
        let err = via_points(&demo, None, 0).unwrap_err().to_string();
        assert!(err.contains("sample 3"), "{err}");
    }
}
