//! Evaluation: the reaching error (8) of an inverse model on test targets, and summary
//! statistics of errors (the paper reports medians with 25th/75th percentiles).
//!
//! Evaluation only reads the model and the plant: it never trains and draws no random numbers,
//! so evaluating during a run cannot change the run.

pub use crate::core::ErrorStats;
use crate::core::{InverseModel, Plant};

/// Mean, quartiles and maximum of `errors`; `None` for an empty slice.
///
/// NaN entries count as infinite errors (a failed reach), so that no statistic is ever NaN.
pub fn error_stats(errors: &[f64]) -> Option<ErrorStats> {
    if errors.is_empty() {
        return None;
    }
    let mut sorted: Vec<f64> = errors
        .iter()
        .map(|&e| if e.is_nan() { f64::INFINITY } else { e })
        .collect();
    sorted.sort_unstable_by(f64::total_cmp);
    let mean = sorted.iter().sum::<f64>() / sorted.len() as f64;
    Some(ErrorStats {
        // A sum of +inf and −inf would be NaN; errors are never negative, but stay safe.
        mean: if mean.is_nan() { f64::INFINITY } else { mean },
        median: percentile(&sorted, 0.5),
        p25: percentile(&sorted, 0.25),
        p75: percentile(&sorted, 0.75),
        p90: Some(percentile(&sorted, 0.9)),
        max: sorted[sorted.len() - 1],
        count: sorted.len(),
    })
}

/// The `q`-quantile (`q` in [0, 1], clamped) of ascending `sorted`, interpolated linearly between
/// order statistics as numpy's default (`method="linear"`); NaN for an empty slice.
///
/// Unlike a plain `a + (b − a)·t`, an infinite neighbour gives infinity rather than NaN, and
/// equal neighbours give exactly their value.
pub fn percentile(sorted: &[f64], q: f64) -> f64 {
    let n = sorted.len();
    if n == 0 || q.is_nan() {
        return f64::NAN;
    }
    let pos = q.clamp(0.0, 1.0) * (n - 1) as f64;
    let i = (pos.floor() as usize).min(n - 1);
    let t = pos - i as f64;
    let a = sorted[i];
    if t == 0.0 || i + 1 == n {
        return a;
    }
    let b = sorted[i + 1];
    if a == b {
        return a;
    }
    if a.is_infinite() || b.is_infinite() {
        // Strictly between the two order statistics: the infinite one wins.
        return if a.is_infinite() { a } else { b };
    }
    // numpy's `_lerp`: interpolate from the nearer end, which keeps the result within [a, b].
    let diff = b - a;
    if t >= 0.5 {
        b - diff * (1.0 - t)
    } else {
        a + diff * t
    }
}

/// The reaching error (8), `e(x) = |x − f(g(x))|`: the distance between `target` and the outcome
/// of the model's action for it, clipped to the plant's bounds as the babbler executes it.
///
/// A failed rollout (non-finite outcome) gives `f64::INFINITY`, never NaN. Panics if the plant
/// returns an outcome of another length than `target` (a bug of the plant or the caller).
pub fn reaching_error<P: Plant + ?Sized, G: InverseModel + ?Sized>(
    plant: &P,
    model: &G,
    target: &[f64],
) -> f64 {
    let mut action = vec![0.0; model.output_dim()];
    error_with(plant, model, target, &mut action)
}

/// Reaching errors (8) for every target, in order.
pub fn reaching_errors<P: Plant + ?Sized, G: InverseModel + ?Sized>(
    plant: &P,
    model: &G,
    targets: &[Vec<f64>],
) -> Vec<f64> {
    let mut action = vec![0.0; model.output_dim()];
    targets
        .iter()
        .map(|x| error_with(plant, model, x, &mut action))
        .collect()
}

/// [`reaching_error`] with a caller-owned action buffer.
fn error_with<P: Plant + ?Sized, G: InverseModel + ?Sized>(
    plant: &P,
    model: &G,
    target: &[f64],
    action: &mut [f64],
) -> f64 {
    outcome_error(&execute(plant, model, target, action).outcome, target, None)
}

/// Executes the model's action for `target` as the babbler would: `g(x)`, clipped to the
/// plant's bounds, into `action`, then rolled out. Evaluation and queries all go through here.
pub fn execute<P: Plant + ?Sized, G: InverseModel + ?Sized>(
    plant: &P,
    model: &G,
    target: &[f64],
    action: &mut [f64],
) -> crate::core::Rollout {
    model.predict_into(target, action);
    if let Some(bounds) = plant.action_bounds() {
        bounds.clip(action);
    }
    plant.rollout(action)
}

pub use crate::core::outcome_error;

/// Spearman's rank correlation ρ of `a` and `b` (same length): the Pearson correlation of
/// their ranks, tied values sharing their mean rank; infinities rank last. `None` for fewer
/// than 3 pairs, a NaN, or when either side has one value only (no ranking to compare).
pub fn rank_correlation(a: &[f64], b: &[f64]) -> Option<f64> {
    if a.len() != b.len() || a.len() < 3 || a.iter().chain(b).any(|v| v.is_nan()) {
        return None;
    }
    let (ra, rb) = (ranks(a), ranks(b));
    let mean = (a.len() as f64 - 1.0) / 2.0;
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for (x, y) in ra.iter().zip(&rb) {
        let (dx, dy) = (x - mean, y - mean);
        sab += dx * dy;
        saa += dx * dx;
        sbb += dy * dy;
    }
    (saa > 0.0 && sbb > 0.0).then(|| (sab / (saa * sbb).sqrt()).clamp(-1.0, 1.0))
}

/// The ranks 0..n of `v` (no NaN), ties sharing their mean rank.
fn ranks(v: &[f64]) -> Vec<f64> {
    let mut order: Vec<usize> = (0..v.len()).collect();
    order.sort_by(|&i, &j| v[i].total_cmp(&v[j]));
    let mut out = vec![0.0; v.len()];
    let mut start = 0;
    while start < order.len() {
        let mut end = start + 1;
        while end < order.len() && v[order[end]] == v[order[start]] {
            end += 1;
        }
        let rank = (start + end - 1) as f64 / 2.0;
        for &i in &order[start..end] {
            out[i] = rank;
        }
        start = end;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rank_correlation_of_monotonic_reversed_tied_and_flat_data() {
        let a = [0.1, 0.5, 0.2, 3.0, f64::INFINITY];
        let up: Vec<f64> = a.iter().map(|v| v * 2.0 + 1.0).collect();
        assert_eq!(rank_correlation(&a, &up), Some(1.0));
        let down: Vec<f64> = a.iter().map(|v| -v).collect();
        assert_eq!(rank_correlation(&a, &down), Some(-1.0));
        // Ties share their mean rank: ranks (0.5, 0.5, 2) against (0, 1, 2).
        let r = rank_correlation(&[1.0, 1.0, 2.0], &[1.0, 2.0, 3.0]).unwrap();
        assert!((r - 0.866_025_403_784_438_6).abs() < 1e-12, "{r}");
        assert_eq!(rank_correlation(&[1.0, 1.0, 1.0], &[1.0, 2.0, 3.0]), None);
        assert_eq!(rank_correlation(&[1.0, 2.0], &[1.0, 2.0]), None);
        assert_eq!(
            rank_correlation(&[1.0, f64::NAN, 2.0], &[1.0, 2.0, 3.0]),
            None
        );
    }
    use crate::core::{ActionBounds, Rollout, Samples};

    /// `x = y` for two dimensions, optionally within a box; NaN when `y[0]` is exactly 7.
    struct Identity {
        bounds: Option<ActionBounds>,
    }

    impl Plant for Identity {
        fn action_dim(&self) -> usize {
            2
        }
        fn outcome_dim(&self) -> usize {
            2
        }
        fn action_bounds(&self) -> Option<&ActionBounds> {
            self.bounds.as_ref()
        }
        fn rollout(&self, y: &[f64]) -> Rollout {
            if y[0] == 7.0 {
                Rollout::outcome(vec![f64::NAN, 0.0])
            } else {
                Rollout::outcome(y.to_vec())
            }
        }
    }

    /// `g(x) = x + shift` in every dimension.
    struct Shift(f64);

    impl InverseModel for Shift {
        fn input_dim(&self) -> usize {
            2
        }
        fn output_dim(&self) -> usize {
            2
        }
        fn predict_into(&self, x: &[f64], y: &mut [f64]) {
            for (yi, xi) in y.iter_mut().zip(x) {
                *yi = xi + self.0;
            }
        }
        fn learn(&mut self, _: &Samples) {}
    }

    /// A redundant 2 → 1 plant, `x = y1 + y2`, with a model that splits `x` unevenly.
    struct Sum;

    impl Plant for Sum {
        fn action_dim(&self) -> usize {
            2
        }
        fn outcome_dim(&self) -> usize {
            1
        }
        fn rollout(&self, y: &[f64]) -> Rollout {
            Rollout::outcome(vec![y[0] + y[1]])
        }
    }

    struct Split;

    impl InverseModel for Split {
        fn input_dim(&self) -> usize {
            1
        }
        fn output_dim(&self) -> usize {
            2
        }
        fn predict_into(&self, x: &[f64], y: &mut [f64]) {
            y[0] = 0.25 * x[0];
            y[1] = 0.75 * x[0] - 0.2;
        }
        fn learn(&mut self, _: &Samples) {}
    }

    #[test]
    fn percentiles_interpolate_like_numpy() {
        let a = [1.0, 2.0, 3.0, 4.0];
        assert_eq!(percentile(&a, 0.0), 1.0);
        assert_eq!(percentile(&a, 1.0), 4.0);
        assert_eq!(percentile(&a, 0.5), 2.5);
        assert_eq!(percentile(&a, 0.25), 1.75);
        assert_eq!(percentile(&a, 0.75), 3.25);
        assert!((percentile(&a, 0.1) - 1.3).abs() < 1e-15);
        assert_eq!(percentile(&a, -1.0), 1.0, "q is clamped");
        assert_eq!(percentile(&a, 2.0), 4.0, "q is clamped");
        assert_eq!(percentile(&[5.0], 0.3), 5.0);
        assert!(percentile(&[], 0.5).is_nan());
        assert!(percentile(&a, f64::NAN).is_nan());
        // Infinite neighbours: never NaN.
        let inf = f64::INFINITY;
        assert_eq!(percentile(&[1.0, 2.0, inf], 0.75), inf);
        assert_eq!(percentile(&[1.0, 2.0, inf], 0.25), 1.5);
        assert_eq!(percentile(&[1.0, inf, inf], 0.75), inf);
        assert_eq!(percentile(&[1.0, 2.0, inf], 0.5), 2.0);
    }

    #[test]
    fn error_stats_summarise() {
        assert_eq!(error_stats(&[]), None);
        // np.percentile([3, 1, 4, 1, 5, 9, 2, 6], [25, 50, 75, 90]) = [1.75, 3.5, 5.25, 6.9].
        let s = error_stats(&[3.0, 1.0, 4.0, 1.0, 5.0, 9.0, 2.0, 6.0]).unwrap();
        assert!((s.p90.unwrap() - 6.9).abs() < 1e-12, "{s:?}");
        assert_eq!(
            s,
            ErrorStats {
                mean: 3.875,
                median: 3.5,
                p25: 1.75,
                p75: 5.25,
                p90: s.p90,
                max: 9.0,
                count: 8
            }
        );
        let one = error_stats(&[0.02]).unwrap();
        assert_eq!(
            (one.mean, one.median, one.p25, one.p75, one.max, one.count),
            (0.02, 0.02, 0.02, 0.02, 0.02, 1)
        );
        // A failed reach (infinite, or NaN from a careless caller) dominates but is never NaN.
        let bad = error_stats(&[0.1, f64::NAN, 0.3, 0.2]).unwrap();
        assert_eq!(
            (bad.mean, bad.max, bad.p75),
            (f64::INFINITY, f64::INFINITY, f64::INFINITY)
        );
        assert!((bad.median - 0.25).abs() < 1e-15);
        assert!((bad.p25 - 0.175).abs() < 1e-15);
    }

    #[test]
    fn reaching_error_is_the_distance_to_the_outcome() {
        let plant = Identity { bounds: None };
        let e = reaching_error(&plant, &Shift(0.1), &[0.3, -0.2]);
        assert!((e - 0.1 * 2f64.sqrt()).abs() < 1e-12, "{e}");
        assert_eq!(reaching_error(&plant, &Shift(0.0), &[0.3, -0.2]), 0.0);
        // Redundant plant, 1-D outcome: 0.25 x + 0.75 x − 0.2 misses by 0.2.
        let e = reaching_error(&Sum, &Split, &[0.8]);
        assert!((e - 0.2).abs() < 1e-12, "{e}");
        // Works through trait objects too.
        let (p, g): (&dyn Plant, &dyn InverseModel) = (&plant, &Shift(0.1));
        assert!((reaching_error(p, g, &[0.0, 0.0]) - 0.1 * 2f64.sqrt()).abs() < 1e-12);
    }

    #[test]
    fn reaching_error_executes_the_clipped_action() {
        let plant = Identity {
            bounds: Some(ActionBounds::new(vec![-0.5, -0.5], vec![0.5, 0.5]).unwrap()),
        };
        // g(x) = (0.55, 0.1) is clipped to (0.5, 0.1): the error is |(0.05, 0.1)|, not √2·0.1.
        let e = reaching_error(&plant, &Shift(0.1), &[0.45, 0.0]);
        assert!((e - 0.05f64.hypot(0.1)).abs() < 1e-12, "{e}");
        // A target outside the box cannot be reached closer than the box allows.
        let e = reaching_error(&plant, &Shift(0.0), &[1.0, -1.0]);
        assert!((e - 0.5 * 2f64.sqrt()).abs() < 1e-12, "{e}");
    }

    #[test]
    fn failed_rollouts_give_infinity() {
        let plant = Identity { bounds: None };
        // The plant fails for y[0] = 7, i.e. x[0] = 6.9 with a shift of 0.1.
        assert_eq!(
            reaching_error(&plant, &Shift(0.1), &[6.9, 0.0]),
            f64::INFINITY
        );
        // A model that outputs NaN: the clip keeps NaN, the outcome is NaN, the error infinite.
        assert_eq!(
            reaching_error(&plant, &Shift(f64::NAN), &[0.0, 0.0]),
            f64::INFINITY
        );
        let bounded = Identity {
            bounds: Some(ActionBounds::new(vec![-1.0, -1.0], vec![1.0, 1.0]).unwrap()),
        };
        assert_eq!(
            reaching_error(&bounded, &Shift(f64::NAN), &[0.0, 0.0]),
            f64::INFINITY
        );
    }

    #[test]
    fn reaching_errors_keep_the_target_order() {
        let plant = Identity { bounds: None };
        let model = Shift(0.1);
        let targets = vec![vec![0.0, 0.0], vec![6.9, 0.0], vec![1.0, 2.0]];
        let errors = reaching_errors(&plant, &model, &targets);
        assert_eq!(errors.len(), 3);
        for (e, t) in errors.iter().zip(&targets) {
            assert_eq!(*e, reaching_error(&plant, &model, t));
        }
        assert_eq!(errors[1], f64::INFINITY);
        assert!(reaching_errors(&plant, &model, &[]).is_empty());
    }
}
