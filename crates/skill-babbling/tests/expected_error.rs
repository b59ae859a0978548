//! The expected error: measured when a run ends, learned from by nothing, saved with the
//! skill, and ranking the test targets as their measured errors do.

use skill_babbling::core::{
    BabblingParams, Check, GaussianNoise, InverseModel, Observers, Prototypes, Rows, SkillBabbler,
    StopRule, WorkspaceModel,
};
use skill_babbling::evaluation::Evaluator;
use skill_babbling::experiments::Skill;
use skill_babbling::learners::{Elm, ElmParams};
use skill_babbling::tasks::planar_arm::{PlanarArm, paper_sigma_act, paper_test_sets};
use std::sync::Arc;

fn arm() -> PlanarArm {
    PlanarArm::paper(10).unwrap()
}

fn babbler(probes: usize) -> SkillBabbler<Elm, Prototypes> {
    let arm = arm();
    SkillBabbler::builder(
        BabblingParams::new(10, 0.075)
            .probes(probes)
            .check()
            .unwrap(),
        ElmParams::default().check().unwrap(),
        Prototypes::new(2, 0.1).unwrap(),
        GaussianNoise::isotropic(paper_sigma_act(10)).unwrap(),
    )
    .seed(4)
    .start_on(&arm, arm.home_posture())
    .unwrap()
}

/// Runs `b` for `episodes` with an evaluator on the paper's test sets; returns it.
fn run(b: &mut SkillBabbler<Elm, Prototypes>, episodes: u64) -> Evaluator {
    let plant = arm();
    let mut eval = Evaluator::new(Arc::new(arm()), paper_test_sets(&plant).unwrap(), 100).unwrap();
    let freq = eval.frequency();
    b.run(
        &plant,
        &StopRule::after(episodes),
        &mut Observers::new().with(&mut eval, freq),
    )
    .unwrap();
    eval
}

#[test]
fn a_run_measures_its_skill_at_the_end_and_learns_nothing_from_it() {
    let mut probed = babbler(3);
    let mut plain = babbler(0);
    let eval = run(&mut probed, 400);
    let plain_eval = run(&mut plain, 400);
    // The same skill, draw for draw.
    for x in [[0.3, 0.4], [-0.2, 0.5], [0.6, 0.1]] {
        assert_eq!(probed.model().predict(&x), plain.model().predict(&x));
    }
    assert_eq!(probed.state().rng, plain.state().rng);
    // Three probes per prototype, at the last episode.
    let map = probed.error_map();
    assert_eq!(map.len(), 3 * probed.workspace().len());
    assert!((0..map.len()).all(|i| map.measurement(i).2 == 400));
    assert!(plain.error_map().is_empty());
    assert_eq!(plain.expected_error(&[0.3, 0.4]), None);
    // The final evaluation says how well the expected error ranks the test targets; the
    // errors are those of the evaluation without probes.
    let last = eval.latest().unwrap();
    let plain_last = plain_eval.latest().unwrap();
    assert_eq!(last.episode, 400);
    for (s, p) in last.sets.iter().zip(&plain_last.sets) {
        assert_eq!(s.error, p.error);
        assert!(p.calibration.is_none());
        let rho = s.calibration.expect("calibrated");
        // Measured 0.75-0.80 on both sets of this arm after 1000 episodes.
        assert!(rho >= 0.5, "{}: Spearman ρ {rho}", s.name);
    }
    // Only the final evaluation has it: the earlier ones came before the measurement.
    let all = eval.history().all();
    assert!(
        all[..all.len() - 1]
            .iter()
            .all(|e| e.sets.iter().all(|s| s.calibration.is_none()))
    );
}

#[test]
fn the_expected_error_is_what_was_measured_nearby_and_grows_outside() {
    let mut b = babbler(3);
    run(&mut b, 200);
    let p0 = b.workspace().prototype(0).to_vec();
    let near = b.expected_error(&p0).unwrap();
    let far = [1.5, 1.5];
    let d = b.workspace().distance(&far);
    let outside = b.expected_error(&far).unwrap();
    assert!(near.is_finite() && near >= 0.0);
    assert!(d > 0.5 && outside >= d - 0.1, "{outside} at distance {d}");
    assert!(outside > near);
}

#[test]
fn calibrating_by_hand_equals_calibrate_and_bad_shapes_change_nothing() {
    let mut b = babbler(2);
    run(&mut b, 100);
    let measured = b.error_map().clone();
    let targets = b.calibration_targets();
    assert_eq!(targets.rows(), 2 * b.workspace().len());
    let actions = b.predict(&targets).unwrap();
    let plant = arm();
    let mut outcomes = Rows::with_cols(2);
    for q in actions.iter() {
        outcomes.push(&skill_babbling::core::Plant::rollout(&plant, q).outcome);
    }
    assert_eq!(
        b.calibrate_with(&targets, &outcomes).unwrap(),
        targets.rows()
    );
    assert_eq!(b.error_map(), &measured);
    let short = Rows::from_rows(2, &[vec![0.1, 0.2]]).unwrap();
    assert!(b.calibrate_with(&targets, &short).is_err());
    assert_eq!(b.error_map(), &measured);
    // A failed execution is left out.
    let mut failed = outcomes.clone();
    failed.row_mut(0)[0] = f64::NAN;
    assert_eq!(
        b.calibrate_with(&targets, &failed).unwrap(),
        targets.rows() - 1
    );
}

#[test]
fn the_state_and_the_skill_file_keep_the_measurements() {
    let mut b = babbler(3);
    run(&mut b, 100);
    let saved = serde_json::to_string(&b.state()).unwrap();
    let mut again = babbler(3);
    again
        .restore(serde_json::from_str(&saved).unwrap())
        .unwrap();
    assert_eq!(again.error_map(), b.error_map());

    let dir = std::env::temp_dir().join(format!("sb-expected-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("skill.json");
    Skill::of_babbler(&b, None).save(&path).unwrap();
    let skill = Skill::load(&path).unwrap();
    let targets = Rows::from_rows(2, &[vec![0.3, 0.4], vec![1.5, 1.5]]).unwrap();
    let expected = skill.expected_error(&targets).unwrap();
    assert_eq!(expected[0], b.expected_error(&[0.3, 0.4]).unwrap());
    assert_eq!(expected[1], b.expected_error(&[1.5, 1.5]).unwrap());
    assert_eq!(
        skill.query(&[0.3, 0.4]).unwrap().expected_error,
        Some(expected[0])
    );

    // A skill measured by nothing says so.
    let mut plain = babbler(0);
    run(&mut plain, 20);
    Skill::of_babbler(&plain, None).save(&path).unwrap();
    let skill = Skill::load(&path).unwrap();
    let e = skill.expected_error(&targets).unwrap_err().to_string();
    assert!(e.contains("without probes"), "{e}");
    assert_eq!(skill.query(&[0.3, 0.4]).unwrap().expected_error, None);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn too_many_probes_is_refused_by_name() {
    let arm = arm();
    let e = SkillBabbler::builder(
        BabblingParams::new(10, 0.075).probes(101),
        ElmParams::default().check().unwrap(),
        Prototypes::new(2, 0.1).unwrap(),
        GaussianNoise::isotropic(0.1).unwrap(),
    )
    .start_on(&arm, arm.home_posture())
    .err()
    .expect("refused")
    .to_string();
    assert!(
        e.contains("probes") && e.contains("101") && e.contains("[0, 100]"),
        "{e}"
    );
}
