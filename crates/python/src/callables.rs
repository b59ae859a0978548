//! Python callables as the library's plant and criteria, and the criterion classes.

use crate::convert::{
    Failure, array1, array2, array2_flat, flags, keep, lib_err, rows, trajectories, vector,
};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyTuple;
use skill_babbling::core::{
    ActionBounds, Criterion, Direction, EpisodeView, Feasible, InRegion, Plant, Rollout, Rows,
};
use skill_babbling::{Error, Result};

/// A Python callable `actions (R, N) -> outcomes (R, M)`, `(outcomes, feasible)` or
/// `(outcomes, feasible, trajectories (R, S, D))`, called once per episode with all R actions.
pub struct PyPlant {
    pub func: Py<PyAny>,
    pub n: usize,
    pub m: usize,
    pub bounds: Option<ActionBounds>,
    pub failure: Failure,
}

impl PyPlant {
    fn call(&self, py: Python<'_>, actions: &[f64]) -> PyResult<Vec<Rollout>> {
        let r = actions.len() / self.n;
        let arr = array2_flat(py, r, self.n, actions.to_vec());
        let out = self.func.bind(py).call1((arr,))?;
        let (outcomes, feasible, paths) = match out.cast::<PyTuple>() {
            Ok(t) if t.len() == 2 => (t.get_item(0)?, Some(t.get_item(1)?), None),
            Ok(t) if t.len() == 3 => (t.get_item(0)?, Some(t.get_item(1)?), Some(t.get_item(2)?)),
            _ => (out, None, None),
        };
        let (x, _) = rows(&outcomes, "plant outcomes", Some(r), self.m, false)?;
        let f = match feasible {
            Some(f) => Some(flags(&f, "plant feasible flags", r)?),
            None => None,
        };
        // Criteria over the motion (e.g. bin picking's path length) need the trajectories.
        let mut paths = match paths {
            Some(t) => trajectories(&t, "plant trajectories", r)?
                .into_iter()
                .map(Some)
                .collect(),
            None => vec![None; r],
        };
        Ok(x.iter()
            .enumerate()
            .map(|(i, o)| Rollout {
                feasible: f.as_ref().is_none_or(|f| f[i]),
                trajectory: paths[i].take(),
                ..Rollout::outcome(o.to_vec())
            })
            .collect())
    }
}

impl Plant for PyPlant {
    fn action_dim(&self) -> usize {
        self.n
    }
    fn outcome_dim(&self) -> usize {
        self.m
    }
    fn action_bounds(&self) -> Option<&ActionBounds> {
        self.bounds.as_ref()
    }
    fn rollout(&self, action: &[f64]) -> Rollout {
        self.rollout_batch(action, false)
            .ok()
            .and_then(|v| v.into_iter().next())
            .unwrap_or_else(|| Rollout::outcome(vec![f64::NAN; self.m]))
    }
    fn rollout_batch(&self, actions: &[f64], _parallel: bool) -> Result<Vec<Rollout>> {
        if !actions.len().is_multiple_of(self.n) {
            return Err(Error::dimension("actions", self.n, actions.len()));
        }
        Python::attach(|py| self.call(py, actions)).map_err(|e| keep(&self.failure, e))
    }
}

/// The numpy arrays a Python criterion receives.
fn episode_args<'py>(py: Python<'py>, ep: &EpisodeView<'_>) -> PyResult<Bound<'py, PyTuple>> {
    let m = ep.targets.cols();
    let mut outcomes = Rows::with_cols(m);
    for r in ep.rollouts {
        outcomes.push(&r.outcome);
    }
    PyTuple::new(
        py,
        [
            array1(py, ep.seed_outcome).into_any(),
            array2(py, ep.targets).into_any(),
            array2(py, ep.actions).into_any(),
            array2(py, &outcomes).into_any(),
        ],
    )
}

fn outcomes_array<'py>(py: Python<'py>, ep: &EpisodeView<'_>) -> Bound<'py, PyAny> {
    let mut outcomes = Rows::with_cols(ep.targets.cols());
    for r in ep.rollouts {
        outcomes.push(&r.outcome);
    }
    array2(py, &outcomes).into_any()
}

/// What a Python criterion computes.
enum Kind {
    /// `f(seed, targets, actions, outcomes) -> R weights`.
    Weights(Py<PyAny>),
    /// `cost(outcomes (R, M)) -> R costs`, weighed by a softmax.
    Softmax {
        cost: Py<PyAny>,
        alpha: f64,
        sum: bool,
    },
    /// `inside(outcomes (R, M)) -> R booleans`.
    Region(Py<PyAny>),
}

/// A criterion that calls Python.
pub struct PyCriterion {
    name: String,
    kind: Kind,
    failure: Failure,
}

impl PyCriterion {
    fn compute(&self, py: Python<'_>, ep: &EpisodeView<'_>, w: &mut [f64]) -> PyResult<()> {
        let r = ep.len();
        match &self.kind {
            Kind::Weights(f) => {
                let out = f.bind(py).call1(episode_args(py, ep)?)?;
                let v = vector(
                    &out,
                    &format!("weights of criterion `{}`", self.name),
                    Some(r),
                )?;
                w.copy_from_slice(&v);
            }
            Kind::Region(f) => {
                let out = f.bind(py).call1((outcomes_array(py, ep),))?;
                let v = flags(&out, &format!("result of region `{}`", self.name), r)?;
                for (w, inside) in w.iter_mut().zip(v) {
                    *w = if inside { 1.0 } else { 0.0 };
                }
            }
            Kind::Softmax { cost, alpha, sum } => {
                let out = cost.bind(py).call1((outcomes_array(py, ep),))?;
                let mut c = vector(
                    &out,
                    &format!("costs of criterion `{}`", self.name),
                    Some(r),
                )?;
                for (c, v) in c.iter_mut().zip(ep.valid) {
                    if !v {
                        *c = f64::NAN;
                    }
                }
                let best = c
                    .iter()
                    .copied()
                    .filter(|c| c.is_finite())
                    .fold(f64::INFINITY, f64::min);
                for (w, c) in w.iter_mut().zip(&c) {
                    *w = if c.is_finite() {
                        (-alpha * (c - best)).exp()
                    } else {
                        0.0
                    };
                }
                if *sum {
                    let total: f64 = w.iter().sum();
                    if total > 0.0 {
                        w.iter_mut().for_each(|w| *w /= total);
                    }
                }
            }
        }
        Ok(())
    }
}

impl Criterion for PyCriterion {
    fn name(&self) -> &str {
        &self.name
    }
    fn weigh(&self, ep: &EpisodeView<'_>, weights: &mut [f64]) -> Result<()> {
        Python::attach(|py| self.compute(py, ep, weights)).map_err(|e| keep(&self.failure, e))
    }
}

/// The feasibility criterion (17): weight 1 for rollouts the plant reported feasible, 0 otherwise.
#[pyclass(module = "skill_babbling", name = "Feasible", frozen)]
pub struct PyFeasible;

#[pymethods]
impl PyFeasible {
    #[new]
    fn new() -> Self {
        PyFeasible
    }
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, ())> {
        Ok((slf.get_type().into_any(), ()))
    }
    fn __repr__(&self) -> &'static str {
        "Feasible()"
    }
}

/// Goal babbling's direction criterion: weight ½(1 + cos) of the angle between a rollout's
/// target offset and its outcome offset from the seed.
#[pyclass(module = "skill_babbling", name = "Direction", frozen)]
pub struct PyDirection;

#[pymethods]
impl PyDirection {
    #[new]
    fn new() -> Self {
        PyDirection
    }
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, ())> {
        Ok((slf.get_type().into_any(), ()))
    }
    fn __repr__(&self) -> &'static str {
        "Direction()"
    }
}

/// The task-region constraint (15): weight 1 for outcomes inside a region, 0 outside.
///
/// Either a box, `InRegion(lower=(M,), upper=(M,))` in task-space units (checked in Rust), or
/// a callable `InRegion(inside)` mapping the episode's outcomes (R, M) to R booleans.
#[pyclass(module = "skill_babbling", name = "InRegion", frozen)]
pub struct PyInRegion {
    inside: Option<Py<PyAny>>,
    lower: Option<Vec<f64>>,
    upper: Option<Vec<f64>>,
    name: String,
}

#[pymethods]
impl PyInRegion {
    #[new]
    #[pyo3(signature = (inside=None, *, lower=None, upper=None, name="region".to_string()))]
    fn new(
        inside: Option<Bound<'_, PyAny>>,
        lower: Option<Bound<'_, PyAny>>,
        upper: Option<Bound<'_, PyAny>>,
        name: String,
    ) -> PyResult<Self> {
        match (&inside, &lower, &upper) {
            (Some(f), None, None) => {
                if !f.is_callable() {
                    return Err(PyTypeError::new_err(
                        "`inside` must be a callable: outcomes (R, M) -> R booleans",
                    ));
                }
                Ok(PyInRegion {
                    inside: Some(f.clone().unbind()),
                    lower: None,
                    upper: None,
                    name,
                })
            }
            (None, Some(lo), Some(hi)) => {
                let lo = vector(lo, "lower", None)?;
                let hi = vector(hi, "upper", Some(lo.len()))?;
                ActionBounds::new(lo.clone(), hi.clone()).map_err(lib_err)?;
                Ok(PyInRegion {
                    inside: None,
                    lower: Some(lo),
                    upper: Some(hi),
                    name,
                })
            }
            _ => Err(PyTypeError::new_err(
                "InRegion takes either a callable `inside` or both `lower` and `upper`",
            )),
        }
    }
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyAny>> {
        let py = slf.py();
        let me = slf.get();
        let kwargs = pyo3::types::PyDict::new(py);
        kwargs.set_item("inside", me.inside.as_ref().map(|f| f.clone_ref(py)))?;
        kwargs.set_item("lower", me.lower.clone())?;
        kwargs.set_item("upper", me.upper.clone())?;
        kwargs.set_item("name", me.name.clone())?;
        // functools.partial(cls, **kwargs)() rebuilds it.
        let partial = py
            .import("functools")?
            .getattr("partial")?
            .call((slf.get_type(),), Some(&kwargs))?;
        PyTuple::new(
            py,
            [
                py.import("skill_babbling")?.getattr("_call")?,
                PyTuple::new(py, [partial])?.into_any(),
            ],
        )
        .map(|t| t.into_any())
    }
    fn __repr__(&self) -> String {
        match (&self.lower, &self.upper) {
            (Some(l), Some(u)) => {
                format!("InRegion(lower={l:?}, upper={u:?}, name={:?})", self.name)
            }
            _ => format!("InRegion(<callable>, name={:?})", self.name),
        }
    }
}

/// The constructor arguments of a [`PySoftmax`], for pickling.
type SoftmaxArgs = (Py<PyAny>, f64, String, String);

/// A softmax over a cost of each rollout (14): `exp(-alpha (J_i - min_j J_j))`, so the
/// cheapest rollout gets 1 (`norm="max"`), or normalised to sum 1 (`norm="sum"`, as printed).
///
/// `cost` maps the episode's outcomes (R, M) to R costs (any unit; `alpha` is per that unit);
/// a non-finite cost gives weight 0.
#[pyclass(module = "skill_babbling", name = "Softmax", frozen)]
pub struct PySoftmax {
    cost: Py<PyAny>,
    alpha: f64,
    norm: String,
    name: String,
}

#[pymethods]
impl PySoftmax {
    #[new]
    #[pyo3(signature = (cost, alpha=1.0, norm="max".to_string(), name="softmax".to_string()))]
    fn new(cost: Bound<'_, PyAny>, alpha: f64, norm: String, name: String) -> PyResult<Self> {
        if !cost.is_callable() {
            return Err(PyTypeError::new_err(
                "`cost` must be a callable: outcomes (R, M) -> R costs",
            ));
        }
        if !(alpha.is_finite() && alpha >= 0.0) {
            return Err(PyValueError::new_err(format!(
                "`alpha` = {alpha}: must be finite and >= 0"
            )));
        }
        if norm != "max" && norm != "sum" {
            return Err(PyValueError::new_err(format!(
                "`norm` = {norm:?}: must be \"max\" or \"sum\""
            )));
        }
        Ok(PySoftmax {
            cost: cost.unbind(),
            alpha,
            norm,
            name,
        })
    }
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, SoftmaxArgs)> {
        let me = slf.get();
        Ok((
            slf.get_type().into_any(),
            (
                me.cost.clone_ref(slf.py()),
                me.alpha,
                me.norm.clone(),
                me.name.clone(),
            ),
        ))
    }
    fn __repr__(&self) -> String {
        format!(
            "Softmax(<callable>, alpha={}, norm={:?}, name={:?})",
            self.alpha, self.norm, self.name
        )
    }
}

/// The library criterion for one entry of `criteria`: a criterion object or a callable
/// `(seed (M,), targets (R, M), actions (R, N), outcomes (R, M)) -> R weights`.
pub fn criterion(
    obj: &Bound<'_, PyAny>,
    index: usize,
    m: usize,
    failure: &Failure,
) -> PyResult<Box<dyn Criterion>> {
    if obj.cast::<PyFeasible>().is_ok() {
        return Ok(Box::new(Feasible));
    }
    if obj.cast::<PyDirection>().is_ok() {
        return Ok(Box::new(Direction));
    }
    if let Ok(r) = obj.cast::<PyInRegion>() {
        let r = r.get();
        if let (Some(lo), Some(hi)) = (&r.lower, &r.upper) {
            if lo.len() != m {
                return Err(PyValueError::new_err(format!(
                    "criteria[{index}]: InRegion box has dimension {}, outcomes have {m}",
                    lo.len()
                )));
            }
            let b = ActionBounds::new(lo.clone(), hi.clone()).map_err(lib_err)?;
            return Ok(Box::new(InRegion::new(
                r.name.clone(),
                move |x: &[f64]| b.contains(x),
            )));
        }
        let f = r
            .inside
            .as_ref()
            .expect("a callable region")
            .clone_ref(obj.py());
        return Ok(Box::new(PyCriterion {
            name: r.name.clone(),
            kind: Kind::Region(f),
            failure: failure.clone(),
        }));
    }
    if let Ok(s) = obj.cast::<PySoftmax>() {
        let s = s.get();
        return Ok(Box::new(PyCriterion {
            name: s.name.clone(),
            kind: Kind::Softmax {
                cost: s.cost.clone_ref(obj.py()),
                alpha: s.alpha,
                sum: s.norm == "sum",
            },
            failure: failure.clone(),
        }));
    }
    if obj.is_callable() {
        let name = obj
            .getattr("__name__")
            .and_then(|n| n.extract::<String>())
            .unwrap_or_else(|_| format!("criterion {index}"));
        return Ok(Box::new(PyCriterion {
            name,
            kind: Kind::Weights(obj.clone().unbind()),
            failure: failure.clone(),
        }));
    }
    Err(PyTypeError::new_err(format!(
        "criteria[{index}] must be sb.Softmax, sb.InRegion, sb.Feasible, sb.Direction or a \
         callable (seed, targets, actions, outcomes) -> R weights, got {}",
        obj.repr().map(|r| r.to_string()).unwrap_or_default()
    )))
}
