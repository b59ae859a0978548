//! Random motor babbling: actions uniform in the action bounds, every valid rollout learned.

use super::{from_demonstration, repeat_row, uniform_weighting};
use crate::core::{BabbleRng, Draft, Explore, Rows, Setup, Strategy};
use crate::error::{Error, Result};
use rand::RngExt;
use serde::{Deserialize, Serialize};

/// Random motor babbling, the oldest baseline of the field (e.g. Demiris and Dearden 2005;
/// the comparison of Rolf, Steil and Gienger 2010, Sect. V): each action is drawn uniformly
/// in the action bounds, without regard to the inverse model, and the learner fits every
/// valid rollout with weight 1. It needs action bounds; its targets are the demonstration's
/// outcome repeated (it has none). It keeps no state.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct MotorBabbling;

impl Strategy for MotorBabbling {
    fn name(&self) -> &str {
        "motor-babbling"
    }

    fn start(&mut self, setup: &Setup<'_>) -> Result<()> {
        if setup.bounds.is_none() {
            return Err(Error::setting(
                "strategy",
                "`motor-babbling`",
                "a strategy that needs no action bounds: this task has none",
            ));
        }
        Ok(())
    }

    fn propose(&mut self, explore: &Explore<'_>, rng: &mut BabbleRng) -> Draft {
        let n = explore.initial_action.len();
        let mut actions = Rows::zeros(explore.rollouts, n);
        let bounds = explore.bounds.expect("checked when the babbler started");
        let (lo, hi) = (bounds.lower(), bounds.upper());
        for i in 0..explore.rollouts {
            for (k, y) in actions.row_mut(i).iter_mut().enumerate() {
                *y = lo[k] + (hi[k] - lo[k]) * rng.random::<f64>();
            }
        }
        from_demonstration(
            explore,
            repeat_row(explore.initial_outcome, explore.rollouts),
            actions,
        )
    }

    uniform_weighting!();
}
