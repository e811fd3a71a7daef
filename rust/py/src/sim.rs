//! Simulation bindings: grasp labels (batched, GIL released, rayon over grasps), one grasp's
//! replay, the parameters and their defaults, and the object's convex decomposition (cached in
//! memory; its parts can be read out and put back, for a cache on disk).

use crate::convert::{decomposition_from, guard, poses_in, poses_out};
use crate::hand::PyHand;
use crate::object::PyObjectShape;
use grasp6d_core::hand::HandModel;
use grasp6d_core::math::pose_to_rows;
use grasp6d_core::parallel::with_threads;
use grasp6d_core::rapier3d::math::{Pose, Vector};
use grasp6d_core::sim::{decomposition, DecompositionParams, GraspOutcome, InvalidKind, Label, SimParams, Simulator};
use numpy::{PyArray1, PyArrayMethods, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

/// Applies `f(name, value)` to each SimParams field, for reading and writing them by name.
macro_rules! sim_fields {
    ($m:ident) => {
        $m!(dt, f32);
        $m!(solver_iterations, usize);
        $m!(pgs_iterations, usize);
        $m!(stabilization_iterations, usize);
        $m!(contact_stiffness, f64);
        $m!(contact_damping_ratio, f32);
        $m!(friction, f32);
        $m!(simplified_friction, bool);
        $m!(object_density, f64);
        $m!(object_mass, Option<f64>);
        $m!(grip_force, f64);
        $m!(block_torque_fraction, f64);
        $m!(block_window, f32);
        $m!(saturation_error_deg, f64);
        $m!(saturation_time, f32);
        $m!(closing_speed, f64);
        $m!(posture, f64);
        $m!(closing_time, f32);
        $m!(settle_time, f32);
        $m!(rest_speed, f32);
        $m!(rest_angular_speed, f32);
        $m!(shakes, u32);
        $m!(shake_amplitude, f32);
        $m!(shake_duration, f32);
        $m!(slip_distance, f32);
        $m!(region_margin, f32);
        $m!(contact_distance, f32);
        $m!(max_speed, f32);
        $m!(max_angular_speed, f32);
        $m!(max_penetration, f32);
        $m!(max_joint_drift, f32);
        $m!(penetration_tolerance, f32);
        $m!(max_refinements, u32);
        $m!(record_every, u32);
    };
}

fn params_from(hand: &HandModel, d: Option<&Bound<'_, PyDict>>) -> PyResult<SimParams> {
    let mut p = SimParams::for_hand(hand);
    let Some(d) = d else { return Ok(p) };
    for (k, v) in d.iter() {
        let key: String = k.extract().map_err(|_| PyValueError::new_err("simulation parameter names must be strings"))?;
        let mut known = false;
        macro_rules! set {
            ($f:ident, $t:ty) => {
                if key == stringify!($f) {
                    p.$f = v.extract::<$t>().map_err(|e| PyValueError::new_err(format!("simulation parameter {key}: {e}")))?;
                    known = true;
                }
            };
        }
        sim_fields!(set);
        if !known {
            let mut names = Vec::new();
            macro_rules! name {
                ($f:ident, $t:ty) => {
                    names.push(stringify!($f));
                };
            }
            sim_fields!(name);
            return Err(PyValueError::new_err(format!("unknown simulation parameter {key:?}; known: {}", names.join(", "))));
        }
    }
    p.validate(hand).map_err(crate::convert::to_py)?;
    Ok(p)
}

/// A parameter as Python sees it: f32 values by their shortest decimal form (0.1, not 0.10000000149).
trait Clean {
    fn clean(self) -> PyObjectValue;
}

/// The Python value of a parameter.
enum PyObjectValue {
    F(f64),
    I(u64),
    B(bool),
    None,
}

impl Clean for f32 {
    fn clean(self) -> PyObjectValue {
        PyObjectValue::F(self.to_string().parse().unwrap_or(self as f64))
    }
}
impl Clean for f64 {
    fn clean(self) -> PyObjectValue {
        PyObjectValue::F(self)
    }
}
impl Clean for usize {
    fn clean(self) -> PyObjectValue {
        PyObjectValue::I(self as u64)
    }
}
impl Clean for u32 {
    fn clean(self) -> PyObjectValue {
        PyObjectValue::I(self as u64)
    }
}
impl Clean for bool {
    fn clean(self) -> PyObjectValue {
        PyObjectValue::B(self)
    }
}
impl Clean for Option<f64> {
    fn clean(self) -> PyObjectValue {
        self.map_or(PyObjectValue::None, PyObjectValue::F)
    }
}

fn put_value(d: &Bound<'_, PyDict>, k: &str, v: PyObjectValue) -> PyResult<()> {
    match v {
        PyObjectValue::F(x) => d.set_item(k, x),
        PyObjectValue::I(x) => d.set_item(k, x),
        PyObjectValue::B(x) => d.set_item(k, x),
        PyObjectValue::None => d.set_item(k, d.py().None()),
    }
}

/// The simulation parameters' defaults for a hand, as a dict.
#[pyfunction]
fn sim_default_params<'py>(py: Python<'py>, hand: &PyHand) -> PyResult<Bound<'py, PyDict>> {
    let p = SimParams::for_hand(&hand.inner);
    let d = PyDict::new(py);
    macro_rules! put {
        ($f:ident, $t:ty) => {
            put_value(&d, stringify!($f), p.$f.clean())?;
        };
    }
    sim_fields!(put);
    Ok(d)
}

/// Checks simulation parameters (names, types, ranges) as `simulate` does, simulating nothing.
#[pyfunction]
#[pyo3(signature = (hand, params=None))]
fn sim_check_params(hand: &PyHand, params: Option<&Bound<'_, PyDict>>) -> PyResult<()> {
    params_from(&hand.inner, params).map(|_| ())
}

/// The convex decomposition's default parameters, as a dict.
#[pyfunction]
fn sim_decomposition_defaults<'py>(py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
    let p = DecompositionParams::default();
    let d = PyDict::new(py);
    d.set_item("resolution", p.resolution)?;
    put_value(&d, "concavity", p.concavity.clean())?;
    d.set_item("max_hulls", p.max_hulls)?;
    d.set_item("convex_tolerance", p.convex_tolerance)?;
    Ok(d)
}

fn f64s(v: impl IntoIterator<Item = f32>) -> Vec<f64> {
    v.into_iter().map(f64::from).collect()
}

/// Per-grasp outcomes as a dict of numpy arrays (and the invalid reasons as a list of str).
fn outcomes_dict<'py>(py: Python<'py>, out: &[GraspOutcome], hand: &HandModel) -> PyResult<Bound<'py, PyDict>> {
    let num_links = hand.urdf.links.len();
    let n = out.len();
    let d = PyDict::new(py);
    // per finger and joint, padded with NaN to the longest finger: (n, fingers, joints)
    let fingers = hand.fingers.len();
    let width = hand.fingers.iter().map(|f| f.joints.len()).max().unwrap_or(0);
    let padded = |get: &dyn Fn(&GraspOutcome) -> &Vec<Vec<f32>>| {
        let mut v = Vec::with_capacity(n * fingers * width);
        for r in out {
            for f in get(r) {
                v.extend(f.iter().map(|&x| x as f64));
                v.extend(std::iter::repeat_n(f64::NAN, width - f.len()));
            }
        }
        PyArray1::from_vec(py, v).reshape([n, fingers, width])
    };
    d.set_item("label", PyArray1::from_vec(py, out.iter().map(|r| r.label as i8).collect()))?;
    d.set_item("shakes_survived", PyArray1::from_vec(py, out.iter().map(|r| r.shakes_survived as i32).collect()))?;
    d.set_item("invalid_code", PyArray1::from_vec(py, out.iter().map(|r| r.invalid_kind as i8).collect()))?;
    d.set_item("invalid_reason", PyList::new(py, out.iter().map(|r| r.invalid_reason.clone().unwrap_or_default()))?)?;
    let poses = |f: &dyn Fn(&GraspOutcome) -> Pose| poses_out(py, &out.iter().map(f).collect::<Vec<_>>());
    d.set_item("object_start", poses(&|r| r.object_start)?)?;
    d.set_item("object_after_closing", poses(&|r| r.object_after_closing)?)?;
    d.set_item("object_final", poses(&|r| r.object_final)?)?;
    let disp: Vec<f64> = out.iter().flat_map(|r| r.closing_displacement().to_array().map(f64::from)).collect();
    d.set_item("displacement", PyArray1::from_vec(py, disp).reshape([n, 3])?)?;
    d.set_item("rotation", PyArray1::from_vec(py, f64s(out.iter().map(|r| r.closing_rotation()))))?;
    d.set_item("speed_after_closing", PyArray1::from_vec(py, f64s(out.iter().flat_map(|r| r.speed_after_closing))).reshape([n, 2])?)?;
    let touching: Vec<bool> = out.iter().flat_map(|r| r.touching.iter().copied()).collect();
    d.set_item("touching", PyArray1::from_vec(py, touching).reshape([n, num_links])?)?;
    d.set_item("finger_angles", padded(&|r| &r.finger_angles)?)?;
    d.set_item("finger_targets", padded(&|r| &r.finger_targets)?)?;
    d.set_item("blocked_at", padded(&|r| &r.blocked_at)?)?;
    let commands = f64s(out.iter().flat_map(|r| r.finger_command.iter().copied()));
    d.set_item("finger_command", PyArray1::from_vec(py, commands).reshape([n, fingers])?)?;
    let stops: Vec<i8> = out.iter().flat_map(|r| r.finger_stop.iter().map(|&s| s as i8)).collect();
    d.set_item("finger_stop", PyArray1::from_vec(py, stops).reshape([n, fingers])?)?;
    d.set_item("sim_time", PyArray1::from_vec(py, f64s(out.iter().map(|r| r.sim_time))))?;
    d.set_item("closing_time", PyArray1::from_vec(py, f64s(out.iter().map(|r| r.closing_time))))?;
    d.set_item("steps", PyArray1::from_vec(py, out.iter().map(|r| r.steps as i64).collect()))?;
    d.set_item("shake_slip", PyArray1::from_vec(py, f64s(out.iter().map(|r| r.shake_slip))))?;
    d.set_item("left_region", PyArray1::from_vec(py, out.iter().map(|r| r.left_region).collect()))?;
    d.set_item("max_penetration", PyArray1::from_vec(py, f64s(out.iter().map(|r| r.max_penetration))))?;
    d.set_item("penetration_after_closing", PyArray1::from_vec(py, f64s(out.iter().map(|r| r.penetration_after_closing))))?;
    d.set_item("max_speed", PyArray1::from_vec(py, f64s(out.iter().map(|r| r.max_speed))))?;
    d.set_item("refinements", PyArray1::from_vec(py, out.iter().map(|r| r.refinements as i32).collect()))?;
    let t: Vec<f64> = out.iter().flat_map(|r| [r.times.setup, r.times.closing, r.times.shaking]).collect();
    d.set_item("cpu_seconds", PyArray1::from_vec(py, t).reshape([n, 3])?)?;
    Ok(d)
}

/// Simulates grasps of one object; returns a dict of per-grasp arrays (see grasp6d.simulation).
#[pyfunction]
#[pyo3(signature = (hand, obj, poses, seed, params=None, decomposition=None, threads=None))]
#[allow(clippy::too_many_arguments)] // one argument per parameter of the Python function
fn simulate<'py>(
    py: Python<'py>,
    hand: &PyHand,
    obj: &PyObjectShape,
    poses: PyReadonlyArrayDyn<'py, f64>,
    seed: u64,
    params: Option<&Bound<'py, PyDict>>,
    decomposition: Option<&Bound<'py, PyDict>>,
    threads: Option<usize>,
) -> PyResult<Bound<'py, PyDict>> {
    let poses = poses_in("poses", &poses)?;
    let p = params_from(&hand.inner, params)?;
    let dp = decomposition_from(decomposition)?;
    let (h, o) = (hand.inner.clone(), obj.inner.clone());
    let out = py.detach(|| {
        guard(|| {
            let so = decomposition::cached(&o, &dp)?;
            let sim = Simulator::new(&h, &so, p)?;
            with_threads(threads, || sim.run_batch(&poses, seed))
        })
    })?;
    outcomes_dict(py, &out, &h)
}

/// Simulates grasp `index` of a batch (same seed: same outcome) and records its time series:
/// dict with times (T,), phase (T,) (0 closing, i shake i), links (T, L, 4, 4) and object
/// (T, 4, 4) in the object's initial frame, and `outcome` (the per-grasp dict, n = 1).
#[pyfunction]
#[pyo3(signature = (hand, obj, pose, seed, index=0, params=None, decomposition=None))]
#[allow(clippy::too_many_arguments)]
fn sim_replay<'py>(
    py: Python<'py>,
    hand: &PyHand,
    obj: &PyObjectShape,
    pose: PyReadonlyArrayDyn<'py, f64>,
    seed: u64,
    index: u64,
    params: Option<&Bound<'py, PyDict>>,
    decomposition: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyDict>> {
    let poses = poses_in("pose", &pose)?;
    if poses.len() != 1 {
        return Err(PyValueError::new_err(format!("replay takes one pose, got {}", poses.len())));
    }
    let p = params_from(&hand.inner, params)?;
    let dp = decomposition_from(decomposition)?;
    let (h, o) = (hand.inner.clone(), obj.inner.clone());
    let (out, rep) = py.detach(|| guard(|| grasp6d_core::sim::replay(&h, &o, &poses[0], seed, index, &p, &dp)))?;
    let nl = h.urdf.links.len();
    let t = rep.times.len();
    let d = PyDict::new(py);
    d.set_item("times", PyArray1::from_vec(py, f64s(rep.times.iter().copied())))?;
    d.set_item("phase", PyArray1::from_vec(py, rep.phase.iter().map(|&x| x as i32).collect()))?;
    let links: Vec<f64> = rep.links.iter().flatten().flat_map(pose_to_rows).collect();
    d.set_item("links", PyArray1::from_vec(py, links).reshape([t, nl, 4, 4])?)?;
    d.set_item("object", poses_out(py, &rep.object)?)?;
    d.set_item("outcome", outcomes_dict(py, std::slice::from_ref(&out), &h)?)?;
    Ok(d)
}

/// The object's convex parts (list of (k, 3) float64 vertex arrays, object frame), computing
/// the decomposition if it is not cached yet.
#[pyfunction]
#[pyo3(signature = (obj, decomposition=None))]
fn sim_convex_parts<'py>(py: Python<'py>, obj: &PyObjectShape, decomposition: Option<&Bound<'py, PyDict>>) -> PyResult<Bound<'py, PyList>> {
    let dp = decomposition_from(decomposition)?;
    let o = obj.inner.clone();
    let so = py.detach(|| guard(|| decomposition::cached(&o, &dp)))?;
    let parts = so
        .parts
        .iter()
        .map(|p| PyArray1::from_vec(py, p.iter().flat_map(|v| v.to_array().map(f64::from)).collect()).reshape([p.len(), 3]))
        .collect::<PyResult<Vec<_>>>()?;
    PyList::new(py, parts)
}

/// Puts given convex parts (e.g. read from a cache on disk) in the in-memory cache for `obj`;
/// a decomposition already cached is kept. Returns the number of parts in use.
#[pyfunction]
#[pyo3(signature = (obj, parts, decomposition=None))]
fn sim_set_convex_parts<'py>(
    py: Python<'py>,
    obj: &PyObjectShape,
    parts: Vec<PyReadonlyArrayDyn<'py, f64>>,
    decomposition: Option<&Bound<'py, PyDict>>,
) -> PyResult<usize> {
    let dp = decomposition_from(decomposition)?;
    let mut pts = Vec::with_capacity(parts.len());
    for (i, a) in parts.iter().enumerate() {
        let shape = a.shape();
        if shape.len() != 2 || shape[1] != 3 || shape[0] < 4 {
            return Err(PyValueError::new_err(format!("convex part {i} must have shape (k >= 4, 3), got {shape:?}")));
        }
        let s = crate::convert::slice("convex part", a)?;
        pts.push(s.chunks_exact(3).map(|c| Vector::new(c[0] as f32, c[1] as f32, c[2] as f32)).collect::<Vec<_>>());
    }
    let o = obj.inner.clone();
    let so = py.detach(|| guard(|| decomposition::insert_parts(&o, &dp, pts)))?;
    Ok(so.parts.len())
}

/// Whether the object's decomposition (with these parameters) is in the in-memory cache.
#[pyfunction]
#[pyo3(signature = (obj, decomposition=None))]
fn sim_is_cached(obj: &PyObjectShape, decomposition: Option<&Bound<'_, PyDict>>) -> PyResult<bool> {
    let dp = decomposition_from(decomposition)?;
    Ok(decomposition::is_cached(&obj.inner, &dp))
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("SIM_LABEL_NAMES", Label::NAMES.to_vec())?;
    m.add("SIM_INVALID_NAMES", InvalidKind::NAMES.to_vec())?;
    m.add("SIM_FINGER_STOP_NAMES", vec!["running", "closed", "distal_blocked", "force_limit"])?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(sim_replay, m)?)?;
    m.add_function(wrap_pyfunction!(sim_default_params, m)?)?;
    m.add_function(wrap_pyfunction!(sim_check_params, m)?)?;
    m.add_function(wrap_pyfunction!(sim_decomposition_defaults, m)?)?;
    m.add_function(wrap_pyfunction!(sim_convex_parts, m)?)?;
    m.add_function(wrap_pyfunction!(sim_set_convex_parts, m)?)?;
    m.add_function(wrap_pyfunction!(sim_is_cached, m)?)?;
    Ok(())
}
