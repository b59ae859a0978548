//! The paper's experiments through the library's own calls, as the CLI and the Python package
//! make them.

use skill_babbling::core::{Frequency, Observers, StopRule};
use skill_babbling::experiments::config::{Config, ExperimentKind};
use skill_babbling::experiments::{Experiment, RunOptions, Skill, run};

/// The planar arm with seed 1 and the paper's settings ends with exactly the final evaluation
/// that the code before the ask/tell core gave (`tests/data/planar_arm_seed1_f06660c.json`).
#[test]
fn planar_arm_seed1_matches_the_reference_run() {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/planar_arm_seed1_f06660c.json"
    ))
    .unwrap();
    let reference: serde_json::Value = serde_json::from_str(&text).unwrap();
    let out = std::env::temp_dir().join(format!("sb-guard-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let config = Config::preset(ExperimentKind::PlanarArm).resolve().unwrap();
    let summary = run(
        config,
        &RunOptions {
            out: out.clone(),
            ..RunOptions::default()
        },
    )
    .unwrap();
    assert_eq!(summary.episodes, 1000);
    assert_eq!(
        summary.prototypes as u64,
        reference["prototypes"].as_u64().unwrap()
    );
    let last = summary.final_evaluation.unwrap();
    assert_eq!(last.episode, 1000);
    for set in &last.sets {
        let r = &reference["sets"][&set.name];
        for (stat, got) in [
            ("mean", set.error.mean),
            ("median", set.error.median),
            ("p25", set.error.p25),
            ("p75", set.error.p75),
            ("max", set.error.max),
        ] {
            let want = r[stat].as_f64().unwrap();
            assert!(
                (got - want).abs() <= 1e-12 * want.abs(),
                "{}.{stat}: {got} against the reference {want}",
                set.name
            );
        }
    }
    let cov = reference["workspace_coverage"].as_f64().unwrap();
    assert!((last.workspace_coverage.unwrap() - cov).abs() <= 1e-12 * cov);

    // The saved skill answers with the model that was learned.
    let skill = Skill::load(&out).unwrap();
    let answer = skill.query(&[0.5, 0.3]).unwrap();
    assert!(answer.inside_workspace && answer.error < 0.05, "{answer:?}");
    let _ = std::fs::remove_dir_all(&out);
}

/// An experiment value gives the same babbler, evaluation and numbers as a run folder.
#[test]
fn experiment_value_babbles_like_a_run() {
    let mut config = Config::preset(ExperimentKind::ArmHeight);
    config.episodes = 5;
    let config = config.resolve().unwrap();
    let exp = Experiment::new(config.clone()).unwrap();
    let mut b = exp.babbler().unwrap();
    let mut eval = exp.evaluator().unwrap();
    let freq = eval.frequency();
    b.run(
        &**exp.plant(),
        &StopRule::after(5),
        &mut Observers::new().with(&mut eval, freq),
    )
    .unwrap();
    let direct = exp.evaluate(&b).unwrap();
    assert_eq!(eval.latest().unwrap(), direct);
    let out = std::env::temp_dir().join(format!("sb-exp-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let summary = run(
        config,
        &RunOptions {
            out: out.clone(),
            ..RunOptions::default()
        },
    )
    .unwrap();
    assert_eq!(summary.final_evaluation.unwrap(), direct);
    let _ = std::fs::remove_dir_all(&out);
    assert!(Frequency::Every(5).is_due(10) && !Frequency::Every(5).is_due(7));
    assert!(Frequency::Always.is_due(3) && !Frequency::Never.is_due(3));
}
