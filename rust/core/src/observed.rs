//! What a depth frame shows of an object on a support plane, as geometry: the observed solid
//! and the plane's half-space.
//!
//! The observed solid is everything the camera cannot see through within the object's
//! silhouette: for every object pixel, the segment of its ray from the observed surface down to
//! the support plane. Its boundary is a closed triangle mesh built from the pixel grid: the
//! observed surface (two triangles per 2 x 2 block of object pixels), the same grid where the
//! rays meet the plane (reversed), and walls along the silhouette's rays joining the two. Seen
//! from a tilt, this includes the shadow the object casts in the camera's view, which is exactly
//! the space a hand must not assume free.
//!
//! Camera frame: x right, y down, z along the view; pixel (u, v) is column u, row v of a
//! row-major image, its ray ((u - cx) / fx, (v - cy) / fy, 1), its depth the camera-frame z.

use crate::error::Result;
use crate::hand::PlacedBox;
use crate::invalid;
use rapier3d::math::{Pose, Vector};
use std::collections::HashMap;

/// Pinhole intrinsics of a `width` x `height` image (pixels).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pinhole {
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
    pub width: usize,
    pub height: usize,
}

impl Pinhole {
    pub fn check(&self) -> Result<()> {
        let finite = [self.fx, self.fy, self.cx, self.cy].iter().all(|x| x.is_finite());
        if !(finite && self.fx > 0.0 && self.fy > 0.0 && self.width > 1 && self.height > 1) {
            return Err(invalid!("intrinsics need finite fx, fy > 0 and cx, cy, and an image of at least 2 x 2 pixels: {self:?}"));
        }
        Ok(())
    }

    /// The ray of pixel (u, v), with unit z.
    pub fn ray(&self, u: usize, v: usize) -> [f64; 3] {
        [(u as f64 - self.cx) / self.fx, (v as f64 - self.cy) / self.fy, 1.0]
    }
}

/// A plane n.p + offset = 0 with unit normal n; its positive side (n.p + offset > 0) is free.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plane {
    pub normal: [f64; 3],
    pub offset: f64,
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

impl Plane {
    /// Checks that the normal is unit (to 1e-6) and everything finite.
    pub fn new(normal: [f64; 3], offset: f64) -> Result<Self> {
        let n = dot(normal, normal).sqrt();
        if !(normal.iter().all(|x| x.is_finite()) && offset.is_finite() && (n - 1.0).abs() < 1e-6) {
            return Err(invalid!("a plane needs a finite unit normal and a finite offset, got {normal:?} (length {n}), {offset}"));
        }
        Ok(Plane { normal, offset })
    }

    /// Signed height of p above the plane.
    pub fn height(&self, p: [f64; 3]) -> f64 {
        dot(self.normal, p) + self.offset
    }
}

/// The observed solid's boundary in the camera frame: vertices (m) and outward triangles.
#[derive(Clone, Debug, Default)]
pub struct SolidMesh {
    pub vertices: Vec<[f64; 3]>,
    pub faces: Vec<[i64; 3]>,
    /// 2 x 2 pixel blocks dropped because they met another block at one corner only (a pinch,
    /// which would leave the boundary non-manifold).
    pub pinched_blocks: usize,
}

/// The depth along a pixel's ray at which it meets the plane (None if it never does, looking
/// level with or away from it) and the depth of the surface clamped to at least `min_height`
/// above the plane.
fn ray_depths(ray: [f64; 3], z: f64, plane: &Plane, min_height: f64) -> Option<(f64, f64)> {
    let rate = dot(plane.normal, ray); // d(height)/d(depth) along the ray
    if rate >= -1e-9 {
        return None;
    }
    let bottom = -plane.offset / rate;
    let top = z.min((min_height - plane.offset) / rate);
    (top > 0.0 && bottom > top).then_some((top, bottom))
}

/// The observed solid of the pixels where `mask` is set, every `stride`-th pixel in each
/// direction, from a row-major depth image (m; NaN or non-positive where missing), the camera
/// above `plane` (its positive side). The surface is kept at least `min_height` above the plane
/// so the solid never has zero thickness.
pub fn observed_solid(depth: &[f32], mask: &[bool], cam: &Pinhole, plane: &Plane, min_height: f64, stride: usize) -> Result<SolidMesh> {
    cam.check()?;
    let n = cam.width * cam.height;
    if depth.len() != n || mask.len() != n {
        return Err(invalid!("depth and mask must have {} x {} pixels, got {} and {}", cam.height, cam.width, depth.len(), mask.len()));
    }
    if !(min_height.is_finite() && min_height > 0.0 && stride >= 1) {
        return Err(invalid!("min_height must be positive and stride at least 1, got {min_height}, {stride}"));
    }
    if plane.offset <= min_height {
        return Err(invalid!("the camera must be above the support plane (its height {} m, at least {min_height} m)", plane.offset));
    }
    // the grid of sampled pixels, and each one's (top, bottom) depths where it is on the object
    let (gw, gh) = ((cam.width - 1) / stride + 1, (cam.height - 1) / stride + 1);
    let depths: Vec<Option<(f64, f64)>> = (0..gw * gh)
        .map(|k| {
            let (u, v) = ((k % gw) * stride, (k / gw) * stride);
            let (z, on) = (depth[v * cam.width + u] as f64, mask[v * cam.width + u]);
            if !(on && z.is_finite() && z > 0.0) {
                return None;
            }
            ray_depths(cam.ray(u, v), z, plane, min_height)
        })
        .collect();
    let mut blocks: Vec<bool> = (0..gw * gh)
        .map(|k| {
            let (i, j) = (k % gw, k / gw);
            i + 1 < gw && j + 1 < gh && [k, k + 1, k + gw, k + gw + 1].iter().all(|&q| depths[q].is_some())
        })
        .collect();
    let pinched_blocks = drop_pinches(&mut blocks, gw, gh);
    if !blocks.iter().any(|&b| b) {
        return Err(invalid!("the mask holds no 2 x 2 block of pixels with depths above the plane: nothing to build a solid from"));
    }
    Ok(assemble(&depths, &blocks, gw, cam, stride, pinched_blocks))
}

/// Drops blocks that meet another at a corner only (the two diagonal neighbours present, the
/// other two absent), until none is left; returns how many were dropped.
fn drop_pinches(blocks: &mut [bool], gw: usize, gh: usize) -> usize {
    let mut dropped = 0;
    loop {
        let mut changed = false;
        // corner (i, j) of the grid is shared by blocks (i-1, j-1), (i, j-1), (i-1, j), (i, j)
        for j in 1..gh.saturating_sub(1) {
            for i in 1..gw.saturating_sub(1) {
                let b = |di: usize, dj: usize| blocks[(j - 1 + dj) * gw + (i - 1 + di)];
                let (a, bb, c, d) = (b(0, 0), b(1, 0), b(0, 1), b(1, 1));
                if (a && d && !bb && !c) || (bb && c && !a && !d) {
                    let k = if a { (j - 1) * gw + (i - 1) } else { (j - 1) * gw + i };
                    blocks[k] = false;
                    dropped += 1;
                    changed = true;
                }
            }
        }
        if !changed {
            return dropped;
        }
    }
}

/// The mesh of the blocks: top and bottom vertices for every grid point a block uses, two
/// triangles per block on the surface and on the plane, and a wall along each boundary edge.
fn assemble(depths: &[Option<(f64, f64)>], blocks: &[bool], gw: usize, cam: &Pinhole, stride: usize, pinched_blocks: usize) -> SolidMesh {
    let mut index: HashMap<usize, i64> = HashMap::new();
    let mut vertices: Vec<[f64; 3]> = Vec::new();
    // a grid point's top vertex is at an even index t, its bottom at t + 1
    let mut vertex = |k: usize, vertices: &mut Vec<[f64; 3]>| -> i64 {
        *index.entry(k).or_insert_with(|| {
            let r = cam.ray((k % gw) * stride, (k / gw) * stride);
            let (top, bottom) = depths[k].expect("a block's corners have depths");
            vertices.push(r.map(|x| x * top));
            vertices.push(r.map(|x| x * bottom));
            (vertices.len() - 2) as i64
        })
    };
    let mut top: Vec<[i64; 3]> = Vec::new();
    for (k, _) in blocks.iter().enumerate().filter(|(_, &b)| b) {
        let [a, b, c, d] = [k, k + 1, k + gw, k + gw + 1].map(|q| vertex(q, &mut vertices));
        // facing the camera (-z): u runs along +x, v along +y, so (a, c, b) turns toward -z
        top.push([a, c, b]);
        top.push([b, c, d]);
    }
    let mut edges: HashMap<(i64, i64), usize> = HashMap::new();
    for t in &top {
        for e in 0..3 {
            *edges.entry((t[e], t[(e + 1) % 3])).or_default() += 1;
        }
    }
    let mut faces = top.clone();
    faces.extend(top.iter().map(|t| [t[0] + 1, t[2] + 1, t[1] + 1]));
    let mut boundary: Vec<(i64, i64)> = edges.keys().filter(|&&(a, b)| !edges.contains_key(&(b, a))).copied().collect();
    boundary.sort_unstable(); // a reproducible face order
    for (a, b) in boundary {
        // the surface has a -> b; the wall takes b -> a on top and a' -> b' on the plane
        faces.push([b, a, a + 1]);
        faces.push([b, a + 1, b + 1]);
    }
    SolidMesh { vertices, faces, pinched_blocks }
}

/// The lowest point of the hand's shapes relative to `plane` at `hand_pose` (all in one frame):
/// the signed height of the deepest shape's support point, its gradient w.r.t. a twist (v, w)
/// applied on the left (d/dv = n, d/dw = p x n, p that point), and the point.
pub fn plane_distance(plane: &Plane, hand_pose: &Pose, boxes: &[PlacedBox]) -> (f64, [f64; 6], [f64; 3]) {
    let n = Vector::new(plane.normal[0] as f32, plane.normal[1] as f32, plane.normal[2] as f32);
    let mut best = (f64::INFINITY, [0.0; 3]);
    for b in boxes {
        let world = *hand_pose * b.pose;
        // the shape's support point along -n: its lowest point
        let local_dir = world.inverse_transform_vector(-n);
        let p = b.with_shape(|s| s.as_support_map().map(|m| m.local_support_point(local_dir)));
        let Some(p) = p else { continue };
        let w = world.transform_point(p);
        let q = [w.x as f64, w.y as f64, w.z as f64];
        let h = plane.height(q);
        if h < best.0 {
            best = (h, q);
        }
    }
    let (h, p) = best;
    let nn = plane.normal;
    let w = [p[1] * nn[2] - p[2] * nn[1], p[2] * nn[0] - p[0] * nn[2], p[0] * nn[1] - p[1] * nn[0]];
    (h, [nn[0], nn[1], nn[2], w[0], w[1], w[2]], p)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hand::HandModel;
    use crate::math::twist_step;
    use crate::object::ObjectShape;
    use rapier3d::math::Rotation;

    /// A camera 0.6 m above a table looking straight down, and a 10 x 6 cm box top 4 cm above it.
    fn box_frame(w: usize, h: usize) -> (Vec<f32>, Vec<bool>, Pinhole, Plane) {
        let cam = Pinhole { fx: 300.0, fy: 300.0, cx: (w as f64 - 1.0) / 2.0, cy: (h as f64 - 1.0) / 2.0, width: w, height: h };
        let plane = Plane::new([0.0, 0.0, -1.0], 0.6).unwrap();
        let (mut depth, mut mask) = (vec![0.6f32; w * h], vec![false; w * h]);
        for v in 0..h {
            for u in 0..w {
                let r = cam.ray(u, v);
                let (x, y) = (r[0] * 0.56, r[1] * 0.56);
                if x.abs() <= 0.05 && y.abs() <= 0.03 {
                    depth[v * w + u] = 0.56;
                    mask[v * w + u] = true;
                }
            }
        }
        (depth, mask, cam, plane)
    }

    #[test]
    fn a_box_seen_from_above_is_closed_and_has_its_volume() {
        let (depth, mask, cam, plane) = box_frame(120, 90);
        let s = observed_solid(&depth, &mask, &cam, &plane, 1e-3, 1).unwrap();
        let o = ObjectShape::new(&s.vertices, &s.faces).unwrap();
        assert!(o.watertight && o.solid, "closed: {}", o.watertight);
        // the pixel centres on the box top span its size less one pixel: a frustum of rays
        // between depth 0.56 and 0.6; its volume is the top's area times the integral of
        // (z / 0.56)^2 dz
        let (nu, nv) = ((0..120).filter(|&u| mask[45 * 120 + u]).count(), (0..90).filter(|&v| mask[v * 120 + 60]).count());
        let top = ((nu - 1) as f64 * 0.56 / 300.0) * ((nv - 1) as f64 * 0.56 / 300.0);
        let want = top * (0.6f64.powi(3) - 0.56f64.powi(3)) / (3.0 * 0.56 * 0.56);
        assert!((o.volume - want).abs() < 1e-6 * want.max(1.0) + 1e-9, "{} vs {want}", o.volume);
        assert_eq!(s.pinched_blocks, 0);
    }

    #[test]
    fn pinches_are_dropped_and_the_rest_stays_closed() {
        let (depth, mut mask, cam, plane) = box_frame(40, 30);
        mask.iter_mut().for_each(|m| *m = false);
        // two 3 x 3 squares of pixels meeting at one corner pixel's block
        for (u0, v0) in [(10, 10), (12, 12)] {
            for v in v0..v0 + 3 {
                for u in u0..u0 + 3 {
                    mask[v * 40 + u] = true;
                }
            }
        }
        let d: Vec<f32> = depth.iter().map(|_| 0.56).collect();
        let s = observed_solid(&d, &mask, &cam, &plane, 1e-3, 1).unwrap();
        assert!(s.pinched_blocks >= 1);
        let o = ObjectShape::new(&s.vertices, &s.faces).unwrap();
        assert!(o.watertight);
    }

    #[test]
    fn bad_frames_are_refused() {
        let (depth, mask, cam, plane) = box_frame(40, 30);
        assert!(observed_solid(&depth[1..], &mask, &cam, &plane, 1e-3, 1).is_err());
        assert!(observed_solid(&depth, &vec![false; 1200], &cam, &plane, 1e-3, 1).unwrap_err().to_string().contains("no 2 x 2"));
        let below = Plane::new([0.0, 0.0, 1.0], -0.6).unwrap();
        assert!(observed_solid(&depth, &mask, &cam, &below, 1e-3, 1).unwrap_err().to_string().contains("above the support plane"));
        assert!(Plane::new([0.0, 0.0, 2.0], 0.6).is_err());
        assert!(observed_solid(&depth, &mask, &Pinhole { fx: 0.0, ..cam }, &plane, 1e-3, 1).is_err());
    }

    #[test]
    fn plane_distance_is_the_lowest_vertex_and_its_gradient_is_exact() {
        let h = HandModel::default();
        let boxes = h.open_boxes();
        let plane = Plane::new([0.0, 0.6f64.sqrt(), 0.4f64.sqrt()], 0.3).unwrap();
        let pose = Pose::from_parts(Vector::new(0.02, -0.03, 0.1), Rotation::from_scaled_axis(Vector::new(0.3, -0.2, 0.1)));
        let (d, grad, _) = plane_distance(&plane, &pose, boxes);
        // brute force: every vertex of every box (the robotiq's shapes are boxes)
        let brute = boxes
            .iter()
            .flat_map(|b| {
                let bx = crate::obb::Box64::new(&(pose * b.pose), b);
                (0..8).map(move |i| bx.vertex(i))
            })
            .map(|p| plane.height(p))
            .fold(f64::INFINITY, f64::min);
        assert!((d - brute).abs() < 1e-6, "{d} vs {brute}");
        let eps = 1e-4f32;
        for (k, g) in grad.iter().enumerate() {
            let step = |s: f32| twist_step(&pose, k, eps * s);
            let fd = (plane_distance(&plane, &step(1.0), boxes).0 - plane_distance(&plane, &step(-1.0), boxes).0) / (2.0 * eps as f64);
            assert!((fd - g).abs() < 2e-3, "component {k}: fd {fd} vs {g}");
        }
    }
}
