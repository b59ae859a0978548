//! Helpers shared by the integration tests.

use skill_babbling::core::EpisodeReport;

/// Everything of a report but its timing, for comparing runs.
pub fn record(r: &EpisodeReport) -> String {
    format!(
        "{} {:?} {:?} {:?} {:?} {:?} {:?} {:?} {} {} {}",
        r.episode,
        r.seed_index,
        r.seed,
        r.targets,
        r.actions,
        r.rollouts,
        r.weights,
        r.added,
        r.prototypes,
        r.invalid,
        r.learned
    )
}
