//! Hand-object intersection: the test that qualified-grasp sampling is made of.
//!
//! A box intersects the object when it crosses the surface (the solid box against the mesh
//! triangles by separating axes, so a triangle inside the box counts; `obb`) or lies inside a
//! closed object; a cylinder or sphere of the hand, by parry's intersection test against the mesh
//! or lying inside.

use crate::hand::PlacedBox;
use crate::obb::{box_crosses_mesh, box_crosses_triangle, obb_aabb_gap, v64, Box64};
use crate::object::ObjectShape;
use crate::urdf::Round;
use rapier3d::math::Pose;
use rapier3d::parry::query;

/// Whether one box at `pose` (object frame) intersects the object.
pub fn box_intersects(obj: &ObjectShape, pose: &Pose, b: &PlacedBox) -> bool {
    let world = *pose * b.pose;
    // bounding-sphere reject
    if world.translation.length() > obj.radius + b.cuboid.half_extents.length() {
        return false;
    }
    crosses_surface(obj, &world, b) || obj.contains(world.translation)
}

/// Whether shape `b`, at `world` (object frame), crosses the object's surface: boxes by the
/// separating-axis test, as are the convex pieces of meshes; cylinders and spheres by parry's
/// intersection test against the mesh.
pub fn crosses_surface(obj: &ObjectShape, world: &Pose, b: &PlacedBox) -> bool {
    if b.round.is_none() {
        return box_crosses_mesh(&obj.mesh, &Box64::new(world, b));
    }
    if let Some(Round::Convex(piece)) = b.round {
        // exact in f64, as boxes are: the bounding box's test first, then the piece's axes
        let (bound, placed) = (Box64::new(world, b), piece.placed(world));
        let mesh = &*obj.mesh;
        return mesh.bvh().leaves(|node| obb_aabb_gap(&bound, &node.aabb()) <= 0.0).any(|t| {
            let tri = mesh.triangle(t);
            let tri = [v64(tri.a), v64(tri.b), v64(tri.c)];
            box_crosses_triangle(&bound, tri) && placed.crosses_triangle(tri)
        });
    }
    // triangle by triangle (the mesh as a surface, as for boxes), where the bounding box reaches
    let bound = Box64::new(world, b);
    let mesh = &*obj.mesh;
    mesh.bvh().leaves(|node| obb_aabb_gap(&bound, &node.aabb()) <= 0.0).any(|t| {
        let tri = mesh.triangle(t);
        b.with_shape(|s| query::intersection_test(world, s, &Pose::IDENTITY, &tri).is_ok_and(|r| r.intersecting))
    })
}

/// Whether any of `boxes` (hand frame) intersects the object when the hand is at `hand_pose`.
pub fn hand_intersects(obj: &ObjectShape, hand_pose: &Pose, boxes: &[PlacedBox]) -> bool {
    boxes.iter().any(|b| box_intersects(obj, hand_pose, b))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hand::HandModel;
    use rapier3d::math::Vector;
    use rapier3d::parry::shape::Cuboid;

    fn unit_box() -> PlacedBox {
        PlacedBox { link: 0, pose: Pose::IDENTITY, cuboid: Cuboid::new(Vector::splat(0.01)), round: None }
    }

    #[test]
    fn box_against_box_object() {
        let (v, f) = ObjectShape::box_mesh([0.1, 0.1, 0.1]);
        let o = ObjectShape::new(&v, &f).unwrap();
        let b = unit_box();
        // crossing the face x = 0.05
        assert!(box_intersects(&o, &Pose::from_translation(Vector::new(0.055, 0.0, 0.0)), &b));
        // inside the solid, away from the surface
        assert!(box_intersects(&o, &Pose::from_translation(Vector::ZERO), &b));
        // outside, 1 mm gap
        assert!(!box_intersects(&o, &Pose::from_translation(Vector::new(0.061, 0.0, 0.0)), &b));
    }

    #[test]
    fn object_inside_a_box_intersects() {
        let (v, f) = ObjectShape::box_mesh([0.01, 0.01, 0.01]);
        let o = ObjectShape::new(&v, &f).unwrap();
        let big = PlacedBox { link: 0, pose: Pose::IDENTITY, cuboid: Cuboid::new(Vector::splat(0.05)), round: None };
        assert!(box_intersects(&o, &Pose::IDENTITY, &big));
    }

    #[test]
    fn hand_far_away_is_free() {
        let h = HandModel::default();
        let (v, f) = ObjectShape::box_mesh([0.05, 0.05, 0.05]);
        let o = ObjectShape::new(&v, &f).unwrap();
        let far = Pose::from_translation(Vector::new(1.0, 0.0, 0.0));
        assert!(!hand_intersects(&o, &far, h.open_boxes()));
        assert!(!hand_intersects(&o, &far, h.closed_boxes()));
        assert!(hand_intersects(&o, &Pose::IDENTITY, h.open_boxes()));
    }
}
