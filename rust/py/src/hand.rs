//! Hand bindings.

use crate::convert::{guard, poses_out, slice};
use grasp6d_core::hand::{shipped_hand, HandModel, SHIPPED};
use numpy::{PyArray1, PyArrayMethods, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict, PyList};
use std::sync::Arc;

/// A convex piece's hull: vertices and triangles.
type Hull = (Vec<[f32; 3]>, Vec<[u32; 3]>);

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

/// One command per finger, finite: `g` as given, or one value for every finger.
pub fn commands(h: &HandModel, g: &[f64]) -> PyResult<Vec<f64>> {
    let n = h.fingers.len();
    if g.iter().any(|x| !x.is_finite()) {
        return Err(PyValueError::new_err("commands must be finite"));
    }
    match g.len() {
        1 => Ok(vec![g[0]; n]),
        k if k == n => Ok(g.to_vec()),
        k => Err(PyValueError::new_err(format!("the hand has {n} fingers: give 1 or {n} commands, got {k}"))),
    }
}

#[pymethods]
impl PyHand {
    /// A shipped hand by name.
    #[staticmethod]
    fn shipped(name: &str) -> PyResult<Self> {
        Ok(PyHand { inner: Arc::new(guard(|| HandModel::shipped(name))?) })
    }

    /// The names of the shipped hands, the default first.
    #[staticmethod]
    fn shipped_names() -> Vec<&'static str> {
        SHIPPED.iter().map(|s| s.name).collect()
    }

    /// A shipped hand's collision-mesh bytes by filename as its URDF writes them (empty for a
    /// hand of boxes, cylinders and spheres): what its record carries.
    #[staticmethod]
    fn shipped_mesh_bytes<'py>(py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyDict>> {
        let s = guard(|| shipped_hand(name))?;
        let out = PyDict::new(py);
        for (file, bytes) in s.meshes {
            out.set_item(file, PyBytes::new(py, bytes))?;
        }
        Ok(out)
    }

    /// A hand from URDF text and actuation-file (JSON) text. Its `<mesh>`es are read from
    /// `mesh_bytes` (filename as written -> bytes) or found from `base_dir` (the URDF's folder)
    /// and `package_dirs`, decomposed with `decomposition` (the objects' settings) and cached in
    /// memory and, when given, in `cache_dir`.
    #[staticmethod]
    #[pyo3(signature = (urdf, actuation, base_dir=None, package_dirs=vec![], cache_dir=None, mesh_bytes=None, decomposition=None))]
    fn from_text(
        urdf: &str,
        actuation: &str,
        base_dir: Option<std::path::PathBuf>,
        package_dirs: Vec<std::path::PathBuf>,
        cache_dir: Option<std::path::PathBuf>,
        mesh_bytes: Option<std::collections::BTreeMap<String, Vec<u8>>>,
        decomposition: Option<&Bound<'_, pyo3::types::PyDict>>,
    ) -> PyResult<Self> {
        let options = grasp6d_core::mesh::MeshOptions {
            base_dir,
            package_dirs,
            bytes: mesh_bytes.unwrap_or_default(),
            cache_dir,
            decomposition: crate::convert::decomposition_from(decomposition)?,
        };
        Ok(PyHand { inner: Arc::new(guard(|| HandModel::from_text_with(urdf, actuation, &options))?) })
    }

    /// Each `<mesh>` the URDF's collision geometry uses, as loaded: a dict of its link,
    /// filename (as written), path (None when given as bytes), sha256 (of its bytes), scale,
    /// key (of its decomposition in the cache), pieces (how many convex pieces), deviation (m,
    /// the farthest its pieces were moved inward by simplifying their hulls), source
    /// ("computed", "memory" or "disk") and seconds (spent decomposing).
    #[getter]
    fn meshes<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, pyo3::types::PyDict>>> {
        self.inner
            .urdf
            .meshes
            .iter()
            .map(|m| {
                let d = pyo3::types::PyDict::new(py);
                d.set_item("link", &m.link)?;
                d.set_item("filename", &m.filename)?;
                d.set_item("path", m.path.as_ref().map(|p| p.display().to_string()))?;
                d.set_item("sha256", &m.sha256)?;
                d.set_item("scale", m.scale.to_vec())?;
                d.set_item("key", &m.key)?;
                d.set_item("pieces", m.pieces)?;
                d.set_item("deviation", m.deviation)?;
                d.set_item("source", m.source)?;
                d.set_item("seconds", m.seconds)?;
                Ok(d)
            })
            .collect()
    }

    /// The fixed links merged into their parents: (name, the link it is part of).
    #[getter]
    fn merged_links(&self) -> Vec<(String, String)> {
        self.inner.urdf.merged.iter().map(|m| (m.name.clone(), m.into.clone())).collect()
    }

    /// For each collision shape, in the order of `boxes`: None, or for a convex piece of a mesh
    /// its hull (vertices (n, 3) in the shape's frame, triangles (m, 3)).
    #[getter]
    fn shape_hulls(&self) -> Vec<Option<Hull>> {
        use grasp6d_core::urdf::Round;
        let shapes = self.inner.urdf.links.iter().flat_map(|l| l.boxes.iter());
        shapes
            .map(|b| match b.round {
                Some(Round::Convex(p)) => Some((p.points.iter().map(|v| v.to_array()).collect(), p.triangles.clone())),
                _ => None,
            })
            .collect()
    }

    /// The hand's name (its actuation file's).
    #[getter]
    fn name(&self) -> String {
        self.inner.name().to_string()
    }

    /// The URDF text the hand was built from.
    #[getter]
    fn urdf_text(&self) -> String {
        self.inner.urdf_text.clone()
    }

    /// The actuation-file text the hand was built from.
    #[getter]
    fn actuation_text(&self) -> String {
        self.inner.actuation_text.clone()
    }

    /// Written coupling curves that differ from what their joints' URDF `<mimic>`s give, one
    /// message each (`grasp6d hands` warns of them).
    #[getter]
    fn mimic_mismatches(&self) -> Vec<String> {
        self.inner.mimic_mismatches.clone()
    }

    /// The simulation parameters the actuation file's `simulation` states (dt, solver_iterations,
    /// pgs_iterations, stabilization_iterations; empty without it): the hand's defaults for them.
    #[getter]
    fn simulation_defaults<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, pyo3::types::PyDict>> {
        let s = &self.inner.params.simulation;
        let d = pyo3::types::PyDict::new(py);
        if let Some(dt) = s.dt {
            // as the simulation reads it (f32), by its shortest decimal
            d.set_item("dt", (dt as f32).to_string().parse::<f64>().unwrap_or(dt))?;
        }
        for (k, v) in [
            ("solver_iterations", s.solver_iterations),
            ("pgs_iterations", s.pgs_iterations),
            ("stabilization_iterations", s.stabilization_iterations),
        ] {
            if let Some(v) = v {
                d.set_item(k, v)?;
            }
        }
        Ok(d)
    }

    /// Name of the posture held during a grasp (e.g. the RobotiQ's "scissor"; empty if none) and its default.
    #[getter]
    fn posture(&self) -> (String, f64) {
        (self.inner.posture_name.clone(), self.inner.posture_default)
    }

    /// The rule kind of each finger ("lock_and_curl", "breakaway" or "mimic").
    #[getter]
    fn finger_rules(&self) -> Vec<&'static str> {
        use grasp6d_core::hand::Rule;
        self.inner
            .fingers
            .iter()
            .map(|f| match f.rule {
                Rule::LockAndCurl { .. } => "lock_and_curl",
                Rule::Breakaway { .. } => "breakaway",
                Rule::Mimic => "mimic",
            })
            .collect()
    }

    /// The sampler's default closing commands.
    #[getter]
    fn sampler_closing(&self) -> Vec<f64> {
        self.inner.params.sampler_closing.clone()
    }

    /// Grip force per finger (default, min, max) in N.
    #[getter]
    fn grip_force(&self) -> (f64, f64, f64) {
        let g = &self.inner.params.grip_force_n;
        (g.default, g.min, g.max)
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

    /// For each finger, the indices of its joints (from the palm outward) in the joint vector.
    #[getter]
    fn finger_joints(&self) -> Vec<Vec<usize>> {
        self.inner.fingers.iter().map(|f| f.joints.clone()).collect()
    }

    /// For each collision shape, in the order of `boxes`: ("box", 0, 0), ("cylinder", radius,
    /// half length along the shape frame's y), ("sphere", radius, 0) or ("convex", 0, 0) (a
    /// piece of a mesh: `shape_hulls`).
    #[getter]
    fn shape_kinds(&self) -> Vec<(&'static str, f32, f32)> {
        use grasp6d_core::urdf::Round;
        let shapes = self.inner.urdf.links.iter().flat_map(|l| l.boxes.iter());
        shapes
            .map(|b| match b.round {
                None => ("box", 0.0, 0.0),
                Some(Round::Cylinder { radius, half_length }) => ("cylinder", radius, half_length),
                Some(Round::Sphere { radius }) => ("sphere", radius, 0.0),
                Some(Round::Convex(_)) => ("convex", 0.0, 0.0),
            })
            .collect()
    }

    /// For each finger, the link each of its joints moves.
    #[getter]
    fn finger_links(&self) -> Vec<Vec<usize>> {
        self.inner.fingers.iter().map(|f| f.links.clone()).collect()
    }

    /// For each joint, whether it is prismatic (positions in m) rather than revolute (rad).
    #[getter]
    fn joint_prismatic(&self) -> Vec<bool> {
        self.inner.urdf.joints.iter().map(|j| j.kind == grasp6d_core::urdf::JointKind::Prismatic).collect()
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

    /// Joint positions (rad or m) of finger `finger` closing unobstructed at command g, from
    /// the palm outward.
    #[pyo3(signature = (g, finger=0))]
    fn unobstructed_angles(&self, g: f64, finger: usize) -> PyResult<Vec<f64>> {
        if !g.is_finite() {
            return Err(PyValueError::new_err("g must be finite"));
        }
        if finger >= self.inner.fingers.len() {
            return Err(PyValueError::new_err(format!("finger {finger}: the hand has {} fingers", self.inner.fingers.len())));
        }
        Ok(self.inner.unobstructed(finger, g))
    }

    /// Joint vector of the unobstructed hand at per-finger commands g (one, or one per finger)
    /// and a posture value (default: the hand's).
    #[pyo3(signature = (g, posture=None))]
    fn joint_angles<'py>(&self, py: Python<'py>, g: Vec<f64>, posture: Option<f64>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let g = commands(&self.inner, &g)?;
        let posture = posture.unwrap_or(self.inner.posture_default);
        if !posture.is_finite() {
            return Err(PyValueError::new_err("the posture value must be finite"));
        }
        Ok(PyArray1::from_vec(py, self.inner.joint_angles(&g, posture)))
    }

    /// Link poses (L, 4, 4) in the hand frame at joint angles q.
    fn link_poses<'py>(&self, py: Python<'py>, q: PyReadonlyArrayDyn<'py, f64>) -> PyResult<Bound<'py, numpy::PyArray3<f64>>> {
        let q = joint_vector(&self.inner, &q)?;
        poses_out(py, &self.inner.link_poses(&q))
    }

    /// What the description implies at grip force `grip_force` (default: the hand's): the
    /// free-closing time (s), the open span (m) between the opposing pads `span_fingers` along
    /// `span_direction`, and per finger its open pad (centre, normal; hand frame), its distance to
    /// the approach axis (m), and per joint its lever (m), limit (N m, or N for a slider) and the
    /// force (N) it alone presses along the pad's normal at that limit.
    #[pyo3(signature = (grip_force=None))]
    fn plausibility<'py>(&self, py: Python<'py>, grip_force: Option<f64>) -> PyResult<Bound<'py, PyDict>> {
        let grip = grip_force.unwrap_or(self.inner.params.grip_force_n.default);
        if !(grip.is_finite() && grip > 0.0) {
            return Err(PyValueError::new_err(format!("grip_force must be positive and finite, got {grip}")));
        }
        let p = self.inner.plausibility(grip);
        let d = PyDict::new(py);
        d.set_item("grip_force_n", p.grip_force_n)?;
        d.set_item("free_closing_time_s", p.free_closing_time_s)?;
        d.set_item("open_span_m", p.open_span_m)?;
        d.set_item("span_fingers", p.span_fingers)?;
        d.set_item("span_direction", p.span_direction)?;
        let fingers = PyList::empty(py);
        for f in &p.fingers {
            let fd = PyDict::new(py);
            fd.set_item("name", &f.name)?;
            fd.set_item("pad", f.pad)?;
            fd.set_item("normal", f.normal)?;
            fd.set_item("open_radius_m", f.open_radius_m)?;
            let joints = PyList::empty(py);
            for j in &f.joints {
                let jd = PyDict::new(py);
                jd.set_item("joint", &j.joint)?;
                jd.set_item("lever_m", j.lever_m)?;
                jd.set_item("limit", j.limit)?;
                jd.set_item("pad_force_n", j.pad_force_n)?;
                joints.append(jd)?;
            }
            fd.set_item("joints", joints)?;
            fingers.append(fd)?;
        }
        d.set_item("fingers", fingers)?;
        Ok(d)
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
