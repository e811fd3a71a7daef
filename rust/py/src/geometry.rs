//! Geometry-query bindings: qualified-grasp sampling and hand-object distance.

use crate::convert::{guard, poses_in, poses_out, slice};
use crate::hand::PyHand;
use crate::object::PyObjectShape;
use grasp6d_core::distance::hand_distance as core_distance;
use grasp6d_core::parallel::with_threads;
use grasp6d_core::sampling::{sample_qualified as core_sample, SamplingParams};
use numpy::{PyArray1, PyArrayMethods, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use rayon::prelude::*;

type Arr<'py, T, D> = Bound<'py, numpy::PyArray<T, D>>;

/// Samples n qualified grasps; returns (poses (n,4,4), line of each pose (n,),
/// positions tested per line (L,), qualified per line (L,)).
#[pyfunction]
#[pyo3(signature = (hand, obj, n, seed, step=None, closing=None, offset_fraction=None, spacing=None, max_lines=None, threads=None))]
#[allow(clippy::too_many_arguments, clippy::type_complexity)]
fn sample_qualified<'py>(
    py: Python<'py>,
    hand: &PyHand,
    obj: &PyObjectShape,
    n: usize,
    seed: u64,
    step: Option<f32>,
    closing: Option<Vec<f64>>,
    offset_fraction: Option<f32>,
    spacing: Option<f32>,
    max_lines: Option<usize>,
    threads: Option<usize>,
) -> PyResult<(Arr<'py, f64, numpy::Ix3>, Arr<'py, i64, numpy::Ix1>, Arr<'py, i64, numpy::Ix1>, Arr<'py, i64, numpy::Ix1>)> {
    let d = SamplingParams::for_hand(&hand.inner);
    let p = SamplingParams {
        step: step.unwrap_or(d.step),
        closing: closing.unwrap_or(d.closing),
        offset_fraction: offset_fraction.unwrap_or(d.offset_fraction),
        spacing: spacing.unwrap_or(d.spacing),
        max_lines: max_lines.unwrap_or(d.max_lines),
        ..d
    };
    let (h, o) = (hand.inner.clone(), obj.inner.clone());
    let s = py.detach(|| guard(|| with_threads(threads, || core_sample(&h, &o, n, seed, &p))?))?;
    Ok((
        poses_out(py, &s.poses)?,
        PyArray1::from_vec(py, s.line.iter().map(|&l| l as i64).collect()),
        PyArray1::from_vec(py, s.lines.iter().map(|l| l.positions as i64).collect()),
        PyArray1::from_vec(py, s.lines.iter().map(|l| l.qualified as i64).collect()),
    ))
}

/// The sampling options of `sample_qualified` with their defaults (the core's `SamplingParams`).
#[pyfunction]
#[pyo3(signature = (hand=None))]
fn sampling_defaults<'py>(py: Python<'py>, hand: Option<&PyHand>) -> PyResult<Bound<'py, pyo3::types::PyDict>> {
    let d = hand.map_or_else(SamplingParams::default, |h| SamplingParams::for_hand(&h.inner));
    // f32 options as the shortest decimals that name them (0.005, not 0.004999999888), in the
    // order datasets have always recorded them: both enter a dataset's configuration hash
    let decimal = |x: f32| x.to_string().parse::<f64>().unwrap_or(x as f64);
    let out = pyo3::types::PyDict::new(py);
    out.set_item("step", decimal(d.step))?;
    out.set_item("offset_fraction", decimal(d.offset_fraction))?;
    out.set_item("spacing", decimal(d.spacing))?;
    out.set_item("max_lines", d.max_lines)?;
    out.set_item("closing", d.closing)?;
    Ok(out)
}

/// Batches smaller than this are computed on the calling thread: handing a single query to a
/// sleeping rayon worker costs more than the query (planning asks for one pose per step).
const SMALL_BATCH: usize = 4;

/// Signed distance of the hand (open, or at joint angles q) to the object at each pose:
/// (distances (n,), gradients (n,6) w.r.t. a twist (v, w) in the object frame,
/// hand witness points (n,3), object witness points (n,3)), all in the object frame.
#[pyfunction]
#[pyo3(signature = (hand, obj, poses, q=None, threads=None))]
#[allow(clippy::type_complexity)]
fn hand_distance<'py>(
    py: Python<'py>,
    hand: &PyHand,
    obj: &PyObjectShape,
    poses: PyReadonlyArrayDyn<'py, f64>,
    q: Option<PyReadonlyArrayDyn<'py, f64>>,
    threads: Option<usize>,
) -> PyResult<(Arr<'py, f64, numpy::Ix1>, Arr<'py, f64, numpy::Ix2>, Arr<'py, f64, numpy::Ix2>, Arr<'py, f64, numpy::Ix2>)> {
    let poses = poses_in("poses", &poses)?;
    let (h, o) = (hand.inner.clone(), obj.inner.clone());
    let boxes = match q {
        None => h.open_boxes().to_vec(),
        Some(q) => {
            if q.shape() != [h.num_joints()] {
                return Err(PyValueError::new_err(format!("q must have shape ({},)", h.num_joints())));
            }
            let q = slice("q", &q)?.to_vec();
            if q.iter().any(|x| !x.is_finite()) {
                return Err(PyValueError::new_err("q must be finite"));
            }
            h.boxes(&q)
        }
    };
    let n = poses.len();
    let one = |p: &_| core_distance(&o, p, &boxes);
    // a few poses (one BFGS step) go faster on this thread than through the pool's wake-up
    let r = py.detach(|| {
        guard(|| {
            if n < SMALL_BATCH {
                Ok(poses.iter().map(one).collect::<Vec<_>>())
            } else {
                with_threads(threads, || poses.par_iter().map(one).collect::<Vec<_>>())
            }
        })
    })?;
    let d: Vec<f64> = r.iter().map(|x| x.distance as f64).collect();
    let g: Vec<f64> = r.iter().flat_map(|x| x.gradient.map(f64::from)).collect();
    let hp: Vec<f64> = r.iter().flat_map(|x| x.hand_point.to_array().map(f64::from)).collect();
    let op: Vec<f64> = r.iter().flat_map(|x| x.object_point.to_array().map(f64::from)).collect();
    Ok((
        PyArray1::from_vec(py, d),
        PyArray1::from_vec(py, g).reshape([n, 6])?,
        PyArray1::from_vec(py, hp).reshape([n, 3])?,
        PyArray1::from_vec(py, op).reshape([n, 3])?,
    ))
}

/// Whether the hand (open, or at the unobstructed commands g) intersects the object at each pose.
#[pyfunction]
#[pyo3(signature = (hand, obj, poses, g=None, threads=None))]
fn hand_intersects<'py>(
    py: Python<'py>,
    hand: &PyHand,
    obj: &PyObjectShape,
    poses: PyReadonlyArrayDyn<'py, f64>,
    g: Option<Vec<f64>>,
    threads: Option<usize>,
) -> PyResult<Arr<'py, bool, numpy::Ix1>> {
    let poses = poses_in("poses", &poses)?;
    let (h, o) = (hand.inner.clone(), obj.inner.clone());
    let boxes = match g {
        None => h.open_boxes().to_vec(),
        Some(g) => h.boxes(&h.joint_angles(&crate::hand::commands(&h, &g)?, h.posture_default)),
    };
    let r = py.detach(|| {
        guard(|| {
            with_threads(threads, || {
                poses.par_iter().map(|p| grasp6d_core::collision::hand_intersects(&o, p, &boxes)).collect::<Vec<bool>>()
            })
        })
    })?;
    Ok(PyArray1::from_vec(py, r))
}

/// Checks (n, 4, 4) poses as every pose argument of the core is checked (finite, a rotation block
/// within tolerance, bottom row [0, 0, 0, 1]): ValueError naming `name` and the first bad pose.
#[pyfunction]
#[pyo3(signature = (poses, name="poses"))]
fn check_poses(poses: PyReadonlyArrayDyn<'_, f64>, name: &str) -> PyResult<()> {
    poses_in(name, &poses).map(|_| ())
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(check_poses, m)?)?;
    m.add_function(wrap_pyfunction!(sample_qualified, m)?)?;
    m.add_function(wrap_pyfunction!(sampling_defaults, m)?)?;
    m.add_function(wrap_pyfunction!(hand_distance, m)?)?;
    m.add_function(wrap_pyfunction!(hand_intersects, m)?)?;
    Ok(())
}
