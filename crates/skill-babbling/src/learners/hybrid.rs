//! Hybrid learner: the paper's ELM with a locally linear model of its residual.
//!
//! `y(x) = y_E(x) + y_L(x)`: `y_E` is the ELM (weighted RLS, [`super::elm`]) and `y_L` a
//! locally linear model ([`super::llm`]) of what the ELM leaves over,
//!
//! `y_L(x) = Σ_l ψ_l(x) (W_l x̂_l + b_l)`, `x̂_l = (x − p_l)/d`, ψ the normalised Gaussians.
//!
//! Training, per episode of samples `(x_n, y_n, w_n)`:
//! 1. the ELM learns the samples `(x_n, y_n, w_n)` as on its own, so the global part is exactly
//!    the paper's ELM and bootstraps as fast;
//! 2. the residual model learns `(x_n, y_n − y_E(x_n), w_n)` with the ELM *after* step 1, by the
//!    LLM's rule (a centre where none lies within d, then the capped gradient step). Its error
//!    is `y_n − y_E(x_n) − y_L(x_n) = y_n − y(x_n)`, the hybrid's own error at the sample.
//!
//! The residual model starts at zero (one centre at `x_ini` with `W = 0`, `b = 0`), so before
//! any learning the hybrid is the ELM. It needs no gate: while the ELM still moves by
//! decimetres per episode the residual's targets move with it and its gradient steps (a share
//! `≤ 2 η w` of the error per sample) stay small against the ELM's least-squares fit; once the
//! ELM has settled (its error flattens at about 2 cm on the 10-joint arm, the limit of its
//! 250 fixed features over everything it has seen), the residual has a stationary target and
//! removes it locally, as the LLM does. docs/design.md §2 has the measurements behind the
//! choice.

use crate::core::{BabbleRng, Check, Demonstration, InverseModel, Learner, Samples, Valid};
use crate::error::{Error, Result, check};
use crate::learners::{Elm, ElmParams, Llm, LlmParams, RlsRule};
use serde::{Deserialize, Serialize};

/// Settings of the hybrid's residual model (`[hybrid]`); its ELM has the ELM's settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct HybridParams {
    /// d, radius of the residual's local models (finite, > 0): a new centre is added where
    /// none is within d. Experiments default it to γ, like the LLM's.
    pub radius: f64,
    /// η, learning rate of the residual's gradient step (in (0, 1]; default 0.25, the LLM's).
    pub learning_rate: f64,
    /// How the residual's sample weights are gated.
    pub gate: ResidualGate,
    /// The residual blends only the centres whose `|x̂_l|² − min_k |x̂_k|²` is at most this
    /// (in [1, 40]; 40 is the LLM's own cutoff).
    pub cutoff: f64,
}

/// How much of a sample the residual model learns.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ResidualGate {
    /// The weight `w` times the share of the sample's error that the ELM's update left,
    /// `λ / (λ + w q)` with `q = hᵀ P h` (weighted rule; `1 − w q / (λ + q)`, at least 0, for
    /// the paper-literal one).
    #[default]
    ElmShare,
    /// The weight `w` itself.
    None,
}

impl Default for HybridParams {
    fn default() -> Self {
        let llm = LlmParams::default();
        HybridParams {
            radius: llm.radius,
            learning_rate: llm.learning_rate,
            gate: ResidualGate::default(),
            cutoff: 4.0,
        }
    }
}

impl HybridParams {
    /// The residual model's settings as an LLM's.
    fn residual(&self) -> LlmParams {
        LlmParams {
            radius: self.radius,
            learning_rate: self.learning_rate,
        }
    }
}

impl Check for HybridParams {
    fn check_ref(&self) -> Result<()> {
        // The LLM's ranges, named as the hybrid's settings.
        check::in_range("hybrid.radius", self.radius, 1e-6, 1e6)?;
        check::in_range("hybrid.learning_rate", self.learning_rate, 1e-9, 1.0)?;
        check::in_range(
            "hybrid.cutoff",
            self.cutoff,
            1.0,
            crate::learners::llm::NEGLIGIBLE,
        )?;
        Ok(())
    }
}

/// The hybrid learner: the ELM's settings and the residual model's, both checked.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HybridLearner {
    /// The global ELM.
    pub elm: Valid<ElmParams>,
    /// The residual LLM.
    pub residual: Valid<HybridParams>,
}

impl Learner for HybridLearner {
    type Model = Hybrid;

    /// Draws the ELM's hidden layer from `rng`, as the ELM does; the residual draws nothing.
    fn init(&self, demo: &Demonstration, rng: &mut BabbleRng) -> Result<Hybrid> {
        let (x_ini, y_ini) = (&demo.outcome[..], &demo.action[..]);
        let elm = Elm::new(self.elm.clone(), x_ini, y_ini, rng)?;
        let residual = Llm::with_cutoff(
            self.residual.residual().check()?,
            x_ini,
            &vec![0.0; y_ini.len()],
            self.residual.cutoff,
        )?;
        Ok(Hybrid {
            params: self.residual.clone().into_inner(),
            elm,
            residual: Box::new(residual),
            targets: Box::default(),
            resid: Vec::new(),
        })
    }
}

/// A trained hybrid model; see the [module docs](self).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Hybrid {
    params: HybridParams,
    elm: Elm,
    /// Boxed, as the buffer below, to keep the model (and the enum of models) small.
    residual: Box<Llm>,
    /// The residual's samples of one episode: a work buffer, not state (a resumed model grows
    /// it again in its first episode).
    #[serde(skip)]
    targets: Box<Samples>,
    /// R × N: the ELM's predictions at an episode's samples, then their residuals (a work
    /// buffer, as `targets`).
    #[serde(skip)]
    resid: Vec<f64>,
}

impl Hybrid {
    /// Adds the residual's prediction at every row of `xs` (K × M) to the rows of `ys`
    /// (K × N); allocates nothing for up to 128 outputs.
    fn add_residual(&self, xs: &[f64], ys: &mut [f64]) {
        let (m, n) = (self.input_dim().max(1), self.output_dim().max(1));
        let mut buf = [0.0; 128];
        let mut heap;
        let r: &mut [f64] = if n <= buf.len() {
            &mut buf[..n]
        } else {
            heap = vec![0.0; n];
            &mut heap
        };
        for (x, y) in xs.chunks_exact(m).zip(ys.chunks_exact_mut(n)) {
            self.residual.predict_into(x, r);
            y.iter_mut().zip(r.iter()).for_each(|(a, b)| *a += b);
        }
    }
    /// The residual model's settings.
    pub fn params(&self) -> &HybridParams {
        &self.params
    }

    /// The global part, the ELM.
    pub fn elm(&self) -> &Elm {
        &self.elm
    }

    /// The residual part, an LLM of `y − y_E`.
    pub fn residual(&self) -> &Llm {
        &self.residual
    }

    /// L, the number of the residual's local models.
    pub fn centres(&self) -> usize {
        self.residual.centres()
    }
}

impl InverseModel for Hybrid {
    fn input_dim(&self) -> usize {
        self.elm.input_dim()
    }

    fn output_dim(&self) -> usize {
        self.elm.output_dim()
    }

    fn predict_into(&self, x: &[f64], y: &mut [f64]) {
        self.elm.predict_into(x, y);
        self.add_residual(x, y);
    }

    /// The ELM's part of all rows together (it reads its read-out weights once for them),
    /// then each row's residual: the same values as [`Hybrid::predict_into`] row by row.
    fn predict_rows_into(&self, xs: &[f64], ys: &mut [f64]) {
        self.elm.predict_rows_into(xs, ys);
        self.add_residual(xs, ys);
    }

    fn learn(&mut self, samples: &Samples) {
        if samples.is_empty() {
            return;
        }
        self.elm.learn(samples);
        let (m, n) = (self.input_dim(), self.output_dim());
        if self.targets.input_dim() != m || self.targets.output_dim() != n {
            *self.targets = Samples::new(m, n);
        }
        self.targets.clear();
        // The ELM's part at all samples together, from the update's hidden activations: its
        // read-out weights are read once, not once per sample (1-2 µs less per 10-joint
        // episode, 3-5 µs per 50-joint one; CPU time on a loaded machine).
        self.resid.resize(samples.len() * n, 0.0);
        self.elm.predict_learned_rows_into(samples, &mut self.resid);
        let lambda = self.elm.last_forgetting();
        let rule = self.elm.params().rule;
        for (i, r) in self.resid.chunks_exact_mut(n.max(1)).enumerate() {
            let (x, y) = (samples.input(i), samples.output(i));
            r.iter_mut().zip(y).for_each(|(ri, yi)| *ri = yi - *ri);
            let w = samples.weight(i);
            let q = self.elm.leverages()[i];
            let share = match (self.params.gate, rule) {
                (ResidualGate::None, _) => 1.0,
                (ResidualGate::ElmShare, RlsRule::Weighted) => lambda / (lambda + w * q),
                (ResidualGate::ElmShare, RlsRule::PaperLiteral) => {
                    (1.0 - w * q / (lambda + q)).max(0.0)
                }
            };
            if w * share > 0.0 {
                self.targets.push(x, r, w * share);
            }
        }
        self.residual.learn(&self.targets);
    }

    fn is_finite(&self) -> bool {
        self.elm.is_finite() && self.residual.is_finite()
    }

    fn check(&self) -> Result<()> {
        self.params.check_ref()?;
        self.elm.check()?;
        self.residual.check()?;
        let (e, l) = (&self.elm, &self.residual);
        if e.input_dim() != l.input_dim() || e.output_dim() != l.output_dim() {
            return Err(Error::IncompatibleState(format!(
                "hybrid of an ELM {} → {} and a residual {} → {}",
                e.input_dim(),
                e.output_dim(),
                l.input_dim(),
                l.output_dim()
            )));
        }
        if l.params() != &self.params.residual() || l.cutoff() != self.params.cutoff {
            return Err(Error::IncompatibleState(
                "hybrid residual's settings differ from the hybrid's".into(),
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::learners::RlsUpdate;
    use rand::{RngExt, SeedableRng};

    /// The demonstration `(Y1, X1)` the tests start from.
    fn demo() -> Demonstration {
        Demonstration::new(Y1.to_vec(), X1.to_vec())
    }

    fn learner(hidden: usize) -> HybridLearner {
        HybridLearner {
            elm: ElmParams {
                hidden,
                ..ElmParams::default()
            }
            .check()
            .unwrap(),
            residual: HybridParams::default().check().unwrap(),
        }
    }

    /// Random batches of a smooth 2 → 3 map on [−0.5, 0.5]².
    fn batches(seed: u64, count: usize) -> Vec<Samples> {
        let mut rng = BabbleRng::seed_from_u64(seed);
        (0..count)
            .map(|_| {
                let mut s = Samples::new(2, 3);
                for _ in 0..10 {
                    let x: [f64; 2] = [rng.random_range(-0.5..0.5), rng.random_range(-0.5..0.5)];
                    let y = [x[0] + x[1], (6.0 * x[0]).sin(), (5.0 * x[1]).cos() * x[0]];
                    s.push(&x, &y, rng.random_range(0.1..1.0));
                }
                s
            })
            .collect()
    }

    fn max_diff(a: &[f64], b: &[f64]) -> f64 {
        a.iter()
            .zip(b)
            .map(|(u, v)| (u - v).abs())
            .fold(0.0, f64::max)
    }

    const X1: [f64; 2] = [0.1, -0.2];
    const Y1: [f64; 3] = [0.3, 0.5, -0.1];

    #[test]
    fn global_part_is_the_elm_and_the_sum_is_the_prediction() {
        let l = learner(60);
        let mut hybrid = l.init(&demo(), &mut BabbleRng::seed_from_u64(5)).unwrap();
        let mut elm = Elm::new(l.elm.clone(), &X1, &Y1, &mut BabbleRng::seed_from_u64(5)).unwrap();
        // The residual starts at zero: the untrained hybrid is the ELM.
        for x in [[0.1, -0.2], [0.4, 0.3], [-2.0, 1.0]] {
            assert_eq!(hybrid.predict(&x), elm.predict(&x));
        }
        let data = batches(1, 40);
        for b in &data {
            hybrid.learn(b);
            elm.learn(b);
        }
        assert!(hybrid.centres() > 5, "{} centres", hybrid.centres());
        for x in [[0.1, -0.2], [0.4, 0.3], [-0.3, 0.05]] {
            // The ELM learns the samples as on its own, bit for bit.
            assert_eq!(hybrid.elm().predict(&x), elm.predict(&x));
            let sum: Vec<f64> = elm
                .predict(&x)
                .iter()
                .zip(hybrid.residual().predict(&x))
                .map(|(a, b)| a + b)
                .collect();
            assert!(max_diff(&hybrid.predict(&x), &sum) < 1e-15);
        }
    }

    #[test]
    fn learned_rows_have_the_bits_of_predictions() {
        // The residual targets use the ELM's predictions at all samples in one pass; they are
        // the predictions of the updated ELM, bit for bit, for both update forms.
        for update in [RlsUpdate::Batch, RlsUpdate::Sequential] {
            let params = ElmParams {
                hidden: 40,
                update,
                ..ElmParams::default()
            };
            let mut elm = Elm::new(
                params.check().unwrap(),
                &X1,
                &Y1,
                &mut BabbleRng::seed_from_u64(4),
            )
            .unwrap();
            for b in &batches(12, 3) {
                elm.learn(b);
                let mut rows = vec![f64::NAN; b.len() * 3];
                elm.predict_learned_rows_into(b, &mut rows);
                for (i, row) in rows.chunks_exact(3).enumerate() {
                    let one = elm.predict(b.input(i));
                    assert!(
                        row.iter()
                            .zip(&one)
                            .all(|(a, c)| a.to_bits() == c.to_bits())
                    );
                }
            }
        }
    }

    #[test]
    fn residual_lowers_the_error_of_a_small_elm() {
        // 20 hidden neurons cannot represent the map; the residual takes up what they leave.
        let l = learner(20);
        let mut hybrid = l.init(&demo(), &mut BabbleRng::seed_from_u64(2)).unwrap();
        for b in &batches(3, 400) {
            hybrid.learn(b);
        }
        let test = batches(4, 5);
        let (mut e_elm, mut e_hyb) = (0.0, 0.0);
        for b in &test {
            for i in 0..b.len() {
                let y = b.output(i);
                e_elm += max_diff(&hybrid.elm().predict(b.input(i)), y);
                e_hyb += max_diff(&hybrid.predict(b.input(i)), y);
            }
        }
        assert!(e_hyb < 0.5 * e_elm, "hybrid {e_hyb}, its ELM alone {e_elm}");
    }

    #[test]
    fn gate_weighs_by_the_share_the_elm_left() {
        // The residual learns each sample with w λ / (λ + w q), q = hᵀ P h as the ELM's step met
        // it (weighted rule), or with w itself ungated.
        let weights = |gate| {
            let l = HybridLearner {
                residual: HybridParams {
                    gate,
                    ..HybridParams::default()
                }
                .check()
                .unwrap(),
                ..learner(60)
            };
            let mut hybrid = l.init(&demo(), &mut BabbleRng::seed_from_u64(8)).unwrap();
            let data = batches(9, 1).swap_remove(0);
            hybrid.learn(&data);
            let q = hybrid.elm().leverages().to_vec();
            assert_eq!(q.len(), data.len());
            (data, q, hybrid.targets.weights().to_vec())
        };
        let lambda = ElmParams::default().forgetting;
        let (data, q, gated) = weights(ResidualGate::ElmShare);
        for (i, g) in gated.iter().enumerate() {
            let w = data.weight(i);
            assert_eq!(*g, w * (lambda / (lambda + w * q[i])));
            assert!(*g > 0.0 && *g < w, "sample {i}: weight {w}, gated {g}");
        }
        let (data, _, ungated) = weights(ResidualGate::None);
        assert_eq!(ungated, data.weights());
    }

    #[test]
    fn serde_round_trip_keeps_the_model() {
        let mut hybrid = learner(30)
            .init(&demo(), &mut BabbleRng::seed_from_u64(1))
            .unwrap();
        let data = batches(6, 20);
        for b in &data[..10] {
            hybrid.learn(b);
        }
        let mut back: Hybrid =
            serde_json::from_str(&serde_json::to_string(&hybrid).unwrap()).unwrap();
        back.check().unwrap();
        assert_eq!(back.predict(&[0.2, 0.1]), hybrid.predict(&[0.2, 0.1]));
        // Learning on goes on identically: the skipped work buffer carries no state.
        for b in &data[10..] {
            hybrid.learn(b);
            back.learn(b);
        }
        assert_eq!(
            serde_json::to_string(&back).unwrap(),
            serde_json::to_string(&hybrid).unwrap()
        );
    }

    #[test]
    fn rejects_bad_settings_and_states() {
        for (p, name) in [
            (
                HybridParams {
                    radius: 0.0,
                    ..HybridParams::default()
                },
                "hybrid.radius",
            ),
            (
                HybridParams {
                    radius: f64::NAN,
                    ..HybridParams::default()
                },
                "hybrid.radius",
            ),
            (
                HybridParams {
                    learning_rate: 1.5,
                    ..HybridParams::default()
                },
                "hybrid.learning_rate",
            ),
            (
                HybridParams {
                    learning_rate: 0.0,
                    ..HybridParams::default()
                },
                "hybrid.learning_rate",
            ),
        ] {
            let err = p.check().unwrap_err().to_string();
            assert!(err.contains(name), "{err}");
        }
        let hybrid = learner(10)
            .init(&demo(), &mut BabbleRng::seed_from_u64(1))
            .unwrap();
        let mut json: serde_json::Value = serde_json::to_value(&hybrid).unwrap();
        json["params"]["radius"] = 0.5.into();
        let edited: Hybrid = serde_json::from_value(json).unwrap();
        assert!(edited.check().is_err(), "residual settings that differ");
        assert!(serde_json::from_str::<HybridParams>(r#"{"d": 0.1}"#).is_err());
    }

    #[test]
    fn skill_babbling_learns_the_ten_joint_arm() {
        let (start, end, b) = crate::learners::testing::babble_ten_joints(learner(250), 100);
        assert!(b.model().centres() > 10, "{} centres", b.model().centres());
        assert!(
            end < 0.2 * start,
            "median error {start} m at episode 0, {end} m at 100"
        );
    }
}
