//! Time per episode of skill babbling on the planar arms (R = 10, H = 250, evaluation
//! excluded) and time per sample of the RLS read-out update. Run with `cargo bench`.

use rand::{RngExt, SeedableRng};
use skill_babbling::core::{
    BabbleRng, BabblingParams, Check, GaussianNoise, InverseModel, Prototypes, Samples,
    SkillBabbler,
};
use skill_babbling::learners::{Elm, ElmParams, HybridLearner, HybridParams, RlsRule, RlsUpdate};
use skill_babbling::tasks::planar_arm::{PlanarArm, paper_sigma_act};

fn main() {
    divan::main();
}

/// One episode of the paper's N-joint arm setting, after 200 warm-up episodes so that the
/// workspace model and the learner are in a typical state.
#[divan::bench(args = [10, 50], sample_count = 200, sample_size = 20)]
fn episode(bencher: divan::Bencher, dof: usize) {
    episode_with(bencher, dof, ElmParams::default().check().unwrap());
}

/// [`episode`] with the hybrid learner (the ELM above plus its residual LLM, d = γ = 0.1),
/// for the ratio of the two in the same run.
#[divan::bench(args = [10, 50], sample_count = 200, sample_size = 20)]
fn episode_hybrid(bencher: divan::Bencher, dof: usize) {
    let learner = HybridLearner {
        elm: ElmParams::default().check().unwrap(),
        residual: HybridParams::default().check().unwrap(),
    };
    episode_with(bencher, dof, learner);
}

fn episode_with<L: skill_babbling::core::Learner>(bencher: divan::Bencher, dof: usize, learner: L) {
    let arm = PlanarArm::paper(dof).unwrap();
    let y_ini = arm.home_posture();
    let sigma_act = paper_sigma_act(dof);
    let mut babbler = SkillBabbler::builder(
        BabblingParams::new(10, 0.075).check().unwrap(),
        learner,
        Prototypes::new(2, 0.1).unwrap(),
        GaussianNoise::isotropic(sigma_act).unwrap(),
    )
    .seed(1)
    .start_on(&arm, y_ini)
    .unwrap();
    for _ in 0..200 {
        babbler.step(&arm).unwrap();
    }
    bencher.bench_local(|| babbler.step(&arm).unwrap());
}

fn rls_model(update: RlsUpdate, rule: RlsRule, dof: usize) -> (Elm, Vec<Samples>) {
    let mut rng = BabbleRng::seed_from_u64(2);
    let params = ElmParams {
        update,
        rule,
        ..ElmParams::default()
    };
    let model = Elm::new(
        params.check().unwrap(),
        &[0.5, 0.2],
        &vec![0.3; dof],
        &mut rng,
    )
    .unwrap();
    let batches = (0..64)
        .map(|_| {
            let mut s = Samples::new(2, dof);
            for _ in 0..10 {
                let x = [rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)];
                let y: Vec<f64> = (0..dof).map(|_| rng.random_range(-1.0..1.0)).collect();
                s.push(&x, &y, rng.random_range(0.1..1.0));
            }
            s
        })
        .collect();
    (model, batches)
}

/// One episode's R = 10 samples learned by the ELM (H = 250, N = 10 outputs); divide by 10
/// for the time per sample.
#[divan::bench(args = ["batch-weighted", "sequential-weighted", "batch-paper-literal", "sequential-paper-literal"], sample_count = 200, sample_size = 10)]
fn rls_update_10_samples(bencher: divan::Bencher, variant: &str) {
    let update = if variant.starts_with("batch") {
        RlsUpdate::Batch
    } else {
        RlsUpdate::Sequential
    };
    let rule = if variant.ends_with("weighted") {
        RlsRule::Weighted
    } else {
        RlsRule::PaperLiteral
    };
    let (mut model, batches) = rls_model(update, rule, 10);
    let mut i = 0;
    bencher.bench_local(|| {
        model.learn(&batches[i % batches.len()]);
        i += 1;
    });
}

/// One prediction `g(x)` of the ELM (H = 250, 2 inputs, 10 outputs).
#[divan::bench]
fn elm_predict(bencher: divan::Bencher) {
    let (model, _) = rls_model(RlsUpdate::Batch, RlsRule::Weighted, 10);
    let mut y = vec![0.0; 10];
    bencher.bench_local(|| model.predict_into(divan::black_box(&[0.3, 0.4]), &mut y));
}
