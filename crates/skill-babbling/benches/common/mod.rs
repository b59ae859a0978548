//! What the experiment benchmarks share: timing the ELM's two calls in an episode.

use skill_babbling::core::{InverseModel, Samples};
use skill_babbling::learners::Elm;

/// Times one batch RLS update, learning `batches` in turn (the model goes on between samples).
pub fn elm_learn(bencher: divan::Bencher, mut elm: Elm, batches: &[Samples]) {
    let mut i = 0;
    bencher.bench_local(|| {
        elm.learn(divan::black_box(&batches[i % batches.len()]));
        i += 1;
    });
}

/// Times one prediction `g(x)` of `elm` after it learned `batches`, at the inputs `xs` in turn.
pub fn elm_predict(bencher: divan::Bencher, mut elm: Elm, batches: &[Samples], xs: &[Vec<f64>]) {
    for b in batches {
        elm.learn(b);
    }
    let mut y = vec![0.0; elm.output_dim()];
    let mut i = 0;
    bencher.bench_local(|| {
        let x = &xs[i % xs.len()];
        i += 1;
        elm.predict_into(divan::black_box(x), &mut y);
        divan::black_box(&y);
    });
}
