//! A run folder: one experiment run (or resumed) with its settings, episode log, checkpoints,
//! snapshots, summary and saved skill, each written by its own observer.

use super::config::Config;
use super::experiment::Experiment;
use super::files::{claim, create_dir, read_json, write_atomic, write_json};
use super::skill::Skill;
use crate::Babbler;
use crate::core::Plant;
use crate::core::{
    BabblerState, Control, EpisodeReport, Frequency, Monitor, Observer, Observers, Prototypes,
    StopReason, StopRule, Unwatched, Valid, Watch, WorkspaceModel,
};
use crate::error::{Error, Result};
use crate::evaluation::Evaluator;
use crate::evaluation::metrics::{ErrorStats, error_stats};
use crate::evaluation::{Evaluation, EvaluationLog};
use crate::learners::AnyModel;
use crate::strategies::AnyStrategy;
use serde::{Deserialize, Serialize};
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

/// How to run: where, and whether to continue or overwrite.
#[derive(Clone, Default)]
pub struct RunOptions {
    /// Output folder.
    pub out: PathBuf,
    /// Continue the run in `out` from its last checkpoint.
    pub resume: bool,
    /// Overwrite a finished run in `out`.
    pub force: bool,
    /// Progress and interruption, if anyone watches.
    pub monitor: Option<Arc<dyn Monitor>>,
}

/// The format name and version of `checkpoint.json`.
const CHECKPOINT_FORMAT: &str = "skill-babbling/checkpoint";
const CHECKPOINT_VERSION: u32 = 2;

/// What `checkpoint.json` holds: the state only, enough to continue exactly where the run
/// stopped. The history (evaluations, times) lives in the append-only `episodes.jsonl`, so
/// that a checkpoint costs the same at episode 100 and at episode 100,000.
#[derive(Serialize, Deserialize)]
#[serde(bound(deserialize = "S: serde::de::DeserializeOwned"))]
pub struct Checkpoint<S = Config> {
    /// `skill-babbling/checkpoint`.
    pub format: String,
    /// The format's version.
    pub version: u32,
    /// The resolved settings of the run: a resume may change only the episode budget.
    pub settings: S,
    /// The babbler's state (including an episode asked but not told).
    pub state: BabblerState<AnyModel, Prototypes, AnyStrategy>,
}

/// `summary.json`.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Summary {
    /// The experiment ("planar-arm", …), or the name a binding gave its own run.
    pub experiment: String,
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
    /// The exploration strategy that ran (absent in summaries written before strategies
    /// could be chosen: the paper's).
    #[serde(default = "paper_strategy")]
    pub strategy: String,
    /// The last evaluation (reaching errors in metres per test set).
    pub final_evaluation: Option<Evaluation>,
    /// The evaluation with the lowest median error on the primary test set (the first of
    /// equal ones).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub best_evaluation: Option<Evaluation>,
    /// The episode whose model `skill.json` holds: the last, or the best's with `keep_best`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub skill_episode: Option<u64>,
    /// The same evaluation of the task's fixed baseline, where it has one (bin picking: the
    /// demonstration's DMP with an IK goal).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub baseline_evaluation: Option<Evaluation>,
    /// Time per episode of the algorithm and the plant (evaluation and output excluded),
    /// microseconds.
    pub time_per_episode_us: Option<ErrorStats>,
    /// Sum of that time over all episodes, seconds.
    pub algorithm_seconds: f64,
    /// The plant's part of it (its rollouts), seconds.
    #[serde(default)]
    pub plant_seconds: f64,
    /// Share of all rollouts that failed: a non-finite outcome or action, or an outcome outside
    /// the plant's outcome bounds.
    #[serde(default)]
    pub invalid_share: f64,
}

fn paper_strategy() -> String {
    "skill-babbling".into()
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
    pub model: AnyModel,
    /// The workspace model after the episode.
    pub workspace: Prototypes,
}

/// Time per episode, in microseconds, shared by the observers that record and save it.
/// Per episode: its time (algorithm and plant) and the plant's part of it, microseconds.
type Timings = Arc<Mutex<Vec<[f64; 2]>>>;

fn read_timings(t: &Timings) -> Vec<[f64; 2]> {
    t.lock().unwrap_or_else(|e| e.into_inner()).clone()
}

/// The episode budget and the checkpoint schedule of a run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Schedule {
    /// Episode budget.
    pub episodes: u64,
    /// Stop after this many episodes without a new prototype, if set.
    pub patience: Option<u64>,
    /// Stop with an error after this many episodes in a row that learned nothing.
    pub idle_limit: u64,
    /// Checkpoint period, episodes (the log is flushed with it).
    pub checkpoint_every: u64,
    /// Least wall time between two checkpoints after the first, seconds.
    pub checkpoint_seconds: f64,
    /// Episodes after which the models are saved to `snapshots/`.
    pub snapshots: Vec<u64>,
    /// Stop once this many evaluations in a row have not improved on the best, if set.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub plateau: Option<u64>,
    /// `skill.json` is the skill of the best evaluation rather than the last one's.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub keep_best: bool,
}

/// What a run folder needs to know of a run's settings, whoever made them: the paper's
/// experiments ([`Config`]) and a binding's own babblers alike. They are stored in the
/// checkpoint, so that a resume can refuse changed settings.
pub trait RunSettings: Clone + Serialize + serde::de::DeserializeOwned {
    /// The run's name in `summary.json` (the experiment, e.g. "planar-arm").
    fn name(&self) -> String;
    /// The seed of the run's random stream.
    fn seed(&self) -> u64;
    /// Its budget and checkpoints.
    fn schedule(&self) -> Schedule;
    /// The settings file of the run folder: its name and contents.
    fn settings_file(&self) -> Result<(&'static str, String)>;
    /// Refuses a resume with settings `self` of a run checkpointed with `saved`: anything but
    /// the episode budget differs (the error names the setting).
    fn check_unchanged(&self, saved: &Self) -> Result<()>;
    /// Refuses a run that cannot fit in memory, and warns `monitor` of one that may outgrow
    /// it, before anything is allocated.
    fn check_memory(&self, _monitor: &dyn Monitor) -> Result<()> {
        Ok(())
    }
    /// Saves the learned skill of `babbler` to `path` (`skill.json`).
    fn save_skill(&self, babbler: &Babbler, path: &Path) -> Result<()>;
}

/// A run assembled from its settings: what [`run_with`] drives.
pub struct Assembled {
    /// A new babbler (a resume restores its state).
    pub babbler: Babbler,
    /// The plant it babbles on.
    pub plant: Arc<dyn Plant>,
    /// Its evaluator (test sets, period, metrics).
    pub evaluator: Evaluator,
    /// The evaluation of a fixed baseline, if the task has one (`baseline.json`).
    pub baseline: Option<Evaluation>,
    /// The learner, described for `summary.json`.
    pub learner: String,
}

impl RunSettings for Config {
    fn name(&self) -> String {
        self.experiment.clone()
    }
    fn seed(&self) -> u64 {
        self.seed
    }
    fn schedule(&self) -> Schedule {
        Schedule {
            episodes: self.episodes,
            patience: self.patience,
            idle_limit: self.idle_limit,
            checkpoint_every: self.checkpoint_every,
            checkpoint_seconds: self.checkpoint_seconds,
            snapshots: self.snapshots.clone(),
            plateau: self.plateau,
            keep_best: self.keep_best,
        }
    }
    fn settings_file(&self) -> Result<(&'static str, String)> {
        Ok(("settings.toml", self.to_toml()?))
    }
    fn check_unchanged(&self, saved: &Self) -> Result<()> {
        unchanged_settings(saved, self)
    }
    fn check_memory(&self, monitor: &dyn Monitor) -> Result<()> {
        check_memory(self, monitor)
    }
    fn save_skill(&self, babbler: &Babbler, path: &Path) -> Result<()> {
        Skill::of_babbler(babbler, Some(self)).save(path)
    }
}

/// Runs (or resumes) the experiment of `config` into `opts.out`.
pub fn run(config: Valid<Config>, opts: &RunOptions) -> Result<Summary> {
    let settings = (*config).clone();
    let (summary, _) = run_with(settings, opts, move |monitor| {
        let experiment = Experiment::watched(config, monitor)?;
        Ok(Assembled {
            babbler: experiment.babbler()?,
            evaluator: experiment.evaluator()?,
            baseline: experiment.evaluate_baseline()?,
            learner: experiment.learner().describe(),
            plant: experiment.plant().clone(),
        })
    })?;
    Ok(summary)
}

/// Runs (or resumes) into `opts.out` the run that `assemble` builds from `settings`: the run
/// folder of [`run`] for any plant. `assemble` is called once the folder is claimed and a
/// resume checked; it should stop early with [`Error::Cancelled`] when the monitor it is
/// given asks (see [`Monitor::check_stop`]), and may tell it its stages.
/// Returns the summary and the babbler as the run left it.
pub fn run_with<S: RunSettings>(
    settings: S,
    opts: &RunOptions,
    assemble: impl FnOnce(&dyn Monitor) -> Result<Assembled>,
) -> Result<(Summary, Babbler)> {
    let out = &opts.out;
    let schedule = settings.schedule();
    let checkpoint_path = out.join("checkpoint.json");
    if !opts.resume
        && !opts.force
        && (checkpoint_path.exists() || out.join("summary.json").exists())
    {
        return Err(Error::Config(format!(
            "{} already holds a run: continue it with `--resume`, or overwrite it with `--force`",
            out.display()
        )));
    }
    let unwatched: Arc<dyn Monitor> = Arc::new(Unwatched);
    let monitor = opts.monitor.clone().unwrap_or(unwatched);
    settings.check_memory(&*monitor)?;
    let _lock = claim(out, opts.force && !opts.resume)?;
    let log_path = out.join("episodes.jsonl");
    // Everything a resume rests on is checked before any file is touched.
    // A run killed before its first checkpoint has nothing to resume from: it starts over.
    let resumed = if opts.resume && checkpoint_path.exists() {
        let ckpt: Checkpoint<S> = read_checkpoint(&checkpoint_path)?;
        settings.check_unchanged(&ckpt.settings)?;
        if schedule.episodes < ckpt.state.episode {
            return Err(Error::setting(
                "episodes",
                schedule.episodes,
                format!(
                    "at least the {} episodes the run in {} has done",
                    ckpt.state.episode,
                    out.display()
                ),
            ));
        }
        let history = replay_log(&log_path, ckpt.state.episode)?;
        Some((ckpt, history))
    } else {
        None
    };
    let (settings_name, settings_text) = settings.settings_file()?;
    write_atomic(&out.join(settings_name), settings_text.as_bytes())?;

    // A Ctrl-C during a slow setup (the raster of a 1000-joint arm takes a minute) ends it at
    // once; nothing was run, so there is nothing to checkpoint, and a resume starts over.
    let Assembled {
        mut babbler,
        plant,
        mut evaluator,
        baseline: baseline_evaluation,
        learner,
    } = assemble(&monitor)?;
    if let Some(b) = &baseline_evaluation {
        write_json(&out.join("baseline.json"), b)?;
    }
    let timings: Timings = Arc::default();
    let invalid = Arc::new(std::sync::atomic::AtomicU64::new(0));
    if let Some((ckpt, history)) = resumed {
        invalid.store(history.invalid, std::sync::atomic::Ordering::Relaxed);
        let episode = ckpt.state.episode;
        babbler.restore(ckpt.state)?;
        evaluator.restore(history.evaluations, episode);
        *timings.lock().unwrap_or_else(|e| e.into_inner()) = history.elapsed_us;
        write_atomic(&log_path, &history.lines)?;
    } else if log_path.exists() {
        std::fs::remove_file(&log_path).map_err(|e| Error::io("cannot remove", &log_path, e))?;
    }
    let evaluations = evaluator.history().clone();
    let eval_frequency = evaluator.frequency();
    let mut log = EpisodeLog::open(&log_path, evaluations.clone(), timings.clone())?
        .flush_every(schedule.checkpoint_every);
    log.invalid = invalid.clone();
    let mut checkpoints = Checkpointer {
        path: checkpoint_path,
        settings: settings.clone(),
        min_interval: std::time::Duration::from_secs_f64(schedule.checkpoint_seconds),
        last: None,
    };
    let best_path = out.join("skill-best.json");
    let mut best = BestKeeper::new(
        evaluations.clone(),
        schedule.plateau,
        schedule
            .keep_best
            .then_some((&settings, best_path.as_path())),
    );
    // Right after the evaluator, so that the best's skill is the model it just evaluated.
    let mut observers = Observers::new()
        .with(&mut evaluator, eval_frequency)
        .with(&mut best, Frequency::Always)
        .with(&mut log, Frequency::Always);
    if !schedule.snapshots.is_empty() {
        observers.push(
            Snapshots {
                dir: out.join("snapshots"),
                episodes: schedule.snapshots.clone(),
            },
            Frequency::Always,
        );
    }
    observers.push(
        &mut checkpoints,
        Frequency::Every(schedule.checkpoint_every),
    );
    // The monitor sees every episode and may stop the run after it. It comes last, so that
    // the episode it stops after is already logged.
    monitor.start(babbler.episode(), schedule.episodes);
    observers.push(
        Watch::new(monitor.clone(), Some(evaluations.clone())),
        Frequency::Always,
    );
    let stop = StopRule {
        max_episodes: Some(schedule.episodes),
        patience: schedule.patience,
        idle_limit: Some(schedule.idle_limit),
    };
    // A Ctrl-C after the setup but before the first episode stops the run there, checkpointed
    // like any other stop.
    let interrupted = monitor.stop_requested();
    let reason = if interrupted {
        StopReason::Observer
    } else {
        babbler.run(&*plant, &stop, &mut observers)?
    };
    drop(observers);
    let reason = if best.plateaued {
        StopReason::Plateau
    } else {
        reason
    };
    log.flush()?;
    checkpoints.save(&babbler)?;

    let skill_path = out.join("skill.json");
    let skill_episode = match best.best {
        Some((episode, _)) if schedule.keep_best && best_path.exists() => {
            // The best skill was saved before the run measured anything: measure it now (the
            // final one's measurement where it is the final model).
            let mut skill = Skill::load(&best_path)?;
            if episode == babbler.episode() {
                skill.errors = babbler.current_error_map().cloned();
            } else if babbler.params().probes > 0 {
                skill.calibrate(&*plant, babbler.params().probes, babbler.params().parallel)?;
            }
            skill.save(&skill_path)?;
            episode
        }
        _ => {
            settings.save_skill(&babbler, &skill_path)?;
            babbler.episode()
        }
    };
    let timed = read_timings(&timings);
    let elapsed_us: Vec<f64> = timed.iter().map(|t| t[0]).collect();
    let summary = Summary {
        experiment: settings.name(),
        seed: settings.seed(),
        episodes: babbler.episode(),
        stop_reason: reason,
        prototypes: babbler.workspace().len(),
        learner,
        strategy: crate::core::Strategy::name(babbler.strategy()).into(),
        final_evaluation: evaluations.latest(),
        best_evaluation: best.best.and_then(|(episode, _)| evaluations.at(episode)),
        skill_episode: Some(skill_episode),
        baseline_evaluation,
        time_per_episode_us: error_stats(&elapsed_us),
        algorithm_seconds: elapsed_us.iter().sum::<f64>() * 1e-6,
        plant_seconds: timed.iter().map(|t| t[1]).sum::<f64>() * 1e-6,
        invalid_share: invalid.load(std::sync::atomic::Ordering::Relaxed) as f64
            / (babbler.episode().max(1) * babbler.params().rollouts as u64) as f64,
    };
    write_json(&out.join("summary.json"), &summary)?;
    Ok((summary, babbler))
}

/// Follows the evaluations (the primary test set's median error): the best so far and how
/// many came since without improving on it. It saves the best's skill where the run keeps it,
/// and stops the run on a plateau.
struct BestKeeper<'a, S> {
    evaluations: EvaluationLog,
    /// Evaluations already looked at.
    seen: usize,
    /// The best: its episode and median error.
    best: Option<(u64, f64)>,
    /// Evaluations since the best.
    since_best: u64,
    plateau: Option<u64>,
    /// Where the best's skill goes, and the settings that save it.
    keep: Option<(&'a S, &'a Path)>,
    /// Whether it stopped the run.
    plateaued: bool,
}

impl<'a, S: RunSettings> BestKeeper<'a, S> {
    fn new(
        evaluations: EvaluationLog,
        plateau: Option<u64>,
        keep: Option<(&'a S, &'a Path)>,
    ) -> Self {
        BestKeeper {
            evaluations,
            seen: 0,
            best: None,
            since_best: 0,
            plateau,
            keep,
            plateaued: false,
        }
    }

    /// Looks at the evaluations not yet seen (on a resume, first those of the log it
    /// restored, whose best skill was saved when they were made), and saves `babbler`'s skill
    /// for a new best of the model it holds now.
    fn update(&mut self, babbler: &Babbler) -> Result<()> {
        // Every episode looks, most find nothing new: only the new evaluations are copied.
        let fresh = self.evaluations.since(self.seen);
        self.seen += fresh.len();
        for e in &fresh {
            let Some(median) = e.sets.first().map(|s| s.error.median) else {
                continue;
            };
            if self.best.is_none_or(|(_, b)| median < b) {
                self.best = Some((e.episode, median));
                self.since_best = 0;
                if let (true, Some((settings, path))) = (e.episode == babbler.episode(), self.keep)
                {
                    settings.save_skill(babbler, path)?;
                }
            } else {
                self.since_best += 1;
            }
        }
        Ok(())
    }
}

impl<S: RunSettings> Observer<Babbler> for BestKeeper<'_, S> {
    fn start(&mut self, babbler: &Babbler) -> Result<()> {
        // The history a resume restored, and the evaluation the evaluator made at the start.
        self.update(babbler)
    }

    fn episode(&mut self, babbler: &Babbler, _report: &EpisodeReport) -> Result<Control> {
        self.update(babbler)?;
        if self.plateau.is_some_and(|p| self.since_best >= p) {
            self.plateaued = true;
            return Ok(Control::Plateau);
        }
        Ok(Control::Continue)
    }
}

/// The memory a run needs, in bytes, estimated before anything is allocated.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MemoryEstimate {
    /// What it needs from the start: for the ELM, `P` (8·H²), its copy in the checkpoint's
    /// state and the checkpoint's JSON text (about 20 bytes a number), and the read-out
    /// (3 · 8·H·N).
    pub at_start: u64,
    /// What it may grow to: the LLM (and the hybrid's residual, with `hybrid.radius`) adds a
    /// centre (8 + 8 + 20 bytes for each of its M + N·M + N numbers, as above) for a sample
    /// farther than `llm.radius` d from every
    /// centre, so its centres are d apart: at most one per sample, and at most as many as
    /// balls of radius d/2 fit into the outcome region grown by d/2, where that region is
    /// known (a disk of the arm's reach, the height interval, the LWR's reach).
    pub at_most: u64,
}

/// The [`MemoryEstimate`] of a run of `config`; an error where its task cannot say its sizes
/// (settings it refuses).
pub fn memory_estimate(config: &Config) -> Result<MemoryEstimate> {
    use crate::learners::LearnerKind;
    // Bytes per stored number: the model, the state in a checkpoint, the checkpoint's text.
    const PER_NUMBER: u64 = 8 + 8 + 20;
    // Action dimension N, outcome dimension M, and the radius and dimension of a ball that
    // holds every outcome, where the task knows them.
    let sizes = config.task()?.sizes(&config.task)?;
    let (n, m, region) = (
        sizes.action_dim as u64,
        sizes.outcome_dim as u64,
        sizes.outcome_ball,
    );
    let elm = || {
        let h = config.elm.hidden as u64;
        PER_NUMBER * h * h + 3 * 8 * h * n
    };
    // (at start, at most) of an LLM of radius d.
    let llm = |d: f64| {
        let per_centre = PER_NUMBER * (m + n * m + n);
        let samples = config
            .episodes
            .saturating_mul(config.rollouts as u64)
            .saturating_add(1);
        let packing = region.map_or(f64::INFINITY, |(radius, dim)| {
            let half = 0.5 * d;
            ((radius + half) / half).powi(dim)
        });
        let centres = (samples as f64).min(packing);
        (
            per_centre,
            (per_centre as f64 * centres).min(u64::MAX as f64) as u64,
        )
    };
    let (at_start, at_most) = match config.learner {
        LearnerKind::Elm => (elm(), elm()),
        LearnerKind::Llm => llm(config.llm.radius),
        // The ELM and an LLM of its residual, which grows as the LLM does.
        LearnerKind::Hybrid => {
            let (start, most) = llm(config.hybrid.radius);
            (elm().saturating_add(start), elm().saturating_add(most))
        }
    };
    Ok(MemoryEstimate { at_start, at_most })
}

/// The memory the operating system says is available, where it says so (Linux).
fn available_memory() -> Option<u64> {
    let info = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = info.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
}

/// Refuses a run that cannot fit in memory, naming the setting that makes it large; warns of
/// one that may outgrow it.
fn check_memory(config: &Config, monitor: &dyn Monitor) -> Result<()> {
    let estimate = memory_estimate(config)?;
    let Some(have) = available_memory() else {
        return Ok(());
    };
    let gib = |b: u64| b as f64 / (1u64 << 30) as f64;
    if estimate.at_most > have {
        let (what, setting, radius) = match config.learner {
            crate::learners::LearnerKind::Hybrid => {
                ("hybrid", "hybrid.radius", config.hybrid.radius)
            }
            _ => ("LLM", "llm.radius", config.llm.radius),
        };
        monitor.warning(&format!(
            "the {what} may grow to {:.1} GiB, and {:.1} GiB are available: it adds at most a \
             centre per sample, each at least `{setting}` = {radius} from the others",
            gib(estimate.at_most),
            gib(have),
        ));
    }
    let need = estimate.at_start;
    if need > have {
        return Err(Error::setting(
            "elm.hidden",
            config.elm.hidden,
            format!(
                "small enough to fit in memory: the run needs about {:.1} GiB (P alone is 8·H² \
                 bytes, a checkpoint about 28·H² more), and {:.1} GiB are available",
                gib(need),
                gib(have)
            ),
        ));
    }
    Ok(())
}

/// Reads and checks a checkpoint: its format, and a state that fits.
fn read_checkpoint<S: serde::de::DeserializeOwned>(path: &Path) -> Result<Checkpoint<S>> {
    let value: serde_json::Value = read_json(path, "checkpoint")?;
    let format = value.get("format").and_then(|f| f.as_str()).unwrap_or("");
    let version = value.get("version").and_then(|v| v.as_u64()).unwrap_or(0);
    if format != CHECKPOINT_FORMAT || version != u64::from(CHECKPOINT_VERSION) {
        return Err(Error::file(
            path,
            "checkpoint",
            format!(
                "a `{format}` v{version} file, expected `{CHECKPOINT_FORMAT}` v{CHECKPOINT_VERSION} \
                 (start the run again with --force)"
            ),
        ));
    }
    let ckpt: Checkpoint<S> =
        serde_json::from_value(value).map_err(|e| Error::file(path, "checkpoint", e))?;
    if ckpt.state.workspace.is_empty() {
        return Err(Error::file(
            path,
            "checkpoint",
            "its workspace model holds no prototype",
        ));
    }
    Ok(ckpt)
}

/// A resume may raise the episode budget and change nothing else: the first other setting that
/// differs between the checkpoint's settings and `settings.toml` is named.
fn unchanged_settings(saved: &Config, now: &Config) -> Result<()> {
    let table = |c: &Config| -> Result<toml::Table> {
        toml::Table::try_from(Config {
            episodes: 0,
            ..c.clone()
        })
        .map_err(|e| Error::Config(e.to_string()))
    };
    let (a, b) = (table(saved)?, table(now)?);
    if let Some(key) = first_difference(&a, &b, "") {
        return Err(Error::Config(format!(
            "cannot resume: setting `{key}` differs from the run's own (checkpoint.json); a \
             resume may change only `episodes` (start over with --force)"
        )));
    }
    Ok(())
}

fn first_difference(a: &toml::Table, b: &toml::Table, prefix: &str) -> Option<String> {
    let keys: std::collections::BTreeSet<&String> = a.keys().chain(b.keys()).collect();
    for k in keys {
        let name = format!("{prefix}{k}");
        match (a.get(k), b.get(k)) {
            (Some(toml::Value::Table(x)), Some(toml::Value::Table(y))) => {
                if let Some(d) = first_difference(x, y, &format!("{name}.")) {
                    return Some(d);
                }
            }
            (x, y) if x != y => return Some(name),
            _ => {}
        }
    }
    None
}

/// The episode log of a run up to its checkpoint's episode, as a journal: what a resume keeps
/// and replays.
struct Replayed {
    /// The kept lines, each with its newline.
    lines: Vec<u8>,
    /// The evaluations they record.
    evaluations: Vec<Evaluation>,
    /// The time of each episode and the plant's part of it, microseconds.
    elapsed_us: Vec<[f64; 2]>,
    /// Invalid rollouts over those episodes.
    invalid: u64,
}

/// Replays `episodes.jsonl` up to `episode`: lines after it, and a torn last line (a run killed
/// while writing), are dropped; the lines of episodes 1 to `episode` must all be there.
fn replay_log(path: &Path, episode: u64) -> Result<Replayed> {
    let text = match std::fs::read(path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound && episode == 0 => Vec::new(),
        Err(e) => return Err(Error::io("cannot resume: cannot read", path, e)),
    };
    let mut out = Replayed {
        lines: Vec::new(),
        evaluations: Vec::new(),
        elapsed_us: Vec::new(),
        invalid: 0,
    };
    let mut next = 1;
    for line in text.split(|&b| b == b'\n') {
        let Ok(rec) = serde_json::from_slice::<serde_json::Value>(line) else {
            // A torn line can only be the last one written; nothing after it counts.
            break;
        };
        let Some(e) = rec.get("episode").and_then(|e| e.as_u64()) else {
            break;
        };
        if e > episode {
            break;
        }
        if e != 0 {
            if e != next {
                break;
            }
            next += 1;
            let us = |key: &str| rec.get(key).and_then(|t| t.as_f64()).unwrap_or(0.0);
            out.elapsed_us.push([us("elapsed_us"), us("plant_us")]);
        }
        if let Some(ev) = rec.get("evaluation") {
            let ev: Evaluation = serde_json::from_value(ev.clone()).map_err(|err| {
                Error::file(
                    path,
                    "episode log",
                    format!("episode {e}: bad evaluation: {err}"),
                )
            })?;
            out.evaluations.push(ev);
        }
        out.lines.extend_from_slice(line);
        out.lines.push(b'\n');
    }
    if next != episode + 1 {
        return Err(Error::file(
            path,
            "episode log",
            format!(
                "it records episodes 1 to {} in order, but the checkpoint is at episode {episode}",
                next - 1
            ),
        ));
    }
    Ok(out)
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
    plant_us: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    evaluation: Option<&'a Evaluation>,
}

/// Appends one line per episode to `episodes.jsonl`, with the evaluation made at that episode,
/// and records the time per episode.
pub struct EpisodeLog {
    path: PathBuf,
    writer: BufWriter<File>,
    evaluations: EvaluationLog,
    timings: Timings,
    flush_every: u64,
    invalid: Arc<std::sync::atomic::AtomicU64>,
}

impl EpisodeLog {
    fn open(path: &Path, evaluations: EvaluationLog, timings: Timings) -> Result<Self> {
        let file = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(path)
            .map_err(|e| Error::io("cannot open", path, e))?;
        Ok(EpisodeLog {
            path: path.to_path_buf(),
            writer: BufWriter::new(file),
            evaluations,
            timings,
            flush_every: 1,
            invalid: Arc::default(),
        })
    }

    /// Flushes the log every `n` episodes (before a checkpoint of the same period is taken).
    fn flush_every(mut self, n: u64) -> Self {
        self.flush_every = n.max(1);
        self
    }

    fn write_line(&mut self, line: &EpisodeLine<'_>) -> Result<()> {
        let io = |e: std::io::Error| Error::io("cannot write", &self.path, e);
        serde_json::to_writer(&mut self.writer, line).map_err(|e| io(e.into()))?;
        self.writer.write_all(b"\n").map_err(io)
    }

    fn flush(&mut self) -> Result<()> {
        self.writer
            .flush()
            .map_err(|e| Error::io("cannot write", &self.path, e))
    }
}

impl Observer<Babbler> for EpisodeLog {
    fn start(&mut self, babbler: &Babbler) -> Result<()> {
        if babbler.episode() == 0
            && let Some(ev) = self.evaluations.at(0)
        {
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
                plant_us: None,
                evaluation: Some(&ev),
            })?;
        }
        Ok(())
    }

    fn episode(&mut self, _babbler: &Babbler, report: &EpisodeReport) -> Result<Control> {
        let plant_us = report.plant_elapsed.map(|t| t.as_secs_f64() * 1e6);
        let us = report.elapsed.as_secs_f64() * 1e6 + plant_us.unwrap_or(0.0);
        self.timings
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .push([us, plant_us.unwrap_or(0.0)]);
        self.invalid
            .fetch_add(report.invalid as u64, std::sync::atomic::Ordering::Relaxed);
        let ev = self.evaluations.at(report.episode);
        let r = report.weights.len() as f64;
        self.write_line(&EpisodeLine {
            episode: report.episode,
            seed_index: report.seed_index,
            prototypes: report.prototypes,
            added: report.added.len(),
            learned: report.learned,
            invalid: report.invalid,
            weight_max: Some(report.weights.iter().copied().fold(0.0, f64::max)),
            weight_mean: Some(report.weights.iter().sum::<f64>() / r),
            elapsed_us: Some(us),
            plant_us,
            evaluation: ev.as_ref(),
        })?;
        if report.episode.is_multiple_of(self.flush_every) {
            self.flush()?;
        }
        Ok(Control::Continue)
    }

    fn finish(&mut self, _babbler: &Babbler, _reason: StopReason) -> Result<()> {
        self.flush()
    }
}

/// Writes `checkpoint.json` (register it with the checkpoint period in episodes); after the
/// first one, at most once per `min_interval` of wall time, so that its cost per episode stays
/// small whatever the model's size.
pub struct Checkpointer<S = Config> {
    path: PathBuf,
    settings: S,
    min_interval: std::time::Duration,
    last: Option<std::time::Instant>,
}

impl<S: Serialize + Clone> Checkpointer<S> {
    fn save(&self, babbler: &Babbler) -> Result<()> {
        let ckpt = Checkpoint {
            format: CHECKPOINT_FORMAT.into(),
            version: CHECKPOINT_VERSION,
            settings: self.settings.clone(),
            state: babbler.state(),
        };
        let text =
            serde_json::to_vec(&ckpt).map_err(|e| Error::file(&self.path, "checkpoint", e))?;
        write_atomic(&self.path, &text)
    }
}

impl<S: Serialize + Clone> Observer<Babbler> for Checkpointer<S> {
    fn episode(&mut self, babbler: &Babbler, _report: &EpisodeReport) -> Result<Control> {
        if self.last.is_none_or(|t| t.elapsed() >= self.min_interval) {
            self.save(babbler)?;
            self.last = Some(std::time::Instant::now());
        }
        Ok(Control::Continue)
    }
}

/// Saves the models and the episode's exploration after chosen episodes, in `snapshots/`.
struct Snapshots {
    dir: PathBuf,
    episodes: Vec<u64>,
}

impl Observer<Babbler> for Snapshots {
    fn episode(&mut self, babbler: &Babbler, report: &EpisodeReport) -> Result<Control> {
        if self.episodes.contains(&report.episode) {
            let snap = Snapshot {
                episode: report.episode,
                initial_action: babbler.initial_action().to_vec(),
                seed: report.seed.clone(),
                actions: report.actions.to_vecs(),
                outcomes: report.rollouts.iter().map(|r| r.outcome.clone()).collect(),
                model: babbler.model().clone(),
                workspace: babbler.workspace().clone(),
            };
            create_dir(&self.dir)?;
            let path = self.dir.join(format!("episode-{:05}.json", report.episode));
            write_json(&path, &snap)?;
        }
        Ok(Control::Continue)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn memory_estimate_counts_p_its_copies_and_the_read_out() {
        let mut c = Config::preset("planar-arm").unwrap();
        c.learner = crate::learners::LearnerKind::Elm;
        let elm = 36 * 250 * 250 + 24 * 250 * 10;
        assert_eq!(
            memory_estimate(&c).unwrap(),
            MemoryEstimate {
                at_start: elm,
                at_most: elm
            }
        );
        let mut big = c.clone();
        big.elm.hidden = 20_000;
        // About 13.4 GiB: refused on a machine with less available.
        assert!(memory_estimate(&big).unwrap().at_start > 13 << 30);
        // The hybrid: the ELM's P from the start, plus its residual, which grows as an LLM.
        let mut hybrid = c.clone();
        hybrid.learner = crate::learners::LearnerKind::Hybrid;
        hybrid.hybrid.radius = 0.1;
        let e = memory_estimate(&hybrid).unwrap();
        assert_eq!(e.at_start, elm + 36 * (2 + 20 + 10));
        assert_eq!(e.at_most, elm + (36.0 * 32.0 * 441.0) as u64);
        let mut llm = c;
        llm.learner = crate::learners::LearnerKind::Llm;
        llm.llm.radius = 0.1;
        // 10 joints, 2-D outcomes: 32 numbers a centre; at most (1.05 / 0.05)² = 441 centres.
        let per_centre = 36 * (2 + 20 + 10);
        let e = memory_estimate(&llm).unwrap();
        assert_eq!(e.at_start, per_centre);
        assert_eq!(e.at_most, (per_centre as f64 * 441.0) as u64);
        // A tiny radius: one centre per sample, 20 million samples of a 1000-joint arm.
        llm.llm.radius = 1e-6;
        llm.set_task_setting("dof", toml::Value::Integer(1000))
            .unwrap();
        llm.episodes = 2_000_000;
        let e = memory_estimate(&llm).unwrap();
        assert_eq!(e.at_most, 36 * (2 + 2000 + 1000) * 20_000_001);
    }
}
