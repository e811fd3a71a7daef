//! Hand bindings.

use crate::convert::{guard, poses_out, slice};
use grasp6d_core::hand::{HandModel, NUM_FINGERS};
use numpy::{PyArray1, PyArrayMethods, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use std::sync::Arc;

/// The hand model (shared, immutable).
#[pyclass(name = "Hand", module = "grasp6d._core", frozen)]
pub struct PyHand {
    pub inner: Arc<HandModel>,
}

fn joint_vector(h: &HandModel, q: &PyReadonlyArrayDyn<'_, f64>) -> PyResult<Vec<f64>> {
    if q.shape() != [h.num_joints()] {
        return Err(PyValueError::new_err(format!("joint angles must have shape ({},), got {:?}", h.num_joints(), q.shape())));
    }
    let s = slice("joint angles", q)?;
    if s.iter().any(|x| !x.is_finite()) {
        return Err(PyValueError::new_err("joint angles must be finite"));
    }
    Ok(s.to_vec())
}

#[pymethods]
impl PyHand {
    /// The shipped RobotiQ 3-finger hand.
    #[staticmethod]
    fn robotiq() -> Self {
        PyHand { inner: Arc::new(HandModel::robotiq()) }
    }

    /// A hand from URDF text and parameter-file (JSON) text.
    #[staticmethod]
    fn from_text(urdf: &str, params: &str) -> PyResult<Self> {
        Ok(PyHand { inner: Arc::new(guard(|| HandModel::from_text(urdf, params))?) })
    }

    /// Largest command g (fully closed).
    #[getter]
    fn command_max(&self) -> f64 {
        self.inner.params.command_max
    }

    #[getter]
    fn joint_names(&self) -> Vec<String> {
        self.inner.urdf.joints.iter().map(|j| j.name.clone()).collect()
    }

    #[getter]
    fn link_names(&self) -> Vec<String> {
        self.inner.urdf.links.iter().map(|l| l.name.clone()).collect()
    }

    #[getter]
    fn finger_names(&self) -> Vec<String> {
        self.inner.fingers.iter().map(|f| f.name.clone()).collect()
    }

    /// For each finger, the indices of its joint_1..3 in the joint vector.
    #[getter]
    fn finger_joints(&self) -> Vec<[usize; 3]> {
        self.inner.fingers.iter().map(|f| f.joints).collect()
    }

    /// Joint limits (rad), (J, 2).
    #[getter]
    fn joint_limits(&self) -> Vec<(f64, f64)> {
        self.inner.urdf.joints.iter().map(|j| (j.lower, j.upper)).collect()
    }

    /// Radius (m) of a sphere about the hand origin that holds the hand open or closed.
    #[getter]
    fn radius(&self) -> f32 {
        self.inner.radius()
    }

    /// Grasp centre (hand frame), the point sampling aims at the object.
    fn grasp_center(&self) -> [f32; 3] {
        self.inner.grasp_center().to_array()
    }

    /// Unobstructed (theta1, theta2, theta3) in radians at command g.
    fn unobstructed_angles(&self, g: f64) -> PyResult<[f64; 3]> {
        if !g.is_finite() {
            return Err(PyValueError::new_err("g must be finite"));
        }
        Ok(self.inner.unobstructed_angles(g))
    }

    /// Joint vector of the unobstructed hand at per-finger commands g and a scissor angle.
    fn joint_angles<'py>(&self, py: Python<'py>, g: [f64; NUM_FINGERS], scissor: f64) -> PyResult<Bound<'py, PyArray1<f64>>> {
        if g.iter().chain([&scissor]).any(|x| !x.is_finite()) {
            return Err(PyValueError::new_err("commands and scissor must be finite"));
        }
        Ok(PyArray1::from_vec(py, self.inner.joint_angles(g, scissor)))
    }

    /// Link poses (L, 4, 4) in the hand frame at joint angles q.
    fn link_poses<'py>(&self, py: Python<'py>, q: PyReadonlyArrayDyn<'py, f64>) -> PyResult<Bound<'py, numpy::PyArray3<f64>>> {
        let q = joint_vector(&self.inner, &q)?;
        poses_out(py, &self.inner.link_poses(&q))
    }

    /// Collision boxes at joint angles q: (poses (k,4,4) in the hand frame, half extents (k,3), link index (k,)).
    #[allow(clippy::type_complexity)]
    fn boxes<'py>(
        &self,
        py: Python<'py>,
        q: PyReadonlyArrayDyn<'py, f64>,
    ) -> PyResult<(Bound<'py, numpy::PyArray3<f64>>, Bound<'py, numpy::PyArray2<f64>>, Bound<'py, PyArray1<i64>>)> {
        let q = joint_vector(&self.inner, &q)?;
        let b = self.inner.boxes(&q);
        let poses: Vec<_> = b.iter().map(|b| b.pose).collect();
        let he: Vec<f64> = b.iter().flat_map(|b| b.cuboid.half_extents.to_array().map(f64::from)).collect();
        let links: Vec<i64> = b.iter().map(|b| b.link as i64).collect();
        Ok((poses_out(py, &poses)?, PyArray1::from_vec(py, he).reshape([b.len(), 3])?, PyArray1::from_vec(py, links)))
    }
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyHand>()
}
