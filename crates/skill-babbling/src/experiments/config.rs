//! Experiment settings: the paper's presets, overridden by a TOML file and by the caller.
//!
//! Every default is the paper's value, with its source beside it; where the paper is silent,
//! the choice is explained in `docs/design.md`.

use crate::core::{BabblingParams, Check, Valid};
use crate::error::{Error, Result};
use crate::learners::{AnyLearner, ElmParams, HybridParams, InputScaling, LearnerKind, LlmParams};
use crate::strategies::{
    AdaptiveNoise, AnyStrategy, CompetenceSeeds, GoalBabblingParams, RandomGoalsParams,
    SaggRiacParams, StrategyKind, StrategySettings,
};
use crate::tasks::{DynTask, RunView, registry};
use serde::{Deserialize, Serialize};
use std::path::Path;
use std::sync::Arc;

/// An error about the settings as a whole (not one setting's range).
fn invalid(msg: impl Into<String>) -> Error {
    Error::Config(msg.into())
}

/// Every setting of one run. Written back, fully resolved, as `settings.toml`.
///
/// The task's own settings (`dof = 10`, `[via]`, `[bin]`) stand at the top level beside the
/// run's and are kept, as written, in [`Config::task`]; the task reads and checks them.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Config {
    /// Which task: a name in the [`registry`] (`planar-arm`, …).
    pub experiment: String,
    /// Seed of the run's random stream.
    pub seed: u64,
    /// Episode budget.
    pub episodes: u64,
    /// Stop earlier once the workspace model has not grown for this many episodes.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub patience: Option<u64>,
    /// Stop once this many evaluations in a row have not improved on the best median error of
    /// the primary test set (a plateau), if set.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub plateau: Option<u64>,
    /// Save the skill of the best evaluation (lowest median error on the primary test set) as
    /// `skill.json`, rather than the last one's.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub keep_best: bool,
    /// Fail once this many episodes in a row learned nothing (a plant whose every execution
    /// fails, criteria that reject everything).
    #[serde(default = "default_idle_limit")]
    pub idle_limit: u64,
    /// R, rollouts per episode.
    pub rollouts: usize,
    /// γ, radius of the workspace model's spheres.
    pub gamma: f64,
    /// σ_tsk, spread of targets around the seed (default 0.75 γ).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sigma_task: Option<f64>,
    /// σ_act, exploration noise in action space (planar arm default 0.2·√(10/N) rad).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sigma_act: Option<f64>,
    /// Evaluate every this many episodes.
    pub eval_every: u64,
    /// Run the rollouts of an episode in parallel.
    pub parallel: bool,
    /// Probes per prototype when the run ends: rollouts of the noise-free action at the
    /// prototypes and near them, whose errors give the skill's expected error
    /// (`docs/design.md` §6b; 0 to 100; 3; 0: none). Nothing is learned from them.
    #[serde(default = "default_probes", skip_serializing_if = "is_default_probes")]
    pub probes: usize,
    /// Also weigh rollouts by goal babbling's direction criterion (Rolf et al. 2010; not in the
    /// skill-babbling paper): a rollout whose outcome moved away from its target's direction
    /// counts less.
    #[serde(default)]
    pub direction: bool,
    /// Write a checkpoint (for `--resume`) every this many episodes...
    pub checkpoint_every: u64,
    /// ...but not more often than every this many seconds of wall time (0: at every
    /// `checkpoint_every` episodes). A checkpoint of the 10-joint arm is 1.4 MB, about 10 ms to
    /// write: at every 100 episodes that would slow a run by 40-90 %.
    #[serde(default = "default_checkpoint_seconds")]
    pub checkpoint_seconds: f64,
    /// Episodes after which the models and the episode's rollouts are saved in `snapshots/`
    /// (the arm-height figures use them).
    #[serde(default)]
    pub snapshots: Vec<u64>,
    /// The learner (default: the task preset's, the hybrid or the ELM; `elm`, `llm` and
    /// `hybrid` by name).
    pub learner: LearnerKind,
    /// ELM settings.
    pub elm: ElmParams,
    /// LLM settings; `radius` d defaults to `gamma`, as in the paper.
    pub llm: LlmParams,
    /// The hybrid's residual model (its ELM has the `[elm]` settings); `radius` d defaults to
    /// `gamma`, as the LLM's.
    #[serde(default)]
    pub hybrid: HybridParams,
    /// Whether `elm.input_range` still has its default, which the via-point task replaces by
    /// the paper's 2/V when resolving.
    #[serde(skip)]
    pub elm_range_default: bool,
    /// The exploration strategy (default: the paper's skill babbling; `docs/strategies.md`).
    #[serde(default)]
    pub strategy: StrategyKind,
    /// Competence-based seeds (`[competence-seeds]`; `competence-seeds` and
    /// `competence-adaptive`). The strategies' sections are written only where they differ
    /// from the defaults.
    #[serde(
        default,
        rename = "competence-seeds",
        skip_serializing_if = "is_default"
    )]
    pub competence_seeds: CompetenceSeeds,
    /// Adaptive exploration noise (`[adaptive-noise]`).
    #[serde(default, rename = "adaptive-noise", skip_serializing_if = "is_default")]
    pub adaptive_noise: AdaptiveNoise,
    /// Online goal babbling (`[goal-babbling]`).
    #[serde(default, rename = "goal-babbling", skip_serializing_if = "is_default")]
    pub goal_babbling: GoalBabblingParams,
    /// Random goals with nearest neighbours (`[random-goal-nn]`).
    #[serde(default, rename = "random-goal-nn", skip_serializing_if = "is_default")]
    pub random_goal_nn: RandomGoalsParams,
    /// SAGG-RIAC (`[sagg-riac]`).
    #[serde(default, rename = "sagg-riac", skip_serializing_if = "is_default")]
    pub sagg_riac: SaggRiacParams,
    /// The task's own settings, as written in the file (its keys at the top level); checked
    /// by the task.
    #[serde(flatten)]
    pub task: toml::Table,
}

fn is_default<T: Default + PartialEq>(value: &T) -> bool {
    *value == T::default()
}

/// The loop's default calibration probes per prototype.
pub(crate) fn default_probes() -> usize {
    BabblingParams::new(1, 1.0).probes
}

fn is_default_probes(value: &usize) -> bool {
    *value == default_probes()
}

fn default_idle_limit() -> u64 {
    200
}

fn default_checkpoint_seconds() -> f64 {
    5.0
}

pub use crate::tasks::planar_arm::MAX_DOF;

impl Config {
    /// The preset of the task named `experiment` (the paper's settings for the paper's
    /// tasks).
    pub fn preset(experiment: &str) -> Result<Config> {
        let task = registry().get(experiment)?;
        let (run, settings) = task.preset()?;
        // Where the paper gives no value, docs/design.md says why the default was chosen.
        Ok(Config {
            experiment: experiment.into(),
            seed: 1,
            episodes: run.episodes,
            // Alg. 1 line 17 stops when the workspace model stops growing; off by default so
            // that runs of one experiment have one length (docs/design.md §1).
            patience: None,
            plateau: None,
            keep_best: false,
            idle_limit: default_idle_limit(),
            rollouts: run.rollouts,
            gamma: run.gamma,
            // σ_tsk = 0.75 γ (docs/design.md §1).
            sigma_task: None,
            sigma_act: run.sigma_act,
            eval_every: run.eval_every,
            parallel: run.parallel,
            probes: default_probes(),
            direction: run.direction,
            checkpoint_every: run.checkpoint_every,
            checkpoint_seconds: default_checkpoint_seconds(),
            snapshots: run.snapshots,
            learner: run.learner,
            strategy: StrategyKind::SkillBabbling,
            competence_seeds: CompetenceSeeds::default(),
            adaptive_noise: AdaptiveNoise::default(),
            goal_babbling: GoalBabblingParams::default(),
            random_goal_nn: RandomGoalsParams::default(),
            sagg_riac: SaggRiacParams::default(),
            // Sect. 4.1 and Appendix: H = 250, ε = 0.001, λ = 1 − 1e−6, input weights in
            // [−2, 2], biases in [−1, 1].
            elm: ElmParams::default(),
            // Sect. 4.2: d = γ, η = 0.25.
            llm: LlmParams {
                radius: run.gamma,
                ..LlmParams::default()
            },
            // Not in the paper: the LLM's d = γ and η = 0.25 for the residual (docs/design.md
            // §2).
            hybrid: HybridParams {
                radius: run.gamma,
                ..HybridParams::default()
            },
            elm_range_default: true,
            task: settings,
        })
    }

    /// The registered task these settings are for.
    pub fn task(&self) -> Result<Arc<dyn DynTask>> {
        registry().get(&self.experiment)
    }

    /// The preset for `experiment`, overridden by the TOML file at `path` (if any).
    pub fn load(experiment: &str, path: Option<&Path>) -> Result<Config> {
        let Some(path) = path else {
            return Config::preset(experiment);
        };
        let text = std::fs::read_to_string(path)
            .map_err(|e| Error::io("cannot read config file", path, e))?;
        Config::from_toml(experiment, &text)
            .map_err(|e| invalid(format!("config file {}: {e}", path.display())))
    }

    /// The preset overridden by the settings in `text` (TOML); unknown keys are errors.
    pub fn from_toml(experiment: &str, text: &str) -> Result<Config> {
        let preset = Config::preset(experiment)?;
        let user: toml::Table = toml::from_str(text).map_err(|e| invalid(e.to_string()))?;
        if let Some(e) = user.get("experiment") {
            let Some(named) = e.as_str() else {
                return Err(invalid(format!(
                    "setting `experiment`: expected a task's name, found {e}"
                )));
            };
            if named != experiment {
                return Err(invalid(format!(
                    "the file is for experiment `{named}`, but `{experiment}` was asked for"
                )));
            }
        }
        let given = |section: &str, key: &str| {
            user.get(section)
                .and_then(|t| t.as_table())
                .is_some_and(|t| t.contains_key(key))
        };
        let radius_given = given("llm", "radius");
        let hybrid_radius_given = given("hybrid", "radius");
        let range_given = given("elm", "input_range");
        let mut merged = toml::Table::try_from(preset).map_err(|e| invalid(e.to_string()))?;
        merge(&mut merged, user);
        let mut config: Config = merged.try_into().map_err(|e| invalid(e.to_string()))?;
        // A key that is neither the run's nor the task's is an error naming it, and naming the
        // task it belongs to where it is another's.
        let own = preset_keys(experiment)?;
        for key in config.task.keys() {
            if own.contains(key) {
                continue;
            }
            for other in registry().all() {
                if other.name() != experiment && preset_keys(other.name())?.contains(key) {
                    let what = match &config.task[key] {
                        toml::Value::Table(_) => format!("the `[{key}]` settings apply"),
                        _ => format!("setting `{key}` applies"),
                    };
                    return Err(invalid(format!(
                        "{what} to {} only, not to {experiment}",
                        other.name()
                    )));
                }
            }
        }
        config.task()?.parse(&config.task)?;
        config.elm_range_default = !range_given;
        if !radius_given {
            config.llm.radius = config.gamma;
        }
        if !hybrid_radius_given {
            config.hybrid.radius = config.gamma;
        }
        Ok(config)
    }

    /// Fills in the settings whose defaults depend on others, then checks every range: only
    /// resolved, checked settings build an experiment.
    pub fn resolve(mut self) -> Result<Valid<Config>> {
        let task = self.task()?;
        let run = RunView {
            gamma: self.gamma,
            sigma_act: self.sigma_act,
        };
        let resolved = task.resolve(&mut self.task, &run)?;
        if let Some(sigma) = resolved.sigma_act {
            self.sigma_act.get_or_insert(sigma);
        }
        if let Some(region) = &resolved.target_box
            && self.elm.input_scaling.is_none()
        {
            self.elm.input_scaling = Some(InputScaling::of_box(region));
        }
        if self.elm_range_default && resolved.outcome_points > 1 {
            // The paper's ELM input range for V via points (Sect. 5.2.1).
            self.elm.input_range = 2.0 / resolved.outcome_points as f64;
        }
        self.sigma_task.get_or_insert(0.75 * self.gamma);
        self.elm_range_default = false;
        self.check()
    }

    /// σ_tsk as resolved (0.75 γ unless set, Sect. 4).
    pub fn sigma_task(&self) -> f64 {
        self.sigma_task.unwrap_or(0.75 * self.gamma)
    }

    /// The learner these settings select, checked.
    pub fn learner(&self) -> Result<AnyLearner> {
        AnyLearner::new(self.learner, &self.elm, &self.llm, &self.hybrid)
    }

    /// The exploration strategy these settings select, checked.
    pub fn strategy(&self) -> Result<AnyStrategy> {
        AnyStrategy::new(self.strategy, &self.strategy_settings())
    }

    /// Every strategy's settings, as [`AnyStrategy::new`] takes them.
    pub fn strategy_settings(&self) -> StrategySettings {
        StrategySettings {
            competence_seeds: self.competence_seeds.clone(),
            adaptive_noise: self.adaptive_noise.clone(),
            goal_babbling: self.goal_babbling.clone(),
            random_goal_nn: self.random_goal_nn.clone(),
            sagg_riac: self.sagg_riac.clone(),
        }
    }

    /// The resolved settings as TOML.
    pub fn to_toml(&self) -> Result<String> {
        toml::to_string(self).map_err(|e| invalid(e.to_string()))
    }
}

impl Check for Config {
    /// Checks resolved settings (see [`Config::resolve`]).
    fn check_ref(&self) -> Result<()> {
        fn at_least_one(name: &str, v: u64) -> Result<()> {
            if v < 1 {
                return Err(invalid(format!(
                    "invalid setting `{name}` = {v}: must be an integer >= 1"
                )));
            }
            Ok(())
        }
        at_least_one("episodes", self.episodes)?;
        // The loop's own checks of `rollouts` and `probes` (σ_tsk is checked once resolved),
        // here so that a bad value is refused before a run folder is made.
        BabblingParams::new(self.rollouts, 1.0)
            .probes(self.probes)
            .check_ref()?;
        at_least_one("eval_every", self.eval_every)?;
        at_least_one("checkpoint_every", self.checkpoint_every)?;
        at_least_one("idle_limit", self.idle_limit)?;
        crate::error::check::in_range(
            "checkpoint_seconds",
            self.checkpoint_seconds,
            0.0,
            86_400.0,
        )?;
        if let Some(p) = self.patience {
            at_least_one("patience", p)?;
        }
        if let Some(p) = self.plateau {
            at_least_one("plateau", p)?;
        }
        crate::error::check::scale("gamma", self.gamma)?;
        crate::error::check::scale("sigma_task", self.sigma_task.unwrap_or(f64::NAN))?;
        // A task with a noise of its own (bin picking's diagonal one) has no σ_act.
        if let Some(sa) = self.sigma_act {
            crate::error::check::level("sigma_act", sa)?;
        }
        self.elm.check_ref()?;
        self.llm.check_ref()?;
        self.hybrid.check_ref()?;
        self.strategy_settings().check_ref()?;
        Ok(())
    }
}

impl Config {
    /// The learner's name as used in folder names and tables.
    pub fn learner_name(&self) -> String {
        self.learner.name().into()
    }

    /// A short label, e.g. `planar-arm-dof10-seed1`.
    pub fn label(&self) -> String {
        let variant = self
            .task()
            .and_then(|t| t.label(&self.task))
            .unwrap_or_default();
        let learner = match self.learner {
            LearnerKind::Elm => "",
            LearnerKind::Llm => "-llm",
            LearnerKind::Hybrid => "-hybrid",
        };
        // The paper's strategy is unmarked, as the paper's ELM is.
        let strategy = match self.strategy {
            StrategyKind::SkillBabbling => String::new(),
            other => format!("-{other}"),
        };
        format!(
            "{}{variant}{learner}{strategy}-seed{}",
            self.experiment, self.seed
        )
    }

    /// The task's setting `key` (`dof`, or `via.shape` inside `[via]`), if set.
    pub fn task_setting(&self, key: &str) -> Option<&toml::Value> {
        let mut parts = key.split('.');
        let mut value = self.task.get(parts.next()?)?;
        for part in parts {
            value = value.as_table()?.get(part)?;
        }
        Some(value)
    }

    /// Sets the task's setting `key` (`dof`, or `via.shape` inside `[via]`, creating the
    /// table); checked when the settings are resolved.
    pub fn set_task_setting(&mut self, key: &str, value: toml::Value) -> Result<()> {
        let mut parts: Vec<&str> = key.split('.').collect();
        let last = parts.pop().unwrap_or_default();
        let mut table = &mut self.task;
        for part in parts {
            let entry = table
                .entry(part)
                .or_insert_with(|| toml::Value::Table(toml::Table::new()));
            let Some(t) = entry.as_table_mut() else {
                return Err(invalid(format!(
                    "setting `{key}`: `{part}` is not a table in the {} settings",
                    self.experiment
                )));
            };
            table = t;
        }
        table.insert(last.into(), value);
        Ok(())
    }

    /// Removes the task's setting `key`, if set.
    pub fn clear_task_setting(&mut self, key: &str) {
        let mut parts: Vec<&str> = key.split('.').collect();
        let last = parts.pop().unwrap_or_default();
        let mut table = &mut self.task;
        for part in parts {
            match table.get_mut(part).and_then(|v| v.as_table_mut()) {
                Some(t) => table = t,
                None => return,
            }
        }
        table.remove(last);
    }
}

/// The top-level keys of the settings of the task named `task`'s preset.
fn preset_keys(task: &str) -> Result<Vec<String>> {
    Ok(registry().get(task)?.preset()?.1.keys().cloned().collect())
}

/// Overwrites `base` with `user`, recursing into tables so that `[elm] hidden = 100` keeps the
/// other ELM settings. A key that `base` lacks is kept, so that deserialising reports it.
fn merge(base: &mut toml::Table, user: toml::Table) {
    for (k, v) in user {
        match (base.get_mut(&k), v) {
            (Some(toml::Value::Table(b)), toml::Value::Table(u)) => merge(b, u),
            (_, v) => {
                base.insert(k, v);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_resolve() {
        let c = Config::preset("planar-arm").unwrap().resolve().unwrap();
        assert_eq!(c.task_setting("dof"), Some(&toml::Value::Integer(10)));
        assert_eq!(c.sigma_task, Some(0.75 * 0.1));
        assert!((c.sigma_act.unwrap() - 0.2).abs() < 1e-15);
        let h = Config::preset("arm-height").unwrap().resolve().unwrap();
        assert_eq!((h.rollouts, h.gamma, h.sigma_act), (100, 0.2, Some(0.26)));
        assert!(h.direction && !c.direction);
    }

    /// The hybrid's residual radius follows γ unless set, as the LLM's does; its ELM is the
    /// `[elm]` one (the via-point input range 2/V, bin picking's input scaling).
    #[test]
    fn hybrid_settings_follow_gamma_and_the_elm() {
        let c = Config::from_toml(
            "bin-picking",
            "learner = \"hybrid\"\n[hybrid]\nlearning_rate = 0.5\n",
        )
        .unwrap()
        .resolve()
        .unwrap();
        assert_eq!((c.hybrid.radius, c.hybrid.learning_rate), (0.02, 0.5));
        let AnyLearner::Hybrid(h) = c.learner().unwrap() else {
            panic!("not a hybrid: {:?}", c.learner());
        };
        assert!(
            h.elm.input_scaling.is_some(),
            "bin picking's input scaling lost"
        );
        assert_eq!(h.residual.radius, 0.02);
        let c = Config::from_toml("planar-arm", "gamma = 0.2\n[hybrid]\n").unwrap();
        assert_eq!(c.hybrid.radius, 0.2);
        let c = Config::from_toml("planar-arm", "[hybrid]\nradius = 0.3\n").unwrap();
        assert_eq!((c.hybrid.radius, c.llm.radius), (0.3, 0.1));
        // The hybrid is the default learner; folder names mark every learner but the ELM.
        assert_eq!(c.learner, LearnerKind::Hybrid);
        assert_eq!(c.label(), "planar-arm-dof10-hybrid-seed1");
        let c = Config::from_toml("planar-arm", "learner = \"elm\"\n").unwrap();
        assert_eq!(c.label(), "planar-arm-dof10-seed1");
    }

    #[test]
    fn toml_overrides_keep_the_rest() {
        let c = Config::from_toml("planar-arm", "episodes = 5\n[elm]\nhidden = 40\n").unwrap();
        assert_eq!(c.episodes, 5);
        assert_eq!(c.elm.hidden, 40);
        assert_eq!(c.elm.epsilon, 1e-3);
        assert_eq!(c.rollouts, 10);
    }

    #[test]
    fn resolved_settings_round_trip() {
        let c = Config::preset("arm-height").unwrap().resolve().unwrap();
        let back = Config::from_toml("arm-height", &c.to_toml().unwrap()).unwrap();
        assert_eq!(&back, &*c);
    }

    #[test]
    fn rejects_bad_settings_by_name() {
        let cases = [
            ("gamma = 0.0", "gamma"),
            ("gamma = -1.0", "gamma"),
            ("gamma = nan", "gamma"),
            ("rollouts = 0", "rollouts"),
            ("sigma_act = -0.1", "sigma_act"),
            ("sigma_task = inf", "sigma_task"),
            ("dof = 0", "dof"),
            ("episodes = 0", "episodes"),
            ("[elm]\nhidden = 0", "elm.hidden"),
            ("[elm]\nforgetting = 1.5", "elm.forgetting"),
            ("[elm]\nforgetting = 0.0", "elm.forgetting"),
            ("[elm]\nepsilon = 0.0", "elm.epsilon"),
        ];
        for (text, name) in cases {
            let err = Config::from_toml("planar-arm", text)
                .and_then(Config::resolve)
                .expect_err(text);
            let msg = format!("{err:#}");
            assert!(msg.contains(name), "`{text}` gave `{msg}`");
        }
    }

    #[test]
    fn bin_picking_preset_and_its_checks() {
        let c = Config::preset("bin-picking").unwrap().resolve().unwrap();
        assert_eq!((c.rollouts, c.gamma, c.episodes), (10, 0.02, 5000));
        assert_eq!(c.sigma_act, None);
        let s = c
            .elm
            .input_scaling
            .as_ref()
            .expect("inputs scaled to the bin");
        assert_eq!(s.half_width, vec![0.15; 3]);
        assert!((s.centre[0] - 0.48).abs() < 1e-12);
        let back = Config::from_toml("bin-picking", &c.to_toml().unwrap()).unwrap();
        assert_eq!(back.resolve().unwrap(), c);
        for (text, name) in [
            ("sigma_act = 0.1", "sigma_act"),
            ("[bin]\ngoal_noise = -1.0", "bin.goal_noise"),
            ("[bin]\nweight_noise = nan", "bin.weight_noise"),
            ("[bin]\npath_alpha = inf", "bin.path_alpha"),
            ("[bin]\npath_alfa = 1.0", "path_alfa"),
            ("dof = 3", "dof"),
        ] {
            let err = Config::from_toml("bin-picking", text)
                .and_then(Config::resolve)
                .expect_err(text);
            assert!(format!("{err:#}").contains(name), "`{text}` gave `{err:#}`");
        }
        let err = Config::from_toml("planar-arm", "[bin]\npath_alpha = 1.0")
            .and_then(Config::resolve)
            .unwrap_err();
        assert!(format!("{err:#}").contains("[bin]"), "{err:#}");
    }

    #[test]
    fn rejects_unknown_keys_and_wrong_experiment() {
        let err = Config::from_toml("planar-arm", "gama = 0.1").unwrap_err();
        assert!(format!("{err:#}").contains("gama"), "{err:#}");
        let err = Config::from_toml("planar-arm", "[elm]\nhiden = 3").unwrap_err();
        assert!(format!("{err:#}").contains("hiden"), "{err:#}");
        let err = Config::from_toml("planar-arm", "experiment = \"arm-height\"").unwrap_err();
        assert!(format!("{err:#}").contains("arm-height"), "{err:#}");
        let err = Config::from_toml("arm-height", "dof = 3")
            .and_then(Config::resolve)
            .unwrap_err();
        assert!(format!("{err:#}").contains("dof"), "{err:#}");
    }
}
