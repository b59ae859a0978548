//! Experiment settings: the paper's presets, overridden by a TOML file and by the caller.
//!
//! Every default is the paper's value, with its source beside it; where the paper is silent,
//! the choice is explained in `docs/design.md`.

pub use super::tasks::{BinSettings, ViaSettings};
use super::tasks::{bin_task, via_task};
use crate::core::{Check, Valid};
use crate::error::{Error, Result};
use crate::learners::{AnyLearner, ElmParams, HybridParams, LearnerKind, LlmParams};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// An error about the settings as a whole (not one setting's range).
fn invalid(msg: impl Into<String>) -> Error {
    Error::Config(msg.into())
}

/// The experiments of the paper.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ExperimentKind {
    /// Sect. 4.2: an N-joint planar arm reaching 2-D end-effector positions.
    PlanarArm,
    /// Sect. 4.1: a 2-joint arm controlling only the end-effector height.
    ArmHeight,
    /// Sect. 5.2: DMP handwriting motions through parameterized via points.
    ViaPoints,
    /// Sect. 5.3: a 7-joint KUKA LWR picking from a bin without collisions.
    BinPicking,
}

impl ExperimentKind {
    /// Every experiment, in the paper's order.
    pub const ALL: [ExperimentKind; 4] = [
        ExperimentKind::ArmHeight,
        ExperimentKind::PlanarArm,
        ExperimentKind::ViaPoints,
        ExperimentKind::BinPicking,
    ];

    /// The name used on the command line and in files.
    pub fn name(self) -> &'static str {
        match self {
            ExperimentKind::PlanarArm => "planar-arm",
            ExperimentKind::ArmHeight => "arm-height",
            ExperimentKind::ViaPoints => "via-points",
            ExperimentKind::BinPicking => "bin-picking",
        }
    }
}

/// Where the 2-joint height task starts (Figs. 3 and 4).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum HeightStart {
    /// `y_ini = (π/4, −π/2)`, Fig. 3.
    ElbowUp,
    /// Close to the stretched-elbow singularity, Fig. 4.
    NearSingular,
}

impl std::str::FromStr for ExperimentKind {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        ExperimentKind::ALL
            .into_iter()
            .find(|e| e.name() == s)
            .ok_or_else(|| {
                Error::setting(
                    "experiment",
                    format!("`{s}`"),
                    "one of `arm-height`, `planar-arm`, `via-points`, `bin-picking`",
                )
            })
    }
}

/// Every setting of one run. Written back, fully resolved, as `settings.toml`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Config {
    /// Which experiment.
    pub experiment: ExperimentKind,
    /// Seed of the run's random stream.
    pub seed: u64,
    /// Episode budget.
    pub episodes: u64,
    /// Stop earlier once the workspace model has not grown for this many episodes.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub patience: Option<u64>,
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
    /// Number of joints (planar-arm only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dof: Option<usize>,
    /// Start posture (arm-height only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub start: Option<HeightStart>,
    /// The demonstration and criteria of the via-point task (via-points only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub via: Option<ViaSettings>,
    /// The criteria and noise of the bin-picking task (bin-picking only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bin: Option<BinSettings>,
    /// The learner (default: the paper's ELM; `llm` and `hybrid` by name).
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
}

fn default_idle_limit() -> u64 {
    200
}

fn default_checkpoint_seconds() -> f64 {
    5.0
}

/// The largest arm this tool builds; far beyond the paper's 50 joints.
pub const MAX_DOF: usize = 1000;

impl Config {
    /// The paper's settings for `experiment`.
    pub fn preset(experiment: ExperimentKind) -> Config {
        // Where the paper gives no value, docs/design.md says why the default was chosen.
        let common = Config {
            experiment,
            seed: 1,
            // Sect. 4.2: 1000 episodes on the 10-joint arm (Figs. 5/6 run to 2000).
            episodes: 1000,
            // Alg. 1 line 17 stops when the workspace model stops growing; off by default so
            // that runs of one experiment have one length (docs/design.md §1).
            patience: None,
            idle_limit: default_idle_limit(),
            // Sect. 4.2: R = 10 rollouts per episode.
            rollouts: 10,
            // Sect. 4.2: γ = 0.1 m.
            gamma: 0.1,
            // σ_tsk = 0.75 γ (docs/design.md §1).
            sigma_task: None,
            // Planar arms: 0.2·√(10/N) rad, resolved from `dof` (docs/design.md §3; the paper
            // refers to Rolf et al. 2011).
            sigma_act: None,
            eval_every: 10,
            parallel: false,
            direction: false,
            checkpoint_every: 100,
            checkpoint_seconds: default_checkpoint_seconds(),
            snapshots: Vec::new(),
            dof: None,
            start: None,
            via: None,
            bin: None,
            // Not in the paper: the hybrid (the ELM with a locally linear model of its residual,
            // docs/design.md §2) starts as fast as the paper's ELM and ends as precise as its
            // LLM, within 1.5 × the ELM's time per episode on the 10-joint arm (issue 14).
            // The paper's learners are `learner = "elm"` and `"llm"`; `reproduce` uses them.
            learner: LearnerKind::Hybrid,
            // Sect. 4.1 and Appendix: H = 250, ε = 0.001, λ = 1 − 1e−6, input weights in
            // [−2, 2], biases in [−1, 1].
            elm: ElmParams::default(),
            // Sect. 4.2: d = γ, η = 0.25.
            llm: LlmParams::default(),
            // Not in the paper: the LLM's d = γ and η = 0.25 for the residual (docs/design.md §2).
            hybrid: HybridParams::default(),
            elm_range_default: true,
        };
        let mut preset = match experiment {
            // Sect. 4.2: a 10-joint arm.
            ExperimentKind::PlanarArm => Config {
                dof: Some(10),
                ..common
            },
            // Sect. 4.1: R = 100, γ = 0.2, σ_act = 15° = 0.26 rad, 17 episodes shown in Fig. 3
            // (the run goes to 20); the snapshots are the episodes that Figs. 3/4 draw.
            ExperimentKind::ArmHeight => Config {
                episodes: 20,
                rollouts: 100,
                gamma: 0.2,
                sigma_act: Some(0.26),
                eval_every: 1,
                checkpoint_every: 10,
                snapshots: vec![2, 3, 17, 20],
                start: Some(HeightStart::ElbowUp),
                // Not in the paper's (3)-(4); see README ("The height task"): without it,
                // rollouts past the singular postures at ±1 m pull the model across branches.
                direction: true,
                ..common
            },
            // Sect. 5.2: R = 20, γ = 0.1, 5000 episodes (Fig. 11); σ_act = 0.1·std(y_ini) and the
            // ELM input range 2/V are resolved from the demonstration.
            ExperimentKind::ViaPoints => Config {
                episodes: 5000,
                rollouts: 20,
                gamma: 0.1,
                eval_every: 50,
                checkpoint_every: 500,
                via: Some(ViaSettings::default()),
                ..common
            },
            // Sect. 5.3.2: R = 10, γ = 0.02 m, 5000 episodes (Fig. 14); the diagonal noise is
            // in `[bin]`. Rollouts are costly (130 collision checks), so they run in parallel.
            ExperimentKind::BinPicking => Config {
                episodes: 5000,
                rollouts: 10,
                gamma: 0.02,
                eval_every: 100,
                checkpoint_every: 500,
                parallel: true,
                bin: Some(BinSettings::default()),
                ..common
            },
        };
        preset.llm.radius = preset.gamma;
        preset.hybrid.radius = preset.gamma;
        preset
    }

    /// The preset for `experiment`, overridden by the TOML file at `path` (if any).
    pub fn load(experiment: ExperimentKind, path: Option<&Path>) -> Result<Config> {
        let Some(path) = path else {
            return Ok(Config::preset(experiment));
        };
        let text = std::fs::read_to_string(path)
            .map_err(|e| Error::io("cannot read config file", path, e))?;
        Config::from_toml(experiment, &text)
            .map_err(|e| invalid(format!("config file {}: {e}", path.display())))
    }

    /// The preset overridden by the settings in `text` (TOML); unknown keys are errors.
    pub fn from_toml(experiment: ExperimentKind, text: &str) -> Result<Config> {
        let user: toml::Table = toml::from_str(text).map_err(|e| invalid(e.to_string()))?;
        if let Some(e) = user.get("experiment") {
            let named: ExperimentKind = e
                .clone()
                .try_into()
                .map_err(|e| invalid(format!("setting `experiment`: {e}")))?;
            if named != experiment {
                return Err(invalid(format!(
                    "the file is for experiment `{}`, but `{}` was asked for",
                    named.name(),
                    experiment.name()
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
        let mut merged = toml::Table::try_from(Config::preset(experiment))
            .map_err(|e| invalid(e.to_string()))?;
        merge(&mut merged, user);
        let mut config: Config = merged.try_into().map_err(|e| invalid(e.to_string()))?;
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
        match self.experiment {
            ExperimentKind::PlanarArm => {
                if self.start.is_some() {
                    return Err(invalid("setting `start` applies to arm-height only"));
                }
                let dof = self.dof.unwrap_or(10);
                if !(2..=MAX_DOF).contains(&dof) {
                    return Err(Error::setting(
                        "dof",
                        dof,
                        format!(
                            "an integer in [2, {MAX_DOF}] (one joint reaches only an arc, with no \
                             test target inside it)"
                        ),
                    ));
                }
                self.dof = Some(dof);
                self.sigma_act
                    .get_or_insert(crate::tasks::planar_arm::paper_sigma_act(dof));
            }
            ExperimentKind::ArmHeight => {
                if self.dof.is_some() {
                    return Err(invalid(
                        "setting `dof` applies to planar-arm only (the height task has 2 joints)",
                    ));
                }
                self.start.get_or_insert(HeightStart::ElbowUp);
                self.sigma_act.get_or_insert(0.26);
            }
            ExperimentKind::ViaPoints => {
                if self.dof.is_some() || self.start.is_some() {
                    return Err(invalid(
                        "settings `dof` and `start` do not apply to via-points",
                    ));
                }
                let via = self.via.get_or_insert_with(ViaSettings::default);
                via.check_ref()?;
                let task = via_task(via)?;
                via.count = Some(task.via_points().len());
                self.sigma_act.get_or_insert(task.paper_sigma_act());
            }
            ExperimentKind::BinPicking => {
                if self.dof.is_some() || self.start.is_some() {
                    return Err(invalid(
                        "settings `dof` and `start` do not apply to bin-picking",
                    ));
                }
                if self.sigma_act.is_some() {
                    return Err(invalid(
                        "setting `sigma_act` does not apply to bin-picking, whose noise is \
                         diagonal: set `[bin] weight_noise` (× std(ω)) and `goal_noise` (rad)",
                    ));
                }
                let bin = self.bin.get_or_insert_with(BinSettings::default);
                if bin.scale_inputs && self.elm.input_scaling.is_none() {
                    self.elm.input_scaling = Some(bin_task()?.input_scaling());
                }
                for (name, v) in [
                    ("bin.path_alpha", bin.path_alpha),
                    ("bin.weight_noise", bin.weight_noise),
                    ("bin.goal_noise", bin.goal_noise),
                ] {
                    crate::error::check::level(name, v)?;
                }
            }
        }
        if self.experiment != ExperimentKind::ViaPoints && self.via.is_some() {
            return Err(invalid("the `[via]` settings apply to via-points only"));
        }
        if self.experiment != ExperimentKind::BinPicking && self.bin.is_some() {
            return Err(invalid("the `[bin]` settings apply to bin-picking only"));
        }
        self.sigma_task.get_or_insert(0.75 * self.gamma);
        if let (Some(v), true) = (
            self.via.as_ref().and_then(|v| v.count),
            self.elm_range_default,
        ) {
            // The paper's ELM input range for V via points (Sect. 5.2.1).
            self.elm.input_range = 2.0 / v as f64;
        }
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
        if !(1..=crate::core::MAX_ROLLOUTS).contains(&self.rollouts) {
            return Err(Error::setting(
                "rollouts",
                self.rollouts,
                format!("an integer in [1, {}]", crate::core::MAX_ROLLOUTS),
            ));
        }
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
        crate::error::check::scale("gamma", self.gamma)?;
        crate::error::check::scale("sigma_task", self.sigma_task.unwrap_or(f64::NAN))?;
        // Bin picking has a diagonal noise in `[bin]` and no σ_act.
        let sa = match (self.experiment, self.sigma_act) {
            (ExperimentKind::BinPicking, None) => 0.0,
            (_, s) => s.unwrap_or(f64::NAN),
        };
        crate::error::check::level("sigma_act", sa)?;
        self.elm.check_ref()?;
        self.llm.check_ref()?;
        self.hybrid.check_ref()?;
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
        let variant = match (&self.dof, &self.via) {
            (Some(d), _) => format!("-dof{d}"),
            (None, Some(v)) => format!("-{}", v.lasa_shape.as_deref().unwrap_or(&v.shape)),
            _ => String::new(),
        };
        let learner = match self.learner {
            LearnerKind::Elm => "",
            LearnerKind::Llm => "-llm",
            LearnerKind::Hybrid => "-hybrid",
        };
        format!(
            "{}{variant}{learner}-seed{}",
            self.experiment.name(),
            self.seed
        )
    }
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
        let c = Config::preset(ExperimentKind::PlanarArm).resolve().unwrap();
        assert_eq!(c.dof, Some(10));
        assert_eq!(c.sigma_task, Some(0.75 * 0.1));
        assert!((c.sigma_act.unwrap() - 0.2).abs() < 1e-15);
        let h = Config::preset(ExperimentKind::ArmHeight).resolve().unwrap();
        assert_eq!((h.rollouts, h.gamma, h.sigma_act), (100, 0.2, Some(0.26)));
        assert!(h.direction && !c.direction);
    }

    /// The hybrid's residual radius follows γ unless set, as the LLM's does; its ELM is the
    /// `[elm]` one (the via-point input range 2/V, bin picking's input scaling).
    #[test]
    fn hybrid_settings_follow_gamma_and_the_elm() {
        let c = Config::from_toml(
            ExperimentKind::BinPicking,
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
        let c = Config::from_toml(ExperimentKind::PlanarArm, "gamma = 0.2\n[hybrid]\n").unwrap();
        assert_eq!(c.hybrid.radius, 0.2);
        let c = Config::from_toml(ExperimentKind::PlanarArm, "[hybrid]\nradius = 0.3\n").unwrap();
        assert_eq!((c.hybrid.radius, c.llm.radius), (0.3, 0.1));
        // The hybrid is the default learner; folder names mark every learner but the ELM.
        assert_eq!(c.learner, LearnerKind::Hybrid);
        assert_eq!(c.label(), "planar-arm-dof10-hybrid-seed1");
        let c = Config::from_toml(ExperimentKind::PlanarArm, "learner = \"elm\"\n").unwrap();
        assert_eq!(c.label(), "planar-arm-dof10-seed1");
    }

    #[test]
    fn toml_overrides_keep_the_rest() {
        let c = Config::from_toml(
            ExperimentKind::PlanarArm,
            "episodes = 5\n[elm]\nhidden = 40\n",
        )
        .unwrap();
        assert_eq!(c.episodes, 5);
        assert_eq!(c.elm.hidden, 40);
        assert_eq!(c.elm.epsilon, 1e-3);
        assert_eq!(c.rollouts, 10);
    }

    #[test]
    fn resolved_settings_round_trip() {
        let c = Config::preset(ExperimentKind::ArmHeight).resolve().unwrap();
        let back = Config::from_toml(ExperimentKind::ArmHeight, &c.to_toml().unwrap()).unwrap();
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
            let err = Config::from_toml(ExperimentKind::PlanarArm, text)
                .and_then(Config::resolve)
                .expect_err(text);
            let msg = format!("{err:#}");
            assert!(msg.contains(name), "`{text}` gave `{msg}`");
        }
    }

    #[test]
    fn bin_picking_preset_and_its_checks() {
        let c = Config::preset(ExperimentKind::BinPicking)
            .resolve()
            .unwrap();
        assert_eq!((c.rollouts, c.gamma, c.episodes), (10, 0.02, 5000));
        assert_eq!(c.sigma_act, None);
        let s = c
            .elm
            .input_scaling
            .as_ref()
            .expect("inputs scaled to the bin");
        assert_eq!(s.half_width, vec![0.15; 3]);
        assert!((s.centre[0] - 0.48).abs() < 1e-12);
        let back = Config::from_toml(ExperimentKind::BinPicking, &c.to_toml().unwrap()).unwrap();
        assert_eq!(back.resolve().unwrap(), c);
        for (text, name) in [
            ("sigma_act = 0.1", "sigma_act"),
            ("[bin]\ngoal_noise = -1.0", "bin.goal_noise"),
            ("[bin]\nweight_noise = nan", "bin.weight_noise"),
            ("[bin]\npath_alpha = inf", "bin.path_alpha"),
            ("[bin]\npath_alfa = 1.0", "path_alfa"),
            ("dof = 3", "dof"),
        ] {
            let err = Config::from_toml(ExperimentKind::BinPicking, text)
                .and_then(Config::resolve)
                .expect_err(text);
            assert!(format!("{err:#}").contains(name), "`{text}` gave `{err:#}`");
        }
        let err = Config::from_toml(ExperimentKind::PlanarArm, "[bin]\npath_alpha = 1.0")
            .and_then(Config::resolve)
            .unwrap_err();
        assert!(format!("{err:#}").contains("[bin]"), "{err:#}");
    }

    #[test]
    fn rejects_unknown_keys_and_wrong_experiment() {
        let err = Config::from_toml(ExperimentKind::PlanarArm, "gama = 0.1").unwrap_err();
        assert!(format!("{err:#}").contains("gama"), "{err:#}");
        let err = Config::from_toml(ExperimentKind::PlanarArm, "[elm]\nhiden = 3").unwrap_err();
        assert!(format!("{err:#}").contains("hiden"), "{err:#}");
        let err = Config::from_toml(ExperimentKind::PlanarArm, "experiment = \"arm-height\"")
            .unwrap_err();
        assert!(format!("{err:#}").contains("arm-height"), "{err:#}");
        let err = Config::from_toml(ExperimentKind::ArmHeight, "dof = 3")
            .and_then(Config::resolve)
            .unwrap_err();
        assert!(format!("{err:#}").contains("dof"), "{err:#}");
    }
}
