//! A hand: its description (a URDF and an actuation file, docs/hands.md), forward kinematics,
//! and the collision boxes at a configuration.
//!
//! Hand frame (docs/hands.md): +z the approach direction; the actuation file places it in the palm
//! link. Each finger has one actuator command g in [0, command_max]; the joint positions an
//! unobstructed finger reaches at g are its coupling curves, and its rule says how contacts
//! change them (`sim::fingers`).

pub mod actuation;
pub mod bounds;
mod conventions;
pub mod pad;
pub mod plausibility;

pub use actuation::{ContactParams, Curve, GripForce, HandParams, Rule, StopRule};

use crate::error::{Error, Result};
use crate::math::interp;
use crate::urdf::{JointKind, Round, Urdf};
use actuation::HandFile;
use rapier3d::glamx::DVec3;
use rapier3d::math::{Pose, Rotation, Vector};
use rapier3d::parry::shape::{Ball, Cuboid, Cylinder, Shape};

/// A shipped hand, embedded so that it works from any install: its name, its URDF and
/// actuation-file texts, and the bytes of each collision mesh its URDF names.
#[derive(Clone, Copy, Debug)]
pub struct ShippedHand {
    pub name: &'static str,
    pub urdf: &'static str,
    pub actuation: &'static str,
    /// (filename as the URDF writes it, the file's bytes) for each `<mesh>`.
    pub meshes: &'static [(&'static str, &'static [u8])],
}

/// A `ShippedHand` from its name: `fixtures/hand/NAME.urdf` and `NAME.hand.json`, and each mesh
/// given as (filename as the URDF writes it, path under `fixtures/hand/`).
macro_rules! shipped {
    ($name:literal $(, $file:literal => $path:literal)*) => {
        ShippedHand {
            name: $name,
            urdf: include_str!(concat!("../../../../fixtures/hand/", $name, ".urdf")),
            actuation: include_str!(concat!("../../../../fixtures/hand/", $name, ".hand.json")),
            meshes: &[$(($file, include_bytes!(concat!("../../../../fixtures/hand/", $path)))),*],
        }
    };
}

/// The shipped hands, the default (the paper's) first. The Franka hand and the Allegro are their
/// vendors' URDFs, unedited (fixtures/hand/LICENSES.md).
pub const SHIPPED: [ShippedHand; 5] = [
    shipped!("robotiq_3f"),
    shipped!("robotiq_2f85"),
    shipped!("barrett_bh8_282"),
    shipped!(
        "franka_hand",
        "package://example-robot-data/robots/panda_description/meshes/collision/hand.stl" => "meshes/franka_hand/hand.stl"
    ),
    shipped!("allegro_right_hand"),
];

/// The shipped hand called `name` (`SHIPPED`), or an error that lists them.
pub fn shipped_hand(name: &str) -> Result<&'static ShippedHand> {
    SHIPPED.iter().find(|s| s.name == name).ok_or_else(|| {
        let names: Vec<&str> = SHIPPED.iter().map(|s| s.name).collect();
        Error::Hand(format!("no shipped hand called {name:?}; the shipped hands are {names:?}"))
    })
}

/// A finger resolved against the URDF.
#[derive(Clone, Debug, PartialEq)]
pub struct Finger {
    pub name: String,
    /// Its joints, from the palm outward (indices into the URDF joints).
    pub joints: Vec<usize>,
    /// The phalanx each joint moves (its child link).
    pub links: Vec<usize>,
    /// Whether each joint is prismatic (its curve in m) rather than revolute (in deg).
    pub prismatic: Vec<bool>,
    /// One curve per joint, in the controller's units.
    pub coupling: Vec<Curve>,
    pub rule: Rule,
    /// What stops it before `command_max`.
    pub stop: StopRule,
    /// Its pad, on its last phalanx (`pad`).
    pub pad: pad::Pad,
}

impl Finger {
    /// A controller value (deg or m) as a joint position (rad or m).
    pub fn to_joint(&self, k: usize, value: f64) -> f64 {
        if self.prismatic[k] {
            value
        } else {
            value.to_radians()
        }
    }

    /// A joint position (rad or m) as a controller value (deg or m).
    pub fn from_joint(&self, k: usize, q: f64) -> f64 {
        if self.prismatic[k] {
            q
        } else {
            q.to_degrees()
        }
    }
}

/// A collision shape placed in some frame (the hand frame, unless said otherwise): a box, or a
/// cylinder or sphere (`round`) with the box that bounds it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlacedBox {
    /// Index of the URDF link the shape belongs to.
    pub link: usize,
    pub pose: Pose,
    /// The box, or the round shape's bounding box.
    pub cuboid: Cuboid,
    pub round: Option<Round>,
}

impl PlacedBox {
    /// `f` of the shape as parry's (the box itself, or the cylinder or ball).
    pub fn with_shape<R>(&self, f: impl FnOnce(&dyn Shape) -> R) -> R {
        match self.round {
            None => f(&self.cuboid),
            Some(Round::Cylinder { radius, half_length }) => f(&Cylinder::new(half_length, radius)),
            Some(Round::Sphere { radius }) => f(&Ball::new(radius)),
            Some(Round::Convex(p)) => f(&p.poly),
        }
    }
}

/// The hand: description plus derived structure.
#[derive(Clone, Debug)]
pub struct HandModel {
    pub urdf: Urdf,
    pub params: HandParams,
    pub palm: usize,
    /// The palm link's pose in the hand frame.
    pub palm_pose: Pose,
    pub fingers: Vec<Finger>,
    /// Joints held at the posture value times their factor during a grasp.
    pub posture: Vec<(usize, f64)>,
    /// The posture's name (e.g. "scissor", "spread") and its default value.
    pub posture_name: String,
    pub posture_default: f64,
    /// The description's texts, as given (for records and hashes).
    pub urdf_text: String,
    pub actuation_text: String,
    /// Written coupling curves that differ from what their joints' URDF `<mimic>`s give
    /// (`grasp6d hands` warns of each).
    pub mimic_mismatches: Vec<String>,
    /// For each link, the joint whose child it is (None for the palm).
    parent_joint: Vec<Option<usize>>,
    /// Links in an order where parents come before children.
    order: Vec<usize>,
    open: Vec<PlacedBox>,
    closed: Vec<PlacedBox>,
    radius: f32,
}

/// The palm link's pose in the hand frame, from the hand frame's placement in the palm link.
fn palm_pose(p: &actuation::PalmFile) -> Result<Pose> {
    let o = p.origin.unwrap_or([0.0; 3]);
    let z = DVec3::from_array(p.approach.unwrap_or([0.0, 0.0, 1.0]));
    let x0 = DVec3::from_array(p.x_axis.unwrap_or([1.0, 0.0, 0.0]));
    if !(o.iter().all(|v| v.is_finite()) && z.is_finite() && x0.is_finite() && z.length() > 1e-9) {
        return Err(Error::Hand("palm: origin, approach and x_axis must be finite, the approach non-zero".into()));
    }
    let z = z.normalize();
    let x = x0 - z * x0.dot(z);
    if x.length() < 1e-6 {
        return Err(Error::Hand("palm: x_axis must not be parallel to the approach".into()));
    }
    if o == [0.0; 3] && z == DVec3::Z && x.normalize() == DVec3::X {
        return Ok(Pose::IDENTITY);
    }
    let x = x.normalize();
    let y = z.cross(x);
    let q = rapier3d::glamx::DQuat::from_mat3(&rapier3d::glamx::DMat3::from_cols(x, y, z)).normalize();
    let hand_in_palm = Pose::from_parts(
        Vector::new(o[0] as f32, o[1] as f32, o[2] as f32),
        Rotation::from_xyzw(q.x as f32, q.y as f32, q.z as f32, q.w as f32).normalize(),
    );
    Ok(hand_in_palm.inverse())
}

/// The links of `urdf` with their parent joints and an order from the root `palm`.
fn tree(urdf: &Urdf, palm: usize) -> Result<(Vec<Option<usize>>, Vec<usize>)> {
    let mut parent_joint = vec![None; urdf.links.len()];
    for (ji, j) in urdf.joints.iter().enumerate() {
        let c = urdf.link_index(&j.child)?;
        if parent_joint[c].is_some() {
            return Err(Error::Hand(format!("link {} has two parent joints", j.child)));
        }
        parent_joint[c] = Some(ji);
    }
    if parent_joint[palm].is_some() {
        return Err(Error::Hand("the palm link must be the root".into()));
    }
    let mut order = vec![palm];
    let mut k = 0;
    while k < order.len() {
        let l = order[k];
        for j in urdf.joints.iter().filter(|j| j.parent == urdf.links[l].name) {
            order.push(urdf.link_index(&j.child)?);
        }
        k += 1;
    }
    if order.len() != urdf.links.len() {
        return Err(Error::Hand("every link must be connected to the palm".into()));
    }
    Ok((parent_joint, order))
}

/// A finger of the file resolved and checked against the URDF.
fn finger(urdf: &Urdf, file: &HandFile, f: &actuation::FingerFile) -> Result<Finger> {
    let ft = &file.finger_types[&f.finger_type];
    let bad = |m: String| Error::Hand(format!("finger {}: {m}", f.name));
    if ft.coupling.len() != f.joints.len() {
        return Err(bad(format!("type {} has {} coupling curves for {} joints", f.finger_type, ft.coupling.len(), f.joints.len())));
    }
    let (mut joints, mut links, mut prismatic, mut coupling): (Vec<usize>, Vec<usize>, Vec<bool>, Vec<Curve>) =
        (vec![], vec![], vec![], vec![]);
    for (k, name) in f.joints.iter().enumerate() {
        let ji = urdf.joint_index(name).map_err(|e| bad(e.to_string()))?;
        let j = &urdf.joints[ji];
        if !j.kind.moves() {
            return Err(bad(format!("joint {name} is fixed; a finger's joints must be revolute or prismatic")));
        }
        let li = urdf.link_index(&j.child)?;
        let link = &urdf.links[li];
        if !(link.mass > 0.0 && link.inertia_diag.iter().all(|&i| i > 0.0)) {
            return Err(bad(format!(
                "phalanx {} needs a positive mass and positive principal moments of inertia: give it an <inertial> with <mass value> and <inertia ixx iyy izz> (a link with no <mass> takes one from its collision shapes)",
                link.name
            )));
        }
        if link.boxes.is_empty() {
            return Err(bad(format!("phalanx {} has no collision box", link.name)));
        }
        if k > 0 && j.parent != urdf.links[links[k - 1]].name {
            return Err(bad(format!(
                "joint {name} does not hang from the link of joint {}: a finger's joints form a chain",
                f.joints[k - 1]
            )));
        }
        let p = j.kind == JointKind::Prismatic;
        // a {"mimic": true} entry is left empty here and seeded by `seed_mimics`
        let curve = ft.coupling[k].resolve(name, p)?.unwrap_or(Curve { g: vec![], values: vec![] });
        if let Some((v, lo, hi, unit)) = outside_limits(&curve, j) {
            return Err(bad(format!(
                "the coupling curve of joint {name} reaches {v} {unit}, outside its limits [{lo:.4}, {hi:.4}] {unit}"
            )));
        }
        joints.push(ji);
        links.push(li);
        prismatic.push(p);
        coupling.push(curve);
    }
    ft.rule.check(&f.name, &prismatic, file.command_max)?;
    let pad = pad::resolve(urdf, &f.name, *links.last().expect("a finger has joints"), f.pad.as_ref())?;
    Ok(Finger { name: f.name.clone(), joints, links, prismatic, coupling, rule: ft.rule.clone(), stop: ft.stop, pad })
}

/// The first value of `curve` outside joint `j`'s URDF limits (to 1e-6 of them), with the limits
/// and the unit, all in the curve's unit (deg or m).
fn outside_limits(curve: &Curve, j: &crate::urdf::UrdfJoint) -> Option<(f64, f64, f64, &'static str)> {
    let p = j.kind == JointKind::Prismatic;
    let (lo, hi) = if p { (j.lower, j.upper) } else { (j.lower.to_degrees(), j.upper.to_degrees()) };
    let tol = 1e-6 * (1.0 + hi.abs().max(lo.abs()));
    let v = curve.values.iter().find(|&&v| v < lo - tol || v > hi + tol)?;
    Some((*v, lo, hi, if p { "m" } else { "deg" }))
}

/// The curve that `m` gives a follower (`follower_prismatic`: in m, else deg) from its leader's
/// curve (in m or deg): multiplier x the leader's position + offset (URDF units), at the leader's
/// knots. Revolute to revolute is done in degrees, so that a multiplier of -1 flips the values
/// exactly.
fn mimicked(leader: &Curve, leader_prismatic: bool, follower_prismatic: bool, m: &crate::urdf::Mimic) -> Curve {
    let (a, b) = (m.multiplier, m.offset);
    let values = leader
        .values
        .iter()
        .map(|&v| match (leader_prismatic, follower_prismatic) {
            (false, false) => a * v + b.to_degrees(),
            (true, true) => a * v + b,
            (false, true) => a * v.to_radians() + b,
            (true, false) => (a * v + b).to_degrees(),
        })
        .collect();
    Curve { g: leader.g.clone(), values }
}

/// The finger and position of the joint `ji` among `fingers`, if a finger drives it.
fn driven(fingers: &[Finger], ji: usize) -> Option<(usize, usize)> {
    fingers.iter().enumerate().find_map(|(fi, f)| f.joints.iter().position(|&j| j == ji).map(|k| (fi, k)))
}

/// Seeds the curve of every joint whose coupling entry is `{"mimic": true}` from its URDF
/// `<mimic>`: the leader's curve (written, or itself seeded; the leader may be in another finger)
/// times the multiplier plus the offset, at the leader's knots, inside the follower's limits.
fn seed_mimics(urdf: &Urdf, file: &HandFile, fingers: &mut [Finger]) -> Result<()> {
    let mut todo: Vec<(usize, usize)> = vec![];
    for (fi, f) in file.fingers.iter().enumerate() {
        let ft = &file.finger_types[&f.finger_type];
        todo.extend((0..ft.coupling.len()).filter(|&k| ft.coupling[k].mimic).map(|k| (fi, k)));
    }
    while !todo.is_empty() {
        let mut rest = vec![];
        for &(fi, k) in &todo {
            let (fname, ji) = (fingers[fi].name.clone(), fingers[fi].joints[k]);
            let j = &urdf.joints[ji];
            let bad = |m: String| Err(Error::Hand(format!("finger {fname}: joint {}: {m}", j.name)));
            let Some(m) = &j.mimic else {
                let t = &file.fingers[fi].finger_type;
                return bad(format!(
                    "its coupling curve (finger type {t}, curve {k}) is {{\"mimic\": true}}, but the URDF gives the joint no <mimic>: write its curve (a finger type shared by several fingers seeds each finger's joints from their own <mimic>s)"
                ));
            };
            let li = urdf.joint_index(&m.joint)?;
            let Some((lf, lk)) = driven(fingers, li) else {
                return bad(format!(
                    "its <mimic> follows joint {}, which no finger drives: give that joint a finger with a curve, or write this joint's curve",
                    m.joint
                ));
            };
            let leader = &fingers[lf].coupling[lk];
            if leader.g.is_empty() {
                rest.push((fi, k)); // the leader is seeded first
                continue;
            }
            let curve = mimicked(leader, fingers[lf].prismatic[lk], fingers[fi].prismatic[k], m);
            if let Some((v, lo, hi, unit)) = outside_limits(&curve, j) {
                let values = curve.values.iter().map(|x| format!("{x:.4}")).collect::<Vec<_>>().join(", ");
                return bad(format!(
                    "the curve its <mimic> gives (joint {} x {} + {}: [{values}] {unit}) reaches {v:.4} {unit}, outside its limits [{lo:.4}, {hi:.4}] {unit}: write its curve, or correct the <mimic> or the limits",
                    m.joint,
                    bounds::num(m.multiplier),
                    bounds::num(m.offset)
                ));
            }
            fingers[fi].coupling[k] = curve;
        }
        if rest.len() == todo.len() {
            // cannot happen: the URDF reader refuses <mimic> loops
            return Err(Error::Hand("the <mimic> chains of the fingers' joints do not reach a written curve".into()));
        }
        todo = rest;
    }
    Ok(())
}

/// A report for each written curve of a joint whose URDF `<mimic>` follows a joint driven by a
/// finger, where the curve differs from what the `<mimic>` gives (by more than 0.01 deg or
/// 1e-5 m at some g): one of the two is wrong.
fn mimic_mismatches(urdf: &Urdf, file: &HandFile, fingers: &[Finger]) -> Vec<String> {
    let mut out = vec![];
    for (fi, f) in fingers.iter().enumerate() {
        let ft = &file.finger_types[&file.fingers[fi].finger_type];
        for (k, &ji) in f.joints.iter().enumerate() {
            let j = &urdf.joints[ji];
            let (Some(m), false) = (&j.mimic, ft.coupling[k].mimic) else { continue };
            let Some((lf, lk)) = urdf.joint_index(&m.joint).ok().and_then(|li| driven(fingers, li)) else { continue };
            let implied = mimicked(&fingers[lf].coupling[lk], fingers[lf].prismatic[lk], f.prismatic[k], m);
            let written = &f.coupling[k];
            let at = |c: &Curve, g: f64| interp(g, &c.g, &c.values);
            let worst = implied
                .g
                .iter()
                .chain(written.g.iter())
                .map(|&g| (g, (at(written, g) - at(&implied, g)).abs()))
                .fold((0.0, 0.0), |a, b| if b.1 > a.1 { b } else { a });
            let (tol, unit) = if f.prismatic[k] { (1e-5, "m") } else { (0.01, "deg") };
            if worst.1 > tol {
                out.push(format!(
                    "finger {}: joint {}: its written curve differs by {:.4} {unit} at g = {} from what its URDF <mimic> of joint {} gives: write {{\"mimic\": true}} to follow the URDF, or keep the curve if the <mimic> is wrong",
                    f.name,
                    j.name,
                    worst.1,
                    bounds::num(worst.0),
                    m.joint
                ));
            }
        }
    }
    out
}

/// The posture joints of the file: (joint, factor), checked.
fn posture(urdf: &Urdf, file: &HandFile, fingers: &[Finger]) -> Result<Vec<(usize, f64)>> {
    let Some(p) = &file.posture else { return Ok(vec![]) };
    let mut out = vec![];
    for (name, &factor) in &p.joints {
        let ji = urdf.joint_index(name).map_err(|e| Error::Hand(format!("posture {}: {e}", p.name)))?;
        let j = &urdf.joints[ji];
        if !j.kind.moves() || fingers.iter().any(|f| f.joints.contains(&ji)) {
            return Err(Error::Hand(format!("posture joint {name} must be a moving joint that no finger drives")));
        }
        if !(factor.is_finite() && p.default.is_finite()) {
            return Err(Error::Hand(format!("posture {}: joint {name}'s factor and the default must be finite", p.name)));
        }
        out.push((ji, factor));
    }
    Ok(out)
}

/// The default hand: the shipped RobotiQ 3-finger of the paper (`SHIPPED`'s first).
impl Default for HandModel {
    fn default() -> Self {
        Self::shipped(SHIPPED[0].name).expect("the shipped hand description is valid")
    }
}

impl HandModel {
    /// A shipped hand by name (`SHIPPED`).
    pub fn shipped(name: &str) -> Result<Self> {
        let s = shipped_hand(name)?;
        let meshes =
            crate::mesh::MeshOptions { bytes: s.meshes.iter().map(|(f, b)| (f.to_string(), b.to_vec())).collect(), ..Default::default() };
        Self::from_text_with(s.urdf, s.actuation, &meshes)
    }

    /// A hand from URDF text and actuation-file (JSON) text.
    pub fn from_text(urdf_text: &str, actuation_text: &str) -> Result<Self> {
        Self::from_text_with(urdf_text, actuation_text, &crate::mesh::MeshOptions::default())
    }

    /// A hand from URDF text and actuation-file text, its `<mesh>`es found and decomposed as
    /// `meshes` says (the URDF's folder, package folders, a cache: `mesh::MeshOptions`).
    pub fn from_text_with(urdf_text: &str, actuation_text: &str, meshes: &crate::mesh::MeshOptions) -> Result<Self> {
        let file = HandFile::parse(actuation_text)?;
        let urdf = Urdf::parse_below(urdf_text, Some(&file.palm.link), meshes)?;
        let params = file.params();
        let palm = urdf.link_index(&params.palm_link)?;
        let (parent_joint, order) = tree(&urdf, palm)?;
        let mut fingers = file.fingers.iter().map(|f| finger(&urdf, &file, f)).collect::<Result<Vec<_>>>()?;
        for (i, f) in fingers.iter().enumerate() {
            if let Some(o) = fingers[..i].iter().find(|o| o.joints.iter().any(|j| f.joints.contains(j))) {
                return Err(Error::Hand(format!("fingers {} and {} share a joint", o.name, f.name)));
            }
        }
        seed_mimics(&urdf, &file, &mut fingers)?;
        let mimic_mismatches = mimic_mismatches(&urdf, &file, &fingers);
        let posture = posture(&urdf, &file, &fingers)?;
        let (posture_name, posture_default) = file.posture.as_ref().map_or((String::new(), 0.0), |p| (p.name.clone(), p.default));
        let mut hand = HandModel {
            palm_pose: palm_pose(&file.palm)?,
            urdf,
            params,
            palm,
            fingers,
            posture,
            posture_name,
            posture_default,
            urdf_text: urdf_text.to_string(),
            actuation_text: actuation_text.to_string(),
            mimic_mismatches,
            parent_joint,
            order,
            open: vec![],
            closed: vec![],
            radius: 0.0,
        };
        let n = hand.fingers.len();
        let gmax = hand.params.command_max;
        hand.open = hand.boxes(&hand.joint_angles(&vec![0.0; n], hand.posture_default));
        hand.closed = hand.boxes(&hand.joint_angles(&vec![gmax; n], hand.posture_default));
        hand.radius = hand
            .open
            .iter()
            .chain(hand.closed.iter())
            .map(|b| b.pose.translation.length() + b.cuboid.half_extents.length())
            .fold(0.0, f32::max);
        if let Some((j, v)) = hand.posture_outside(hand.posture_default) {
            let (name, lo, hi) = (&j.name, j.lower, j.upper);
            return Err(Error::Hand(format!("posture {}: joint {name} at {v} is outside its limits [{lo}, {hi}]", hand.posture_name)));
        }
        hand.check_conventions()?;
        Ok(hand)
    }

    /// The first posture joint that the posture `value` puts outside its limits, with its position.
    pub fn posture_outside(&self, value: f64) -> Option<(&crate::urdf::UrdfJoint, f64)> {
        self.posture.iter().map(|&(ji, factor)| (&self.urdf.joints[ji], factor * value)).find(|(j, v)| *v < j.lower || *v > j.upper)
    }

    /// The hand's name (from its actuation file).
    pub fn name(&self) -> &str {
        &self.params.name
    }

    /// Number of URDF joints (the length of a joint-position vector).
    pub fn num_joints(&self) -> usize {
        self.urdf.joints.len()
    }

    /// The joint positions (rad or m) of finger `f` closing unobstructed, at command g.
    pub fn unobstructed(&self, f: usize, g: f64) -> Vec<f64> {
        let fing = &self.fingers[f];
        fing.coupling.iter().enumerate().map(|(k, c)| fing.to_joint(k, interp(g, &c.g, &c.values))).collect()
    }

    /// Joint-position vector (indexed like the URDF joints) of the unobstructed hand at
    /// per-finger commands `g` and posture value `posture`, clamped to the limits.
    pub fn joint_angles(&self, g: &[f64], posture: f64) -> Vec<f64> {
        assert_eq!(g.len(), self.fingers.len(), "one command per finger");
        let mut q = vec![0.0; self.num_joints()];
        for (fi, (f, &gf)) in self.fingers.iter().zip(g.iter()).enumerate() {
            for (&j, a) in f.joints.iter().zip(self.unobstructed(fi, gf)) {
                q[j] = a;
            }
        }
        for &(j, factor) in &self.posture {
            q[j] = factor * posture;
        }
        self.clamp_to_limits(&mut q);
        q
    }

    /// Clamps moving joints to their URDF limits.
    pub fn clamp_to_limits(&self, q: &mut [f64]) {
        for (qi, j) in q.iter_mut().zip(&self.urdf.joints) {
            if j.kind.moves() {
                *qi = qi.clamp(j.lower, j.upper);
            }
        }
    }

    /// Pose of every link in the hand frame for joint positions `q` (rad or m).
    pub fn link_poses(&self, q: &[f64]) -> Vec<Pose> {
        assert_eq!(q.len(), self.num_joints(), "joint vector length");
        let mut poses = vec![self.palm_pose; self.urdf.links.len()];
        for &l in &self.order[1..] {
            let ji = self.parent_joint[l].expect("non-root link has a parent joint");
            let j = &self.urdf.joints[ji];
            let parent = self.urdf.link_index(&j.parent).expect("validated");
            let motion = match j.kind {
                JointKind::Fixed => Pose::IDENTITY,
                JointKind::Revolute => Pose::from_rotation(Rotation::from_axis_angle(j.axis, q[ji] as f32)),
                JointKind::Prismatic => Pose::from_translation(j.axis * q[ji] as f32),
            };
            poses[l] = poses[parent] * j.origin * motion;
        }
        poses
    }

    /// Collision boxes in the hand frame for joint positions `q`.
    pub fn boxes(&self, q: &[f64]) -> Vec<PlacedBox> {
        let poses = self.link_poses(q);
        let mut out = Vec::new();
        for (li, link) in self.urdf.links.iter().enumerate() {
            for b in &link.boxes {
                out.push(PlacedBox { link: li, pose: poses[li] * b.origin, cuboid: Cuboid::new(b.half_extents), round: b.round });
            }
        }
        out
    }

    /// Boxes of the open hand (g = 0 on every finger), in the hand frame.
    pub fn open_boxes(&self) -> &[PlacedBox] {
        &self.open
    }

    /// Boxes of the fully closed, unobstructed hand (g = command_max), in the hand frame.
    pub fn closed_boxes(&self) -> &[PlacedBox] {
        &self.closed
    }

    /// Radius of a sphere about the hand origin containing the hand open or closed.
    pub fn radius(&self) -> f32 {
        self.radius
    }

    /// A point between the fingertips of the open hand, on the approach axis: the "grasp centre"
    /// that qualified-grasp sampling aims at the object (the height of the last phalanges with
    /// the hand 45 % closed).
    pub fn grasp_center(&self) -> Vector {
        let tips: Vec<usize> = self.fingers.iter().map(|f| *f.links.last().expect("a finger has joints")).collect();
        let n = self.fingers.len();
        let poses = self.link_poses(&self.joint_angles(&vec![self.params.command_max * 0.45; n], self.posture_default));
        let z = tips.iter().map(|&l| poses[l].translation.z).sum::<f32>() / tips.len() as f32;
        Vector::new(0.0, 0.0, z)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn deg(x: f64) -> f64 {
        x.to_radians()
    }

    #[test]
    fn coupling_table_of_hand_md() {
        let h = HandModel::default();
        let table: &[(f64, [f64; 3])] = &[
            (0.0, [0.0, 0.0, 0.0]),
            (50.0, [25.0, 0.0, -25.0]),
            (110.0, [55.0, 0.0, -55.0]),
            (125.0, [62.5, 0.0, -55.0]),
            (140.0, [70.0, 0.0, -55.0]),
            (190.0, [70.0, 45.0, -55.0]),
            (240.0, [70.0, 90.0, -55.0]),
            (255.0, [70.0, 90.0, -55.0]),
        ];
        for &(g, want) in table {
            let got = h.unobstructed(0, g);
            for k in 0..3 {
                assert!((got[k] - deg(want[k])).abs() < 1e-9, "g={g} joint {k}: {} vs {}", got[k].to_degrees(), want[k]);
            }
        }
    }

    #[test]
    fn open_hand_geometry_matches_hand_md() {
        let h = HandModel::default();
        let q = h.joint_angles(&[0.0; 3], 0.0);
        let poses = h.link_poses(&q);
        for f in &h.fingers {
            // proximal and medial tilt 30 degrees outward, the distal points along +z.
            let inward = if f.name == "thumb" { -Vector::X } else { Vector::X };
            let prox_dir = poses[f.links[0]].rotation * Vector::X;
            let tilt = prox_dir.dot(Vector::Z).acos().to_degrees();
            assert!((tilt - 30.0).abs() < 0.1, "{} proximal tilt {tilt}", f.name);
            assert!(prox_dir.dot(inward) < 0.0, "proximal tilts outward");
            let med_dir = poses[f.links[1]].rotation * Vector::X;
            assert!((med_dir - prox_dir).length() < 1e-5);
            let pad = poses[f.links[2]] * h.urdf.links[f.links[2]].boxes[0].origin;
            let dist_dir = pad.rotation * Vector::X;
            assert!(dist_dir.dot(Vector::Z) > 0.9995, "{} distal along approach", f.name);
            // inner side (+y of the link frames) faces the hand axis.
            assert!((poses[f.links[0]].rotation * Vector::Y).dot(inward) > 0.8);
        }
        // Open width between thumb and finger distal pad faces: about 0.170 m (docs/robotiq_3f.md).
        let pad_x = |fi: usize| {
            let f = &h.fingers[fi];
            let b = h.urdf.links[f.links[2]].boxes[0].clone();
            let p = poses[f.links[2]] * b.origin;
            (p * Vector::new(0.0, b.half_extents.y, 0.0)).x
        };
        let width = pad_x(2) - pad_x(0);
        assert!((width - 0.170).abs() < 0.004, "open distal width {width}");
    }

    #[test]
    fn closing_curls_fingers_toward_the_axis() {
        let h = HandModel::default();
        let open = h.link_poses(&h.joint_angles(&[0.0; 3], 0.0));
        let half = h.link_poses(&h.joint_angles(&[110.0; 3], 0.0));
        for f in &h.fingers {
            let d = f.links[2];
            // at g = 110 the distal has moved toward the axis and is still parallel to approach
            assert!(half[d].translation.x.abs() < open[d].translation.x.abs() - 0.03, "{}", f.name);
            let pad = half[d] * h.urdf.links[d].boxes[0].origin;
            assert!((pad.rotation * Vector::X).dot(Vector::Z) > 0.999);
        }
        assert!(h.closed_boxes().len() == h.open_boxes().len());
        assert!(h.radius() > 0.1 && h.radius() < 0.3);
    }

    #[test]
    fn every_shipped_hand_loads_under_its_own_name() {
        for ShippedHand { name, .. } in SHIPPED {
            let h = HandModel::shipped(name).unwrap();
            assert_eq!(h.name(), name);
            assert!(h.radius() > 0.05 && h.radius() < 0.4, "{name}: radius {}", h.radius());
        }
        assert!(HandModel::shipped("nope").unwrap_err().to_string().contains("robotiq_2f85"));
    }

    /// The shipped 2F-85 with `<mimic>`s: its left tip follows the left knuckle x -1, the right
    /// knuckle the left knuckle (a finger's leader in another finger), the right tip the right
    /// knuckle x -1 (a chain); `multiplier` is the right knuckle's.
    fn mimicking_2f85(multiplier: f64) -> String {
        let urdf = SHIPPED[1].urdf;
        let mut out = urdf.to_string();
        for (joint, mimic) in [
            ("left_tip", r#"<mimic joint="left_knuckle" multiplier="-1"/>"#.to_string()),
            ("right_knuckle", format!(r#"<mimic joint="left_knuckle" multiplier="{multiplier}"/>"#)),
            ("right_tip", r#"<mimic joint="right_knuckle" multiplier="-1" offset="0"/>"#.to_string()),
        ] {
            let at = out.find(&format!("<joint name=\"{joint}\"")).unwrap();
            let end = at + out[at..].find("</joint>").unwrap();
            out.insert_str(end, &mimic);
        }
        assert_eq!(out.matches("<mimic").count(), 3);
        out
    }

    /// The shipped 2F-85's actuation file with the finger types and fingers replaced.
    fn with_fingers(types: serde_json::Value, fingers: serde_json::Value) -> String {
        let mut v: serde_json::Value = serde_json::from_str(SHIPPED[1].actuation).unwrap();
        v["finger_types"] = types;
        v["fingers"] = fingers;
        v.to_string()
    }

    #[test]
    fn mimic_entries_take_their_curves_from_the_urdf() {
        use serde_json::json;
        let shipped = HandModel::shipped("robotiq_2f85").unwrap();
        let rule = json!({"kind": "breakaway", "after_deg_per_g": [null, 0.35]});
        let types = json!({
            "driver": {"coupling": [{"g": [0, 255], "deg": [0.0, 46.1]}, {"mimic": true}], "rule": rule},
            "follower": {"coupling": [{"mimic": true}, {"mimic": true}], "rule": rule},
        });
        let fingers = json!([
            {"name": "left", "type": "driver", "joints": ["left_knuckle", "left_tip"]},
            {"name": "right", "type": "follower", "joints": ["right_knuckle", "right_tip"]},
        ]);
        let h = HandModel::from_text(&mimicking_2f85(1.0), &with_fingers(types.clone(), fingers.clone())).unwrap();
        for (a, b) in h.fingers.iter().zip(&shipped.fingers) {
            assert_eq!(a.coupling, b.coupling, "finger {}", a.name);
        }
        assert_eq!(h.open_boxes(), shipped.open_boxes());
        assert_eq!(h.closed_boxes(), shipped.closed_boxes());
        assert!(h.mimic_mismatches.is_empty() && shipped.mimic_mismatches.is_empty());
        // an offset in rad, and a multiplier, on the follower's curve in deg
        let offset = mimicking_2f85(0.5).replace(r#"multiplier="-1" offset="0""#, r#"multiplier="-1" offset="0.1""#);
        let h = HandModel::from_text(&offset, &with_fingers(types.clone(), fingers.clone())).unwrap();
        let want = [0.1f64.to_degrees(), -23.05 + 0.1f64.to_degrees()];
        for (got, want) in h.fingers[1].coupling[1].values.iter().zip(want) {
            assert!((got - want).abs() < 1e-12, "{got} vs {want}");
        }
        // refusals say what to do
        let on_leader = with_fingers(
            types.clone(),
            json!([
                {"name": "left", "type": "follower", "joints": ["left_knuckle", "left_tip"]},
                {"name": "right", "type": "driver", "joints": ["right_knuckle", "right_tip"]},
            ]),
        );
        let undriven =
            with_fingers(types.clone(), json!([{"name": "right", "type": "follower", "joints": ["right_knuckle", "right_tip"]}]));
        let mut both = types.clone();
        both["follower"]["coupling"][0] = json!({"mimic": true, "g": [0, 255], "deg": [0, 1]});
        let cases = [
            (mimicking_2f85(1.0), on_leader, "finger left: joint left_knuckle: its coupling curve (finger type follower, curve 0) is {\"mimic\": true}, but the URDF gives the joint no <mimic>: write its curve"),
            (mimicking_2f85(1.0), undriven, "finger right: joint right_knuckle: its <mimic> follows joint left_knuckle, which no finger drives"),
            (
                mimicking_2f85(2.0),
                with_fingers(types.clone(), fingers.clone()),
                "finger right: joint right_knuckle: the curve its <mimic> gives (joint left_knuckle x 2 + 0: [0.0000, 92.2000] deg) reaches 92.2000 deg, outside its limits [0.0000, 50.1739] deg: write its curve, or correct the <mimic> or the limits",
            ),
            (mimicking_2f85(1.0), with_fingers(both, fingers.clone()), "coupling curve of joint right_knuckle: {\"mimic\": true} takes the curve from the URDF's <mimic>: give no \"g\""),
        ];
        for (urdf, act, want) in cases {
            let e = HandModel::from_text(&urdf, &act).unwrap_err().to_string();
            assert!(e.contains(want), "{e}");
        }
    }

    #[test]
    fn a_written_curve_that_contradicts_its_mimic_is_reported() {
        // the shipped file writes every curve; the right knuckle's <mimic> says half the left's
        let h = HandModel::from_text(&mimicking_2f85(0.5), SHIPPED[1].actuation).unwrap();
        // (the tips' <mimic>s, -1 x their knuckles' written curves, agree with theirs)
        assert_eq!(h.mimic_mismatches.len(), 1, "{:?}", h.mimic_mismatches);
        assert!(h.mimic_mismatches[0].contains("finger right: joint right_knuckle: its written curve differs by 23.0500 deg at g = 255 from what its URDF <mimic> of joint left_knuckle gives: write {\"mimic\": true}"), "{:?}", h.mimic_mismatches);
        assert!(HandModel::from_text(&mimicking_2f85(1.0), SHIPPED[1].actuation).unwrap().mimic_mismatches.is_empty());
    }

    #[test]
    fn bad_descriptions_are_refused() {
        let (urdf, act) = (SHIPPED[0].urdf, SHIPPED[0].actuation);
        assert!(HandModel::from_text(urdf, "{}").is_err());
        let p = act.replace("\"thumb_joint_1\"", "\"nope\"");
        let e = HandModel::from_text(urdf, &p).unwrap_err();
        assert!(e.to_string().contains("nope"), "{e}");
    }
}
