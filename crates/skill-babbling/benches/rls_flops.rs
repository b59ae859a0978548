//! Achieved GFLOP/s of the ELM's batch RLS update (one episode's R = 10 samples, H = 250
//! hidden neurons, N = 10 and 50 outputs) beside faer's own product of the same sizes
//! (`H × H` times `H × R`), measured in the same run, and their ratio. Run with
//! `cargo bench --bench rls_flops`.
//!
//! The update's flops are counted for the algorithm as written (see `update_flops`), not for
//! the textbook per-sample rule, so that the ratio says how close the update comes to the
//! machine's pace for the work it has to do. The hidden-layer sigmoids (R·H of them) are timed
//! but not counted. Only public calls are used, so that the same file measures older versions.

use std::hint::black_box;
use std::time::Instant;

use faer::linalg::matmul::matmul;
use faer::{Accum, Mat, Par};
use rand::{RngExt, SeedableRng};
use skill_babbling::core::{BabbleRng, Check, InverseModel, Samples};
use skill_babbling::learners::{Elm, ElmParams};

const H: usize = 250;
const R: usize = 10;
/// Timed samples per measurement; the median is reported.
const SAMPLES: usize = 301;
/// Calls per timed sample.
const CALLS: usize = 20;

/// Flops of one batch update (sums of products count 2 per term):
/// `U = P Hᵀ` 2H²R; residuals `E = Y − H W` 2HRN; the R × R recursion that turns `U` into the
/// vectors `v_k` (R(R−1)/2 dots and axpys of length H, R dots for `hᵀ v`, the residual
/// corrections 2N per pair); `W += V diag(ωβ) E` 2HRN; the scaling of `V` HR; and the
/// downdate of one triangle of `P`, `Z Zᵀ` with `H(H+1)/2` entries of R products each (done
/// for two episodes at once at R = 10). The correction that this deferral costs, `Y (Yᵀ H)`
/// in every other update (4HR² flops), is this implementation's extra work and not counted.
fn update_flops(n: usize) -> f64 {
    let (h, r, n) = (H as f64, R as f64, n as f64);
    let pairs = r * (r - 1.0) / 2.0;
    let p_h = 2.0 * h * h * r;
    let residuals = 2.0 * h * r * n;
    let recursion = pairs * (4.0 * h + 2.0 * n) + 2.0 * h * r;
    let read_out = 2.0 * h * r * n;
    let scaling = h * r;
    let downdate = h * (h + 1.0) * r;
    p_h + residuals + recursion + read_out + scaling + downdate
}

/// Median seconds per call of `f` over `SAMPLES` samples of `CALLS` calls.
fn median_secs(mut f: impl FnMut()) -> f64 {
    for _ in 0..CALLS * 10 {
        f();
    }
    let mut t: Vec<f64> = (0..SAMPLES)
        .map(|_| {
            let start = Instant::now();
            for _ in 0..CALLS {
                f();
            }
            start.elapsed().as_secs_f64() / CALLS as f64
        })
        .collect();
    t.sort_by(f64::total_cmp);
    t[SAMPLES / 2]
}

/// A model with the default (paper) settings and 64 episodes' worth of random samples.
fn model(n: usize) -> (Elm, Vec<Samples>) {
    let mut rng = BabbleRng::seed_from_u64(2);
    let model = Elm::new(
        ElmParams::default().check().unwrap(),
        &[0.5, 0.2],
        &vec![0.3; n],
        &mut rng,
    )
    .unwrap();
    let batches = (0..64)
        .map(|_| {
            let mut s = Samples::new(2, n);
            for _ in 0..R {
                let x = [rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)];
                let y: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
                s.push(&x, &y, rng.random_range(0.1..1.0));
            }
            s
        })
        .collect();
    (model, batches)
}

fn main() {
    // `cargo bench` passes `--bench`; a filter argument is not supported.
    let mut rng = BabbleRng::seed_from_u64(7);
    let p = Mat::<f64>::from_fn(H, H, |_, _| rng.random_range(-1.0..1.0));
    let hm = Mat::<f64>::from_fn(H, R, |_, _| rng.random_range(-1.0..1.0));
    let mut u = Mat::<f64>::zeros(H, R);
    let matmul_flops = 2.0 * (H * H * R) as f64;

    println!("H = {H}, R = {R}; median of {SAMPLES} samples of {CALLS} calls");
    println!(
        "{:<28} {:>10} {:>10} {:>10} {:>14}",
        "", "µs", "MFLOP", "GFLOP/s", "/ faer matmul"
    );
    for n in [10, 50] {
        let (mut elm, batches) = model(n);
        let mut i = 0;
        let t_update = median_secs(|| {
            elm.learn(black_box(&batches[i % batches.len()]));
            i += 1;
        });
        let t_matmul = median_secs(|| {
            matmul(
                u.as_mut(),
                Accum::Replace,
                black_box(p.as_ref()),
                black_box(hm.as_ref()),
                1.0,
                Par::Seq,
            );
            black_box(&u);
        });
        let g_matmul = matmul_flops / t_matmul * 1e-9;
        let flops = update_flops(n);
        let g_update = flops / t_update * 1e-9;
        println!(
            "{:<28} {:>10.2} {:>10.3} {:>10.2} {:>14}",
            format!("faer matmul {H}x{H} * {H}x{R}"),
            t_matmul * 1e6,
            matmul_flops * 1e-6,
            g_matmul,
            "1.00"
        );
        println!(
            "{:<28} {:>10.2} {:>10.3} {:>10.2} {:>14.2}",
            format!("RLS update, N = {n}"),
            t_update * 1e6,
            flops * 1e-6,
            g_update,
            g_update / g_matmul
        );
    }
}
