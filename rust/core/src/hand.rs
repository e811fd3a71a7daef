//! The RobotiQ 3-finger hand: its description (URDF + underactuation parameters), forward
//! kinematics, and the collision boxes at a configuration.
//!
//! Hand frame (docs/hand.md): origin at the palm frame origin, +z the approach direction,
//! +x toward the thumb. Each finger has one actuator command g in [0, command_max]; the joint
//! angles that an unobstructed finger reaches at g are the coupling table of the parameter file.

use crate::error::{Error, Result};
use crate::math::interp;
use crate::urdf::{JointKind, Urdf};
use rapier3d::math::{Pose, Rotation, Vector};
use rapier3d::parry::shape::Cuboid;
use serde::Deserialize;

/// Number of fingers (finger 1, finger 2, thumb).
pub const NUM_FINGERS: usize = 3;

/// The shipped hand description, embedded so that `HandModel::robotiq()` works from any install.
pub const ROBOTIQ_URDF: &str = include_str!("../../../fixtures/hand/robotiq_3f.urdf");
/// The shipped underactuation parameters.
pub const ROBOTIQ_PARAMS: &str = include_str!("../../../fixtures/hand/robotiq_3f.hand.json");

/// One piecewise-linear joint curve of the coupling table: angle (deg) as a function of g.
#[derive(Clone, Debug, Deserialize, PartialEq)]
pub struct Curve {
    pub g: Vec<f64>,
    pub deg: Vec<f64>,
}

/// Unobstructed closing: theta1..3 as functions of the command.
#[derive(Clone, Debug, Deserialize, PartialEq)]
pub struct Unobstructed {
    pub theta1: Curve,
    pub theta2: Curve,
    pub theta3: Curve,
}

/// Klampt's post-contact rules (docs/hand.md, "After contact").
#[derive(Clone, Debug, Deserialize, PartialEq)]
pub struct AfterContact {
    pub medial_rate_deg_per_g: f64,
    pub distal_gain_deg: f64,
    pub proximal_blocked_distal_offset: f64,
}

/// Grip force setting per finger (N).
#[derive(Clone, Debug, Deserialize, PartialEq)]
pub struct GripForce {
    pub default: f64,
    pub min: f64,
    pub max: f64,
}

/// Contact settings of the hand's pads.
#[derive(Clone, Debug, Deserialize, PartialEq)]
pub struct ContactParams {
    pub friction: f64,
    pub restitution: f64,
    pub padding_m: f64,
    /// Contact stiffness (N/m).
    pub stiffness_n_per_m: f64,
}

/// Which URDF joints make up a finger.
#[derive(Clone, Debug, Deserialize, PartialEq)]
pub struct FingerParams {
    pub name: String,
    pub scissor_joint: Option<String>,
    pub joints: [String; 3],
}

/// The parameter file next to the URDF.
#[derive(Clone, Debug, Deserialize, PartialEq)]
pub struct HandParams {
    pub palm_link: String,
    pub fingers: Vec<FingerParams>,
    pub command_max: f64,
    pub unobstructed: Unobstructed,
    pub after_contact: AfterContact,
    pub block_torque_fraction: f64,
    pub grip_force_n: GripForce,
    pub closing_speed_g_per_s: f64,
    pub contact: ContactParams,
}

/// A finger resolved against the URDF: joint and link indices.
#[derive(Clone, Debug, PartialEq)]
pub struct Finger {
    pub name: String,
    pub scissor_joint: Option<usize>,
    /// joint_1 (proximal), joint_2 (medial), joint_3 (distal).
    pub joints: [usize; 3],
    /// The links those joints move.
    pub links: [usize; 3],
}

/// A collision box placed in some frame (the hand frame, unless said otherwise).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlacedBox {
    /// Index of the URDF link the box belongs to.
    pub link: usize,
    pub pose: Pose,
    pub cuboid: Cuboid,
}

/// The hand: description plus derived structure.
#[derive(Clone, Debug)]
pub struct HandModel {
    pub urdf: Urdf,
    pub params: HandParams,
    pub palm: usize,
    pub fingers: [Finger; NUM_FINGERS],
    /// For each link, the joint whose child it is (None for the palm).
    parent_joint: Vec<Option<usize>>,
    /// Links in an order where parents come before children.
    order: Vec<usize>,
    open: Vec<PlacedBox>,
    closed: Vec<PlacedBox>,
    radius: f32,
}

fn check_curve(name: &str, c: &Curve) -> Result<()> {
    if c.g.len() < 2 || c.g.len() != c.deg.len() || c.g.windows(2).any(|w| w[1] <= w[0]) {
        return Err(Error::Hand(format!("coupling curve {name}: needs >= 2 points with increasing g")));
    }
    Ok(())
}

impl HandModel {
    /// The shipped RobotiQ 3-finger hand.
    pub fn robotiq() -> Self {
        Self::from_text(ROBOTIQ_URDF, ROBOTIQ_PARAMS).expect("the shipped hand description is valid")
    }

    /// A hand from URDF text and parameter-file (JSON) text.
    pub fn from_text(urdf: &str, params_json: &str) -> Result<Self> {
        let urdf = Urdf::parse(urdf)?;
        let params: HandParams = serde_json::from_str(params_json).map_err(|e| Error::Hand(format!("parameter file: {e}")))?;
        if params.fingers.len() != NUM_FINGERS {
            return Err(Error::Hand(format!("the hand has {NUM_FINGERS} fingers, the parameter file lists {}", params.fingers.len())));
        }
        for (n, c) in
            [("theta1", &params.unobstructed.theta1), ("theta2", &params.unobstructed.theta2), ("theta3", &params.unobstructed.theta3)]
        {
            check_curve(n, c)?;
        }
        let gf = &params.grip_force_n;
        if !(0.0 < gf.min && gf.min <= gf.default && gf.default <= gf.max) {
            return Err(Error::Hand(format!("grip force needs 0 < min <= default <= max, got {gf:?}")));
        }
        if params.command_max <= 0.0 || params.closing_speed_g_per_s <= 0.0 {
            return Err(Error::Hand("command_max and closing_speed_g_per_s must be positive".into()));
        }
        let palm = urdf.link_index(&params.palm_link)?;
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
        // Topological order from the palm.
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
        let mut fingers = Vec::new();
        for f in &params.fingers {
            let mut joints = [0; 3];
            let mut links = [0; 3];
            for k in 0..3 {
                joints[k] = urdf.joint_index(&f.joints[k])?;
                let j = &urdf.joints[joints[k]];
                if j.kind != JointKind::Revolute {
                    return Err(Error::Hand(format!("finger joint {} must be revolute", j.name)));
                }
                links[k] = urdf.link_index(&j.child)?;
            }
            for k in 1..3 {
                if urdf.joints[joints[k]].parent != urdf.links[links[k - 1]].name {
                    return Err(Error::Hand(format!("finger {}: joints must form a chain", f.name)));
                }
            }
            let scissor_joint = f.scissor_joint.as_deref().map(|s| urdf.joint_index(s)).transpose()?;
            fingers.push(Finger { name: f.name.clone(), scissor_joint, joints, links });
        }
        let fingers: [Finger; NUM_FINGERS] = fingers.try_into().expect("checked length");
        let mut hand = HandModel { urdf, params, palm, fingers, parent_joint, order, open: vec![], closed: vec![], radius: 0.0 };
        hand.open = hand.boxes(&hand.joint_angles([0.0; 3], 0.0));
        let gmax = hand.params.command_max;
        hand.closed = hand.boxes(&hand.joint_angles([gmax; 3], 0.0));
        hand.radius = hand
            .open
            .iter()
            .chain(hand.closed.iter())
            .map(|b| b.pose.translation.length() + b.cuboid.half_extents.length())
            .fold(0.0, f32::max);
        Ok(hand)
    }

    /// Number of URDF joints (the length of a joint-angle vector).
    pub fn num_joints(&self) -> usize {
        self.urdf.joints.len()
    }

    /// Unobstructed (theta1, theta2, theta3) in radians at command g (the coupling table).
    pub fn unobstructed_angles(&self, g: f64) -> [f64; 3] {
        let u = &self.params.unobstructed;
        [&u.theta1, &u.theta2, &u.theta3].map(|c| interp(g, &c.g, &c.deg).to_radians())
    }

    /// Joint-angle vector (indexed like the URDF joints) of the unobstructed hand at per-finger
    /// commands `g` and scissor angle `scissor` (rad; finger 2 mirrors finger 1 by its axis).
    pub fn joint_angles(&self, g: [f64; NUM_FINGERS], scissor: f64) -> Vec<f64> {
        let mut q = vec![0.0; self.num_joints()];
        for (f, &gf) in self.fingers.iter().zip(g.iter()) {
            let a = self.unobstructed_angles(gf);
            for k in 0..3 {
                q[f.joints[k]] = a[k];
            }
            if let Some(s) = f.scissor_joint {
                q[s] = scissor;
            }
        }
        self.clamp_to_limits(&mut q);
        q
    }

    /// Clamps revolute joints to their URDF limits.
    pub fn clamp_to_limits(&self, q: &mut [f64]) {
        for (qi, j) in q.iter_mut().zip(&self.urdf.joints) {
            if j.kind == JointKind::Revolute {
                *qi = qi.clamp(j.lower, j.upper);
            }
        }
    }

    /// Pose of every link in the hand frame for joint angles `q` (rad).
    pub fn link_poses(&self, q: &[f64]) -> Vec<Pose> {
        assert_eq!(q.len(), self.num_joints(), "joint vector length");
        let mut poses = vec![Pose::IDENTITY; self.urdf.links.len()];
        for &l in &self.order[1..] {
            let ji = self.parent_joint[l].expect("non-root link has a parent joint");
            let j = &self.urdf.joints[ji];
            let parent = self.urdf.link_index(&j.parent).expect("validated");
            let motion = match j.kind {
                JointKind::Fixed => Pose::IDENTITY,
                JointKind::Revolute => Pose::from_rotation(Rotation::from_axis_angle(j.axis, q[ji] as f32)),
            };
            poses[l] = poses[parent] * j.origin * motion;
        }
        poses
    }

    /// Collision boxes in the hand frame for joint angles `q`.
    pub fn boxes(&self, q: &[f64]) -> Vec<PlacedBox> {
        let poses = self.link_poses(q);
        let mut out = Vec::new();
        for (li, link) in self.urdf.links.iter().enumerate() {
            for b in &link.boxes {
                out.push(PlacedBox { link: li, pose: poses[li] * b.origin, cuboid: Cuboid::new(b.half_extents) });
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
    /// that qualified-grasp sampling aims at the object.
    pub fn grasp_center(&self) -> Vector {
        let closed_links: Vec<usize> = self.fingers.iter().map(|f| f.links[2]).collect();
        let poses = self.link_poses(&self.joint_angles([self.params.command_max * 0.45; 3], 0.0));
        let z = closed_links.iter().map(|&l| poses[l].translation.z).sum::<f32>() / closed_links.len() as f32;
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
        let h = HandModel::robotiq();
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
            let got = h.unobstructed_angles(g);
            for k in 0..3 {
                assert!((got[k] - deg(want[k])).abs() < 1e-9, "g={g} joint {k}: {} vs {}", got[k].to_degrees(), want[k]);
            }
        }
    }

    #[test]
    fn open_hand_geometry_matches_hand_md() {
        let h = HandModel::robotiq();
        let q = h.joint_angles([0.0; 3], 0.0);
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
        // Open width between thumb and finger distal pad faces: about 0.170 m (docs/hand.md).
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
        let h = HandModel::robotiq();
        let open = h.link_poses(&h.joint_angles([0.0; 3], 0.0));
        let half = h.link_poses(&h.joint_angles([110.0; 3], 0.0));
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
    fn bad_descriptions_are_refused() {
        assert!(HandModel::from_text(ROBOTIQ_URDF, "{}").is_err());
        let p = ROBOTIQ_PARAMS.replace("\"thumb_joint_1\"", "\"nope\"");
        let e = HandModel::from_text(ROBOTIQ_URDF, &p).unwrap_err();
        assert!(e.to_string().contains("nope"), "{e}");
    }
}
