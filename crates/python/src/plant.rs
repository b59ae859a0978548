//! A plant of the library (a task's, run in Rust) as a Python callable: the babbler
//! recognises it and runs its rollouts without the GIL.

use crate::convert::{array1, array2, lib_err, rows};
use pyo3::prelude::*;
use skill_babbling::core::{Plant, Rows};
use std::sync::Arc;

/// A paper experiment's plant: ``plant(actions)`` maps actions (R, N) to outcomes (R, M);
/// ``plant.rollout(actions)`` returns ``(outcomes, feasible)``. Runs without the GIL.
#[pyclass(module = "skill_babbling.experiments", name = "Plant", frozen)]
pub struct PyExperimentPlant {
    pub(crate) plant: Arc<dyn Plant>,
}

impl PyExperimentPlant {
    fn execute(&self, py: Python<'_>, actions: &Bound<'_, PyAny>) -> PyResult<(Rows, Vec<bool>)> {
        let (n, m) = (self.plant.action_dim(), self.plant.outcome_dim());
        let (a, _) = rows(actions, "actions", None, n, false)?;
        let plant = &self.plant;
        let out = py
            .detach(|| {
                let mut clipped = a.as_slice().to_vec();
                if let Some(b) = plant.action_bounds() {
                    clipped.chunks_exact_mut(n).for_each(|y| b.clip(y));
                }
                plant.rollout_batch(&clipped, false)
            })
            .map_err(lib_err)?;
        let mut x = Rows::with_cols(m);
        for r in &out {
            x.push(&r.outcome);
        }
        Ok((x, out.iter().map(|r| r.feasible).collect()))
    }
}

#[pymethods]
impl PyExperimentPlant {
    /// Outcomes (R, M) of actions (R, N) (clipped to the plant's bounds first).
    fn __call__<'py>(
        &self,
        py: Python<'py>,
        actions: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let (x, _) = self.execute(py, actions)?;
        Ok(array2(py, &x).into_any())
    }

    /// ``(outcomes (R, M), feasible (R,) bools)`` of actions (R, N).
    fn rollout<'py>(
        &self,
        py: Python<'py>,
        actions: &Bound<'py, PyAny>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
        let (x, f) = self.execute(py, actions)?;
        let f = py.import("numpy")?.getattr("array")?.call1((f, "bool"))?;
        Ok((array2(py, &x).into_any(), f))
    }

    /// N, the action dimension.
    #[getter]
    fn action_dim(&self) -> usize {
        self.plant.action_dim()
    }

    /// M, the outcome dimension.
    #[getter]
    fn outcome_dim(&self) -> usize {
        self.plant.outcome_dim()
    }

    /// ``(lower (N,), upper (N,))`` action bounds, or None.
    #[getter]
    fn bounds<'py>(&self, py: Python<'py>) -> Option<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
        self.plant.action_bounds().map(|b| {
            (
                array1(py, b.lower()).into_any(),
                array1(py, b.upper()).into_any(),
            )
        })
    }
}
