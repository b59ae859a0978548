//! The paper's experiments, their runs, and DMPs.

use crate::babbler::PyBabbler;
use crate::convert::{array1, array2, from_python, lib_err, rows, to_python, vector};
use crate::plant::PyExperimentPlant;
use numpy::IntoPyArray;
use numpy::ndarray::Array2;
use pyo3::exceptions::{PyKeyboardInterrupt, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use skill_babbling::core::Monitor;
use skill_babbling::core::{EpisodeReport, Plant, Rows};
use skill_babbling::dmp::{Dmp, DmpParams};
use skill_babbling::evaluation::Evaluation;
use skill_babbling::experiments::{Config, Experiment, RunOptions};
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

/// The paper's settings for `name` with `settings` (a dict, as the CLI's settings.toml)
/// merged over them.
pub fn config_of(name: &str, settings: Option<&Bound<'_, PyAny>>) -> PyResult<Config> {
    let Some(s) = settings else {
        return Config::preset(name).map_err(lib_err);
    };
    let value = from_python(s, "settings")?;
    let table: toml::Table = serde_json::from_value(value)
        .map_err(|e| PyValueError::new_err(format!("`settings`: {e}")))?;
    let text = toml::to_string(&table).map_err(|e| PyValueError::new_err(e.to_string()))?;
    Config::from_toml(name, &text).map_err(lib_err)
}

/// The registered tasks: a list of ``(name, about)`` pairs, in registration order.
#[pyfunction]
pub fn tasks() -> Vec<(&'static str, &'static str)> {
    skill_babbling::tasks::registry()
        .all()
        .iter()
        .map(|t| (t.name(), t.about()))
        .collect()
}

/// One of the paper's experiments with its settings: its plant, test sets, babblers and
/// evaluation. Made by ``sb.experiments.planar_arm()`` and the like.
#[pyclass(module = "skill_babbling.experiments", name = "Experiment", frozen)]
pub struct PyExperiment {
    exp: Experiment,
}

#[pymethods]
impl PyExperiment {
    /// ``Experiment(name, settings=None)``: ``name`` a registered task (``sb.tasks()`` lists
    /// them: ``"planar-arm"``, ``"bin-picking"``, …); ``settings`` a dict of the CLI's settings
    /// (e.g. ``{"dof": 20, "gamma": 0.05}``) over the task's preset.
    #[new]
    #[pyo3(signature = (name, settings=None))]
    fn new(py: Python<'_>, name: &str, settings: Option<&Bound<'_, PyAny>>) -> PyResult<Self> {
        let config = config_of(name, settings)?.resolve().map_err(lib_err)?;
        let exp = py.detach(|| Experiment::new(config)).map_err(lib_err)?;
        Ok(PyExperiment { exp })
    }

    /// The experiment's name.
    #[getter]
    fn name(&self) -> String {
        self.exp.config().experiment.clone()
    }

    /// The resolved settings as a dict (as the CLI's settings.toml).
    #[getter]
    fn settings<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_python(py, &**self.exp.config())
    }

    /// The plant: a callable actions (R, N) -> outcomes (R, M).
    #[getter]
    fn plant(&self) -> PyExperimentPlant {
        PyExperimentPlant {
            plant: self.exp.plant().clone(),
        }
    }

    /// The demonstration y_ini, shape (N,).
    #[getter]
    fn initial_action<'py>(&self, py: Python<'py>) -> Bound<'py, PyAny> {
        array1(py, self.exp.initial_action()).into_any()
    }

    /// N, the action dimension.
    #[getter]
    fn action_dim(&self) -> usize {
        self.exp.plant().action_dim()
    }

    /// M, the outcome dimension.
    #[getter]
    fn outcome_dim(&self) -> usize {
        self.exp.plant().outcome_dim()
    }

    /// The test sets of the reaching error, the primary one first: ``TestSet`` objects with
    /// ``name`` and ``targets`` (K, M).
    #[getter]
    fn test_sets(&self, py: Python<'_>) -> Vec<PyTestSet> {
        self.exp
            .test_sets()
            .iter()
            .map(|t| {
                let m = t.targets.first().map_or(0, |x| x.len());
                let r = Rows::from_rows(m, &t.targets).unwrap_or_else(|_| Rows::with_cols(m));
                PyTestSet {
                    name: t.name.clone(),
                    targets: array2(py, &r).into_any().unbind(),
                    spacing: t.spacing,
                    margin: t.margin,
                }
            })
            .collect()
    }

    /// A new babbler with the experiment's settings (the demonstration executed on its
    /// plant), seeded by ``seed`` (default: the settings' seed).
    #[pyo3(signature = (seed=None))]
    fn babbler(&self, seed: Option<u64>) -> PyResult<PyBabbler> {
        PyBabbler::from_experiment(&self.exp, seed.unwrap_or(self.exp.config().seed))
    }

    /// Evaluates ``babbler`` as the runs do: a dict ``{test set name: {"mean", "median",
    /// "p25", "p75", "max", "count"}}`` of reaching errors (task-space units). Runs without
    /// the GIL.
    fn evaluate<'py>(
        &self,
        py: Python<'py>,
        babbler: PyRef<'py, PyBabbler>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let b = &babbler.inner;
        let exp = &self.exp;
        if b.action_dim() != exp.plant().action_dim()
            || b.outcome_dim() != exp.plant().outcome_dim()
        {
            return Err(PyValueError::new_err(format!(
                "`babbler` is {}→{}, the experiment {}→{}",
                b.action_dim(),
                b.outcome_dim(),
                exp.plant().action_dim(),
                exp.plant().outcome_dim()
            )));
        }
        let ev: Evaluation = py.detach(|| exp.evaluate(b)).map_err(lib_err)?;
        let d = PyDict::new(py);
        for s in &ev.sets {
            d.set_item(&s.name, to_python(py, &s.error)?)?;
        }
        Ok(d.into_any())
    }

    /// The full evaluation (test sets, rollout metrics, coverages) as a dict.
    fn evaluation<'py>(
        &self,
        py: Python<'py>,
        babbler: PyRef<'py, PyBabbler>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let b = &babbler.inner;
        let exp = &self.exp;
        let ev = py.detach(|| exp.evaluate(b)).map_err(lib_err)?;
        to_python(py, &ev)
    }

    fn __repr__(&self) -> String {
        format!(
            "Experiment({:?}, {}→{})",
            self.name(),
            self.action_dim(),
            self.outcome_dim()
        )
    }
}

/// A test set: ``name``, ``targets`` (K, M), grid ``spacing`` and ``margin``.
#[pyclass(
    module = "skill_babbling.experiments",
    name = "TestSet",
    frozen,
    get_all
)]
pub struct PyTestSet {
    name: String,
    targets: Py<PyAny>,
    spacing: f64,
    margin: f64,
}

#[pymethods]
impl PyTestSet {
    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        let shape = self.targets.bind(py).getattr("shape")?.str()?.to_string();
        Ok(format!("TestSet({:?}, targets {shape})", self.name))
    }
}

/// Stops a run on Ctrl-C: asks Python for pending signals between episodes.
#[derive(Default)]
pub struct Interrupt {
    /// Whether a Ctrl-C came.
    pub stopped: AtomicBool,
}

impl Monitor for Interrupt {
    fn episode(&self, _report: &EpisodeReport, _evaluation: Option<&Evaluation>) {}
    fn stop_requested(&self) -> bool {
        if !self.stopped.load(Ordering::Relaxed) {
            let interrupted = Python::attach(|py| py.check_signals().is_err());
            if interrupted {
                self.stopped.store(true, Ordering::Relaxed);
            }
        }
        self.stopped.load(Ordering::Relaxed)
    }
    fn warning(&self, message: &str) {
        Python::attach(|py| {
            let category = py.get_type::<pyo3::exceptions::PyResourceWarning>();
            let text = std::ffi::CString::new(message).unwrap_or_default();
            // A warning filter that turns it into an error is shown, not raised: a warning
            // must not stop the run.
            if let Err(e) = PyErr::warn(py, &category, &text, 1) {
                e.print(py);
            }
        });
    }
}

/// Runs one of the paper's experiments as ``skill-babbling run`` does, writing the run
/// folder ``out`` (settings.toml, logs, checkpoint, skill.json, summary.json), and returns
/// the summary as a dict. ``settings``: a dict of settings over the paper's. The GIL is
/// released while it runs; Ctrl-C stops after the current episode (checkpointed, resumable
/// with ``resume=True``) and raises ``KeyboardInterrupt``.
#[pyfunction]
#[pyo3(signature = (name, seed=None, episodes=None, out=None, resume=false, force=false, settings=None))]
#[allow(clippy::too_many_arguments)]
pub fn run_experiment<'py>(
    py: Python<'py>,
    name: &str,
    seed: Option<u64>,
    episodes: Option<u64>,
    out: Option<PathBuf>,
    resume: bool,
    force: bool,
    settings: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyAny>> {
    let mut config = config_of(name, settings)?;
    if let Some(s) = seed {
        config.seed = s;
    }
    if let Some(e) = episodes {
        config.episodes = e;
    }
    let config = config.resolve().map_err(lib_err)?;
    let out = out.unwrap_or_else(|| PathBuf::from(format!("runs/{}-seed{}", name, config.seed)));
    let monitor = Arc::new(Interrupt::default());
    let opts = RunOptions {
        out,
        resume,
        force,
        monitor: Some(monitor.clone()),
    };
    let summary = py
        .detach(|| skill_babbling::experiments::run(config, &opts))
        .map_err(lib_err)?;
    if monitor.stopped.load(Ordering::Relaxed) {
        return Err(PyKeyboardInterrupt::new_err(format!(
            "run stopped after episode {}; continue with resume=True",
            summary.episodes
        )));
    }
    to_python(py, &summary)
}

/// A dynamic movement primitive fitted to a demonstration: ``Dmp.fit(demo)`` with ``demo``
/// (K, D) samples; ``rollout(weights=None, steps=None)`` gives the motion (steps, D).
#[pyclass(module = "skill_babbling", name = "Dmp", frozen)]
pub struct PyDmp {
    dmp: Dmp,
}

#[pymethods]
impl PyDmp {
    /// Fits a DMP to ``demo`` (K, D) by least squares: ``tau`` time constant, ``kappa``
    /// spring constant, ``delta`` damping (default critical), ``basis`` G Gaussian basis
    /// functions, ``width`` their width. Non-finite samples raise ValueError.
    #[staticmethod]
    #[pyo3(signature = (demo, tau=1.0, kappa=0.1, delta=None, basis=10, width=None))]
    fn fit(
        demo: &Bound<'_, PyAny>,
        tau: f64,
        kappa: f64,
        delta: Option<f64>,
        basis: usize,
        width: Option<f64>,
    ) -> PyResult<Self> {
        let d: usize = demo
            .py()
            .import("numpy")?
            .getattr("shape")?
            .call1((demo,))?
            .extract::<Vec<usize>>()?
            .get(1)
            .copied()
            .filter(|&d| d >= 1)
            .ok_or_else(|| PyValueError::new_err("`demo` must have shape (K, D) with D >= 1"))?;
        let (r, _) = rows(demo, "demo", None, d, false)?;
        if let Some(v) = r.as_slice().iter().find(|v| !v.is_finite()) {
            return Err(PyValueError::new_err(format!(
                "`demo` holds {v}: the demonstration must be finite"
            )));
        }
        let params = DmpParams {
            tau,
            kappa,
            delta,
            basis,
            width,
        };
        let dmp = Dmp::fit(&params, &r.to_vecs()).map_err(lib_err)?;
        Ok(PyDmp { dmp })
    }

    /// D, the dimension of the motion.
    #[getter]
    fn dim(&self) -> usize {
        self.dmp.dim()
    }

    /// K, the demonstration's length.
    #[getter]
    fn demo_len(&self) -> usize {
        self.dmp.demo_len()
    }

    /// The fitted weights W, shape (D, G).
    #[getter]
    fn weights<'py>(&self, py: Python<'py>) -> Bound<'py, PyAny> {
        let (d, g) = (self.dmp.dim(), self.dmp.basis());
        Array2::from_shape_vec((d, g), self.dmp.weights().to_vec())
            .expect("D × G weights")
            .into_pyarray(py)
            .into_any()
    }

    /// The start u_0 and the goal g, each (D,).
    #[getter]
    fn start<'py>(&self, py: Python<'py>) -> Bound<'py, PyAny> {
        array1(py, self.dmp.start()).into_any()
    }

    #[getter]
    fn goal<'py>(&self, py: Python<'py>) -> Bound<'py, PyAny> {
        array1(py, self.dmp.goal()).into_any()
    }

    /// The action vector vec(W) (D·G,), plus the goal with ``with_goal``.
    #[pyo3(signature = (with_goal=false))]
    fn parameters<'py>(&self, py: Python<'py>, with_goal: bool) -> Bound<'py, PyAny> {
        array1(py, &self.dmp.parameters(with_goal)).into_any()
    }

    /// The motion (steps, D) with the fitted weights, or with ``weights`` (D, G) or the flat
    /// action vector (D·G,) (plus the goal, D more, with ``with_goal``). ``steps`` defaults to
    /// the demonstration's length K.
    #[pyo3(signature = (weights=None, steps=None, with_goal=false))]
    fn rollout<'py>(
        &self,
        py: Python<'py>,
        weights: Option<&Bound<'py, PyAny>>,
        steps: Option<usize>,
        with_goal: bool,
    ) -> PyResult<Bound<'py, PyAny>> {
        let steps = steps.unwrap_or(self.dmp.demo_len());
        let dmp = match weights {
            None => self.dmp.clone(),
            Some(w) => {
                let n = self.dmp.n_parameters(with_goal);
                let flat: Vec<f64> = py
                    .import("numpy")?
                    .getattr("ravel")?
                    .call1((w,))
                    .and_then(|a| vector(&a, "weights", Some(n)))?;
                self.dmp
                    .with_parameters(&flat, with_goal)
                    .map_err(lib_err)?
            }
        };
        let d = self.dmp.dim();
        let mut out = vec![0.0; steps * d];
        dmp.rollout_into(steps, &mut out).map_err(lib_err)?;
        let r = Rows::new(d, out).map_err(lib_err)?;
        Ok(array2(py, &r).into_any())
    }
}
