//! `skill-babbling run`: one experiment, with progress, results, checkpoints and the saved skill.

use crate::config::{Config, Experiment};
use crate::files::{read_json, write_atomic, write_json};
use crate::learner::{Chosen, Model, describe};
use crate::skill::Skill;
use crate::task::Task;
use anyhow::{Context, Result, bail};
use indicatif::{ProgressBar, ProgressStyle};
use serde::{Deserialize, Serialize};
use skill_babbling::core::{
    BabblerState, Control, EpisodeReport, GaussianNoise, Observer, Plant, Prototypes, SkillBabbler,
    StopReason, StopRule, WorkspaceModel,
};
use skill_babbling::evaluation::metrics::{ErrorStats, error_stats};
use skill_babbling::evaluation::{Evaluation, Evaluator};
use std::fs::File;
use std::io::{BufRead, BufReader, BufWriter, IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

/// Options of `run` that are not settings of the experiment.
pub struct RunOptions {
    /// Output folder.
    pub out: PathBuf,
    /// Continue the run in `out` from its last checkpoint.
    pub resume: bool,
    /// Overwrite a finished run in `out`.
    pub force: bool,
    /// Set when the user asks to stop (Ctrl-C).
    pub stop: Arc<AtomicBool>,
    /// A progress bar shared by several runs (advanced by one per episode), or `None` for this
    /// run's own bar (shown only on a terminal).
    pub shared_progress: Option<ProgressBar>,
}

/// The babbler as the CLI builds it.
type Babbler<'a> = SkillBabbler<&'a dyn Plant, Model, Prototypes>;

/// What `checkpoint.json` holds: enough to continue exactly where the run stopped.
#[derive(Serialize, Deserialize)]
struct Checkpoint {
    state: BabblerState<Model, Prototypes>,
    evaluations: Vec<Evaluation>,
    /// Time of the algorithm per episode so far, in microseconds.
    elapsed_us: Vec<f64>,
}

/// `summary.json`.
#[derive(Serialize, Deserialize)]
pub struct Summary {
    /// The experiment.
    pub experiment: Experiment,
    /// The run's seed.
    pub seed: u64,
    /// Episodes run.
    pub episodes: u64,
    /// Why the run ended.
    pub stop_reason: StopReason,
    /// Prototypes in the workspace model at the end.
    pub prototypes: usize,
    /// Learner and RLS rule that ran.
    pub learner: String,
    /// The last evaluation (reaching errors in metres per test set).
    pub final_evaluation: Option<Evaluation>,
    /// The same evaluation of the task's fixed baseline, where it has one (bin picking: the
    /// demonstration's DMP with an IK goal).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub baseline_evaluation: Option<Evaluation>,
    /// Time per episode of the algorithm alone (evaluation and output excluded), microseconds.
    pub time_per_episode_us: Option<ErrorStats>,
    /// Sum of the algorithm's time over all episodes, seconds.
    pub algorithm_seconds: f64,
}

/// Runs (or resumes) the experiment of `config` into `opts.out`.
pub fn run(config: Config, opts: &RunOptions) -> Result<Summary> {
    let out = &opts.out;
    let checkpoint_path = out.join("checkpoint.json");
    if !opts.resume
        && !opts.force
        && (checkpoint_path.exists() || out.join("summary.json").exists())
    {
        bail!(
            "{} already holds a run: continue it with `--resume`, or overwrite it with `--force`",
            out.display()
        );
    }
    std::fs::create_dir_all(out)
        .with_context(|| format!("cannot create output folder {}", out.display()))?;
    write_atomic(&out.join("settings.toml"), config.to_toml()?.as_bytes())?;

    let mut task = Task::new(&config)?;
    let criteria = std::mem::take(&mut task.criteria);
    let plant: &dyn Plant = &*task.plant;
    let babbler = SkillBabbler::builder(
        plant,
        Chosen::of(&config),
        Prototypes::new(plant.outcome_dim(), config.gamma)?,
    )
    .initial_action(task.y_ini.clone())
    .rollouts(config.rollouts)
    .sigma_task(config.sigma_task.expect("resolved"))
    .noise(match task.noise.clone() {
        Some(sigmas) => GaussianNoise::diagonal(sigmas)?,
        None => GaussianNoise::isotropic(config.sigma_act.expect("resolved"))?,
    })
    .parallel(config.parallel)
    .seed(config.seed);
    let mut babbler: Babbler<'_> = criteria
        .into_iter()
        .fold(babbler, |b, c| b.criterion(c))
        .build()?;
    let mut evaluator = Evaluator::new(task.test_sets.clone(), config.eval_every)?;
    for m in task.rollout_metrics.iter().cloned() {
        evaluator = evaluator.with_rollout_metric(m);
    }
    if let Some(sample) = task.workspace_sample.clone() {
        evaluator = evaluator.with_workspace_coverage(sample, config.gamma);
    }
    let baseline_evaluation = task
        .baseline
        .as_deref()
        .map(|b| evaluator.evaluate(plant, b, None, 0));
    if let Some(b) = &baseline_evaluation {
        write_json(&out.join("baseline.json"), b)?;
    }
    let mut elapsed_us = Vec::new();

    let log_path = out.join("episodes.jsonl");
    if opts.resume {
        let ckpt: Checkpoint = read_json(&checkpoint_path, "checkpoint")?;
        let episode = ckpt.state.episode;
        babbler.restore(ckpt.state)?;
        evaluator.restore(ckpt.evaluations, episode);
        elapsed_us = ckpt.elapsed_us;
        truncate_log(&log_path, episode)?;
    } else if log_path.exists() {
        std::fs::remove_file(&log_path)?;
    }
    let log = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(&log_path)
        .with_context(|| format!("cannot open {}", log_path.display()))?;

    let progress = if let Some(bar) = &opts.shared_progress {
        bar.clone()
    } else if std::io::stderr().is_terminal() {
        let bar = ProgressBar::new(config.episodes);
        bar.set_style(
            ProgressStyle::with_template(
                "{elapsed_precise} [{bar:30}] {pos}/{len} episodes  {msg}",
            )
            .expect("valid template")
            .progress_chars("=> "),
        );
        bar.set_position(babbler.episode());
        bar
    } else {
        ProgressBar::hidden()
    };

    let mut observer = RunObserver {
        evaluator,
        log: BufWriter::new(log),
        progress,
        shared_progress: opts.shared_progress.is_some(),
        elapsed_us,
        checkpoint_every: config.checkpoint_every,
        checkpoint_path: checkpoint_path.clone(),
        stop: opts.stop.clone(),
        snapshots: config.snapshots.clone(),
        snapshot_dir: out.join("snapshots"),
    };
    let stop = StopRule {
        max_episodes: Some(config.episodes),
        patience: config.patience,
    };
    let reason = babbler.run(&stop, &mut [&mut observer])?;
    if !observer.shared_progress {
        observer.progress.finish_and_clear();
    }
    observer.log.flush()?;
    observer.write_checkpoint(&babbler)?;

    Skill::new(
        &config,
        babbler.model().clone(),
        babbler.workspace().clone(),
    )
    .save(&out.join("skill.json"))?;
    let summary = Summary {
        experiment: config.experiment,
        seed: config.seed,
        episodes: babbler.episode(),
        stop_reason: reason,
        prototypes: babbler.workspace().len(),
        learner: describe(&config),
        final_evaluation: observer.evaluator.latest().cloned(),
        baseline_evaluation,
        time_per_episode_us: error_stats(&observer.elapsed_us),
        algorithm_seconds: observer.elapsed_us.iter().sum::<f64>() * 1e-6,
    };
    write_json(&out.join("summary.json"), &summary)?;
    Ok(summary)
}

/// Drops the log lines of episodes after the checkpoint, which the resumed run repeats.
fn truncate_log(path: &Path, episode: u64) -> Result<()> {
    if !path.exists() {
        return Ok(());
    }
    let mut kept = Vec::new();
    for line in BufReader::new(File::open(path)?).lines() {
        let line = line?;
        let rec: serde_json::Value = serde_json::from_str(&line)
            .with_context(|| format!("corrupt line in {}", path.display()))?;
        if rec["episode"].as_u64().is_some_and(|e| e <= episode) {
            kept.extend_from_slice(line.as_bytes());
            kept.push(b'\n');
        }
    }
    write_atomic(path, &kept)
}

/// One line of `episodes.jsonl`.
#[derive(Serialize)]
struct EpisodeLine<'a> {
    episode: u64,
    seed_index: Option<usize>,
    prototypes: usize,
    added: usize,
    learned: usize,
    invalid: usize,
    weight_max: Option<f64>,
    weight_mean: Option<f64>,
    elapsed_us: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    evaluation: Option<&'a Evaluation>,
}

/// The CLI's observer: evaluation, the episode log, the progress bar, checkpoints and Ctrl-C.
struct RunObserver {
    evaluator: Evaluator,
    log: BufWriter<File>,
    progress: ProgressBar,
    shared_progress: bool,
    elapsed_us: Vec<f64>,
    checkpoint_every: u64,
    checkpoint_path: PathBuf,
    stop: Arc<AtomicBool>,
    snapshots: Vec<u64>,
    snapshot_dir: PathBuf,
}

/// A file of `snapshots/`: the models after one episode and that episode's exploration.
#[derive(Serialize, Deserialize)]
pub struct Snapshot {
    /// Episodes run.
    pub episode: u64,
    /// The demonstration `y_ini`.
    pub initial_action: Vec<f64>,
    /// The seed prototype of this episode.
    pub seed: Vec<f64>,
    /// The executed actions of this episode's rollouts.
    pub actions: Vec<Vec<f64>>,
    /// Their outcomes.
    pub outcomes: Vec<Vec<f64>>,
    /// The inverse model after the episode.
    pub model: Model,
    /// The workspace model after the episode.
    pub workspace: Prototypes,
}

impl RunObserver {
    fn write_line(&mut self, line: &EpisodeLine<'_>) -> Result<()> {
        serde_json::to_writer(&mut self.log, line)?;
        self.log.write_all(b"\n")?;
        Ok(())
    }

    fn write_checkpoint(&mut self, babbler: &Babbler<'_>) -> Result<()> {
        self.log.flush()?;
        let ckpt = Checkpoint {
            state: babbler.state(),
            evaluations: self.evaluator.history().to_vec(),
            elapsed_us: self.elapsed_us.clone(),
        };
        write_atomic(&self.checkpoint_path, &serde_json::to_vec(&ckpt)?)
    }

    fn show(&self, episode: u64, prototypes: usize) {
        if self.shared_progress {
            return;
        }
        self.progress.set_position(episode);
        let err = self
            .evaluator
            .latest()
            .and_then(|e| e.sets.first())
            .map(|s| {
                let free = s
                    .rollout_metrics
                    .get("collision_free")
                    .map(|f| format!("  collision-free {:.0} %", 100.0 * f))
                    .unwrap_or_default();
                format!(
                    "  median error {:.2} cm ({}){free}",
                    100.0 * s.error.median,
                    s.name
                )
            })
            .unwrap_or_default();
        self.progress
            .set_message(format!("prototypes {prototypes}{err}"));
    }
}

impl<'a> Observer<Babbler<'a>> for RunObserver {
    fn start(&mut self, babbler: &Babbler<'a>) -> skill_babbling::Result<()> {
        let before = self.evaluator.history().len();
        self.evaluator.start(babbler)?;
        if babbler.episode() == 0 && self.evaluator.history().len() > before {
            let ev = self.evaluator.latest().cloned();
            self.write_line(&EpisodeLine {
                episode: 0,
                seed_index: None,
                prototypes: babbler.workspace().len(),
                added: 0,
                learned: 0,
                invalid: 0,
                weight_max: None,
                weight_mean: None,
                elapsed_us: None,
                evaluation: ev.as_ref(),
            })
            .map_err(observer_error)?;
        }
        self.show(babbler.episode(), babbler.workspace().len());
        Ok(())
    }

    fn observe(
        &mut self,
        babbler: &Babbler<'a>,
        report: &EpisodeReport,
    ) -> skill_babbling::Result<Control> {
        let before = self.evaluator.history().len();
        self.evaluator.observe(babbler, report)?;
        let evaluated = self.evaluator.history().len() > before;
        let us = report.elapsed.as_secs_f64() * 1e6;
        self.elapsed_us.push(us);
        let ev = if evaluated {
            self.evaluator.latest().cloned()
        } else {
            None
        };
        let r = report.weights.len() as f64;
        self.write_line(&EpisodeLine {
            episode: report.episode,
            seed_index: Some(report.seed_index),
            prototypes: report.prototypes,
            added: report.added.len(),
            learned: report.learned,
            invalid: report.invalid,
            weight_max: Some(report.weights.iter().copied().fold(0.0, f64::max)),
            weight_mean: Some(report.weights.iter().sum::<f64>() / r),
            elapsed_us: Some(us),
            evaluation: ev.as_ref(),
        })
        .map_err(observer_error)?;
        if self.snapshots.contains(&report.episode) {
            let snap = Snapshot {
                episode: report.episode,
                initial_action: babbler.initial_action().to_vec(),
                seed: report.seed.clone(),
                actions: report.actions.clone(),
                outcomes: report.rollouts.iter().map(|r| r.outcome.clone()).collect(),
                model: babbler.model().clone(),
                workspace: babbler.workspace().clone(),
            };
            std::fs::create_dir_all(&self.snapshot_dir).map_err(|e| observer_error(e.into()))?;
            let path = self
                .snapshot_dir
                .join(format!("episode-{:05}.json", report.episode));
            write_json(&path, &snap).map_err(observer_error)?;
        }
        if report.episode % self.checkpoint_every == 0 {
            self.write_checkpoint(babbler).map_err(observer_error)?;
        }
        if self.shared_progress {
            self.progress.inc(1);
        }
        self.show(report.episode, report.prototypes);
        Ok(if self.stop.load(Ordering::Relaxed) {
            Control::Stop
        } else {
            Control::Continue
        })
    }
}

fn observer_error(e: anyhow::Error) -> skill_babbling::Error {
    skill_babbling::Error::Observer(e.into())
}

/// Prints the summary for a person.
pub fn print_summary(summary: &Summary, out: &Path) {
    println!(
        "{}: {} episodes (seed {}, stopped: {:?}), {} prototypes",
        summary.experiment.name(),
        summary.episodes,
        summary.seed,
        summary.stop_reason,
        summary.prototypes
    );
    let print_sets = |who: &str, ev: &Evaluation| {
        for s in &ev.sets {
            println!(
                "  {who}reaching error on {:<12} median {:.2} cm, mean {:.2} cm, quartiles [{:.2}, {:.2}] cm",
                s.name,
                100.0 * s.error.median,
                100.0 * s.error.mean,
                100.0 * s.error.p25,
                100.0 * s.error.p75
            );
            if let Some(free) = s.rollout_metrics.get("collision_free") {
                let n = s.error.count;
                println!(
                    "  {who}collision-free motions {:.0} % ({} of {n})",
                    100.0 * free,
                    (free * n as f64).round()
                );
            }
        }
    };
    if let Some(ev) = &summary.final_evaluation {
        print_sets("", ev);
    }
    if let Some(ev) = &summary.baseline_evaluation {
        print_sets("baseline: ", ev);
    }
    if let Some(t) = &summary.time_per_episode_us {
        println!(
            "  time per episode (algorithm only): median {:.1} µs",
            t.median
        );
    }
    println!("  results in {}", out.display());
}
