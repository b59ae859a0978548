//! The progress bar and Ctrl-C: a [`Monitor`] for the library's runs.

use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use skill_babbling::core::{EpisodeReport, Monitor};
use skill_babbling::evaluation::{Evaluation, MetricKey};
use std::io::IsTerminal;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

/// A progress bar on stderr (hidden when it is not a terminal) and the Ctrl-C flag.
pub struct Progress {
    bar: ProgressBar,
    /// One bar for several runs (trials): it counts episodes and shows no run's details.
    shared: bool,
    stop: Arc<AtomicBool>,
    /// Failed and all rollouts seen, for the bar's invalid share.
    counts: std::sync::Mutex<(u64, u64)>,
}

impl Progress {
    /// The bar of one run.
    pub fn for_run() -> Result<Self> {
        Progress::new(
            0,
            "{elapsed_precise} [{bar:30}] {pos}/{len} episodes  {msg}",
            false,
        )
    }

    /// One bar for `total` episodes of several runs, labelled `what`.
    pub fn for_trials(total: u64, what: String) -> Result<Self> {
        let p = Progress::new(
            total,
            "{elapsed_precise} [{bar:30}] {pos}/{len} episodes ({msg})",
            true,
        )?;
        p.bar.set_message(what);
        Ok(p)
    }

    fn new(total: u64, template: &str, shared: bool) -> Result<Self> {
        let stop = Arc::new(AtomicBool::new(false));
        let flag = stop.clone();
        // The first Ctrl-C stops the run after its episode, checkpointed; a second one exits at
        // once (the last checkpoint stays valid: files are replaced only by rename).
        ctrlc::set_handler(move || {
            if flag.swap(true, Ordering::Relaxed) {
                eprintln!("\nstopped at once; the last checkpoint is kept");
                std::process::exit(130);
            }
        })
        .context("cannot install the Ctrl-C handler")?;
        let bar = if std::io::stderr().is_terminal() {
            let bar = ProgressBar::new(total);
            bar.set_style(
                ProgressStyle::with_template(template)
                    .context("progress bar template")?
                    .progress_chars("=> "),
            );
            bar
        } else {
            ProgressBar::hidden()
        };
        Ok(Progress {
            bar,
            shared,
            stop,
            counts: Default::default(),
        })
    }

    /// Clears the bar.
    pub fn finish(&self) {
        self.bar.finish_and_clear();
    }
}

impl Monitor for Progress {
    fn start(&self, episode: u64, budget: u64) {
        if self.shared {
            self.bar.inc(episode);
        } else {
            self.bar.set_length(budget);
            self.bar.set_position(episode);
        }
    }

    fn episode(&self, report: &EpisodeReport, evaluation: Option<&Evaluation>) {
        if self.shared {
            self.bar.inc(1);
            return;
        }
        self.bar.set_position(report.episode);
        let err = evaluation
            .and_then(|e| e.sets.first())
            .map(|s| {
                let free = s
                    .rollout_metrics
                    .get(&MetricKey::COLLISION_FREE)
                    .map(|f| format!("  collision-free {:.0} %", 100.0 * f))
                    .unwrap_or_default();
                format!(
                    "  median error {:.2} cm ({}){free}",
                    100.0 * s.error.median,
                    s.name
                )
            })
            .unwrap_or_default();
        let (invalid, all) = {
            let mut c = self.counts.lock().unwrap_or_else(|e| e.into_inner());
            c.0 += report.invalid as u64;
            c.1 += report.weights.len() as u64;
            *c
        };
        let failed = if invalid > 0 {
            format!("  failed {:.1} %", 100.0 * invalid as f64 / all as f64)
        } else {
            String::new()
        };
        self.bar
            .set_message(format!("prototypes {}{err}{failed}", report.prototypes));
    }

    fn stop_requested(&self) -> bool {
        self.stop.load(Ordering::Relaxed)
    }

    fn warning(&self, message: &str) {
        self.bar.suspend(|| eprintln!("warning: {message}"));
    }

    fn stage(&self, what: &str) {
        if self.bar.is_hidden() {
            eprintln!("{what}");
        } else {
            self.bar.println(what);
            self.bar.set_message(what.to_string());
        }
    }
}
