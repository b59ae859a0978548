//! The paper's inverse-model learners (Appendix), and a hybrid of the two (docs/design.md §2).

pub mod elm;
pub mod hybrid;
pub mod llm;

pub use elm::{Elm, ElmParams, InputScaling, RlsRule, RlsUpdate};
pub use hybrid::{Hybrid, HybridLearner, HybridParams, ResidualGate};
pub use llm::{Llm, LlmParams};
pub mod any;

pub use any::{AnyLearner, AnyModel, LearnerKind};

/// What the learners' tests share.
#[cfg(test)]
pub(crate) mod testing {
    use crate::core::{BabblingParams, Check, GaussianNoise, Learner, Prototypes, SkillBabbler};
    use crate::evaluation::metrics::{error_stats, reaching_errors};
    use crate::tasks::planar_arm::{PlanarArm, paper_test_sets};

    /// Skill babbling on the paper's 10-joint arm (R = 10, seed 1) with `learner` for
    /// `episodes` episodes: the median error on the primary test set before and after, and the
    /// babbler.
    pub(crate) fn babble_ten_joints<L: Learner>(
        learner: L,
        episodes: usize,
    ) -> (f64, f64, SkillBabbler<L::Model, Prototypes>) {
        let arm = PlanarArm::paper(10).unwrap();
        let set = paper_test_sets(&arm).unwrap().swap_remove(0);
        let mut b = SkillBabbler::builder(
            BabblingParams::new(10, 0.075).check().unwrap(),
            learner,
            Prototypes::new(2, 0.1).unwrap(),
            GaussianNoise::isotropic(0.2).unwrap(),
        )
        .seed(1)
        .start_on(&arm, arm.home_posture())
        .unwrap();
        let median = |b: &SkillBabbler<L::Model, Prototypes>| {
            error_stats(&reaching_errors(&arm, b.model(), &set.targets))
                .unwrap()
                .median
        };
        let start = median(&b);
        for _ in 0..episodes {
            b.step(&arm).unwrap();
        }
        let end = median(&b);
        (start, end, b)
    }
}
