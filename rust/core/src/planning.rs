//! The planner's objective and its BFGS (paper IV.B), evaluated wholly in the core.
//!
//! A plan is g = (x, y, z, roll, pitch, yaw), the hand in the image's camera frame, and the
//! planner maximises f(g) = s(g) - alpha / (eps + d(g)) - workspace(g): s the network's score
//! through its pose stage ([`PoseHead`], the image's features folded in once), d the signed
//! hand-object distance ([`crate::distance`]; with a support plane, the smaller of it and the
//! hand's height above the plane, [`crate::observed::plane_distance`]), and a quadratic penalty once the palm leaves the
//! object's neighbourhood. Every term comes with its exact gradient in g. [`Objective::bfgs`]
//! minimises -f from one start; starts never share state, so a start's run is the same alone or
//! among many (run in parallel by the caller).

use crate::distance::hand_distance;
use crate::error::{Error, Result};
use crate::hand::PlacedBox;
use crate::math::pose_from_matrix;
use crate::object::ObjectShape;
use crate::observed::{plane_distance, Plane};
use rapier3d::glamx::DMat3;
use std::f64::consts::TAU;
use std::sync::Arc;

/// A plan: (x, y, z, roll, pitch, yaw) of the hand in the camera frame.
pub type G = [f64; 6];
type M3 = [[f64; 3]; 3];

/// The network's pose input: "rpy" (the paper's: position and the angles wrapped into
/// [0, 2 pi)), "quat" (position and the unit quaternion (w, x, y, z) with w >= 0) or "6d"
/// (position and the first two columns of the rotation).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Encoding {
    Rpy,
    Quat,
    SixD,
}

impl Encoding {
    pub fn parse(name: &str) -> Result<Self> {
        match name {
            "rpy" => Ok(Encoding::Rpy),
            "quat" => Ok(Encoding::Quat),
            "6d" => Ok(Encoding::SixD),
            _ => Err(Error::Invalid(format!("unknown pose encoding {name:?}; known: 6d, quat, rpy"))),
        }
    }

    /// Values of the pose features.
    pub fn dim(self) -> usize {
        match self {
            Encoding::Rpy => 6,
            Encoding::Quat => 7,
            Encoding::SixD => 9,
        }
    }
}

/// R = Rz(yaw) Ry(pitch) Rx(roll) (URDF's extrinsic x-y-z).
fn rpy_matrix(r: f64, p: f64, y: f64) -> M3 {
    let (sr, cr) = r.sin_cos();
    let (sp, cp) = p.sin_cos();
    let (sy, cy) = y.sin_cos();
    [
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ]
}

fn matmul(a: &M3, b: &M3) -> M3 {
    std::array::from_fn(|i| std::array::from_fn(|j| a[i][0] * b[0][j] + a[i][1] * b[1][j] + a[i][2] * b[2][j]))
}

fn mat_vec(a: &M3, v: [f64; 3]) -> [f64; 3] {
    std::array::from_fn(|i| a[i][0] * v[0] + a[i][1] * v[1] + a[i][2] * v[2])
}

/// a^T v
fn mat_t_vec(a: &M3, v: [f64; 3]) -> [f64; 3] {
    std::array::from_fn(|j| a[0][j] * v[0] + a[1][j] * v[1] + a[2][j] * v[2])
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

/// [e_k]x, the cross-product matrix of the k-th axis.
fn hat(k: usize) -> M3 {
    let mut m = [[0.0; 3]; 3];
    let (i, j) = [(2, 1), (0, 2), (1, 0)][k];
    m[i][j] = 1.0;
    m[j][i] = -1.0;
    m
}

/// E with the spatial angular velocity of R = Rz Ry Rx equal to E d(roll, pitch, yaw).
fn rpy_jacobian(p: f64, y: f64) -> M3 {
    let (sz, cz) = y.sin_cos();
    let (sy, cy) = p.sin_cos();
    [[cz * cy, -sz, 0.0], [sz * cy, cz, 0.0], [-sy, 0.0, 1.0]]
}

/// The angles of g wrapped into [0, 2 pi).
pub fn wrap(g: &G) -> G {
    std::array::from_fn(|k| if k < 3 { g[k] } else { g[k].rem_euclid(TAU) })
}

/// The network's pose features F of g in `enc` (`enc.dim()` values) and their Jacobian dF/dg
/// (row-major, dim x 6).
pub fn features_of_rpy(g: &G, enc: Encoding, f: &mut [f64], jac: &mut [f64]) {
    let d = enc.dim();
    debug_assert!(f.len() == d && jac.len() == 6 * d);
    jac.fill(0.0);
    for k in 0..3 {
        f[k] = g[k];
        jac[6 * k + k] = 1.0;
    }
    match enc {
        Encoding::Rpy => {
            for k in 3..6 {
                f[k] = g[k].rem_euclid(TAU);
                jac[6 * k + k] = 1.0;
            }
        }
        Encoding::Quat => {
            // q = qz(y) qy(p) qx(r) is linear in each angle's (cos, sin) of the half angle: its
            // derivative in an angle is q with that pair replaced by (-sin / 2, cos / 2)
            let cs: [(f64, f64); 3] = std::array::from_fn(|k| {
                let (s, c) = (0.5 * g[3 + k]).sin_cos();
                (c, s)
            });
            let q = |p: [(f64, f64); 3]| {
                let [(cr, sr), (cp, sp), (cy, sy)] = p;
                [cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy]
            };
            let value = q(cs);
            let sign = if value[0] < 0.0 { -1.0 } else { 1.0 }; // the hemisphere w >= 0: a jump at w = 0
            for i in 0..4 {
                f[3 + i] = sign * value[i];
            }
            for k in 0..3 {
                let mut moved = cs;
                moved[k] = (-0.5 * cs[k].1, 0.5 * cs[k].0);
                let rate = q(moved);
                for i in 0..4 {
                    jac[6 * (3 + i) + 3 + k] = sign * rate[i];
                }
            }
        }
        Encoding::SixD => {
            let (rx, ry, rz) = (rpy_matrix(g[3], 0.0, 0.0), rpy_matrix(0.0, g[4], 0.0), rpy_matrix(0.0, 0.0, g[5]));
            let r = matmul(&rz, &matmul(&ry, &rx));
            // dR/droll = R [e_x]x, dR/dpitch = Rz Ry [e_y]x Rx, dR/dyaw = [e_z]x R
            let rates = [matmul(&r, &hat(0)), matmul(&matmul(&rz, &ry), &matmul(&hat(1), &rx)), matmul(&hat(2), &r)];
            for col in 0..2 {
                for i in 0..3 {
                    let row = 3 + 3 * col + i;
                    f[row] = r[i][col];
                    for (k, dr) in rates.iter().enumerate() {
                        jac[6 * row + 3 + k] = dr[i][col];
                    }
                }
            }
        }
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    // four accumulators: independent sums the compiler can keep in one vector register
    let mut acc = [0.0f64; 4];
    let (ca, cb) = (a.chunks_exact(4), b.chunks_exact(4));
    let tail: f64 = ca.remainder().iter().zip(cb.remainder()).map(|(x, y)| x * y).sum();
    for (x, y) in ca.zip(cb) {
        for k in 0..4 {
            acc[k] += x[k] * y[k];
        }
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}

/// An activation of the network's fully connected stage.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Activation {
    Relu,
    Elu {
        alpha: f64,
    },
    /// torch's: log(1 + exp(beta x)) / beta, linear where beta x > threshold.
    Softplus {
        beta: f64,
        threshold: f64,
    },
}

impl Activation {
    fn value(self, x: f64) -> f64 {
        match self {
            Activation::Relu => x.max(0.0),
            Activation::Elu { alpha } => {
                if x > 0.0 {
                    x
                } else {
                    alpha * x.exp_m1()
                }
            }
            Activation::Softplus { beta, threshold } => {
                if x * beta > threshold {
                    x
                } else {
                    (beta * x).exp().ln_1p() / beta
                }
            }
        }
    }

    fn slope(self, x: f64) -> f64 {
        match self {
            Activation::Relu => {
                if x > 0.0 {
                    1.0
                } else {
                    0.0
                }
            }
            Activation::Elu { alpha } => {
                if x > 0.0 {
                    1.0
                } else {
                    alpha * x.exp()
                }
            }
            Activation::Softplus { beta, threshold } => {
                if x * beta > threshold {
                    1.0
                } else {
                    1.0 / (1.0 + (-beta * x).exp())
                }
            }
        }
    }
}

/// A layer of the network's fully connected stage after its first.
#[derive(Clone, Debug, PartialEq)]
pub enum Layer {
    /// y = W x + b, W row-major (outputs x inputs).
    Linear {
        weight: Vec<f64>,
        bias: Vec<f64>,
    },
    Activation(Activation),
}

/// The network's pose stage for one image: the score and its gradient in the pose features.
/// The first fully connected layer acts on [image features, pose]; its image part plus bias (h0)
/// is constant per image, so an evaluation multiplies only its pose columns (w0) by the pose
/// normalised as the network does, (F - offset) / scale. The last layer has one output.
#[derive(Clone, Debug)]
pub struct PoseHead {
    h0: Vec<f64>,
    w0: Vec<f64>,
    offset: Vec<f64>,
    scale: Vec<f64>,
    stages: Vec<Stage>,
}

/// A layer as the head evaluates it: a linear layer's weight transposed (inputs x outputs), so
/// that an input a ReLU switched off (most of them, in a trained network) is skipped both ways.
#[derive(Clone, Debug)]
enum Stage {
    Linear { wt: Vec<f64>, bias: Vec<f64>, after_relu: bool },
    Activation(Activation),
}

impl PoseHead {
    /// Checks the shapes: w0 is (len h0) x (len offset), each linear layer's weight is
    /// (len bias) x (the width before it), and the last width is 1.
    pub fn new(h0: Vec<f64>, w0: Vec<f64>, offset: Vec<f64>, scale: Vec<f64>, layers: Vec<Layer>) -> Result<Self> {
        let d = offset.len();
        if d == 0 || h0.is_empty() || scale.len() != d || w0.len() != h0.len() * d {
            return Err(Error::Invalid(format!(
                "pose head: w0 has {} values for {} outputs and {} pose features ({} scales)",
                w0.len(),
                h0.len(),
                d,
                scale.len()
            )));
        }
        if scale.iter().any(|s| !s.is_finite() || *s == 0.0) {
            return Err(Error::Invalid("pose head: the pose scales must be finite and non-zero".into()));
        }
        let mut width = h0.len();
        let mut all = h0.iter().chain(&w0).chain(&offset).all(|x| x.is_finite());
        let mut stages: Vec<Stage> = Vec::with_capacity(layers.len());
        for (i, layer) in layers.into_iter().enumerate() {
            stages.push(match layer {
                Layer::Linear { weight, bias } => {
                    let rows = bias.len();
                    if rows == 0 || weight.len() != rows * width {
                        return Err(Error::Invalid(format!(
                            "pose head: layer {i} has {} weights for {rows} outputs of {width} inputs",
                            weight.len()
                        )));
                    }
                    all &= weight.iter().chain(&bias).all(|x| x.is_finite());
                    let wt = (0..width * rows).map(|k| weight[(k % rows) * width + k / rows]).collect();
                    let after_relu = matches!(stages.last(), Some(Stage::Activation(Activation::Relu)));
                    width = rows;
                    Stage::Linear { wt, bias, after_relu }
                }
                Layer::Activation(a) => Stage::Activation(a),
            });
        }
        if width != 1 {
            return Err(Error::Invalid(format!("pose head: the last layer must have one output, got {width}")));
        }
        if !all {
            return Err(Error::Invalid("pose head: weights must be finite".into()));
        }
        Ok(PoseHead { h0, w0, offset, scale, stages })
    }

    /// Pose features the head takes.
    pub fn dim(&self) -> usize {
        self.offset.len()
    }

    /// The score at pose features `f`, and with `grad` (len dim) its gradient in them.
    pub fn score(&self, f: &[f64], grad: Option<&mut [f64]>) -> f64 {
        let d = self.dim();
        let x: Vec<f64> = (0..d).map(|k| (f[k] - self.offset[k]) / self.scale[k]).collect();
        let mut h: Vec<f64> = self.h0.iter().zip(self.w0.chunks_exact(d)).map(|(h0, w)| h0 + dot(w, &x)).collect();
        let mut inputs: Vec<Vec<f64>> = Vec::with_capacity(self.stages.len());
        for stage in &self.stages {
            let next = match stage {
                Stage::Linear { wt, bias, .. } => {
                    let mut out = bias.clone();
                    for (&x, w) in h.iter().zip(wt.chunks_exact(bias.len())) {
                        if x != 0.0 {
                            out.iter_mut().zip(w).for_each(|(o, w)| *o += x * w);
                        }
                    }
                    out
                }
                Stage::Activation(a) => h.iter().map(|&v| a.value(v)).collect(),
            };
            inputs.push(std::mem::replace(&mut h, next));
        }
        let s = h[0];
        let Some(grad) = grad else { return s };
        let mut gh = vec![1.0];
        for (stage, input) in self.stages.iter().zip(&inputs).rev() {
            match stage {
                Stage::Linear { wt, bias, after_relu } => {
                    // behind a ReLU, a zero input had a zero slope: its gradient is not needed
                    gh = input
                        .iter()
                        .zip(wt.chunks_exact(bias.len()))
                        .map(|(&x, w)| if *after_relu && x == 0.0 { 0.0 } else { dot(w, &gh) })
                        .collect();
                }
                Stage::Activation(a) => gh.iter_mut().zip(input).for_each(|(g, &v)| *g *= a.slope(v)),
            }
        }
        grad.fill(0.0);
        for (r, w) in self.w0.chunks_exact(d).enumerate() {
            if gh[r] != 0.0 {
                grad.iter_mut().zip(w).for_each(|(g, w)| *g += gh[r] * w);
            }
        }
        grad.iter_mut().zip(&self.scale).for_each(|(g, s)| *g /= s);
        s
    }
}

/// The objective's settings that may change between calls (the planner's configuration).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Settings {
    /// The barrier's weight (m) and offset (m): alpha / (eps + d).
    pub alpha: f64,
    pub eps: f64,
    /// Without it, d is not computed (NaN) and the objective has no collision term.
    pub barrier: bool,
    /// The workspace penalty per m^2 beyond the radius.
    pub workspace_weight: f64,
    /// Score by log sigmoid(head output) instead of the head output.
    pub log_prob: bool,
    /// With either non-zero, the score is the mean over the pose and its 12 neighbours
    /// +- these along each coordinate of g (a score that prefers margins).
    pub margin_translation: f64,
    pub margin_rotation: f64,
}

impl Settings {
    pub fn check(&self) -> Result<()> {
        let ok = self.alpha >= 0.0
            && self.eps > 0.0
            && self.workspace_weight >= 0.0
            && self.margin_translation >= 0.0
            && self.margin_rotation >= 0.0
            && [self.alpha, self.eps, self.workspace_weight, self.margin_translation, self.margin_rotation].iter().all(|x| x.is_finite());
        if ok {
            Ok(())
        } else {
            Err(Error::Invalid(format!(
                "objective settings out of range (need alpha >= 0, eps > 0, weights and margins >= 0, finite): {self:?}"
            )))
        }
    }
}

/// One evaluation: the minimised value -f and its gradient, and each term with its gradient.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Terms {
    pub value: f64,
    pub grad: G,
    pub score: f64,
    pub score_grad: G,
    /// NaN without the barrier.
    pub distance: f64,
    pub distance_grad: G,
    pub workspace: f64,
    pub workspace_grad: G,
}

/// The planner's objective for one image of one object.
#[derive(Clone)]
pub struct Objective {
    pub head: Arc<PoseHead>,
    pub encoding: Encoding,
    /// The camera frame in the object frame: rotation and translation.
    pub rotation: M3,
    pub translation: [f64; 3],
    /// Beyond this distance (m) of the palm from the object's origin the workspace penalty grows.
    pub workspace_radius: f64,
    pub object: Arc<ObjectShape>,
    /// The open hand's shapes.
    pub boxes: Vec<PlacedBox>,
    /// A support plane (object frame) the hand must stay above: d is then the smaller of the
    /// object's distance and the hand's height above it.
    pub plane: Option<Plane>,
}

impl Objective {
    /// `camera_in_object`: a row-major 4x4 rigid transform.
    pub fn new(
        head: Arc<PoseHead>,
        encoding: Encoding,
        camera_in_object: &[f64; 16],
        workspace_radius: f64,
        object: Arc<ObjectShape>,
        boxes: Vec<PlacedBox>,
    ) -> Result<Self> {
        crate::math::pose_from_rows(camera_in_object)?; // a rigid transform, or an error that says why
        if head.dim() != encoding.dim() {
            return Err(Error::Invalid(format!(
                "the head takes {} pose features, the {encoding:?} encoding has {}",
                head.dim(),
                encoding.dim()
            )));
        }
        if !(workspace_radius.is_finite() && workspace_radius > 0.0) {
            return Err(Error::Invalid(format!("workspace radius must be positive, got {workspace_radius}")));
        }
        let m = |i: usize, j: usize| camera_in_object[4 * i + j];
        Ok(Objective {
            head,
            encoding,
            rotation: std::array::from_fn(|i| std::array::from_fn(|j| m(i, j))),
            translation: [m(0, 3), m(1, 3), m(2, 3)],
            workspace_radius,
            object,
            boxes,
            plane: None,
        })
    }

    /// The same objective with a support plane in the object frame (see [`Objective::plane`]).
    pub fn with_plane(self, plane: Plane) -> Self {
        Objective { plane: Some(plane), ..self }
    }

    /// The head's score at g, or log sigmoid of it, with its gradient in g.
    fn plain_score(&self, g: &G, log_prob: bool) -> (f64, G) {
        let d = self.encoding.dim();
        let (mut f, mut jac, mut gf) = ([0.0; 9], [0.0; 54], [0.0; 9]);
        features_of_rpy(g, self.encoding, &mut f[..d], &mut jac[..6 * d]);
        let s = self.head.score(&f[..d], Some(&mut gf[..d]));
        let mut gs: G = std::array::from_fn(|k| (0..d).map(|i| gf[i] * jac[6 * i + k]).sum());
        if !log_prob {
            return (s, gs);
        }
        // log sigmoid(s) = -log(1 + exp(-s)), its slope sigmoid(-s)
        let slope = 0.5 * (1.0 - (0.5 * s).tanh());
        gs.iter_mut().for_each(|x| *x *= slope);
        (-((-s).max(0.0) + (-s.abs()).exp().ln_1p()), gs)
    }

    /// The objective's score at g with its gradient: the plain score, or its mean over the
    /// margin neighbours.
    pub fn score(&self, g: &G, st: &Settings) -> (f64, G) {
        if st.margin_translation == 0.0 && st.margin_rotation == 0.0 {
            return self.plain_score(g, st.log_prob);
        }
        let (mut s, mut gs) = self.plain_score(g, st.log_prob);
        for sign in [1.0, -1.0] {
            for k in 0..6 {
                let mut x = *g;
                x[k] += sign * if k < 3 { st.margin_translation } else { st.margin_rotation };
                let (sk, gk) = self.plain_score(&x, st.log_prob);
                s += sk;
                gs.iter_mut().zip(gk).for_each(|(a, b)| *a += b);
            }
        }
        (s / 13.0, gs.map(|x| x / 13.0))
    }

    /// The hand pose of g in the object frame: rotation and translation.
    pub fn pose(&self, g: &G) -> (M3, [f64; 3]) {
        let r = matmul(&self.rotation, &rpy_matrix(g[3], g[4], g[5]));
        let t = mat_vec(&self.rotation, [g[0], g[1], g[2]]);
        (r, std::array::from_fn(|i| t[i] + self.translation[i]))
    }

    /// The signed hand-object distance at g and its gradient in g. The core's gradient is a
    /// twist (v, w) in the object frame; with the camera rotation Rc, a translation of g moves
    /// the hand by Rc dt, and angle rates turn it by w = Rc E drpy about its origin t, which
    /// moves the origin by -w x t: dd = v.(Rc dt) + (gw + v x t).(Rc E drpy).
    pub fn distance(&self, g: &G) -> (f64, G) {
        let (r, t) = self.pose(g);
        let rot = DMat3::from_cols_array(&[r[0][0], r[1][0], r[2][0], r[0][1], r[1][1], r[2][1], r[0][2], r[1][2], r[2][2]]);
        let pose = pose_from_matrix(&rot, t);
        let h = hand_distance(&self.object, &pose, &self.boxes);
        let (mut d, mut twist) = (h.distance as f64, h.gradient.map(|x| x as f64));
        if let Some(plane) = &self.plane {
            let (dp, gp, _) = plane_distance(plane, &pose, &self.boxes);
            if dp < d {
                (d, twist) = (dp, gp);
            }
        }
        let (gv, gw) = ([twist[0], twist[1], twist[2]], [twist[3], twist[4], twist[5]]);
        let e = matmul(&self.rotation, &rpy_jacobian(g[4], g[5]));
        let tv = cross(gv, t);
        let (a, b) = (mat_t_vec(&self.rotation, gv), mat_t_vec(&e, [gw[0] + tv[0], gw[1] + tv[1], gw[2] + tv[2]]));
        (d, [a[0], a[1], a[2], b[0], b[1], b[2]])
    }

    /// The workspace penalty w max(0, |p| - R)^2 at g, p the palm origin in the object frame,
    /// and its gradient in g.
    pub fn workspace(&self, g: &G, weight: f64) -> (f64, G) {
        let (_, p) = self.pose(g);
        let r = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
        let excess = (r - self.workspace_radius).max(0.0);
        let scale = 2.0 * weight * excess / r.max(1e-12);
        let a = mat_t_vec(&self.rotation, p);
        (weight * excess * excess, [scale * a[0], scale * a[1], scale * a[2], 0.0, 0.0, 0.0])
    }

    /// The objective at g: -f, -grad f, and the terms. `score` replaces the head's score and
    /// its gradient (a score computed elsewhere, such as by the whole network).
    pub fn evaluate(&self, g: &G, st: &Settings, score: Option<(f64, G)>) -> Terms {
        let (s, gs) = score.unwrap_or_else(|| self.score(g, st));
        let (w, gw) = self.workspace(g, st.workspace_weight);
        let mut f = s - w;
        let mut gf: G = std::array::from_fn(|k| gs[k] - gw[k]);
        let (mut d, mut gd) = (f64::NAN, [0.0; 6]);
        if st.barrier {
            (d, gd) = self.distance(g);
            // inside the object (d < -eps) the barrier is capped, not flipped
            let den = (st.eps + d).max(1e-12);
            f -= st.alpha / den;
            let k = st.alpha / (den * den);
            gf.iter_mut().zip(gd).for_each(|(a, b)| *a += k * b);
        }
        Terms {
            value: -f,
            grad: gf.map(|x| -x),
            score: s,
            score_grad: gs,
            distance: d,
            distance_grad: gd,
            workspace: w,
            workspace_grad: gw,
        }
    }

    /// Minimises -f from g0 by BFGS (see [`Bfgs`]).
    pub fn bfgs(&self, g0: &G, st: &Settings, b: &Bfgs) -> Result<Run> {
        if !g0.iter().all(|x| x.is_finite()) {
            return Err(Error::Invalid(format!("start must be finite, got {g0:?}")));
        }
        let mut at = self.evaluate(g0, st, None);
        let mut g = *g0;
        let mut h = b.inverse_hessian0();
        let mut run = Run { trajectory: vec![(wrap(&g), at.score, at.distance)], evaluations: 1, ..Run::default() };
        for _ in 0..b.max_iter {
            if norm(&at.grad) < b.gtol {
                run.success = true;
                break;
            }
            // the quasi-Newton direction; at a kink it may not descend: restart from the scaled gradient
            let mut p = neg_mat_vec(&h, &at.grad);
            let mut slope = dot6(&at.grad, &p);
            if slope >= 0.0 {
                h = b.inverse_hessian0();
                p = neg_mat_vec(&h, &at.grad);
                slope = dot6(&at.grad, &p);
            }
            let Some((x, next)) = self.line_search(&g, &at, &p, slope, st, b, &mut run.evaluations) else {
                run.success = true; // no step improves: stationary up to rounding
                break;
            };
            let s: G = std::array::from_fn(|k| x[k] - g[k]);
            let y: G = std::array::from_fn(|k| next.grad[k] - at.grad[k]);
            let ys = dot6(&y, &s);
            if ys > 1e-12 {
                // curvature condition: the update keeps H positive definite
                h = bfgs_update(&h, &s, &y, 1.0 / ys);
            }
            run.trajectory.push((wrap(&x), next.score, next.distance));
            let small = at.value - next.value < b.ftol * (1.0 + at.value.abs());
            (g, at) = (x, next);
            run.iterations += 1;
            if small {
                run.success = true;
                break;
            }
        }
        (run.g, run.value, run.score, run.distance) = (g, at.value, at.score, at.distance);
        Ok(run)
    }

    /// Backtracking (Armijo) along p from a first trial point at most max_step away (the
    /// barrier's curvature near contact can make the quasi-Newton step far too long); None when
    /// 30 halvings find no decrease.
    #[allow(clippy::too_many_arguments)]
    fn line_search(&self, g: &G, at: &Terms, p: &G, slope: f64, st: &Settings, b: &Bfgs, evaluations: &mut usize) -> Option<(G, Terms)> {
        let nt = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
        let nr = (p[3] * p[3] + p[4] * p[4] + p[5] * p[5]).sqrt();
        let mut step = 1.0f64.min((b.max_step_translation / nt.max(1e-300)).min(b.max_step_rotation / nr.max(1e-300)));
        for _ in 0..30 {
            let x: G = std::array::from_fn(|k| g[k] + step * p[k]);
            let t = self.evaluate(&x, st, None);
            *evaluations += 1;
            if t.value <= at.value + 1e-4 * step * slope {
                return Some((x, t));
            }
            step *= 0.5;
        }
        None
    }
}

fn norm(v: &G) -> f64 {
    dot6(v, v).sqrt()
}

fn dot6(a: &G, b: &G) -> f64 {
    (0..6).map(|k| a[k] * b[k]).sum()
}

fn neg_mat_vec(h: &[G; 6], v: &G) -> G {
    std::array::from_fn(|i| -dot6(&h[i], v))
}

/// H' = V H V^T + rho s s^T with V = I - rho s y^T.
fn bfgs_update(h: &[G; 6], s: &G, y: &G, rho: f64) -> [G; 6] {
    let v: [G; 6] = std::array::from_fn(|i| std::array::from_fn(|j| f64::from(i == j) - rho * s[i] * y[j]));
    let vh: [G; 6] = std::array::from_fn(|i| std::array::from_fn(|j| (0..6).map(|k| v[i][k] * h[k][j]).sum()));
    std::array::from_fn(|i| std::array::from_fn(|j| (0..6).map(|k| vh[i][k] * v[j][k]).sum::<f64>() + rho * s[i] * s[j]))
}

/// The project's BFGS: the BFGS update of the inverse Hessian from a diagonal start (translation
/// and rotation differ in units), a backtracking line search from a capped first step, a restart
/// from the scaled gradient where the direction does not descend. Stops at gtol, when an
/// iteration improves -f by less than ftol (1 + |f|), when no step improves it, or at max_iter.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bfgs {
    pub max_iter: usize,
    pub gtol: f64,
    pub ftol: f64,
    /// Longest first trial step, translation (m) and rotation (rad).
    pub max_step_translation: f64,
    pub max_step_rotation: f64,
    /// The initial inverse Hessian's diagonal for translation (m^2) and rotation (rad^2) per unit objective.
    pub step_translation: f64,
    pub step_rotation: f64,
}

impl Bfgs {
    fn inverse_hessian0(&self) -> [G; 6] {
        std::array::from_fn(|i| {
            std::array::from_fn(|j| {
                if i != j {
                    0.0
                } else if i < 3 {
                    self.step_translation
                } else {
                    self.step_rotation
                }
            })
        })
    }

    pub fn check(&self) -> Result<()> {
        let v = [self.gtol, self.ftol, self.max_step_translation, self.max_step_rotation, self.step_translation, self.step_rotation];
        if v.iter().all(|x| x.is_finite() && *x >= 0.0)
            && self.max_step_translation > 0.0
            && self.max_step_rotation > 0.0
            && self.step_translation > 0.0
            && self.step_rotation > 0.0
        {
            Ok(())
        } else {
            Err(Error::Invalid(format!("BFGS settings out of range (tolerances >= 0, steps > 0): {self:?}")))
        }
    }
}

/// One BFGS run: the final g (unwrapped), -f, score and distance there, the counts, and each
/// iterate's (wrapped g, score, distance), the start first.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Run {
    pub g: G,
    pub value: f64,
    pub score: f64,
    pub distance: f64,
    pub iterations: usize,
    pub evaluations: usize,
    pub success: bool,
    pub trajectory: Vec<(G, f64, f64)>,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hand::HandModel;
    use crate::rng::Rng;

    fn random_head(rng: &mut Rng, d: usize, widths: &[usize], act: Activation) -> PoseHead {
        let mut r = |n: usize| -> Vec<f64> { (0..n).map(|_| rng.range(-1.0, 1.0)).collect() };
        let h0 = r(widths[0]);
        let w0 = r(widths[0] * d);
        let offset = r(d);
        let scale: Vec<f64> = r(d).iter().map(|x| 0.5 + x.abs()).collect();
        let mut layers = vec![];
        for k in 1..widths.len() {
            layers.push(Layer::Activation(act));
            layers.push(Layer::Linear { weight: r(widths[k] * widths[k - 1]), bias: r(widths[k]) });
        }
        layers.push(Layer::Activation(act));
        layers.push(Layer::Linear { weight: r(*widths.last().unwrap()), bias: r(1) });
        PoseHead::new(h0, w0, offset, scale, layers).unwrap()
    }

    fn central(f: impl Fn(&G) -> f64, g: &G, k: usize, h: f64) -> f64 {
        let (mut a, mut b) = (*g, *g);
        a[k] += h;
        b[k] -= h;
        (f(&a) - f(&b)) / (2.0 * h)
    }

    #[test]
    fn features_jacobian_matches_finite_differences() {
        let mut rng = Rng::for_item(5, 0, 0);
        for enc in [Encoding::Rpy, Encoding::Quat, Encoding::SixD] {
            let d = enc.dim();
            for _ in 0..20 {
                let g: G = std::array::from_fn(|k| if k < 3 { rng.range(-0.2, 0.2) } else { rng.range(0.1, 6.1) });
                let (mut f, mut jac) = (vec![0.0; d], vec![0.0; 6 * d]);
                features_of_rpy(&g, enc, &mut f, &mut jac);
                for i in 0..d {
                    for k in 0..6 {
                        let fd = central(
                            |x| {
                                let (mut f, mut j) = (vec![0.0; d], vec![0.0; 6 * d]);
                                features_of_rpy(x, enc, &mut f, &mut j);
                                f[i]
                            },
                            &g,
                            k,
                            1e-6,
                        );
                        assert!((fd - jac[6 * i + k]).abs() < 1e-6, "{enc:?} F{i} g{k}: fd {fd} vs {}", jac[6 * i + k]);
                    }
                }
            }
        }
    }

    #[test]
    fn head_gradient_matches_finite_differences() {
        let mut rng = Rng::for_item(6, 0, 0);
        // ReLU too, away from its kinks: the inputs it switches off are skipped both ways
        for act in [Activation::Relu, Activation::Elu { alpha: 1.0 }, Activation::Softplus { beta: 1.0, threshold: 20.0 }] {
            let head = random_head(&mut rng, 7, &[40, 12], act);
            let f: Vec<f64> = (0..7).map(|_| rng.range(-1.0, 1.0)).collect();
            let mut grad = vec![0.0; 7];
            head.score(&f, Some(&mut grad));
            for k in 0..7 {
                let at = |h: f64| {
                    let mut x = f.clone();
                    x[k] += h;
                    head.score(&x, None)
                };
                let fd = (at(1e-6) - at(-1e-6)) / 2e-6;
                assert!((fd - grad[k]).abs() < 1e-6 * (1.0 + fd.abs()), "{act:?} {k}: fd {fd} vs {}", grad[k]);
            }
        }
    }

    #[test]
    fn head_rejects_mismatched_shapes() {
        let bad = PoseHead::new(vec![0.0; 3], vec![0.0; 5], vec![0.0; 2], vec![1.0; 2], vec![]);
        assert!(bad.is_err());
        let wide = PoseHead::new(vec![0.0; 3], vec![0.0; 6], vec![0.0; 2], vec![1.0; 2], vec![]);
        assert!(wide.is_err(), "three outputs where one is needed");
        let empty = vec![Layer::Linear { weight: vec![], bias: vec![] }, Layer::Linear { weight: vec![], bias: vec![0.0] }];
        assert!(PoseHead::new(vec![0.0; 3], vec![0.0; 6], vec![0.0; 2], vec![1.0; 2], empty).is_err(), "a layer of no outputs");
    }

    fn objective(rng: &mut Rng) -> Objective {
        let head = Arc::new(random_head(rng, 7, &[30, 10], Activation::Softplus { beta: 1.0, threshold: 20.0 }));
        let (v, f) = ObjectShape::box_mesh([0.06, 0.08, 0.1]);
        let obj = Arc::new(ObjectShape::new(&v, &f).unwrap());
        // the camera 0.5 m above the object, looking down: x flipped, z flipped
        let c = [1.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.5, 0.0, 0.0, 0.0, 1.0];
        Objective::new(head, Encoding::Quat, &c, 0.3, obj, HandModel::default().open_boxes().to_vec()).unwrap()
    }

    fn settings() -> Settings {
        Settings {
            alpha: 2e-3,
            eps: 1e-5,
            barrier: true,
            workspace_weight: 1e4,
            log_prob: false,
            margin_translation: 0.0,
            margin_rotation: 0.0,
        }
    }

    #[test]
    fn objective_gradient_matches_finite_differences() {
        let mut rng = Rng::for_item(7, 0, 0);
        let o = objective(&mut rng);
        // a hand above the box, clear of it, and one far out in the workspace penalty
        for (g, st) in [
            ([0.01, -0.02, 0.25, 3.1, 0.2, 1.0], settings()),
            ([0.3, 0.2, 0.1, 0.5, 2.0, 4.0], Settings { log_prob: true, margin_translation: 0.005, margin_rotation: 0.05, ..settings() }),
        ] {
            let t = o.evaluate(&g, &st, None);
            assert!(t.distance > 0.0, "{}", t.distance);
            for k in 0..6 {
                let fd = central(|x| o.evaluate(x, &st, None).value, &g, k, 1e-6);
                assert!((fd - t.grad[k]).abs() < 2e-3 * (1.0 + fd.abs()), "g{k}: fd {fd} vs {}", t.grad[k]);
            }
        }
    }

    #[test]
    fn a_support_plane_bounds_the_distance_with_an_exact_gradient() {
        let mut rng = Rng::for_item(7, 0, 0);
        let free = objective(&mut rng);
        // the table under the box (its bottom face at z = -0.05 in the object frame)
        let o = free.clone().with_plane(Plane::new([0.0, 0.0, 1.0], 0.05).unwrap());
        // beside the box, low: the table is nearer than the box
        let g = [0.16, 0.01, 0.5, 0.4, 1.2, 0.3];
        let (d_free, _) = free.distance(&g);
        let (d, grad) = o.distance(&g);
        assert!(d < d_free, "the plane is nearer: {d} vs {d_free}");
        for (k, gk) in grad.iter().enumerate() {
            // the hand's pose is f32 in the core: steps of 1e-4 keep its rounding near 2e-4
            let fd = central(|x| o.distance(x).0, &g, k, 1e-4);
            assert!((fd - gk).abs() < 2e-3 * (1.0 + fd.abs()), "g{k}: fd {fd} vs {gk}");
        }
        // above the box, far from the table: the plane changes nothing
        let up = [0.01, -0.02, 0.25, 3.1, 0.2, 1.0];
        assert_eq!(o.distance(&up), free.distance(&up));
    }

    #[test]
    fn bfgs_descends_and_a_start_is_its_own() {
        let mut rng = Rng::for_item(8, 0, 0);
        let o = objective(&mut rng);
        let b = Bfgs {
            max_iter: 50,
            gtol: 1e-4,
            ftol: 1e-7,
            max_step_translation: 0.01,
            max_step_rotation: 0.2,
            step_translation: 1e-5,
            step_rotation: 1e-3,
        };
        let g0 = [0.01, -0.02, 0.25, 3.1, 0.2, 1.0];
        let run = o.bfgs(&g0, &settings(), &b).unwrap();
        assert!(run.value < o.evaluate(&g0, &settings(), None).value);
        assert!(run.iterations >= 1 && run.trajectory.len() == run.iterations + 1);
        assert!(run.distance > 0.0, "the barrier keeps the hand clear: {}", run.distance);
        assert_eq!(run, o.bfgs(&g0, &settings(), &b).unwrap(), "deterministic");
        assert!(o.bfgs(&[f64::NAN; 6], &settings(), &b).is_err());
    }
}
