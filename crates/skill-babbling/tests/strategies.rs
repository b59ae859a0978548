//! Every exploration strategy on the paper's planar arm: it runs, keeps its actions in the
//! bounds, learns, withdraws a proposal exactly and resumes from a checkpoint exactly; bad
//! settings name the setting; the paper's strategy is unchanged by the strategy seam.

mod common;
use common::record;
use skill_babbling::core::{
    BabblerState, BabblingParams, Check, GaussianNoise, Plant, Prototypes, SkillBabbler, Strategy,
    WorkspaceModel,
};
use skill_babbling::learners::{Elm, ElmParams};
use skill_babbling::strategies::{
    AnyStrategy, GoalBabblingParams, RandomGoalsParams, SaggRiac, SaggRiacParams, StrategyKind,
    StrategySettings,
};
use skill_babbling::tasks::planar_arm::{PlanarArm, paper_sigma_act};

type Run<S> = SkillBabbler<Elm, Prototypes, S>;

fn arm(dof: usize) -> PlanarArm {
    PlanarArm::paper(dof).unwrap()
}

fn babbler<S: Strategy>(plant: &PlanarArm, dof: usize, seed: u64, strategy: S) -> Run<S> {
    SkillBabbler::builder(
        BabblingParams::new(10, 0.075),
        ElmParams::default(),
        Prototypes::new(2, 0.1).unwrap(),
        GaussianNoise::isotropic(paper_sigma_act(dof)).unwrap(),
    )
    .seed(seed)
    .strategy(strategy)
    .start_on(plant, plant.home_posture())
    .unwrap()
}

fn strategy(kind: StrategyKind) -> AnyStrategy {
    AnyStrategy::new(kind, &StrategySettings::default()).unwrap()
}

#[test]
fn every_strategy_runs_within_the_bounds_and_learns() {
    let plant = arm(5);
    for kind in StrategyKind::ALL {
        let mut b = babbler(&plant, 5, 2, strategy(kind));
        assert_eq!(b.strategy().kind(), kind);
        let bounds = plant.action_bounds().unwrap().clone();
        let mut learned = 0;
        for _ in 0..60 {
            let r = b.step(&plant).unwrap();
            assert!(r.actions.iter().all(|y| bounds.contains(y)), "{kind}");
            assert!(
                r.weights.iter().all(|w| w.is_finite() && *w >= 0.0),
                "{kind}"
            );
            assert!(r.targets.as_slice().iter().all(|v| v.is_finite()), "{kind}");
            learned += r.learned;
        }
        assert!(learned > 100, "{kind} learned {learned} of 600 rollouts");
        assert!(b.workspace().len() > 3, "{kind}");
        assert_eq!(b.criteria()[0], b.strategy().weighting());
    }
}

#[test]
fn the_paper_strategy_through_any_strategy_is_the_paper_rule() {
    let plant = arm(10);
    let mut paper = babbler(&plant, 10, 4, skill_babbling::core::AroundSeed);
    let mut any = babbler(&plant, 10, 4, strategy(StrategyKind::SkillBabbling));
    for _ in 0..30 {
        assert_eq!(
            record(&paper.step(&plant).unwrap()),
            record(&any.step(&plant).unwrap())
        );
    }
}

#[test]
fn every_strategy_withdraws_and_resumes_exactly() {
    let plant = arm(5);
    for kind in StrategyKind::ALL {
        let mut clean = babbler(&plant, 5, 7, strategy(kind));
        let clean: Vec<String> = (0..40)
            .map(|_| record(&clean.step(&plant).unwrap()))
            .collect();

        let mut b = babbler(&plant, 5, 7, strategy(kind));
        let mut got = Vec::new();
        for i in 0..40 {
            if i % 7 == 3 {
                // Asked, withdrawn, asked again: the same proposal.
                let first = b.ask();
                assert!(b.withdraw());
                assert_eq!(b.ask(), first, "{kind}");
            }
            if i % 11 == 5 {
                // A checkpoint with a pending proposal, through JSON, into a fresh babbler.
                b.ask();
                let json = serde_json::to_string(&b.state()).unwrap();
                let state: BabblerState<_, _, AnyStrategy> = serde_json::from_str(&json).unwrap();
                b = babbler(&plant, 5, 99, strategy(kind));
                b.restore(state).unwrap();
            }
            got.push(record(&b.step(&plant).unwrap()));
        }
        assert_eq!(got, clean, "{kind}");
    }
}

#[test]
fn bad_strategy_settings_name_the_setting() {
    let settings = StrategySettings {
        goal_babbling: GoalBabblingParams {
            home_probability: 1.5,
            ..GoalBabblingParams::default()
        },
        ..StrategySettings::default()
    };
    let e = AnyStrategy::new(StrategyKind::GoalBabbling, &settings)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("goal-babbling.home_probability") && e.contains("1.5"),
        "{e}"
    );

    let settings = StrategySettings {
        random_goal_nn: RandomGoalsParams {
            random_fraction: f64::NAN,
            ..RandomGoalsParams::default()
        },
        ..StrategySettings::default()
    };
    let e = settings.check_ref().unwrap_err().to_string();
    assert!(e.contains("random-goal-nn.random_fraction"), "{e}");

    let e = SaggRiac::new(SaggRiacParams {
        window: 3,
        ..SaggRiacParams::default()
    })
    .unwrap_err()
    .to_string();
    assert!(e.contains("sagg-riac.window") && e.contains('3'), "{e}");

    let e = "goal_babbling"
        .parse::<StrategyKind>()
        .unwrap_err()
        .to_string();
    assert!(e.contains("strategy") && e.contains("goal-babbling"), "{e}");
}

/// A plant without bounds: motor babbling cannot draw actions, SAGG-RIAC has no goal space.
struct Unbounded(PlanarArm);

impl Plant for Unbounded {
    fn action_dim(&self) -> usize {
        self.0.action_dim()
    }
    fn outcome_dim(&self) -> usize {
        2
    }
    fn rollout(&self, q: &[f64]) -> skill_babbling::core::Rollout {
        self.0.rollout(q)
    }
}

#[test]
fn strategies_that_need_bounds_say_so() {
    let plant = Unbounded(arm(3));
    for kind in [StrategyKind::MotorBabbling, StrategyKind::SaggRiac] {
        let e = SkillBabbler::builder(
            BabblingParams::new(10, 0.075),
            ElmParams::default(),
            Prototypes::new(2, 0.1).unwrap(),
            GaussianNoise::isotropic(0.1).unwrap(),
        )
        .strategy(strategy(kind))
        .start_on(&plant, vec![0.1; 3])
        .err()
        .expect("no bounds")
        .to_string();
        assert!(e.contains("strategy") && e.contains(kind.name()), "{e}");
    }
    // Goal babbling draws its goals around what it reached instead.
    let mut b = SkillBabbler::builder(
        BabblingParams::new(10, 0.075),
        ElmParams::default(),
        Prototypes::new(2, 0.1).unwrap(),
        GaussianNoise::isotropic(0.1).unwrap(),
    )
    .strategy(strategy(StrategyKind::GoalBabbling))
    .start_on(&plant, vec![0.1; 3])
    .unwrap();
    for _ in 0..20 {
        b.step(&plant).unwrap();
    }
    assert!(b.workspace().len() > 1);
}

#[test]
fn sagg_riac_splits_its_goal_space_as_it_fills() {
    let plant = arm(3);
    let mut b = babbler(&plant, 3, 1, strategy(StrategyKind::SaggRiac));
    for _ in 0..50 {
        b.step(&plant).unwrap();
    }
    let AnyStrategy::SaggRiac(s) = b.strategy() else {
        panic!("not SAGG-RIAC")
    };
    // 500 goals at most 40 to a region: at least 13 regions, which tile the outcome box.
    let regions: Vec<_> = s.regions().collect();
    assert!(regions.len() >= 13, "{} regions", regions.len());
    let area: f64 = regions
        .iter()
        .map(|(lo, hi)| (hi[0] - lo[0]) * (hi[1] - lo[1]))
        .sum();
    let b = plant.outcome_bounds().unwrap();
    let full = (b.upper()[0] - b.lower()[0]) * (b.upper()[1] - b.lower()[1]);
    assert!((area - full).abs() < 1e-9 * full, "{area} vs {full}");
}

#[test]
fn adaptive_noise_moves_its_factors_and_keeps_them_in_range() {
    let plant = arm(10);
    let mut b = babbler(&plant, 10, 3, strategy(StrategyKind::AdaptiveNoise));
    for _ in 0..200 {
        b.step(&plant).unwrap();
    }
    let AnyStrategy::SkillBabbling(s) = b.strategy() else {
        panic!("not skill babbling")
    };
    let scale = s.noise_scale();
    assert_eq!(scale.len(), 10);
    assert!(scale.iter().all(|s| (0.1..=10.0).contains(s)), "{scale:?}");
    assert!(scale.iter().any(|s| (s - 1.0).abs() > 0.05), "{scale:?}");
}

/// A checkpoint whose strategy state does not fit the task (a corrupted or foreign file) is
/// refused by `restore`, and the babbler is left as it was.
#[test]
fn a_strategy_state_that_does_not_fit_is_refused() {
    let plant = arm(5);
    let cases: [(StrategyKind, &str); 4] = [
        (StrategyKind::GoalBabbling, "offset"),
        (StrategyKind::AdaptiveNoise, "scale"),
        (StrategyKind::RandomGoalNn, "outcomes"),
        (StrategyKind::SaggRiac, "regions"),
    ];
    for (kind, field) in cases {
        let mut b = babbler(&plant, 5, 1, strategy(kind));
        for _ in 0..5 {
            b.step(&plant).unwrap();
        }
        let mut json = serde_json::to_value(b.state()).unwrap();
        let s = &mut json["strategy"];
        // Emptied: the path's offset, the noise factors, the memory's outcomes (its actions
        // stay), the region tree.
        let target = match field {
            "offset" => &mut s["path"]["offset"],
            "outcomes" => &mut s["outcomes"]["data"],
            other => &mut s[other],
        };
        *target = serde_json::json!([]);
        let state: BabblerState<_, _, AnyStrategy> = serde_json::from_value(json).unwrap();
        let before = b.state();
        let e = b.restore(state).unwrap_err().to_string();
        assert!(e.contains(kind.name()), "{kind}: {e}");
        assert_eq!(
            serde_json::to_value(b.state()).unwrap(),
            serde_json::to_value(before).unwrap(),
            "{kind}"
        );
    }
}
