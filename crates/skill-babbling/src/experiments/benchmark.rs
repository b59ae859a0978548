//! `skill-babbling benchmark`: the exploration strategies on one versioned suite of tasks,
//! with the same learners and the same budget counted in plant rollouts (robot executions).
//!
//! The suite is what the registered tasks offer ([`Task::suite`](crate::tasks::Task::suite)):
//! the planar arms of 2-100 joints in their variants, the paper's 10-joint arm, the via
//! points, bin picking and any task a user registers. Each task × strategy × learner is a
//! [`TrialsPlan`] in `out/<task>/<strategy>/<learner>`, so that the benchmark resumes like
//! `trials`; [`BenchmarkPlan::finish`] reads the trials' logs into `benchmark.json` and a
//! Markdown table (the command line adds the HTML page with the learning curves).

use super::config::{Config, default_probes};
use super::files::{claim, read_json, write_atomic, write_json};
use super::run::Summary;
use super::trials::{self, PlannedRun, Spread, TrialsOptions, TrialsPlan};
use crate::core::StopReason;
use crate::error::{Error, Result};
use crate::evaluation::Evaluation;
use crate::evaluation::metrics::percentile;
use crate::learners::LearnerKind;
use crate::strategies::StrategyKind;
use crate::tasks::{DEFAULT_THRESHOLDS, registry};
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The version of the suite: raised whenever its tasks, budget or measures change, so that
/// results of different versions are never put side by side.
pub const SUITE_VERSION: u32 = 1;
/// Plant rollouts per trial of the full suite: "a few thousand", where the sources report
/// their baselines learning a 20-joint arm.
pub const BUDGET: u64 = 5000;
/// Trials per cell of the full suite.
pub const TRIALS: usize = 10;
/// Plant rollouts per trial of `--quick`.
pub const QUICK_BUDGET: u64 = 400;
/// Trials per cell of `--quick`.
pub const QUICK_TRIALS: usize = 2;
/// Evaluations per trial (about): the resolution of the rollouts to a threshold.
pub const CURVE_POINTS: u64 = 50;
/// The most rollouts a trial may be given.
pub const MAX_BUDGET: u64 = 100_000_000;

/// What to benchmark: the suite (or part of it), its budget and trials.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct BenchmarkOptions {
    /// The small suite that checks the pipeline in seconds.
    pub quick: bool,
    /// Plant rollouts per trial (default [`BUDGET`], quick [`QUICK_BUDGET`]).
    pub budget: Option<u64>,
    /// Trials per cell (default [`TRIALS`], quick [`QUICK_TRIALS`]).
    pub trials: Option<usize>,
    /// Seed of the first trial (default 1); trial k has seed + k.
    pub seed: Option<u64>,
    /// The strategies (default: all).
    pub strategies: Vec<StrategyKind>,
    /// The learners (default: each task's preset learner).
    pub learners: Vec<LearnerKind>,
    /// The suite's tasks by id (default: all).
    pub tasks: Vec<String>,
    /// Settings over every cell's preset, as a settings file's TOML text: a strategy's section
    /// (`[adaptive-noise]`), a learner's (`[elm]`), or a task's key where only that task is
    /// benchmarked. The budget, the evaluations and the seeds stay the benchmark's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub settings: Option<String>,
}

/// One cell of the benchmark: a task with one strategy and one learner.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlannedCell {
    /// The strategy's name.
    pub strategy: String,
    /// The learner's name.
    pub learner: String,
    /// Why the strategy does not apply to the task (then it has no trials).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub inapplicable: Option<String>,
    /// Its trials, where it applies.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub trials: Option<TrialsPlan>,
}

/// One task of the suite with its cells.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlannedTask {
    /// The suite's id of the task (e.g. `arm20-symmetric-noise2cm-front`).
    pub id: String,
    /// The registered task it is a variant of.
    pub experiment: String,
    /// The task settings the suite fixes, as TOML text.
    pub settings: String,
    /// Calibration probes per prototype.
    #[serde(default = "default_probes")]
    pub probes: usize,
    /// Coarse and fine thresholds on the median error, outcome unit.
    pub thresholds: [f64; 2],
    /// R, plant rollouts per episode (the same for every strategy).
    pub rollouts_per_episode: usize,
    /// Its cells, strategy by strategy.
    pub cells: Vec<PlannedCell>,
}

/// The benchmark as a plan, saved as `benchmark-plan.json` so that a resume runs the same.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BenchmarkPlan {
    /// [`SUITE_VERSION`] of the library that planned it.
    pub suite_version: u32,
    /// Whether it is the quick suite.
    pub quick: bool,
    /// Plant rollouts per trial.
    pub budget: u64,
    /// Trials per cell.
    pub trials: usize,
    /// Seed of the first trial.
    pub seed: u64,
    /// The folder.
    pub out: PathBuf,
    /// The tasks.
    pub tasks: Vec<PlannedTask>,
}

/// Rollouts until a threshold, over the trials of a cell.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RolloutsTo {
    /// The threshold on the median error (outcome unit).
    pub threshold: f64,
    /// Per trial: the rollouts at the first evaluation below it (`None`: not within the budget).
    pub per_trial: Vec<Option<u64>>,
    /// The median over the trials, a trial that never got there counting as infinitely many
    /// rollouts (`None`: half of them or more never did).
    pub median: Option<f64>,
}

impl RolloutsTo {
    fn of(threshold: f64, per_trial: Vec<Option<u64>>) -> RolloutsTo {
        let mut v: Vec<f64> = per_trial
            .iter()
            .map(|r| r.map_or(f64::INFINITY, |r| r as f64))
            .collect();
        v.sort_by(f64::total_cmp);
        let m = percentile(&v, 0.5);
        RolloutsTo {
            threshold,
            per_trial,
            median: m.is_finite().then_some(m),
        }
    }

    /// Trials that got below the threshold.
    pub fn reached(&self) -> usize {
        self.per_trial.iter().flatten().count()
    }
}

/// One point of a cell's learning curve: the median error over the trials.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct CurvePoint {
    /// Plant rollouts executed.
    pub rollouts: u64,
    /// The median error on the primary test set: its median and quartiles over the trials.
    pub error: Spread,
}

/// What a cell measured.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CellResult {
    /// Trials measured.
    pub trials: usize,
    /// The trials whose learner broke down (diverged, or learned nothing), if any.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub failures: Vec<Failure>,
    /// Rollouts to the coarse and the fine threshold.
    pub rollouts_to: Vec<RolloutsTo>,
    /// The final evaluation's median error, over the trials (outcome unit).
    pub final_median: Spread,
    /// The final evaluation's mean error, over the trials.
    pub final_mean: Spread,
    /// The final evaluation's 90th-percentile error, over the trials.
    pub final_p90: Spread,
    /// The lowest median error any evaluation of the trial saw, over the trials: above
    /// `final_median`, more babbling made the skill worse (`keep_best` keeps it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub best_median: Option<Spread>,
    /// The final coverage of the primary test set (2-D tasks), or else of the workspace
    /// model, over the trials, where measured.
    pub coverage: Option<Spread>,
    /// How well the skill's expected error ranks the primary test set's targets as their
    /// measured errors do (Spearman's ρ of the final evaluation), over the trials that
    /// measured it (none without probes).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub calibration: Option<Spread>,
    /// Algorithm time per rollout (the babbler's, the plant's excluded), µs, median over the
    /// trials that did not fail (`None` if all did).
    pub algorithm_us_per_rollout: Option<f64>,
    /// The plant's time per rollout, µs, median over the trials that did not fail.
    pub plant_us_per_rollout: Option<f64>,
    /// The learning curve.
    pub curve: Vec<CurvePoint>,
}

/// One cell's row of `benchmark.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Cell {
    /// The strategy's name.
    pub strategy: String,
    /// The learner's name.
    pub learner: String,
    /// Why the strategy does not apply, if it does not.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub inapplicable: Option<String>,
    /// What it measured, where it applies.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub result: Option<CellResult>,
}

/// One task's part of `benchmark.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TaskResult {
    /// The suite's id of the task.
    pub id: String,
    /// The registered task.
    pub experiment: String,
    /// The task settings the suite fixes, as TOML text.
    pub settings: String,
    /// Calibration probes per prototype.
    #[serde(default = "default_probes")]
    pub probes: usize,
    /// The primary test set's name.
    pub test_set: String,
    /// Coarse and fine thresholds, outcome unit.
    pub thresholds: [f64; 2],
    /// Its cells.
    pub cells: Vec<Cell>,
    /// The best cell (`strategy/learner`): fewest rollouts to the fine threshold, then to the
    /// coarse one, then the lowest final median error.
    pub best: Option<String>,
    /// One line naming the best strategy and by how much.
    pub verdict: String,
}

/// `benchmark.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Benchmark {
    /// The suite's version.
    pub suite_version: u32,
    /// The library's version.
    pub library_version: String,
    /// Whether it is the quick suite.
    pub quick: bool,
    /// Plant rollouts per trial.
    pub budget: u64,
    /// Trials per cell.
    pub trials: usize,
    /// Seed of the first trial.
    pub seed: u64,
    /// One entry per task.
    pub tasks: Vec<TaskResult>,
}

/// The file a benchmark's plan is saved in.
pub const PLAN_FILE: &str = "benchmark-plan.json";

impl BenchmarkPlan {
    /// Plans the benchmark of `options` in `out`, every setting checked.
    pub fn new(options: &BenchmarkOptions, out: &Path) -> Result<BenchmarkPlan> {
        let quick = options.quick;
        let budget = options
            .budget
            .unwrap_or(if quick { QUICK_BUDGET } else { BUDGET });
        if !(1..=MAX_BUDGET).contains(&budget) {
            return Err(Error::setting(
                "budget",
                budget,
                format!("an integer in [1, {MAX_BUDGET}] (plant rollouts per trial)"),
            ));
        }
        let trials = options
            .trials
            .unwrap_or(if quick { QUICK_TRIALS } else { TRIALS });
        let seed = options.seed.unwrap_or(1);
        let strategies: Vec<StrategyKind> = if options.strategies.is_empty() {
            StrategyKind::ALL.to_vec()
        } else {
            options.strategies.clone()
        };
        let mut suite = Vec::new();
        for task in registry().all() {
            for entry in task.suite(quick) {
                suite.push((task.clone(), entry));
            }
        }
        for id in &options.tasks {
            if !suite.iter().any(|(_, e)| &e.id == id) {
                let ids: Vec<&str> = suite.iter().map(|(_, e)| e.id.as_str()).collect();
                return Err(Error::setting(
                    "tasks",
                    format!("`{id}`"),
                    format!("ids of the suite: {}", ids.join(", ")),
                ));
            }
        }
        let mut tasks = Vec::new();
        for (task, entry) in suite {
            if !options.tasks.is_empty() && !options.tasks.contains(&entry.id) {
                continue;
            }
            let mut base = match &options.settings {
                None => Config::preset(task.name())?,
                Some(text) => Config::from_toml(task.name(), text)
                    .map_err(|e| Error::Config(format!("benchmark settings: {e}")))?,
            };
            for (k, v) in &entry.settings {
                base.task.insert(k.clone(), v.clone());
            }
            let own_probes = options.settings.as_deref().is_some_and(|text| {
                text.parse::<toml::Table>()
                    .is_ok_and(|t| t.contains_key("probes"))
            });
            if let Some(p) = entry.probes.filter(|_| !own_probes) {
                base.probes = p;
            }
            base.seed = seed;
            let r = base.rollouts as u64;
            base.episodes = budget.div_ceil(r);
            base.eval_every = (budget / CURVE_POINTS / r).max(1);
            // The figures' snapshots of a preset are not the benchmark's business.
            base.snapshots.clear();
            let resolved = base.clone().resolve()?;
            let plant = task.plant(&resolved.task)?;
            let thresholds = task.thresholds(&resolved.task)?;
            let learners = if options.learners.is_empty() {
                vec![resolved.learner]
            } else {
                options.learners.clone()
            };
            let mut cells = Vec::new();
            for &strategy in &strategies {
                for &learner in &learners {
                    let mut cell = PlannedCell {
                        strategy: strategy.name().into(),
                        learner: learner.name().into(),
                        inapplicable: strategy
                            .inapplicable(&resolved.strategy_settings(), &*plant)
                            .map(String::from),
                        trials: None,
                    };
                    if cell.inapplicable.is_none() {
                        let config = Config {
                            strategy,
                            learner,
                            ..base.clone()
                        }
                        .resolve()?;
                        let dir = out
                            .join(&entry.id)
                            .join(strategy.name())
                            .join(learner.name());
                        cell.trials = Some(TrialsPlan::new(&config, trials, &dir)?);
                    }
                    cells.push(cell);
                }
            }
            tasks.push(PlannedTask {
                id: entry.id,
                experiment: task.name().into(),
                settings: toml::to_string(&entry.settings)
                    .map_err(|e| Error::Config(format!("cannot write settings: {e}")))?,
                probes: base.probes,
                thresholds,
                rollouts_per_episode: resolved.rollouts,
                cells,
            });
        }
        if tasks.is_empty() {
            return Err(Error::Config("the benchmark suite holds no task".into()));
        }
        Ok(BenchmarkPlan {
            suite_version: SUITE_VERSION,
            quick,
            budget,
            trials,
            seed,
            out: out.to_path_buf(),
            tasks,
        })
    }

    /// The plan saved in `out` by an earlier call of [`run_benchmark`], for a resume; a
    /// folder moved since is the plan's folder now.
    pub fn load(out: &Path) -> Result<BenchmarkPlan> {
        let mut plan: BenchmarkPlan = read_json(&out.join(PLAN_FILE), "benchmark plan")?;
        if plan.out != out {
            let old = plan.out.clone();
            let moved = |p: &mut PathBuf| {
                if let Ok(rest) = p.strip_prefix(&old) {
                    *p = out.join(rest);
                }
            };
            for g in plan
                .tasks
                .iter_mut()
                .flat_map(|t| t.cells.iter_mut().filter_map(|c| c.trials.as_mut()))
            {
                moved(&mut g.out);
                g.runs.iter_mut().for_each(|r| moved(&mut r.dir));
            }
            plan.out = out.to_path_buf();
        }
        if plan.suite_version != SUITE_VERSION {
            return Err(Error::file(
                out.join(PLAN_FILE),
                "benchmark plan",
                format!(
                    "it is of suite version {}, this library's is {SUITE_VERSION}: start over \
                     in another folder",
                    plan.suite_version
                ),
            ));
        }
        Ok(plan)
    }

    /// Every cell's trials.
    pub fn groups(&self) -> impl Iterator<Item = &TrialsPlan> {
        self.tasks
            .iter()
            .flat_map(|t| t.cells.iter().filter_map(|c| c.trials.as_ref()))
    }

    /// Every run of the benchmark.
    pub fn runs(&self) -> impl Iterator<Item = &PlannedRun> {
        self.groups().flat_map(|g| g.runs.iter())
    }

    /// Episodes of all runs together (for a progress bar).
    pub fn total_episodes(&self) -> u64 {
        self.tasks
            .iter()
            .map(|t| {
                let runs: u64 = t
                    .cells
                    .iter()
                    .filter_map(|c| c.trials.as_ref())
                    .map(|g| g.runs.len() as u64)
                    .sum();
                runs * self.budget.div_ceil(t.rollouts_per_episode as u64)
            })
            .sum()
    }

    /// The measures of the finished trials, written to `benchmark.json` and `benchmark.md`
    /// (with each cell's `aggregate.json`).
    pub fn finish(&self) -> Result<Benchmark> {
        let mut tasks = Vec::new();
        for t in &self.tasks {
            let mut cells = Vec::new();
            let mut test_set = String::new();
            for c in &t.cells {
                let result = match &c.trials {
                    Some(g) => {
                        g.finish()?;
                        let (result, set) = measure(g, t)?;
                        if test_set.is_empty() {
                            test_set = set;
                        }
                        Some(result)
                    }
                    None => None,
                };
                cells.push(Cell {
                    strategy: c.strategy.clone(),
                    learner: c.learner.clone(),
                    inapplicable: c.inapplicable.clone(),
                    result,
                });
            }
            let (best, verdict) = verdict(&cells, t.thresholds);
            tasks.push(TaskResult {
                id: t.id.clone(),
                experiment: t.experiment.clone(),
                settings: t.settings.clone(),
                probes: t.probes,
                test_set,
                thresholds: t.thresholds,
                cells,
                best,
                verdict,
            });
        }
        let b = Benchmark {
            suite_version: self.suite_version,
            library_version: env!("CARGO_PKG_VERSION").into(),
            quick: self.quick,
            budget: self.budget,
            trials: self.trials,
            seed: self.seed,
            tasks,
        };
        write_json(&self.out.join("benchmark.json"), &b)?;
        write_atomic(&self.out.join("benchmark.md"), markdown(&b).as_bytes())?;
        Ok(b)
    }
}

/// The file a benchmark trial whose learner broke down leaves in its folder.
pub const FAILURE_FILE: &str = "failed.json";

/// Why and when a benchmark trial failed (its learner diverged, or learned nothing).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Failure {
    /// The episode it failed in; its evaluations before it stand, every later one counts as
    /// an infinite error.
    pub episode: u64,
    /// The error, as the run reported it.
    pub reason: String,
}

/// Whether the run in `dir` has ended, or failed (a resume leaves it alone). A run
/// interrupted after its last episode has not: it measures its skill when it ends.
fn finished(dir: &Path) -> bool {
    let path = dir.join("summary.json");
    dir.join(FAILURE_FILE).exists()
        || path.exists()
            && read_json::<Summary>(&path, "run summary")
                .is_ok_and(|s| s.stop_reason != StopReason::Observer)
}

/// Runs (or, with `opts.resume`, continues) the benchmark of `plan` in `plan.out` on
/// `opts.jobs` threads, and writes its results. Each finished trial keeps its log and summary
/// only (not its models). `opts.trials` and `opts.out` are ignored (the
/// plan has them). Stopped through the monitor, it returns [`Error::Cancelled`] and a resume
/// continues.
pub fn run_benchmark(plan: &BenchmarkPlan, opts: &TrialsOptions) -> Result<Benchmark> {
    if !(1..=trials::MAX_THREADS).contains(&opts.jobs) {
        return Err(Error::setting(
            "jobs",
            opts.jobs,
            format!("an integer in [1, {}]", trials::MAX_THREADS),
        ));
    }
    let _lock = claim(&plan.out, opts.force && !opts.resume)?;
    if opts.resume {
        let saved = BenchmarkPlan::load(&plan.out)?;
        if &saved != plan {
            return Err(Error::Config(format!(
                "cannot resume: the benchmark in {} was planned with other settings; \
                 resume it with its own (`--resume` alone) or start over with --force",
                plan.out.display()
            )));
        }
    } else {
        if !opts.force && plan.out.join(PLAN_FILE).exists() {
            return Err(Error::Config(format!(
                "{} already holds a benchmark: continue it with `--resume`, or overwrite it with \
                 `--force`",
                plan.out.display()
            )));
        }
        write_json(&plan.out.join(PLAN_FILE), plan)?;
    }
    // Finished trials are left alone on a resume: resuming them would only build their tasks
    // again to evaluate the same models.
    let pending: Vec<TrialsPlan> = plan
        .groups()
        .map(|g| TrialsPlan {
            runs: g
                .runs
                .iter()
                .filter(|r| !(opts.resume && finished(&r.dir)))
                .cloned()
                .collect(),
            ..g.clone()
        })
        .collect();
    let refs: Vec<&TrialsPlan> = pending.iter().filter(|p| !p.runs.is_empty()).collect();
    // A finished trial keeps its log and summary, all the benchmark reads: its models (the
    // checkpoint and the skill, megabytes each for the large arms) would fill gigabytes over
    // the suite's thousands of trials. A trial whose learner broke down is a result of its
    // method: it is recorded as failed from that episode on, and not run again on a resume.
    trials::run_plans_each(&refs, opts, |r, result| {
        match result {
            Ok(summary) if summary.stop_reason == StopReason::Observer => return Ok(()),
            Ok(_) => {}
            Err(e @ (Error::Diverged { .. } | Error::NothingLearned { .. })) => {
                let failure = Failure {
                    episode: match e {
                        Error::Diverged { episode } => episode,
                        _ => trials::evaluations(&r.dir)
                            .ok()
                            .and_then(|l| l.last().map(|(e, _)| e.episode))
                            .unwrap_or(0),
                    },
                    reason: e.to_string(),
                };
                write_json(&r.dir.join(FAILURE_FILE), &failure)?;
            }
            Err(Error::Cancelled { .. }) => return Ok(()),
            Err(e) => return Err(r.error(e)),
        }
        for name in ["checkpoint.json", "skill.json", "skill-best.json"] {
            let path = r.dir.join(name);
            if path.exists() {
                std::fs::remove_file(&path).map_err(|e| Error::io("cannot remove", &path, e))?;
            }
        }
        Ok(())
    })?;
    if opts.monitor.as_ref().is_some_and(|m| m.stop_requested()) {
        return Err(Error::Cancelled {
            during: "the benchmark".into(),
        });
    }
    plan.finish()
}

/// The measures of one cell's trials, and the name of its primary test set. A failed trial's
/// evaluations stand up to its failure; every later one, and its final one, count as an
/// infinite error and no coverage.
fn measure(g: &TrialsPlan, t: &PlannedTask) -> Result<(CellResult, String)> {
    let r = t.rollouts_per_episode as u64;
    let mut logs = Vec::new();
    let mut summaries = Vec::new();
    let mut failures = Vec::new();
    for run in &g.runs {
        logs.push(trials::evaluations(&run.dir)?);
        let failed = run.dir.join(FAILURE_FILE);
        if failed.exists() {
            failures.push(Some(read_json::<Failure>(&failed, "failed trial")?));
        } else {
            failures.push(None);
            summaries.push(read_json::<Summary>(
                &run.dir.join("summary.json"),
                "run summary",
            )?);
        }
    }
    let primary = |e: &Evaluation| e.sets.first().map(|s| s.error);
    let set = logs
        .iter()
        .flat_map(|l| l.first())
        .find_map(|(e, _)| e.sets.first())
        .map(|s| s.name.clone())
        .unwrap_or_default();
    let rollouts_to = t
        .thresholds
        .iter()
        .map(|&th| {
            let per_trial = logs
                .iter()
                .map(|l| {
                    l.iter()
                        .find(|(e, _)| primary(e).is_some_and(|s| s.median < th))
                        .map(|(e, _)| e.episode * r)
                })
                .collect();
            RolloutsTo::of(th, per_trial)
        })
        .collect();
    // Each trial's final errors: its last evaluation's, or infinite for a failed trial.
    let mut finals = Vec::new();
    for (l, f) in logs.iter().zip(&failures) {
        let last = l.last().map(|(e, _)| e);
        finals.push(match (f, last) {
            (Some(_), _) => None,
            (None, Some(e)) => Some(e),
            (None, None) => {
                return Err(Error::Config(format!(
                    "a trial in {} holds no evaluation",
                    g.out.display()
                )));
            }
        });
    }
    let stat = |f: &dyn Fn(&crate::core::ErrorStats) -> f64| {
        let v: Vec<f64> = finals
            .iter()
            .map(|e| e.and_then(primary).map_or(f64::INFINITY, |s| f(&s)))
            .collect();
        Spread::of(&v)
    };
    let coverages: Vec<Option<f64>> = finals
        .iter()
        .map(|e| match e {
            None => Some(0.0),
            Some(e) => e
                .sets
                .first()
                .and_then(|s| s.coverage)
                .or(e.workspace_coverage),
        })
        .collect();
    let coverage = coverages
        .into_iter()
        .collect::<Option<Vec<f64>>>()
        .filter(|_| finals.iter().any(Option::is_some))
        .map(|c| Spread::of(&c));
    // The calibration is measured as a run ends, so the summaries hold it, not the log.
    let calibration = {
        let v: Vec<f64> = summaries
            .iter()
            .filter_map(|s| s.final_evaluation.as_ref()?.sets.first()?.calibration)
            .collect();
        (!v.is_empty()).then(|| Spread::of(&v))
    };
    let per_rollout = |f: &dyn Fn(&Summary) -> f64| {
        let mut v: Vec<f64> = summaries
            .iter()
            .map(|s| 1e6 * f(s) / (s.episodes.max(1) * r) as f64)
            .collect();
        v.sort_by(f64::total_cmp);
        (!v.is_empty()).then(|| percentile(&v, 0.5))
    };
    // The curve at every evaluated episode that each trial reached or failed before.
    let mut episodes: Vec<u64> = logs.iter().flatten().map(|(e, _)| e.episode).collect();
    // The planned evaluations too, so that a cell whose trials all failed still spans the
    // budget.
    if let Some(c) = g.runs.first().and_then(|r| r.config().ok()) {
        episodes.extend((0..=c.episodes).step_by(c.eval_every.max(1) as usize));
        episodes.push(c.episodes);
    }
    episodes.sort_unstable();
    episodes.dedup();
    let mut curve = Vec::new();
    for episode in episodes {
        let values: Option<Vec<f64>> = logs
            .iter()
            .zip(&failures)
            .map(
                |(l, f)| match l.iter().find(|(x, _)| x.episode == episode) {
                    Some((x, _)) => primary(x).map(|s| s.median),
                    None => f.as_ref().map(|_| f64::INFINITY),
                },
            )
            .collect();
        if let Some(v) = values {
            curve.push(CurvePoint {
                rollouts: episode * r,
                error: Spread::of(&v),
            });
        }
    }
    let best_median = {
        let v: Vec<f64> = logs
            .iter()
            .map(|l| {
                l.iter()
                    .filter_map(|(e, _)| primary(e).map(|s| s.median))
                    .fold(f64::INFINITY, f64::min)
            })
            .collect();
        (!v.is_empty()).then(|| Spread::of(&v))
    };
    Ok((
        CellResult {
            trials: g.runs.len(),
            best_median,
            failures: failures.into_iter().flatten().collect(),
            rollouts_to,
            final_median: stat(&|s| s.median),
            final_mean: stat(&|s| s.mean),
            final_p90: stat(&|s| s.p90.unwrap_or(f64::NAN)),
            coverage,
            calibration,
            algorithm_us_per_rollout: per_rollout(&|s| s.algorithm_seconds - s.plant_seconds),
            plant_us_per_rollout: per_rollout(&|s| s.plant_seconds),
            curve,
        },
        set,
    ))
}

/// A cell's rank key: rollouts to the fine threshold, to the coarse one (a threshold not
/// reached counts as infinitely many), then the final median error.
fn rank(r: &CellResult) -> (f64, f64, f64) {
    let to = |k: usize| {
        r.rollouts_to
            .get(k)
            .and_then(|t| t.median)
            .unwrap_or(f64::INFINITY)
    };
    (to(1), to(0), r.final_median.median)
}

/// The best cell of a task and its one-line verdict.
fn verdict(cells: &[Cell], thresholds: [f64; 2]) -> (Option<String>, String) {
    let measured: Vec<(&Cell, &CellResult)> = cells
        .iter()
        .filter_map(|c| c.result.as_ref().map(|r| (c, r)))
        .collect();
    let Some(&(best, br)) = measured.iter().min_by(|a, b| {
        let (x, y) = (rank(a.1), rank(b.1));
        x.0.total_cmp(&y.0)
            .then(x.1.total_cmp(&y.1))
            .then(x.2.total_cmp(&y.2))
    }) else {
        return (None, "no strategy applies".into());
    };
    let name = |c: &Cell| format!("{}/{}", c.strategy, c.learner);
    let paper = measured.iter().find(|(c, _)| {
        c.strategy == StrategyKind::SkillBabbling.name() && c.learner == best.learner
    });
    let (kb, cb, fb) = rank(br);
    let line = if kb.is_finite() || cb.is_finite() {
        let (k, th, v) = if kb.is_finite() {
            (1, thresholds[1], kb)
        } else {
            (0, thresholds[0], cb)
        };
        let ties = measured
            .iter()
            .filter(|(c, r)| {
                !std::ptr::eq(*c, best) && (if k == 1 { rank(r).0 } else { rank(r).1 }) == v
            })
            .count();
        let mut s = format!(
            "{} is best: {} after {v:.0} rollouts{}",
            name(best),
            threshold_text(th, thresholds),
            match ties {
                0 => String::new(),
                1 => ", tied with one other (the lower final error decides)".into(),
                n => format!(", tied with {n} others (the lower final error decides)"),
            }
        );
        if let Some((pc, pr)) = paper.filter(|(c, _)| !std::ptr::eq(*c, best)) {
            let p = if k == 1 { rank(pr).0 } else { rank(pr).1 };
            if p.is_finite() {
                let _ = write!(s, "; {}: {p:.0}", name(pc));
            } else {
                let _ = write!(s, "; {}: not within the budget", name(pc));
            }
        }
        s
    } else {
        let mut s = format!(
            "no strategy reaches {}; lowest final median error: {} ({})",
            threshold_text(thresholds[0], thresholds),
            name(best),
            error_text(fb, thresholds)
        );
        if let Some((pc, pr)) = paper.filter(|(c, _)| !std::ptr::eq(*c, best)) {
            let _ = write!(
                s,
                "; {}: {}",
                name(pc),
                error_text(pr.final_median.median, thresholds)
            );
        }
        s
    };
    (Some(name(best)), line)
}

/// Errors of tasks in metres (the default thresholds) are shown in cm, others as they are.
fn in_cm(thresholds: [f64; 2]) -> bool {
    thresholds == DEFAULT_THRESHOLDS
}

fn threshold_text(t: f64, thresholds: [f64; 2]) -> String {
    if in_cm(thresholds) {
        format!("{:.0} cm", 100.0 * t)
    } else {
        format!("{t}")
    }
}

fn error_text(e: f64, thresholds: [f64; 2]) -> String {
    if !e.is_finite() {
        "∞".into()
    } else if in_cm(thresholds) {
        format!("{:.2} cm", 100.0 * e)
    } else {
        format!("{e:.3}")
    }
}

/// How each strategy does against the default (the paper's rule) with the same learner: on how
/// many tasks it needs fewer rollouts to each threshold, as many, up to 10 % more, or more.
/// Whether every task ran one learner (each its preset's, or the one `--learner` named).
fn one_learner_per_task(b: &Benchmark) -> bool {
    b.tasks
        .iter()
        .all(|t| t.cells.windows(2).all(|w| w[0].learner == w[1].learner))
}

/// The learner most tasks ran (the first of them on a tie).
fn common_learner(b: &Benchmark) -> Option<String> {
    let mut counts: Vec<(&str, usize)> = Vec::new();
    for t in &b.tasks {
        if let Some(c) = t.cells.first() {
            match counts.iter_mut().find(|(l, _)| *l == c.learner) {
                Some(n) => n.1 += 1,
                None => counts.push((&c.learner, 1)),
            }
        }
    }
    let most = counts.iter().map(|c| c.1).max()?;
    counts.iter().find(|c| c.1 == most).map(|c| c.0.to_string())
}

/// A cell's column in the summaries: its strategy, and its learner unless every task ran one.
fn column_key(c: &Cell, single: bool) -> (String, String) {
    let learner = if single {
        String::new()
    } else {
        c.learner.clone()
    };
    (c.strategy.clone(), learner)
}

fn against_default(b: &Benchmark) -> String {
    let paper = StrategyKind::default().name();
    let single = one_learner_per_task(b);
    // Per threshold: [fewer, same, ≤ 10 % more, > 10 % more, neither].
    type Tally = [[usize; 5]; 2];
    let mut counts: Vec<((String, String), Tally)> = Vec::new();
    for t in &b.tasks {
        for c in &t.cells {
            let Some(r) = &c.result else { continue };
            let Some(p) = t
                .cells
                .iter()
                .find(|p| p.strategy == paper && p.learner == c.learner)
                .and_then(|p| p.result.as_ref())
            else {
                continue;
            };
            if c.strategy == paper {
                continue;
            }
            let key = column_key(c, single);
            let i = match counts.iter().position(|(k, _)| *k == key) {
                Some(i) => i,
                None => {
                    counts.push((key, [[0; 5]; 2]));
                    counts.len() - 1
                }
            };
            for k in 0..2 {
                let to = |r: &CellResult| r.rollouts_to.get(k).and_then(|x| x.median);
                let slot = match (to(r), to(p)) {
                    (None, None) => 4,
                    (Some(_), None) => 0,
                    (None, Some(_)) => 3,
                    (Some(a), Some(q)) if a < q => 0,
                    (Some(a), Some(q)) if a == q => 1,
                    (Some(a), Some(q)) if a <= 1.1 * q => 2,
                    _ => 3,
                };
                counts[i].1[k][slot] += 1;
            }
        }
    }
    if counts.is_empty() {
        return String::new();
    }
    let mut md = format!(
        "## Against the paper's rule ({paper})\n\n\
         Tasks on which each strategy reaches the threshold with fewer rollouts than {paper} \
         with the same learner, as many, up to 10 % more, more (or never), and on which neither \
         reaches it within the budget.\n\n\
         | strategy | coarse (5 cm): fewer / same / ≤ 10 % more / more / neither | fine (1 cm): fewer / same / ≤ 10 % more / more / neither |\n\
         | --- | --- | --- |\n"
    );
    for ((s, l), c) in &counts {
        let f = |c: &[usize; 5]| format!("{} / {} / {} / {} / {}", c[0], c[1], c[2], c[3], c[4]);
        let name = if single {
            s.clone()
        } else {
            format!("{s}/{l}")
        };
        let _ = writeln!(md, "| {name} | {} | {} |", f(&c[0]), f(&c[1]));
    }
    md.push('\n');
    md
}

/// How the expected error ranks the targets: the cells at or above ρ = 0.7 and the lowest.
fn calibration_summary(b: &Benchmark) -> String {
    let mut rows: Vec<(f64, String)> = Vec::new();
    let mut unmeasured = 0;
    for t in &b.tasks {
        for c in &t.cells {
            match c.result.as_ref().map(|r| r.calibration) {
                Some(Some(rho)) => rows.push((
                    rho.median,
                    format!("`{}` {}/{}", t.id, c.strategy, c.learner),
                )),
                Some(None) => unmeasured += 1,
                None => {}
            }
        }
    }
    if rows.is_empty() {
        return String::new();
    }
    rows.sort_by(|a, b| a.0.total_cmp(&b.0));
    let good = rows.iter().filter(|r| r.0 >= 0.7).count();
    let mut md = format!(
        "## Expected error\n\n\
         Spearman's ρ between the skill's expected error and the measured error over the \
         primary test set's targets, at the end (median over the trials): ≥ 0.7 in {good} of \
         {} cells{}. The lowest:\n\n",
        rows.len(),
        if unmeasured > 0 {
            format!(" ({unmeasured} measured none)")
        } else {
            String::new()
        }
    );
    for (rho, name) in rows.iter().take(5) {
        let _ = writeln!(md, "- {name}: ρ = {rho:.2}");
    }
    md.push('\n');
    md
}

/// The benchmark as Markdown: the verdicts, a summary matrix and a table per task.
pub fn markdown(b: &Benchmark) -> String {
    let mut md = String::new();
    let _ = writeln!(
        md,
        "# Benchmark of exploration strategies (suite version {}{})\n",
        b.suite_version,
        if b.quick { ", quick" } else { "" }
    );
    let _ = writeln!(
        md,
        "skill-babbling {}. Budget: {} plant rollouts per trial; {} trials per cell (seeds {}-{}). \
         *To 5 cm / 1 cm*: plant rollouts until the trial's median error on the task's test set \
         first falls below the threshold (the task's own thresholds where it has them), median \
         over the trials, a trial that never got there counting as infinitely many (–: half \
         of them or more did not). Final errors: the last evaluation's median, mean and 90th \
         percentile over the test set, each the median over the trials; cm for tasks in metres. \
         µs: the babbler's time per rollout, the plant's excluded.\n",
        b.library_version,
        b.budget,
        b.trials,
        b.seed,
        b.seed + b.trials as u64 - 1
    );
    md.push_str("## Verdicts\n\n");
    for t in &b.tasks {
        let _ = writeln!(md, "- `{}`: {}", t.id, t.verdict);
    }
    md.push('\n');
    // The summary matrix: every task against every strategy, a column per learner where the
    // tasks ran several; where each ran one (its preset's), a column per strategy, the cells
    // of a task whose learner is not the common one naming it.
    let single = one_learner_per_task(b);
    let common = common_learner(b);
    let mut columns: Vec<(String, String)> = Vec::new();
    for t in &b.tasks {
        for c in &t.cells {
            let key = column_key(c, single);
            if !columns.contains(&key) {
                columns.push(key);
            }
        }
    }
    let head = |c: &(String, String)| {
        if single {
            c.0.clone()
        } else {
            format!("{}/{}", c.0, c.1)
        }
    };
    md.push_str("## Rollouts to the fine threshold (1 cm), and the final median error\n\n| task |");
    for c in &columns {
        let _ = write!(md, " {} |", head(c));
    }
    md.push_str("\n| --- |");
    for _ in &columns {
        md.push_str(" --- |");
    }
    md.push('\n');
    for t in &b.tasks {
        let _ = write!(md, "| `{}` |", t.id);
        for key in &columns {
            let cell = t.cells.iter().find(|c| column_key(c, single) == *key);
            let text = match cell {
                None => String::new(),
                Some(
                    c @ Cell {
                        result: Some(r), ..
                    },
                ) => {
                    let to = r.rollouts_to.get(1).and_then(|x| x.median);
                    let e = error_text(r.final_median.median, t.thresholds);
                    let best = t.best.as_deref() == Some(&format!("{}/{}", c.strategy, c.learner));
                    let mut s = format!("{} · {e}", to.map_or("–".into(), |v| format!("{v:.0}")));
                    if single && common.as_deref() != Some(c.learner.as_str()) {
                        let _ = write!(s, " ({})", c.learner);
                    }
                    if best { format!("**{s}**") } else { s }
                }
                Some(_) => "n/a".into(),
            };
            let _ = write!(md, " {text} |");
        }
        md.push('\n');
    }
    md.push('\n');
    md.push_str(&against_default(b));
    md.push_str(&calibration_summary(b));
    md.push_str("## Per task\n\n");
    for t in &b.tasks {
        let (c0, c1) = (
            threshold_text(t.thresholds[0], t.thresholds),
            threshold_text(t.thresholds[1], t.thresholds),
        );
        let settings = t.settings.trim().replace('\n', ", ");
        let _ = writeln!(
            md,
            "### `{}`\n\nTask `{}`{}; test set `{}`. {}\n\n\
             | strategy | learner | to {c0} | to {c1} | final median | best seen | mean | p90 | coverage | expected-error ρ | µs / rollout |\n\
             | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
            t.id,
            t.experiment,
            match (settings.is_empty(), t.probes == default_probes()) {
                (true, true) => String::new(),
                (false, true) => format!(" with `{settings}`"),
                (true, false) => format!(" with `probes = {}`", t.probes),
                (false, false) => format!(" with `{settings}`, `probes = {}`", t.probes),
            },
            t.test_set,
            t.verdict
        );
        for c in &t.cells {
            let Some(r) = &c.result else {
                let _ = writeln!(
                    md,
                    "| {} | {} | n/a: {} | | | | | | | | |",
                    c.strategy,
                    c.learner,
                    c.inapplicable.as_deref().unwrap_or("")
                );
                continue;
            };
            let to = |k: usize| {
                r.rollouts_to.get(k).map_or(String::new(), |x| {
                    let m = x.median.map_or("–".into(), |v| format!("{v:.0}"));
                    format!("{m} ({}/{})", x.reached(), x.per_trial.len())
                })
            };
            let e = |s: &Spread| error_text(s.median, t.thresholds);
            let failed = if r.failures.is_empty() {
                String::new()
            } else {
                format!(" ({} of {} trials failed)", r.failures.len(), r.trials)
            };
            let _ = writeln!(
                md,
                "| {}{failed} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
                c.strategy,
                c.learner,
                to(0),
                to(1),
                e(&r.final_median),
                r.best_median.as_ref().map_or("–".into(), e),
                e(&r.final_mean),
                e(&r.final_p90),
                r.coverage
                    .map_or("–".into(), |c| format!("{:.2}", c.median)),
                r.calibration
                    .map_or("–".into(), |c| format!("{:.2}", c.median)),
                r.algorithm_us_per_rollout
                    .map_or("–".into(), |v| format!("{v:.1}"))
            );
        }
        md.push('\n');
    }
    md
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rollouts_to_a_threshold_count_missing_trials_as_infinite() {
        let t = RolloutsTo::of(0.05, vec![Some(100), Some(300), None]);
        assert_eq!(t.median, Some(300.0));
        assert_eq!(t.reached(), 2);
        assert_eq!(RolloutsTo::of(0.05, vec![Some(100), None]).median, None);
        assert_eq!(
            RolloutsTo::of(0.05, vec![Some(100), Some(200)]).median,
            Some(150.0)
        );
    }

    #[test]
    fn bad_options_name_the_setting() {
        let out = std::env::temp_dir().join("sb-benchmark-never-written");
        let e = BenchmarkPlan::new(
            &BenchmarkOptions {
                budget: Some(0),
                ..Default::default()
            },
            &out,
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("budget") && e.contains('0'), "{e}");
        let e = BenchmarkPlan::new(
            &BenchmarkOptions {
                quick: true,
                tasks: vec!["arm3-nowhere".into()],
                ..Default::default()
            },
            &out,
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("arm3-nowhere") && e.contains("arm7-paper-clean-around"),
            "{e}"
        );
        assert!(!out.exists());
    }
}
