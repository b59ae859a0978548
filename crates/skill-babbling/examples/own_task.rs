//! Bring your own task: register it once, and the harness (run folders with checkpoints and
//! resume, trials, skill files and their queries) runs it like the paper's tasks.
//!
//! The task: a camera on a pan-tilt-pan head pointing at a wall 1 m away (three joint angles, a
//! 2-D outcome where the optical axis meets the wall), with a grid of test targets on the wall.
//!
//! Run with `cargo run --release --example own_task`.

use serde::{Deserialize, Serialize};
use skill_babbling::core::{ActionBounds, Monitor, Plant, Rollout};
use skill_babbling::evaluation::TestSet;
use skill_babbling::experiments::{Config, RunOptions, Skill, run};
use skill_babbling::tasks::{Resolved, RunPreset, RunView, Sizes, Task, TaskSetup, registry};
use std::sync::Arc;

/// The plant: joints 1 and 3 both pan, so the inverse problem is redundant.
struct PanTiltPan {
    joints: ActionBounds,
}

impl Plant for PanTiltPan {
    fn action_dim(&self) -> usize {
        3
    }
    fn outcome_dim(&self) -> usize {
        2
    }
    fn action_bounds(&self) -> Option<&ActionBounds> {
        Some(&self.joints)
    }
    fn rollout(&self, q: &[f64]) -> Rollout {
        let pan = q[0] + q[2];
        let tilt = q[1];
        Rollout::outcome(vec![pan.tan(), tilt.tan() / pan.cos()])
    }
}

/// The task's own settings: written as `[camera]` in a settings file, checked by `resolve`.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
struct CameraSettings {
    /// Half the range of each joint, radians.
    range: f64,
}

impl Default for CameraSettings {
    fn default() -> Self {
        CameraSettings { range: 0.5 }
    }
}

#[derive(Clone, Debug, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct CameraFile {
    #[serde(default)]
    camera: CameraSettings,
}

struct CameraTask;

impl Task for CameraTask {
    type Settings = CameraFile;

    fn name(&self) -> &'static str {
        "camera"
    }
    fn about(&self) -> &'static str {
        "a pan-tilt-pan camera pointing at a wall (an example task)"
    }
    fn preset(&self) -> (RunPreset, CameraFile) {
        let run = RunPreset {
            episodes: 600,
            eval_every: 50,
            ..RunPreset::default()
        };
        (run, CameraFile::default())
    }
    fn resolve(&self, s: &mut CameraFile, _run: &RunView) -> skill_babbling::Result<Resolved> {
        skill_babbling::error::check::in_range("camera.range", s.camera.range, 0.1, 1.2)?;
        Ok(Resolved::isotropic(0.05))
    }
    fn sizes(&self, _s: &CameraFile) -> Sizes {
        Sizes {
            action_dim: 3,
            outcome_dim: 2,
            outcome_ball: None,
        }
    }
    fn plant(&self, s: &CameraFile) -> skill_babbling::Result<Arc<dyn Plant>> {
        let r = s.camera.range;
        Ok(Arc::new(PanTiltPan {
            joints: ActionBounds::new(vec![-r; 3], vec![r; 3])?,
        }))
    }
    fn setup(&self, s: &CameraFile, _monitor: &dyn Monitor) -> skill_babbling::Result<TaskSetup> {
        // Test targets: a 5 × 5 grid on the wall within reach of the joints.
        let side: Vec<f64> = (0..5).map(|i| -0.4 + 0.2 * i as f64).collect();
        let targets = side
            .iter()
            .flat_map(|&x| side.iter().map(move |&y| vec![x, y]))
            .collect();
        let set = TestSet {
            targets,
            spacing: 0.2,
            margin: 0.0,
            name: "wall5x5".into(),
            point_dim: None,
        };
        // The demonstration: looking straight ahead.
        Ok(TaskSetup::new(self.plant(s)?, vec![0.0; 3], vec![set]))
    }
}

fn main() -> skill_babbling::Result<()> {
    // The one line that makes the task known to the run folder, trials and skill files.
    registry().register(CameraTask)?;

    let config = Config::from_toml("camera", "seed = 3\n[camera]\nrange = 0.6\n")?.resolve()?;
    let out = std::env::temp_dir().join(format!("own-task-{}", std::process::id()));
    let summary = run(
        config,
        &RunOptions {
            out: out.clone(),
            force: true,
            ..RunOptions::default()
        },
    )?;
    let error = &summary.final_evaluation.as_ref().expect("evaluated").sets[0].error;
    println!(
        "{} episodes, {} prototypes, median error {:.2} cm on the wall grid",
        summary.episodes,
        summary.prototypes,
        100.0 * error.median
    );

    // The run folder's skill answers queries, executing the task's plant.
    let skill = Skill::load(&out)?;
    let answer = skill.query(&[0.3, -0.2])?;
    println!(
        "target (0.3, -0.2) -> joints {:.3?} -> error {:.2} cm",
        answer.action,
        100.0 * answer.error.unwrap_or(f64::NAN)
    );
    std::fs::remove_dir_all(&out).ok();
    Ok(())
}
