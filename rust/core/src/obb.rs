//! Oriented boxes (the hand's) in f64 against axis-aligned boxes and triangles: the
//! separating-axis bounds and tests that the hand-object queries prune and decide with.

use crate::hand::PlacedBox;
use rapier3d::math::{Pose, Vector};
use rapier3d::parry::bounding_volume::Aabb;
use rapier3d::parry::shape::TriMesh;

pub(crate) type V3 = [f64; 3];

pub(crate) fn sub(a: V3, b: V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
pub(crate) fn add(a: V3, b: V3) -> V3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}
pub(crate) fn scale(a: V3, s: f64) -> V3 {
    [a[0] * s, a[1] * s, a[2] * s]
}
pub(crate) fn dot(a: V3, b: V3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
pub(crate) fn d2(a: V3, b: V3) -> f64 {
    let d = sub(a, b);
    dot(d, d)
}
pub(crate) fn v64(v: Vector) -> V3 {
    [v.x as f64, v.y as f64, v.z as f64]
}
pub(crate) fn v32(v: V3) -> Vector {
    Vector::new(v[0] as f32, v[1] as f32, v[2] as f32)
}

/// A box in the object frame, in f64: centre, unit axes, half extents.
pub(crate) struct Box64 {
    pub c: V3,
    pub axes: [V3; 3],
    pub h: V3,
}

impl Box64 {
    pub fn new(world: &Pose, b: &PlacedBox) -> Self {
        let r = world.rotation;
        Box64 {
            c: v64(world.translation),
            axes: [v64(r * Vector::X), v64(r * Vector::Y), v64(r * Vector::Z)],
            h: v64(b.cuboid.half_extents),
        }
    }
    pub fn vertex(&self, i: usize) -> V3 {
        let mut p = self.c;
        for k in 0..3 {
            let s = if i >> k & 1 == 1 { self.h[k] } else { -self.h[k] };
            p = add(p, scale(self.axes[k], s));
        }
        p
    }
    /// A point in the box's own frame (centre at the origin, axes along x, y, z).
    pub fn to_local(&self, p: V3) -> V3 {
        let d = sub(p, self.c);
        [dot(d, self.axes[0]), dot(d, self.axes[1]), dot(d, self.axes[2])]
    }

    /// A lower bound of the distance from the box to a triangle: the gap between the box and
    /// the triangle's bounding box in the box's own frame.
    pub fn gap_to_triangle(&self, t: [V3; 3]) -> f64 {
        let v = t.map(|p| self.to_local(p));
        let mut g2 = 0.0;
        for (k, &h) in self.h.iter().enumerate() {
            let x = v.map(|q| q[k]);
            let (lo, hi) = (x[0].min(x[1]).min(x[2]), x[0].max(x[1]).max(x[2]));
            let g = (lo - h).max(-h - hi).max(0.0);
            g2 += g * g;
        }
        g2.sqrt()
    }
    pub fn closest(&self, p: V3) -> V3 {
        let d = sub(p, self.c);
        let mut q = self.c;
        for k in 0..3 {
            q = add(q, scale(self.axes[k], dot(d, self.axes[k]).clamp(-self.h[k], self.h[k])));
        }
        q
    }
}

/// A lower bound of the distance between an oriented box and an axis-aligned box: the largest
/// gap between their projections on the 6 face normals of the two and on the line joining their
/// centres (separating-axis distances).
pub(crate) fn obb_aabb_gap(b: &Box64, a: &Aabb) -> f64 {
    let (amin, amax) = (v64(a.mins), v64(a.maxs));
    let ac = scale(add(amin, amax), 0.5);
    let ah = scale(sub(amax, amin), 0.5);
    let dc = sub(b.c, ac);
    // projection radii on a unit axis u: the AABB's sum_i |u_i| ah_i, the box's sum_j |u.axis_j| h_j
    let aabb_radius = |u: V3| u[0].abs() * ah[0] + u[1].abs() * ah[1] + u[2].abs() * ah[2];
    let box_radius = |u: V3| (0..3).map(|j| dot(u, b.axes[j]).abs() * b.h[j]).sum::<f64>();
    let mut gap = 0.0f64;
    for k in 0..3 {
        // world axis k
        let r = (0..3).map(|j| b.axes[j][k].abs() * b.h[j]).sum::<f64>();
        gap = gap.max(dc[k].abs() - r - ah[k]);
        // box axis k
        let ax = b.axes[k];
        gap = gap.max(dot(dc, ax).abs() - b.h[k] - aabb_radius(ax));
    }
    // the axis joining the centres: tight when the box is far in an oblique direction, where
    // the 6 face normals alone bound the distance by as little as 1/sqrt(3) of it
    let len = dot(dc, dc).sqrt();
    if len > 0.0 {
        let u = scale(dc, 1.0 / len);
        gap = gap.max(len - box_radius(u) - aabb_radius(u));
    }
    gap.max(0.0)
}

pub(crate) fn cross(a: V3, b: V3) -> V3 {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

/// Whether a (solid) box and a triangle intersect: no separating axis among the box's 3 face
/// normals, the triangle's normal and the 9 cross products of their edges (Akenine-Moller).
/// Touching counts as intersecting.
pub(crate) fn box_crosses_triangle(b: &Box64, t: [V3; 3]) -> bool {
    let v = t.map(|p| b.to_local(p)); // the triangle in the box's frame
    let separated = |axis: V3| {
        let r = b.h[0] * axis[0].abs() + b.h[1] * axis[1].abs() + b.h[2] * axis[2].abs();
        let p = [dot(v[0], axis), dot(v[1], axis), dot(v[2], axis)];
        p[0].min(p[1]).min(p[2]) > r || p[0].max(p[1]).max(p[2]) < -r
    };
    let e = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    if e.iter().any(|&a| separated(a)) {
        return false;
    }
    let f = [sub(v[1], v[0]), sub(v[2], v[1]), sub(v[0], v[2])];
    if separated(cross(f[0], f[1])) {
        return false;
    }
    // (a zero cross product of parallel edges separates nothing: every projection is 0)
    !e.iter().any(|&ei| f.iter().any(|&fj| separated(cross(ei, fj))))
}

/// Whether a box crosses the surface of a mesh: some triangle intersects it. Only the BVH
/// nodes that the box overlaps by the separating-axis bound are visited.
pub(crate) fn box_crosses_mesh(mesh: &TriMesh, b: &Box64) -> bool {
    mesh.bvh().leaves(|node| obb_aabb_gap(b, &node.aabb()) <= 0.0).any(|t| {
        let tri = mesh.triangle(t);
        box_crosses_triangle(b, [v64(tri.a), v64(tri.b), v64(tri.c)])
    })
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::object::ObjectShape;
    use crate::rng::Rng;
    use rapier3d::parry::query;
    use rapier3d::parry::shape::Cuboid;

    /// A torus (major radius R, minor r) of n x m quads, 2 n m triangles.
    pub(crate) fn torus(big: f64, small: f64, n: usize, m: usize) -> ObjectShape {
        let tau = std::f64::consts::TAU;
        let mut v = Vec::new();
        for i in 0..n {
            let a = tau * i as f64 / n as f64;
            for j in 0..m {
                let b = tau * j as f64 / m as f64;
                let rr = big + small * b.cos();
                v.push([rr * a.cos(), rr * a.sin(), small * b.sin()]);
            }
        }
        let id = |i: usize, j: usize| ((i % n) * m + j % m) as i64;
        let mut f = Vec::new();
        for i in 0..n {
            for j in 0..m {
                f.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
                f.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
            }
        }
        ObjectShape::new(&v, &f).unwrap()
    }

    #[test]
    fn box_mesh_crossing_agrees_with_parry() {
        // 20000 boxes of hand-phalanx sizes, anywhere from inside the tube to 3 cm off it
        let obj = torus(0.05, 0.015, 96, 48);
        let mut rng = Rng::for_item(1, 0, 0);
        let (mut hits, mut differ) = (0, Vec::new());
        for k in 0..20_000 {
            let h = Vector::new(rng.range(0.002, 0.04) as f32, rng.range(0.002, 0.04) as f32, rng.range(0.002, 0.02) as f32);
            let c = rng.direction() * rng.range(0.0, 0.1) as f32;
            let pose = Pose::from_parts(c, rng.rotation());
            let placed = PlacedBox { link: 0, pose: Pose::IDENTITY, cuboid: Cuboid::new(h), round: None };
            let ours = box_crosses_mesh(&obj.mesh, &Box64::new(&pose, &placed));
            let parry = query::intersection_test(&pose, &placed.cuboid, &Pose::IDENTITY, &*obj.mesh).unwrap().intersecting;
            hits += ours as usize;
            if ours != parry {
                differ.push(k);
            }
        }
        println!("20000 boxes: {hits} cross the torus; {} disagree with parry", differ.len());
        assert!(hits > 2000 && differ.is_empty(), "{differ:?}");
    }

    #[test]
    fn a_triangle_inside_a_box_or_touching_it_crosses_it() {
        let placed = PlacedBox { link: 0, pose: Pose::IDENTITY, cuboid: Cuboid::new(Vector::splat(0.01)), round: None };
        let b = Box64::new(&Pose::IDENTITY, &placed);
        let tri = |z: f64| [[-0.001, -0.001, z], [0.001, -0.001, z], [0.0, 0.001, z]];
        assert!(box_crosses_triangle(&b, tri(0.0)));
        assert!(box_crosses_triangle(&b, tri(0.0099)));
        assert!(!box_crosses_triangle(&b, tri(0.0101)));
    }
}
