//! Weighting criteria (Sect. 3.2.1): the efficiency criterion (3)-(4) and the trait for others.

use super::plant::Rollout;
use super::rows::Rows;

/// What a criterion sees of one episode: the seed, and per rollout its target, executed
/// action and result.
#[derive(Clone, Copy, Debug)]
pub struct EpisodeView<'a> {
    /// The seed prototype `x_seed`.
    pub seed_outcome: &'a [f64],
    /// `y_seed = g(x_seed)` with the model as it was before this episode's update.
    pub seed_action: &'a [f64],
    /// The drawn targets `x*_i`, R × M.
    pub targets: &'a Rows,
    /// The executed (clipped) actions `y_i`, R × N.
    pub actions: &'a Rows,
    /// What each action produced.
    pub rollouts: &'a [Rollout],
    /// `false` for a rollout whose outcome is not finite; its weight is 0 whatever a criterion says.
    pub valid: &'a [bool],
}

impl EpisodeView<'_> {
    /// Number of rollouts.
    pub fn len(&self) -> usize {
        self.rollouts.len()
    }

    /// Whether the episode has no rollout.
    pub fn is_empty(&self) -> bool {
        self.rollouts.is_empty()
    }
}

/// A weighting criterion `w_i^s ≥ 0`; the babbler multiplies all criteria (5).
pub trait Criterion: Send + Sync {
    /// Short name, used in reports.
    fn name(&self) -> &str;
    /// Writes one weight per rollout into `weights` (same length as the episode).
    ///
    /// Entries of invalid rollouts may hold anything: they are zeroed afterwards. A negative or
    /// non-finite weight counts as 0. An error (a criterion written in another language that
    /// raised) ends the episode's `tell` before anything is learned.
    fn weigh(&self, episode: &EpisodeView<'_>, weights: &mut [f64]) -> crate::Result<()>;
}

impl<C: Criterion + ?Sized> Criterion for Box<C> {
    fn name(&self) -> &str {
        (**self).name()
    }
    fn weigh(&self, episode: &EpisodeView<'_>, weights: &mut [f64]) -> crate::Result<()> {
        (**self).weigh(episode, weights)
    }
}

impl<C: Criterion + ?Sized> Criterion for std::sync::Arc<C> {
    fn name(&self) -> &str {
        (**self).name()
    }
    fn weigh(&self, episode: &EpisodeView<'_>, weights: &mut [f64]) -> crate::Result<()> {
        (**self).weigh(episode, weights)
    }
}

/// The efficiency criterion (3)-(4): large outcome change for small action change, relative to
/// the episode's largest changes.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Efficiency;

fn distance(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(u, v)| (u - v) * (u - v))
        .sum::<f64>()
        .sqrt()
}

impl Criterion for Efficiency {
    fn name(&self) -> &str {
        "efficiency"
    }

    fn weigh(&self, ep: &EpisodeView<'_>, weights: &mut [f64]) -> crate::Result<()> {
        let mut max_dx = 0.0_f64;
        let mut max_dy = 0.0_f64;
        for i in 0..ep.len() {
            let dx = distance(&ep.rollouts[i].outcome, ep.seed_outcome);
            let dy = distance(ep.actions.row(i), ep.seed_action);
            if ep.valid[i] && dx.is_finite() && dy.is_finite() {
                max_dx = max_dx.max(dx);
                max_dy = max_dy.max(dy);
                weights[i] = if dy > 0.0 { dx / dy } else { 0.0 };
            } else {
                weights[i] = 0.0;
            }
        }
        // No outcome moved: nothing in this episode tells the model anything.
        let scale = if max_dx > 0.0 { max_dy / max_dx } else { 0.0 };
        for w in weights.iter_mut() {
            *w *= scale;
        }
        Ok(())
    }
}

/// The feasibility criterion (17): weight 1 for a rollout that kept the plant's constraints
/// ([`Rollout::feasible`]), 0 otherwise.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Feasible;

impl Criterion for Feasible {
    fn name(&self) -> &str {
        "feasible"
    }

    fn weigh(&self, ep: &EpisodeView<'_>, weights: &mut [f64]) -> crate::Result<()> {
        for (w, r) in weights.iter_mut().zip(ep.rollouts) {
            *w = if r.feasible { 1.0 } else { 0.0 };
        }
        Ok(())
    }
}

/// The direction criterion of goal babbling (Rolf, Steil and Gienger 2010), not used in the
/// skill-babbling paper: `w_i = ½ (1 + cos ∠(x*_i − x_seed, x_i − x_seed))`, so a rollout that
/// moved the outcome away from where its target lay counts less, and one that moved opposite
/// to it counts nothing. Where the inverse has several branches (a singular posture between
/// them), such rollouts are the ones that crossed to another branch; learning them averages
/// the branches. A zero target offset or outcome change gives ½ (no direction to compare).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Direction;

impl Criterion for Direction {
    fn name(&self) -> &str {
        "direction"
    }

    fn weigh(&self, ep: &EpisodeView<'_>, weights: &mut [f64]) -> crate::Result<()> {
        for (i, w) in weights.iter_mut().enumerate() {
            let (mut dot, mut nt, mut nx) = (0.0, 0.0, 0.0);
            for ((t, x), s) in ep
                .targets
                .row(i)
                .iter()
                .zip(&ep.rollouts[i].outcome)
                .zip(ep.seed_outcome)
            {
                let (a, b) = (t - s, x - s);
                dot += a * b;
                nt += a * a;
                nx += b * b;
            }
            let norm = (nt * nx).sqrt();
            let cos = if norm > 0.0 { dot / norm } else { 0.0 };
            *w = 0.5 * (1.0 + cos.clamp(-1.0, 1.0));
        }
        Ok(())
    }
}

/// How a softmax criterion is normalised over the rollouts of an episode.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SoftmaxNorm {
    /// `exp(−α (J_i − min_j J_j))`: the best rollout gets 1; cannot overflow (docs/design.md §1).
    #[default]
    Max,
    /// `exp(−α J_i) / Σ_j exp(−α J_j)`, as printed in (14): every weight is then about 1/R.
    Sum,
}

/// A softmax over a cost of each rollout (14): cheaper rollouts weigh more, `α` sets how much.
///
/// The cost comes from a function of the rollout (e.g. the jerk or the path length of its
/// trajectory); a rollout whose cost is not finite gets weight 0.
pub struct Softmax<F> {
    name: String,
    alpha: f64,
    norm: SoftmaxNorm,
    cost: F,
}

impl<F: Fn(&super::plant::Rollout) -> f64 + Send + Sync> Softmax<F> {
    /// A softmax criterion called `name` over `cost` with selectivity `alpha` (finite, ≥ 0).
    pub fn new(
        name: impl Into<String>,
        alpha: f64,
        norm: SoftmaxNorm,
        cost: F,
    ) -> crate::Result<Self> {
        crate::error::check::non_negative("alpha", alpha)?;
        Ok(Softmax {
            name: name.into(),
            alpha,
            norm,
            cost,
        })
    }
}

impl<F: Fn(&super::plant::Rollout) -> f64 + Send + Sync> Criterion for Softmax<F> {
    fn name(&self) -> &str {
        &self.name
    }

    fn weigh(&self, ep: &EpisodeView<'_>, weights: &mut [f64]) -> crate::Result<()> {
        let costs: Vec<f64> = (0..ep.len())
            .map(|i| {
                if ep.valid[i] {
                    (self.cost)(&ep.rollouts[i])
                } else {
                    f64::NAN
                }
            })
            .collect();
        let best = costs
            .iter()
            .copied()
            .filter(|c| c.is_finite())
            .fold(f64::INFINITY, f64::min);
        for (w, c) in weights.iter_mut().zip(&costs) {
            // Relative to the best cost, so that exp never overflows and the best gets 1.
            *w = if c.is_finite() {
                (-self.alpha * (c - best)).exp()
            } else {
                0.0
            };
        }
        if self.norm == SoftmaxNorm::Sum {
            let total: f64 = weights.iter().sum();
            if total > 0.0 {
                weights.iter_mut().for_each(|w| *w /= total);
            }
        }
        Ok(())
    }
}

/// The task-region constraint (15): weight 1 for outcomes inside a region, 0 outside.
pub struct InRegion<F> {
    name: String,
    inside: F,
}

impl<F: Fn(&[f64]) -> bool + Send + Sync> InRegion<F> {
    /// A region criterion called `name`; `inside(x)` says whether outcome `x` is in the region.
    pub fn new(name: impl Into<String>, inside: F) -> Self {
        InRegion {
            name: name.into(),
            inside,
        }
    }
}

impl<F: Fn(&[f64]) -> bool + Send + Sync> Criterion for InRegion<F> {
    fn name(&self) -> &str {
        &self.name
    }

    fn weigh(&self, ep: &EpisodeView<'_>, weights: &mut [f64]) -> crate::Result<()> {
        for (w, r) in weights.iter_mut().zip(ep.rollouts) {
            *w = if (self.inside)(&r.outcome) { 1.0 } else { 0.0 };
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn efficiency_by_hand() {
        // Seed x = (0, 0), y = (0, 0, 0).
        let rollouts = vec![
            Rollout::outcome(vec![3.0, 4.0]), // |dx| = 5
            Rollout::outcome(vec![1.0, 0.0]), // |dx| = 1
            Rollout::outcome(vec![0.0, 2.0]), // |dx| = 2
            Rollout::outcome(vec![9.0, 9.0]), // invalid below
        ];
        let actions = vec![
            vec![1.0, 2.0, 2.0], // |dy| = 3
            vec![0.0, 0.0, 2.0], // |dy| = 2
            vec![0.0, 0.0, 0.0], // |dy| = 0 -> weight 0
            vec![100.0, 0.0, 0.0],
        ];
        let targets = vec![vec![0.0; 2]; 4];
        let (targets, actions) = (rows(&targets), rows(&actions));
        let ep = EpisodeView {
            seed_outcome: &[0.0, 0.0],
            seed_action: &[0.0, 0.0, 0.0],
            targets: &targets,
            actions: &actions,
            rollouts: &rollouts,
            valid: &[true, true, true, false],
        };
        let mut w = vec![f64::NAN; 4];
        Efficiency.weigh(&ep, &mut w).unwrap();
        // max |dy| = 3, max |dx| = 5 over valid rollouts: scale 3/5.
        let expected = [5.0 / 3.0 * 0.6, 1.0 / 2.0 * 0.6, 0.0, 0.0];
        for (a, b) in w.iter().zip(expected) {
            assert!((a - b).abs() < 1e-15, "{w:?}");
        }
    }

    #[test]
    fn no_task_change_gives_zero_not_nan() {
        let rollouts = vec![Rollout::outcome(vec![1.0]); 2];
        let actions = vec![vec![1.0], vec![2.0]];
        let targets = vec![vec![1.0]; 2];
        let (targets, actions) = (rows(&targets), rows(&actions));
        let ep = EpisodeView {
            seed_outcome: &[1.0],
            seed_action: &[0.0],
            targets: &targets,
            actions: &actions,
            rollouts: &rollouts,
            valid: &[true, true],
        };
        let mut w = vec![f64::NAN; 2];
        Efficiency.weigh(&ep, &mut w).unwrap();
        assert_eq!(w, vec![0.0, 0.0]);
    }

    fn rows(v: &[Vec<f64>]) -> Rows {
        Rows::from_rows(v[0].len(), v).unwrap()
    }

    fn view_of<'a>(
        rollouts: &'a [Rollout],
        actions: &'a Rows,
        targets: &'a Rows,
        valid: &'a [bool],
    ) -> EpisodeView<'a> {
        EpisodeView {
            seed_outcome: &[0.0],
            seed_action: &[0.0],
            targets,
            actions,
            rollouts,
            valid,
        }
    }

    #[test]
    fn softmax_by_hand_in_both_norms() {
        let rollouts: Vec<Rollout> = [1.0, 2.0, 4.0, f64::NAN]
            .iter()
            .map(|&c| Rollout::outcome(vec![c]))
            .collect();
        let actions = vec![vec![0.0]; 4];
        let targets = vec![vec![0.0]; 4];
        let valid = [true, true, true, true];
        let (actions, targets) = (rows(&actions), rows(&targets));
        let ep = view_of(&rollouts, &actions, &targets, &valid);
        let cost = |r: &Rollout| r.outcome[0];
        let mut w = vec![0.0; 4];
        Softmax::new("c", 0.5, SoftmaxNorm::Max, cost)
            .unwrap()
            .weigh(&ep, &mut w)
            .unwrap();
        let expected = [1.0, (-0.5f64).exp(), (-1.5f64).exp(), 0.0];
        for (a, b) in w.iter().zip(expected) {
            assert!((a - b).abs() < 1e-15, "{w:?}");
        }
        Softmax::new("c", 0.5, SoftmaxNorm::Sum, cost)
            .unwrap()
            .weigh(&ep, &mut w)
            .unwrap();
        let z: f64 = expected.iter().sum();
        for (a, b) in w.iter().zip(expected) {
            assert!((a - b / z).abs() < 1e-15, "{w:?}");
        }
        // Huge costs and α do not overflow: the best still gets 1.
        let big: Vec<Rollout> = [1e6, 1e6 + 1.0]
            .iter()
            .map(|&c| Rollout::outcome(vec![c]))
            .collect();
        let (a2, t2) = (rows(&vec![vec![0.0]; 2]), rows(&vec![vec![0.0]; 2]));
        let ep = view_of(&big, &a2, &t2, &valid[..2]);
        let mut w = vec![0.0; 2];
        Softmax::new("c", 100.0, SoftmaxNorm::Max, cost)
            .unwrap()
            .weigh(&ep, &mut w)
            .unwrap();
        assert_eq!(w[0], 1.0);
        assert!(w[1] >= 0.0 && w[1] < 1e-40);
        assert!(Softmax::new("c", -1.0, SoftmaxNorm::Max, cost).is_err());
    }

    #[test]
    fn region_is_binary() {
        let rollouts: Vec<Rollout> = [0.1, 0.5, -0.2]
            .iter()
            .map(|&c| Rollout::outcome(vec![c]))
            .collect();
        let actions = vec![vec![0.0]; 3];
        let targets = vec![vec![0.0]; 3];
        let valid = [true; 3];
        let mut w = vec![9.0; 3];
        InRegion::new("r", |x: &[f64]| x[0].abs() <= 0.3)
            .weigh(
                &view_of(&rollouts, &rows(&actions), &rows(&targets), &valid),
                &mut w,
            )
            .unwrap();
        assert_eq!(w, vec![1.0, 0.0, 1.0]);
    }

    #[test]
    fn direction_by_hand() {
        // Seed at the origin; targets along +x; outcomes along +x, +y, −x and at the seed.
        let rollouts: Vec<Rollout> = [[2.0, 0.0], [0.0, 3.0], [-1.0, 0.0], [0.0, 0.0]]
            .iter()
            .map(|o| Rollout::outcome(o.to_vec()))
            .collect();
        let targets = vec![vec![1.0, 0.0]; 4];
        let actions = vec![vec![0.0]; 4];
        let valid = [true; 4];
        let (actions, targets) = (rows(&actions), rows(&targets));
        let mut view = view_of(&rollouts, &actions, &targets, &valid);
        let seed = [0.0, 0.0];
        view.seed_outcome = &seed;
        let mut w = vec![9.0; 4];
        Direction.weigh(&view, &mut w).unwrap();
        assert_eq!(w, vec![1.0, 0.5, 0.0, 0.5]);
    }

    #[test]
    fn feasible_reads_the_rollouts_flag() {
        let mut rollouts = vec![Rollout::outcome(vec![0.0]); 3];
        rollouts[1].feasible = false;
        let actions = vec![vec![0.0]; 3];
        let valid = [true; 3];
        let mut w = vec![9.0; 3];
        let actions = rows(&actions);
        Feasible
            .weigh(&view_of(&rollouts, &actions, &actions, &valid), &mut w)
            .unwrap();
        assert_eq!(w, vec![1.0, 0.0, 1.0]);
    }
}
