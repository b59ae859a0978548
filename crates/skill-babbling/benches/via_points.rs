//! Where the time of the via-point experiment (Sect. 5.2) goes: one episode of the CLI's preset
//! (the arc, V = 1, R = 20, γ = 0.1, σ_tsk = 0.075, H = 250, input range 2, the jerk and
//! task-region criteria) and its parts one by one: the plant's rollout (the 180-step DMP of 20
//! weights and the via-point outcome), the jerk of a rollout, the weighting of an episode's 20
//! rollouts, the ELM's learning of 20 samples (2 inputs, 20 outputs) and one prediction, and one
//! evaluation of the 5 test targets. Everything runs on one thread. Run with
//! `cargo bench --bench via_points`.

mod common;

use std::sync::OnceLock;

use rand::{RngExt, SeedableRng};
use skill_babbling::core::{
    BabbleRng, BabblingParams, Check, Criterion, EpisodeView, ExplorationNoise, GaussianNoise,
    Learner, Observers, Plant, Prototypes, Rollout, Rows, Samples, SkillBabbler, SoftmaxNorm,
    StopRule,
};
use skill_babbling::dmp::DmpParams;
use skill_babbling::evaluation::Evaluator;
use skill_babbling::learners::{Elm, ElmParams};
use skill_babbling::tasks::via_points::{Shape, ViaPointTask, builtin_demo};

fn main() {
    divan::main();
}

/// Rollouts per episode (Sect. 5.2).
const R: usize = 20;
/// Noisy actions the part benches cycle through.
const ACTIONS: usize = 64;
/// Episodes run before the `episode` and `evaluation` benches.
const WARM_UP: usize = 300;

/// The task of the CLI's via-point preset (the arc, one via point).
fn task() -> &'static ViaPointTask {
    static TASK: OnceLock<ViaPointTask> = OnceLock::new();
    TASK.get_or_init(|| {
        ViaPointTask::new(
            builtin_demo(Shape::Arc),
            Some(Shape::Arc.via_count()),
            0,
            &DmpParams::default(),
        )
        .unwrap()
    })
}

/// `y_ini` plus the paper's noise σ_act = 0.1 · std(y_ini), drawn with a fixed seed.
fn actions() -> &'static [Vec<f64>] {
    static ACTS: OnceLock<Vec<Vec<f64>>> = OnceLock::new();
    ACTS.get_or_init(|| {
        let t = task();
        let noise = GaussianNoise::isotropic(t.paper_sigma_act()).unwrap();
        let mut rng = BabbleRng::seed_from_u64(7);
        (0..ACTIONS)
            .map(|_| {
                let mut y = t.initial_action();
                noise.perturb(&mut y, &mut rng);
                y
            })
            .collect()
    })
}

/// The ELM of the preset: H = 250, input range 2/V = 2.
fn elm_params() -> ElmParams {
    ElmParams {
        input_range: 2.0,
        ..ElmParams::default()
    }
}

/// The preset's babbler: R = 20, σ_tsk = 0.075, γ = 0.1, the jerk criterion (α = 100, max
/// normalisation) and the task regions (radius 0.3), in the CLI's order.
fn babbler(seed: u64) -> SkillBabbler<Elm, Prototypes> {
    let t = task();
    SkillBabbler::builder(
        BabblingParams::new(R, 0.075).check().unwrap(),
        elm_params().check().unwrap(),
        Prototypes::new(t.outcome_dim(), 0.1).unwrap(),
        GaussianNoise::isotropic(t.paper_sigma_act()).unwrap(),
    )
    .criterion(t.jerk_criterion(100.0, SoftmaxNorm::Max).unwrap())
    .criterion(t.region_criterion(0.3).unwrap())
    .seed(seed)
    .start_on(t, t.initial_action())
    .unwrap()
}

/// A babbler after [`WARM_UP`] episodes.
fn warm_babbler() -> SkillBabbler<Elm, Prototypes> {
    let mut b = babbler(1);
    for _ in 0..WARM_UP {
        b.step(task()).unwrap();
    }
    b
}

/// One trial of the preset's 5000 episodes (seed 1) with its 101 evaluations (every 50).
#[divan::bench(sample_count = 3, sample_size = 1)]
fn trial_5000(bencher: divan::Bencher) {
    let t = task();
    let stop = StopRule::after(5000);
    bencher
        .with_inputs(|| {
            let ev = Evaluator::new(std::sync::Arc::new(t.clone()), vec![t.test_set()], 50);
            (babbler(1), ev.unwrap())
        })
        .bench_local_values(|(mut b, mut ev)| {
            let freq = ev.frequency();
            b.run(t, &stop, &mut Observers::new().with(&mut ev, freq))
                .unwrap();
            (b, ev)
        });
}

/// The plant's rollout: the 180-step DMP of a 20-weight action, the outcome at the via step.
#[divan::bench(sample_count = 200, sample_size = 100)]
fn plant_rollout(bencher: divan::Bencher) {
    let (t, a) = (task(), actions());
    let mut i = 0;
    bencher.bench_local(|| {
        let y = &a[i % ACTIONS];
        i += 1;
        t.rollout(divan::black_box(y))
    });
}

/// R rollouts of one episode (the actions of [`actions`]), as the babbler executes them.
fn episode_rollouts() -> Vec<Rollout> {
    let (t, a) = (task(), actions());
    a[..R].iter().map(|y| t.rollout(y)).collect()
}

/// The jerk of one rollout's first K = 150 samples.
#[divan::bench(sample_count = 200, sample_size = 100)]
fn jerk(bencher: divan::Bencher) {
    let rollouts = episode_rollouts();
    let jerk = task().rollout_jerk();
    let mut i = 0;
    bencher.bench_local(|| {
        let r = &rollouts[i % R];
        i += 1;
        jerk(divan::black_box(r))
    });
}

/// Both criteria (jerk softmax, task regions) weighing an episode's R = 20 rollouts.
#[divan::bench(sample_count = 200, sample_size = 20)]
fn criteria(bencher: divan::Bencher) {
    let t = task();
    let rollouts = episode_rollouts();
    let (m, n) = (t.outcome_dim(), t.action_dim());
    let mut targets = Rows::zeros(R, m);
    let mut acts = Rows::zeros(R, n);
    for (i, r) in rollouts.iter().enumerate() {
        targets.row_mut(i).copy_from_slice(&r.outcome);
        acts.row_mut(i).copy_from_slice(&actions()[i]);
    }
    let seed = rollouts[0].outcome.clone();
    let valid = vec![true; R];
    let view = EpisodeView {
        seed_outcome: &seed,
        seed_action: &actions()[0],
        targets: &targets,
        actions: &acts,
        rollouts: &rollouts,
        valid: &valid,
    };
    let jerk = t.jerk_criterion(100.0, SoftmaxNorm::Max).unwrap();
    let region = t.region_criterion(0.3).unwrap();
    let mut w = vec![0.0; R];
    bencher.bench_local(|| {
        jerk.weigh(divan::black_box(&view), &mut w).unwrap();
        region.weigh(divan::black_box(&view), &mut w).unwrap();
        divan::black_box(&w);
    });
}

/// The preset's ELM initialised on the demonstration, and batches of R = 20 weighted samples
/// (outcome → action) of the noisy actions.
fn elm_and_batches() -> (Elm, Vec<Samples>) {
    let (t, a) = (task(), actions());
    let y_ini = t.initial_action();
    let x_ini = t.rollout(&y_ini).outcome;
    let outcomes: Vec<Vec<f64>> = a.iter().map(|y| t.rollout(y).outcome).collect();
    let mut rng = BabbleRng::seed_from_u64(3);
    let elm = elm_params()
        .check()
        .unwrap()
        .init(
            &skill_babbling::core::Demonstration::new(y_ini.clone(), x_ini.clone()),
            &mut rng,
        )
        .unwrap();
    let batches = (0..ACTIONS)
        .map(|b| {
            let mut s = Samples::new(x_ini.len(), y_ini.len());
            for k in 0..R {
                let j = (b * R + k) % ACTIONS;
                s.push(&outcomes[j], &a[j], rng.random_range(0.1..1.0));
            }
            s
        })
        .collect();
    (elm, batches)
}

/// One batch RLS update of the ELM with an episode's R = 20 weighted samples (2-D in, 20-D out).
#[divan::bench(sample_count = 200, sample_size = 10)]
fn elm_learn(bencher: divan::Bencher) {
    let (elm, batches) = elm_and_batches();
    common::elm_learn(bencher, elm, &batches);
}

/// One prediction `g(x)` of the ELM (H = 250, 2 inputs, 20 outputs).
#[divan::bench(sample_count = 200, sample_size = 100)]
fn elm_predict(bencher: divan::Bencher) {
    let (elm, batches) = elm_and_batches();
    common::elm_predict(bencher, elm, &batches, &[batches[0].input(0).to_vec()]);
}

/// One episode `SkillBabbler::step()` of the preset after [`WARM_UP`] episodes (evaluation
/// excluded); the babbler goes on between samples.
#[divan::bench(sample_count = 100, sample_size = 20)]
fn episode(bencher: divan::Bencher) {
    let mut b = warm_babbler();
    bencher.bench_local(|| b.step(task()).unwrap());
}

/// One evaluation of the 5 test targets of the babbler's model after [`WARM_UP`] episodes.
#[divan::bench(sample_count = 100, sample_size = 10)]
fn evaluation(bencher: divan::Bencher) {
    let t = task();
    let b = warm_babbler();
    let ev = Evaluator::new(std::sync::Arc::new(t.clone()), vec![t.test_set()], 50).unwrap();
    bencher.bench_local(|| ev.evaluate(b.model(), None, b.episode()).unwrap());
}
