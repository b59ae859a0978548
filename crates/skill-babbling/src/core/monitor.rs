//! The run-control model seen from outside: a [`Monitor`] (a progress bar, a notebook widget,
//! a Ctrl-C handler) watches a run and may ask it to stop.
//!
//! Inside the babbling loop everything is an [`Observer`]; a monitor enters the loop as one
//! observer, [`Watch`], which passes every episode on and stops the run when asked. Before the
//! first episode (a task's setup, which may take a minute) there are no observers: the setup
//! polls the monitor itself with [`Monitor::check_stop`] and may tell it its stages and
//! warnings. So one value carries progress, warnings and stopping through a whole run.

use super::episode::EpisodeReport;
use super::evaluation::{Evaluation, EvaluationLog};
use super::observer::{Control, Observer};
use crate::error::{Error, Result};
use std::sync::Arc;

/// Watches runs and may ask them to stop. Shared by the trials of a study, which run on
/// several threads, so every hook takes `&self`. Every hook has a default that does nothing.
///
/// ```
/// use skill_babbling::core::{EpisodeReport, Evaluation, Monitor};
/// use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
///
/// /// Counts episodes, and asks to stop once `stop` is set (say by a signal handler).
/// #[derive(Default)]
/// struct Counter {
///     episodes: AtomicU64,
///     stop: AtomicBool,
/// }
/// impl Monitor for Counter {
///     fn episode(&self, _report: &EpisodeReport, _latest: Option<&Evaluation>) {
///         self.episodes.fetch_add(1, Ordering::Relaxed);
///     }
///     fn stop_requested(&self) -> bool {
///         self.stop.load(Ordering::Relaxed)
///     }
/// }
///
/// let counter = Counter::default();
/// assert!(counter.check_stop("the setup").is_ok());
/// counter.stop.store(true, Ordering::Relaxed);
/// assert!(counter.check_stop("the setup").is_err());
/// ```
pub trait Monitor: Send + Sync {
    /// A run starts at `episode` (0, or where a resumed run stands) of `budget` episodes.
    fn start(&self, _episode: u64, _budget: u64) {}
    /// An episode ended; `latest` is the run's latest evaluation, where it has one.
    fn episode(&self, _report: &EpisodeReport, _latest: Option<&Evaluation>) {}
    /// Whether the user asked to stop. A run stops after the current episode (checkpointed);
    /// a setup stops at its next [`Monitor::check_stop`]. Polled often, so it should be cheap.
    fn stop_requested(&self) -> bool {
        false
    }
    /// Something the user should know that does not stop the run (a run that may outgrow the
    /// memory).
    fn warning(&self, _message: &str) {}
    /// Longer work begins its next stage, `what` (a study's title, a slow setup step).
    fn stage(&self, _what: &str) {}

    /// `Err(Error::Cancelled)` naming `during` once the stop was asked for: what long work
    /// outside the loop calls between its steps.
    fn check_stop(&self, during: &str) -> Result<()> {
        if self.stop_requested() {
            Err(Error::Cancelled {
                during: during.into(),
            })
        } else {
            Ok(())
        }
    }
}

/// The monitor of work nobody watches: it never asks to stop.
#[derive(Clone, Copy, Debug, Default)]
pub struct Unwatched;

impl Monitor for Unwatched {}

impl<M: Monitor + ?Sized> Monitor for Arc<M> {
    fn start(&self, episode: u64, budget: u64) {
        (**self).start(episode, budget)
    }
    fn episode(&self, report: &EpisodeReport, latest: Option<&Evaluation>) {
        (**self).episode(report, latest)
    }
    fn stop_requested(&self) -> bool {
        (**self).stop_requested()
    }
    fn warning(&self, message: &str) {
        (**self).warning(message)
    }
    fn stage(&self, what: &str) {
        (**self).stage(what)
    }
}

/// A [`Monitor`] in the babbling loop: an observer (register it at
/// [`Frequency::Always`](super::Frequency::Always)) that shows the monitor every episode with
/// the latest evaluation of `evaluations`, and stops the run when the monitor asks.
pub struct Watch {
    monitor: Arc<dyn Monitor>,
    evaluations: Option<EvaluationLog>,
}

impl Watch {
    /// Watches a run by `monitor`, showing it the evaluations of `evaluations` (the log an
    /// [`Evaluator`](crate::evaluation::Evaluator) writes), if any.
    pub fn new(monitor: Arc<dyn Monitor>, evaluations: Option<EvaluationLog>) -> Self {
        Watch {
            monitor,
            evaluations,
        }
    }
}

impl<B: ?Sized> Observer<B> for Watch {
    fn episode(&mut self, _babbler: &B, report: &EpisodeReport) -> Result<Control> {
        let latest = self.evaluations.as_ref().and_then(EvaluationLog::latest);
        self.monitor.episode(report, latest.as_ref());
        Ok(if self.monitor.stop_requested() {
            Control::Stop
        } else {
            Control::Continue
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

    #[derive(Default)]
    struct Flag {
        stop: AtomicBool,
        seen: AtomicU64,
    }
    impl Monitor for Flag {
        fn episode(&self, report: &EpisodeReport, _latest: Option<&Evaluation>) {
            self.seen.store(report.episode, Ordering::Relaxed);
        }
        fn stop_requested(&self) -> bool {
            self.stop.load(Ordering::Relaxed)
        }
    }

    #[test]
    fn a_setup_stops_only_once_the_monitor_asks() {
        assert!(Unwatched.check_stop("setup").is_ok());
        let flag = Arc::new(Flag::default());
        assert!(flag.check_stop("setup").is_ok());
        flag.stop.store(true, Ordering::Relaxed);
        let e = flag.check_stop("the reach raster").unwrap_err();
        assert!(matches!(e, Error::Cancelled { .. }));
        assert!(e.to_string().contains("the reach raster"), "{e}");
    }

    #[test]
    fn a_watch_passes_episodes_on_and_stops_when_asked() {
        let flag = Arc::new(Flag::default());
        let mut watch = Watch::new(flag.clone(), None);
        let report = EpisodeReport {
            episode: 7,
            ..EpisodeReport::default()
        };
        assert_eq!(watch.episode(&(), &report).unwrap(), Control::Continue);
        assert_eq!(flag.seen.load(Ordering::Relaxed), 7);
        flag.stop.store(true, Ordering::Relaxed);
        assert_eq!(watch.episode(&(), &report).unwrap(), Control::Stop);
    }
}
