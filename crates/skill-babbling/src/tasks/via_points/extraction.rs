//! Extracting the via points of a demonstration (Sect. 5.2 of the paper): the most prominent
//! minima of its speed.
//!
//! The via points of a demonstration are the interior minima of its speed with the largest
//! prominence ("minimum velocity criterion"). Prominence is taken as in signal processing, on
//! the speed turned upside down: from a minimum, walk left until the speed drops below the
//! minimum's (or the signal ends) and take the highest speed passed; the same to the right;
//! the prominence is the lower of the two heights minus the minimum. A dip on the way into a
//! deeper valley thus counts only as deep as it stands out, not by how low it is.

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
}
