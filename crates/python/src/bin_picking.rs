//! The bin-picking task's model for Python: its MJCF, the library's collision verdicts and
//! clearances, forward kinematics and the DMP rollout of actions, so that a simulator (MuJoCo)
//! can check the collision model or stand in as the plant.

use crate::convert::{array1, lib_err, rows};
use numpy::IntoPyArray;
use numpy::ndarray::{Array2, Array3};
use pyo3::IntoPyObjectExt;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use skill_babbling::core::{Plant, Rows};
use skill_babbling::tasks::bin_picking::BinPicking;
use skill_babbling::tasks::bin_picking::bin_task;
use skill_babbling::tasks::bin_picking::kuka::{DOF, FRAME_COUNT, JOINT_LIMITS, within_limits};
use skill_babbling::tasks::bin_picking::mjcf;

/// The paper's bin-picking task (``skill-babbling run bin-picking``): the KUKA LWR 4, its cell
/// and the DMP fitted to the demonstration. ``BinPicking()`` builds it (about 0.1 s: the
/// demonstration is made by inverse kinematics).
///
/// Postures ``q`` are joint angles in radians, shape (K, 7), or (7,) for one posture (the
/// result then has no leading K). They must be finite; they may lie outside the joint ranges
/// (the geometry is defined anyway; ``within_limits`` tells). Lengths are in metres.
#[pyclass(module = "skill_babbling", name = "BinPicking", frozen)]
pub struct PyBinPicking {
    task: BinPicking,
}

impl PyBinPicking {
    /// The postures of `q` as rows of 7 finite angles, and whether one 1-D posture was given.
    fn postures(q: &Bound<'_, PyAny>) -> PyResult<(Rows, bool)> {
        let (r, single) = rows(q, "q", None, DOF, true)?;
        if let Some(i) = r.iter().position(|row| row.iter().any(|v| !v.is_finite())) {
            return Err(PyValueError::new_err(format!(
                "`q` row {i} is not finite: {:?}",
                r.row(i)
            )));
        }
        Ok((r, single))
    }

    /// `f` of every posture, without the GIL.
    fn map<T: Send>(
        &self,
        py: Python<'_>,
        q: &Rows,
        f: impl Fn(&BinPicking, &[[f64; 3]; FRAME_COUNT]) -> T + Sync,
    ) -> PyResult<Vec<T>> {
        let task = &self.task;
        py.detach(|| {
            q.iter()
                .map(|row| task.robot().frames(row).map(|fr| f(task, &fr)))
                .collect::<skill_babbling::Result<Vec<T>>>()
        })
        .map_err(lib_err)
    }
}

/// One value per posture: a (K,) array, or the value itself for a single posture.
fn per_posture<'py, T: numpy::Element + Copy + IntoPyObject<'py>>(
    py: Python<'py>,
    v: Vec<T>,
    single: bool,
) -> PyResult<Bound<'py, PyAny>> {
    if single {
        v[0].into_bound_py_any(py)
    } else {
        Ok(v.into_pyarray(py).into_any())
    }
}

#[pymethods]
impl PyBinPicking {
    #[new]
    fn new(py: Python<'_>) -> PyResult<Self> {
        let task = py.detach(bin_task).map_err(lib_err)?;
        Ok(PyBinPicking { task })
    }

    /// The MJCF (MuJoCo XML) model of the robot in the cell, as ``skill-babbling export-mjcf
    /// bin-picking`` writes it: bodies ``link1``..``link7`` with hinges ``joint1``..``joint7``
    /// (``qpos`` = ``q``), capsules ``column``, ``upper_arm``, ``forearm``, ``hand``, the bin's
    /// boxes, planes ``table`` and ``ceiling``, sites ``frame0``..``frame7`` and ``tool`` at the
    /// points of ``frames``, and contact pairs for exactly the pairs ``collides`` checks.
    fn mjcf(&self) -> String {
        mjcf::mjcf(&self.task)
    }

    /// 7, the number of joints.
    #[getter]
    fn dof(&self) -> usize {
        DOF
    }

    /// The joint ranges, shape (7, 2): lower and upper limit of each joint in radians.
    #[getter]
    fn joint_limits<'py>(&self, py: Python<'py>) -> Bound<'py, PyAny> {
        let flat: Vec<f64> = JOINT_LIMITS.iter().flat_map(|&(lo, hi)| [lo, hi]).collect();
        Array2::from_shape_vec((DOF, 2), flat)
            .expect("7 × 2 limits")
            .into_pyarray(py)
            .into_any()
    }

    /// S, the postures of a rollout's motion (the demonstration's K + 30).
    #[getter]
    fn steps(&self) -> usize {
        self.task.steps()
    }

    /// N, the action dimension: 70 shape weights (one block of 10 per joint), then the goal's
    /// 7 joint angles (rad).
    #[getter]
    fn action_dim(&self) -> usize {
        self.task.action_dim()
    }

    /// ``(lower (N,), upper (N,))``: the action bounds (the goal within the joint ranges, the
    /// weights unbounded, stored as ±1.8e308).
    #[getter]
    fn bounds<'py>(&self, py: Python<'py>) -> Option<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
        self.task.action_bounds().map(|b| {
            (
                array1(py, b.lower()).into_any(),
                array1(py, b.upper()).into_any(),
            )
        })
    }

    /// The demonstration's action y_ini, shape (N,).
    #[getter]
    fn initial_action<'py>(&self, py: Python<'py>) -> Bound<'py, PyAny> {
        array1(py, &self.task.initial_action()).into_any()
    }

    /// The library's verdict for postures ``q`` (K, 7): whether the robot's capsules touch or
    /// penetrate the table, the ceiling or the bin, shape (K,) bools. Self-collision is not
    /// checked; neither are the joint ranges (see ``within_limits``).
    fn collides<'py>(&self, py: Python<'py>, q: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
        let (q, single) = Self::postures(q)?;
        let v = self.map(py, &q, |t, f| t.cell().collides(f))?;
        per_posture(py, v, single)
    }

    /// The library's clearance of postures ``q`` (K, 7): the smallest signed distance between
    /// the robot's capsules and the cell over the pairs ``collides`` checks, shape (K,) metres;
    /// negative = penetration depth.
    fn clearance<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let (q, single) = Self::postures(q)?;
        let v = self.map(py, &q, |t, f| t.cell().clearance(f))?;
        per_posture(py, v, single)
    }

    /// Whether every joint of each posture ``q`` (K, 7) lies inside the joint ranges, (K,)
    /// bools.
    fn within_limits<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let (q, single) = Self::postures(q)?;
        let v: Vec<bool> = q.iter().map(within_limits).collect();
        per_posture(py, v, single)
    }

    /// Forward kinematics of postures ``q`` (K, 7): the world positions of the shoulder (frame
    /// 0), frames 1..7 and the tool point, shape (K, 9, 3) metres (or (9, 3)).
    fn frames<'py>(&self, py: Python<'py>, q: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
        let (q, single) = Self::postures(q)?;
        let v = self.map(py, &q, |_, f| *f)?;
        let flat: Vec<f64> = v.iter().flatten().flatten().copied().collect();
        Ok(if single {
            Array2::from_shape_vec((FRAME_COUNT, 3), flat)
                .expect("9 × 3 points")
                .into_pyarray(py)
                .into_any()
        } else {
            Array3::from_shape_vec((v.len(), FRAME_COUNT, 3), flat)
                .expect("K × 9 × 3 points")
                .into_pyarray(py)
                .into_any()
        })
    }

    /// The tool point of postures ``q`` (K, 7): shape (K, 3) metres (or (3,)); the plant's
    /// outcome for the goal posture.
    fn tool_point<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let (q, single) = Self::postures(q)?;
        let v = self.map(py, &q, |_, f| f[FRAME_COUNT - 1])?;
        let flat: Vec<f64> = v.iter().flatten().copied().collect();
        Ok(if single {
            array1(py, &flat).into_any()
        } else {
            Array2::from_shape_vec((v.len(), 3), flat)
                .expect("K × 3 points")
                .into_pyarray(py)
                .into_any()
        })
    }

    /// The motions of ``actions`` (R, N) (or (N,)): the DMP rollouts the plant checks, shape
    /// (R, S, 7) radians (or (S, 7)). With ``clip`` (default, as the experiment's plant does)
    /// each action is first clipped to ``bounds``. Non-finite actions raise ValueError.
    #[pyo3(signature = (actions, clip=true))]
    fn motion<'py>(
        &self,
        py: Python<'py>,
        actions: &Bound<'py, PyAny>,
        clip: bool,
    ) -> PyResult<Bound<'py, PyAny>> {
        let n = self.task.action_dim();
        let (a, single) = rows(actions, "actions", None, n, true)?;
        if let Some(i) = a.iter().position(|row| row.iter().any(|v| !v.is_finite())) {
            return Err(PyValueError::new_err(format!(
                "`actions` row {i} is not finite"
            )));
        }
        let task = &self.task;
        let steps = task.steps();
        let flat = py
            .detach(|| -> skill_babbling::Result<Vec<f64>> {
                let mut out = Vec::with_capacity(a.rows() * steps * DOF);
                for y in a.iter() {
                    let mut y = y.to_vec();
                    if clip && let Some(b) = task.action_bounds() {
                        b.clip(&mut y);
                    }
                    out.extend(task.motion(&y)?.into_iter().flatten());
                }
                Ok(out)
            })
            .map_err(lib_err)?;
        Ok(if single {
            Array2::from_shape_vec((steps, DOF), flat)
                .expect("S × 7 postures")
                .into_pyarray(py)
                .into_any()
        } else {
            Array3::from_shape_vec((a.rows(), steps, DOF), flat)
                .expect("R × S × 7 postures")
                .into_pyarray(py)
                .into_any()
        })
    }

    fn __repr__(&self) -> String {
        format!(
            "BinPicking({} joints, {} actions, {} steps per motion)",
            DOF,
            self.task.action_dim(),
            self.task.steps()
        )
    }
}
