//! Signed distance between the hand and the object, and its gradient.
//!
//! The distance is the smallest over the hand's boxes: positive when apart (closest points),
//! the negative penetration depth when a box crosses the surface (parry's contact), and minus
//! the distance to the surface when a box lies wholly inside a closed object.
//!
//! The gradient is with respect to a twist xi = (v, w) applied on the left to the hand pose in
//! the object frame, T' = exp(xi) T: a hand point p moves by v + w x p, so with n the unit
//! direction in which the hand must move to increase the distance and p the hand's witness point,
//! d(distance)/dv = n and d(distance)/dw = p x n. It is exact where the closest features do not
//! change (the distance is smooth there).

use crate::hand::PlacedBox;
use crate::object::ObjectShape;
use rapier3d::math::{Pose, Vector};
use rapier3d::parry::query::{self, ClosestPoints};

/// Distance of the hand to the object at one pose.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HandDistance {
    /// Signed distance (m).
    pub distance: f32,
    /// Gradient w.r.t. the twist (v, w) in the object frame.
    pub gradient: [f32; 6],
    /// Index (into the boxes) of the box that is closest.
    pub closest_box: usize,
    /// Witness points on the hand and on the object (object frame).
    pub hand_point: Vector,
    pub object_point: Vector,
}

fn signed_box_distance(obj: &ObjectShape, world: &Pose, b: &PlacedBox) -> Option<(f32, Vector, Vector, Vector)> {
    let id = Pose::IDENTITY;
    let mesh = &*obj.mesh;
    // parry's composite `closest_points` may stop at a near-closest triangle; `distance` is exact
    // and names the triangle, whose witness points then come from a convex-convex query.
    let sd = query::distance(world, &b.cuboid, &id, mesh).ok()?;
    if sd.distance > 0.0 {
        let tri = mesh.triangle(sd.subshape2);
        let ClosestPoints::WithinMargin(ph, po) = query::closest_points(world, &b.cuboid, &id, &tri, f32::MAX).ok()? else {
            return None;
        };
        let d = sd.distance;
        let n = (ph - po) / (ph - po).length().max(1e-12);
        if obj.contains(world.translation) {
            // wholly inside: the way out is toward the nearest surface point
            Some((-d, -n, ph, po))
        } else {
            Some((d, n, ph, po))
        }
    } else {
        let c = query::contact(world, &b.cuboid, &id, mesh, 0.0).ok()??;
        // normal1 points out of the box toward the object: the hand must move along -normal1.
        Some((c.dist.min(0.0), -c.normal1, c.point1, c.point2))
    }
}

/// Signed distance and gradient of the hand (given `boxes` in the hand frame) at `hand_pose`.
pub fn hand_distance(obj: &ObjectShape, hand_pose: &Pose, boxes: &[PlacedBox]) -> HandDistance {
    let mut best: Option<(usize, (f32, Vector, Vector, Vector))> = None;
    for (i, b) in boxes.iter().enumerate() {
        let world = *hand_pose * b.pose;
        // lower bound of this box's distance: skip it if it cannot beat the best so far
        let lower = world.translation.length() - obj.radius - b.cuboid.half_extents.length();
        if let Some((_, (d, ..))) = best {
            if lower > d {
                continue;
            }
        }
        if let Some(r) = signed_box_distance(obj, &world, b) {
            if best.is_none_or(|(_, (d, ..))| r.0 < d) {
                best = Some((i, r));
            }
        }
    }
    let (i, (d, n, ph, po)) = best.expect("closest points with an unbounded margin always answer");
    let w = ph.cross(n);
    HandDistance { distance: d, gradient: [n.x, n.y, n.z, w.x, w.y, w.z], closest_box: i, hand_point: ph, object_point: po }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hand::HandModel;
    use rapier3d::math::Rotation;
    use rapier3d::parry::shape::Cuboid;

    fn cube(s: f64) -> ObjectShape {
        let (v, f) = ObjectShape::box_mesh([s, s, s]);
        ObjectShape::new(&v, &f).unwrap()
    }

    fn small_box() -> Vec<PlacedBox> {
        vec![PlacedBox { link: 0, pose: Pose::IDENTITY, cuboid: Cuboid::new(Vector::new(0.01, 0.02, 0.03)) }]
    }

    #[test]
    fn face_to_face_distance_is_analytic() {
        let o = cube(0.1);
        let b = small_box();
        let r = hand_distance(&o, &Pose::from_translation(Vector::new(0.08, 0.0, 0.0)), &b);
        assert!((r.distance - 0.02).abs() < 1e-6, "{}", r.distance);
        assert!((Vector::new(r.gradient[0], r.gradient[1], r.gradient[2]) - Vector::X).length() < 1e-5);
        // penetrating by 5 mm
        let r = hand_distance(&o, &Pose::from_translation(Vector::new(0.055, 0.0, 0.0)), &b);
        assert!((r.distance + 0.005).abs() < 1e-5, "{}", r.distance);
        assert!(r.gradient[0] > 0.99);
        // wholly inside: 0.05 - 0.03 - 0.01 = 0.01 from the x faces... nearest is z (0.05-0.03=0.02)? no: x gap 0.04, y 0.03, z 0.02
        let r = hand_distance(&o, &Pose::IDENTITY, &b);
        assert!((r.distance + 0.02).abs() < 1e-5, "{} {:?} {:?}", r.distance, r.hand_point, r.object_point);
        assert!(r.gradient[2].abs() > 0.99);
    }

    #[test]
    fn gradient_matches_finite_differences() {
        let h = HandModel::robotiq();
        let o = cube(0.06);
        let pose = Pose::from_parts(Vector::new(0.02, -0.03, -0.2), Rotation::from_scaled_axis(Vector::new(0.3, -0.2, 0.1)));
        let r = hand_distance(&o, &pose, h.open_boxes());
        assert!(r.distance > 0.0);
        let eps = 1e-3f32;
        for k in 0..6 {
            let mut xi = [0.0f32; 6];
            xi[k] = eps;
            let step = |s: f32| {
                let v = Vector::new(xi[0], xi[1], xi[2]) * s;
                let w = Vector::new(xi[3], xi[4], xi[5]) * s;
                // left-applied twist: rotation about the object origin, then translation
                Pose::from_parts(v, Rotation::from_scaled_axis(w)) * pose
            };
            let fd = (hand_distance(&o, &step(1.0), h.open_boxes()).distance - hand_distance(&o, &step(-1.0), h.open_boxes()).distance) / (2.0 * eps);
            assert!((fd - r.gradient[k]).abs() < 2e-3 * (1.0 + r.gradient[k].abs()), "component {k}: fd {fd} vs {}", r.gradient[k]);
        }
    }
}
