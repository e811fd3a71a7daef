//! Depth-image bindings: rendering, the camera pose and point projection. Every function takes the
//! camera as one dict (`grasp6d.geometry.depth.Camera.to_dict()`); the conventions are documented once, in
//! grasp6d-core's `depth` module.

use crate::convert::{check_shape, guard, slice};
use crate::object::PyObjectShape;
use grasp6d_core::depth::{render_depth_with, Camera, Projection, Traversal};
use grasp6d_core::parallel::with_threads;
use numpy::{PyArray1, PyArrayMethods, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

type Arr<'py, T, D> = Bound<'py, numpy::PyArray<T, D>>;

/// The camera as `grasp6d.geometry.depth.Camera.to_dict()` gives it (a dict with width, height,
/// distance, projection, fov, window, near, far), validated by the core.
#[derive(FromPyObject)]
#[pyo3(from_item_all)]
struct CameraArgs {
    width: usize,
    height: usize,
    distance: f64,
    projection: String,
    fov: f64,
    window: f64,
    near: f64,
    far: f64,
}

impl CameraArgs {
    fn build(&self) -> PyResult<Camera> {
        let projection = match self.projection.as_str() {
            "perspective" => Projection::Perspective { fov: self.fov },
            "orthographic" => Projection::Orthographic { window: self.window },
            other => {
                return Err(PyValueError::new_err(format!("camera: projection must be 'perspective' or 'orthographic', got {other:?}")))
            }
        };
        let cam = Camera { width: self.width, height: self.height, distance: self.distance, projection, near: self.near, far: self.far };
        guard(|| cam.validate())?;
        Ok(cam)
    }
}

/// Renders k depth images (k, H, W) float32 (m) of the object at k rotations (k,3,3) or object
/// poses in the world (k,4,4), float64. Background pixels read `far`. `traversal`: "tiles"
/// (coherent tiles of rays, the default) or "rays" (one parry ray query per pixel); same images.
#[pyfunction]
#[pyo3(signature = (obj, transforms, camera, *, threads=None, traversal="tiles"))]
fn render_depth<'py>(
    py: Python<'py>,
    obj: &PyObjectShape,
    transforms: PyReadonlyArrayDyn<'py, f64>,
    camera: CameraArgs,
    threads: Option<usize>,
    traversal: &str,
) -> PyResult<Arr<'py, f32, numpy::Ix3>> {
    let cam = camera.build()?;
    let traversal = match traversal {
        "tiles" => Traversal::Tiles,
        "rays" => Traversal::Rays,
        other => return Err(PyValueError::new_err(format!("traversal must be 'tiles' or 'rays', got {other:?}"))),
    };
    let shape = transforms.shape();
    let n = match shape {
        [_, 3, 3] => 3,
        [_, 4, 4] => 4,
        _ => return Err(PyValueError::new_err(format!("rotations must have shape (k, 3, 3) or (k, 4, 4), got {shape:?}"))),
    };
    let k = shape[0];
    let m = slice("rotations", &transforms)?;
    let o = obj.inner.clone();
    let img = py.detach(|| guard(|| with_threads(threads, || render_depth_with(&o, m, n, &cam, traversal))?))?;
    PyArray1::from_vec(py, img).reshape([k, cam.height, cam.width])
}

/// The camera frame's pose in the world (4, 4) float64.
#[pyfunction]
fn camera_pose<'py>(py: Python<'py>, camera: CameraArgs) -> PyResult<Arr<'py, f64, numpy::Ix2>> {
    let cam = camera.build()?;
    PyArray1::from_vec(py, cam.pose().to_vec()).reshape([4, 4])
}

/// Projects world points (n, 3) float64: (n, 3) of (u, v, depth), pixel coordinates with pixel
/// centres at integers; perspective points at or behind the camera plane get NaN (u, v).
#[pyfunction]
fn project_points<'py>(py: Python<'py>, points: PyReadonlyArrayDyn<'py, f64>, camera: CameraArgs) -> PyResult<Arr<'py, f64, numpy::Ix2>> {
    let cam = camera.build()?;
    check_shape("points", points.shape(), &[None, Some(3)])?;
    let p = slice("points", &points)?;
    if let Some(i) = p.iter().position(|x| !x.is_finite()) {
        return Err(PyValueError::new_err(format!("points: point {} is not finite: {:?}", i / 3, &p[i / 3 * 3..i / 3 * 3 + 3])));
    }
    let out: Vec<f64> = p.chunks_exact(3).flat_map(|q| cam.project([q[0], q[1], q[2]])).collect();
    PyArray1::from_vec(py, out).reshape([p.len() / 3, 3])
}

/// Whether a ball of `radius` (m) about the centre of mass is seen whole (inside the image and
/// within [near, far]); true for an object's bounding-sphere radius means it fits in every
/// orientation.
#[pyfunction]
fn camera_fits(radius: f64, camera: CameraArgs) -> PyResult<bool> {
    Ok(camera.build()?.fits(radius))
}

/// The core's default camera as the dict above (the one source of the defaults).
#[pyfunction]
fn camera_defaults(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    let (p, o) = (Camera::default(), Camera::orthographic());
    let (Projection::Perspective { fov }, Projection::Orthographic { window }) = (p.projection, o.projection) else {
        unreachable!("the default cameras are perspective and orthographic")
    };
    let d = PyDict::new(py);
    d.set_item("width", p.width)?;
    d.set_item("height", p.height)?;
    d.set_item("distance", p.distance)?;
    d.set_item("projection", "perspective")?;
    d.set_item("fov", fov)?;
    d.set_item("window", window)?;
    d.set_item("near", p.near)?;
    d.set_item("far", p.far)?;
    Ok(d)
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(camera_defaults, m)?)?;
    m.add_function(wrap_pyfunction!(render_depth, m)?)?;
    m.add_function(wrap_pyfunction!(camera_pose, m)?)?;
    m.add_function(wrap_pyfunction!(project_points, m)?)?;
    m.add_function(wrap_pyfunction!(camera_fits, m)?)?;
    Ok(())
}
