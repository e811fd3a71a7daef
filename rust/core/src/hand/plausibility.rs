//! What a hand's description implies, in the numbers a person can compare with the datasheet:
//! the free-closing time, the open span between opposing pads, and the force each joint's
//! torque limit puts on its finger's pad (`grasp6d hands --hand` prints it, with a test grasp).

use super::HandModel;
use crate::urdf::JointKind;
use rapier3d::math::Vector;

/// One joint's share of its finger's grip.
#[derive(Clone, Debug, PartialEq)]
pub struct JointForce {
    pub joint: String,
    /// Distance from the joint to the open pad's centre (m): the torque limit is grip force x
    /// this (`sim::world`; at least 1 cm). A prismatic joint has none (0).
    pub lever_m: f64,
    /// The torque (N m) or, prismatic, the force (N) limit at the grip force.
    pub limit: f64,
    /// The force (N) along the pad's normal that this joint alone presses at its limit: the
    /// limit over the moment arm of the normal about its axis (or over the axis' share of the
    /// normal); infinite where the joint cannot push along the normal.
    pub pad_force_n: f64,
}

/// One finger, open.
#[derive(Clone, Debug, PartialEq)]
pub struct FingerPlausibility {
    pub name: String,
    /// The pad's centre and normal, hand frame, at command 0.
    pub pad: [f32; 3],
    pub normal: [f32; 3],
    /// Distance from the pad's centre to the approach axis at command 0 (m).
    pub open_radius_m: f64,
    pub joints: Vec<JointForce>,
}

/// The hand's implied numbers at grip force `grip_force_n`.
#[derive(Clone, Debug, PartialEq)]
pub struct Plausibility {
    pub grip_force_n: f64,
    /// `command_max / closing_speed_g_per_s`.
    pub free_closing_time_s: f64,
    /// The largest distance, across the approach, between the centres of two pads whose normals
    /// oppose across the approach at command 0 (or twice the largest open radius if none do), and those fingers.
    pub open_span_m: f64,
    pub span_fingers: (usize, usize),
    /// The unit direction of that span, hand frame (from the first finger's pad to the second's).
    pub span_direction: [f32; 3],
    pub fingers: Vec<FingerPlausibility>,
}

impl HandModel {
    /// The implied numbers at grip force `grip_force_n` (module doc).
    pub fn plausibility(&self, grip_force_n: f64) -> Plausibility {
        let n = self.fingers.len();
        let poses = self.link_poses(&self.joint_angles(&vec![0.0; n], self.posture_default));
        let pads = self.pads_in(&poses);
        let across = |v: Vector| Vector::new(v.x, v.y, 0.0);
        let mut fingers = Vec::with_capacity(n);
        for (fi, f) in self.fingers.iter().enumerate() {
            let (c, nrm) = pads[fi];
            let mut joints = Vec::new();
            for (k, &ji) in f.joints.iter().enumerate() {
                let j = &self.urdf.joints[ji];
                let pose = poses[f.links[k]];
                let axis = pose.rotation * j.axis;
                let (lever, limit, share) = if j.kind == JointKind::Prismatic {
                    (0.0, grip_force_n, axis.dot(nrm).abs() as f64)
                } else {
                    let r = c - pose.translation;
                    let lever = (r.length() as f64).max(0.01);
                    (lever, grip_force_n * lever, r.cross(nrm).dot(axis).abs() as f64)
                };
                let pad_force_n = if share > 1e-9 { limit / share } else { f64::INFINITY };
                joints.push(JointForce { joint: j.name.clone(), lever_m: lever, limit, pad_force_n });
            }
            let open_radius_m = across(c).length() as f64;
            fingers.push(FingerPlausibility { name: f.name.clone(), pad: c.to_array(), normal: nrm.to_array(), open_radius_m, joints });
        }
        let mut span = (0.0f64, (0, 0));
        for i in 0..n {
            for j in i + 1..n {
                let d = across(pads[j].0 - pads[i].0).length() as f64;
                if across(pads[i].1).dot(across(pads[j].1)) < 0.0 && d > span.0 {
                    span = (d, (i, j));
                }
            }
        }
        let (open_span_m, span_fingers, span_direction) = if span.0 > 0.0 {
            let (i, j) = span.1;
            (span.0, span.1, across(pads[j].0 - pads[i].0).normalize().to_array())
        } else {
            let (i, r) = fingers.iter().enumerate().map(|(i, f)| (i, f.open_radius_m)).fold((0, 0.0), |a, b| if b.1 > a.1 { b } else { a });
            (2.0 * r, (i, i), (-across(pads[i].0)).normalize_or_zero().to_array())
        };
        Plausibility {
            grip_force_n,
            free_closing_time_s: self.params.command_max / self.params.closing_speed_g_per_s,
            open_span_m,
            span_fingers,
            span_direction,
            fingers,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shipped_hands_spans_and_pad_forces_are_their_datasheets() {
        let h = HandModel::shipped("robotiq_2f85").unwrap();
        let p = h.plausibility(60.0);
        assert!((p.open_span_m - 0.085).abs() < 5e-4, "2F-85 open span {}", p.open_span_m);
        assert!((p.free_closing_time_s - 255.0 / 450.0).abs() < 1e-12);
        for f in &p.fingers {
            // the proximal lever of docs/hands.md, and a pad force near the grip force
            assert!((f.joints[0].lever_m - 0.0751).abs() < 5e-4, "{} lever {}", f.name, f.joints[0].lever_m);
            assert!(f.joints.iter().all(|j| j.pad_force_n >= 60.0 - 1e-6 && j.pad_force_n < 120.0), "{f:?}");
        }
        let b = HandModel::shipped("barrett_bh8_282").unwrap().plausibility(15.0);
        // the pads 261 mm apart along x, 25 mm apart along y (f1 beside the thumb's axis)
        assert!((b.open_span_m - 0.261f64.hypot(0.025)).abs() < 1e-3, "Barrett open span {}", b.open_span_m);
        assert_eq!(b.span_fingers, (0, 2));
        let r = HandModel::default().plausibility(30.0);
        assert!((r.open_span_m - 0.175).abs() < 0.01, "RobotiQ open span {}", r.open_span_m);
        assert_eq!(h.plausibility(60.0), p);
    }
}
