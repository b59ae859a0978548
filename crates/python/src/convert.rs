//! Conversions between NumPy arrays and the library's row-major [`Rows`], and of library errors
//! into Python exceptions.

use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArrayDyn};
use pyo3::exceptions::{PyKeyboardInterrupt, PyOSError, PyRuntimeError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use skill_babbling::Error;
use skill_babbling::core::{Rows, Trajectory};
use std::sync::{Arc, Mutex};

/// A Python exception raised inside a callable the library called (a plant, a criterion),
/// kept so that it reaches the caller with its traceback.
pub type Failure = Arc<Mutex<Option<PyErr>>>;

/// The library-side error standing for a Python exception kept in a [`Failure`].
#[derive(Debug)]
pub struct PythonRaised(pub String);

impl std::fmt::Display for PythonRaised {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "a Python callable raised: {}", self.0)
    }
}

impl std::error::Error for PythonRaised {}

/// Keeps `err` in `failure` and returns the library error that stands for it.
pub fn keep(failure: &Failure, err: PyErr) -> Error {
    let msg = err.to_string();
    *failure.lock().unwrap_or_else(|e| e.into_inner()) = Some(err);
    Error::Plant(Box::new(PythonRaised(msg)))
}

/// The Python exception for a library error: a kept Python exception as it was raised,
/// files as `OSError`, a cancelled setup as `KeyboardInterrupt`, everything else (settings,
/// shapes, states) as `ValueError`.
pub fn to_py(err: Error, failure: Option<&Failure>) -> PyErr {
    if let Some(f) = failure
        && let Some(e) = f.lock().unwrap_or_else(|e| e.into_inner()).take()
    {
        return e;
    }
    match err {
        Error::Io { .. } => PyOSError::new_err(err.to_string()),
        Error::Plant(_) | Error::Observer(_) => PyRuntimeError::new_err(err.to_string()),
        Error::Cancelled { .. } => PyKeyboardInterrupt::new_err(err.to_string()),
        _ => PyValueError::new_err(err.to_string()),
    }
}

/// `to_py` without a kept exception.
pub fn lib_err(err: Error) -> PyErr {
    to_py(err, None)
}

/// Describes the type of `obj` for error messages.
fn type_name(obj: &Bound<'_, PyAny>) -> String {
    obj.get_type()
        .name()
        .map(|n| n.to_string())
        .unwrap_or_else(|_| "?".into())
}

/// Converts `obj` (any array-like of numbers: float32 and integer arrays and lists are
/// converted to float64) into an array view of float64.
fn as_f64<'py>(obj: &Bound<'py, PyAny>, name: &str) -> PyResult<PyReadonlyArrayDyn<'py, f64>> {
    let py = obj.py();
    let np = py.import("numpy")?;
    let arr = np
        .getattr("asarray")?
        .call1((obj, "float64"))
        .map_err(|_| {
            PyTypeError::new_err(format!(
                "`{name}` must be an array of numbers, got a {}",
                type_name(obj)
            ))
        })?;
    arr.extract::<PyReadonlyArrayDyn<'py, f64>>()
        .map_err(|_| PyTypeError::new_err(format!("`{name}` must be an array of numbers")))
}

/// A 1-D vector of length `len` (any length when `None`).
pub fn vector(obj: &Bound<'_, PyAny>, name: &str, len: Option<usize>) -> PyResult<Vec<f64>> {
    let arr = as_f64(obj, name)?;
    let view = arr.as_array();
    if view.ndim() != 1 {
        return Err(PyValueError::new_err(format!(
            "`{name}` must be a 1-D array{}, got shape {:?}",
            len.map(|l| format!(" of length {l}")).unwrap_or_default(),
            view.shape()
        )));
    }
    if let Some(l) = len
        && view.len() != l
    {
        return Err(PyValueError::new_err(format!(
            "`{name}` must have length {l}, got length {}",
            view.len()
        )));
    }
    Ok(view.iter().copied().collect())
}

/// A 2-D array with `cols` columns (and `rows` rows when given) as [`Rows`]. With `one_d`, a
/// 1-D array of length `cols` is taken as one row; the flag returned says so.
pub fn rows(
    obj: &Bound<'_, PyAny>,
    name: &str,
    rows: Option<usize>,
    cols: usize,
    one_d: bool,
) -> PyResult<(Rows, bool)> {
    let arr = as_f64(obj, name)?;
    let view = arr.as_array();
    let shape = view.shape().to_vec();
    let expected = match rows {
        Some(r) => format!("({r}, {cols})"),
        None => format!("(K, {cols})"),
    };
    let single = one_d && shape.len() == 1 && shape[0] == cols;
    let ok = single || (shape.len() == 2 && shape[1] == cols && rows.is_none_or(|r| r == shape[0]));
    if !ok {
        return Err(PyValueError::new_err(format!(
            "`{name}` must have shape {expected}, got shape {}",
            shape_str(&shape)
        )));
    }
    let data: Vec<f64> = view.iter().copied().collect();
    Rows::new(cols, data).map(|r| (r, single)).map_err(lib_err)
}

fn shape_str(shape: &[usize]) -> String {
    match shape {
        [a] => format!("({a},)"),
        _ => format!(
            "({})",
            shape
                .iter()
                .map(|s| s.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

/// `len` trajectories given as a (len, S, D) array-like: each S samples of dimension D ≥ 1.
pub fn trajectories(obj: &Bound<'_, PyAny>, name: &str, len: usize) -> PyResult<Vec<Trajectory>> {
    let arr = as_f64(obj, name)?;
    let view = arr.as_array();
    let shape = view.shape().to_vec();
    if shape.len() != 3 || shape[0] != len || shape[2] == 0 {
        return Err(PyValueError::new_err(format!(
            "`{name}` must have shape ({len}, S, D) with D >= 1, got shape {}",
            shape_str(&shape)
        )));
    }
    let data: Vec<f64> = view.iter().copied().collect();
    let per = shape[1] * shape[2];
    (0..len)
        .map(|i| Trajectory::new(shape[2], data[i * per..(i + 1) * per].to_vec()).map_err(lib_err))
        .collect()
}

/// Booleans, one per row: a 1-D array-like of length `len`.
pub fn flags(obj: &Bound<'_, PyAny>, name: &str, len: usize) -> PyResult<Vec<bool>> {
    let py = obj.py();
    let np = py.import("numpy")?;
    let arr = np
        .getattr("asarray")?
        .call1((obj, "bool"))
        .map_err(|_| PyTypeError::new_err(format!("`{name}` must be an array of booleans")))?;
    let v: Vec<bool> = np
        .getattr("ravel")?
        .call1((&arr,))?
        .call_method0("tolist")?
        .extract()?;
    let ndim: usize = arr.getattr("ndim")?.extract()?;
    if ndim != 1 || v.len() != len {
        return Err(PyValueError::new_err(format!(
            "`{name}` must be {len} booleans (shape ({len},)), got shape {}",
            arr.getattr("shape")?.str()?
        )));
    }
    Ok(v)
}

/// A float64 array of shape (rows, cols).
pub fn array2<'py>(py: Python<'py>, r: &Rows) -> Bound<'py, PyArray2<f64>> {
    Array2::from_shape_vec((r.rows(), r.cols()), r.as_slice().to_vec())
        .expect("Rows are rectangular")
        .into_pyarray(py)
}

/// A float64 array of shape (rows, cols) from row-major data.
pub fn array2_flat<'py>(
    py: Python<'py>,
    rows: usize,
    cols: usize,
    data: Vec<f64>,
) -> Bound<'py, PyArray2<f64>> {
    Array2::from_shape_vec((rows, cols), data)
        .expect("rectangular data")
        .into_pyarray(py)
}

/// A float64 vector.
pub fn array1<'py>(py: Python<'py>, v: &[f64]) -> Bound<'py, PyArray1<f64>> {
    v.to_vec().into_pyarray(py)
}

/// Python `json.loads` of a serialisable value.
pub fn to_python<'py>(
    py: Python<'py>,
    value: &impl serde::Serialize,
) -> PyResult<Bound<'py, PyAny>> {
    let text = serde_json::to_string(value).map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    py.import("json")?.getattr("loads")?.call1((text,))
}

/// Python `json.dumps` of a value (a dict of settings).
pub fn from_python(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<serde_json::Value> {
    let text: String = obj
        .py()
        .import("json")?
        .getattr("dumps")?
        .call1((obj,))
        .map_err(|e| PyTypeError::new_err(format!("`{name}` must be JSON-like: {e}")))?
        .extract()?;
    serde_json::from_str(&text).map_err(|e| PyValueError::new_err(format!("`{name}`: {e}")))
}
