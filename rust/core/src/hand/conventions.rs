//! The conventions of docs/hands.md, checked at load rather than assumed: the fingers stand in
//! front of the palm along the approach, command 0 is open, closing (0 to `command_max`,
//! unobstructed) moves each pad toward the approach axis, and each pad's normal faces the grasp
//! from open to closed. A violation names the finger and the number.

use super::HandModel;
use crate::error::{Error, Result};
use rapier3d::math::{Pose, Vector};

/// Commands sampled over the stroke: `command_max` x k / SAMPLES.
pub const SAMPLES: usize = 32;
/// The least inward travel (m) of a pad over the stroke that counts as closing, and the most
/// outward travel that still counts as open at command 0.
pub const TRAVEL_TOLERANCE_M: f32 = 1e-3;
/// A pad nearer the approach axis than this (m) at command 0 has no direction to close in.
pub const MIN_OPEN_RADIUS_M: f32 = 1e-3;
/// The least cosine between a pad's normal and the direction toward the approach axis (84 deg).
pub const MIN_NORMAL_COS: f32 = 0.1;
/// A pad counts as closed once it has covered this fraction of its way to the approach axis; past
/// it a curling fingertip may turn its pad away (the Barrett's does, as the real one's).
pub const CLOSED_FRACTION: f32 = 0.75;

impl HandModel {
    /// Each finger's pad centre and normal (hand frame) at commands `g` on every finger.
    pub fn pads_at(&self, g: f64) -> Vec<(Vector, Vector)> {
        let poses = self.link_poses(&self.joint_angles(&vec![g; self.fingers.len()], self.posture_default));
        self.pads_in(&poses)
    }

    /// Each finger's pad centre and normal (hand frame) at link poses `poses`.
    pub fn pads_in(&self, poses: &[Pose]) -> Vec<(Vector, Vector)> {
        self.fingers.iter().map(|f| f.pad.placed(&poses[*f.links.last().expect("a finger has joints")])).collect()
    }

    /// The centre of the palm link's collision shapes (or its origin), in the hand frame.
    pub fn palm_centre(&self) -> Vector {
        let boxes = &self.urdf.links[self.palm].boxes;
        if boxes.is_empty() {
            return self.palm_pose.translation;
        }
        boxes.iter().map(|b| (self.palm_pose * b.origin).translation).sum::<Vector>() / boxes.len() as f32
    }

    /// The conventions, checked (module doc).
    pub(super) fn check_conventions(&self) -> Result<()> {
        let gmax = self.params.command_max;
        let pads: Vec<Vec<(Vector, Vector)>> = (0..=SAMPLES).map(|k| self.pads_at(gmax * k as f64 / SAMPLES as f64)).collect();
        let palm = self.palm_centre();
        let command = |k: usize| gmax * k as f64 / SAMPLES as f64;
        for (fi, f) in self.fingers.iter().enumerate() {
            let bad = |m: String| Err(Error::Hand(format!("finger {}: {m}", f.name)));
            let (c0, _) = pads[0][fi];
            if c0.z <= palm.z {
                return bad(format!(
                    "its pad lies behind the palm along the approach (pad z = {:.4} m, the palm's centre z = {:.4} m, hand frame): the fingers must point along +z (is palm.approach reversed?)",
                    c0.z, palm.z
                ));
            }
            let radial = Vector::new(c0.x, c0.y, 0.0);
            let d0 = radial.length();
            if d0 < MIN_OPEN_RADIUS_M {
                return bad(format!(
                    "its pad is {:.2} mm from the approach axis at command 0: an open finger's pad must stand off the axis, which it closes toward",
                    d0 * 1e3
                ));
            }
            let inward = -radial / d0;
            let travel: Vec<f32> = pads.iter().map(|p| (p[fi].0 - c0).dot(inward)).collect();
            let (kmax, tmax) = extreme(&travel, f32::max);
            if tmax < TRAVEL_TOLERANCE_M {
                let last = travel[SAMPLES];
                return bad(format!(
                    "closing moves its pad away from the grasp: {:+.1} mm toward the approach axis at command {} of {} (at most {:+.1} mm, at command {}); check the curves' signs and the joint axes",
                    last * 1e3,
                    gmax,
                    gmax,
                    tmax * 1e3,
                    command(kmax)
                ));
            }
            let (kmin, tmin) = extreme(&travel, f32::min);
            if tmin < -TRAVEL_TOLERANCE_M {
                return bad(format!(
                    "is not open at command 0: its pad is {:.1} mm farther from the approach axis at command {} than at 0; a finger's curves start at its open end",
                    -tmin * 1e3,
                    command(kmin)
                ));
            }
            let closed = travel.iter().position(|&t| t >= CLOSED_FRACTION * d0).unwrap_or(SAMPLES);
            for (k, p) in pads.iter().enumerate().take(closed + 1) {
                let cos = p[fi].1.dot(inward);
                if cos < MIN_NORMAL_COS {
                    let how = if cos < 0.0 { "points away from" } else { "does not face" };
                    return bad(format!(
                        "the pad's normal {how} the grasp (cos = {cos:.2} at command {}, with the direction toward the approach axis; it must be at least {MIN_NORMAL_COS} from open to closed): name the pad's face in the actuation file",
                        command(k)
                    ));
                }
            }
        }
        Ok(())
    }
}

/// The index and value of the extreme of `v` under `pick` (`f32::max` or `f32::min`), the first
/// one on ties.
fn extreme(v: &[f32], pick: fn(f32, f32) -> f32) -> (usize, f32) {
    let best = v.iter().copied().fold(v[0], pick);
    (v.iter().position(|&x| x == best).unwrap_or(0), best)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hand::actuation::tests::edited;
    use crate::hand::SHIPPED;
    use serde_json::json;

    fn refused(urdf: &str, actuation: &str) -> String {
        HandModel::from_text(urdf, actuation).unwrap_err().to_string()
    }

    #[test]
    fn the_shipped_hands_keep_the_conventions_and_their_default_pads() {
        for s in SHIPPED {
            let h = HandModel::shipped(s.name).unwrap(); // the conventions checked at load
            if s.actuation.contains("\"pad\"") {
                continue; // the vendors' hands name their pads
            }
            let name = s.name;
            for f in &h.fingers {
                // the default pad: the +y face of the last phalanx's first box
                let b = &h.urdf.links[*f.links.last().unwrap()].boxes[0];
                assert_eq!(f.pad.point, b.origin * Vector::new(0.0, b.half_extents.y, 0.0), "{name} {}", f.name);
                assert!((f.pad.normal - b.origin.rotation * Vector::Y).length() < 1e-6);
            }
        }
    }

    #[test]
    fn a_flipped_joint_axis_a_pad_on_the_back_and_a_reversed_approach_are_refused_by_finger() {
        let (urdf, act) = (SHIPPED[1].urdf, SHIPPED[1].actuation);
        let flipped = urdf.replacen(r#"<axis xyz="0 0 1"/>"#, r#"<axis xyz="0 0 -1"/>"#, 1);
        assert_ne!(flipped, urdf);
        let e = refused(&flipped, act);
        assert!(e.contains("finger left: closing moves its pad away from the grasp: -"), "{e}");
        let e = refused(urdf, &edited("/fingers/1/pad", json!({"face": "-y"})));
        assert!(e.contains("finger right: the pad's normal points away from the grasp (cos = -1.00 at command 0"), "{e}");
        let e = refused(urdf, &edited("/palm/approach", json!([0, 0, -1])));
        assert!(e.contains("finger left: its pad lies behind the palm along the approach"), "{e}");
        // the pad named as the shipped default, or as its point and normal, is the same pad
        let named = HandModel::from_text(urdf, &edited("/fingers/0/pad", json!({"link": "left_distal", "box": 0, "face": "+y"}))).unwrap();
        let shipped = HandModel::from_text(urdf, act).unwrap();
        assert!((named.fingers[0].pad.point - shipped.fingers[0].pad.point).length() < 1e-7);
        let p = shipped.fingers[0].pad.point;
        let pn = json!({"point": [p.x, p.y, p.z], "normal": [0.0, 1.0, 0.0]});
        let by_point = HandModel::from_text(urdf, &edited("/fingers/0/pad", pn)).unwrap();
        assert!((by_point.fingers[0].pad.point - p).length() < 1e-7);
    }

    #[test]
    fn a_pad_on_a_fixed_link_that_the_reader_merged_is_placed_in_that_links_frame() {
        let (urdf, act) = (SHIPPED[1].urdf, SHIPPED[1].actuation);
        let shipped = HandModel::from_text(urdf, act).unwrap();
        let pad = shipped.fingers[0].pad;
        // a vendor-style pad frame: a fixed link at the pad's centre, turned 90 deg about z
        let (p, q) = (pad.point, rapier3d::math::Rotation::from_rotation_z(std::f32::consts::FRAC_PI_2));
        let frame = format!(
            r#"<link name="left_pad_frame"/><joint name="left_pad_joint" type="fixed"><parent link="left_distal"/><child link="left_pad_frame"/><origin xyz="{} {} {}" rpy="0 0 1.5707963267948966"/></joint></robot>"#,
            p.x, p.y, p.z
        );
        let vendor = urdf.replace("</robot>", &frame);
        let n = q.inverse() * pad.normal;
        let named = json!({"link": "left_pad_frame", "point": [0.0, 0.0, 0.0], "normal": [n.x, n.y, n.z]});
        let h = HandModel::from_text(&vendor, &edited("/fingers/0/pad", named)).unwrap();
        assert!((h.fingers[0].pad.point - pad.point).length() < 1e-6, "{:?} vs {:?}", h.fingers[0].pad, pad);
        assert!((h.fingers[0].pad.normal - pad.normal).length() < 1e-6);
    }

    #[test]
    fn a_finger_that_opens_before_it_closes_is_not_open_at_command_0() {
        let jaw = include_str!("../../../../tests/hands/my_jaw.urdf");
        let act = include_str!("../../../../tests/hands/my_jaw.hand.json");
        let opens_first = act.replace(r#"{"g": [0, 255], "m": [0, 0.05]}"#, r#"{"g": [0, 100, 255], "m": [0.02, 0, 0.05]}"#);
        assert_ne!(opens_first, act);
        let e = refused(jaw, &opens_first);
        assert!(e.contains("finger left: is not open at command 0: its pad is 19."), "{e}");
        // the jaw's default pad (its box's +y face) is the side of the jaw, which the loader refuses
        let default_pads = act.replace(r#", "pad": {"face": "+x"}"#, "");
        assert!(refused(jaw, &default_pads).contains("finger left: the pad's normal points away from the grasp"));
        let up = act.replace(r#""pad": {"face": "+x"}"#, r#""pad": {"point": [0, 0, 0.055], "normal": [0, 0, 1]}"#);
        let e = refused(jaw, &up);
        assert!(e.contains("finger left: the pad's normal does not face the grasp (cos = 0.00 at command 0"), "{e}");
    }

    #[test]
    fn the_verdict_does_not_hang_on_where_the_palm_origin_is_put() {
        let (urdf, _) = (SHIPPED[1].urdf, SHIPPED[1].actuation);
        for x in [-0.035, 0.035] {
            HandModel::from_text(urdf, &edited("/palm/origin", json!([x, 0.0, 0.0]))).unwrap();
        }
        for z in [-0.035, 0.035] {
            HandModel::from_text(urdf, &edited("/palm/origin", json!([0.0, 0.0, z]))).unwrap();
        }
    }
}
