//! The saved skill (`skill.json`): the learned inverse and workspace models with the settings
//! they were learned with, and queries on it. One format for every babbler: a run of a
//! registered task (its settings, so the plant can be rebuilt and queries executed), and a
//! babbler on a plant of its own, built by hand in Rust or from Python (its babbling settings
//! and action bounds; queries then predict but cannot execute).

use super::config::Config;
use super::experiment::plant_of;
use super::files::{read_json, write_json};
use crate::core::predict_clipped;
use crate::core::{
    ActionBounds, ErrorMap, InverseModel, Plant, Prototypes, Rows, WorkspaceModel,
    calibration_targets,
};
use crate::core::{SkillBabbler, Strategy};
use crate::error::{Error, Result};
use crate::evaluation::metrics::{execute, outcome_error};
use crate::learners::AnyModel;
use serde::{Deserialize, Serialize};
use std::path::Path;
use std::sync::Arc;

const FORMAT: &str = "skill-babbling/skill";
/// Version 2 adds the babbler's own settings and makes the task's optional; version 1 files
/// (a task's settings, the models) still load.
const VERSION: u32 = 2;

/// The settings of the babbler that learned a skill: enough to describe it and to clip its
/// actions without a task.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BabblerSettings {
    /// R, rollouts per episode.
    pub rollouts: usize,
    /// σ_tsk, the targets' spread around the seed, outcome unit.
    pub sigma_task: f64,
    /// γ, the workspace model's radius, outcome unit.
    pub gamma: f64,
    /// The action bounds the babbler clipped to (length N each), where it had them.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bounds: Option<ActionBounds>,
    /// Episodes babbled.
    pub episodes: u64,
    /// The learner's name (`elm`, `llm`, `hybrid`).
    pub learner: String,
    /// The exploration strategy's name (`skill-babbling`, `goal-babbling`, …; absent in files
    /// written before strategies could be chosen: the paper's).
    #[serde(default = "paper_strategy")]
    pub strategy: String,
    /// Settings of the binding that built the babbler (Python's constructor arguments), as
    /// it wrote them; the library keeps them unread.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub binding: Option<serde_json::Value>,
}

fn paper_strategy() -> String {
    "skill-babbling".into()
}

impl BabblerSettings {
    /// The settings of `babbler`, whose model is `model`.
    fn of<G: InverseModel, S: Strategy>(
        babbler: &SkillBabbler<G, Prototypes, S>,
        model: &AnyModel,
    ) -> BabblerSettings {
        BabblerSettings {
            rollouts: babbler.params().rollouts,
            sigma_task: babbler.params().sigma_task,
            gamma: babbler.workspace().radius(),
            bounds: babbler.bounds().cloned(),
            episodes: babbler.episode(),
            learner: model.kind().name().into(),
            strategy: babbler.strategy().name().into(),
            binding: None,
        }
    }
}

/// A learned skill as saved after a run.
#[derive(Serialize, Deserialize)]
pub struct Skill {
    format: String,
    version: u32,
    /// The settings of the run that learned it, where it ran on a registered task; `None` for
    /// a babbler on a plant of its own.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub settings: Option<Config>,
    /// The babbler's own settings (`None` in version-1 files).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub babbler: Option<BabblerSettings>,
    /// The inverse model `g`.
    pub model: AnyModel,
    /// The explored workspace.
    pub workspace: Prototypes,
    /// The errors the probes measured, for [`Skill::expected_error`] (absent in files of runs
    /// without probes, and in files written before them).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub errors: Option<ErrorMap>,
}

/// The answer to one query.
#[derive(Clone, Debug, Serialize)]
pub struct Answer {
    /// The asked target.
    pub target: Vec<f64>,
    /// `g(target)`, clipped to the plant's action bounds (the action that would be executed).
    pub action: Vec<f64>,
    /// What that action reaches on the plant; `None` for a skill without a task (its plant is
    /// the user's).
    pub reached: Option<Vec<f64>>,
    /// Distance between target and reached outcome (`None` without a task).
    pub error: Option<f64>,
    /// Whether the target lies inside the explored workspace.
    pub inside_workspace: bool,
    /// Distance from the target to the nearest prototype.
    pub nearest_prototype: f64,
    /// The error expected at the target ([`Skill::expected_error`]); `None` for a skill
    /// learned without probes.
    pub expected_error: Option<f64>,
    /// Radius γ of the workspace model's spheres.
    pub gamma: f64,
    /// Whether the motion kept the plant's constraints (bin picking: no collision and inside the
    /// joint ranges at every step); `None` without a task.
    pub feasible: Option<bool>,
}

impl Skill {
    /// Packs learned models with the settings of the task's run that learned them.
    pub fn new(settings: &Config, model: AnyModel, workspace: Prototypes) -> Skill {
        Skill {
            format: FORMAT.into(),
            version: VERSION,
            settings: Some(settings.clone()),
            babbler: None,
            model,
            workspace,
            errors: None,
        }
    }

    /// The skill of `babbler` (with any of the library's learners), learned on the
    /// registered task of `settings` (a run) or, with `None`, on a plant of the user's own.
    ///
    /// ```
    /// use skill_babbling::core::{
    ///     BabblingParams, Check, Demonstration, GaussianNoise, Prototypes, SkillBabbler,
    /// };
    /// use skill_babbling::experiments::Skill;
    /// use skill_babbling::learners::ElmParams;
    ///
    /// let arm = |q: &[f64]| vec![q[0].cos() + (q[0] + q[1]).cos(), q[0].sin() + (q[0] + q[1]).sin()];
    /// let babbler = SkillBabbler::builder(
    ///     BabblingParams::new(10, 0.075).check()?,
    ///     ElmParams::default().check()?,
    ///     Prototypes::new(2, 0.1)?,
    ///     GaussianNoise::isotropic(0.1)?,
    /// )
    /// .start(Demonstration::new(vec![0.5, 1.0], arm(&[0.5, 1.0])))?;
    /// let path = std::env::temp_dir().join(format!("doc-skill-{}.json", std::process::id()));
    /// Skill::of_babbler(&babbler, None).save(&path)?;
    /// let skill = Skill::load(&path)?;
    /// assert_eq!(skill.task_name(), None);
    /// assert!(skill.query(&[1.0, 1.0])?.reached.is_none()); // no plant to execute on
    /// # std::fs::remove_file(&path).ok();
    /// # Ok::<(), skill_babbling::Error>(())
    /// ```
    pub fn of_babbler<G: InverseModel + Clone + Into<AnyModel>, S: Strategy>(
        babbler: &SkillBabbler<G, Prototypes, S>,
        settings: Option<&Config>,
    ) -> Skill {
        let model: AnyModel = babbler.model().clone().into();
        Skill {
            format: FORMAT.into(),
            version: VERSION,
            settings: settings.cloned(),
            babbler: Some(BabblerSettings::of(babbler, &model)),
            model,
            workspace: babbler.workspace().clone(),
            // A measurement of an earlier model says nothing sure about this one.
            errors: babbler.current_error_map().cloned(),
        }
    }

    /// The task's settings, or an error saying that `what` needs a task.
    fn task_settings(&self, what: &str) -> Result<&Config> {
        self.settings.as_ref().ok_or_else(|| {
            Error::Config(format!(
                "{what} needs a skill learned on a registered task; this one was babbled on a \
                 plant of its own"
            ))
        })
    }

    /// The registered task's plant, where the skill has a task.
    pub fn plant(&self) -> Result<Option<Arc<dyn Plant>>> {
        self.settings.as_ref().map(plant_of).transpose()
    }

    /// The action bounds that its actions are clipped to: the task's plant's, or the
    /// babbler's own.
    pub fn bounds(&self) -> Result<Option<ActionBounds>> {
        Ok(match self.plant()? {
            Some(p) => p.action_bounds().cloned(),
            None => self.babbler.as_ref().and_then(|b| b.bounds.clone()),
        })
    }

    /// The task's name, or `None` for a skill of a plant of its own.
    pub fn task_name(&self) -> Option<&str> {
        self.settings.as_ref().map(|c| c.experiment.as_str())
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
        if skill.format != FORMAT || !(1..=VERSION).contains(&skill.version) {
            return Err(Error::file(
                &path,
                "skill file",
                format!(
                    "a `{}` v{} file, expected `{FORMAT}` v1 to v{VERSION}",
                    skill.format, skill.version
                ),
            ));
        }
        if skill.settings.is_none() && skill.babbler.is_none() {
            return Err(Error::file(
                &path,
                "skill file",
                "it holds neither a task's settings nor a babbler's",
            ));
        }
        let corrupt = |e: Error| Error::file(&path, "skill file", format!("it is corrupt: {e}"));
        skill.model.check().map_err(corrupt)?;
        skill.workspace.check().map_err(corrupt)?;
        if let Some(errors) = &skill.errors {
            errors.check().map_err(corrupt)?;
            if errors.dim() != skill.workspace.dim() || errors.is_empty() {
                return Err(corrupt(Error::IncompatibleState(
                    "its error map does not fit its workspace".into(),
                )));
            }
        }
        if skill.workspace.is_empty() {
            return Err(corrupt(Error::IncompatibleState(
                "its workspace model holds no prototype".into(),
            )));
        }
        let (m, n) = (skill.model.input_dim(), skill.model.output_dim());
        let plant = skill.plant().map_err(|e| {
            Error::file(
                &path,
                "skill file",
                format!("it is corrupt: its settings describe no valid task: {e}"),
            )
        })?;
        if let Some(plant) = plant
            && (plant.outcome_dim() != m || plant.action_dim() != n)
        {
            return Err(corrupt(Error::IncompatibleState(
                "its models do not fit its task".into(),
            )));
        }
        let bounds = skill.babbler.as_ref().and_then(|b| b.bounds.as_ref());
        if skill.workspace.dim() != m || bounds.is_some_and(|b| b.dim() != n) {
            return Err(corrupt(Error::IncompatibleState(
                "its models, workspace and action bounds do not fit together".into(),
            )));
        }
        Ok(skill)
    }

    /// The actions for every row of `targets` (K × M): `g(x)` clipped to the plant's bounds,
    /// K × N.
    pub fn predict(&self, targets: &Rows) -> Result<Rows> {
        predict_clipped(&self.model, self.bounds()?.as_ref(), targets)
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

    /// The error expected when the skill is asked for each row of `targets` (K × M),
    /// task-space units (length K): measured nearby by the run's probes, plus how far the
    /// target lies beyond the explored workspace ([`ErrorMap::expected_error`]). An error
    /// for a skill learned without probes.
    pub fn expected_error(&self, targets: &Rows) -> Result<Vec<f64>> {
        if targets.cols() != self.workspace.dim() {
            return Err(Error::dimension(
                "targets (columns)",
                self.workspace.dim(),
                targets.cols(),
            ));
        }
        crate::error::check::finite("targets", targets.as_slice())?;
        if self.errors.is_none() {
            return Err(Error::Config(
                "this skill has no expected error: it was learned without probes (`probes = \
                 0`); babble again with probes, or measure it with `Skill::calibrate`"
                    .into(),
            ));
        }
        Ok(targets
            .iter()
            .map(|x| self.expected_one(x).unwrap_or(f64::INFINITY))
            .collect())
    }

    /// Measures the skill on `plant` as a run does when it ends: `probes` probes per
    /// prototype (at least one), the actions clipped to the skill's bounds, executed in one
    /// batch (on rayon's pool with `parallel`); replaces the measured errors.
    pub fn calibrate(&mut self, plant: &dyn Plant, probes: usize, parallel: bool) -> Result<()> {
        let gamma = self.workspace.radius();
        let targets = calibration_targets(&self.workspace, gamma, probes.max(1));
        let actions = self.predict(&targets)?;
        let rollouts = plant.rollout_batch(actions.as_slice(), parallel)?;
        let point_dim = match &self.settings {
            Some(_) => self.point_dim()?,
            None => None,
        };
        let mut errors =
            ErrorMap::new(self.workspace.dim(), gamma, point_dim)?.with_neighbours(probes);
        let episode = self.babbler.as_ref().map_or(0, |b| b.episodes);
        for (x, r) in targets.iter().zip(&rollouts) {
            errors.push(x, &r.outcome, episode);
        }
        self.errors = (!errors.is_empty()).then_some(errors);
        Ok(())
    }

    fn expected_one(&self, x: &[f64]) -> Option<f64> {
        self.errors
            .as_ref()?
            .expected_error(x, self.workspace.nearest_distance(x))
    }

    /// Asks the skill for `target`: the action, what it reaches, and whether the target was explored.
    pub fn query(&self, target: &[f64]) -> Result<Answer> {
        let m = self.model.input_dim();
        if target.len() != m {
            return Err(Error::Config(format!(
                "the target has {} value(s), but this {} skill takes {m} (comma-separated)",
                target.len(),
                self.task_name().unwrap_or("user plant's")
            )));
        }
        if let Some(v) = target.iter().find(|v| !v.is_finite()) {
            return Err(Error::setting("target", v, "finite numbers only"));
        }
        let (action, reached, error, feasible) = match self.plant()? {
            Some(plant) => {
                let mut action = vec![0.0; plant.action_dim()];
                let rollout = execute(&*plant, &self.model, target, &mut action);
                // The same error as the evaluation: per point (16) where the task's outcome
                // stacks points, else over the whole outcome (8).
                let error = outcome_error(&rollout.outcome, target, self.point_dim()?);
                (
                    action,
                    Some(rollout.outcome),
                    Some(error),
                    Some(rollout.feasible),
                )
            }
            None => {
                let t = Rows::new(m, target.to_vec())?;
                let y = self.predict(&t)?;
                (y.row(0).to_vec(), None, None, None)
            }
        };
        Ok(Answer {
            target: target.to_vec(),
            action,
            reached,
            error,
            inside_workspace: self.workspace.contains(target),
            nearest_prototype: self.workspace.nearest_distance(target),
            expected_error: self.expected_one(target),
            gamma: self.workspace.radius(),
            feasible,
        })
    }

    /// The point dimension of the skill's test sets: the error of a via-point skill is per via
    /// point (16), that of the others over the whole outcome (8).
    fn point_dim(&self) -> Result<Option<usize>> {
        let c = self.task_settings("the reaching error")?;
        c.task()?.point_dim(&c.task)
    }

    /// What the skill's plant does at action `q` itself (for the bin-picking robot: where its
    /// tool is at posture `q` and whether it collides), as the task describes it. A task
    /// without such a query, or a `q` the task refuses, is an error.
    pub fn posture(&self, q: &[f64]) -> Result<crate::tasks::PostureReport> {
        let c = self.task_settings("a posture query")?;
        c.task()?.posture(&c.task, q).unwrap_or_else(|| {
            Err(Error::Config(format!(
                "a posture query does not apply to {} skills (query a target)",
                c.experiment
            )))
        })
    }
}
