//! Bring your own robot: babble the inverse model of a plant defined right here.
//!
//! The plant is a camera on a pan-tilt-pan head pointing at a wall 1 m away: three joint angles,
//! a 2-D outcome (where the optical axis meets the wall). Joints 1 and 3 both pan, so the inverse
//! problem is redundant; skill babbling settles on one solution, chosen by the demonstration.
//!
//! Run with `cargo run --release --example custom_plant`.

use skill_babbling::core::{
    ActionBounds, BabblingParams, Check, GaussianNoise, InverseModel, Observers, Plant, Prototypes,
    Rollout, SkillBabbler, StopRule, WorkspaceModel,
};
use skill_babbling::learners::ElmParams;

struct PanTiltPan {
    joints: ActionBounds,
}

impl Plant for PanTiltPan {
    fn action_dim(&self) -> usize {
        3
    }
    fn outcome_dim(&self) -> usize {
        2
    }
    fn action_bounds(&self) -> Option<&ActionBounds> {
        Some(&self.joints)
    }
    fn rollout(&self, q: &[f64]) -> Rollout {
        let pan = q[0] + q[2];
        let tilt = q[1];
        // The ray (cos tilt · sin pan, sin tilt, cos tilt · cos pan) meets the wall z = 1.
        Rollout::outcome(vec![pan.tan(), tilt.tan() / pan.cos()])
    }
}

fn main() -> skill_babbling::Result<()> {
    let plant = PanTiltPan {
        joints: ActionBounds::new(vec![-0.5, -0.6, -0.5], vec![0.5, 0.6, 0.5])?,
    };
    let gamma = 0.1;
    let mut babbler = SkillBabbler::builder(
        BabblingParams::new(10, 0.75 * gamma).check()?,
        ElmParams::default().check()?,
        Prototypes::new(2, gamma)?,
        GaussianNoise::isotropic(0.05)?,
    )
    .seed(7)
    // The "demonstration": looking straight ahead.
    .start_on(&plant, vec![0.0, 0.0, 0.0])?;
    let reason = babbler.run(
        &plant,
        &StopRule {
            max_episodes: Some(2000),
            patience: Some(100),
            idle_limit: None,
        },
        &mut Observers::new(),
    )?;
    println!(
        "stopped after {} episodes ({reason:?}), {} prototypes",
        babbler.episode(),
        babbler.workspace().len()
    );

    for target in [[0.0, 0.0], [0.5, 0.2], [-0.8, -0.5], [1.0, 0.6]] {
        let mut q = babbler.model().predict(&target);
        plant.joints.clip(&mut q);
        let x = plant.rollout(&q).outcome;
        let err = ((x[0] - target[0]).powi(2) + (x[1] - target[1]).powi(2)).sqrt();
        println!(
            "target ({:5.2}, {:5.2}) -> joints ({:6.3}, {:6.3}, {:6.3}) -> error {:.4}{}",
            target[0],
            target[1],
            q[0],
            q[1],
            q[2],
            err,
            if babbler.workspace().contains(&target) {
                ""
            } else {
                "  (outside the explored workspace)"
            }
        );
    }
    Ok(())
}
