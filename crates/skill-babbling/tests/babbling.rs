//! The babbling loop end to end: determinism, robustness to bad plants, rejected settings and
//! the accuracy of a 10-joint planar-arm run.

use skill_babbling::core::{
    ActionBounds, EpisodeReport, GaussianNoise, Plant, Prototypes, Rollout, SkillBabbler, StopRule,
    WorkspaceModel,
};
use skill_babbling::evaluation::Evaluator;
use skill_babbling::learners::ElmParams;
use skill_babbling::tasks::planar_arm::{PlanarArm, paper_test_sets};

fn arm_babbler(
    dof: usize,
    seed: u64,
    parallel: bool,
) -> SkillBabbler<PlanarArm, skill_babbling::learners::Elm, Prototypes> {
    let arm = PlanarArm::paper(dof).unwrap();
    let y_ini = arm.home_posture();
    SkillBabbler::builder(arm, ElmParams::default(), Prototypes::new(2, 0.1).unwrap())
        .initial_action(y_ini)
        .rollouts(10)
        .sigma_task(0.075)
        .noise(GaussianNoise::isotropic(0.2 * (10.0 / dof as f64).sqrt()).unwrap())
        .parallel(parallel)
        .seed(seed)
        .build()
        .unwrap()
}

/// Everything of a report but its timing.
fn record(r: &EpisodeReport) -> String {
    format!(
        "{} {} {:?} {:?} {:?} {:?} {:?} {:?} {} {} {}",
        r.episode,
        r.seed_index,
        r.seed,
        r.targets,
        r.actions,
        r.rollouts,
        r.weights,
        r.added,
        r.prototypes,
        r.invalid,
        r.learned
    )
}

fn records(threads: usize, parallel: bool, seed: u64) -> Vec<String> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let mut b = arm_babbler(10, seed, parallel);
        (0..40).map(|_| record(&b.step().unwrap())).collect()
    })
}

#[test]
fn same_seed_same_records_on_one_and_two_threads() {
    let one = records(1, true, 5);
    assert_eq!(one, records(2, true, 5), "2 threads differ from 1");
    assert_eq!(
        one,
        records(1, false, 5),
        "sequential rollouts differ from parallel"
    );
    assert_ne!(one, records(1, true, 6), "another seed gives the same run");
}

#[test]
fn ten_joint_arm_reaches_paper_accuracy() {
    let mut b = arm_babbler(10, 1, false);
    let sets = paper_test_sets(b.plant()).unwrap();
    let mut eval = Evaluator::new(sets, 100).unwrap();
    b.run(&StopRule::after(300), &mut [&mut eval]).unwrap();
    let last = eval.latest().unwrap();
    assert_eq!(last.episode, 300);
    let first = &eval.history()[0];
    assert_eq!(first.episode, 0);
    let median5 = last.sets[0].error.median;
    assert!(
        median5 <= 0.025,
        "median error on {} after 300 episodes: {median5} m",
        last.sets[0].name
    );
    assert!(
        first.sets[0].error.median > 4.0 * median5,
        "the untrained model is already good?"
    );
    assert!(
        b.workspace().len() > 30,
        "workspace barely grew: {}",
        b.workspace().len()
    );
}

#[test]
fn evaluation_does_not_change_the_run() {
    let mut plain = arm_babbler(10, 3, false);
    let mut observed = arm_babbler(10, 3, false);
    let mut eval = Evaluator::new(paper_test_sets(observed.plant()).unwrap(), 1).unwrap();
    let stop = StopRule::after(20);
    observed.run(&stop, &mut [&mut eval]).unwrap();
    plain.run(&stop, &mut []).unwrap();
    assert_eq!(eval.history().len(), 21);
    let x = [0.3, 0.4];
    assert_eq!(
        skill_babbling::core::InverseModel::predict(plain.model(), &x),
        skill_babbling::core::InverseModel::predict(observed.model(), &x)
    );
    assert_eq!(plain.state().rng, observed.state().rng);
}

#[test]
fn resumed_run_equals_uninterrupted_run() {
    let mut whole = arm_babbler(10, 9, false);
    let whole: Vec<String> = (0..30).map(|_| record(&whole.step().unwrap())).collect();
    let mut first = arm_babbler(10, 9, false);
    let mut parts: Vec<String> = (0..12).map(|_| record(&first.step().unwrap())).collect();
    let saved = serde_json::to_string(&first.state()).unwrap();
    drop(first);
    let mut second = arm_babbler(10, 9, false);
    second
        .restore(serde_json::from_str(&saved).unwrap())
        .unwrap();
    parts.extend((12..30).map(|_| record(&second.step().unwrap())));
    assert_eq!(whole, parts);
}

#[test]
fn patience_stops_a_converged_run() {
    let mut b = arm_babbler(2, 1, false);
    let reason = b
        .run(
            &StopRule {
                max_episodes: Some(5000),
                patience: Some(30),
            },
            &mut [],
        )
        .unwrap();
    assert_eq!(reason, skill_babbling::core::StopReason::Converged);
    assert_eq!(b.since_growth(), 30);
    assert!(b.episode() < 5000);
}

/// A plant that fails in chosen ways: NaN outcomes for actions with y[0] > 0.3, and optionally
/// outcomes of the wrong length.
struct Flaky {
    bounds: ActionBounds,
    wrong_length: bool,
}

impl Plant for Flaky {
    fn action_dim(&self) -> usize {
        2
    }
    fn outcome_dim(&self) -> usize {
        1
    }
    fn action_bounds(&self) -> Option<&ActionBounds> {
        Some(&self.bounds)
    }
    fn rollout(&self, y: &[f64]) -> Rollout {
        if self.wrong_length && y[0] > 0.1 {
            return Rollout::outcome(vec![0.0, 0.0]);
        }
        let x = if y[0] > 0.3 { f64::NAN } else { y[0] + y[1] };
        Rollout::outcome(vec![x])
    }
}

fn flaky(wrong_length: bool) -> SkillBabbler<Flaky, skill_babbling::learners::Elm, Prototypes> {
    let plant = Flaky {
        bounds: ActionBounds::new(vec![-1.0, -1.0], vec![1.0, 1.0]).unwrap(),
        wrong_length,
    };
    SkillBabbler::builder(
        plant,
        ElmParams::default(),
        Prototypes::new(1, 0.05).unwrap(),
    )
    .initial_action(vec![0.0, 0.0])
    .sigma_task(0.3)
    .noise(GaussianNoise::isotropic(0.3).unwrap())
    .build()
    .unwrap()
}

#[test]
fn non_finite_outcomes_get_weight_zero_and_are_counted() {
    let mut b = flaky(false);
    let mut invalid = 0;
    for _ in 0..50 {
        let r = b.step().unwrap();
        for (i, ro) in r.rollouts.iter().enumerate() {
            if ro.outcome[0].is_nan() {
                assert_eq!(r.weights[i], 0.0);
                assert!(!r.added.contains(&i));
            }
            assert!(r.weights[i].is_finite() && r.weights[i] >= 0.0);
        }
        assert!(
            r.actions.iter().all(|y| y.iter().all(|v| v.abs() <= 1.0)),
            "actions not clipped"
        );
        assert_eq!(r.learned, r.weights.iter().filter(|w| **w > 0.0).count());
        invalid += r.invalid;
    }
    assert!(invalid > 0, "the test never produced a NaN outcome");
    let ws = b.workspace();
    assert!((0..ws.len()).all(|i| ws.prototype(i)[0].is_finite()));
    let g = skill_babbling::core::InverseModel::predict(b.model(), &[0.1]);
    assert!(g.iter().all(|v| v.is_finite()), "model corrupted: {g:?}");
}

#[test]
fn wrong_outcome_length_is_an_error() {
    let mut b = flaky(true);
    let err = (0..50)
        .find_map(|_| b.step().err())
        .expect("no error raised");
    assert!(err.to_string().contains("outcome of length 2"), "{err}");
}

#[test]
fn builder_rejects_bad_settings() {
    let arm = || PlanarArm::paper(3).unwrap();
    let ws = || Prototypes::new(2, 0.1).unwrap();
    let ok = || {
        SkillBabbler::builder(arm(), ElmParams::default(), ws())
            .initial_action(arm().home_posture())
            .sigma_task(0.075)
            .noise(GaussianNoise::isotropic(0.1).unwrap())
    };
    assert!(ok().build().is_ok());
    let msg = |r: skill_babbling::Result<_>| {
        r.err()
            .map(|e: skill_babbling::Error| e.to_string())
            .unwrap_or_default()
    };
    assert!(msg(ok().rollouts(0).build()).contains("rollouts"));
    assert!(msg(ok().sigma_task(0.0).build()).contains("sigma_task"));
    assert!(msg(ok().sigma_task(f64::NAN).build()).contains("sigma_task"));
    assert!(msg(ok().initial_action(vec![0.0; 2]).build()).contains("initial action"));
    assert!(
        msg(ok().initial_action(vec![f64::INFINITY, 0.0, 0.0]).build()).contains("initial action")
    );
    assert!(
        msg(ok()
            .noise(GaussianNoise::diagonal(vec![0.1; 2]).unwrap())
            .build())
        .contains("noise")
    );
    let bad_learner = ElmParams {
        forgetting: 2.0,
        ..ElmParams::default()
    };
    let r = SkillBabbler::builder(arm(), bad_learner, ws())
        .initial_action(arm().home_posture())
        .sigma_task(0.075)
        .noise(GaussianNoise::isotropic(0.1).unwrap())
        .build();
    assert!(msg(r).contains("elm.forgetting"));
    assert!(
        GaussianNoise::isotropic(-0.1)
            .unwrap_err()
            .to_string()
            .contains("sigma_act")
    );
    assert!(
        Prototypes::new(2, -0.1)
            .unwrap_err()
            .to_string()
            .contains("gamma")
    );
    let three_d = SkillBabbler::builder(
        arm(),
        ElmParams::default(),
        Prototypes::new(3, 0.1).unwrap(),
    )
    .initial_action(arm().home_posture())
    .sigma_task(0.075)
    .noise(GaussianNoise::isotropic(0.1).unwrap())
    .build();
    assert!(msg(three_d).contains("workspace"));
}
