//! Running the suite: its studies one after another, each with its wall time and peak memory.

use super::*;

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
    pub monitor: Option<Arc<dyn Monitor>>,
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
pub(super) const STUDY_FILE: &str = "study.json";

/// The process's peak resident memory over a stretch of time: Linux resets the high-water
/// mark on request (`/proc/self/clear_refs`, value 5), so each study gets its own peak.
pub(super) struct PeakMemory {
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
