//! Observers of a run (argmin-style): each gets a start, an every-episode and a finish hook,
//! and is called at its own [`Frequency`]. Logging, progress, checkpoints, evaluation and
//! interruption are separate observers, registered in the order they should run.

use super::episode::{EpisodeReport, StopReason};
use crate::error::Result;

/// Returned by an observer: go on, or stop the run after this episode.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Control {
    /// Keep babbling.
    Continue,
    /// Stop after this episode (an interruption: a resume goes on from here).
    Stop,
    /// Stop after this episode because the run is done: its evaluations stopped improving.
    /// It ends as at the end of its budget ([`StopReason::Plateau`]).
    Plateau,
}

/// Watches a run: progress display, logging, checkpoints, evaluation.
///
/// `B` is the babbler type, so that an observer can query the model and the workspace; it gets
/// no access to the run's random stream, so observing never changes a run.
///
/// ```
/// use skill_babbling::core::{
///     Control, EpisodeReport, InverseModel, Observer, SkillBabbler, WorkspaceModel,
/// };
///
/// /// Stops a run once its workspace model holds `max` prototypes.
/// struct Enough {
///     max: usize,
/// }
/// impl<G: InverseModel, W: WorkspaceModel> Observer<SkillBabbler<G, W>> for Enough {
///     fn episode(
///         &mut self,
///         b: &SkillBabbler<G, W>,
///         _report: &EpisodeReport,
///     ) -> skill_babbling::Result<Control> {
///         Ok(if b.workspace().len() >= self.max { Control::Stop } else { Control::Continue })
///     }
/// }
/// ```
///
/// [`SkillBabbler::run`](super::SkillBabbler::run) shows one registered with its frequency.
pub trait Observer<B: ?Sized> {
    /// Called once before the first episode of a run (also of a resumed one).
    fn start(&mut self, _babbler: &B) -> Result<()> {
        Ok(())
    }
    /// Called after the episodes its [`Frequency`] selects.
    fn episode(&mut self, babbler: &B, report: &EpisodeReport) -> Result<Control>;
    /// Called once when the run ends, with the reason (not when an error ends it).
    fn finish(&mut self, _babbler: &B, _reason: StopReason) -> Result<()> {
        Ok(())
    }
}

impl<B: ?Sized, T: Observer<B> + ?Sized> Observer<B> for &mut T {
    fn start(&mut self, babbler: &B) -> Result<()> {
        (**self).start(babbler)
    }
    fn episode(&mut self, babbler: &B, report: &EpisodeReport) -> Result<Control> {
        (**self).episode(babbler, report)
    }
    fn finish(&mut self, babbler: &B, reason: StopReason) -> Result<()> {
        (**self).finish(babbler, reason)
    }
}

impl<B: ?Sized, T: Observer<B> + ?Sized> Observer<B> for Box<T> {
    fn start(&mut self, babbler: &B) -> Result<()> {
        (**self).start(babbler)
    }
    fn episode(&mut self, babbler: &B, report: &EpisodeReport) -> Result<Control> {
        (**self).episode(babbler, report)
    }
    fn finish(&mut self, babbler: &B, reason: StopReason) -> Result<()> {
        (**self).finish(babbler, reason)
    }
}

/// After which episodes an observer's [`Observer::episode`] hook runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Frequency {
    /// After every episode.
    Always,
    /// After episodes `n, 2n, 3n, …` (counted from the start of the run, not of a resume).
    Every(u64),
    /// Only the start and finish hooks.
    Never,
}

impl Frequency {
    /// Whether the hook runs after episode `episode` (1 for the first).
    pub fn is_due(self, episode: u64) -> bool {
        match self {
            Frequency::Always => true,
            Frequency::Every(n) => n > 0 && episode.is_multiple_of(n),
            Frequency::Never => false,
        }
    }
}

/// The observers of one run, each with its frequency, called in the order they were added.
pub struct Observers<'a, B: ?Sized> {
    list: Vec<(Box<dyn Observer<B> + 'a>, Frequency)>,
}

impl<B: ?Sized> Default for Observers<'_, B> {
    fn default() -> Self {
        Observers { list: Vec::new() }
    }
}

impl<'a, B: ?Sized> Observers<'a, B> {
    /// No observers.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds `observer`, called at `frequency` (pass `&mut obs` to keep using it afterwards).
    pub fn with(mut self, observer: impl Observer<B> + 'a, frequency: Frequency) -> Self {
        self.push(observer, frequency);
        self
    }

    /// Adds `observer`, called at `frequency`.
    pub fn push(&mut self, observer: impl Observer<B> + 'a, frequency: Frequency) {
        self.list.push((Box::new(observer), frequency));
    }

    /// Number of observers.
    pub fn len(&self) -> usize {
        self.list.len()
    }

    /// Whether there is none.
    pub fn is_empty(&self) -> bool {
        self.list.is_empty()
    }

    /// Runs every start hook.
    pub fn start(&mut self, babbler: &B) -> Result<()> {
        self.list.iter_mut().try_for_each(|(o, _)| o.start(babbler))
    }

    /// Runs the episode hooks that are due; [`Control::Stop`] if any asked to stop, else
    /// [`Control::Plateau`] if any said the run is done.
    pub fn episode(&mut self, babbler: &B, report: &EpisodeReport) -> Result<Control> {
        let mut control = Control::Continue;
        for (o, f) in &mut self.list {
            if !f.is_due(report.episode) {
                continue;
            }
            match o.episode(babbler, report)? {
                Control::Continue => {}
                Control::Stop => control = Control::Stop,
                Control::Plateau if control == Control::Continue => control = Control::Plateau,
                Control::Plateau => {}
            }
        }
        Ok(control)
    }

    /// Runs every finish hook.
    pub fn finish(&mut self, babbler: &B, reason: StopReason) -> Result<()> {
        self.list
            .iter_mut()
            .try_for_each(|(o, _)| o.finish(babbler, reason))
    }
}
