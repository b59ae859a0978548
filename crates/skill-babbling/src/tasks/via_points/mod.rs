//! The via-point task of Sect. 5.2: a DMP whose parameters are the action, and whose positions
//! at the demonstration's via-point steps are the outcome.
//!
//! The built-in demonstrations are in [`demos`], the via points of a demonstration are found by
//! [`extraction`]; both are re-exported here.

pub mod demos;
pub mod extraction;
mod task;

use crate::core::{
    InRegion, Plant, Rollout, Softmax, SoftmaxNorm, Trajectory, batch_rows, rollout_each,
};
use crate::dmp::{Dmp, DmpParams, jerk_flat};
use crate::error::{Result, check};
use crate::evaluation::TestSet;

pub use demos::{DEMO_LEN, Shape, builtin_demo};
pub use extraction::{
    Minimum, PROMINENCE_FRACTION, ViaPoint, minima, prominent_minima, speed, via_points,
};
pub use task::{ViaPointsSettings, ViaPointsTask, ViaSettings, via_task};

/// Extra steps a rollout runs past the demonstration's length (Sect. 5: K + 30).
pub const EXTRA_STEPS: usize = 30;
/// Offset of the four extra test positions around each via point (docs/design.md §4).
pub const TEST_OFFSET: f64 = 0.15;
/// Most via points a task takes: its test set has 5^V targets (15 625 for 6).
pub const MAX_VIA_POINTS: usize = 6;

/// A parameterized via-point motion: action `ω = vec(W)` of a DMP fitted to a demonstration,
/// outcome the concatenated positions of the executed motion at the via points' steps.
#[derive(Clone, Debug)]
pub struct ViaPointTask {
    demo: Vec<Vec<f64>>,
    dmp: Dmp,
    via: Vec<ViaPoint>,
    steps: usize,
}

impl ViaPointTask {
    /// Fits a DMP to `demo` and finds its via points, the prominent minima of its speed after
    /// `smoothing` ([`via_points`]): with `count` = `None` those more prominent than
    /// [`PROMINENCE_FRACTION`] of the peak speed, with `Some(v)` the `v` most prominent.
    ///
    /// Fails if the DMP cannot be fitted, if [`via_points`] fails, or if there are more than
    /// [`MAX_VIA_POINTS`] via points.
    pub fn new(
        demo: Vec<Vec<f64>>,
        count: Option<usize>,
        smoothing: usize,
        params: &DmpParams,
    ) -> Result<Self> {
        if let Some(v) = count {
            check_count(v)?;
        }
        let dmp = Dmp::fit(params, &demo)?;
        let via = via_points(&demo, count, smoothing)?;
        if via.len() > MAX_VIA_POINTS {
            return Err(crate::error::Error::Config(format!(
                "the demonstration's speed has {} prominent minima, more via points than the \
                 {MAX_VIA_POINTS} a task takes (5^V test targets): set `via.count` to at most \
                 {MAX_VIA_POINTS} to take the most prominent ones",
                via.len()
            )));
        }
        let steps = demo.len() + EXTRA_STEPS;
        Ok(ViaPointTask {
            demo,
            dmp,
            via,
            steps,
        })
    }

    /// The demonstration.
    pub fn demo(&self) -> &[Vec<f64>] {
        &self.demo
    }

    /// The demonstration's via points (regions and test targets centre on them).
    pub fn via_points(&self) -> &[ViaPoint] {
        &self.via
    }

    /// The fitted DMP.
    pub fn dmp(&self) -> &Dmp {
        &self.dmp
    }

    /// `y_ini`: the fitted DMP's weights.
    pub fn initial_action(&self) -> Vec<f64> {
        self.dmp.parameters(false)
    }

    /// The paper's exploration noise, `σ_act = 0.1 · std(y_ini)`.
    pub fn paper_sigma_act(&self) -> f64 {
        0.1 * self.dmp.std_of_weights()
    }

    /// The motion (`K + 30` samples) of the DMP with weights `omega`.
    pub fn motion(&self, omega: &[f64]) -> Result<Vec<Vec<f64>>> {
        let d = self.dmp.dim();
        let mut out = vec![0.0; self.steps * d];
        self.dmp.rollout_with(omega, false, self.steps, &mut out)?;
        Ok(out.chunks_exact(d).map(<[f64]>::to_vec).collect())
    }

    /// The demonstration's jerk over its K samples, the reference of the relative jerk.
    pub fn demo_jerk(&self) -> f64 {
        let flat: Vec<f64> = self.demo.iter().flatten().copied().collect();
        jerk_flat(&flat, self.dmp.dim())
    }

    /// The jerk of a rollout's first K samples (the motion itself, not the settling tail).
    pub fn rollout_jerk(&self) -> impl Fn(&Rollout) -> f64 + Send + Sync + 'static {
        let (k, d) = (self.demo.len(), self.dmp.dim());
        move |r: &Rollout| match &r.trajectory {
            Some(t) => jerk_flat(&t.as_slice()[..(k * d).min(t.as_slice().len())], d),
            None => f64::NAN,
        }
    }

    /// The minimum-jerk criterion (14) with selectivity `alpha` (the paper: 100).
    pub fn jerk_criterion(
        &self,
        alpha: f64,
        norm: SoftmaxNorm,
    ) -> Result<impl crate::core::Criterion + 'static> {
        Softmax::new("minimum-jerk", alpha, norm, self.rollout_jerk())
    }

    /// The task-region constraint (15): every via point of the outcome within `radius` of the
    /// demonstration's.
    pub fn region_criterion(&self, radius: f64) -> Result<impl crate::core::Criterion + 'static> {
        check::positive("region_radius", radius)?;
        let centres: Vec<f64> = self.via.iter().flat_map(|v| v.position.clone()).collect();
        let d = self.dmp.dim();
        Ok(InRegion::new("task-region", move |x: &[f64]| {
            x.len() == centres.len()
                && x.chunks_exact(d)
                    .zip(centres.chunks_exact(d))
                    .all(|(p, c)| {
                        p.iter().zip(c).map(|(a, b)| (a - b) * (a - b)).sum::<f64>()
                            <= radius * radius
                    })
        }))
    }

    /// The test targets of docs/design.md §4: per via point the demonstration's and four more
    /// [`TEST_OFFSET`] away (±x, ±y), all combinations across via points (5^V targets).
    pub fn test_set(&self) -> TestSet {
        let options: Vec<Vec<Vec<f64>>> = self
            .via
            .iter()
            .map(|v| {
                let (x, y) = (v.position[0], v.position[1]);
                let o = TEST_OFFSET;
                vec![
                    vec![x, y],
                    vec![x + o, y],
                    vec![x - o, y],
                    vec![x, y + o],
                    vec![x, y - o],
                ]
            })
            .collect();
        let mut targets: Vec<Vec<f64>> = vec![Vec::new()];
        for opts in &options {
            targets = targets
                .iter()
                .flat_map(|t| {
                    opts.iter()
                        .map(move |o| t.iter().chain(o).copied().collect::<Vec<f64>>())
                })
                .collect();
        }
        TestSet {
            name: format!("via{}x5", self.via.len()),
            targets,
            spacing: TEST_OFFSET,
            margin: 0.0,
            point_dim: Some(self.dmp.dim()),
        }
    }
}

/// Checks a requested number of via points: an integer in [1, [`MAX_VIA_POINTS`]], named
/// `via.count` in the error.
pub fn check_count(count: usize) -> Result<usize> {
    if (1..=MAX_VIA_POINTS).contains(&count) {
        Ok(count)
    } else {
        Err(crate::error::Error::setting(
            "via.count",
            count,
            format!(
                "an integer in [1, {MAX_VIA_POINTS}] (the test set has 5^V targets), or unset to \
                 take the minima more prominent than {:.0} % of the peak speed",
                100.0 * PROMINENCE_FRACTION
            ),
        ))
    }
}

impl Plant for ViaPointTask {
    fn as_any(&self) -> Option<&dyn std::any::Any> {
        Some(self)
    }
    fn action_dim(&self) -> usize {
        self.dmp.n_parameters(false)
    }

    fn outcome_dim(&self) -> usize {
        self.via.len() * self.dmp.dim()
    }

    fn rollout(&self, action: &[f64]) -> Rollout {
        let d = self.dmp.dim();
        let mut out = vec![0.0; self.steps * d];
        if self
            .dmp
            .rollout_with(action, false, self.steps, &mut out)
            .is_err()
        {
            return Rollout::outcome(vec![f64::NAN; self.outcome_dim()]);
        }
        self.finish(out)
    }

    /// In sequence, all R DMPs in one [`Dmp::rollout_batch_with`]: with 2 dimensions a
    /// rollout fills only 2 of the integrator's lanes, a batch fills them with 4 actions.
    /// The same rollouts as R calls of [`Plant::rollout`], bit for bit.
    fn rollout_batch(&self, actions: &[f64], parallel: bool) -> Result<Vec<Rollout>> {
        if parallel {
            return rollout_each(self, actions, true);
        }
        let rows = batch_rows(self.action_dim(), actions)?;
        let mut outs = vec![vec![0.0; self.steps * self.dmp.dim()]; rows];
        self.dmp
            .rollout_batch_with(actions, false, self.steps, &mut outs)?;
        Ok(outs.into_iter().map(|out| self.finish(out)).collect())
    }
}

impl ViaPointTask {
    /// The rollout of a motion `out` (`steps × D`): the outcome is its positions at the via
    /// points' steps.
    fn finish(&self, out: Vec<f64>) -> Rollout {
        let d = self.dmp.dim();
        let mut outcome = Vec::with_capacity(self.outcome_dim());
        for v in &self.via {
            outcome.extend_from_slice(&out[v.step * d..(v.step + 1) * d]);
        }
        Rollout {
            outcome,
            trajectory: Trajectory::new(d, out).ok(),
            feasible: true,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::{
        BabblingParams, Check, GaussianNoise, InverseModel, Observers, Prototypes, SkillBabbler,
        StopRule,
    };
    use crate::evaluation::Evaluator;
    use crate::learners::ElmParams;
    use crate::tasks::via_points::{Shape, builtin_demo};

    fn task(shape: Shape) -> ViaPointTask {
        let t = ViaPointTask::new(builtin_demo(shape), None, 0, &DmpParams::default()).unwrap();
        assert_eq!(t.via_points().len(), shape.via_count());
        t
    }

    #[test]
    fn outcome_is_the_motion_at_the_via_steps() {
        let t = task(Shape::S);
        let y = t.initial_action();
        let r = t.rollout(&y);
        let motion = t.motion(&y).unwrap();
        assert_eq!(r.outcome.len(), 4);
        for (i, v) in t.via_points().iter().enumerate() {
            assert_eq!(&r.outcome[2 * i..2 * i + 2], &motion[v.step][..]);
            // The fitted DMP passes near the demonstration's via points.
            let d = ((motion[v.step][0] - v.position[0]).powi(2)
                + (motion[v.step][1] - v.position[1]).powi(2))
            .sqrt();
            assert!(d < 0.05, "fitted DMP misses via point {i} by {d}");
        }
        assert_eq!(r.trajectory.as_ref().unwrap().steps(), 150 + EXTRA_STEPS);
    }

    /// The batched rollouts are those of one rollout at a time, bit for bit.
    #[test]
    fn batched_rollouts_are_single_rollouts() {
        for shape in [Shape::Arc, Shape::M] {
            let t = task(shape);
            let n = t.action_dim();
            let actions: Vec<f64> = (0..7)
                .flat_map(|r| {
                    let mut y = t.initial_action();
                    for (i, v) in y.iter_mut().enumerate() {
                        *v += 0.3 * t.dmp().std_of_weights() * ((r * n + i) as f64).sin();
                    }
                    y
                })
                .collect();
            for parallel in [false, true] {
                let batch = t.rollout_batch(&actions, parallel).unwrap();
                for (y, r) in actions.chunks_exact(n).zip(&batch) {
                    let single = t.rollout(y);
                    assert_eq!(r.outcome, single.outcome);
                    assert_eq!(
                        r.trajectory.as_ref().unwrap().as_slice(),
                        single.trajectory.as_ref().unwrap().as_slice()
                    );
                }
            }
            assert!(t.rollout_batch(&actions[1..], false).is_err());
        }
    }

    #[test]
    fn via_counts_outside_the_range_name_the_setting() {
        for bad in [0, MAX_VIA_POINTS + 1] {
            let err =
                ViaPointTask::new(builtin_demo(Shape::M), Some(bad), 0, &DmpParams::default())
                    .unwrap_err()
                    .to_string();
            assert!(err.contains(&format!("`via.count` = {bad}")), "{err}");
        }
        let err = ViaPointTask::new(builtin_demo(Shape::M), Some(4), 0, &DmpParams::default())
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("`via.count` = 4") && err.contains("only 3"),
            "{err}"
        );
        let t = ViaPointTask::new(builtin_demo(Shape::M), Some(1), 0, &DmpParams::default());
        assert_eq!(t.unwrap().via_points()[0].step, 75);
        // More prominent minima than a task takes: a demonstration that rests 7 times.
        let demo: Vec<Vec<f64>> = (0..160)
            .map(|j| {
                let s = j as f64 / 159.0;
                let t = s - (16.0 * std::f64::consts::PI * s).sin() / (16.0 * std::f64::consts::PI);
                vec![t - 1.0, 0.0]
            })
            .collect();
        assert_eq!(via_points(&demo, None, 0).unwrap().len(), 7);
        let err = ViaPointTask::new(demo, None, 0, &DmpParams::default())
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("7 prominent minima") && err.contains("`via.count`"),
            "{err}"
        );
    }

    #[test]
    fn test_targets_are_all_combinations() {
        assert_eq!(task(Shape::Arc).test_set().targets.len(), 5);
        let s = task(Shape::S).test_set();
        assert_eq!(s.targets.len(), 25);
        assert_eq!(s.point_dim, Some(2));
        assert_eq!(task(Shape::M).test_set().targets.len(), 125);
        let v = task(Shape::S).via_points()[1].position.clone();
        assert!(
            s.targets
                .iter()
                .any(|t| (t[2] - v[0] - TEST_OFFSET).abs() < 1e-12 && (t[3] - v[1]).abs() < 1e-12)
        );
    }

    #[test]
    fn region_and_jerk_criteria() {
        let t = task(Shape::Arc);
        let v = t.via_points()[0].position.clone();
        let region = t.region_criterion(0.3).unwrap();
        let inside = Rollout::outcome(vec![v[0] + 0.2, v[1] + 0.2]);
        let outside = Rollout::outcome(vec![v[0] + 0.25, v[1] + 0.25]);
        let rollouts = vec![inside, outside];
        let actions = crate::core::Rows::zeros(2, 1);
        let view = crate::core::EpisodeView {
            seed_outcome: &v,
            seed_action: &[0.0],
            targets: &actions,
            actions: &actions,
            rollouts: &rollouts,
            valid: &[true, true],
        };
        let mut w = vec![0.0; 2];
        crate::core::Criterion::weigh(&region, &view, &mut w).unwrap();
        assert_eq!(w, vec![1.0, 0.0]);
        let smooth = t.rollout(&t.initial_action());
        let mut rough_omega = t.initial_action();
        rough_omega[3] += 5.0 * t.dmp().std_of_weights();
        let rough = t.rollout(&rough_omega);
        let jerk = t.rollout_jerk();
        assert!(jerk(&rough) > jerk(&smooth));
        assert!(t.demo_jerk() > 0.0);
    }

    #[test]
    fn babbling_the_arc_reaches_sub_centimetre_errors() {
        let t = task(Shape::Arc);
        let sets = vec![t.test_set()];
        let x_dim = t.outcome_dim();
        let b = SkillBabbler::builder(
            BabblingParams::new(20, 0.075).check().unwrap(),
            ElmParams {
                input_range: 2.0,
                ..ElmParams::default()
            }
            .check()
            .unwrap(),
            Prototypes::new(x_dim, 0.1).unwrap(),
            GaussianNoise::isotropic(t.paper_sigma_act()).unwrap(),
        )
        .criterion(t.jerk_criterion(100.0, SoftmaxNorm::Max).unwrap())
        .criterion(t.region_criterion(0.3).unwrap())
        .seed(1)
        .start_on(&t, t.initial_action());
        let mut b = b.unwrap();
        let mut eval = Evaluator::new(std::sync::Arc::new(t.clone()), sets, 100).unwrap();
        let freq = eval.frequency();
        b.run(
            &t,
            &StopRule::after(300),
            &mut Observers::new().with(&mut eval, freq),
        )
        .unwrap();
        let first = eval.history().all()[0].sets[0].error.mean;
        let last = eval.latest().unwrap().sets[0].error.mean;
        assert!(
            last < 0.01 && last < first / 5.0,
            "mean via-point error {first} -> {last}"
        );
        assert!(b.model().predict(&[0.0, 0.0]).iter().all(|v| v.is_finite()));
    }
}
