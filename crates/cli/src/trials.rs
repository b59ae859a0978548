//! `skill-babbling trials`: independent runs of one experiment, in parallel, with their
//! statistics (median and quartiles over trials) per evaluation point.

use crate::config::Config;
use crate::files::{write_atomic, write_json};
use crate::run::{self, RunOptions};
use anyhow::{Context, Result, bail};
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use skill_babbling::evaluation::Evaluation;
use skill_babbling::evaluation::metrics::percentile;
use std::collections::BTreeMap;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

/// Median and quartiles of one metric over trials.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Spread {
    /// Median over trials.
    pub median: f64,
    /// 25th percentile over trials.
    pub p25: f64,
    /// 75th percentile over trials.
    pub p75: f64,
    /// Smallest value over trials (e.g. the worst trial's collision-free share).
    #[serde(default)]
    pub min: f64,
    /// Largest value over trials (e.g. the worst trial's error).
    #[serde(default)]
    pub max: f64,
}

impl Spread {
    /// The spread of `values` (not empty).
    pub fn of(values: &[f64]) -> Spread {
        let mut v = values.to_vec();
        v.sort_by(f64::total_cmp);
        Spread {
            median: percentile(&v, 0.5),
            p25: percentile(&v, 0.25),
            p75: percentile(&v, 0.75),
            min: v[0],
            max: v[v.len() - 1],
        }
    }
}

/// Statistics over trials at one evaluation point.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct AggregatePoint {
    /// Episodes run.
    pub episode: u64,
    /// Every metric's spread over trials.
    pub metrics: BTreeMap<String, Spread>,
}

/// `aggregate.json` of a set of trials.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Aggregate {
    /// The learner of these trials (e.g. "elm").
    pub learner: String,
    /// The trials' seeds, in folder order.
    pub seeds: Vec<u64>,
    /// Names of the test sets, the primary one first.
    pub sets: Vec<String>,
    /// One entry per evaluation point reached by every trial.
    pub points: Vec<AggregatePoint>,
    /// The task's fixed baseline, evaluated once (the same in every trial: it does not learn).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub baseline: Option<Evaluation>,
}

/// The seed of trial `i` (0-based) for a base seed: consecutive, so that a trial is easy to
/// rerun on its own with `run --seed`.
pub fn trial_seed(base: u64, i: usize) -> u64 {
    base.wrapping_add(i as u64)
}

/// Options of `trials`.
pub struct TrialsOptions {
    /// Number of trials (≥ 1).
    pub trials: usize,
    /// Trials run at once.
    pub jobs: usize,
    /// Output folder: one sub-folder per trial, plus the aggregate files.
    pub out: PathBuf,
    /// Continue unfinished trials.
    pub resume: bool,
    /// Overwrite finished trials.
    pub force: bool,
    /// Set on Ctrl-C.
    pub stop: Arc<AtomicBool>,
}

/// Runs the trials of `base` (each with its own seed) and writes their statistics.
pub fn run_trials(base: &Config, opts: &TrialsOptions) -> Result<Aggregate> {
    if opts.trials == 0 {
        bail!("invalid option --trials 0: must be at least 1");
    }
    if opts.jobs == 0 {
        bail!("invalid option --jobs 0: must be at least 1");
    }
    std::fs::create_dir_all(&opts.out)
        .with_context(|| format!("cannot create {}", opts.out.display()))?;
    write_atomic(&opts.out.join("settings.toml"), base.to_toml()?.as_bytes())?;
    let total = opts.trials as u64 * base.episodes;
    let bar = if std::io::stderr().is_terminal() {
        let bar = ProgressBar::new(total);
        bar.set_style(
            ProgressStyle::with_template(
                "{elapsed_precise} [{bar:30}] {pos}/{len} episodes ({msg})",
            )
            .expect("valid template")
            .progress_chars("=> "),
        );
        bar.set_message(format!(
            "{} trials of {}",
            opts.trials,
            base.experiment.name()
        ));
        bar
    } else {
        ProgressBar::hidden()
    };
    let configs: Vec<(PathBuf, Config)> = (0..opts.trials)
        .map(|i| {
            let dir = opts.out.join(format!("trial-{:02}", i + 1));
            let config = Config {
                seed: trial_seed(base.seed, i),
                ..base.clone()
            };
            (dir, config)
        })
        .collect();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(opts.jobs)
        .build()?;
    let results: Vec<Result<()>> = pool.install(|| {
        configs
            .par_iter()
            .map(|(dir, config)| {
                let run_opts = RunOptions {
                    out: dir.clone(),
                    resume: opts.resume && dir.join("checkpoint.json").exists(),
                    force: opts.force,
                    stop: opts.stop.clone(),
                    shared_progress: Some(bar.clone()),
                };
                run::run(config.clone(), &run_opts)
                    .map(|_| ())
                    .with_context(|| format!("trial in {}", dir.display()))
            })
            .collect()
    });
    bar.finish_and_clear();
    for r in results {
        r?;
    }
    let dirs: Vec<PathBuf> = configs.iter().map(|(d, _)| d.clone()).collect();
    let aggregate = aggregate(
        &dirs,
        configs.iter().map(|(_, c)| c.seed).collect(),
        base.learner_name(),
    )?;
    write_json(&opts.out.join("aggregate.json"), &aggregate)?;
    write_atomic(
        &opts.out.join("aggregate.csv"),
        aggregate_csv(&aggregate).as_bytes(),
    )?;
    Ok(aggregate)
}

/// The evaluations and prototype counts recorded in a run folder's `episodes.jsonl`.
pub fn evaluations(dir: &Path) -> Result<Vec<(Evaluation, usize)>> {
    let path = dir.join("episodes.jsonl");
    let text = std::fs::read_to_string(&path)
        .with_context(|| format!("cannot read {}", path.display()))?;
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let v: serde_json::Value = serde_json::from_str(line)
            .with_context(|| format!("{} line {}: not JSON", path.display(), i + 1))?;
        if let Some(ev) = v.get("evaluation") {
            let ev: Evaluation = serde_json::from_value(ev.clone())
                .with_context(|| format!("{} line {}: bad evaluation", path.display(), i + 1))?;
            let protos = v["prototypes"].as_u64().unwrap_or(0) as usize;
            out.push((ev, protos));
        }
    }
    Ok(out)
}

/// Median and quartiles over the trials in `dirs` of every metric, at every evaluation point
/// that all trials reached.
pub fn aggregate(dirs: &[PathBuf], seeds: Vec<u64>, learner: String) -> Result<Aggregate> {
    let mut per_episode: BTreeMap<u64, Vec<Vec<(String, f64)>>> = BTreeMap::new();
    let mut sets = Vec::new();
    for dir in dirs {
        for (ev, protos) in evaluations(dir)? {
            if sets.is_empty() {
                sets = ev.sets.iter().map(|s| s.name.clone()).collect();
            }
            let mut m = ev.metrics();
            m.push(("prototypes".into(), protos as f64));
            per_episode.entry(ev.episode).or_default().push(m);
        }
    }
    let points = per_episode
        .into_iter()
        .filter(|(_, trials)| trials.len() == dirs.len())
        .map(|(episode, trials)| {
            let mut by_name: BTreeMap<String, Vec<f64>> = BTreeMap::new();
            for t in trials {
                for (name, v) in t {
                    by_name.entry(name).or_default().push(v);
                }
            }
            AggregatePoint {
                episode,
                metrics: by_name
                    .into_iter()
                    .map(|(k, v)| (k, Spread::of(&v)))
                    .collect(),
            }
        })
        .collect();
    let baseline = match dirs.first().map(|d| d.join("baseline.json")) {
        Some(path) if path.exists() => Some(crate::files::read_json(&path, "baseline evaluation")?),
        _ => None,
    };
    Ok(Aggregate {
        learner,
        seeds,
        sets,
        points,
        baseline,
    })
}

/// The aggregate as CSV, one row per evaluation point and metric.
pub fn aggregate_csv(a: &Aggregate) -> String {
    let mut s = String::from("learner,episode,metric,median,p25,p75,min,max\n");
    for p in &a.points {
        for (name, v) in &p.metrics {
            s.push_str(&format!(
                "{},{},{name},{},{},{},{},{}\n",
                a.learner, p.episode, v.median, v.p25, v.p75, v.min, v.max
            ));
        }
    }
    s
}

/// Prints the last evaluation point for a person.
pub fn print_aggregate(a: &Aggregate, out: &Path) {
    println!(
        "{} trials ({}), seeds {:?}",
        a.seeds.len(),
        a.learner,
        a.seeds
    );
    if let Some(p) = a.points.last() {
        println!(
            "  at episode {} (median [25 %, 75 %] over trials):",
            p.episode
        );
        for (name, v) in &p.metrics {
            if name.ends_with(".collision_free") {
                println!(
                    "    {name:<22} {:.1} % [{:.1}, {:.1}], worst trial {:.1} %",
                    100.0 * v.median,
                    100.0 * v.p25,
                    100.0 * v.p75,
                    100.0 * v.min
                );
            } else if name.ends_with(".median")
                || name.ends_with(".mean")
                || name.contains("coverage")
                || name == "prototypes"
            {
                let (scale, unit) = if name == "prototypes" || name.contains("coverage") {
                    (1.0, "")
                } else {
                    (100.0, " cm")
                };
                println!(
                    "    {name:<22} {:.2}{unit} [{:.2}, {:.2}]",
                    scale * v.median,
                    scale * v.p25,
                    scale * v.p75
                );
            }
        }
    }
    if let Some(b) = &a.baseline {
        for s in &b.sets {
            let free = s.rollout_metrics.get("collision_free");
            println!(
                "  baseline on {}: median error {:.2} cm{}",
                s.name,
                100.0 * s.error.median,
                free.map(|f| format!(", collision-free {:.1} %", 100.0 * f))
                    .unwrap_or_default()
            );
        }
    }
    println!("  results in {}", out.display());
}
