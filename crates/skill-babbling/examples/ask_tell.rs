//! Drive the babbler from outside: a robot (here a simulated 3-joint arm) that owns its control
//! loop asks for an episode's actions, executes them itself and tells the babbler what they
//! produced. The learned skill is saved in the library's skill format, which
//! `skill-babbling query FILE --target X,Y` and Python's `sb.load` read.
//!
//! Run with `cargo run --release --example ask_tell [SKILL_FILE]`.

use skill_babbling::core::{
    ActionBounds, BabblingParams, Demonstration, GaussianNoise, Prototypes, Rows, SkillBabbler,
    WorkspaceModel,
};
use skill_babbling::experiments::Skill;
use skill_babbling::learners::ElmParams;

/// The "robot": a planar arm of three 0.3 m links; its hand's position in metres.
fn execute(q: &[f64]) -> Vec<f64> {
    let (mut x, mut y, mut phi) = (0.0, 0.0, 0.0);
    for a in q {
        phi += a;
        x += 0.3 * phi.cos();
        y += 0.3 * phi.sin();
    }
    vec![x, y]
}

fn main() -> skill_babbling::Result<()> {
    let demo = vec![0.3, 0.6, 0.6];
    let gamma = 0.05;
    let mut babbler = SkillBabbler::builder(
        // Unchecked settings: checked once, when the babbler starts.
        BabblingParams::new(10, 0.75 * gamma),
        ElmParams::default(),
        Prototypes::new(2, gamma)?,
        GaussianNoise::isotropic(0.1)?,
    )
    .bounds(ActionBounds::new(vec![-1.5; 3], vec![1.5; 3])?)
    .seed(11)
    .start(Demonstration::new(demo.clone(), execute(&demo)))?;

    for _ in 0..1500 {
        let proposal = babbler.ask(); // proposal.actions: R × N, already clipped
        let mut outcomes = Rows::with_cols(2);
        for q in proposal.actions.iter() {
            outcomes.push(&execute(q)); // the robot moves
        }
        babbler.tell_outcomes(&outcomes, None)?;
    }
    println!(
        "{} episodes, {} prototypes",
        babbler.episode(),
        babbler.workspace().len()
    );

    let path = std::env::args_os()
        .nth(1)
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|| std::env::temp_dir().join("ask-tell-skill.json"));
    Skill::of_babbler(&babbler, None).save(&path)?;
    let skill = Skill::load(&path)?;
    for target in [[0.5, 0.5], [0.2, 0.6], [0.7, 0.1]] {
        let answer = skill.query(&target)?;
        let reached = execute(&answer.action);
        let error = ((reached[0] - target[0]).powi(2) + (reached[1] - target[1]).powi(2)).sqrt();
        println!(
            "target {target:?} -> joints {:.3?} -> error {:.2} cm{}",
            answer.action,
            100.0 * error,
            if answer.inside_workspace {
                ""
            } else {
                " (outside the explored workspace)"
            }
        );
    }
    println!(
        "saved {}; try: skill-babbling query {} --target 0.5,0.5",
        path.display(),
        path.display()
    );
    Ok(())
}
