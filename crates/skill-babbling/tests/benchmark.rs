//! The benchmark of exploration strategies: its plan, its measures, its resume and its
//! determinism, on a small part of the suite.

use skill_babbling::core::{EpisodeReport, Monitor};
use skill_babbling::evaluation::Evaluation;
use skill_babbling::experiments::TrialsOptions;
use skill_babbling::experiments::benchmark::{
    Benchmark, BenchmarkOptions, BenchmarkPlan, SUITE_VERSION, run_benchmark,
};
use skill_babbling::strategies::StrategyKind;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

fn folder(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("sb-benchmark-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

fn options() -> BenchmarkOptions {
    BenchmarkOptions {
        quick: true,
        budget: Some(200),
        trials: Some(2),
        seed: Some(3),
        strategies: vec![
            StrategyKind::SkillBabbling,
            StrategyKind::MotorBabbling,
            StrategyKind::GoalBabbling,
        ],
        learners: Vec::new(),
        tasks: vec!["arm7-paper-clean-around".into(), "via-points".into()],
        settings: None,
    }
}

fn opts(out: &Path, jobs: usize, resume: bool, monitor: Option<Arc<dyn Monitor>>) -> TrialsOptions {
    TrialsOptions {
        trials: 0,
        jobs,
        out: out.to_path_buf(),
        resume,
        force: false,
        monitor,
    }
}

/// The benchmark's numbers without its timings (which no two runs share).
fn numbers(b: &Benchmark) -> serde_json::Value {
    let mut v = serde_json::to_value(b).unwrap();
    for t in v["tasks"].as_array_mut().unwrap() {
        for c in t["cells"].as_array_mut().unwrap() {
            if let Some(r) = c.get_mut("result").and_then(|r| r.as_object_mut()) {
                r.remove("algorithm_us_per_rollout");
                r.remove("plant_us_per_rollout");
            }
        }
    }
    v
}

/// Asks to stop once `after` episodes have ended (over all runs).
struct StopAfter {
    after: u64,
    seen: AtomicU64,
}

impl Monitor for StopAfter {
    fn episode(&self, _report: &EpisodeReport, _latest: Option<&Evaluation>) {
        self.seen.fetch_add(1, Ordering::Relaxed);
    }
    fn stop_requested(&self) -> bool {
        self.seen.load(Ordering::Relaxed) >= self.after
    }
}

/// A trial stopped right after its last episode has not measured its skill yet: a resume must
/// run it to its end (the calibration), not take it as finished.
#[test]
fn a_trial_stopped_after_its_last_episode_is_measured_on_resume() {
    let o = BenchmarkOptions {
        strategies: vec![StrategyKind::SkillBabbling],
        tasks: vec!["via-points".into()],
        ..options()
    };
    let whole = folder("last-whole");
    let b = run_benchmark(
        &BenchmarkPlan::new(&o, &whole).unwrap(),
        &opts(&whole, 1, false, None),
    )
    .unwrap();
    let cell = b.tasks[0].cells[0].result.as_ref().unwrap();
    assert!(cell.calibration.is_some(), "no expected error measured");
    // One thread: the first trial's last episode is episode budget / R.
    let plan = BenchmarkPlan::new(&o, &folder("last-cut")).unwrap();
    let last = 200 / plan.tasks[0].rollouts_per_episode as u64;
    let stop = Arc::new(StopAfter {
        after: last,
        seen: AtomicU64::new(0),
    });
    assert!(run_benchmark(&plan, &opts(&plan.out, 1, false, Some(stop))).is_err());
    let resumed = run_benchmark(&plan, &opts(&plan.out, 1, true, None)).unwrap();
    assert_eq!(numbers(&resumed), numbers(&b));
}

#[test]
fn a_small_benchmark_measures_every_cell_and_resumes_exactly_on_any_number_of_threads() {
    let out = folder("whole");
    let plan = BenchmarkPlan::new(&options(), &out).unwrap();
    assert_eq!(plan.tasks.len(), 2);
    let b = run_benchmark(&plan, &opts(&out, 2, false, None)).unwrap();
    assert_eq!(b.suite_version, SUITE_VERSION);
    assert_eq!((b.budget, b.trials, b.seed), (200, 2, 3));
    let arm = &b.tasks[0];
    assert_eq!(arm.id, "arm7-paper-clean-around");
    assert_eq!(arm.thresholds, [0.05, 0.01]);
    assert_eq!(arm.cells.len(), 3);
    for c in &arm.cells {
        let r = c
            .result
            .as_ref()
            .expect("every strategy applies to the arm");
        assert_eq!(r.trials, 2);
        // Evaluated every 10 rollouts from the demonstration's model on: 200 / 50 < R = 10.
        let rollouts: Vec<u64> = r.curve.iter().map(|p| p.rollouts).collect();
        assert_eq!(rollouts, (0..=20).map(|e| 10 * e).collect::<Vec<_>>());
        assert!(r.curve.iter().all(|p| p.error.median.is_finite()));
        assert!(r.final_p90.median >= r.final_median.median);
        assert!(r.best_median.unwrap().median <= r.final_median.median);
        assert!(r.algorithm_us_per_rollout.unwrap() > 0.0 && r.plant_us_per_rollout.unwrap() > 0.0);
        // The curve's last point is the final evaluation.
        assert_eq!(r.curve.last().unwrap().error, r.final_median);
        for to in &r.rollouts_to {
            for (k, t) in to.per_trial.iter().enumerate() {
                if let Some(t) = t {
                    assert!(t % 10 == 0 && *t <= 200, "trial {k}: {t}");
                }
            }
        }
        assert!(r.coverage.is_some(), "the arm's test grid is 2-D");
    }
    // Motor babbling needs action bounds, which the via points' DMP weights do not have.
    let via = &b.tasks[1];
    let motor = via
        .cells
        .iter()
        .find(|c| c.strategy == "motor-babbling")
        .unwrap();
    assert!(motor.result.is_none());
    assert!(
        motor
            .inapplicable
            .as_deref()
            .unwrap()
            .contains("action bounds")
    );
    assert!(via.best.is_some() && !via.verdict.is_empty());
    assert!(
        arm.verdict.contains(arm.best.as_deref().unwrap()),
        "{}",
        arm.verdict
    );
    // The results, the table, and no models.
    let md = std::fs::read_to_string(out.join("benchmark.md")).unwrap();
    assert!(
        md.contains("| `arm7-paper-clean-around` |") && md.contains("n/a"),
        "{md}"
    );
    // Each task ran its preset's learner (the via points' is the ELM): a column per strategy,
    // the via points' cells naming theirs.
    assert!(
        md.contains("| task | skill-babbling | motor-babbling | goal-babbling |")
            && md.contains("cm (elm) |"),
        "{md}"
    );
    let trial = out.join("arm7-paper-clean-around/skill-babbling/hybrid/trial-01");
    assert!(trial.join("episodes.jsonl").exists() && trial.join("summary.json").exists());
    assert!(!trial.join("checkpoint.json").exists() && !trial.join("skill.json").exists());

    // Stopped part-way, resumed on one thread: the same numbers.
    let cut = folder("cut");
    let plan_cut = BenchmarkPlan::new(&options(), &cut).unwrap();
    let stop = Arc::new(StopAfter {
        after: 70,
        seen: AtomicU64::new(0),
    });
    let e = run_benchmark(&plan_cut, &opts(&cut, 2, false, Some(stop))).unwrap_err();
    assert!(matches!(e, skill_babbling::Error::Cancelled { .. }), "{e}");
    assert!(!cut.join("benchmark.json").exists());
    // A fresh start in a used folder is refused, a resume with other settings too.
    let e = run_benchmark(&plan_cut, &opts(&cut, 1, false, None)).unwrap_err();
    assert!(e.to_string().contains("--resume"), "{e}");
    let other = BenchmarkPlan::new(
        &BenchmarkOptions {
            budget: Some(300),
            ..options()
        },
        &cut,
    )
    .unwrap();
    let e = run_benchmark(&other, &opts(&cut, 1, true, None)).unwrap_err();
    assert!(e.to_string().contains("other settings"), "{e}");
    let resumed = run_benchmark(
        &BenchmarkPlan::load(&cut).unwrap(),
        &opts(&cut, 1, true, None),
    )
    .unwrap();
    assert_eq!(numbers(&resumed), numbers(&b));
    // A second resume finds everything finished and writes the same.
    let again = run_benchmark(&plan_cut, &opts(&cut, 2, true, None)).unwrap();
    assert_eq!(numbers(&again), numbers(&b));
    // A moved benchmark resumes where it is now, and leaves its old place alone.
    let moved = folder("moved");
    std::fs::rename(&cut, &moved).unwrap();
    let plan_moved = BenchmarkPlan::load(&moved).unwrap();
    assert!(plan_moved.runs().all(|r| r.dir.starts_with(&moved)));
    let there = run_benchmark(&plan_moved, &opts(&moved, 1, true, None)).unwrap();
    assert_eq!(numbers(&there), numbers(&b));
    assert!(!cut.exists());
    for dir in [out, moved] {
        std::fs::remove_dir_all(dir).unwrap();
    }
}

#[test]
fn the_suite_holds_every_arm_variant_and_every_registered_task() {
    let out = folder("plan");
    let plan = BenchmarkPlan::new(
        &BenchmarkOptions {
            strategies: vec![StrategyKind::SkillBabbling],
            ..Default::default()
        },
        &out,
    )
    .unwrap();
    let ids: Vec<&str> = plan.tasks.iter().map(|t| t.id.as_str()).collect();
    // 5 arms × 2 ranges × 2 noises × 2 target sets, the paper's arm, and the other tasks.
    assert_eq!(
        ids.iter()
            .filter(|i| i.starts_with("arm") && *i != &"arm-height")
            .count(),
        41
    );
    for id in [
        "arm10-paper",
        "arm2-paper-clean-around",
        "arm100-symmetric-noise2cm-front",
        "via-points",
        "arm-height",
    ] {
        assert!(ids.contains(&id), "{id} missing from {ids:?}");
    }
    assert_eq!((plan.budget, plan.trials), (5000, 10));
    // The budget is in rollouts: episodes × R = the budget for every task.
    for t in &plan.tasks {
        let g = t.cells[0].trials.as_ref().unwrap();
        let c = g.runs[0].config().unwrap();
        assert_eq!(c.episodes * c.rollouts as u64, 5000, "{}", t.id);
        assert!(c.snapshots.is_empty());
    }
    assert!(!out.exists(), "planning writes nothing");
    // Settings over every cell, checked as a settings file's.
    let with = |text: &str| {
        BenchmarkPlan::new(
            &BenchmarkOptions {
                strategies: vec![StrategyKind::AdaptiveNoise],
                tasks: vec!["arm2-paper-clean-around".into()],
                settings: Some(text.into()),
                ..Default::default()
            },
            &out,
        )
    };
    let plan = with("[adaptive-noise]\nshape_only = true\n").unwrap();
    let c = plan.tasks[0].cells[0].trials.as_ref().unwrap().runs[0]
        .config()
        .unwrap();
    assert!(c.adaptive_noise.shape_only);
    let e = with("[adaptive-noise]\nrate = 7.0\n")
        .unwrap_err()
        .to_string();
    assert!(e.contains("adaptive-noise.rate") && e.contains('7'), "{e}");
    assert!(!out.exists());
}

mod lost {
    //! A task on which every explored rollout fails: its trials learn nothing and fail.
    use serde::{Deserialize, Serialize};
    use skill_babbling::core::{ActionBounds, Monitor, Plant, Rollout};
    use skill_babbling::evaluation::TestSet;
    use skill_babbling::tasks::{Resolved, RunPreset, RunView, Sizes, Task, TaskSetup};
    use std::sync::Arc;

    /// Outcome `2 q`, valid only at the demonstration's `q = 0.1`.
    struct Cliff(ActionBounds, ActionBounds);
    impl Plant for Cliff {
        fn action_dim(&self) -> usize {
            1
        }
        fn outcome_dim(&self) -> usize {
            1
        }
        fn action_bounds(&self) -> Option<&ActionBounds> {
            Some(&self.0)
        }
        fn outcome_bounds(&self) -> Option<&ActionBounds> {
            Some(&self.1)
        }
        fn rollout(&self, q: &[f64]) -> Rollout {
            let off = if q[0] == 0.1 { 0.0 } else { 5.0 };
            Rollout::outcome(vec![2.0 * q[0] + off])
        }
    }

    #[derive(Clone, Default, Serialize, Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct CliffSettings {}

    pub struct CliffTask;
    impl Task for CliffTask {
        type Settings = CliffSettings;
        fn name(&self) -> &'static str {
            "benchmark-cliff"
        }
        fn about(&self) -> &'static str {
            "every explored rollout fails"
        }
        fn preset(&self) -> (RunPreset, CliffSettings) {
            (RunPreset::default(), CliffSettings {})
        }
        fn resolve(&self, _: &mut CliffSettings, _: &RunView) -> skill_babbling::Result<Resolved> {
            Ok(Resolved::isotropic(0.05))
        }
        fn sizes(&self, _: &CliffSettings) -> Sizes {
            Sizes {
                action_dim: 1,
                outcome_dim: 1,
                outcome_ball: Some((2.0, 1)),
            }
        }
        fn plant(&self, _: &CliffSettings) -> skill_babbling::Result<Arc<dyn Plant>> {
            Ok(Arc::new(Cliff(
                ActionBounds::new(vec![-1.0], vec![1.0])?,
                ActionBounds::new(vec![-2.0], vec![2.0])?,
            )))
        }
        fn setup(&self, s: &CliffSettings, _: &dyn Monitor) -> skill_babbling::Result<TaskSetup> {
            let set = TestSet {
                targets: vec![vec![-1.0], vec![0.0], vec![1.0]],
                spacing: 1.0,
                margin: 0.0,
                name: "cliff3".into(),
                point_dim: None,
            };
            Ok(TaskSetup::new(self.plant(s)?, vec![0.1], vec![set]))
        }
    }
}

#[test]
fn trials_whose_learner_breaks_down_are_failed_results_not_errors() {
    let _ = skill_babbling::tasks::registry().register(lost::CliffTask);
    let out = folder("cliff");
    let options = BenchmarkOptions {
        budget: Some(2500),
        trials: Some(2),
        strategies: vec![StrategyKind::SkillBabbling],
        tasks: vec!["benchmark-cliff".into()],
        ..Default::default()
    };
    let plan = BenchmarkPlan::new(&options, &out).unwrap();
    let b = run_benchmark(&plan, &opts(&out, 2, false, None)).unwrap();
    let r = b.tasks[0].cells[0].result.as_ref().unwrap();
    assert_eq!(r.failures.len(), 2, "{r:?}");
    assert!(r.failures[0].reason.contains("nothing was learned"));
    assert_eq!(r.final_median.median, f64::INFINITY);
    assert!(r.rollouts_to.iter().all(|t| t.median.is_none()));
    // The curve goes on to the budget, infinite from the failure on.
    let last = r.curve.last().unwrap();
    assert_eq!(last.rollouts, 2500);
    assert_eq!(last.error.median, f64::INFINITY);
    assert!(r.curve[0].error.median.is_finite());
    assert_eq!(r.algorithm_us_per_rollout, None);
    let md = std::fs::read_to_string(out.join("benchmark.md")).unwrap();
    assert!(md.contains("2 of 2 trials failed"), "{md}");
    // JSON has no infinity: the file reads back with the failed errors infinite again.
    let back: Benchmark =
        skill_babbling::experiments::files::read_json(&out.join("benchmark.json"), "benchmark")
            .unwrap();
    assert_eq!(back, b);
    // A resume leaves the failed trials alone and writes the same.
    let again = run_benchmark(&plan, &opts(&out, 1, true, None)).unwrap();
    assert_eq!(numbers(&again), numbers(&b));
    std::fs::remove_dir_all(out).unwrap();
}
