//! The paper's whole evaluation as one job (`skill-babbling reproduce`): every experiment of
//! Sects. 4-5 with the paper's trial counts, run one study after another in one folder, and
//! every number the paper reports read back from the results, beside the paper's value.
//!
//! A [`ReproducePlan`] lists the studies; [`run_reproduce`] runs them (each study's trials as
//! one pool of threads, so that its wall time and peak memory are its own) and returns the
//! [`Reproduction`]: the rows of the report, the time and memory of each study and the appendix
//! of all 30 LASA shapes. Drawing figures and writing the report is the caller's (the CLI's).
//! Like every study of this crate it resumes: finished studies are kept, the unfinished one
//! continues from its trials' checkpoints.

use super::config::Config;
use super::files::{claim, read_json, write_json};
use super::run::RunMonitor;
use super::scaling::{self, LinearFit, ScalingPlan, Threshold};
use super::trials::{self, Aggregate, Spread, TrialsOptions, TrialsPlan};
use crate::error::{Error, Result};
use crate::learners::LearnerKind;
use crate::tasks::lasa;
use crate::tasks::via_points::{ViaSettings, via_task};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// The format name of `reproduce.json`.
pub const FORMAT: &str = "skill-babbling/reproduction";

/// How big the suite is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Size {
    /// The paper's trial counts and episode budgets.
    Paper,
    /// Every study with 2 trials (bin picking 1) and a few hundred episodes, 2 numbers of
    /// joints and 2 LASA shapes in the appendix: checks the whole pipeline in seconds; its
    /// numbers mean nothing.
    Quick,
}

/// What a study runs.
#[derive(Clone, Debug)]
pub enum Work {
    /// Sets of trials (one per learner, or one per LASA shape), run as one pool.
    Trials(Vec<TrialsPlan>),
    /// The scaling study of Sect. 4.3.
    Scaling(ScalingPlan),
}

/// One study of the suite: a folder of trials with the figures and rows it feeds.
#[derive(Clone, Debug)]
pub struct Study {
    /// Its folder's name under the suite's folder, e.g. `height-elbow-up`.
    pub id: String,
    /// What it is, e.g. "Height task, elbow-up start".
    pub title: String,
    /// Where the paper has it, e.g. "Sect. 4.1, Fig. 3".
    pub section: String,
    /// The command that runs this study alone (`OUT` stands for the suite's folder).
    pub command: String,
    /// Its trials.
    pub work: Work,
}

impl Study {
    /// Its folder.
    pub fn dir(&self, out: &Path) -> PathBuf {
        out.join(&self.id)
    }

    /// Its trial sets.
    pub fn plans(&self) -> Vec<&TrialsPlan> {
        match &self.work {
            Work::Trials(p) => p.iter().collect(),
            Work::Scaling(s) => s.groups.iter().map(|g| &g.trials).collect(),
        }
    }

    /// Its main settings in one line, e.g. "2000 episodes, R = 10, γ = 0.1, σ_act = 0.2 rad,
    /// elm (H = 250, …), evaluated every 10".
    pub fn settings(&self) -> Result<String> {
        let plans = self.plans();
        let c = plans[0].runs[0].config()?;
        let bin_noise = (
            c.task_setting("bin.weight_noise"),
            c.task_setting("bin.goal_noise"),
        );
        let noise = match (bin_noise, &self.work) {
            ((Some(w), Some(g)), _) => {
                format!("noise {w}·std(ω) on the weights and {g} rad on the goal")
            }
            (_, Work::Scaling(_)) => "σ_act = 0.2·√(10/N) rad".into(),
            (_, _) => format!("σ_act = {:.4} rad", c.sigma_act.unwrap_or(f64::NAN)),
        };
        let mut learners: Vec<String> = Vec::new();
        for p in &plans {
            let d = p.runs[0].config()?.learner()?.describe();
            if !learners.contains(&d) {
                learners.push(d);
            }
        }
        Ok(format!(
            "{} episodes, R = {}, γ = {}, {noise}, {}, evaluated every {}",
            c.episodes,
            c.rollouts,
            c.gamma,
            learners.join(" and "),
            c.eval_every
        ))
    }

    /// The episodes of all its trials.
    pub fn episodes(&self) -> Result<u64> {
        let mut sum = 0;
        for p in self.plans() {
            for r in &p.runs {
                sum += r.config()?.episodes;
            }
        }
        Ok(sum)
    }
}

/// The studies of the suite, planned in one folder.
#[derive(Clone, Debug)]
pub struct ReproducePlan {
    /// The suite's folder.
    pub out: PathBuf,
    /// How big.
    pub size: Size,
    /// The studies, in the order they run.
    pub studies: Vec<Study>,
    /// The LASA data's folder, if there is one.
    pub lasa_dir: Option<PathBuf>,
    /// Studies left out, with the reason (no LASA data).
    pub skipped: Vec<(String, String)>,
}

/// The report's sections: where the paper has the rows.
const SECT_HEIGHT: &str = "Sect. 4.1: the height task (Figs. 3/4)";
const SECT_TEN: &str = "Sect. 4.2: a 10-joint arm, ELM against LLM (Figs. 5/6)";
const SECT_SCALING: &str = "Sect. 4.3: 10 to 50 joints (Figs. 7/8)";
const SECT_VIA: &str = "Sect. 5.2: via-point motions (Figs. 9-11)";
const SECT_BIN: &str = "Sect. 5.3: bin picking (Figs. 12-14)";

/// The study ids, as folder names.
const HEIGHT_UP: &str = "height-elbow-up";
const HEIGHT_NS: &str = "height-near-singular";
const SCALING: &str = "scaling";
const BIN: &str = "bin-picking";
const LASA_ALL: &str = "lasa-all";

/// The built-in demonstrations and the LASA shapes of Sect. 5.2 (id, title, paper's error in
/// cm): the arc, S and M shapes, and the LASA shapes that match them (WShape mirrored is the M).
const VIA_SHAPES: [(&str, &str, f64); 3] = [("arc", "arc", 1.8), ("s", "S", 0.8), ("m", "M", 1.7)];
const LASA_SHAPES: [(&str, bool, f64); 3] = [
    ("Angle", false, 1.8),
    ("Sshape", false, 0.8),
    ("WShape", true, 1.7),
];

impl ReproducePlan {
    /// Plans the suite in `out`. Without `lasa_dir` (or with a folder that lacks a shape) the
    /// LASA studies are skipped, and [`ReproducePlan::skipped`] says so.
    pub fn new(out: &Path, size: Size, lasa_dir: Option<&Path>) -> Result<ReproducePlan> {
        let quick = size == Size::Quick;
        let trials = if quick { 2 } else { 10 };
        let mut studies = Vec::new();
        let trials_study = |id: &str, title: &str, section: &str, config: Config, n: usize| {
            // The paper's learner, whatever the presets' default.
            let config = Config {
                learner: LearnerKind::Elm,
                ..config
            }
            .resolve()?;
            let command = trials_command(&config, n, id)?;
            Ok::<Study, Error>(Study {
                id: id.into(),
                title: title.into(),
                section: section.into(),
                command,
                work: Work::Trials(vec![TrialsPlan::new(&config, n, &out.join(id))?]),
            })
        };

        // Sect. 4.1: the paper shows one run of 17 episodes; 10 trials give its spread.
        for (id, start, fig) in [
            (HEIGHT_UP, "elbow-up", "Fig. 3"),
            (HEIGHT_NS, "near-singular", "Fig. 4"),
        ] {
            let title = start;
            let mut config = Config::preset("arm-height")?;
            config.set_task_setting("start", toml::Value::String(start.into()))?;
            studies.push(trials_study(
                id,
                &format!("Height task, {title} start"),
                &format!("Sect. 4.1, {fig}"),
                config,
                trials,
            )?);
        }

        // Sects. 4.2-4.3: the scaling study; its 10-joint trials are those of Figs. 5/6 (the
        // same settings as `trials planar-arm --episodes 2000`, a test checks it).
        let mut base = Config::preset("planar-arm")?;
        base.episodes = if quick { 200 } else { SCALING_EPISODES };
        let dofs: &[usize] = if quick {
            &[10, 20]
        } else {
            &[10, 20, 30, 40, 50]
        };
        // The paper's two learners (the scaling study's own default adds the hybrid).
        let learners = [LearnerKind::Elm, LearnerKind::Llm];
        let scaling = ScalingPlan::new(&base, dofs, &learners, trials, &out.join(SCALING))?;
        studies.push(Study {
            id: SCALING.into(),
            title: "Planar arms of 10 to 50 joints, ELM and LLM".into(),
            section: "Sects. 4.2-4.3, Figs. 5-8".into(),
            command: format!(
                "skill-babbling scaling --dof {} --learner elm,llm --trials {trials} --episodes {} \
                 --out OUT/{SCALING}",
                dofs.iter()
                    .map(usize::to_string)
                    .collect::<Vec<_>>()
                    .join(","),
                base.episodes
            ),
            work: Work::Scaling(scaling),
        });

        // Sect. 5.2: via points, built-in demonstrations and LASA.
        let via_episodes = |c: &mut Config| {
            if quick {
                c.episodes = 300;
            }
        };
        for (shape, title, _) in VIA_SHAPES {
            let mut config = Config::preset("via-points")?;
            via_episodes(&mut config);
            set_via(
                &mut config,
                ViaSettings {
                    shape: shape.into(),
                    ..ViaSettings::default()
                },
            )?;
            studies.push(trials_study(
                &format!("via-{shape}"),
                &format!("Via points, built-in {title} shape"),
                "Sect. 5.2, Figs. 9-11",
                config,
                trials,
            )?);
        }
        let mut skipped = Vec::new();
        let lasa_ok = |dir: &Path, shape: &str| dir.join(format!("{shape}.mat")).is_file();
        for (shape, mirror, _) in LASA_SHAPES {
            let id = format!("via-lasa-{}", shape.to_lowercase());
            let Some(dir) = lasa_dir.filter(|d| lasa_ok(d, shape)) else {
                skipped.push((id, format!("no LASA data ({shape}.mat)")));
                continue;
            };
            let mut config = Config::preset("via-points")?;
            via_episodes(&mut config);
            set_via(&mut config, lasa_settings(dir, shape, mirror))?;
            let mirrored = if mirror { ", mirrored" } else { "" };
            studies.push(trials_study(
                &id,
                &format!("Via points, LASA {shape}{mirrored}"),
                "Sect. 5.2, Fig. 11",
                config,
                trials,
            )?);
        }

        // Sect. 5.3: the paper's 3 trials.
        let mut config = Config::preset("bin-picking")?;
        if quick {
            config.episodes = 200;
        }
        studies.push(trials_study(
            BIN,
            "Bin picking with the 7-joint KUKA LWR",
            "Sect. 5.3, Figs. 12-14",
            config,
            if quick { 1 } else { 3 },
        )?);

        // Appendix: every LASA shape, one trial each, evaluated at the start and the end only.
        match lasa_dir {
            Some(dir) if lasa::SHAPES.iter().all(|s| lasa_ok(dir, s)) => {
                let shapes: &[&str] = if quick {
                    &lasa::SHAPES[..2]
                } else {
                    &lasa::SHAPES
                };
                let mut plans = Vec::new();
                for shape in shapes {
                    let mut config = Config::preset("via-points")?;
                    via_episodes(&mut config);
                    config.eval_every = config.episodes;
                    set_via(&mut config, lasa_settings(dir, shape, false))?;
                    config.learner = LearnerKind::Elm;
                    let config = config.resolve()?;
                    plans.push(TrialsPlan::new(
                        &config,
                        1,
                        &out.join(LASA_ALL).join(shape),
                    )?);
                }
                studies.push(Study {
                    id: LASA_ALL.into(),
                    title: format!("Appendix: all {} LASA shapes", shapes.len()),
                    section: "Sect. 5.2 (extension)".into(),
                    command: format!(
                        "skill-babbling trials via-points --config OUT/{LASA_ALL}/SHAPE/settings.toml \
                         --trials 1 --out DIR"
                    ),
                    work: Work::Trials(plans),
                });
            }
            _ => skipped.push((LASA_ALL.into(), "no LASA data (30 MAT files)".into())),
        }
        Ok(ReproducePlan {
            out: out.to_path_buf(),
            size,
            studies,
            lasa_dir: lasa_dir.map(Path::to_path_buf),
            skipped,
        })
    }

    /// The episodes of all studies, for a progress bar.
    pub fn episodes(&self) -> Result<u64> {
        self.studies.iter().map(Study::episodes).sum()
    }
}

/// The scaling study's budget: Fig. 7's abscissa ends at 2000 episodes.
const SCALING_EPISODES: u64 = 2000;

/// Sets the `[via]` table of a via-points study.
fn set_via(config: &mut Config, via: ViaSettings) -> Result<()> {
    let value = toml::Value::try_from(via).map_err(|e| Error::Config(e.to_string()))?;
    config.set_task_setting("via", value)
}

/// The `[via]` settings of a via-points study, if it is one.
fn via_of(config: &Config) -> Result<Option<ViaSettings>> {
    config
        .task_setting("via")
        .map(|v| {
            v.clone()
                .try_into()
                .map_err(|e| Error::Config(format!("the `[via]` settings: {e}")))
        })
        .transpose()
}

fn lasa_settings(dir: &Path, shape: &str, mirror: bool) -> ViaSettings {
    ViaSettings {
        lasa_dir: Some(dir.to_path_buf()),
        lasa_shape: Some(shape.into()),
        mirror,
        ..ViaSettings::default()
    }
}

/// The `trials` command with the flags that give `config` from its preset.
fn trials_command(config: &Config, trials: usize, id: &str) -> Result<String> {
    let kind = &config.experiment;
    let mut flags = String::new();
    if let Some(via) = via_of(config)? {
        match &via.lasa_shape {
            Some(s) => {
                flags.push_str(&format!(" --lasa-dir LASA --lasa-shape {s}"));
                if via.mirror {
                    flags.push_str(" --mirror");
                }
            }
            None => flags.push_str(&format!(" --shape {}", via.shape)),
        }
    }
    let preset = Config::preset(kind)?;
    if config.learner != preset.learner {
        flags.push_str(&format!(" --learner {}", config.learner.name()));
    }
    if config.episodes != preset.episodes {
        flags.push_str(&format!(" --episodes {}", config.episodes));
    }
    if config.task_setting("start").is_some()
        && config.task_setting("start") != preset.task_setting("start")
    {
        // No flag sets the start: the study's own settings file does.
        flags.push_str(&format!(" --config OUT/{id}/settings.toml"));
    }
    Ok(format!(
        "skill-babbling trials {kind} --trials {trials}{flags} --out OUT/{id}"
    ))
}

/// How to run the suite.
#[derive(Clone, Default)]
pub struct ReproduceOptions {
    /// Threads (trials run at once).
    pub jobs: usize,
    /// Continue an interrupted suite: finished studies are kept, the others continue from their
    /// trials' checkpoints.
    pub resume: bool,
    /// Overwrite a finished suite.
    pub force: bool,
    /// Progress and interruption.
    pub monitor: Option<Arc<dyn RunMonitor>>,
}

/// What one study cost, from `STUDY/study.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StudyRecord {
    /// The study's folder name.
    pub id: String,
    /// What it is.
    pub title: String,
    /// Where the paper has it.
    pub section: String,
    /// The command that runs it alone.
    pub command: String,
    /// Its main settings in one line (all of them are in its `settings.toml`).
    pub settings: String,
    /// Its trials.
    pub trials: usize,
    /// The episodes of all its trials.
    pub episodes: u64,
    /// Wall time of its run, in seconds (of the last part, if it was resumed).
    pub wall_seconds: f64,
    /// The process's peak resident memory while it ran, in MiB (Linux; `None` elsewhere).
    pub peak_memory_mib: Option<f64>,
    /// Whether it continued a run interrupted before.
    pub resumed: bool,
}

/// A measured value in a row of the report.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum Measured {
    /// The median and quartiles over trials, in the row's unit.
    Spread {
        /// Median over trials.
        median: f64,
        /// 25th percentile.
        p25: f64,
        /// 75th percentile.
        p75: f64,
    },
    /// One number (a fit over the medians), in the row's unit.
    Value {
        /// The number.
        value: f64,
    },
    /// Not measured, and why (e.g. fewer than half the trials reached a threshold).
    Missing {
        /// Why.
        reason: String,
    },
}

impl Measured {
    fn spread(s: Spread, scale: f64) -> Measured {
        Measured::Spread {
            median: s.median * scale,
            p25: s.p25 * scale,
            p75: s.p75 * scale,
        }
    }

    fn threshold(t: &Threshold) -> Measured {
        match t.episodes {
            Some(s) => Measured::spread(s, 1.0),
            None => Measured::Missing {
                reason: format!(
                    "reached by {} of {} trials",
                    t.per_trial.iter().flatten().count(),
                    t.per_trial.len()
                ),
            },
        }
    }
}

/// One number of the paper beside its measurement.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Row {
    /// Where the paper has it, e.g. "Sect. 4.1, Fig. 3".
    pub section: String,
    /// What is measured, e.g. "mean reaching error after 17 episodes".
    pub quantity: String,
    /// The paper's value as it states it (a number, or its words where it gives none).
    pub paper: String,
    /// This implementation's value.
    pub measured: Measured,
    /// The unit of `measured` ("cm", "%", "episodes", "episodes per joint", "").
    pub unit: String,
    /// The study it comes from (its folder and settings).
    pub study: String,
    /// The command that reproduces the row alone (`OUT` stands for the suite's folder).
    pub command: String,
    /// What the row's statistic is over, e.g. "10 trials", and any remark.
    pub note: String,
}

/// One LASA shape of the appendix.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LasaRow {
    /// The shape's name.
    pub shape: String,
    /// Via points found by the prominence rule.
    pub via_points: usize,
    /// Mean via-point error (16) of the untrained model, in cm.
    pub start_cm: f64,
    /// Mean via-point error after the episode budget, in cm.
    pub final_cm: f64,
    /// The episode budget.
    pub episodes: u64,
}

/// The suite's results: `reproduce.json`.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Reproduction {
    /// [`FORMAT`].
    pub format: String,
    /// The crate's version that ran it.
    pub version: String,
    /// How big it was.
    pub size: Size,
    /// Threads used.
    pub jobs: usize,
    /// Every study's cost, in the order they ran.
    pub studies: Vec<StudyRecord>,
    /// Studies left out, with the reason.
    pub skipped: Vec<(String, String)>,
    /// The paper's numbers and the measured ones.
    pub rows: Vec<Row>,
    /// All LASA shapes (empty without the data).
    pub lasa: Vec<LasaRow>,
}

impl Reproduction {
    /// Wall time of all studies, in seconds.
    pub fn wall_seconds(&self) -> f64 {
        self.studies.iter().map(|s| s.wall_seconds).sum()
    }
}

/// Runs (or resumes) the suite of `plan` into `plan.out` and writes `reproduce.json`. Returns
/// `None` when the user stopped it (the studies are checkpointed: resume with `opts.resume`).
pub fn run_reproduce(
    plan: &ReproducePlan,
    opts: &ReproduceOptions,
) -> Result<Option<Reproduction>> {
    let out = &plan.out;
    let summary_path = out.join("reproduce.json");
    if !opts.resume && !opts.force {
        let started = summary_path.exists() || plan.studies.iter().any(|s| s.dir(out).exists());
        if started {
            return Err(Error::Config(format!(
                "{} already holds a reproduction: continue it with `--resume`, or overwrite it \
                 with `--force`",
                out.display()
            )));
        }
    }
    let _lock = claim(out, opts.force && !opts.resume)?;
    if opts.force && !opts.resume {
        for path in std::iter::once(summary_path.clone())
            .chain(plan.studies.iter().map(|s| s.dir(out).join(STUDY_FILE)))
        {
            if path.exists() {
                std::fs::remove_file(&path).map_err(|e| Error::io("cannot remove", &path, e))?;
            }
        }
    }
    let stopped = || opts.monitor.as_ref().is_some_and(|m| m.stop_requested());
    let mut records = Vec::new();
    for study in &plan.studies {
        let dir = study.dir(out);
        let record_path = dir.join(STUDY_FILE);
        let episodes = study.episodes()?;
        if opts.resume && record_path.exists() {
            let record: StudyRecord = read_json(&record_path, "study record")?;
            if let Some(m) = &opts.monitor {
                m.start(episodes, episodes);
            }
            records.push(record);
            continue;
        }
        if let Some(m) = &opts.monitor {
            m.stage(&study.title);
        }
        let resumed = opts.resume && dir.exists();
        let peak = PeakMemory::start();
        let started = std::time::Instant::now();
        let topts = TrialsOptions {
            trials: 0,
            jobs: opts.jobs,
            out: dir.clone(),
            resume: opts.resume,
            force: opts.force && !opts.resume,
            monitor: opts.monitor.clone(),
        };
        {
            // The study's own folder, unless a trial set claims it itself.
            let _study_lock = if study.plans().iter().all(|p| p.out != dir) {
                Some(claim(&dir, topts.force)?)
            } else {
                None
            };
            trials::run_plans(&study.plans(), &topts)?;
            if stopped() {
                return Ok(None);
            }
            match &study.work {
                Work::Trials(plans) => {
                    for p in plans {
                        p.finish()?;
                    }
                }
                Work::Scaling(s) => {
                    s.finish()?;
                }
            }
        }
        let record = StudyRecord {
            id: study.id.clone(),
            title: study.title.clone(),
            section: study.section.clone(),
            command: study.command.clone(),
            settings: study.settings()?,
            trials: study.plans().iter().map(|p| p.runs.len()).sum(),
            episodes,
            wall_seconds: started.elapsed().as_secs_f64(),
            peak_memory_mib: peak.finish(),
            resumed,
        };
        write_json(&record_path, &record)?;
        records.push(record);
    }
    let reproduction = Reproduction {
        format: FORMAT.into(),
        version: env!("CARGO_PKG_VERSION").into(),
        size: plan.size,
        jobs: opts.jobs,
        studies: records,
        skipped: plan.skipped.clone(),
        rows: rows(plan)?,
        lasa: lasa_rows(plan)?,
    };
    write_json(&summary_path, &reproduction)?;
    Ok(Some(reproduction))
}

/// Each study's record of what it cost, in its folder.
const STUDY_FILE: &str = "study.json";

/// The process's peak resident memory over a stretch of time: Linux resets the high-water
/// mark on request (`/proc/self/clear_refs`, value 5), so each study gets its own peak.
struct PeakMemory {
    reset: bool,
}

impl PeakMemory {
    fn start() -> PeakMemory {
        PeakMemory {
            reset: std::fs::write("/proc/self/clear_refs", "5").is_ok(),
        }
    }

    /// The peak in MiB since `start`; `None` where it cannot be told apart from the process's.
    fn finish(self) -> Option<f64> {
        if !self.reset {
            return None;
        }
        let status = std::fs::read_to_string("/proc/self/status").ok()?;
        let kib: f64 = status
            .lines()
            .find_map(|l| l.strip_prefix("VmHWM:"))?
            .trim()
            .trim_end_matches("kB")
            .trim()
            .parse()
            .ok()?;
        Some(kib / 1024.0)
    }
}

/// The aggregate of the trials in `dir`.
fn aggregate_in(dir: &Path) -> Result<Aggregate> {
    read_json(&dir.join("aggregate.json"), "trial aggregate")
}

/// The spread of `metric` at `episode` (the last evaluation when `None`), scaled.
fn at(agg: &Aggregate, episode: Option<u64>, metric: &str, scale: f64) -> Measured {
    let point = match episode {
        Some(e) => agg.points.iter().find(|p| p.episode == e),
        None => agg.points.last(),
    };
    match point.and_then(|p| p.metrics.get(metric)) {
        Some(s) => Measured::spread(*s, scale),
        None => Measured::Missing {
            reason: format!(
                "no `{metric}` at episode {}",
                episode.map_or("last".into(), |e| e.to_string())
            ),
        },
    }
}

fn first_set(agg: &Aggregate) -> String {
    agg.sets.first().cloned().unwrap_or_default()
}

/// "1 trial", "10 trials".
fn trials_text(n: usize) -> String {
    if n == 1 {
        "1 trial".into()
    } else {
        format!("{n} trials")
    }
}

/// The report's rows, read from the studies' files.
fn rows(plan: &ReproducePlan) -> Result<Vec<Row>> {
    let out = &plan.out;
    let mut rows = Vec::new();
    let study = |id: &str| plan.studies.iter().find(|s| s.id == id);
    let n_of = |agg: &Aggregate| trials_text(agg.seeds.len());

    for (id, paper, episode) in [
        (HEIGHT_UP, "1.84 cm (one run)", 17),
        (
            HEIGHT_NS,
            "not given; \"less succeeds ... within 20 episodes\", higher variance over trials",
            20,
        ),
    ] {
        let Some(s) = study(id) else { continue };
        let agg = aggregate_in(&s.dir(out))?;
        let set = first_set(&agg);
        rows.push(Row {
            section: SECT_HEIGHT.into(),
            quantity: format!("{}: mean reaching error after {episode} episodes", s.title),
            paper: paper.into(),
            measured: at(&agg, Some(episode), &format!("{set}.mean"), 100.0),
            unit: "cm".into(),
            study: id.into(),
            command: s.command.clone(),
            note: format!("{}, test set `{set}` (41 heights)", n_of(&agg)),
        });
    }

    if let Some(s) = study(SCALING) {
        let Work::Scaling(plan_s) = &s.work else {
            unreachable!("the scaling study's work is a scaling plan")
        };
        let scaling: scaling::Scaling = read_json(&s.dir(out).join("scaling.json"), "scaling")?;
        // Sect. 4.2 (Figs. 5/6): the 10-joint trials of each learner.
        let ten = plan_s.groups.iter().filter(|g| g.dof == 10);
        for g in ten {
            let agg = aggregate_in(&g.trials.out)?;
            let set = first_set(&agg);
            let l = g.learner.name().to_uppercase();
            let end = plan_s.episodes;
            let command = format!(
                "skill-babbling trials planar-arm --trials {} --learner {} --episodes {end}",
                g.trials.runs.len(),
                g.learner.name()
            );
            let note = format!(
                "{}, test set `{set}` (76 targets ≥ 5 cm inside); the scaling study's 10-joint \
                 trials",
                n_of(&agg)
            );
            let mut row = |quantity: String, paper: &str, measured: Measured, unit: &str| {
                rows.push(Row {
                    section: SECT_TEN.into(),
                    quantity,
                    paper: paper.into(),
                    measured,
                    unit: unit.into(),
                    study: SCALING.into(),
                    command: command.clone(),
                    note: note.clone(),
                });
            };
            row(
                format!("10 joints, {l}: mean reaching error at episode {end}"),
                "≈ 2 cm (both learners)",
                at(&agg, Some(end), &format!("{set}.mean"), 100.0),
                "cm",
            );
            row(
                format!("10 joints, {l}: median reaching error at episode {end}"),
                "Fig. 6 (no number printed)",
                at(&agg, Some(end), &format!("{set}.median"), 100.0),
                "cm",
            );
            row(
                format!("10 joints, {l}: coverage C at episode {end}"),
                "almost complete (≈ 100 %)",
                at(&agg, Some(end), &format!("{set}.coverage"), 100.0),
                "%",
            );
        }
        // Sect. 4.3 (Fig. 7): thresholds per number of joints, and the fits.
        // By measure, then learner: each learner's thresholds over N, then its line.
        type Pick = fn(&scaling::DofResult) -> &Threshold;
        let measures: [(&str, Pick, bool); 2] = [
            ("to 5 cm median error", |r| &r.error_below, true),
            ("to 80 % workspace coverage", |r| &r.coverage_above, false),
        ];
        for (what, pick, is_error) in measures {
            for l in &scaling.learners {
                let name = l.learner.to_uppercase();
                let mut row = |quantity: String,
                               paper: &str,
                               measured: Measured,
                               unit: &str,
                               note: String| {
                    rows.push(Row {
                        section: SECT_SCALING.into(),
                        quantity,
                        paper: paper.into(),
                        measured,
                        unit: unit.into(),
                        study: SCALING.into(),
                        command: s.command.clone(),
                        note,
                    })
                };
                for r in &l.dofs {
                    let t = pick(r);
                    let paper = if is_error && r.dof == 10 {
                        "Fig. 7; the ELM \"much more rapid\" than the LLM"
                    } else {
                        "Fig. 7 (no number printed)"
                    };
                    row(
                        format!("{} joints, {name}: episodes {what}", r.dof),
                        paper,
                        Measured::threshold(t),
                        "episodes",
                        format!(
                            "{} of {} episodes",
                            trials_text(t.per_trial.len()),
                            scaling.episodes
                        ),
                    );
                }
                let fit = if is_error {
                    &l.error_fit
                } else {
                    &l.coverage_fit
                };
                let (slope, r2) = match fit {
                    Some(LinearFit { slope, r2, .. }) => (
                        Measured::Value { value: *slope },
                        Measured::Value { value: *r2 },
                    ),
                    None => {
                        let m = Measured::Missing {
                            reason: "fewer than 2 numbers of joints reached it".into(),
                        };
                        (m.clone(), m)
                    }
                };
                let paper =
                    "\"approximately linear\" in N; the LLM's slope \"considerably higher\"";
                let note = || "least-squares line through the medians".to_string();
                row(
                    format!("{name}: episodes {what}, slope of the line"),
                    paper,
                    slope,
                    "episodes per joint",
                    note(),
                );
                row(
                    format!("{name}: episodes {what}, R² of the line"),
                    paper,
                    r2,
                    "",
                    note(),
                );
            }
        }
    }

    let via: Vec<(String, f64)> = VIA_SHAPES
        .iter()
        .map(|(s, _, p)| (format!("via-{s}"), *p))
        .chain(
            LASA_SHAPES
                .iter()
                .map(|(s, _, p)| (format!("via-lasa-{}", s.to_lowercase()), *p)),
        )
        .collect();
    for (id, paper) in via {
        let Some(s) = study(&id) else { continue };
        let agg = aggregate_in(&s.dir(out))?;
        let set = first_set(&agg);
        let end = agg.points.last().map_or(0, |p| p.episode);
        rows.push(Row {
            section: SECT_VIA.into(),
            quantity: format!("{}: mean via-point error (16) at episode {end}", s.title),
            paper: format!("{paper} cm"),
            measured: at(&agg, None, &format!("{set}.mean"), 100.0),
            unit: "cm".into(),
            study: id.clone(),
            command: s.command.clone(),
            note: format!("{}, test set `{set}`", n_of(&agg)),
        });
    }

    if let Some(s) = study(BIN) {
        let dir = s.dir(out);
        let agg = aggregate_in(&dir)?;
        let set = first_set(&agg);
        let end = agg.points.last().map_or(0, |p| p.episode);
        let free = format!("{set}.collision_free");
        let base = agg.baseline.as_ref().and_then(|b| {
            b.sets.first().and_then(|s| {
                s.rollout_metrics
                    .get(&crate::evaluation::MetricKey::COLLISION_FREE)
            })
        });
        let note = format!("{}, 64 targets in the bin", n_of(&agg));
        let mut row = |quantity: String, paper: &str, measured: Measured, unit: &str| {
            rows.push(Row {
                section: SECT_BIN.into(),
                quantity,
                paper: paper.into(),
                measured,
                unit: unit.into(),
                study: BIN.into(),
                command: s.command.clone(),
                note: note.clone(),
            })
        };
        row(
            "baseline (demonstration's DMP with an IK goal): collision-free motions".into(),
            "17 %",
            base.map_or(
                Measured::Missing {
                    reason: "no baseline.json".into(),
                },
                |v| Measured::Value { value: v * 100.0 },
            ),
            "%",
        );
        row(
            format!("collision-free motions at episode {end}"),
            "100 % (all 64) after about 5000 episodes",
            at(&agg, None, &free, 100.0),
            "%",
        );
        row(
            format!("mean reaching error at episode {end}"),
            "\"very low\" (Fig. 14, no number printed)",
            at(&agg, None, &format!("{set}.mean"), 100.0),
            "cm",
        );
        let runs: Vec<PathBuf> = s.plans()[0].runs.iter().map(|r| r.dir.clone()).collect();
        // The untrained skill is the demonstration for every target, collision-free but far
        // off; what counts is the episode from which on every motion stays collision-free.
        let all_free = scaling::episodes_until_settled(&runs, |e| {
            e.sets.first().is_some_and(|s| {
                s.rollout_metrics
                    .get(&crate::evaluation::MetricKey::COLLISION_FREE)
                    .is_some_and(|&f| f >= 1.0)
            })
        })?;
        row(
            "episodes from which on all 64 motions stay collision-free".into(),
            "about 5000",
            Measured::threshold(&all_free),
            "episodes",
        );
    }
    Ok(rows)
}

/// The appendix: every LASA shape's via-point error at the start and at the end.
fn lasa_rows(plan: &ReproducePlan) -> Result<Vec<LasaRow>> {
    let Some(study) = plan.studies.iter().find(|s| s.id == LASA_ALL) else {
        return Ok(Vec::new());
    };
    let mut rows = Vec::new();
    for p in study.plans() {
        let config = p.runs[0].config()?;
        let Some(via) = via_of(&config)? else {
            return Err(Error::Config(format!(
                "the study in {} is not of via points",
                p.out.display()
            )));
        };
        let agg = aggregate_in(&p.out)?;
        let set = first_set(&agg);
        let value = |m: Measured| match m {
            Measured::Spread { median, .. } => median,
            _ => f64::NAN,
        };
        rows.push(LasaRow {
            shape: via.lasa_shape.clone().unwrap_or_default(),
            via_points: via_task(&via)?.via_points().len(),
            start_cm: value(at(&agg, Some(0), &format!("{set}.mean"), 100.0)),
            final_cm: value(at(&agg, None, &format!("{set}.mean"), 100.0)),
            episodes: config.episodes,
        });
    }
    Ok(rows)
}

/// Where this implementation departs from the paper, and why: one entry of the report's
/// section on differences.
#[derive(Clone, Copy, Debug)]
pub struct Difference {
    /// What it is about.
    pub topic: &'static str,
    /// What differs and why (Markdown; cites docs/design.md).
    pub text: &'static str,
}

/// Every known difference from the paper, for the report.
pub const DIFFERENCES: &[Difference] = &[
    Difference {
        topic: "Height task: the direction criterion",
        text: "The height task's preset multiplies goal babbling's direction criterion (Rolf et \
               al. 2010) into the weights (5); the paper's (3)-(4) do not have it. Rollouts aimed \
               beyond the reach (|x*| > 1 m) cross the singular postures and the model averages \
               the two branches; the criterion discounts them (docs/design.md §1.11, \
               docs/height-study.md). The paper shows one run; the suite runs 10 trials.",
    },
    Difference {
        topic: "Height task and planar arms: unstated settings",
        text: "The paper gives neither the height task's link lengths, joint ranges, start or \
               test set, nor σ_act for N joints (it cites Rolf et al. 2011). Chosen: 2 links of \
               0.5 m, 41 test heights in [−1, 1] m, and σ_act = 0.2·√(10/N) rad \
               (docs/design.md §3.1-3.2). With this rule the 50-joint arm explores slowly, so its \
               workspace model may not reach 80 % coverage within 2000 episodes in most trials.",
    },
    Difference {
        topic: "Test targets of the planar arms",
        text: "The paper uses 76 targets without saying where. Here: the points of a square grid \
               at least 5 cm inside the reachable set, the spacing tuned so that exactly 76 remain \
               (docs/design.md §3.3). Mean errors depend strongly on how near the targets come \
               to the concave lower edge of the workspace.",
    },
    Difference {
        topic: "The weighted RLS rule",
        text: "The Appendix's RLS rule, as printed, weights only the read-out step, which does not \
               minimise (6). The default is the weighted RLS that does; the printed rule stays \
               selectable (`elm.rule`), and does as well on the planar arms but nearly stops \
               learning where most weights are small (docs/design.md §2).",
    },
    Difference {
        topic: "Softmax normalisation of (14)",
        text: "The softmax criteria are divided by their maximum over the episode instead of \
               summing to one as printed; with the printed form every weight is about 1/R and \
               learning stalls under the printed RLS rule (docs/design.md §1.5).",
    },
    Difference {
        topic: "The LLM ends more accurate than the paper's",
        text: "At 10 joints the LLM (d = γ, η = 0.25) ends more accurate than the ELM; the paper \
               reports about 2 cm for both. The ELM's fixed random hidden layer limits its \
               precision; the LLM's error keeps falling. The ELM still bootstraps much faster, \
               as in the paper.",
    },
    Difference {
        topic: "Via-point errors far below the paper's",
        text: "The via points are affine in the DMP weights, so a learner that minimises (6) gets \
               far below the paper's 1.8, 0.8 and 1.7 cm (docs/design.md §4.10). The via points \
               are the demonstration's prominent speed minima (prominence above 4 % of the peak \
               speed, docs/design.md §4.5), which needs no count per shape.",
    },
    Difference {
        topic: "The bin-picking cell",
        text: "The paper gives only Fig. 12 and the bin's size; the cell, the demonstration and \
               the baseline's IK are this project's (docs/design.md §5.3-5.7), so the baseline's \
               collision-free share differs from the paper's 17 %. In this cell the reaching \
               error settles before the collision-free share, the reverse of the paper's account \
               of Fig. 14 (docs/design.md §5.8).",
    },
    Difference {
        topic: "Zero weights and action limits",
        text: "A rollout whose combined weight is 0 is not learned (under the printed RLS rule \
               even a step of weight 0 would shrink P), and actions are clipped to the joint \
               ranges before execution; the learner sees the executed action (docs/design.md \
               §1.6-1.7).",
    },
];

#[cfg(test)]
mod tests {
    use super::*;

    /// The rows of Figs. 5/6 come from the scaling study's 10-joint trials: they must be the
    /// trials that `trials planar-arm --episodes 2000` runs, so the row's command reproduces it.
    #[test]
    fn figs_5_6_are_the_scaling_studys_10_joint_trials() {
        let out = Path::new("/nonexistent/suite");
        let plan = ReproducePlan::new(out, Size::Paper, None).unwrap();
        let s = plan.studies.iter().find(|s| s.id == SCALING).unwrap();
        let Work::Scaling(sp) = &s.work else { panic!() };
        for l in [LearnerKind::Elm, LearnerKind::Llm] {
            let g = sp
                .groups
                .iter()
                .find(|g| g.dof == 10 && g.learner == l)
                .unwrap();
            let alone = Config {
                learner: l,
                episodes: SCALING_EPISODES,
                ..Config::preset("planar-arm").unwrap()
            }
            .resolve()
            .unwrap();
            let alone = TrialsPlan::new(&alone, 10, &g.trials.out).unwrap();
            assert_eq!(alone.runs, g.trials.runs, "{l}");
        }
    }

    #[test]
    fn the_paper_suite_has_every_study_and_skips_lasa_without_data() {
        let out = Path::new("/nonexistent/suite");
        let plan = ReproducePlan::new(out, Size::Paper, None).unwrap();
        let ids: Vec<&str> = plan.studies.iter().map(|s| s.id.as_str()).collect();
        assert_eq!(
            ids,
            [
                HEIGHT_UP, HEIGHT_NS, SCALING, "via-arc", "via-s", "via-m", BIN
            ]
        );
        let skipped: Vec<&str> = plan.skipped.iter().map(|(s, _)| s.as_str()).collect();
        assert_eq!(
            skipped,
            [
                "via-lasa-angle",
                "via-lasa-sshape",
                "via-lasa-wshape",
                LASA_ALL
            ]
        );
        // The paper's trial counts: 10, the bin picking's 3.
        for s in &plan.studies {
            let n: Vec<usize> = s.plans().iter().map(|p| p.runs.len()).collect();
            let want = if s.id == BIN { 3 } else { 10 };
            assert!(n.iter().all(|&n| n == want), "{}: {n:?}", s.id);
        }
        // 2 × 10 × 20 + 10 × 5 × 2 × 2000 + 3 × 10 × 5000 + 3 × 5000.
        assert_eq!(plan.episodes().unwrap(), 400 + 200_000 + 150_000 + 15_000);
    }

    #[test]
    fn a_study_command_reruns_its_settings() {
        let out = Path::new("/nonexistent/suite");
        let plan = ReproducePlan::new(out, Size::Paper, None).unwrap();
        let cmd = |id: &str| &plan.studies.iter().find(|s| s.id == id).unwrap().command;
        assert_eq!(
            cmd("via-m"),
            "skill-babbling trials via-points --trials 10 --shape m --learner elm --out OUT/via-m"
        );
        assert_eq!(
            cmd(HEIGHT_NS),
            "skill-babbling trials arm-height --trials 10 --learner elm --config \
             OUT/height-near-singular/settings.toml --out OUT/height-near-singular"
        );
        assert_eq!(
            cmd(BIN),
            "skill-babbling trials bin-picking --trials 3 --learner elm --out OUT/bin-picking"
        );
        // Every study runs the paper's learners: the ELM, and the LLM beside it in the scaling.
        for s in &plan.studies {
            for p in s.plans() {
                let want = if s.id == SCALING {
                    ["elm", "llm"].as_slice()
                } else {
                    &["elm"]
                };
                assert!(
                    want.contains(&p.learner.as_str()),
                    "{}: {}",
                    s.id,
                    p.learner
                );
            }
        }
    }
}
