//! The saved skill (`skill.json`): the learned inverse and workspace models with the settings
//! they were learned with, and `skill-babbling query` on it.

use crate::config::Config;
use crate::config::Experiment;
use crate::files::{read_json, write_json};
use crate::learner::Model;
use crate::task::Task;
use anyhow::{Context, Result, bail};
use serde::{Deserialize, Serialize};
use skill_babbling::core::{InverseModel, Prototypes, WorkspaceModel};
use skill_babbling::evaluation::metrics::{execute, outcome_error};
use skill_babbling::tasks::bin_picking::kuka;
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
    pub model: Model,
    /// The explored workspace.
    pub workspace: Prototypes,
}

/// The answer to one query.
#[derive(Serialize)]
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
#[derive(Serialize)]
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
    pub fn new(settings: &Config, model: Model, workspace: Prototypes) -> Skill {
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

    /// Loads the skill saved in the run folder `dir`, checking that it is one.
    pub fn load(dir: &Path) -> Result<Skill> {
        let path = dir.join("skill.json");
        if !path.exists() {
            bail!(
                "no saved skill at {}: run `skill-babbling run <experiment> --out {}` first",
                path.display(),
                dir.display()
            );
        }
        let skill: Skill = read_json(&path, "skill file")?;
        if skill.format != FORMAT || skill.version != VERSION {
            bail!(
                "{} is a `{}` v{} file, expected `{FORMAT}` v{VERSION}",
                path.display(),
                skill.format,
                skill.version
            );
        }
        skill
            .model
            .validate()
            .and_then(|_| skill.workspace.validate())
            .with_context(|| format!("{} is corrupt", path.display()))?;
        let (m, n) = (skill.model.input_dim(), skill.model.output_dim());
        let plant = Task::plant(&skill.settings)
            .context("the skill's settings do not describe a valid task")?;
        if plant.outcome_dim() != m || plant.action_dim() != n || skill.workspace.dim() != m {
            bail!(
                "{} is corrupt: its models do not fit its task",
                path.display()
            );
        }
        Ok(skill)
    }

    /// Asks the skill for `target`: the action, what it reaches, and whether the target was explored.
    pub fn query(&self, target: &[f64]) -> Result<Answer> {
        let m = self.model.input_dim();
        if target.len() != m {
            bail!(
                "the target has {} value(s), but this {} skill takes {m} (comma-separated)",
                target.len(),
                self.settings.experiment.name()
            );
        }
        if let Some(v) = target.iter().find(|v| !v.is_finite()) {
            bail!("the target contains {v}: only finite numbers are allowed");
        }
        let plant = Task::plant(&self.settings)?;
        let mut action = vec![0.0; plant.action_dim()];
        let rollout = execute(&*plant, &self.model, target, &mut action);
        let (reached, feasible) = (rollout.outcome, rollout.feasible);
        // The same error as the evaluation: per via point (16) for via-point skills, else (8).
        let point_dim = (self.settings.experiment == Experiment::ViaPoints).then_some(2);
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

    /// Where the bin-picking robot's tool is at posture `q`, and whether it collides. A joint
    /// vector of the wrong length, non-finite or outside the joint ranges is an error.
    pub fn posture(&self, q: &[f64]) -> Result<PostureAnswer> {
        if self.settings.experiment != Experiment::BinPicking {
            bail!(
                "--posture applies to bin-picking skills; this is a {} skill (use --target)",
                self.settings.experiment.name()
            );
        }
        kuka::check_posture(q)?;
        let task = crate::task::bin_task()?;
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

/// Parses comma-separated numbers given to `flag`, e.g. `--target 0.5,0.3`.
pub fn parse_values(flag: &str, text: &str) -> Result<Vec<f64>> {
    text.split(',')
        .map(|s| {
            s.trim().parse::<f64>().map_err(|_| {
                anyhow::anyhow!(
                    "{flag} `{text}`: `{}` is not a number (expected comma-separated numbers, \
                     e.g. 0.5,0.3)",
                    s.trim()
                )
            })
        })
        .collect()
}

fn fmt(v: &[f64]) -> String {
    v.iter()
        .map(|x| format!("{x:.4}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// Prints an answer for a person.
pub fn print_answer(a: &Answer) {
    println!("target     ({})", fmt(&a.target));
    println!("action     ({})", fmt(&a.action));
    println!("reached    ({})  error {:.4}", fmt(&a.reached), a.error);
    println!(
        "workspace  {} (nearest prototype {:.4} away, γ = {})",
        if a.inside_workspace {
            "inside the explored workspace"
        } else {
            "OUTSIDE the explored workspace: expect a large error"
        },
        a.nearest_prototype,
        a.gamma
    );
    if !a.feasible {
        println!("motion     COLLIDES or leaves the joint ranges");
    }
}

/// Prints a posture check for a person.
pub fn print_posture(a: &PostureAnswer) {
    println!("posture    ({})", fmt(&a.posture));
    println!(
        "tool point ({}){}",
        fmt(&a.tool_point),
        if a.in_bin { "  inside the bin" } else { "" }
    );
    println!(
        "clearance  {:.4} m: {}",
        a.clearance,
        if a.collision_free {
            "collision-free"
        } else {
            "COLLIDES with the cell"
        }
    );
}
