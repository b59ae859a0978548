//! The saved skill (`skill.json`): the learned inverse and workspace models with the settings
//! they were learned with, and queries on it.

use super::config::{Config, ExperimentKind};
use super::experiment::plant_of;
use super::files::{read_json, write_json};
use super::tasks::{bin_task, via_task};
use crate::core::{InverseModel, Prototypes, Rows, WorkspaceModel, predict_clipped};
use crate::error::{Error, Result};
use crate::evaluation::metrics::{execute, outcome_error};
use crate::learners::AnyModel;
use crate::tasks::bin_picking::kuka;
use serde::{Deserialize, Serialize};
use std::path::Path;

const FORMAT: &str = "skill-babbling/skill";
const VERSION: u32 = 1;

/// A learned skill as saved after a run.
#[derive(Serialize, Deserialize)]
pub struct Skill {
    format: String,
    version: u32,
    /// The settings of the run that learned it.
    pub settings: Config,
    /// The inverse model `g`.
    pub model: AnyModel,
    /// The explored workspace.
    pub workspace: Prototypes,
}

/// The answer to one query.
#[derive(Clone, Debug, Serialize)]
pub struct Answer {
    /// The asked target.
    pub target: Vec<f64>,
    /// `g(target)`, clipped to the plant's action bounds (the action that would be executed).
    pub action: Vec<f64>,
    /// What that action reaches on the plant.
    pub reached: Vec<f64>,
    /// Distance between target and reached outcome.
    pub error: f64,
    /// Whether the target lies inside the explored workspace.
    pub inside_workspace: bool,
    /// Distance from the target to the nearest prototype.
    pub nearest_prototype: f64,
    /// Radius γ of the workspace model's spheres.
    pub gamma: f64,
    /// Whether the motion kept the plant's constraints (bin picking: no collision and inside the
    /// joint ranges at every step).
    pub feasible: bool,
}

/// The answer to `query --posture` (bin picking).
#[derive(Clone, Debug, Serialize)]
pub struct PostureAnswer {
    /// The joint angles, radians.
    pub posture: Vec<f64>,
    /// The tool point there, metres.
    pub tool_point: Vec<f64>,
    /// Smallest distance of the robot's capsules to the cell (negative: penetration), metres.
    pub clearance: f64,
    /// Whether the posture is free of collisions.
    pub collision_free: bool,
    /// Whether the tool point lies inside the bin.
    pub in_bin: bool,
}

impl Skill {
    /// Packs learned models with their settings.
    pub fn new(settings: &Config, model: AnyModel, workspace: Prototypes) -> Skill {
        Skill {
            format: FORMAT.into(),
            version: VERSION,
            settings: settings.clone(),
            model,
            workspace,
        }
    }

    /// Writes the skill to `path` (atomically).
    pub fn save(&self, path: &Path) -> Result<()> {
        write_json(path, self)
    }

    /// Loads the skill saved in the run folder `dir` (or the skill file `dir` itself),
    /// checking that it is one and that its models fit its task.
    pub fn load(dir: &Path) -> Result<Skill> {
        let path = if dir.is_dir() {
            dir.join("skill.json")
        } else {
            dir.to_path_buf()
        };
        if !path.exists() {
            return Err(Error::Config(format!(
                "no saved skill at {}: run `skill-babbling run <experiment> --out {}` first",
                path.display(),
                dir.display()
            )));
        }
        let skill: Skill = read_json(&path, "skill file")?;
        if skill.format != FORMAT || skill.version != VERSION {
            return Err(Error::file(
                &path,
                "skill file",
                format!(
                    "a `{}` v{} file, expected `{FORMAT}` v{VERSION}",
                    skill.format, skill.version
                ),
            ));
        }
        let corrupt = |e: Error| Error::file(&path, "skill file", format!("it is corrupt: {e}"));
        skill.model.check().map_err(corrupt)?;
        skill.workspace.check().map_err(corrupt)?;
        if skill.workspace.is_empty() {
            return Err(corrupt(Error::IncompatibleState(
                "its workspace model holds no prototype".into(),
            )));
        }
        let (m, n) = (skill.model.input_dim(), skill.model.output_dim());
        let plant = plant_of(&skill.settings).map_err(|e| {
            Error::file(
                &path,
                "skill file",
                format!("its settings describe no valid task: {e}"),
            )
        })?;
        if plant.outcome_dim() != m || plant.action_dim() != n || skill.workspace.dim() != m {
            return Err(corrupt(Error::IncompatibleState(
                "its models do not fit its task".into(),
            )));
        }
        Ok(skill)
    }

    /// The actions for every row of `targets` (K × M): `g(x)` clipped to the plant's bounds,
    /// K × N.
    pub fn predict(&self, targets: &Rows) -> Result<Rows> {
        let plant = plant_of(&self.settings)?;
        predict_clipped(&self.model, plant.action_bounds(), targets)
    }

    /// For every row of `targets` (K × M), whether it lies inside the explored workspace
    /// (within γ of a prototype).
    pub fn inside(&self, targets: &Rows) -> Result<Vec<bool>> {
        if targets.cols() != self.workspace.dim() {
            return Err(Error::dimension(
                "targets (columns)",
                self.workspace.dim(),
                targets.cols(),
            ));
        }
        Ok(targets.iter().map(|x| self.workspace.contains(x)).collect())
    }

    /// Asks the skill for `target`: the action, what it reaches, and whether the target was explored.
    pub fn query(&self, target: &[f64]) -> Result<Answer> {
        let m = self.model.input_dim();
        if target.len() != m {
            return Err(Error::Config(format!(
                "the target has {} value(s), but this {} skill takes {m} (comma-separated)",
                target.len(),
                self.settings.experiment.name()
            )));
        }
        if let Some(v) = target.iter().find(|v| !v.is_finite()) {
            return Err(Error::setting("target", v, "finite numbers only"));
        }
        let plant = plant_of(&self.settings)?;
        let mut action = vec![0.0; plant.action_dim()];
        let rollout = execute(&*plant, &self.model, target, &mut action);
        let (reached, feasible) = (rollout.outcome, rollout.feasible);
        // The same error as the evaluation: per via point (16) for via-point skills, else (8).
        let point_dim = self.point_dim()?;
        let error = outcome_error(&reached, target, point_dim);
        Ok(Answer {
            target: target.to_vec(),
            action,
            reached,
            error,
            inside_workspace: self.workspace.contains(target),
            nearest_prototype: self.workspace.nearest_distance(target),
            gamma: self.workspace.radius(),
            feasible,
        })
    }

    /// The point dimension of the skill's test sets: the error of a via-point skill is per via
    /// point (16), that of the others over the whole outcome (8).
    fn point_dim(&self) -> Result<Option<usize>> {
        Ok(match self.settings.experiment {
            ExperimentKind::ViaPoints => {
                let via = self.settings.via.clone().unwrap_or_default();
                via_task(&via)?.test_set().point_dim
            }
            _ => None,
        })
    }

    /// Where the bin-picking robot's tool is at posture `q`, and whether it collides. A joint
    /// vector of the wrong length, non-finite or outside the joint ranges is an error.
    pub fn posture(&self, q: &[f64]) -> Result<PostureAnswer> {
        if self.settings.experiment != ExperimentKind::BinPicking {
            return Err(Error::Config(format!(
                "a posture query applies to bin-picking skills; this is a {} skill (query a target)",
                self.settings.experiment.name()
            )));
        }
        kuka::check_posture(q)?;
        let task = bin_task()?;
        let frames = task.robot().frames(q)?;
        let tool = frames[frames.len() - 1];
        Ok(PostureAnswer {
            posture: q.to_vec(),
            tool_point: tool.to_vec(),
            clearance: task.cell().clearance(&frames),
            collision_free: !task.cell().collides(&frames),
            in_bin: task.cell().in_bin(tool),
        })
    }
}
