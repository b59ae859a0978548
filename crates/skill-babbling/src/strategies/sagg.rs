//! SAGG-RIAC (Baranes and Oudeyer 2013): goals drawn from regions of the outcome space by
//! their competence progress, regions split as they fill.

use super::{distance, draw_proportional, from_demonstration, uniform_weighting};
use crate::core::{BabbleRng, Check, Draft, Explore, Rows, Setup, Strategy, Told};
use crate::error::{Error, Result, check};
use rand::RngExt;
use serde::{Deserialize, Serialize};

/// Settings of [`SaggRiac`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SaggRiacParams {
    /// g_max: goals a region holds before it splits in two (≥ 4; 40).
    pub max_goals: usize,
    /// ζ: the goals, newest first, over which a region's competence progress is measured
    /// (≥ 2, even; 20).
    pub window: usize,
    /// p_2: probability of a goal drawn uniformly in the whole goal space ([0, 1]; 0.2).
    pub random_fraction: f64,
    /// p_3: probability of a goal next to the worst-reached goal of a region chosen by
    /// interest ([0, 1]; 0.1); the rest (p_1 = 1 − p_2 − p_3) are uniform in such a region.
    pub low_competence_fraction: f64,
}

impl Default for SaggRiacParams {
    fn default() -> Self {
        SaggRiacParams {
            max_goals: 40,
            window: 20,
            random_fraction: 0.2,
            low_competence_fraction: 0.1,
        }
    }
}

impl Check for SaggRiacParams {
    fn check_ref(&self) -> Result<()> {
        if !(4..=1_000_000).contains(&self.max_goals) {
            return Err(Error::setting(
                "sagg-riac.max_goals",
                self.max_goals,
                "an integer in [4, 1000000]",
            ));
        }
        if self.window < 2 || !self.window.is_multiple_of(2) || self.window > 1_000_000 {
            return Err(Error::setting(
                "sagg-riac.window",
                self.window,
                "an even integer in [2, 1000000]",
            ));
        }
        check::in_range("sagg-riac.random_fraction", self.random_fraction, 0.0, 1.0)?;
        check::in_range(
            "sagg-riac.low_competence_fraction",
            self.low_competence_fraction,
            0.0,
            1.0,
        )?;
        if self.random_fraction + self.low_competence_fraction > 1.0 {
            return Err(Error::setting(
                "sagg-riac.low_competence_fraction",
                self.low_competence_fraction,
                format!(
                    "a number in [0, {}] (1 − random_fraction)",
                    1.0 - self.random_fraction
                ),
            ));
        }
        Ok(())
    }
}

/// One region of the goal space: a box with the goals drawn in it and their competences.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
struct Region {
    lower: Vec<f64>,
    upper: Vec<f64>,
    /// The goals drawn in the region, oldest first, K × M.
    goals: Rows,
    /// Their competences `−‖x − x*‖` (length K).
    competence: Vec<f64>,
}

impl Region {
    fn contains(&self, x: &[f64]) -> bool {
        x.iter()
            .zip(self.lower.iter().zip(&self.upper))
            .all(|(v, (lo, hi))| lo <= v && v <= hi)
    }
}

/// The interest of a region (Baranes and Oudeyer 2013, Eq. 4): the absolute difference of the
/// mean competence of the older and the newer half of its last ζ goals.
fn interest(competence: &[f64], window: usize) -> f64 {
    let k = competence.len().min(window) & !1;
    if k < 2 {
        return 0.0;
    }
    let recent = &competence[competence.len() - k..];
    let (old, new) = recent.split_at(k / 2);
    let mean = |c: &[f64]| c.iter().sum::<f64>() / c.len() as f64;
    (mean(new) - mean(old)).abs()
}

/// SAGG-RIAC, self-adaptive goal generation with robust intelligent adaptive curiosity
/// (Baranes and Oudeyer 2013, "Active learning of inverse models with intrinsically
/// motivated goal exploration in robots", Sect. 4).
///
/// The goal space (the task's outcome bounds) is a tree of boxes; each leaf remembers its
/// goals and their competence `−‖x − x*‖`. A goal comes, with probability p_1, uniformly from
/// a leaf drawn in proportion to its interest (the change of its competence over its last ζ
/// goals); with p_2 uniformly from the whole space; with p_3 next to the worst-reached goal of
/// a leaf drawn by interest. A leaf holding g_max goals splits in two, at the middle of the
/// dimension whose halves differ most in interest. The action is `g(x*)` plus the task's
/// exploration noise; every valid rollout is learned with weight 1.
///
/// Where it differs from the source: its low-level exploration (SSA, a local optimisation
/// toward each goal) is replaced by one perturbed inverse-model step per goal, so that the
/// benchmark compares the choice of goals with the same learner and budget; a region's
/// interest is not normalised by its volume.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SaggRiac {
    params: SaggRiacParams,
    /// The leaves of the tree (its inner nodes are not needed once split); the outcome box
    /// when the babbler starts.
    regions: Vec<Region>,
    /// The competence of a failed execution: minus the goal space's diagonal.
    worst: f64,
}

impl SaggRiac {
    /// The strategy with checked settings; its regions are made when the babbler starts.
    pub fn new(params: SaggRiacParams) -> Result<Self> {
        params.check_ref()?;
        Ok(SaggRiac {
            params,
            regions: Vec::new(),
            worst: 0.0,
        })
    }

    /// The settings.
    pub fn params(&self) -> &SaggRiacParams {
        &self.params
    }

    /// The regions' boxes, lower and upper corners (each length M).
    pub fn regions(&self) -> impl Iterator<Item = (&[f64], &[f64])> {
        self.regions
            .iter()
            .map(|r| (r.lower.as_slice(), r.upper.as_slice()))
    }

    /// A leaf drawn in proportion to its interest (uniformly while no leaf has any).
    fn pick(&self, regions: &[Region], rng: &mut BabbleRng) -> usize {
        let interests: Vec<f64> = regions
            .iter()
            .map(|r| interest(&r.competence, self.params.window))
            .collect();
        draw_proportional(&interests, rng).expect("the tree has at least its root")
    }

    /// Splits `region` in two if it is full.
    fn split(&self, region: Region) -> Vec<Region> {
        if region.competence.len() < self.params.max_goals {
            return vec![region];
        }
        let m = region.lower.len();
        let mut best: Option<(f64, usize)> = None;
        for k in 0..m {
            let mid = 0.5 * (region.lower[k] + region.upper[k]);
            let (mut left, mut right) = (Vec::new(), Vec::new());
            for (g, c) in region.goals.iter().zip(&region.competence) {
                if g[k] < mid {
                    left.push(*c);
                } else {
                    right.push(*c);
                }
            }
            let quality =
                (interest(&left, self.params.window) - interest(&right, self.params.window)).abs();
            // Ties to the widest dimension, so a region without progress halves its longest side.
            let width = region.upper[k] - region.lower[k];
            let better = match best {
                None => true,
                Some((q, b)) => {
                    quality > q || (quality == q && width > region.upper[b] - region.lower[b])
                }
            };
            if better {
                best = Some((quality, k));
            }
        }
        let k = best.map_or(0, |(_, k)| k);
        let mid = 0.5 * (region.lower[k] + region.upper[k]);
        let mut halves = [region.clone(), region];
        halves[0].upper[k] = mid;
        halves[1].lower[k] = mid;
        for (h, left) in halves.iter_mut().zip([true, false]) {
            let mut goals = Rows::with_cols(m);
            let mut competence = Vec::new();
            for (g, c) in h.goals.iter().zip(&h.competence) {
                if (g[k] < mid) == left {
                    goals.push(g);
                    competence.push(*c);
                }
            }
            h.goals = goals;
            h.competence = competence;
        }
        halves.into()
    }
}

impl Default for SaggRiac {
    fn default() -> Self {
        SaggRiac::new(SaggRiacParams::default()).expect("the defaults are valid")
    }
}

fn uniform_in(lower: &[f64], upper: &[f64], out: &mut [f64], rng: &mut BabbleRng) {
    for ((v, lo), hi) in out.iter_mut().zip(lower).zip(upper) {
        *v = lo + (hi - lo) * rng.random::<f64>();
    }
}

impl Strategy for SaggRiac {
    fn name(&self) -> &str {
        "sagg-riac"
    }

    fn start(&mut self, setup: &Setup<'_>) -> Result<()> {
        self.params.check_ref()?;
        let Some(bounds) = setup.outcome_bounds else {
            return Err(Error::setting(
                "strategy",
                "`sagg-riac`",
                "a strategy that needs no outcome bounds: this task has none to split",
            ));
        };
        let m = bounds.dim();
        self.regions = vec![Region {
            lower: bounds.lower().to_vec(),
            upper: bounds.upper().to_vec(),
            goals: Rows::with_cols(m),
            competence: Vec::new(),
        }];
        self.worst = -distance(bounds.lower(), bounds.upper());
        Ok(())
    }

    fn propose(&mut self, explore: &Explore<'_>, rng: &mut BabbleRng) -> Draft {
        let (m, n, r) = explore.sizes();
        let bounds = explore
            .outcome_bounds
            .expect("checked when the babbler started");
        let regions = &self.regions;
        let mut targets = Rows::zeros(r, m);
        let (p2, p3) = (
            self.params.random_fraction,
            self.params.low_competence_fraction,
        );
        for i in 0..r {
            let u = rng.random::<f64>();
            let goal = targets.row_mut(i);
            if u < p2 {
                uniform_in(bounds.lower(), bounds.upper(), goal, rng);
                continue;
            }
            let region = &regions[self.pick(regions, rng)];
            let worst = region
                .competence
                .iter()
                .enumerate()
                .min_by(|a, b| a.1.total_cmp(b.1))
                .map(|(j, _)| j);
            match worst.filter(|_| u < p2 + p3) {
                Some(j) => {
                    // Next to the worst-reached goal: within a tenth of the region's size.
                    for (k, v) in goal.iter_mut().enumerate() {
                        let w = 0.1 * (region.upper[k] - region.lower[k]);
                        let c = region.goals.row(j)[k] + w * (2.0 * rng.random::<f64>() - 1.0);
                        *v = c.clamp(region.lower[k], region.upper[k]);
                    }
                }
                None => uniform_in(&region.lower, &region.upper, goal, rng),
            }
        }
        let mut actions = Rows::zeros(r, n);
        explore
            .model
            .predict_rows_into(targets.as_slice(), actions.as_mut_slice());
        for i in 0..r {
            explore.noise.perturb(actions.row_mut(i), rng);
        }
        from_demonstration(explore, targets, actions)
    }

    uniform_weighting!();

    fn check_state(&self, _n: usize, m: usize) -> Result<()> {
        super::state_fits("sagg-riac", &[(usize::from(self.regions.is_empty()), 0)])?;
        for r in &self.regions {
            super::state_fits(
                "sagg-riac",
                &[
                    (r.lower.len(), m),
                    (r.upper.len(), m),
                    (r.goals.cols(), m),
                    (r.goals.rows(), r.competence.len()),
                ],
            )?;
        }
        Ok(())
    }

    fn observe(&mut self, told: &Told<'_>) {
        let view = told.view;
        for i in 0..view.len() {
            let goal = view.targets.row(i);
            // A failed execution reached nothing: the worst competence the goal space allows.
            let c = if view.valid[i] {
                -distance(&view.rollouts[i].outcome, goal)
            } else {
                self.worst
            };
            if let Some(region) = self.regions.iter_mut().find(|r| r.contains(goal)) {
                region.goals.push(goal);
                region.competence.push(c);
            }
        }
        let regions = std::mem::take(&mut self.regions);
        self.regions = regions.into_iter().flat_map(|r| self.split(r)).collect();
    }
}
