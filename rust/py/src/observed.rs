//! Observation bindings: the observed solid of a depth frame and the hand's height above a
//! support plane (grasp6d-core's `observed` module). Intrinsics come as one dict
//! (`grasp6d.observation.frame.Intrinsics.to_dict()`), a plane as its unit normal and offset.

use crate::convert::{check_shape, guard, poses_in, slice, to_py};
use crate::hand::PyHand;
use grasp6d_core::observed::{observed_solid as core_solid, plane_distance as core_plane_distance, Pinhole, Plane};
use grasp6d_core::parallel::with_threads;
use numpy::{PyArray1, PyArrayMethods, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rayon::prelude::*;

/// Intrinsics as `Intrinsics.to_dict()` gives them (fx, fy, cx, cy, width, height).
#[derive(FromPyObject)]
#[pyo3(from_item_all)]
struct IntrinsicsArgs {
    fx: f64,
    fy: f64,
    cx: f64,
    cy: f64,
    width: usize,
    height: usize,
}

impl IntrinsicsArgs {
    fn build(&self) -> Pinhole {
        Pinhole { fx: self.fx, fy: self.fy, cx: self.cx, cy: self.cy, width: self.width, height: self.height }
    }
}

fn plane_of(normal: [f64; 3], offset: f64) -> PyResult<Plane> {
    Plane::new(normal, offset).map_err(to_py)
}

/// The observed solid of the pixels of `mask` (H, W) bool in `depth` (H, W) float32 (m, NaN
/// where missing), every `stride`-th pixel, down to the plane n.p + offset = 0 (camera frame, n
/// toward the camera), its surface at least `min_height` above it. Returns a dict: vertices
/// (n, 3) float64 and faces (m, 3) int64 of a closed mesh in the camera frame, pinched_blocks.
#[pyfunction]
#[pyo3(signature = (depth, mask, intrinsics, normal, offset, min_height, stride=1))]
#[allow(clippy::too_many_arguments)]
fn observed_solid<'py>(
    py: Python<'py>,
    depth: PyReadonlyArrayDyn<'py, f32>,
    mask: PyReadonlyArrayDyn<'py, bool>,
    intrinsics: IntrinsicsArgs,
    normal: [f64; 3],
    offset: f64,
    min_height: f64,
    stride: usize,
) -> PyResult<Bound<'py, PyDict>> {
    let cam = intrinsics.build();
    check_shape("depth", depth.shape(), &[Some(cam.height), Some(cam.width)])?;
    check_shape("mask", mask.shape(), &[Some(cam.height), Some(cam.width)])?;
    let plane = plane_of(normal, offset)?;
    let (d, m) = (slice("depth", &depth)?, slice("mask", &mask)?);
    let s = py.detach(|| guard(|| core_solid(d, m, &cam, &plane, min_height, stride)))?;
    let out = PyDict::new(py);
    let nv = s.vertices.len();
    out.set_item("vertices", PyArray1::from_vec(py, s.vertices.into_iter().flatten().collect()).reshape([nv, 3])?)?;
    let nf = s.faces.len();
    out.set_item("faces", PyArray1::from_vec(py, s.faces.into_iter().flatten().collect()).reshape([nf, 3])?)?;
    out.set_item("pinched_blocks", s.pinched_blocks)?;
    Ok(out)
}

/// The open hand's height above the plane n.p + offset = 0 at each hand pose (n, 4, 4), all in
/// one frame: a dict of distance (n,), gradient (n, 6) w.r.t. a twist (v, w) applied on the
/// left in that frame, and point (n, 3), the hand's lowest point.
#[pyfunction]
#[pyo3(signature = (hand, poses, normal, offset, threads=None))]
fn plane_distance<'py>(
    py: Python<'py>,
    hand: &PyHand,
    poses: PyReadonlyArrayDyn<'py, f64>,
    normal: [f64; 3],
    offset: f64,
    threads: Option<usize>,
) -> PyResult<Bound<'py, PyDict>> {
    let poses = poses_in("poses", &poses)?;
    let plane = plane_of(normal, offset)?;
    let h = hand.inner.clone();
    let r = py.detach(|| {
        guard(|| with_threads(threads, || poses.par_iter().map(|p| core_plane_distance(&plane, p, h.open_boxes())).collect::<Vec<_>>()))
    })?;
    let n = r.len();
    let out = PyDict::new(py);
    out.set_item("distance", PyArray1::from_vec(py, r.iter().map(|x| x.0).collect()))?;
    out.set_item("gradient", PyArray1::from_vec(py, r.iter().flat_map(|x| x.1).collect()).reshape([n, 6])?)?;
    out.set_item("point", PyArray1::from_vec(py, r.iter().flat_map(|x| x.2).collect()).reshape([n, 3])?)?;
    Ok(out)
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(observed_solid, m)?)?;
    m.add_function(wrap_pyfunction!(plane_distance, m)?)?;
    Ok(())
}
