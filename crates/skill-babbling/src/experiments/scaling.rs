//! `skill-babbling scaling`: the study of Sect. 4.3 — episodes until the median reaching error
//! drops below 5 cm and until the workspace model covers 80 % of the workspace, against the
//! number of joints, for each learner, with a linear fit.

use super::config::Config;
use super::files::{write_atomic, write_json};
use super::trials::{self, PlannedRun, Spread, TrialsOptions, TrialsPlan};
use crate::error::{Error, Result};
use crate::evaluation::Evaluation;
use crate::learners::LearnerKind;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The median reaching error (primary test set) below which a trial counts as accurate.
pub const ERROR_THRESHOLD: f64 = 0.05;
/// The workspace-model coverage above which a trial counts as covering the workspace.
pub const COVERAGE_THRESHOLD: f64 = 0.8;

/// A least-squares line `y = intercept + slope · x` and its coefficient of determination.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LinearFit {
    /// Slope (episodes per joint).
    pub slope: f64,
    /// Intercept.
    pub intercept: f64,
    /// R² of the fit.
    pub r2: f64,
}

/// The least-squares line through `(x, y)`; `None` for fewer than two distinct x.
pub fn linear_fit(points: &[(f64, f64)]) -> Option<LinearFit> {
    let n = points.len() as f64;
    let mx = points.iter().map(|p| p.0).sum::<f64>() / n;
    let my = points.iter().map(|p| p.1).sum::<f64>() / n;
    let sxx: f64 = points.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let sxy: f64 = points.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let syy: f64 = points.iter().map(|p| (p.1 - my).powi(2)).sum();
    if points.len() < 2 || sxx <= 0.0 {
        return None;
    }
    let slope = sxy / sxx;
    let intercept = my - slope * mx;
    let sse: f64 = points
        .iter()
        .map(|p| (p.1 - intercept - slope * p.0).powi(2))
        .sum();
    let r2 = if syy > 0.0 { 1.0 - sse / syy } else { 1.0 };
    Some(LinearFit {
        slope,
        intercept,
        r2,
    })
}

/// Episodes to one threshold at one number of joints, over the trials.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Threshold {
    /// Per trial: the first evaluated episode past the threshold (`None`: not within the budget).
    pub per_trial: Vec<Option<u64>>,
    /// Median and quartiles over the trials that got there (`None` if fewer than half did).
    pub episodes: Option<Spread>,
}

impl Threshold {
    fn of(per_trial: Vec<Option<u64>>) -> Threshold {
        let reached: Vec<f64> = per_trial.iter().flatten().map(|&e| e as f64).collect();
        // A median over trials exists only if most trials got there.
        let episodes = (2 * reached.len() > per_trial.len()).then(|| Spread::of(&reached));
        Threshold {
            per_trial,
            episodes,
        }
    }
}

/// One number of joints for one learner.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct DofResult {
    /// Number of joints.
    pub dof: usize,
    /// Episodes until the median error on the primary set is below [`ERROR_THRESHOLD`].
    pub error_below: Threshold,
    /// Episodes until the workspace-model coverage exceeds [`COVERAGE_THRESHOLD`].
    pub coverage_above: Threshold,
    /// The trials' folder.
    pub dir: PathBuf,
}

/// All numbers of joints for one learner, with the linear fits of the medians.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct LearnerScaling {
    /// The learner.
    pub learner: String,
    /// One entry per number of joints.
    pub dofs: Vec<DofResult>,
    /// Fit of the median episodes to the error threshold against the joints.
    pub error_fit: Option<LinearFit>,
    /// Fit of the median episodes to the coverage threshold against the joints.
    pub coverage_fit: Option<LinearFit>,
}

/// `scaling.json`.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Scaling {
    /// Error threshold in metres.
    pub error_threshold: f64,
    /// Coverage threshold.
    pub coverage_threshold: f64,
    /// Episode budget of each trial.
    pub episodes: u64,
    /// Trials per point.
    pub trials: usize,
    /// One entry per learner.
    pub learners: Vec<LearnerScaling>,
}

/// The scaling study as a plan: the trials of every learner and number of joints, each a
/// [`TrialsPlan`] in `out/<learner>/dof<N>`, and what to write once they are done.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ScalingPlan {
    /// The study's folder.
    pub out: PathBuf,
    /// Episode budget of each trial.
    pub episodes: u64,
    /// Trials per point.
    pub trials: usize,
    /// One group of trials per learner and number of joints, learner by learner.
    pub groups: Vec<ScalingGroup>,
}

/// The trials of one learner at one number of joints.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ScalingGroup {
    /// The learner.
    pub learner: LearnerKind,
    /// The number of joints.
    pub dof: usize,
    /// Its trials.
    pub trials: TrialsPlan,
}

impl ScalingPlan {
    /// Plans the study. `base` holds the settings as the user gave them (not resolved), so
    /// that σ_act follows each number of joints unless the user set it.
    pub fn new(
        base: &Config,
        dofs: &[usize],
        learners: &[LearnerKind],
        trials: usize,
        out: &Path,
    ) -> Result<ScalingPlan> {
        if dofs.is_empty() || learners.is_empty() {
            return Err(Error::Config(
                "the scaling study needs at least one --dof and one --learner".into(),
            ));
        }
        let mut groups = Vec::new();
        for &learner in learners {
            for &dof in dofs {
                // The study varies the task's `dof` setting: any task that has one (the
                // planar arm of Sect. 4.3) can be scaled.
                let mut config = Config {
                    learner,
                    ..base.clone()
                };
                config.set_task_setting("dof", toml::Value::Integer(dof as i64))?;
                let config = config.resolve()?;
                let dir = out.join(learner.name()).join(format!("dof{dof}"));
                groups.push(ScalingGroup {
                    learner,
                    dof,
                    trials: TrialsPlan::new(&config, trials, &dir)?,
                });
            }
        }
        Ok(ScalingPlan {
            out: out.to_path_buf(),
            episodes: base.episodes,
            trials,
            groups,
        })
    }

    /// Every run of the study, group by group.
    pub fn runs(&self) -> impl Iterator<Item = &PlannedRun> {
        self.groups.iter().flat_map(|g| g.trials.runs.iter())
    }

    /// The thresholds and fits of the finished trials, written to `scaling.json` and `.csv`
    /// (with each group's `aggregate.json`).
    pub fn finish(&self) -> Result<Scaling> {
        let mut out: Vec<LearnerScaling> = Vec::new();
        for g in &self.groups {
            g.trials.finish()?;
            let row = thresholds(&g.trials.out, g.dof, self.trials)?;
            match out.last_mut() {
                Some(l) if l.learner == g.learner.name() => l.dofs.push(row),
                _ => out.push(LearnerScaling {
                    learner: g.learner.name().into(),
                    error_fit: None,
                    coverage_fit: None,
                    dofs: vec![row],
                }),
            }
        }
        for l in &mut out {
            let fit = |f: &dyn Fn(&DofResult) -> Option<f64>| {
                let pts: Vec<(f64, f64)> = l
                    .dofs
                    .iter()
                    .filter_map(|r| f(r).map(|y| (r.dof as f64, y)))
                    .collect();
                linear_fit(&pts)
            };
            l.error_fit = fit(&|r| r.error_below.episodes.map(|s| s.median));
            l.coverage_fit = fit(&|r| r.coverage_above.episodes.map(|s| s.median));
        }
        let scaling = Scaling {
            error_threshold: ERROR_THRESHOLD,
            coverage_threshold: COVERAGE_THRESHOLD,
            episodes: self.episodes,
            trials: self.trials,
            learners: out,
        };
        write_json(&self.out.join("scaling.json"), &scaling)?;
        write_atomic(
            &self.out.join("scaling.csv"),
            scaling_csv(&scaling).as_bytes(),
        )?;
        Ok(scaling)
    }
}

/// Runs the study: trials of the planar arm for every learner and number of joints.
///
/// `base` holds the settings as the user gave them (not resolved), so that σ_act follows each
/// number of joints unless the user set it.
pub fn run_scaling(
    base: &Config,
    dofs: &[usize],
    learners: &[LearnerKind],
    opts: &TrialsOptions,
) -> Result<Scaling> {
    let plan = ScalingPlan::new(base, dofs, learners, opts.trials, &opts.out)?;
    let _lock = super::files::claim(&opts.out, opts.force && !opts.resume)?;
    let groups: Vec<&TrialsPlan> = plan.groups.iter().map(|g| &g.trials).collect();
    trials::run_plans(&groups, opts)?;
    if opts.monitor.as_ref().is_some_and(|m| m.stop_requested()) {
        return Err(Error::Config(
            "stopped by the user; continue with --resume".into(),
        ));
    }
    plan.finish()
}

/// The thresholds of the trials in `dir` (folders `trial-01` …).
fn thresholds(dir: &Path, dof: usize, trials: usize) -> Result<DofResult> {
    let runs: Vec<PathBuf> = (0..trials)
        .map(|i| dir.join(format!("trial-{:02}", i + 1)))
        .collect();
    Ok(DofResult {
        dof,
        error_below: episodes_until(&runs, |e| {
            e.sets
                .first()
                .is_some_and(|s| s.error.median < ERROR_THRESHOLD)
        })?,
        coverage_above: episodes_until(&runs, |e| {
            e.workspace_coverage.is_some_and(|c| c > COVERAGE_THRESHOLD)
        })?,
        dir: dir.to_path_buf(),
    })
}

/// For each run folder in `runs`, the first evaluated episode at which `reached` holds, and
/// their spread.
pub fn episodes_until(
    runs: &[PathBuf],
    reached: impl Fn(&Evaluation) -> bool,
) -> Result<Threshold> {
    per_run(runs, |evals| evals.iter().find(|(e, _)| reached(e)))
}

/// For each run folder in `runs`, the first evaluated episode from which on `reached` holds at
/// every later evaluation too (`None` if the last evaluation fails it), and their spread: for
/// a share that may drop again after it first reached its goal.
pub fn episodes_until_settled(
    runs: &[PathBuf],
    reached: impl Fn(&Evaluation) -> bool,
) -> Result<Threshold> {
    per_run(runs, |evals| {
        match evals.iter().rposition(|(e, _)| !reached(e)) {
            None => evals.first(),
            Some(i) => evals.get(i + 1),
        }
    })
}

/// The episode of the evaluation that `pick` chooses in each run folder's log, and their spread.
fn per_run(
    runs: &[PathBuf],
    pick: impl Fn(&[(Evaluation, usize)]) -> Option<&(Evaluation, usize)>,
) -> Result<Threshold> {
    let per_trial = runs
        .iter()
        .map(|dir| Ok(pick(&trials::evaluations(dir)?).map(|(e, _)| e.episode)))
        .collect::<Result<Vec<_>>>()?;
    Ok(Threshold::of(per_trial))
}

fn scaling_csv(s: &Scaling) -> String {
    let mut out = String::from("learner,dof,measure,median,p25,p75,trials_reached\n");
    for l in &s.learners {
        for r in &l.dofs {
            for (name, t) in [
                ("error_below", &r.error_below),
                ("coverage_above", &r.coverage_above),
            ] {
                let reached = t.per_trial.iter().flatten().count();
                let (m, a, b) = t
                    .episodes
                    .map_or((f64::NAN, f64::NAN, f64::NAN), |e| (e.median, e.p25, e.p75));
                out.push_str(&format!(
                    "{},{},{name},{m},{a},{b},{reached}\n",
                    l.learner, r.dof
                ));
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn linear_fit_of_a_line_and_of_noise() {
        let f = linear_fit(&[(10.0, 25.0), (20.0, 45.0), (30.0, 65.0)]).unwrap();
        assert!(
            (f.slope - 2.0).abs() < 1e-12
                && (f.intercept - 5.0).abs() < 1e-12
                && (f.r2 - 1.0).abs() < 1e-12
        );
        let g = linear_fit(&[(1.0, 1.0), (2.0, 3.0), (3.0, 2.0)]).unwrap();
        assert!(
            (g.slope - 0.5).abs() < 1e-12 && (g.r2 - 0.25).abs() < 1e-12,
            "{g:?}"
        );
        assert!(linear_fit(&[(1.0, 1.0)]).is_none());
        assert!(linear_fit(&[(1.0, 1.0), (1.0, 2.0)]).is_none());
    }

    #[test]
    fn thresholds_need_most_trials() {
        let t = Threshold::of(vec![Some(10), Some(30), None]);
        assert_eq!(t.episodes.unwrap().median, 20.0);
        assert!(Threshold::of(vec![Some(10), None, None]).episodes.is_none());
    }
}
