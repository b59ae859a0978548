//! The paper's whole evaluation as one job (`skill-babbling reproduce`). This is the one
//! module above the harness that names the paper's tasks: its studies are the paper's, so
//! they are written here as the paper has them, and reach each task through the registry
//! like any user's study.
//!
//! The suite: every experiment of
//! Sects. 4-5 with the paper's trial counts, run one study after another in one folder, and
//! every number the paper reports read back from the results, beside the paper's value.
//!
//! A [`ReproducePlan`] lists the studies; [`run_reproduce`] runs them (each study's trials as
//! one pool of threads, so that its wall time and peak memory are its own) and returns the
//! [`Reproduction`]: the rows of the report, the time and memory of each study and the appendix
//! of all 30 LASA shapes. Drawing figures and writing the report is the caller's (the CLI's).
//! Like every study of this crate it resumes: finished studies are kept, the unfinished one
//! continues from its trials' checkpoints.
//!
//! In three parts: [`plan`] (the studies and their settings), [`run`] (running them, their time
//! and memory) and [`report`] (the paper's numbers beside the measured ones, and the
//! differences from the paper, whose prose is `differences.md`).

use crate::core::Monitor;
use crate::error::{Error, Result};
use crate::experiments::config::Config;
use crate::experiments::files::{claim, read_json, write_json};
use crate::experiments::scaling::{self, LinearFit, ScalingPlan, Threshold};
use crate::experiments::trials::{self, Aggregate, Spread, TrialsOptions, TrialsPlan};
use crate::learners::LearnerKind;
use crate::tasks::lasa;
use crate::tasks::via_points::{ViaSettings, via_task};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::Arc;

pub mod plan;
pub mod report;
pub mod run;

pub use plan::*;
pub use report::*;
pub use run::*;

/// The format name of `reproduce.json`.
pub const FORMAT: &str = "skill-babbling/reproduction";

#[cfg(test)]
mod tests {
    use super::*;

    /// Every paper value the report's rows use is in `paper_values.toml`.
    #[test]
    fn every_paper_value_is_in_its_data_file() {
        let source = include_str!("report.rs");
        let mut keys = 0;
        for (call, is_number) in [("paper(\"", false), ("paper_number(&format!(\"", true)] {
            for part in source.split(call).skip(1) {
                let key = part.split('"').next().unwrap();
                if is_number {
                    // `via.{id}`: every via study's id.
                    for id in [
                        "via-arc",
                        "via-s",
                        "via-m",
                        "via-lasa-angle",
                        "via-lasa-sshape",
                        "via-lasa-wshape",
                    ] {
                        assert!(
                            report::paper_number(&format!("via.{id}")).is_finite(),
                            "{id}"
                        );
                    }
                } else if !key.contains('{') && !key.is_empty() {
                    assert_ne!(
                        report::paper(key),
                        "?",
                        "`{key}` missing from paper_values.toml"
                    );
                }
                keys += 1;
            }
        }
        assert!(keys >= 12, "found {keys} paper values");
    }

    /// The differences' prose reads from `differences.md`, every topic with its text.
    #[test]
    fn the_differences_read_from_their_markdown_file() {
        let d = differences();
        assert_eq!(d.len(), 9);
        assert_eq!(d[0].topic, "Height task: the direction criterion");
        for x in d {
            assert!(x.text.len() > 80 && !x.text.contains('\n'), "{x:?}");
        }
    }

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
