//! The task trait: everything a run needs from a task, behind one interface, so that the
//! harness (run folders, trials, studies, skill files, the command line, the Python package)
//! reaches every task the same way and never names one.
//!
//! A task implements [`Task`] with its own typed settings; the harness holds it as a
//! [`DynTask`], which speaks TOML tables (the settings as a user writes them in a file), and
//! finds it by name in the [`registry`](super::registry).
//!
//! # Example: a task of your own
//!
//! ```
//! use serde::{Deserialize, Serialize};
//! use skill_babbling::core::{ActionBounds, Monitor, Plant, Rollout};
//! use skill_babbling::evaluation::TestSet;
//! use skill_babbling::tasks::{RunPreset, Resolved, Sizes, Task, TaskSetup, registry};
//! use std::sync::Arc;
//!
//! /// A 1-joint "arm" whose outcome is `gain · q`.
//! struct Line(ActionBounds);
//! impl Plant for Line {
//!     fn action_dim(&self) -> usize { 1 }
//!     fn outcome_dim(&self) -> usize { 1 }
//!     fn action_bounds(&self) -> Option<&ActionBounds> { Some(&self.0) }
//!     fn rollout(&self, q: &[f64]) -> Rollout { Rollout::outcome(vec![2.0 * q[0]]) }
//! }
//!
//! #[derive(Clone, Default, Serialize, Deserialize)]
//! #[serde(deny_unknown_fields)]
//! struct LineSettings {}
//!
//! struct LineTask;
//! impl Task for LineTask {
//!     type Settings = LineSettings;
//!     fn name(&self) -> &'static str { "line" }
//!     fn about(&self) -> &'static str { "a one-joint toy task" }
//!     fn preset(&self) -> (RunPreset, LineSettings) {
//!         (RunPreset { episodes: 50, ..RunPreset::default() }, LineSettings {})
//!     }
//!     fn resolve(&self, _: &mut LineSettings, _: &skill_babbling::tasks::RunView)
//!         -> skill_babbling::Result<Resolved> {
//!         Ok(Resolved::isotropic(0.05))
//!     }
//!     fn sizes(&self, _: &LineSettings) -> Sizes {
//!         Sizes { action_dim: 1, outcome_dim: 1, outcome_ball: Some((2.0, 1)) }
//!     }
//!     fn plant(&self, _: &LineSettings) -> skill_babbling::Result<Arc<dyn Plant>> {
//!         Ok(Arc::new(Line(ActionBounds::new(vec![-1.0], vec![1.0])?)))
//!     }
//!     fn setup(&self, s: &LineSettings, _: &dyn Monitor) -> skill_babbling::Result<TaskSetup> {
//!         let targets = (0..11).map(|k| vec![-1.0 + 0.2 * k as f64]).collect();
//!         let set = TestSet { targets, spacing: 0.2, margin: 0.0, name: "line11".into(),
//!                             point_dim: None };
//!         Ok(TaskSetup::new(self.plant(s)?, vec![0.1], vec![set]))
//!     }
//! }
//!
//! registry().register(LineTask)?;
//! assert!(registry().get("line").is_ok());
//! # Ok::<(), skill_babbling::Error>(())
//! ```

use crate::core::{ActionBounds, Criterion, GaussianNoise, InverseModel, Monitor, Plant};
use crate::error::{Error, Result};
use crate::evaluation::coverage::WorkspaceCoverage;
use crate::evaluation::{RolloutMetric, TestSet};
use crate::learners::LearnerKind;
use serde::Serialize;
use serde::de::DeserializeOwned;
use std::sync::Arc;

/// The run-level settings a task proposes for its experiment (the paper's values for the
/// paper's tasks); a user's file and flags override them.
#[derive(Clone, Debug, PartialEq)]
pub struct RunPreset {
    /// Episode budget.
    pub episodes: u64,
    /// R, rollouts per episode.
    pub rollouts: usize,
    /// γ, radius of the workspace model's spheres, in the outcome's unit.
    pub gamma: f64,
    /// σ_act, the isotropic exploration noise in the action's unit, where the preset fixes
    /// it (otherwise [`Task::resolve`] gives its default).
    pub sigma_act: Option<f64>,
    /// Evaluate every this many episodes.
    pub eval_every: u64,
    /// Checkpoint every this many episodes.
    pub checkpoint_every: u64,
    /// Run an episode's rollouts in parallel (for costly plants).
    pub parallel: bool,
    /// Weigh rollouts by goal babbling's direction criterion too.
    pub direction: bool,
    /// Episodes after which the models are saved to `snapshots/`.
    pub snapshots: Vec<u64>,
    /// The inverse model a run learns unless the user names one: the hybrid, or the ELM
    /// where the hybrid's residual buys no precision worth its cost.
    pub learner: LearnerKind,
}

impl Default for RunPreset {
    /// The paper's common settings (Sect. 4.2): 1000 episodes, R = 10, γ = 0.1.
    fn default() -> Self {
        RunPreset {
            episodes: 1000,
            rollouts: 10,
            gamma: 0.1,
            sigma_act: None,
            eval_every: 10,
            checkpoint_every: 100,
            parallel: false,
            direction: false,
            snapshots: Vec::new(),
            // Not in the paper: the hybrid (the ELM with a locally linear model of its
            // residual, docs/design.md §2) starts as fast as the paper's ELM and ends as
            // precise as its LLM. The paper's learners are `learner = "elm"` and `"llm"`;
            // `reproduce` uses them.
            learner: LearnerKind::Hybrid,
        }
    }
}

/// What [`Task::resolve`] sees of the run's other settings.
#[derive(Clone, Copy, Debug)]
pub struct RunView {
    /// γ, the workspace model's radius.
    pub gamma: f64,
    /// σ_act as the user set it (`None`: not set).
    pub sigma_act: Option<f64>,
}

/// What resolving a task's settings tells the harness.
#[derive(Clone, Debug, PartialEq)]
pub struct Resolved {
    /// The default isotropic σ_act (action unit) when the user sets none; `None` when the task
    /// brings its own noise ([`TaskSetup::noise`]) and takes no σ_act.
    pub sigma_act: Option<f64>,
    /// The box where the task's targets lie (outcome unit), when the task asks for a
    /// learner's inputs to be scaled to it; the learner's scaling is derived from it.
    pub target_box: Option<ActionBounds>,
    /// How many points the outcome stacks (via points: V of them), 1 for a single point; the
    /// ELM's input range is divided by it (Sect. 5.2.1: 2/V).
    pub outcome_points: usize,
}

impl Resolved {
    /// A task with an isotropic noise of default `sigma_act` and a single-point outcome.
    pub fn isotropic(sigma_act: f64) -> Resolved {
        Resolved {
            sigma_act: Some(sigma_act),
            target_box: None,
            outcome_points: 1,
        }
    }
}

/// The sizes of a task's spaces, known from its settings before anything is built (for the
/// memory estimate of a run).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sizes {
    /// N, the action dimension (about, for DMP weights).
    pub action_dim: usize,
    /// M, the outcome dimension.
    pub outcome_dim: usize,
    /// The radius (outcome unit) and dimension of a ball that holds every outcome, where known.
    pub outcome_ball: Option<(f64, i32)>,
}

/// Everything a run of a task needs besides the learner and the babbling settings.
#[derive(Clone)]
pub struct TaskSetup {
    /// The plant (forward model) the babbler explores.
    pub plant: Arc<dyn Plant>,
    /// The plant the evaluation executes the test targets on, where it is not `plant`: the
    /// noise-free plant of a task whose babbling outcomes are noisy, so that the error
    /// measures the skill and not the noise.
    pub evaluation_plant: Option<Arc<dyn Plant>>,
    /// The demonstration's action `y_ini` (length N); its outcome is executed on the plant.
    pub demonstration: Vec<f64>,
    /// The test sets of the reaching error, the primary one first.
    pub test_sets: Vec<TestSet>,
    /// A dense sample of the true workspace, for the workspace model's coverage (2-D tasks).
    pub workspace_sample: Option<WorkspaceCoverage>,
    /// Weighting criteria besides the efficiency criterion.
    pub criteria: Vec<Arc<dyn Criterion>>,
    /// Metrics of each test rollout besides the reaching error.
    pub rollout_metrics: Vec<RolloutMetric>,
    /// The task's own exploration noise; `None`: isotropic with the run's σ_act.
    pub noise: Option<GaussianNoise>,
    /// A fixed model evaluated once beside the learned one (bin picking: an IK baseline).
    pub baseline: Option<Arc<dyn InverseModel>>,
}

impl TaskSetup {
    /// A setup of `plant`, the demonstration `demonstration` (length N) and `test_sets`, with
    /// no extra criterion, metric, noise or baseline.
    pub fn new(
        plant: Arc<dyn Plant>,
        demonstration: Vec<f64>,
        test_sets: Vec<TestSet>,
    ) -> TaskSetup {
        TaskSetup {
            plant,
            evaluation_plant: None,
            demonstration,
            test_sets,
            workspace_sample: None,
            criteria: Vec::new(),
            rollout_metrics: Vec::new(),
            noise: None,
            baseline: None,
        }
    }
}

/// One task of the benchmark suite: a registered task with some of its settings fixed.
#[derive(Clone, Debug, PartialEq)]
pub struct SuiteTask {
    /// The suite's name for it, unique over the suite, e.g. `arm20-symmetric-noise2cm-front`.
    pub id: String,
    /// The task settings it fixes (as in a settings file, e.g. `dof = 20`); the rest are the
    /// task's preset.
    pub settings: toml::Table,
    /// Calibration probes per prototype where the default 3 are too few to rank the targets
    /// (noisy outcomes: the expected error averages the noise out over more probes); a
    /// benchmark's own `probes` setting comes first.
    pub probes: Option<usize>,
}

impl SuiteTask {
    /// The task's preset as it is, named `id`.
    pub fn preset(id: impl Into<String>) -> SuiteTask {
        SuiteTask {
            id: id.into(),
            settings: toml::Table::new(),
            probes: None,
        }
    }
}

/// The accuracy thresholds of the benchmark, coarse and fine, on the median error of the
/// primary test set, in the outcome's unit: 5 cm and 1 cm for tasks in metres.
pub const DEFAULT_THRESHOLDS: [f64; 2] = [0.05, 0.01];

/// What a command-line flag of a task sets.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FlagKind {
    /// An integer value.
    Integer,
    /// A text value (a name or a path).
    Text,
    /// A switch without a value: sets the setting to `true`.
    Switch,
}

/// A command-line shortcut for one of a task's settings (`--dof 20` for `dof = 20`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TaskFlag {
    /// The flag without its dashes, e.g. `dof`.
    pub flag: &'static str,
    /// The setting it sets, as in the settings file: `dof`, or `via.shape` for a key of the
    /// `[via]` table.
    pub setting: &'static str,
    /// Its value's kind.
    pub kind: FlagKind,
    /// One line of help.
    pub help: &'static str,
    /// Settings of the same table that setting this one clears (e.g. `--shape` clears
    /// `via.lasa_shape`, so that the built-in shape is used).
    pub clears: &'static [&'static str],
}

/// A task: a plant with its demonstration, criteria, exploration noise and test sets, and the
/// settings that choose them. Implement it for your own task and
/// [`register`](super::Registry::register) it; the run folder, trials, studies, skill files,
/// the command line and Python then reach it by its name.
pub trait Task: Send + Sync + 'static {
    /// The task's own settings, written at the top level of a settings file beside the run's
    /// (`dof = 10`) or in a table of their own (`[via]`). Use `#[serde(deny_unknown_fields)]`
    /// so that a misspelt key is an error naming it.
    type Settings: Serialize + DeserializeOwned + Clone + Send + Sync + 'static;

    /// The name on the command line and in files, e.g. `planar-arm`.
    fn name(&self) -> &'static str;

    /// One line on what the task is (and its source).
    fn about(&self) -> &'static str;

    /// The task's preset: the run's settings and its own.
    fn preset(&self) -> (RunPreset, Self::Settings);

    /// Fills in the settings whose defaults depend on others and checks them, each under its
    /// name in the file; tells the harness the defaults that depend on them.
    fn resolve(&self, settings: &mut Self::Settings, run: &RunView) -> Result<Resolved>;

    /// The sizes of the task's spaces for resolved `settings`.
    fn sizes(&self, settings: &Self::Settings) -> Sizes;

    /// Just the plant, for queries of a saved skill (no test sets are built): the plant the
    /// skill is evaluated on (noise-free where the babbling plant is noisy).
    fn plant(&self, settings: &Self::Settings) -> Result<Arc<dyn Plant>>;

    /// Everything a run needs; a slow setup stops with [`Error::Cancelled`] once `monitor` asks.
    fn setup(&self, settings: &Self::Settings, monitor: &dyn Monitor) -> Result<TaskSetup>;

    /// The variant in run folders' names, e.g. `-dof10` (default: none).
    fn label(&self, _settings: &Self::Settings) -> String {
        String::new()
    }

    /// The point dimension of the task's reaching error: `Some(d)` when the outcome stacks
    /// points of dimension `d` and the error is per point (16), `None` for the error over the
    /// whole outcome (8).
    fn point_dim(&self, _settings: &Self::Settings) -> Result<Option<usize>> {
        Ok(None)
    }

    /// The variants of the task in the benchmark suite (`quick`: the few that check the
    /// pipeline in seconds). Default: the preset alone, in both. Return none to keep a task
    /// out of the suite (one too slow for it).
    fn suite(&self, _quick: bool) -> Vec<SuiteTask> {
        vec![SuiteTask::preset(self.name())]
    }

    /// The benchmark's coarse and fine thresholds on the median error of the primary test
    /// set, in the outcome's unit (default [`DEFAULT_THRESHOLDS`], for metres).
    fn thresholds(&self, _settings: &Self::Settings) -> [f64; 2] {
        DEFAULT_THRESHOLDS
    }

    /// Command-line shortcuts for the task's settings.
    fn flags(&self) -> Vec<TaskFlag> {
        Vec::new()
    }

    /// What the plant does at action `q` itself (a robot's posture: its tool point, its
    /// clearance), for `query --posture`; `None` where the task has no such query.
    fn posture(&self, _settings: &Self::Settings, _q: &[f64]) -> Option<Result<PostureReport>> {
        None
    }

    /// A MuJoCo model (MJCF text) of the task's scene, for `export-mjcf`; `None` where the
    /// task has no 3-D scene.
    fn scene_mjcf(&self, _settings: &Self::Settings) -> Option<Result<String>> {
        None
    }
}

/// The answer to a posture query: for programs and for people.
#[derive(Clone, Debug, PartialEq)]
pub struct PostureReport {
    /// The answer as JSON (`query --posture --json`).
    pub value: serde_json::Value,
    /// The answer as lines of text.
    pub text: String,
}

/// A [`Task`] as the harness holds it: its settings as a TOML table. Implemented for every
/// [`Task`]; implement [`Task`], not this.
pub trait DynTask: Send + Sync {
    /// See [`Task::name`].
    fn name(&self) -> &'static str;
    /// See [`Task::about`].
    fn about(&self) -> &'static str;
    /// The preset: the run's settings and the task's own as a table.
    fn preset(&self) -> Result<(RunPreset, toml::Table)>;
    /// Reads `settings` as the task's settings: an unknown key or a wrong type is an error.
    fn parse(&self, settings: &toml::Table) -> Result<()>;
    /// See [`Task::resolve`]; `settings` is replaced by the resolved ones.
    fn resolve(&self, settings: &mut toml::Table, run: &RunView) -> Result<Resolved>;
    /// See [`Task::sizes`].
    fn sizes(&self, settings: &toml::Table) -> Result<Sizes>;
    /// See [`Task::plant`].
    fn plant(&self, settings: &toml::Table) -> Result<Arc<dyn Plant>>;
    /// See [`Task::setup`].
    fn setup(&self, settings: &toml::Table, monitor: &dyn Monitor) -> Result<TaskSetup>;
    /// See [`Task::label`].
    fn label(&self, settings: &toml::Table) -> Result<String>;
    /// See [`Task::point_dim`].
    fn point_dim(&self, settings: &toml::Table) -> Result<Option<usize>>;
    /// See [`Task::suite`].
    fn suite(&self, quick: bool) -> Vec<SuiteTask>;
    /// See [`Task::thresholds`].
    fn thresholds(&self, settings: &toml::Table) -> Result<[f64; 2]>;
    /// See [`Task::flags`].
    fn flags(&self) -> Vec<TaskFlag>;
    /// See [`Task::posture`].
    fn posture(&self, settings: &toml::Table, q: &[f64]) -> Option<Result<PostureReport>>;
    /// See [`Task::scene_mjcf`].
    fn scene_mjcf(&self, settings: &toml::Table) -> Option<Result<String>>;
}

impl std::fmt::Debug for dyn DynTask {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Task({})", self.name())
    }
}

/// The typed settings of `task` in `table`.
fn typed<T: Task + ?Sized>(task: &T, table: &toml::Table) -> Result<T::Settings> {
    toml::Value::Table(table.clone())
        .try_into()
        .map_err(|e| Error::Config(format!("the {} settings: {e}", task.name())))
}

/// `settings` as a table.
fn table<S: Serialize>(settings: &S) -> Result<toml::Table> {
    toml::Table::try_from(settings).map_err(|e| Error::Config(e.to_string()))
}

impl<T: Task> DynTask for T {
    fn name(&self) -> &'static str {
        Task::name(self)
    }
    fn about(&self) -> &'static str {
        Task::about(self)
    }
    fn preset(&self) -> Result<(RunPreset, toml::Table)> {
        let (run, settings) = Task::preset(self);
        Ok((run, table(&settings)?))
    }
    fn parse(&self, settings: &toml::Table) -> Result<()> {
        typed(self, settings).map(drop)
    }
    fn resolve(&self, settings: &mut toml::Table, run: &RunView) -> Result<Resolved> {
        let mut s = typed(self, settings)?;
        let resolved = Task::resolve(self, &mut s, run)?;
        *settings = table(&s)?;
        Ok(resolved)
    }
    fn sizes(&self, settings: &toml::Table) -> Result<Sizes> {
        Ok(Task::sizes(self, &typed(self, settings)?))
    }
    fn plant(&self, settings: &toml::Table) -> Result<Arc<dyn Plant>> {
        Task::plant(self, &typed(self, settings)?)
    }
    fn setup(&self, settings: &toml::Table, monitor: &dyn Monitor) -> Result<TaskSetup> {
        Task::setup(self, &typed(self, settings)?, monitor)
    }
    fn label(&self, settings: &toml::Table) -> Result<String> {
        Ok(Task::label(self, &typed(self, settings)?))
    }
    fn point_dim(&self, settings: &toml::Table) -> Result<Option<usize>> {
        Task::point_dim(self, &typed(self, settings)?)
    }
    fn suite(&self, quick: bool) -> Vec<SuiteTask> {
        Task::suite(self, quick)
    }
    fn thresholds(&self, settings: &toml::Table) -> Result<[f64; 2]> {
        Ok(Task::thresholds(self, &typed(self, settings)?))
    }
    fn flags(&self) -> Vec<TaskFlag> {
        Task::flags(self)
    }
    fn posture(&self, settings: &toml::Table, q: &[f64]) -> Option<Result<PostureReport>> {
        match typed(self, settings) {
            Ok(s) => Task::posture(self, &s, q),
            Err(e) => Some(Err(e)),
        }
    }
    fn scene_mjcf(&self, settings: &toml::Table) -> Option<Result<String>> {
        match typed(self, settings) {
            Ok(s) => Task::scene_mjcf(self, &s),
            Err(e) => Some(Err(e)),
        }
    }
}
