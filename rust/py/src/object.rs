//! Object bindings.

use crate::convert::{check_shape, guard, slice};
use grasp6d_core::ObjectShape;
use numpy::{PyArray1, PyArrayMethods, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::prelude::*;
use std::sync::Arc;

/// A validated object mesh and its shapes, built once and shared by every query.
#[pyclass(name = "ObjectShape", module = "grasp6d._core", frozen)]
pub struct PyObjectShape {
    pub inner: Arc<ObjectShape>,
}

#[pymethods]
impl PyObjectShape {
    /// Validates (vertices (n,3) float64 m, faces (m,3) int64) and builds the shapes.
    #[new]
    fn new(py: Python<'_>, vertices: PyReadonlyArrayDyn<'_, f64>, faces: PyReadonlyArrayDyn<'_, i64>) -> PyResult<Self> {
        check_shape("vertices", vertices.shape(), &[None, Some(3)])?;
        check_shape("faces", faces.shape(), &[None, Some(3)])?;
        let v: &[[f64; 3]] = slice("vertices", &vertices)?.as_chunks::<3>().0;
        let f: &[[i64; 3]] = slice("faces", &faces)?.as_chunks::<3>().0;
        let inner = py.detach(|| guard(|| ObjectShape::new(v, f)))?;
        Ok(PyObjectShape { inner: Arc::new(inner) })
    }

    /// Vertices in the object frame (centre of mass at the origin), (n, 3) float64.
    #[getter]
    fn vertices<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, numpy::PyArray2<f64>>> {
        let v: Vec<f64> = self.inner.vertices.iter().flat_map(|p| p.to_array().map(f64::from)).collect();
        PyArray1::from_vec(py, v).reshape([self.inner.vertices.len(), 3])
    }

    /// Triangles (m, 3) int64 (degenerate ones dropped, outward when watertight).
    #[getter]
    fn faces<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, numpy::PyArray2<i64>>> {
        let f: Vec<i64> = self.inner.indices.iter().flat_map(|t| t.map(i64::from)).collect();
        PyArray1::from_vec(py, f).reshape([self.inner.indices.len(), 3])
    }

    /// Where the centre of mass was in the input coordinates.
    #[getter]
    fn input_center(&self) -> [f64; 3] {
        self.inner.input_center
    }

    #[getter]
    fn volume(&self) -> f64 {
        self.inner.volume
    }

    #[getter]
    fn watertight(&self) -> bool {
        self.inner.watertight
    }

    /// Watertight and enclosing a volume (inside tests are meaningful).
    #[getter]
    fn solid(&self) -> bool {
        self.inner.solid
    }

    #[getter]
    fn dropped_faces(&self) -> usize {
        self.inner.dropped_faces
    }

    /// Largest vertex distance from the centre of mass (m).
    #[getter]
    fn radius(&self) -> f32 {
        self.inner.radius
    }

    /// Axis-aligned bounds in the object frame, ((3,), (3,)).
    #[getter]
    fn bounds(&self) -> ([f32; 3], [f32; 3]) {
        let a = self.inner.aabb();
        (a.mins.to_array(), a.maxs.to_array())
    }
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyObjectShape>()
}
