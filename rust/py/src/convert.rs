//! Shared conversions: errors and panics to Python exceptions, numpy arrays to and from core types.

use grasp6d_core::math::{pose_to_rows, poses_from_rows};
use grasp6d_core::rapier3d::math::Pose;
use grasp6d_core::sim::DecompositionParams;
use grasp6d_core::Error;
use numpy::{PyArray1, PyArrayMethods, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// Core error -> ValueError (bad input) with its message.
pub fn to_py(e: Error) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// Runs `f`, turning a panic into a RuntimeError that names it as an internal error.
pub fn guard<T>(f: impl FnOnce() -> Result<T, Error> + std::panic::UnwindSafe) -> PyResult<T> {
    match std::panic::catch_unwind(f) {
        Ok(Ok(v)) => Ok(v),
        Ok(Err(e)) => Err(to_py(e)),
        Err(p) => {
            let msg = p
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| p.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".into());
            Err(PyRuntimeError::new_err(format!("internal error in grasp6d's Rust core (please report): {msg}")))
        }
    }
}

/// Checks the shape of an array: `want` entries of None accept any size.
pub fn check_shape(name: &str, got: &[usize], want: &[Option<usize>]) -> PyResult<()> {
    let ok = got.len() == want.len() && got.iter().zip(want).all(|(g, w)| w.is_none_or(|w| *g == w));
    if ok {
        return Ok(());
    }
    let fmt: Vec<String> = want.iter().map(|w| w.map_or("n".to_string(), |w| w.to_string())).collect();
    Err(PyValueError::new_err(format!("{name} must have shape ({}), got {got:?}", fmt.join(", "))))
}

/// A contiguous float64 array as a slice (errors if not contiguous: the Python layer makes it so).
pub fn slice<'a, T: numpy::Element>(name: &str, a: &'a PyReadonlyArrayDyn<'_, T>) -> PyResult<&'a [T]> {
    a.as_slice().map_err(|_| PyValueError::new_err(format!("{name} must be C-contiguous")))
}

/// (n, 4, 4) float64 -> poses.
pub fn poses_in(name: &str, a: &PyReadonlyArrayDyn<'_, f64>) -> PyResult<Vec<Pose>> {
    check_shape(name, a.shape(), &[None, Some(4), Some(4)])?;
    poses_from_rows(slice(name, a)?).map_err(|e| PyValueError::new_err(format!("{name}: {e}")))
}

/// Poses -> (n, 4, 4) float64.
pub fn poses_out<'py>(py: Python<'py>, poses: &[Pose]) -> PyResult<Bound<'py, numpy::PyArray3<f64>>> {
    let flat: Vec<f64> = poses.iter().flat_map(pose_to_rows).collect();
    PyArray1::from_vec(py, flat).reshape([poses.len(), 4, 4])
}

/// The `decomposition=` dict of a simulation or hand call -> checked parameters (defaults for what
/// it leaves out).
pub(crate) fn decomposition_from(d: Option<&Bound<'_, PyDict>>) -> PyResult<DecompositionParams> {
    let mut p = DecompositionParams::default();
    let Some(d) = d else { return Ok(p) };
    for (k, v) in d.iter() {
        let key: String = k.extract()?;
        let e = |e: PyErr| PyValueError::new_err(format!("decomposition parameter {key}: {e}"));
        match key.as_str() {
            "resolution" => p.resolution = v.extract().map_err(e)?,
            "concavity" => p.concavity = v.extract().map_err(e)?,
            "max_hulls" => p.max_hulls = v.extract().map_err(e)?,
            "convex_tolerance" => p.convex_tolerance = v.extract().map_err(e)?,
            _ => {
                return Err(PyValueError::new_err(format!(
                    "unknown decomposition parameter {key:?}; known: resolution, concavity, max_hulls, convex_tolerance"
                )))
            }
        }
    }
    p.validate().map_err(to_py)?;
    Ok(p)
}
