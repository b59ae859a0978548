//! Where the time of the bin-picking experiment (Sect. 5.3) goes: one whole trial of 5000
//! episodes (R = 10, evaluation on the 64 targets every 100 episodes), and the parts of an
//! episode one by one: the 130-step DMP rollout of the 77-parameter action, the forward
//! kinematics and the collision checks of its postures, the plant's rollout (all three, with
//! early exit at the first collision), the ELM's learning and prediction (H = 250, 3 inputs,
//! 77 outputs), one episode of the babbler and one evaluation. Everything runs on one thread
//! (parallel rollouts off). Run with `cargo bench --bench bin_picking`.
//!
//! The actions are the demonstration's `y_ini` plus the paper's exploration noise, drawn with a
//! fixed seed, so that the collision checks take realistic paths; `plant_rollout_babbled` times
//! the rollout on actions recorded from a real trial instead.

mod common;

use std::sync::OnceLock;

use rand::{RngExt, SeedableRng};
use skill_babbling::core::{
    BabbleRng, BabblingParams, Check, ExplorationNoise, Feasible, GaussianNoise, Learner,
    Observers, Plant, Prototypes, Samples, SkillBabbler, SoftmaxNorm, StopRule,
};
use skill_babbling::dmp::DmpParams;
use skill_babbling::evaluation::{Evaluator, RolloutMetric};
use skill_babbling::learners::{Elm, ElmParams};
use skill_babbling::tasks::bin_picking::BinPicking;
use skill_babbling::tasks::bin_picking::kuka::{DOF, FRAME_COUNT};

fn main() {
    divan::main();
}

/// Noisy actions the part benches cycle through.
const ACTIONS: usize = 64;
/// Episodes run before the `episode` and `evaluation` benches.
const WARM_UP: usize = 300;

/// The task and the data every part bench shares, built once.
struct Fixture {
    task: BinPicking,
    /// `y_ini` plus the paper's noise, clipped to the action bounds.
    actions: Vec<Vec<f64>>,
    /// The joint trajectory (`steps × DOF`, row-major) of each action.
    motions: Vec<Vec<f64>>,
    /// The frames of every posture of each motion.
    frames: Vec<Vec<[[f64; 3]; FRAME_COUNT]>>,
    /// The outcome (tool point of the goal posture) of each action.
    outcomes: Vec<Vec<f64>>,
}

fn fixture() -> &'static Fixture {
    static FIXTURE: OnceLock<Fixture> = OnceLock::new();
    FIXTURE.get_or_init(|| {
        let task = BinPicking::paper(&DmpParams::default()).unwrap();
        let noise = GaussianNoise::diagonal(task.paper_noise()).unwrap();
        let bounds = task.action_bounds().unwrap();
        let mut rng = BabbleRng::seed_from_u64(7);
        let actions: Vec<Vec<f64>> = (0..ACTIONS)
            .map(|_| {
                let mut y = task.initial_action();
                noise.perturb(&mut y, &mut rng);
                bounds.clip(&mut y);
                y
            })
            .collect();
        let motions: Vec<Vec<f64>> = actions
            .iter()
            .map(|y| task.motion(y).unwrap().concat())
            .collect();
        let frames = motions
            .iter()
            .map(|m| {
                m.chunks_exact(DOF)
                    .map(|q| task.robot().frames(q).unwrap())
                    .collect()
            })
            .collect();
        let outcomes = actions.iter().map(|y| task.rollout(y).outcome).collect();
        Fixture {
            task,
            actions,
            motions,
            frames,
            outcomes,
        }
    })
}

/// The paper's babbler: R = 10, σ_tsk = 0.015, γ = 0.02, the region,
/// path-length and feasibility criteria, the paper's noise, parallel rollouts off.
fn babbler(task: &BinPicking, seed: u64) -> SkillBabbler<Elm, Prototypes> {
    let elm = ElmParams {
        input_scaling: Some(skill_babbling::learners::InputScaling::of_box(
            &task.target_box(),
        )),
        ..ElmParams::default()
    };
    SkillBabbler::builder(
        BabblingParams::new(10, 0.015).check().unwrap(),
        elm.check().unwrap(),
        Prototypes::new(3, 0.02).unwrap(),
        GaussianNoise::diagonal(task.paper_noise()).unwrap(),
    )
    .criterion(task.region_criterion())
    .criterion(task.path_length_criterion(1.0, SoftmaxNorm::Max).unwrap())
    .criterion(Feasible)
    .seed(seed)
    .start_on(task, task.initial_action())
    .unwrap()
}

/// The evaluator of the trial: the 64 test targets every 100 episodes, collision-free share.
fn evaluator(task: &BinPicking) -> Evaluator {
    Evaluator::new(
        std::sync::Arc::new(task.clone()),
        vec![task.test_set()],
        100,
    )
    .unwrap()
    .with_rollout_metric(RolloutMetric::collision_free())
}

/// A babbler after [`WARM_UP`] episodes, the workspace and the learner in a typical state.
fn warm_babbler(task: &BinPicking) -> SkillBabbler<Elm, Prototypes> {
    let mut b = babbler(task, 1);
    for _ in 0..WARM_UP {
        b.step(task).unwrap();
    }
    b
}

/// One trial: 5000 episodes, seed 1, with the 51 evaluations (episode 0,
/// 100, …, 5000). Building the babbler and the evaluator is not timed.
#[divan::bench(sample_count = 3, sample_size = 1)]
fn trial_5000(bencher: divan::Bencher) {
    let task = &fixture().task;
    let stop = StopRule::after(5000);
    bencher
        .with_inputs(|| (babbler(task, 1), evaluator(task)))
        .bench_local_values(|(mut b, mut ev)| {
            let freq = ev.frequency();
            b.run(task, &stop, &mut Observers::new().with(&mut ev, freq))
                .unwrap();
            (b, ev)
        });
}

/// One 130-step DMP rollout of a 77-parameter action (with goal), no checks.
#[divan::bench(sample_count = 200, sample_size = 50)]
fn dmp_rollout(bencher: divan::Bencher) {
    let f = fixture();
    let mut out = vec![0.0; f.task.steps() * DOF];
    let mut i = 0;
    bencher.bench_local(|| {
        let y = &f.actions[i % ACTIONS];
        i += 1;
        f.task
            .dmp()
            .rollout_with(divan::black_box(y), true, f.task.steps(), &mut out)
            .unwrap();
        divan::black_box(&out);
    });
}

/// Forward kinematics `robot.frames(q)` of all 130 postures of one rollout (the checked entry
/// point; the plant uses the unchecked one after its joint-range check).
#[divan::bench(sample_count = 200, sample_size = 50)]
fn kinematics(bencher: divan::Bencher) {
    let f = fixture();
    let robot = f.task.robot();
    let mut i = 0;
    bencher.bench_local(|| {
        let m = &f.motions[i % ACTIONS];
        i += 1;
        for q in divan::black_box(m).chunks_exact(DOF) {
            divan::black_box(robot.frames(q).unwrap());
        }
    });
}

/// `cell.collides(&frames)` for all 130 postures of one rollout (frames precomputed, no early
/// exit between postures).
#[divan::bench(sample_count = 200, sample_size = 50)]
fn collisions(bencher: divan::Bencher) {
    let f = fixture();
    let cell = f.task.cell();
    let mut i = 0;
    bencher.bench_local(|| {
        let frames = &f.frames[i % ACTIONS];
        i += 1;
        divan::black_box(frames)
            .iter()
            .filter(|fr| cell.collides(fr))
            .count()
    });
}

/// The plant's rollout `task.rollout(&y)`: DMP rollout, then kinematics, joint ranges and
/// collisions of the goal and of each step until the first violation.
#[divan::bench(sample_count = 200, sample_size = 50)]
fn plant_rollout(bencher: divan::Bencher) {
    let f = fixture();
    let mut i = 0;
    bencher.bench_local(|| {
        let y = &f.actions[i % ACTIONS];
        i += 1;
        f.task.rollout(divan::black_box(y))
    });
}

/// The actions the babbler executed (model prediction plus noise, clipped) in every 50th
/// episode of a 5000-episode trial (seed 1): 1000 actions of the real run.
fn babbled_actions() -> &'static [Vec<f64>] {
    static ACTIONS: OnceLock<Vec<Vec<f64>>> = OnceLock::new();
    ACTIONS.get_or_init(|| {
        let mut b = babbler(&fixture().task, 1);
        let mut actions = Vec::new();
        for e in 1..=5000 {
            let report = b.step(&fixture().task).unwrap();
            if e % 50 == 0 {
                actions.extend(report.actions.to_vecs());
            }
        }
        actions
    })
}

/// `task.rollout(&y)` as [`plant_rollout`], over the actions of a real trial
/// ([`babbled_actions`]) instead of the demonstration plus noise.
#[divan::bench(sample_count = 200, sample_size = 50)]
fn plant_rollout_babbled(bencher: divan::Bencher) {
    let f = fixture();
    let actions = babbled_actions();
    let mut i = 0;
    bencher.bench_local(|| {
        let y = &actions[i % actions.len()];
        i += 1;
        f.task.rollout(divan::black_box(y))
    });
}

/// The ELM of the babbler (H = 250, input scaling of the task) initialised on the
/// demonstration, and batches of 10 weighted samples (outcome → action) of the noisy actions.
fn elm_and_batches() -> (Elm, Vec<Samples>) {
    let f = fixture();
    let task = &f.task;
    let params = ElmParams {
        input_scaling: Some(skill_babbling::learners::InputScaling::of_box(
            &task.target_box(),
        )),
        ..ElmParams::default()
    };
    let y_ini = task.initial_action();
    let x_ini = task.rollout(&y_ini).outcome;
    let mut rng = BabbleRng::seed_from_u64(3);
    let elm = params
        .check()
        .unwrap()
        .init(
            &skill_babbling::core::Demonstration::new(y_ini.clone(), x_ini.clone()),
            &mut rng,
        )
        .unwrap();
    let batches = (0..ACTIONS)
        .map(|b| {
            let mut s = Samples::new(3, y_ini.len());
            for k in 0..10 {
                let j = (b * 10 + k) % ACTIONS;
                s.push(&f.outcomes[j], &f.actions[j], rng.random_range(0.1..1.0));
            }
            s
        })
        .collect();
    (elm, batches)
}

/// One batch RLS update of the ELM with an episode's 10 weighted samples (3-D in, 77-D out).
#[divan::bench(sample_count = 200, sample_size = 10)]
fn elm_learn(bencher: divan::Bencher) {
    let (elm, batches) = elm_and_batches();
    common::elm_learn(bencher, elm, &batches);
}

/// One prediction `g(x)` of the ELM (H = 250, 3 inputs, 77 outputs).
#[divan::bench(sample_count = 200, sample_size = 100)]
fn elm_predict(bencher: divan::Bencher) {
    let (elm, batches) = elm_and_batches();
    common::elm_predict(bencher, elm, &batches, &fixture().outcomes.clone());
}

/// One episode `SkillBabbler::step()` of the paper's setup after [`WARM_UP`] episodes
/// (evaluation excluded); the babbler goes on between samples.
#[divan::bench(sample_count = 100, sample_size = 10)]
fn episode(bencher: divan::Bencher) {
    let task = &fixture().task;
    let mut b = warm_babbler(task);
    bencher.bench_local(|| b.step(task).unwrap());
}

/// One evaluation of the 64 test targets (predict, clip, rollout, collision-free share) of the
/// babbler's model after [`WARM_UP`] episodes.
#[divan::bench(sample_count = 50, sample_size = 2)]
fn evaluation(bencher: divan::Bencher) {
    let task = &fixture().task;
    let b = warm_babbler(task);
    let ev = evaluator(task);
    bencher.bench_local(|| ev.evaluate(b.model(), None, b.episode()).unwrap());
}
