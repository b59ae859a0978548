//! Random goals with a nearest-neighbour inverse model: the population-based goal exploration
//! of Forestier, Portelas, Mollard and Oudeyer (JMLR 2022), explauto's default pairing.

use super::{GoalSpace, from_demonstration, squared_distance, uniform_weighting};
use crate::core::{BabbleRng, Check, Draft, Explore, Rows, Setup, Strategy, Told};
use crate::error::{Result, check};
use rand::RngExt;
use serde::{Deserialize, Serialize};

/// Settings of [`RandomGoals`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RandomGoalsParams {
    /// Fraction of rollouts that are random motor commands instead (in [0, 1]; 0.1). IMGEP
    /// implementations bootstrap their memory with such commands; here the demonstration
    /// starts it, so a small fraction keeps the memory from collapsing onto one region.
    pub random_fraction: f64,
    /// How far the goal box reaches beyond the outcomes reached so far, as a fraction of
    /// their extent per dimension (≥ 0; 0.2), where the task gives no outcome bounds.
    pub goal_margin: f64,
}

impl Default for RandomGoalsParams {
    fn default() -> Self {
        RandomGoalsParams {
            random_fraction: 0.1,
            goal_margin: 0.2,
        }
    }
}

impl Check for RandomGoalsParams {
    fn check_ref(&self) -> Result<()> {
        check::in_range(
            "random-goal-nn.random_fraction",
            self.random_fraction,
            0.0,
            1.0,
        )?;
        check::in_range("random-goal-nn.goal_margin", self.goal_margin, 0.0, 100.0)?;
        Ok(())
    }
}

/// Random-goal exploration with a nearest-neighbour inverse model (Forestier et al. 2022,
/// Sect. 4, "random goal exploration" with a population-based inverse model): each rollout
/// draws a goal uniformly in the goal space (the task's outcome bounds, or the box of the
/// outcomes reached so far widened by `goal_margin`), finds the reached outcome nearest to
/// it and executes that outcome's action perturbed by the task's exploration noise. Every
/// valid rollout joins the memory and is learned with weight 1 by the run's learner, which
/// is what the evaluation measures (the memory is the strategy's own, the paper's learners
/// are compared on the same footing).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RandomGoals {
    params: RandomGoalsParams,
    /// The reached outcomes, K × M (the demonstration's is not stored: it is searched too).
    outcomes: Rows,
    /// Their actions, K × N.
    actions: Rows,
}

impl RandomGoals {
    /// The strategy with checked settings and an empty memory.
    pub fn new(params: RandomGoalsParams) -> Result<Self> {
        params.check_ref()?;
        Ok(RandomGoals {
            params,
            outcomes: Rows::with_cols(0),
            actions: Rows::with_cols(0),
        })
    }

    /// The settings.
    pub fn params(&self) -> &RandomGoalsParams {
        &self.params
    }

    /// Rollouts remembered (the demonstration not counted).
    pub fn memory(&self) -> usize {
        self.outcomes.rows()
    }

    /// The action of the remembered outcome nearest to `goal` (the demonstration's if none is
    /// nearer).
    fn nearest<'a>(&'a self, explore: &'a Explore<'_>, goal: &[f64]) -> &'a [f64] {
        let mut best = squared_distance(explore.initial_outcome, goal);
        let mut action = explore.initial_action;
        for (x, y) in self.outcomes.iter().zip(self.actions.iter()) {
            let d = squared_distance(x, goal);
            if d < best {
                best = d;
                action = y;
            }
        }
        action
    }
}

impl Default for RandomGoals {
    fn default() -> Self {
        RandomGoals::new(RandomGoalsParams::default()).expect("the defaults are valid")
    }
}

impl Strategy for RandomGoals {
    fn name(&self) -> &str {
        "random-goal-nn"
    }

    fn start(&mut self, setup: &Setup<'_>) -> Result<()> {
        self.params.check_ref()?;
        if self.params.random_fraction > 0.0 && setup.bounds.is_none() {
            return Err(crate::Error::setting(
                "random-goal-nn.random_fraction",
                self.params.random_fraction,
                "0 on a task without action bounds (random commands need them)",
            ));
        }
        Ok(())
    }

    fn propose(&mut self, explore: &Explore<'_>, rng: &mut BabbleRng) -> Draft {
        let (m, n, r) = explore.sizes();
        let space = GoalSpace::of(explore, self.params.goal_margin);
        let mut targets = Rows::zeros(r, m);
        let mut actions = Rows::zeros(r, n);
        for i in 0..r {
            space.sample(targets.row_mut(i), rng);
            let random = rng.random::<f64>() < self.params.random_fraction;
            let y = actions.row_mut(i);
            match explore.bounds.filter(|_| random) {
                Some(b) => {
                    for (k, v) in y.iter_mut().enumerate() {
                        *v = b.lower()[k] + (b.upper()[k] - b.lower()[k]) * rng.random::<f64>();
                    }
                }
                None => {
                    y.copy_from_slice(self.nearest(explore, targets.row(i)));
                    explore.noise.perturb(y, rng);
                }
            }
        }
        from_demonstration(explore, targets, actions)
    }

    uniform_weighting!();

    fn check_state(&self, n: usize, m: usize) -> Result<()> {
        let k = self.outcomes.rows();
        let cols = |c: usize, want: usize| if k == 0 { want } else { c };
        super::state_fits(
            "random-goal-nn",
            &[
                (cols(self.outcomes.cols(), m), m),
                (cols(self.actions.cols(), n), n),
                (self.actions.rows(), k),
            ],
        )
    }

    fn observe(&mut self, told: &Told<'_>) {
        let view = told.view;
        if self.outcomes.cols() == 0 {
            self.outcomes = Rows::with_cols(view.targets.cols());
            self.actions = Rows::with_cols(view.actions.cols());
        }
        for i in (0..view.len()).filter(|&i| told.weights[i] > 0.0) {
            self.outcomes.push(&view.rollouts[i].outcome);
            self.actions.push(view.actions.row(i));
        }
    }
}
