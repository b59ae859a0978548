//! The babbling loop end to end: determinism, robustness to bad plants, rejected settings and
//! the accuracy of a 10-joint planar-arm run.

mod common;
use common::record;
use skill_babbling::core::{
    ActionBounds, BabblingParams, Check, Frequency, GaussianNoise, Observers, Plant, Prototypes,
    Rollout, SkillBabbler, StopRule, WorkspaceModel,
};
use skill_babbling::evaluation::Evaluator;
use skill_babbling::learners::{AnyLearner, Elm, ElmParams, HybridParams, LearnerKind, LlmParams};
use skill_babbling::tasks::planar_arm::{PlanarArm, paper_sigma_act, paper_test_sets};
use std::sync::Arc;

type ArmBabbler = SkillBabbler<Elm, Prototypes>;

fn arm(dof: usize) -> PlanarArm {
    PlanarArm::paper(dof).unwrap()
}

fn arm_babbler(dof: usize, seed: u64, parallel: bool) -> ArmBabbler {
    babbler_with(dof, seed, parallel, ElmParams::default().check().unwrap())
}

/// The babbler of the paper's `dof`-joint arm with any of the library's learners.
fn any_babbler(
    dof: usize,
    seed: u64,
    parallel: bool,
    kind: LearnerKind,
) -> SkillBabbler<skill_babbling::learners::AnyModel, Prototypes> {
    let learner = AnyLearner::new(
        kind,
        &ElmParams::default(),
        &LlmParams::default(),
        &HybridParams::default(),
    )
    .unwrap();
    babbler_with(dof, seed, parallel, learner)
}

fn babbler_with<L: skill_babbling::core::Learner>(
    dof: usize,
    seed: u64,
    parallel: bool,
    learner: L,
) -> SkillBabbler<L::Model, Prototypes> {
    let arm = arm(dof);
    SkillBabbler::builder(
        BabblingParams::new(10, 0.075)
            .parallel(parallel)
            .check()
            .unwrap(),
        learner,
        Prototypes::new(2, 0.1).unwrap(),
        GaussianNoise::isotropic(paper_sigma_act(dof)).unwrap(),
    )
    .seed(seed)
    .start_on(&arm, arm.home_posture())
    .unwrap()
}

fn records(threads: usize, parallel: bool, seed: u64, kind: LearnerKind) -> Vec<String> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let mut b = any_babbler(10, seed, parallel, kind);
        let plant = arm(10);
        (0..40).map(|_| record(&b.step(&plant).unwrap())).collect()
    })
}

#[test]
fn same_seed_same_records_on_one_and_two_threads() {
    for kind in LearnerKind::ALL {
        let one = records(1, true, 5, kind);
        assert_eq!(
            one,
            records(2, true, 5, kind),
            "{kind}: 2 threads differ from 1"
        );
        assert_eq!(
            one,
            records(1, false, 5, kind),
            "{kind}: sequential rollouts differ from parallel"
        );
        assert_ne!(
            one,
            records(1, true, 6, kind),
            "{kind}: another seed gives the same run"
        );
    }
}

#[test]
fn ten_joint_arm_reaches_paper_accuracy() {
    let mut b = arm_babbler(10, 1, false);
    let plant = arm(10);
    let sets = paper_test_sets(&plant).unwrap();
    let mut eval = Evaluator::new(Arc::new(arm(10)), sets, 100).unwrap();
    let freq = eval.frequency();
    b.run(
        &plant,
        &StopRule::after(300),
        &mut Observers::new().with(&mut eval, freq),
    )
    .unwrap();
    let last = eval.latest().unwrap();
    assert_eq!(last.episode, 300);
    let first = &eval.history().all()[0];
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
    let plant = arm(10);
    let mut eval = Evaluator::new(Arc::new(arm(10)), paper_test_sets(&plant).unwrap(), 1).unwrap();
    let stop = StopRule::after(20);
    observed
        .run(
            &plant,
            &stop,
            &mut Observers::new().with(&mut eval, Frequency::Always),
        )
        .unwrap();
    plain.run(&plant, &stop, &mut Observers::new()).unwrap();
    assert_eq!(eval.history().len(), 21);
    let x = [0.3, 0.4];
    assert_eq!(
        skill_babbling::core::InverseModel::predict(plain.model(), &x),
        skill_babbling::core::InverseModel::predict(observed.model(), &x)
    );
    assert_eq!(plain.state().rng, observed.state().rng);
}

/// For every learner: a babbler restored from a saved state goes on exactly as one never
/// stopped.
#[test]
fn resumed_run_equals_uninterrupted_run() {
    let plant = arm(10);
    for kind in LearnerKind::ALL {
        let mut whole = any_babbler(10, 9, false, kind);
        let whole: Vec<String> = (0..30)
            .map(|_| record(&whole.step(&plant).unwrap()))
            .collect();
        let mut first = any_babbler(10, 9, false, kind);
        let mut parts: Vec<String> = (0..12)
            .map(|_| record(&first.step(&plant).unwrap()))
            .collect();
        let saved = serde_json::to_string(&first.state()).unwrap();
        drop(first);
        let mut second = any_babbler(10, 9, false, kind);
        second
            .restore(serde_json::from_str(&saved).unwrap())
            .unwrap();
        parts.extend((12..30).map(|_| record(&second.step(&plant).unwrap())));
        assert_eq!(whole, parts, "{kind}");
    }
}

#[test]
fn patience_stops_a_converged_run() {
    let mut b = arm_babbler(2, 1, false);
    let reason = b
        .run(
            &arm(2),
            &StopRule {
                max_episodes: Some(5000),
                patience: Some(30),
                idle_limit: None,
            },
            &mut Observers::new(),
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

fn flaky(wrong_length: bool) -> (Flaky, ArmBabbler) {
    let plant = Flaky {
        bounds: ActionBounds::new(vec![-1.0, -1.0], vec![1.0, 1.0]).unwrap(),
        wrong_length,
    };
    let b = SkillBabbler::builder(
        BabblingParams::new(10, 0.3).check().unwrap(),
        ElmParams::default().check().unwrap(),
        Prototypes::new(1, 0.05).unwrap(),
        GaussianNoise::isotropic(0.3).unwrap(),
    )
    .start_on(&plant, vec![0.0, 0.0])
    .unwrap();
    (plant, b)
}

#[test]
fn non_finite_outcomes_get_weight_zero_and_are_counted() {
    let (plant, mut b) = flaky(false);
    let mut invalid = 0;
    for _ in 0..50 {
        let r = b.step(&plant).unwrap();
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
    let (plant, mut b) = flaky(true);
    let err = (0..50)
        .find_map(|_| b.step(&plant).err())
        .expect("no error raised");
    assert!(err.to_string().contains("outcome of length 2"), "{err}");
}

#[test]
fn builder_rejects_bad_settings() {
    let ws = || Prototypes::new(2, 0.1).unwrap();
    let params = || BabblingParams::new(10, 0.075).check().unwrap();
    let elm = || ElmParams::default().check().unwrap();
    let noise = || GaussianNoise::isotropic(0.1).unwrap();
    let ok = || SkillBabbler::builder(params(), elm(), ws(), noise());
    assert!(ok().start_on(&arm(3), arm(3).home_posture()).is_ok());
    fn msg<T>(r: skill_babbling::Result<T>) -> String {
        r.err().map(|e| e.to_string()).unwrap_or_default()
    }
    assert!(msg(BabblingParams::new(0, 0.075).check()).contains("rollouts"));
    assert!(msg(BabblingParams::new(usize::MAX, 0.075).check()).contains("rollouts"));
    assert!(msg(BabblingParams::new(10, 0.0).check()).contains("sigma_task"));
    assert!(msg(BabblingParams::new(10, f64::NAN).check()).contains("sigma_task"));
    assert!(msg(ok().start_on(&arm(3), vec![0.0; 2])).contains("initial action"));
    assert!(msg(ok().start_on(&arm(3), vec![f64::INFINITY, 0.0, 0.0])).contains("initial action"));
    let diag = GaussianNoise::diagonal(vec![0.1; 2]).unwrap();
    assert!(
        msg(SkillBabbler::builder(params(), elm(), ws(), diag)
            .start_on(&arm(3), arm(3).home_posture()))
        .contains("noise")
    );
    let bad_learner = ElmParams {
        forgetting: 2.0,
        ..ElmParams::default()
    };
    assert!(msg(bad_learner.check()).contains("elm.forgetting"));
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
    let three_d = SkillBabbler::builder(params(), elm(), Prototypes::new(3, 0.1).unwrap(), noise())
        .start_on(&arm(3), arm(3).home_posture());
    assert!(msg(three_d).contains("workspace"));
}

/// The planar arm driven by hand, ask → the arm's rollouts → tell, learns exactly what `run`
/// learns.
#[test]
fn ask_tell_by_hand_equals_run() {
    let plant = arm(10);
    let mut by_run = arm_babbler(10, 4, false);
    by_run
        .run(&plant, &StopRule::after(60), &mut Observers::new())
        .unwrap();
    let mut by_hand = arm_babbler(10, 4, false);
    for _ in 0..60 {
        let p = by_hand.ask();
        assert_eq!((p.targets.rows(), p.targets.cols()), (10, 2));
        assert_eq!((p.actions.rows(), p.actions.cols()), (10, 10));
        let rollouts: Vec<Rollout> = p.actions.iter().map(|y| plant.rollout(y)).collect();
        by_hand.tell(rollouts).unwrap();
    }
    assert_eq!(by_hand.episode(), 60);
    assert_eq!(by_hand.state().rng, by_run.state().rng);
    assert_eq!(
        serde_json::to_string(by_hand.model()).unwrap(),
        serde_json::to_string(by_run.model()).unwrap()
    );
    assert_eq!(by_hand.workspace(), by_run.workspace());
}

/// `tell` with the wrong number or shape of outcomes is an error that changes nothing: the
/// episode can still be told correctly afterwards and gives the same run.
#[test]
fn tell_with_a_wrong_shape_fails_and_changes_nothing() {
    let plant = arm(10);
    let mut reference = arm_babbler(10, 2, false);
    let expected = record(&reference.step(&plant).unwrap());
    let mut b = arm_babbler(10, 2, false);
    assert!(b.tell(vec![]).is_err(), "tell without ask");
    let p = b.ask();
    let good: Vec<Rollout> = p.actions.iter().map(|y| plant.rollout(y)).collect();
    let before = serde_json::to_string(&b.state()).unwrap();
    let short = good[..9].to_vec();
    assert!(
        b.tell(short)
            .unwrap_err()
            .to_string()
            .contains("rollouts told")
    );
    let mut wide = good.clone();
    wide[3].outcome.push(0.0);
    assert!(b.tell(wide).unwrap_err().to_string().contains("rollout 3"));
    let outcomes = skill_babbling::core::Rows::zeros(10, 3);
    assert!(b.tell_outcomes(&outcomes, None).is_err());
    let flat = skill_babbling::core::Rows::zeros(10, 2);
    assert!(b.tell_outcomes(&flat, Some(&[true; 4])).is_err());
    assert_eq!(serde_json::to_string(&b.state()).unwrap(), before);
    assert_eq!(b.ask(), p, "asking again returns the pending proposal");
    let mut report = b.tell(good).unwrap();
    report.plant_elapsed = None;
    assert_eq!(record(&report), expected);
}

/// A checkpoint taken between `ask` and `tell` resumes to the same run.
#[test]
fn checkpoint_between_ask_and_tell_resumes_exactly() {
    let plant = arm(10);
    let mut whole = arm_babbler(10, 8, false);
    let whole: Vec<String> = (0..20)
        .map(|_| record(&whole.step(&plant).unwrap()))
        .collect();
    let mut first = arm_babbler(10, 8, false);
    let mut parts: Vec<String> = (0..7)
        .map(|_| record(&first.step(&plant).unwrap()))
        .collect();
    let asked = first.ask();
    let saved = serde_json::to_string(&first.state()).unwrap();
    drop(first);
    let mut second = arm_babbler(10, 8, false);
    second
        .restore(serde_json::from_str(&saved).unwrap())
        .unwrap();
    assert_eq!(second.pending(), Some(&asked));
    parts.extend((7..20).map(|_| record(&second.step(&plant).unwrap())));
    assert_eq!(whole, parts);
}

/// The types a binding shares across threads.
#[test]
fn binding_types_are_send_and_sync() {
    fn send_sync<T: Send + Sync>() {}
    send_sync::<skill_babbling::Babbler>();
    send_sync::<skill_babbling::learners::AnyModel>();
    #[cfg(feature = "experiments")]
    send_sync::<skill_babbling::experiments::Experiment>();
    #[cfg(feature = "experiments")]
    send_sync::<skill_babbling::experiments::Skill>();
    send_sync::<skill_babbling::core::Proposal>();
    send_sync::<skill_babbling::evaluation::Evaluator>();
    send_sync::<Arc<dyn Plant>>();
}

/// A criterion that fails on its n-th call, as a criterion written in Python may raise.
struct FailsOnce(std::sync::atomic::AtomicUsize);

impl skill_babbling::core::Criterion for FailsOnce {
    fn name(&self) -> &str {
        "fails-once"
    }
    fn weigh(
        &self,
        _episode: &skill_babbling::core::EpisodeView<'_>,
        weights: &mut [f64],
    ) -> skill_babbling::Result<()> {
        if self.0.fetch_add(1, std::sync::atomic::Ordering::Relaxed) == 5 {
            return Err(skill_babbling::Error::Config("the criterion raised".into()));
        }
        weights.fill(1.0);
        Ok(())
    }
}

/// A failed `tell` (here: a criterion's error) leaves the proposal pending, and `cancel`
/// returns the babbler to where it was before `ask`: the run then equals one without the
/// failure.
#[test]
fn a_failed_episode_can_be_withdrawn_exactly() {
    let plant = arm(10);
    let build = || {
        SkillBabbler::builder(
            BabblingParams::new(10, 0.075).check().unwrap(),
            ElmParams::default().check().unwrap(),
            Prototypes::new(2, 0.1).unwrap(),
            GaussianNoise::isotropic(0.2).unwrap(),
        )
        .criterion(FailsOnce(1000.into()))
        .seed(3)
        .start_on(&plant, plant.home_posture())
        .unwrap()
    };
    let mut clean = build();
    let clean: Vec<String> = (0..12)
        .map(|_| record(&clean.step(&plant).unwrap()))
        .collect();
    let mut b = SkillBabbler::builder(
        BabblingParams::new(10, 0.075).check().unwrap(),
        ElmParams::default().check().unwrap(),
        Prototypes::new(2, 0.1).unwrap(),
        GaussianNoise::isotropic(0.2).unwrap(),
    )
    .criterion(FailsOnce(0.into()))
    .seed(3)
    .start_on(&plant, plant.home_posture())
    .unwrap();
    let mut got = Vec::new();
    while got.len() < 12 {
        match b.step(&plant) {
            Ok(r) => got.push(record(&r)),
            Err(e) => {
                assert!(e.to_string().contains("the criterion raised"), "{e}");
                assert!(b.pending().is_some(), "the proposal stays pending");
                assert!(b.withdraw());
                assert!(!b.withdraw(), "nothing left to withdraw");
            }
        }
    }
    assert_eq!(got, clean);
}

/// A model whose numbers break on its third update, as an RLS with settings at the edge of
/// their range does.
#[derive(Clone)]
struct Breaks {
    updates: usize,
    value: f64,
}

impl skill_babbling::core::InverseModel for Breaks {
    fn input_dim(&self) -> usize {
        2
    }
    fn output_dim(&self) -> usize {
        3
    }
    fn predict_into(&self, _x: &[f64], y: &mut [f64]) {
        y.fill(self.value);
    }
    fn learn(&mut self, _samples: &skill_babbling::core::Samples) {
        self.updates += 1;
        if self.updates == 3 {
            self.value = f64::NAN;
        }
    }
    fn is_finite(&self) -> bool {
        self.value.is_finite()
    }
}

struct BreaksLearner;

impl skill_babbling::core::Learner for BreaksLearner {
    type Model = Breaks;
    fn init(
        &self,
        _demo: &skill_babbling::core::Demonstration,
        _rng: &mut skill_babbling::core::BabbleRng,
    ) -> skill_babbling::Result<Breaks> {
        Ok(Breaks {
            updates: 0,
            value: 0.1,
        })
    }
}

/// A model that turns non-finite in an update stops the run with an error naming the episode,
/// instead of babbling on with NaN.
#[test]
fn a_diverged_model_stops_the_run() {
    let plant = arm(3);
    let mut b = SkillBabbler::builder(
        BabblingParams::new(10, 0.075).check().unwrap(),
        BreaksLearner,
        Prototypes::new(2, 0.1).unwrap(),
        GaussianNoise::isotropic(0.2).unwrap(),
    )
    .start_on(&plant, plant.home_posture())
    .unwrap();
    let err = b
        .run(&plant, &StopRule::after(50), &mut Observers::new())
        .unwrap_err();
    assert!(
        matches!(err, skill_babbling::Error::Diverged { .. }),
        "{err}"
    );
    assert!(err.to_string().contains("diverged in episode"), "{err}");
    assert!(b.episode() < 50);
}

/// A plant whose every execution fails, or whose outcomes leave its declared box.
struct Broken {
    outcome: f64,
    bounds: ActionBounds,
}

impl Plant for Broken {
    fn action_dim(&self) -> usize {
        2
    }
    fn outcome_dim(&self) -> usize {
        1
    }
    fn outcome_bounds(&self) -> Option<&ActionBounds> {
        Some(&self.bounds)
    }
    fn rollout(&self, y: &[f64]) -> Rollout {
        // The demonstration (all zeros) works; everything else fails.
        Rollout::outcome(vec![if y.iter().all(|v| *v == 0.0) {
            0.0
        } else {
            self.outcome
        }])
    }
}

/// Outcomes outside the plant's outcome bounds are counted invalid like NaN, and a run that
/// learns nothing for `idle_limit` episodes stops with an error instead of babbling on.
#[test]
fn failing_plants_are_counted_and_stop_the_run() {
    for outcome in [f64::NAN, 1e300, 1e6] {
        let plant = Broken {
            outcome,
            bounds: ActionBounds::new(vec![-10.0], vec![10.0]).unwrap(),
        };
        let mut b = SkillBabbler::builder(
            BabblingParams::new(10, 0.1).check().unwrap(),
            ElmParams::default().check().unwrap(),
            Prototypes::new(1, 0.05).unwrap(),
            GaussianNoise::isotropic(0.3).unwrap(),
        )
        .start_on(&plant, vec![0.0, 0.0])
        .unwrap();
        let r = b.step(&plant).unwrap();
        assert_eq!(
            (r.invalid, r.learned, r.added.len()),
            (10, 0, 0),
            "{outcome}"
        );
        let stop = StopRule {
            idle_limit: Some(25),
            ..StopRule::after(1000)
        };
        let err = b.run(&plant, &stop, &mut Observers::new()).unwrap_err();
        assert!(
            matches!(err, skill_babbling::Error::NothingLearned { episodes: 25 }),
            "{err}"
        );
        assert_eq!(b.episode(), 25);
        assert_eq!(
            b.workspace().len(),
            1,
            "a failed outcome became a prototype"
        );
    }
}
