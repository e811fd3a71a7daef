//! Signed distance between the hand and the object, and its gradient.
//!
//! The distance is the smallest over the hand's shapes: positive when apart (closest points),
//! the negative penetration depth when a shape crosses the surface (parry's contact), and minus
//! the distance to the surface when a shape lies wholly inside a closed object. Boxes and the
//! convex pieces of meshes are measured exactly in f64; a cylinder or sphere by parry (f32 GJK,
//! about 1e-3 relative).
//!
//! The gradient is with respect to a twist xi = (v, w) applied on the left to the hand pose in
//! the object frame, T' = exp(xi) T: a hand point p moves by v + w x p, so with n the unit
//! direction in which the hand must move to increase the distance and p the hand's witness point,
//! d(distance)/dv = n and d(distance)/dw = p x n. It is exact where the closest features do not
//! change (the distance is smooth there).

use crate::hand::PlacedBox;
use crate::object::ObjectShape;
use crate::urdf::Round;
use rapier3d::math::{Pose, Vector};
use rapier3d::parry::partitioning::BvhNode;
use rapier3d::parry::query;

use crate::collision::crosses_surface;
use crate::obb::{add, d2, dot, obb_aabb_gap, scale, sub, v32, v64, Box64, V3};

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

/// Closest point of triangle (a, b, c) to p (Ericson, Real-Time Collision Detection, 5.1.5).
pub(crate) fn closest_on_triangle(p: V3, a: V3, b: V3, c: V3) -> V3 {
    let (ab, ac, ap) = (sub(b, a), sub(c, a), sub(p, a));
    let (d1, d2_) = (dot(ab, ap), dot(ac, ap));
    if d1 <= 0.0 && d2_ <= 0.0 {
        return a;
    }
    let bp = sub(p, b);
    let (d3, d4) = (dot(ab, bp), dot(ac, bp));
    if d3 >= 0.0 && d4 <= d3 {
        return b;
    }
    let vc = d1 * d4 - d3 * d2_;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return add(a, scale(ab, d1 / (d1 - d3)));
    }
    let cp = sub(p, c);
    let (d5, d6) = (dot(ab, cp), dot(ac, cp));
    if d6 >= 0.0 && d5 <= d6 {
        return c;
    }
    let vb = d5 * d2_ - d1 * d6;
    if vb <= 0.0 && d2_ >= 0.0 && d6 <= 0.0 {
        return add(a, scale(ac, d2_ / (d2_ - d6)));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        return add(b, scale(sub(c, b), (d4 - d3) / ((d4 - d3) + (d5 - d6))));
    }
    let denom = 1.0 / (va + vb + vc);
    add(a, add(scale(ab, vb * denom), scale(ac, vc * denom)))
}

/// Closest points of segments [p1, q1] and [p2, q2] (Ericson 5.1.9).
pub(crate) fn closest_segments(p1: V3, q1: V3, p2: V3, q2: V3) -> (V3, V3) {
    let (d1, d2v, r) = (sub(q1, p1), sub(q2, p2), sub(p1, p2));
    let (a, e, f) = (dot(d1, d1), dot(d2v, d2v), dot(d2v, r));
    let eps = 1e-18;
    let (s, t);
    if a <= eps && e <= eps {
        return (p1, p2);
    }
    if a <= eps {
        s = 0.0;
        t = (f / e).clamp(0.0, 1.0);
    } else {
        let c = dot(d1, r);
        if e <= eps {
            t = 0.0;
            s = (-c / a).clamp(0.0, 1.0);
        } else {
            let b = dot(d1, d2v);
            let denom = a * e - b * b;
            let mut s0 = if denom > eps { ((b * f - c * e) / denom).clamp(0.0, 1.0) } else { 0.0 };
            let mut t0 = (b * s0 + f) / e;
            if t0 < 0.0 {
                t0 = 0.0;
                s0 = (-c / a).clamp(0.0, 1.0);
            } else if t0 > 1.0 {
                t0 = 1.0;
                s0 = ((b - c) / a).clamp(0.0, 1.0);
            }
            s = s0;
            t = t0;
        }
    }
    (add(p1, scale(d1, s)), add(p2, scale(d2v, t)))
}

/// Exact closest points (on the box, on the triangle) of a box and a triangle that do not
/// intersect: the minimum over vertex-face and edge-edge feature pairs.
fn box_triangle_closest(b: &Box64, t: [V3; 3]) -> (f64, V3, V3) {
    let mut best = (f64::INFINITY, b.c, t[0]);
    let mut consider = |pb: V3, pt: V3| {
        let d = d2(pb, pt);
        if d < best.0 {
            best = (d, pb, pt);
        }
    };
    let verts: [V3; 8] = std::array::from_fn(|i| b.vertex(i));
    for &v in &verts {
        consider(v, closest_on_triangle(v, t[0], t[1], t[2]));
    }
    for &v in &t {
        consider(b.closest(v), v);
    }
    for i in 0..8 {
        for k in 0..3 {
            let j = i | (1 << k);
            if j == i {
                continue;
            }
            for e in 0..3 {
                let (pb, pt) = closest_segments(verts[i], verts[j], t[e], t[(e + 1) % 3]);
                consider(pb, pt);
            }
        }
    }
    (best.0.sqrt(), best.1, best.2)
}

/// The closest (box, triangle) pair of a hand that does not intersect the surface: for every
/// box a closer-child-first branch-and-bound over the mesh's BVH (parry's `find_best`), pruning
/// nodes whose separating-axis gap to the box exceeds the best exact distance so far (shared by
/// all boxes, nearest box first). Exact in f64 (parry's f32 GJK stops at a relative gap of
/// ~3.5e-3, too coarse for finite-difference-accurate gradients); only the pruning is in f32.
fn closest_disjoint(obj: &ObjectShape, world: &[Pose], boxes: &[PlacedBox]) -> (usize, f64, V3, V3) {
    let mesh = &*obj.mesh;
    let bvh = mesh.bvh();
    let all = mesh.local_aabb();
    let bxs: Vec<Box64> = world.iter().zip(boxes).map(|(w, b)| Box64::new(w, b)).collect();
    let gaps: Vec<f64> = bxs.iter().map(|b| obb_aabb_gap(b, &all)).collect();
    let mut order: Vec<usize> = (0..boxes.len()).collect();
    order.sort_by(|&i, &j| gaps[i].total_cmp(&gaps[j]));
    let best = std::cell::Cell::new((usize::MAX, f64::INFINITY, [0.0; 3], [0.0; 3]));
    // f32 pruning must never drop a candidate the f64 comparison would keep
    let lower = |g: f64| (g * (1.0 - 1e-6) - 1e-9).max(0.0) as f32;
    for &i in &order {
        if gaps[i] >= best.get().1 {
            continue;
        }
        let placed = match boxes[i].round {
            Some(Round::Convex(piece)) => Some(piece.placed(&world[i])),
            _ => None,
        };
        if boxes[i].round.is_some() && placed.is_none() {
            // the bounding box's gap above is a lower bound of the shape's distance
            if let Some((d, ph, po)) = round_closest(obj, &world[i], &boxes[i]) {
                if d < best.get().1 {
                    best.set((i, d, ph, po));
                }
            }
            continue;
        }
        let bx = &bxs[i];
        let bound = best.get().1;
        let max_cost = if bound.is_finite() { (bound * (1.0 + 1e-6) + 1e-9) as f32 } else { f32::MAX };
        bvh.find_best(
            max_cost,
            |node: &BvhNode, _| lower(obb_aabb_gap(bx, &node.aabb())),
            |t, _| {
                let tri = mesh.triangle(t);
                let tri = [v64(tri.a), v64(tri.b), v64(tri.c)];
                // a cheap bound first: most leaves the BVH cannot prune are no closer than the best
                let lb = bx.gap_to_triangle(tri);
                if lb >= best.get().1 {
                    return Some(lb as f32);
                }
                // a convex piece: exact as a box is (its bounding box gave the bounds above)
                let (d, ph, po) = match &placed {
                    Some(p) => p.closest_to_triangle(tri),
                    None => box_triangle_closest(bx, tri),
                };
                if d < best.get().1 {
                    best.set((i, d, ph, po));
                }
                Some(d as f32)
            },
        );
    }
    best.get()
}

/// The distance and closest points (hand, object) of a round shape at `world` that does not
/// cross the surface: the nearest triangle by branch-and-bound over the BVH (its bounding box's
/// gap the lower bound), each triangle measured by parry (None if none is found).
fn round_closest(obj: &ObjectShape, world: &Pose, b: &PlacedBox) -> Option<(f64, V3, V3)> {
    let mesh = &*obj.mesh;
    let bound = Box64::new(world, b);
    let best = std::cell::Cell::new(None::<(f64, V3, V3)>);
    mesh.bvh().find_best(
        f32::MAX,
        |node: &BvhNode, _| (obb_aabb_gap(&bound, &node.aabb()) * (1.0 - 1e-6) - 1e-9).max(0.0) as f32,
        |t, _| {
            let tri = mesh.triangle(t);
            let cp = b.with_shape(|s| query::closest_points(world, s, &Pose::IDENTITY, &tri, f32::MAX));
            let Ok(query::ClosestPoints::WithinMargin(ph, po)) = cp else { return None };
            let d = (po - ph).length() as f64;
            if best.get().is_none_or(|x| d < x.0) {
                best.set(Some((d, v64(ph), v64(po))));
            }
            Some(d as f32)
        },
    );
    best.get()
}

/// Signed distance and gradient of the hand (given `boxes` in the hand frame) at `hand_pose`.
pub fn hand_distance(obj: &ObjectShape, hand_pose: &Pose, boxes: &[PlacedBox]) -> HandDistance {
    let world: Vec<Pose> = boxes.iter().map(|b| *hand_pose * b.pose).collect();
    let id = Pose::IDENTITY;
    let mesh = &*obj.mesh;
    let crossing: Vec<usize> = (0..boxes.len()).filter(|&i| crosses_surface(obj, &world[i], &boxes[i])).collect();
    // boxes wholly inside a closed object (they cross no triangle)
    let inside: Vec<usize> = (0..boxes.len()).filter(|i| !crossing.contains(i) && obj.contains(world[*i].translation)).collect();
    let (i, d, n, ph, po) = if crossing.is_empty() && inside.is_empty() {
        let (i, d, ph, po) = closest_disjoint(obj, &world, boxes);
        let n = scale(sub(ph, po), 1.0 / d.max(1e-300));
        (i, d as f32, v32(n), v32(ph), v32(po))
    } else {
        // intersecting: the deepest box decides. A crossing box: parry's contact (EPA)
        // penetration; a box inside: minus its distance to the surface, the way out toward it.
        let mut best: Option<(usize, f32, Vector, Vector, Vector)> = None;
        let mut consider = |c: (usize, f32, Vector, Vector, Vector)| {
            if best.is_none_or(|b| c.1 < b.1) {
                best = Some(c);
            }
        };
        for &i in &crossing {
            if let Ok(Some(c)) = boxes[i].with_shape(|s| query::contact(&world[i], s, &id, mesh, 0.0)) {
                // normal1 points out of the box toward the object: the hand must move along -normal1.
                consider((i, c.dist.min(0.0), -c.normal1, c.point1, c.point2));
            }
        }
        for &i in &inside {
            let (_, d, ph, po) = closest_disjoint(obj, &world[i..=i], &boxes[i..=i]);
            let out = scale(sub(po, ph), 1.0 / d.max(1e-300));
            consider((i, -d as f32, v32(out), v32(ph), v32(po)));
        }
        let c = crossing.first().or(inside.first()).copied().unwrap_or(0);
        best.unwrap_or((c, 0.0, Vector::Z, world[c].translation, world[c].translation))
    };
    let w = ph.cross(n);
    HandDistance { distance: d, gradient: [n.x, n.y, n.z, w.x, w.y, w.z], closest_box: i, hand_point: ph, object_point: po }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::math::twist_step;

    /// The exact distance of a box and a triangle that do not intersect (for other modules' tests).
    pub(crate) fn box_triangle_distance(b: &Box64, t: [V3; 3]) -> f64 {
        box_triangle_closest(b, t).0
    }
    use crate::hand::HandModel;
    use rapier3d::math::Rotation;
    use rapier3d::parry::shape::Cuboid;

    fn cube(s: f64) -> ObjectShape {
        let (v, f) = ObjectShape::box_mesh([s, s, s]);
        ObjectShape::new(&v, &f).unwrap()
    }

    fn small_box() -> Vec<PlacedBox> {
        vec![PlacedBox { link: 0, pose: Pose::IDENTITY, cuboid: Cuboid::new(Vector::new(0.01, 0.02, 0.03)), round: None }]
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
        let h = HandModel::default();
        let o = cube(0.06);
        let pose = Pose::from_parts(Vector::new(0.02, -0.03, -0.2), Rotation::from_scaled_axis(Vector::new(0.3, -0.2, 0.1)));
        let r = hand_distance(&o, &pose, h.open_boxes());
        assert!(r.distance > 0.0);
        let eps = 1e-3f32;
        for k in 0..6 {
            let step = |s: f32| twist_step(&pose, k, eps * s);
            let fd = (hand_distance(&o, &step(1.0), h.open_boxes()).distance - hand_distance(&o, &step(-1.0), h.open_boxes()).distance)
                / (2.0 * eps);
            assert!((fd - r.gradient[k]).abs() < 2e-3 * (1.0 + r.gradient[k].abs()), "component {k}: fd {fd} vs {}", r.gradient[k]);
        }
    }

    #[test]
    fn branch_and_bound_finds_the_brute_force_closest_triangle() {
        // every box of the open hand against every triangle of a 9k-triangle torus, at 50
        // random poses around it that touch nothing: the pruned search returns the exact minimum
        let obj = crate::obb::tests::torus(0.05, 0.015, 96, 48);
        let boxes = HandModel::default().open_boxes().to_vec();
        let mut rng = crate::rng::Rng::for_item(2, 0, 0);
        let mut checked = 0;
        while checked < 50 {
            let pose = Pose::from_parts(rng.direction() * rng.range(0.05, 0.2) as f32, rng.rotation());
            if crate::collision::hand_intersects(&obj, &pose, &boxes) {
                continue;
            }
            let world: Vec<Pose> = boxes.iter().map(|b| pose * b.pose).collect();
            let (_, d, _, _) = closest_disjoint(&obj, &world, &boxes);
            let mut brute = f64::INFINITY;
            for (w, b) in world.iter().zip(&boxes) {
                let bx = Box64::new(w, b);
                for t in 0..obj.mesh.indices().len() as u32 {
                    let tri = obj.mesh.triangle(t);
                    brute = brute.min(box_triangle_closest(&bx, [v64(tri.a), v64(tri.b), v64(tri.c)]).0);
                }
            }
            assert!((d - brute).abs() < 1e-12, "pose {checked}: {d} vs {brute}");
            checked += 1;
        }
    }
}
