//! The babbler, its proposals and reports, and saved skills.

use crate::callables::{PyPlant, criterion};
use crate::convert::{
    Failure, array1, array2, flags, from_python, lib_err, rows, to_py, to_python, vector,
};
use crate::plant::PyExperimentPlant;
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyTuple};
use serde::{Deserialize, Serialize};
use skill_babbling::Babbler;
use skill_babbling::core::{
    ActionBounds, BabblerState, BabblingParams, Check, Demonstration, EpisodeReport, GaussianNoise,
    Plant, Proposal, Prototypes, Rows, SkillBabbler, WorkspaceModel, predict_clipped,
};
use skill_babbling::experiments::{Config, Experiment, Skill};
use skill_babbling::learners::{AnyLearner, AnyModel, ElmParams, HybridParams, LlmParams};
use skill_babbling::strategies::{AnyStrategy, StrategyKind, StrategySettings};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// The plant of an episode: a Python callable, or a paper experiment's plant run in Rust.
pub(crate) enum AnyPlant {
    Python(PyPlant),
    Rust(Arc<dyn Plant>),
}

/// Exploration noise: one σ for all action dimensions or one per dimension.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Sigma {
    Isotropic(f64),
    Diagonal(Vec<f64>),
}

/// The constructor settings of a babbler built from Python.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Settings {
    pub initial_action: Vec<f64>,
    pub initial_outcome: Vec<f64>,
    pub rollouts: usize,
    pub gamma: f64,
    pub sigma_act: Sigma,
    pub sigma_task: f64,
    pub bounds: Option<(Vec<f64>, Vec<f64>)>,
    /// The box valid outcomes lie in (absent in settings saved before it could be given).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub outcome_bounds: Option<(Vec<f64>, Vec<f64>)>,
    pub learner: AnyLearner,
    /// The exploration strategy as it starts (absent in settings saved before strategies
    /// could be chosen: the paper's).
    #[serde(default)]
    pub strategy: AnyStrategy,
    pub seed: u64,
    pub parallel: bool,
    /// Probes per prototype when `run` ends (absent in settings saved before probes: 3).
    #[serde(default = "default_probes")]
    pub probes: usize,
}

fn default_probes() -> usize {
    BabblingParams::new(1, 1.0).probes
}

/// Where a babbler's components come from.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Origin {
    /// Built from Python settings.
    Custom(Settings),
    /// One of the paper's experiments, with its resolved settings.
    Experiment(Config),
}

const PY_FORMAT: &str = "skill-babbling/python-skill";

/// A skill saved from a babbler built from Python by earlier versions (read, never written).
#[derive(Serialize, Deserialize)]
struct CustomSkill {
    format: String,
    version: u32,
    settings: Settings,
    model: AnyModel,
    workspace: Prototypes,
}

fn learner_arg(obj: Option<&Bound<'_, PyAny>>, gamma: f64) -> PyResult<AnyLearner> {
    let Some(obj) = obj else {
        // The library's default learner, as in the experiments' presets: the hybrid, with its
        // residual's radius d = γ.
        return AnyLearner::new(
            skill_babbling::learners::LearnerKind::Hybrid,
            &ElmParams::default(),
            &LlmParams::default(),
            &HybridParams {
                radius: gamma,
                ..HybridParams::default()
            },
        )
        .map_err(lib_err);
    };
    let mut value = if let Ok(s) = obj.extract::<String>() {
        serde_json::json!({ "kind": s })
    } else if obj.hasattr("_settings")? {
        from_python(&obj.call_method0("_settings")?, "learner")?
    } else {
        return Err(PyTypeError::new_err(format!(
            "`learner` must be \"elm\", \"llm\", \"hybrid\", sb.Elm(...), sb.Llm(...) or \
             sb.Hybrid(...), got {}",
            obj.repr()?
        )));
    };
    let kind = value
        .get("kind")
        .and_then(|k| k.as_str())
        .unwrap_or("")
        .to_string();
    let defaults = match kind.as_str() {
        "elm" => serde_json::to_value(ElmParams::default()),
        "llm" => serde_json::to_value(LlmParams {
            radius: gamma,
            ..LlmParams::default()
        }),
        // The ELM's defaults for its global part, the LLM's (d = γ) for its residual.
        "hybrid" => Ok(serde_json::json!({
            "elm": ElmParams::default(),
            "residual": HybridParams {
                radius: gamma,
                ..HybridParams::default()
            },
        })),
        _ => {
            return Err(PyValueError::new_err(format!(
                "`learner` = {kind:?}: must be \"elm\", \"llm\" or \"hybrid\""
            )));
        }
    }
    .map_err(|e| PyValueError::new_err(e.to_string()))?;
    fill_defaults(&mut value, defaults);
    serde_json::from_value(value).map_err(|e| PyValueError::new_err(format!("`learner`: {e}")))
}

/// A `(lower, upper)` argument called `name`, each of length `len`.
fn box_arg(b: &Bound<'_, PyAny>, name: &str, len: usize) -> PyResult<(Vec<f64>, Vec<f64>)> {
    let (lo, hi): (Bound<'_, PyAny>, Bound<'_, PyAny>) = b.extract().map_err(|_| {
        PyTypeError::new_err(format!(
            "`{name}` must be a pair (lower ({len},), upper ({len},))"
        ))
    })?;
    Ok((
        vector(&lo, &format!("{name}[0] (lower)"), Some(len))?,
        vector(&hi, &format!("{name}[1] (upper)"), Some(len))?,
    ))
}

/// The `strategy` argument: `None` (the paper's), a name, or a dict with the name under
/// `"kind"` and the strategy's settings beside it (or under its sections' names, such as
/// `"competence-seeds"`, for a strategy with several).
fn strategy_arg(obj: Option<&Bound<'_, PyAny>>) -> PyResult<AnyStrategy> {
    let Some(obj) = obj else {
        return Ok(AnyStrategy::default());
    };
    let names = || {
        StrategyKind::ALL
            .iter()
            .map(|k| format!("\"{k}\""))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let (kind, rest) = if let Ok(name) = obj.extract::<String>() {
        (name, serde_json::Map::new())
    } else if obj.is_instance_of::<pyo3::types::PyDict>() {
        let serde_json::Value::Object(mut map) = from_python(obj, "strategy")? else {
            unreachable!("a dict is a JSON object")
        };
        match map.remove("kind") {
            Some(serde_json::Value::String(k)) => (k, map),
            _ => {
                return Err(PyValueError::new_err(format!(
                    "`strategy` dict needs \"kind\": one of {}",
                    names()
                )));
            }
        }
    } else {
        return Err(PyTypeError::new_err(format!(
            "`strategy` must be a name ({}) or a dict with \"kind\", got {}",
            names(),
            obj.repr()?
        )));
    };
    let kind: StrategyKind = kind.parse().map_err(lib_err)?;
    let sections = [
        "competence-seeds",
        "adaptive-noise",
        "goal-babbling",
        "random-goal-nn",
        "sagg-riac",
    ];
    let own = sections.contains(&kind.name()).then(|| kind.name());
    let mut settings = serde_json::Map::new();
    let mut flat = serde_json::Map::new();
    for (k, v) in rest {
        if sections.contains(&k.as_str()) {
            settings.insert(k, v);
        } else {
            flat.insert(k, v);
        }
    }
    if !flat.is_empty() {
        let Some(own) = own else {
            return Err(PyValueError::new_err(format!(
                "`strategy` \"{kind}\" takes no settings of its own: got {:?}",
                flat.keys().collect::<Vec<_>>()
            )));
        };
        settings.insert(own.to_string(), serde_json::Value::Object(flat));
    }
    let settings: StrategySettings = serde_json::from_value(serde_json::Value::Object(settings))
        .map_err(|e| PyValueError::new_err(format!("`strategy`: {e}")))?;
    AnyStrategy::new(kind, &settings).map_err(lib_err)
}

/// Adds every key of `defaults` that `value` lacks, recursively into objects (the hybrid's
/// `elm` and `residual` settings).
fn fill_defaults(value: &mut serde_json::Value, defaults: serde_json::Value) {
    if let (Some(v), serde_json::Value::Object(d)) = (value.as_object_mut(), defaults) {
        for (k, x) in d {
            match v.get_mut(&k) {
                Some(given) => fill_defaults(given, x),
                None => {
                    v.insert(k, x);
                }
            }
        }
    }
}

fn build_custom(
    settings: &Settings,
    criteria: &[Bound<'_, PyAny>],
    failure: &Failure,
) -> PyResult<Babbler> {
    let s = settings;
    let m = s.initial_outcome.len();
    let params = BabblingParams::new(s.rollouts, s.sigma_task)
        .parallel(s.parallel)
        .probes(s.probes)
        .check()
        .map_err(lib_err)?;
    let noise = match &s.sigma_act {
        Sigma::Isotropic(v) => GaussianNoise::isotropic(*v),
        Sigma::Diagonal(v) => GaussianNoise::diagonal(v.clone()),
    }
    .map_err(lib_err)?;
    let workspace = Prototypes::new(m, s.gamma).map_err(lib_err)?;
    let crits = criteria
        .iter()
        .enumerate()
        .map(|(i, c)| criterion(c, i, m, failure))
        .collect::<PyResult<Vec<_>>>()?;
    let mut builder = SkillBabbler::builder(params, s.learner.clone(), workspace, noise)
        .criteria(crits)
        .seed(s.seed)
        .strategy(s.strategy.clone());
    if let Some((lo, hi)) = &s.bounds {
        builder = builder.bounds(ActionBounds::new(lo.clone(), hi.clone()).map_err(lib_err)?);
    }
    if let Some((lo, hi)) = &s.outcome_bounds {
        builder =
            builder.outcome_bounds(ActionBounds::new(lo.clone(), hi.clone()).map_err(lib_err)?);
    }
    builder
        .start(Demonstration::new(
            s.initial_action.clone(),
            s.initial_outcome.clone(),
        ))
        .map_err(lib_err)
}

/// Writes the skill of `babbler` to `file`: the CLI's skill file for a paper experiment, the
/// settings with the models for a babbler built in Python.
pub(crate) fn write_skill(
    origin: &Origin,
    babbler: &Babbler,
    file: &Path,
) -> skill_babbling::Result<()> {
    match origin {
        Origin::Experiment(c) => Skill::of_babbler(babbler, Some(c)).save(file),
        Origin::Custom(s) => {
            // The library's one skill format, with the Python constructor's settings kept
            // beside the babbler's, so that `skill-babbling query` reads it too.
            let mut skill = Skill::of_babbler(babbler, None);
            if let Some(b) = skill.babbler.as_mut() {
                b.binding = Some(
                    serde_json::to_value(s)
                        .map_err(|e| skill_babbling::Error::file(file, "skill file", e))?,
                );
            }
            skill.save(file)
        }
    }
}

/// A babbler: Algorithm 1 of the paper, one episode at a time.
///
/// ``Babbler(initial_action, initial_outcome, rollouts=10, gamma=0.1, sigma_act=0.2,
/// sigma_task=None, bounds=None, learner="hybrid", criteria=(), seed=1, parallel=False,
/// strategy=None, outcome_bounds=None, probes=3)``
///
/// - ``initial_action``: the demonstration y_ini, shape (N,), action units (e.g. rad).
/// - ``initial_outcome``: its outcome x_ini, shape (M,), task-space units (e.g. m).
/// - ``rollouts``: R, rollouts per episode.
/// - ``gamma``: γ, radius of the workspace model's spheres, task-space units.
/// - ``sigma_act``: σ_act, exploration noise in action units: a float or shape (N,).
/// - ``sigma_task``: σ_tsk, spread of the targets around the seed, task-space units
///   (default 0.75 γ).
/// - ``bounds``: ``(lower, upper)``, each shape (N,): every proposed action is clipped to it.
/// - ``outcome_bounds``: ``(lower, upper)``, each shape (M,): an outcome outside it is a failed
///   execution, never learned; goal-directed strategies draw their goals in it.
/// - ``learner``: ``"hybrid"`` (the default: the ELM with a locally linear model of its
///   residual), ``"elm"`` (the paper's), ``"llm"``, ``sb.Elm(...)``, ``sb.Llm(...)`` or
///   ``sb.Hybrid(...)``.
/// - ``criteria``: extra weighting criteria: ``sb.Softmax``, ``sb.InRegion``, ``sb.Feasible``,
///   ``sb.Direction`` or callables ``(seed (M,), targets (R, M), actions (R, N), outcomes (R, M))
///   -> R weights``.
/// - ``seed``: seed of the run's random stream.
/// - ``strategy``: how episodes explore (docs/strategies.md): ``None`` or
///   ``"skill-babbling"`` (the paper's), ``"competence-seeds"``, ``"adaptive-noise"``,
///   ``"competence-adaptive"``, ``"motor-babbling"``, ``"goal-babbling"``,
///   ``"random-goal-nn"``, ``"sagg-riac"``, or a dict such as
///   ``{"kind": "goal-babbling", "home_probability": 0.2}``.
/// - ``parallel``: run an episode's rollouts of a Rust plant on all cores (results do not
///   depend on it).
/// - ``probes``: probes per prototype with which ``run`` measures the skill when it ends, for
///   ``expected_error`` (0 to 100; 0: none). Nothing is learned from them.
///
/// Arrays may be float32, integer or lists: they are converted to float64.
#[pyclass(module = "skill_babbling", name = "Babbler")]
pub struct PyBabbler {
    pub inner: Babbler,
    pub(crate) origin: Origin,
    criteria: Vec<Py<PyAny>>,
    pub(crate) failure: Failure,
}

impl PyBabbler {
    pub fn from_experiment(exp: &Experiment, seed: u64) -> PyResult<Self> {
        Ok(PyBabbler {
            inner: exp.babbler_with_seed(seed).map_err(lib_err)?,
            origin: Origin::Experiment((**exp.config()).clone()),
            criteria: Vec::new(),
            failure: Failure::default(),
        })
    }

    fn n(&self) -> usize {
        self.inner.action_dim()
    }

    fn save_skill(&self, babbler: &Babbler, file: &Path) -> skill_babbling::Result<()> {
        write_skill(&self.origin, babbler, file)
    }

    /// An independent copy, with its own criteria and failure slot (what `copy.copy` gives).
    pub(crate) fn duplicate(slf: &Bound<'_, Self>) -> PyResult<Self> {
        Self::__deepcopy__(slf, None)
    }

    /// Takes over the babbler of `other` (a duplicate that ran), with its failure slot.
    pub(crate) fn take(&mut self, other: Babbler, failure: Failure) {
        self.inner = other;
        self.failure = failure;
    }

    fn m(&self) -> usize {
        self.inner.outcome_dim()
    }

    /// Runs `f` and, if it failed, withdraws the pending proposal so the babbler is as before
    /// the episode's ask.
    fn guarded<T>(
        &mut self,
        f: impl FnOnce(&mut Babbler) -> skill_babbling::Result<T>,
    ) -> PyResult<T> {
        match f(&mut self.inner) {
            Ok(v) => Ok(v),
            Err(e) => {
                self.inner.withdraw();
                Err(to_py(e, Some(&self.failure)))
            }
        }
    }

    fn report(&self, py: Python<'_>, r: EpisodeReport) -> PyResult<PyReport> {
        let outcomes = r.outcomes();
        Ok(PyReport {
            episode: r.episode,
            seed_index: r.seed_index,
            seed: array1(py, &r.seed).into_any().unbind(),
            targets: array2(py, &r.targets).into_any().unbind(),
            actions: array2(py, &r.actions).into_any().unbind(),
            outcomes: array2(py, &outcomes).into_any().unbind(),
            feasible: r.rollouts.iter().map(|r| r.feasible).collect(),
            weights: array1(py, &r.weights).into_any().unbind(),
            added: r.added.clone(),
            prototypes: r.prototypes,
            invalid: r.invalid,
            learned: r.learned,
            elapsed: r.elapsed.as_secs_f64(),
        })
    }

    pub(crate) fn plant_of(&self, plant: &Bound<'_, PyAny>) -> PyResult<AnyPlant> {
        if let Ok(p) = plant.cast::<PyExperimentPlant>() {
            let p = p.get().plant.clone();
            if p.action_dim() != self.n() || p.outcome_dim() != self.m() {
                return Err(PyValueError::new_err(format!(
                    "`plant` is {}→{}, the babbler {}→{}",
                    p.action_dim(),
                    p.outcome_dim(),
                    self.n(),
                    self.m()
                )));
            }
            return Ok(AnyPlant::Rust(p));
        }
        if !plant.is_callable() {
            return Err(PyTypeError::new_err(format!(
                "`plant` must be a callable actions (R, N) -> outcomes (R, M), got {}",
                plant.repr()?
            )));
        }
        Ok(AnyPlant::Python(PyPlant {
            func: plant.clone().unbind(),
            n: self.n(),
            m: self.m(),
            bounds: self.inner.bounds().cloned(),
            failure: self.failure.clone(),
        }))
    }

    /// [`PyBabbler::calibrate`] on a plant already checked; a paper experiment's plant runs
    /// without the GIL.
    fn calibrate_on(&mut self, py: Python<'_>, plant: &AnyPlant) -> PyResult<usize> {
        let failure = self.failure.clone();
        let inner = &mut self.inner;
        let measured = match plant {
            AnyPlant::Python(p) => inner.calibrate(p),
            AnyPlant::Rust(p) => py.detach(|| inner.calibrate(&**p)),
        };
        measured.map_err(|e| to_py(e, Some(&failure)))
    }

    /// One episode on `plant`; a paper experiment's plant runs without the GIL.
    fn step_on(&mut self, py: Python<'_>, plant: &AnyPlant) -> PyResult<EpisodeReport> {
        match plant {
            AnyPlant::Python(p) => self.guarded(|b| b.step(p)),
            AnyPlant::Rust(p) => {
                let inner = &mut self.inner;
                match py.detach(|| inner.step(&**p)) {
                    Ok(r) => Ok(r),
                    Err(e) => {
                        self.inner.withdraw();
                        Err(to_py(e, Some(&self.failure)))
                    }
                }
            }
        }
    }
}

#[pymethods]
impl PyBabbler {
    #[new]
    #[pyo3(signature = (initial_action, initial_outcome, rollouts=10, gamma=0.1, sigma_act=None,
        sigma_task=None, bounds=None, learner=None, criteria=None, seed=1, parallel=false,
        strategy=None, outcome_bounds=None, probes=3))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        initial_action: &Bound<'_, PyAny>,
        initial_outcome: &Bound<'_, PyAny>,
        rollouts: i64,
        gamma: f64,
        sigma_act: Option<&Bound<'_, PyAny>>,
        sigma_task: Option<f64>,
        bounds: Option<&Bound<'_, PyAny>>,
        learner: Option<&Bound<'_, PyAny>>,
        criteria: Option<&Bound<'_, PyAny>>,
        seed: i64,
        parallel: bool,
        strategy: Option<&Bound<'_, PyAny>>,
        outcome_bounds: Option<&Bound<'_, PyAny>>,
        probes: i64,
    ) -> PyResult<Self> {
        let y = vector(initial_action, "initial_action", None)?;
        let x = vector(initial_outcome, "initial_outcome", None)?;
        if y.is_empty() || x.is_empty() {
            return Err(PyValueError::new_err(
                "`initial_action` and `initial_outcome` must have at least one entry",
            ));
        }
        if let Some(v) = y.iter().find(|v| !v.is_finite()) {
            return Err(PyValueError::new_err(format!(
                "`initial_action` holds {v}: must be finite"
            )));
        }
        if let Some(v) = x.iter().find(|v| !v.is_finite()) {
            return Err(PyValueError::new_err(format!(
                "`initial_outcome` holds {v}: must be finite"
            )));
        }
        if rollouts < 1 {
            return Err(PyValueError::new_err(format!(
                "`rollouts` = {rollouts}: must be an integer >= 1"
            )));
        }
        if seed < 0 {
            return Err(PyValueError::new_err(format!(
                "`seed` = {seed}: must be an integer >= 0"
            )));
        }
        if !(0..=skill_babbling::core::MAX_PROBES as i64).contains(&probes) {
            return Err(PyValueError::new_err(format!(
                "`probes` = {probes}: must be an integer in [0, {}]",
                skill_babbling::core::MAX_PROBES
            )));
        }
        if !(gamma.is_finite() && gamma > 0.0) {
            return Err(PyValueError::new_err(format!(
                "`gamma` = {gamma}: must be finite and > 0"
            )));
        }
        let sigma_act = match sigma_act {
            None => Sigma::Isotropic(0.2),
            Some(s) => match s.extract::<f64>() {
                Ok(v) => Sigma::Isotropic(v),
                Err(_) => Sigma::Diagonal(vector(s, "sigma_act", Some(y.len()))?),
            },
        };
        let bounds = bounds.map(|b| box_arg(b, "bounds", y.len())).transpose()?;
        let outcome_bounds = outcome_bounds
            .map(|b| box_arg(b, "outcome_bounds", x.len()))
            .transpose()?;
        let crits: Vec<Bound<'_, PyAny>> = match criteria {
            None => Vec::new(),
            Some(c) => c
                .try_iter()
                .map_err(|_| PyTypeError::new_err("`criteria` must be a sequence of criteria"))?
                .collect::<PyResult<_>>()?,
        };
        let settings = Settings {
            learner: learner_arg(learner, gamma)?,
            strategy: strategy_arg(strategy)?,
            outcome_bounds,
            initial_action: y,
            initial_outcome: x,
            rollouts: rollouts as usize,
            gamma,
            sigma_act,
            sigma_task: sigma_task.unwrap_or(0.75 * gamma),
            bounds,
            seed: seed as u64,
            parallel,
            probes: probes as usize,
        };
        let failure = Failure::default();
        let inner = build_custom(&settings, &crits, &failure)?;
        Ok(PyBabbler {
            inner,
            origin: Origin::Custom(settings),
            criteria: crits.into_iter().map(|c| c.unbind()).collect(),
            failure,
        })
    }

    /// Proposes the next episode (Algorithm 1, lines 4-7): a ``Proposal`` with ``targets``
    /// (R, M) and ``actions`` (R, N). Asking again before ``tell`` returns the same proposal.
    fn ask(&mut self, py: Python<'_>) -> PyProposal {
        let p = self.inner.ask();
        PyProposal::new(py, &p)
    }

    /// Withdraws the pending proposal: the babbler is exactly as before that ``ask``.
    /// Returns whether there was one.
    fn withdraw(&mut self) -> bool {
        self.inner.withdraw()
    }

    /// The former name of :meth:`withdraw`, kept for scripts written against it.
    fn cancel(&mut self) -> bool {
        self.inner.withdraw()
    }

    /// Learns from what the pending proposal's actions produced (Algorithm 1, lines 8-16).
    ///
    /// ``outcomes``: shape (R, M), task-space units; non-finite rows get weight 0 and are
    /// counted in the report's ``invalid``. ``feasible``: optional (R,) booleans (default: all
    /// feasible). Returns the ``EpisodeReport``. An exception in a criterion propagates and
    /// leaves the babbler as before the ask.
    #[pyo3(signature = (outcomes, feasible=None))]
    fn tell(
        &mut self,
        py: Python<'_>,
        outcomes: &Bound<'_, PyAny>,
        feasible: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<PyReport> {
        let Some(r) = self.inner.pending().map(|p| p.actions.rows()) else {
            return Err(PyValueError::new_err(
                "tell() without a pending proposal: call ask() first",
            ));
        };
        let (x, _) = rows(outcomes, "outcomes", Some(r), self.m(), false)?;
        let f = match feasible {
            Some(f) => Some(flags(f, "feasible", r)?),
            None => None,
        };
        let report = self.guarded(|b| b.tell_outcomes(&x, f.as_deref()))?;
        self.report(py, report)
    }

    /// Runs one episode on ``plant`` (actions (R, N) -> outcomes (R, M), (outcomes,
    /// feasible) or (outcomes, feasible, trajectories (R, S, D))) and returns its report.
    fn step(&mut self, py: Python<'_>, plant: &Bound<'_, PyAny>) -> PyResult<PyReport> {
        let plant = self.plant_of(plant)?;
        let report = self.step_on(py, &plant)?;
        self.report(py, report)
    }

    /// Runs ``episodes`` more episodes on ``plant``, a callable mapping the episode's actions
    /// (R, N) to outcomes (R, M), to ``(outcomes, feasible)`` with (R,) booleans, or to
    /// ``(outcomes, feasible, trajectories)`` with the motions (R, S, D) that criteria over the
    /// motion need (bin picking's path length); it is called once per episode.
    ///
    /// ``callback(report)`` is called after each episode; returning ``False`` stops.
    /// ``progress``: text progress on stderr (default: when stderr is a terminal). An
    /// exception in the plant, a criterion or the callback propagates; the failed episode is
    /// withdrawn. Ctrl-C stops after the current episode with ``KeyboardInterrupt``. Returns
    /// the number of episodes run.
    #[pyo3(signature = (plant, episodes=1000, callback=None, progress=None))]
    fn run(
        slf: &Bound<'_, Self>,
        plant: &Bound<'_, PyAny>,
        episodes: i64,
        callback: Option<&Bound<'_, PyAny>>,
        progress: Option<bool>,
    ) -> PyResult<u64> {
        let py = slf.py();
        if episodes < 0 {
            return Err(PyValueError::new_err(format!(
                "`episodes` = {episodes}: must be an integer >= 0"
            )));
        }
        let episodes = episodes as u64;
        let plant = slf.borrow().plant_of(plant)?;
        let stderr = py.import("sys")?.getattr("stderr")?;
        let progress = match progress {
            Some(p) => p,
            None => stderr
                .call_method0("isatty")
                .and_then(|v| v.extract::<bool>())
                .unwrap_or(false),
        };
        let every = (episodes / 100).max(1);
        let mut done = 0;
        while done < episodes {
            py.check_signals()?;
            let report = {
                let mut me = slf.borrow_mut();
                let r = me.step_on(py, &plant)?;
                if callback.is_some() {
                    Some(me.report(py, r)?)
                } else {
                    None
                }
            };
            done += 1;
            if progress && (done.is_multiple_of(every) || done == episodes) {
                let me = slf.borrow();
                stderr.call_method1(
                    "write",
                    (format!(
                        "\rbabbling: {done}/{episodes} episodes, {} prototypes",
                        me.inner.workspace().len()
                    ),),
                )?;
                if done == episodes {
                    stderr.call_method1("write", ("\n",))?;
                }
            }
            if let (Some(cb), Some(r)) = (callback, report) {
                let out = cb.call1((r,))?;
                if out.is(PyBool::new(py, false)) {
                    break;
                }
            }
        }
        // As a run of the CLI ends: the skill is measured for `expected_error`.
        if done > 0 && slf.borrow().inner.params().probes > 0 {
            slf.borrow_mut().calibrate_on(py, &plant)?;
        }
        Ok(done)
    }

    /// Measures the skill as it is now, as ``run`` does when it ends: executes the
    /// noise-free action for ``probes`` targets per prototype (at least one) on ``plant`` in
    /// one call of (K, N) actions, and keeps their errors for ``expected_error``. Nothing is
    /// learned. Returns the number of probes measured.
    fn calibrate(&mut self, py: Python<'_>, plant: &Bound<'_, PyAny>) -> PyResult<usize> {
        let plant = self.plant_of(plant)?;
        self.calibrate_on(py, &plant)
    }

    /// The error expected when the skill is asked for ``targets`` (K, M) (or (M,)): (K,) (or
    /// a float), task-space units, from the errors measured nearby by the last calibration
    /// (``run``'s end, or ``calibrate``) plus the distance beyond the explored workspace.
    fn expected_error<'py>(
        &self,
        py: Python<'py>,
        targets: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let (t, single) = rows(targets, "targets", None, self.m(), true)?;
        if self.inner.error_map().is_empty() {
            return Err(PyValueError::new_err(
                "no expected error yet: the skill has not been measured; call \
                 calibrate(plant), or run(plant, ...) with probes > 0",
            ));
        }
        let e: Vec<f64> = t
            .iter()
            .map(|x| self.inner.expected_error(x).unwrap_or(f64::INFINITY))
            .collect();
        floats_out(py, e, single)
    }

    /// The actions for ``targets``: shape (K, M) (or (M,) for one target), task-space units;
    /// returns (K, N) (or (N,)) actions, clipped to the bounds. Runs without the GIL.
    fn predict<'py>(
        &self,
        py: Python<'py>,
        targets: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let (t, single) = rows(targets, "targets", None, self.m(), true)?;
        let inner = &self.inner;
        let y = py.detach(|| inner.predict(&t)).map_err(lib_err)?;
        Ok(rows_out(py, &y, single))
    }

    /// For ``targets`` (K, M) (or (M,)), whether each lies inside the explored workspace
    /// (within γ of a prototype): K booleans (or one).
    fn inside<'py>(
        &self,
        py: Python<'py>,
        targets: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let (t, single) = rows(targets, "targets", None, self.m(), true)?;
        inside_of(py, self.inner.workspace(), &t, single)
    }

    /// The workspace model's prototypes, shape (P, M), task-space units.
    #[getter]
    fn prototypes<'py>(&self, py: Python<'py>) -> Bound<'py, PyAny> {
        prototypes_of(py, self.inner.workspace())
    }

    /// Episodes run so far.
    #[getter]
    fn episode(&self) -> u64 {
        self.inner.episode()
    }

    /// Episodes since the workspace model last grew.
    #[getter]
    fn since_growth(&self) -> u64 {
        self.inner.since_growth()
    }

    /// N, the action dimension.
    #[getter]
    fn action_dim(&self) -> usize {
        self.n()
    }

    /// M, the outcome (task-space) dimension.
    #[getter]
    fn outcome_dim(&self) -> usize {
        self.m()
    }

    /// R, rollouts per episode.
    #[getter]
    fn rollouts(&self) -> usize {
        self.inner.params().rollouts
    }

    /// γ, the workspace model's radius (task-space units).
    #[getter]
    fn gamma(&self) -> f64 {
        self.inner.workspace().radius()
    }

    /// Names of the weighting criteria, the efficiency criterion first.
    #[getter]
    fn criteria(&self) -> Vec<String> {
        self.inner
            .criteria()
            .into_iter()
            .map(String::from)
            .collect()
    }

    /// The demonstration y_ini, shape (N,) (clipped to the bounds).
    #[getter]
    fn initial_action<'py>(&self, py: Python<'py>) -> Bound<'py, PyAny> {
        array1(py, self.inner.initial_action()).into_any()
    }

    /// Its outcome x_ini, shape (M,).
    #[getter]
    fn initial_outcome<'py>(&self, py: Python<'py>) -> Bound<'py, PyAny> {
        array1(py, self.inner.initial_outcome()).into_any()
    }

    /// The name of the paper's experiment this babbler belongs to, or None.
    #[getter]
    fn experiment(&self) -> Option<String> {
        match &self.origin {
            Origin::Experiment(c) => Some(c.experiment.clone()),
            Origin::Custom(_) => None,
        }
    }

    /// The learner's kind, ``"elm"``, ``"llm"`` or ``"hybrid"``.
    #[getter]
    fn learner(&self) -> &'static str {
        self.inner.model().kind().name()
    }

    /// The exploration strategy's name, e.g. ``"skill-babbling"`` or ``"goal-babbling"``.
    #[getter]
    fn strategy(&self) -> &'static str {
        self.inner.strategy().kind().name()
    }

    /// Saves the learned skill: to ``path/skill.json`` when ``path`` is a folder or has no
    /// ``.json`` suffix, else to ``path``. A babbler of a paper experiment writes the CLI's
    /// skill file (``skill-babbling query`` reads it); others write their settings with the
    /// models. Returns the file written.
    fn save(&self, path: PathBuf) -> PyResult<PathBuf> {
        let file = if path.is_dir() || path.extension().is_none_or(|e| e != "json") {
            std::fs::create_dir_all(&path).map_err(|e| {
                pyo3::exceptions::PyOSError::new_err(format!("{}: {e}", path.display()))
            })?;
            path.join("skill.json")
        } else {
            path
        };
        self.save_skill(&self.inner, &file).map_err(lib_err)?;
        Ok(file)
    }

    /// The babbler's state as JSON (episode, random stream, models, pending proposal).
    fn state_json(&self) -> PyResult<String> {
        serde_json::to_string(&self.inner.state()).map_err(|e| PyValueError::new_err(e.to_string()))
    }

    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyAny>> {
        let py = slf.py();
        let me = slf.borrow();
        let origin =
            serde_json::to_string(&me.origin).map_err(|e| PyValueError::new_err(e.to_string()))?;
        let crits = PyTuple::new(py, me.criteria.iter().map(|c| c.clone_ref(py)))?;
        let args = (origin, me.state_json()?, crits).into_pyobject(py)?;
        PyTuple::new(
            py,
            [
                py.import("skill_babbling")?.getattr("_unpickle_babbler")?,
                args.into_any(),
            ],
        )
        .map(|t| t.into_any())
    }

    /// Rebuilds a pickled babbler (used by pickle).
    #[staticmethod]
    fn _restore(origin: &str, state: &str, criteria: Vec<Bound<'_, PyAny>>) -> PyResult<Self> {
        let origin: Origin = serde_json::from_str(origin)
            .map_err(|e| PyValueError::new_err(format!("pickled settings: {e}")))?;
        let state: BabblerState<AnyModel, Prototypes, AnyStrategy> = serde_json::from_str(state)
            .map_err(|e| PyValueError::new_err(format!("pickled state: {e}")))?;
        let failure = Failure::default();
        let mut inner = match &origin {
            Origin::Custom(s) => build_custom(s, &criteria, &failure)?,
            Origin::Experiment(c) => {
                let exp =
                    Experiment::new(c.clone().resolve().map_err(lib_err)?).map_err(lib_err)?;
                exp.babbler_with_seed(c.seed).map_err(lib_err)?
            }
        };
        inner.restore(state).map_err(lib_err)?;
        Ok(PyBabbler {
            inner,
            origin,
            criteria: criteria.into_iter().map(|c| c.unbind()).collect(),
            failure,
        })
    }

    fn __copy__(slf: &Bound<'_, Self>) -> PyResult<Self> {
        Self::__deepcopy__(slf, None)
    }

    #[pyo3(signature = (_memo=None))]
    fn __deepcopy__(slf: &Bound<'_, Self>, _memo: Option<&Bound<'_, PyAny>>) -> PyResult<Self> {
        let py = slf.py();
        let me = slf.borrow();
        let origin =
            serde_json::to_string(&me.origin).map_err(|e| PyValueError::new_err(e.to_string()))?;
        let crits: Vec<Bound<'_, PyAny>> = me.criteria.iter().map(|c| c.bind(py).clone()).collect();
        let state = me.state_json()?;
        drop(me);
        Self::_restore(&origin, &state, crits)
    }

    fn __repr__(&self) -> String {
        format!(
            "Babbler({}{}→{}, learner={}, episode={}, prototypes={})",
            self.experiment()
                .map(|e| format!("{e}, "))
                .unwrap_or_default(),
            self.n(),
            self.m(),
            self.learner(),
            self.inner.episode(),
            self.inner.workspace().len()
        )
    }
}

fn prototypes_of<'py>(py: Python<'py>, ws: &Prototypes) -> Bound<'py, PyAny> {
    let mut r = Rows::with_cols(ws.dim());
    for i in 0..ws.len() {
        r.push(ws.prototype(i));
    }
    array2(py, &r).into_any()
}

/// `values` as a NumPy array (K,), or its one value as a float where the input was one row.
fn floats_out(py: Python<'_>, values: Vec<f64>, single: bool) -> PyResult<Bound<'_, PyAny>> {
    if single {
        return Ok(pyo3::types::PyFloat::new(py, values[0]).into_any());
    }
    Ok(numpy::PyArray1::from_vec(py, values).into_any())
}

fn inside_of<'py>(
    py: Python<'py>,
    ws: &Prototypes,
    t: &Rows,
    single: bool,
) -> PyResult<Bound<'py, PyAny>> {
    let v: Vec<bool> = t.iter().map(|x| ws.contains(x)).collect();
    if single {
        return Ok(PyBool::new(py, v[0]).to_owned().into_any());
    }
    py.import("numpy")?.getattr("array")?.call1((v, "bool"))
}

/// One episode's proposal: ``targets`` (R, M) drawn around ``seed`` (M,), and ``actions``
/// (R, N) to execute for them; ``seed_action`` (N,) is g(seed).
#[pyclass(module = "skill_babbling", name = "Proposal", frozen, get_all)]
pub struct PyProposal {
    episode: u64,
    seed_index: Option<usize>,
    seed: Py<PyAny>,
    seed_action: Py<PyAny>,
    targets: Py<PyAny>,
    actions: Py<PyAny>,
}

impl PyProposal {
    fn new(py: Python<'_>, p: &Proposal) -> Self {
        PyProposal {
            episode: p.episode,
            seed_index: p.seed_index,
            seed: array1(py, &p.seed).into_any().unbind(),
            seed_action: array1(py, &p.seed_action).into_any().unbind(),
            targets: array2(py, &p.targets).into_any().unbind(),
            actions: array2(py, &p.actions).into_any().unbind(),
        }
    }
}

#[pymethods]
impl PyProposal {
    fn __repr__(&self) -> String {
        let seed = self
            .seed_index
            .map_or_else(|| "None".to_string(), |i| i.to_string());
        format!("Proposal(episode={}, seed_index={seed})", self.episode)
    }
}

/// What one episode did: ``targets`` (R, M), ``actions`` (R, N), ``outcomes`` (R, M),
/// ``feasible`` (R bools), ``weights`` (R,), ``added`` (indices of rollouts that became
/// prototypes), ``prototypes`` (count after the episode), ``invalid`` (rollouts with a
/// non-finite outcome or action), ``learned`` (rollouts learned), ``elapsed`` (seconds).
#[pyclass(module = "skill_babbling", name = "EpisodeReport", frozen, get_all)]
pub struct PyReport {
    episode: u64,
    seed_index: Option<usize>,
    seed: Py<PyAny>,
    targets: Py<PyAny>,
    actions: Py<PyAny>,
    outcomes: Py<PyAny>,
    feasible: Vec<bool>,
    weights: Py<PyAny>,
    added: Vec<usize>,
    prototypes: usize,
    invalid: usize,
    learned: usize,
    elapsed: f64,
}

#[pymethods]
impl PyReport {
    fn __repr__(&self) -> String {
        format!(
            "EpisodeReport(episode={}, prototypes={}, learned={}, invalid={})",
            self.episode, self.prototypes, self.learned, self.invalid
        )
    }
}

/// A saved skill loaded by ``sb.load``: ``predict``, ``inside``, ``prototypes`` and, for
/// skills of the paper's experiments, ``query``.
#[pyclass(module = "skill_babbling", name = "Skill", frozen)]
pub struct PySkill {
    model: AnyModel,
    workspace: Prototypes,
    bounds: Option<ActionBounds>,
    skill: Option<Skill>,
}

#[pymethods]
impl PySkill {
    /// The actions for ``targets`` (K, M) (or (M,)): (K, N) (or (N,)), clipped to the bounds.
    fn predict<'py>(
        &self,
        py: Python<'py>,
        targets: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let (t, single) = rows(targets, "targets", None, self.workspace.dim(), true)?;
        let (model, bounds) = (&self.model, self.bounds.as_ref());
        let y = py
            .detach(|| predict_clipped(model, bounds, &t))
            .map_err(lib_err)?;
        Ok(rows_out(py, &y, single))
    }

    /// For ``targets`` (K, M) (or (M,)), whether each lies within γ of a prototype.
    fn inside<'py>(
        &self,
        py: Python<'py>,
        targets: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let (t, single) = rows(targets, "targets", None, self.workspace.dim(), true)?;
        inside_of(py, &self.workspace, &t, single)
    }

    /// The prototypes, shape (P, M).
    #[getter]
    fn prototypes<'py>(&self, py: Python<'py>) -> Bound<'py, PyAny> {
        prototypes_of(py, &self.workspace)
    }

    /// The error expected when the skill is asked for ``targets`` (K, M) (or (M,)): (K,) (or
    /// a float), task-space units, from the errors its run measured as it ended plus the
    /// distance beyond the explored workspace.
    fn expected_error<'py>(
        &self,
        py: Python<'py>,
        targets: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let (t, single) = rows(targets, "targets", None, self.workspace.dim(), true)?;
        let Some(skill) = &self.skill else {
            return Err(PyValueError::new_err(
                "this skill file holds no expected error (an older Python skill file)",
            ));
        };
        let e = skill.expected_error(&t).map_err(lib_err)?;
        floats_out(py, e, single)
    }

    /// The experiment's name, or None for a skill babbled on a Python plant.
    #[getter]
    fn experiment(&self) -> Option<String> {
        self.skill
            .as_ref()
            .and_then(|s| s.task_name().map(String::from))
    }

    /// Asks an experiment's skill for ``target`` (M,): a dict with the action, what it
    /// reaches on the experiment's plant, the error and whether the target was explored (as
    /// ``skill-babbling query --json``).
    fn query<'py>(
        &self,
        py: Python<'py>,
        target: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let Some(skill) = &self.skill else {
            return Err(PyValueError::new_err(
                "query() needs a skill saved by this version (an older Python skill file holds \
                 no babbler settings): use predict()",
            ));
        };
        let t = vector(target, "target", Some(self.workspace.dim()))?;
        let answer = py.detach(|| skill.query(&t)).map_err(lib_err)?;
        to_python(py, &answer)
    }
}

/// Loads a skill saved by ``Babbler.save`` or by the CLI (a run folder or its ``skill.json``).
#[pyfunction]
pub fn load(path: PathBuf) -> PyResult<PySkill> {
    let file = if path.is_dir() {
        path.join("skill.json")
    } else {
        path.clone()
    };
    let text = std::fs::read_to_string(&file)
        .map_err(|e| pyo3::exceptions::PyOSError::new_err(format!("{}: {e}", file.display())))?;
    let head: serde_json::Value = serde_json::from_str(&text).map_err(|e| {
        PyValueError::new_err(format!("{} is not a skill file: {e}", file.display()))
    })?;
    if head.get("format").and_then(|f| f.as_str()) == Some(PY_FORMAT) {
        let s: CustomSkill = serde_json::from_value(head).map_err(|e| {
            PyValueError::new_err(format!("{} is not a valid skill file: {e}", file.display()))
        })?;
        use skill_babbling::core::InverseModel;
        s.model.check().map_err(lib_err)?;
        s.workspace.check().map_err(lib_err)?;
        let bounds = match &s.settings.bounds {
            Some((lo, hi)) => Some(ActionBounds::new(lo.clone(), hi.clone()).map_err(lib_err)?),
            None => None,
        };
        return Ok(PySkill {
            model: s.model,
            workspace: s.workspace,
            bounds,
            skill: None,
        });
    }
    let skill = Skill::load(Path::new(&file)).map_err(lib_err)?;
    Ok(PySkill {
        model: skill.model.clone(),
        workspace: skill.workspace.clone(),
        bounds: skill.bounds().map_err(lib_err)?,
        skill: Some(skill),
    })
}

/// K rows as a (K, C) array, or the single row as a (C,) array where one target was given.
fn rows_out<'py>(py: Python<'py>, y: &Rows, single: bool) -> Bound<'py, PyAny> {
    if single {
        array1(py, y.row(0)).into_any()
    } else {
        array2(py, y).into_any()
    }
}
