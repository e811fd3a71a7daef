//! Planning bindings: the network's pose stage (`PoseHead`), the planner's objective and its BFGS
//! (`PlanObjective`), and the pose features of g (`features_of_rpy`).

use crate::convert::{check_shape, guard, slice, to_py};
use crate::hand::PyHand;
use crate::object::PyObjectShape;
use grasp6d_core::observed::Plane;
use grasp6d_core::parallel::with_threads;
use grasp6d_core::planning::{
    features_of_rpy as core_features, Activation, Bfgs, Encoding, Layer, Objective, PoseHead, Run, Settings, Terms, G,
};
use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyTuple;
use rayon::prelude::*;
use std::sync::Arc;

type Arr<'py, T, D> = Bound<'py, numpy::PyArray<T, D>>;
type A1<'py> = Arr<'py, f64, numpy::Ix1>;
type A2<'py> = Arr<'py, f64, numpy::Ix2>;
type A3<'py> = Arr<'py, f64, numpy::Ix3>;

/// Batches smaller than this are evaluated on the calling thread (a pool's wake-up costs more).
const SMALL_BATCH: usize = 4;

fn vector(name: &str, a: &PyReadonlyArrayDyn<'_, f64>) -> PyResult<Vec<f64>> {
    check_shape(name, a.shape(), &[None])?;
    Ok(slice(name, a)?.to_vec())
}

/// (n, 6) float64 -> plans.
fn plans_in(name: &str, a: &PyReadonlyArrayDyn<'_, f64>) -> PyResult<Vec<G>> {
    check_shape(name, a.shape(), &[None, Some(6)])?;
    let g: Vec<G> = slice(name, a)?.as_chunks::<6>().0.to_vec();
    if g.iter().flatten().any(|x| !x.is_finite()) {
        return Err(PyValueError::new_err(format!("{name} must be finite")));
    }
    Ok(g)
}

fn rows<'py>(py: Python<'py>, v: Vec<f64>, width: usize) -> PyResult<A2<'py>> {
    let n = v.len() / width;
    PyArray1::from_vec(py, v).reshape([n, width])
}

fn layer_of(t: &Bound<'_, PyTuple>) -> PyResult<Layer> {
    let kind: String = t.get_item(0)?.extract()?;
    let arg = |i: usize| -> PyResult<f64> { t.get_item(i)?.extract() };
    Ok(match kind.as_str() {
        "linear" => {
            let w: PyReadonlyArrayDyn<'_, f64> = t.get_item(1)?.extract()?;
            let b: PyReadonlyArrayDyn<'_, f64> = t.get_item(2)?.extract()?;
            check_shape("a linear layer's weight", w.shape(), &[Some(b.len()), None])?;
            Layer::Linear { weight: slice("weight", &w)?.to_vec(), bias: vector("bias", &b)? }
        }
        "relu" => Layer::Activation(Activation::Relu),
        "elu" => Layer::Activation(Activation::Elu { alpha: arg(1)? }),
        "softplus" => Layer::Activation(Activation::Softplus { beta: arg(1)?, threshold: arg(2)? }),
        other => return Err(PyValueError::new_err(format!("unknown layer {other:?}: linear, relu, elu or softplus"))),
    })
}

/// The network's pose stage for one image: its score (one output) and the gradient in the pose
/// features, from the first layer's image part plus bias h0 (H,), its pose columns w0 (H, d),
/// the pose normalisation (offset, scale) (d,), and the layers after it: ("linear", W, b),
/// ("relu",), ("elu", alpha) or ("softplus", beta, threshold).
#[pyclass(name = "PoseHead", module = "grasp6d._core", frozen)]
pub struct PyPoseHead {
    inner: Arc<PoseHead>,
}

#[pymethods]
impl PyPoseHead {
    #[new]
    fn new(
        h0: PyReadonlyArrayDyn<'_, f64>,
        w0: PyReadonlyArrayDyn<'_, f64>,
        offset: PyReadonlyArrayDyn<'_, f64>,
        scale: PyReadonlyArrayDyn<'_, f64>,
        layers: Vec<Bound<'_, PyTuple>>,
    ) -> PyResult<Self> {
        check_shape("w0", w0.shape(), &[Some(h0.len()), Some(offset.len())])?;
        let layers = layers.iter().map(layer_of).collect::<PyResult<Vec<_>>>()?;
        let head =
            PoseHead::new(vector("h0", &h0)?, slice("w0", &w0)?.to_vec(), vector("offset", &offset)?, vector("scale", &scale)?, layers)
                .map_err(to_py)?;
        Ok(PyPoseHead { inner: Arc::new(head) })
    }

    /// Pose features the head takes.
    #[getter]
    fn dim(&self) -> usize {
        self.inner.dim()
    }

    /// Scores (n,) at pose features F (n, d), and their gradients (n, d) (None without).
    #[pyo3(signature = (features, with_grad=true))]
    fn scores<'py>(
        &self,
        py: Python<'py>,
        features: PyReadonlyArrayDyn<'py, f64>,
        with_grad: bool,
    ) -> PyResult<(A1<'py>, Option<A2<'py>>)> {
        let d = self.inner.dim();
        check_shape("features", features.shape(), &[None, Some(d)])?;
        let f = slice("features", &features)?;
        let head = self.inner.clone();
        let (s, g) = py.detach(|| {
            let mut grads = vec![0.0; if with_grad { f.len() } else { 0 }];
            let s: Vec<f64> = if with_grad {
                f.chunks_exact(d).zip(grads.chunks_exact_mut(d)).map(|(x, g)| head.score(x, Some(g))).collect()
            } else {
                f.chunks_exact(d).map(|x| head.score(x, None)).collect()
            };
            (s, grads)
        });
        Ok((PyArray1::from_vec(py, s), if with_grad { Some(rows(py, g, d)?) } else { None }))
    }
}

/// A frozen Python class that mirrors a core settings struct field for field: built from keyword
/// arguments, checked by the core's `check`, read-only attributes.
macro_rules! settings_class {
    ($(#[$doc:meta])* $py:ident, $name:literal, $core:ident { $($f:ident: $t:ty),* $(,)? }) => {
        $(#[$doc])*
        #[pyclass(name = $name, module = "grasp6d._core", frozen, get_all)]
        #[derive(Clone)]
        pub struct $py {
            $($f: $t),*
        }

        #[pymethods]
        impl $py {
            #[new]
            #[pyo3(signature = (*, $($f),*))]
            fn new($($f: $t),*) -> PyResult<Self> {
                let s = $py { $($f),* };
                s.core().check().map_err(to_py)?;
                Ok(s)
            }
        }

        impl $py {
            fn core(&self) -> $core {
                let $py { $($f),* } = self.clone();
                $core { $($f),* }
            }
        }
    };
}

settings_class!(
    /// The objective's settings (`grasp6d.planning.PlanConfig` says what each means).
    PyPlanSettings, "PlanSettings", Settings {
        alpha: f64,
        eps: f64,
        barrier: bool,
        workspace_weight: f64,
        log_prob: bool,
        margin_translation: f64,
        margin_rotation: f64,
    }
);

settings_class!(
    /// The project's BFGS settings (`grasp6d.planning.PlanConfig` says what each means).
    PyBfgsSettings, "BfgsSettings", Bfgs {
        max_iter: usize,
        gtol: f64,
        ftol: f64,
        max_step_translation: f64,
        max_step_rotation: f64,
        step_translation: f64,
        step_rotation: f64,
    }
);

/// The objective's terms at n plans: -f and its gradient (the function the minimisers see), the
/// score, the distance (NaN without the barrier) and the workspace penalty, each (n,) with its
/// gradient (n, 6) in g.
#[pyclass(name = "ObjectiveTerms", module = "grasp6d._core", frozen, get_all)]
pub struct PyObjectiveTerms {
    value: Py<PyArray1<f64>>,
    grad: Py<PyArray2<f64>>,
    score: Py<PyArray1<f64>>,
    score_grad: Py<PyArray2<f64>>,
    distance: Py<PyArray1<f64>>,
    distance_grad: Py<PyArray2<f64>>,
    workspace: Py<PyArray1<f64>>,
    workspace_grad: Py<PyArray2<f64>>,
}

/// The project's BFGS from n starts: the final plans g (n, 6), -f, score and distance (n,),
/// iterations, evaluations and success (n,), and each start's trajectory one after another
/// (`trajectory_lengths` (n,) rows each) as rows (m, 8) of wrapped g, score and distance.
#[pyclass(name = "BfgsRuns", module = "grasp6d._core", frozen, get_all)]
pub struct PyBfgsRuns {
    g: Py<PyArray2<f64>>,
    value: Py<PyArray1<f64>>,
    score: Py<PyArray1<f64>>,
    distance: Py<PyArray1<f64>>,
    iterations: Py<PyArray1<i64>>,
    evaluations: Py<PyArray1<i64>>,
    success: Py<PyArray1<bool>>,
    trajectory_lengths: Py<PyArray1<i64>>,
    trajectories: Py<PyArray2<f64>>,
}

/// The planner's objective for one image of one object (see `grasp6d.planning.Planner`):
/// the head's score, the barrier on the open hand's signed distance and the workspace penalty,
/// with `camera_in_object` the camera frame in the object frame (4, 4), and optionally a support
/// plane (nx, ny, nz, offset) in the object frame that the hand must stay above.
#[pyclass(name = "PlanObjective", module = "grasp6d._core", frozen)]
pub struct PyPlanObjective {
    inner: Arc<Objective>,
}

#[pymethods]
impl PyPlanObjective {
    #[new]
    #[pyo3(signature = (head, hand, obj, encoding, camera_in_object, workspace_radius, plane=None))]
    fn new(
        head: &PyPoseHead,
        hand: &PyHand,
        obj: &PyObjectShape,
        encoding: &str,
        camera_in_object: PyReadonlyArrayDyn<'_, f64>,
        workspace_radius: f64,
        plane: Option<[f64; 4]>,
    ) -> PyResult<Self> {
        check_shape("camera_in_object", camera_in_object.shape(), &[Some(4), Some(4)])?;
        let c: [f64; 16] = slice("camera_in_object", &camera_in_object)?.try_into().expect("a 4x4 array has 16 values");
        let enc = Encoding::parse(encoding).map_err(to_py)?;
        let mut o = Objective::new(head.inner.clone(), enc, &c, workspace_radius, obj.inner.clone(), hand.inner.open_boxes().to_vec())
            .map_err(to_py)?;
        if let Some([nx, ny, nz, offset]) = plane {
            o = o.with_plane(Plane::new([nx, ny, nz], offset).map_err(to_py)?);
        }
        Ok(PyPlanObjective { inner: Arc::new(o) })
    }

    /// The objective's terms at each g (n, 6). `scores` and `score_grads`: a score (n,) and its
    /// gradient (n, 6) computed elsewhere, in place of the head's (both or neither).
    #[pyo3(signature = (g, settings, scores=None, score_grads=None, threads=None))]
    fn evaluate<'py>(
        &self,
        py: Python<'py>,
        g: PyReadonlyArrayDyn<'py, f64>,
        settings: &PyPlanSettings,
        scores: Option<PyReadonlyArrayDyn<'py, f64>>,
        score_grads: Option<PyReadonlyArrayDyn<'py, f64>>,
        threads: Option<usize>,
    ) -> PyResult<PyObjectiveTerms> {
        let g = plans_in("g", &g)?;
        let st = settings.core();
        let n = g.len();
        let given: Option<Vec<(f64, G)>> = match (&scores, &score_grads) {
            (None, None) => None,
            (None, Some(_)) | (Some(_), None) => {
                return Err(PyValueError::new_err("give scores and score_grads together, or neither"));
            }
            (Some(s), Some(gs)) => {
                check_shape("scores", s.shape(), &[Some(n)])?;
                let gs = plans_in("score gradients", gs)?;
                if gs.len() != n {
                    return Err(PyValueError::new_err(format!("score gradients must have shape ({n}, 6)")));
                }
                Some(slice("scores", s)?.iter().copied().zip(gs).collect())
            }
        };
        let o = self.inner.clone();
        let one = |i: usize| o.evaluate(&g[i], &st, given.as_ref().map(|v| v[i]));
        let t: Vec<Terms> = py.detach(|| {
            guard(|| {
                if n < SMALL_BATCH {
                    Ok((0..n).map(one).collect())
                } else {
                    with_threads(threads, || (0..n).into_par_iter().map(one).collect())
                }
            })
        })?;
        let col = |f: fn(&Terms) -> f64| PyArray1::from_vec(py, t.iter().map(f).collect()).unbind();
        let six = |f: fn(&Terms) -> G| rows(py, t.iter().flat_map(f).collect(), 6).map(Bound::unbind);
        Ok(PyObjectiveTerms {
            value: col(|x| x.value),
            grad: six(|x| x.grad)?,
            score: col(|x| x.score),
            score_grad: six(|x| x.score_grad)?,
            distance: col(|x| x.distance),
            distance_grad: six(|x| x.distance_grad)?,
            workspace: col(|x| x.workspace),
            workspace_grad: six(|x| x.workspace_grad)?,
        })
    }

    /// The project's BFGS from each start g (n, 6), the starts in parallel on `threads` (None:
    /// all cores).
    #[pyo3(signature = (g, settings, bfgs, threads=None))]
    fn bfgs<'py>(
        &self,
        py: Python<'py>,
        g: PyReadonlyArrayDyn<'py, f64>,
        settings: &PyPlanSettings,
        bfgs: &PyBfgsSettings,
        threads: Option<usize>,
    ) -> PyResult<PyBfgsRuns> {
        let g = plans_in("g", &g)?;
        let (st, b) = (settings.core(), bfgs.core());
        let o = self.inner.clone();
        let one = |x: &G| o.bfgs(x, &st, &b);
        let runs = py.detach(|| {
            guard(|| {
                if g.len() == 1 {
                    g.iter().map(one).collect::<Result<Vec<_>, _>>()
                } else {
                    with_threads(threads, || g.par_iter().map(one).collect::<Result<Vec<_>, _>>())?
                }
            })
        })?;
        let int = |f: fn(&Run) -> usize| PyArray1::from_vec(py, runs.iter().map(|r| f(r) as i64).collect()).unbind();
        let real = |f: fn(&Run) -> f64| PyArray1::from_vec(py, runs.iter().map(f).collect()).unbind();
        let traj: Vec<f64> =
            runs.iter().flat_map(|r| r.trajectory.iter().flat_map(|(x, s, d)| x.iter().copied().chain([*s, *d]))).collect();
        Ok(PyBfgsRuns {
            g: rows(py, runs.iter().flat_map(|r| r.g).collect(), 6)?.unbind(),
            value: real(|r| r.value),
            score: real(|r| r.score),
            distance: real(|r| r.distance),
            iterations: int(|r| r.iterations),
            evaluations: int(|r| r.evaluations),
            success: PyArray1::from_vec(py, runs.iter().map(|r| r.success).collect()).unbind(),
            trajectory_lengths: int(|r| r.trajectory.len()),
            trajectories: rows(py, traj, 8)?.unbind(),
        })
    }
}

/// The network's pose features F (n, d) of plans g (n, 6) in `encoding` ("rpy", "quat", "6d")
/// and their Jacobians dF/dg (n, d, 6).
#[pyfunction]
fn features_of_rpy<'py>(py: Python<'py>, g: PyReadonlyArrayDyn<'py, f64>, encoding: &str) -> PyResult<(A2<'py>, A3<'py>)> {
    let g = plans_in("g", &g)?;
    let enc = Encoding::parse(encoding).map_err(to_py)?;
    let d = enc.dim();
    let (mut f, mut j) = (vec![0.0; g.len() * d], vec![0.0; g.len() * d * 6]);
    for ((x, f), j) in g.iter().zip(f.chunks_exact_mut(d)).zip(j.chunks_exact_mut(6 * d)) {
        core_features(x, enc, f, j);
    }
    Ok((rows(py, f, d)?, PyArray1::from_vec(py, j).reshape([g.len(), d, 6])?))
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyPoseHead>()?;
    m.add_class::<PyPlanObjective>()?;
    m.add_class::<PyPlanSettings>()?;
    m.add_class::<PyBfgsSettings>()?;
    m.add_class::<PyObjectiveTerms>()?;
    m.add_class::<PyBfgsRuns>()?;
    m.add_function(wrap_pyfunction!(features_of_rpy, m)?)?;
    Ok(())
}
