//! A convex piece of a hand's collision mesh, and its exact queries against a triangle of the
//! object in f64: the separating-axis intersection test and the closest points of the two when
//! apart (the minimum over vertex-face and edge-edge feature pairs), as the boxes have in
//! `obb` and `distance`.

use crate::distance::{closest_on_triangle, closest_segments};
use crate::obb::{add, cross, d2, dot, scale, sub, v64, V3};
use rapier3d::math::{Pose, Vector};
use rapier3d::parry::shape::ConvexPolyhedron;
use rapier3d::parry::transformation::convex_hull;
use std::collections::HashSet;

/// A convex polyhedron in its own frame, whose origin lies inside it (a hand shape's origin is
/// its inside point: a shape that crosses no triangle is inside a closed object when its origin
/// is).
#[derive(Clone, Debug)]
pub struct ConvexPiece {
    /// The hull's vertices (piece frame).
    pub points: Vec<Vector>,
    /// Its faces as outward triangles.
    pub triangles: Vec<[u32; 3]>,
    /// Its edges (each once, the diagonals of triangulated faces included).
    pub edges: Vec<[u32; 2]>,
    /// Its face normals (unit, each direction once).
    pub normals: Vec<V3>,
    /// The piece frame's origin in the frame of the mesh it came from.
    pub center: Vector,
    /// Half extents of a box about the origin, along the piece frame's axes, that holds it.
    pub half_extents: Vector,
    /// Its volume (m^3).
    pub volume: f64,
    /// How far outside it the farthest point it was made from lies (m): 0, or up to
    /// `SIMPLIFY_TOLERANCE` when its hull had more than `MAX_VERTICES` vertices (`simplify`).
    pub deviation: f32,
    /// parry's polyhedron of the same points (support maps, penetration, the simulation).
    pub poly: ConvexPolyhedron,
}

impl PartialEq for ConvexPiece {
    fn eq(&self, o: &Self) -> bool {
        self.points == o.points && self.triangles == o.triangles && self.center == o.center
    }
}

fn hull_normal(p: &[Vector], t: [u32; 3]) -> V3 {
    let [a, b, c] = t.map(|i| v64(p[i as usize]));
    let n = cross(sub(b, a), sub(c, a));
    let l = dot(n, n).sqrt();
    if l > 0.0 {
        scale(n, 1.0 / l)
    } else {
        n
    }
}

/// The most vertices a piece keeps: a vendor's mesh hull of hundreds of vertices is simplified
/// to this many at most (the exact queries cost in proportion to the vertex count).
pub const MAX_VERTICES: usize = 48;

/// The simplification stops adding vertices once every dropped one lies within this (m) of the
/// piece.
pub const SIMPLIFY_TOLERANCE: f32 = 2.5e-4;

/// The signed distance of `p` beyond the hull `(v, t)`: the largest over its face planes (0 or
/// less inside; outside, a lower bound of the distance, exact where a face is nearest).
fn beyond(v: &[Vector], t: &[[u32; 3]], p: Vector) -> f64 {
    t.iter().map(|&f| dot(hull_normal(v, f), sub(v64(p), v64(v[f[0] as usize])))).fold(f64::NEG_INFINITY, f64::max)
}

/// At most `MAX_VERTICES` of hull vertices `hv` whose hull all of them lie within
/// `SIMPLIFY_TOLERANCE` of (or as near as that many allow): the extreme vertices along the axes
/// and the diagonals, then, one at a time, the vertex farthest outside the hull of those chosen.
/// The result lies inside the hull of `hv`; returns it and the farthest a dropped vertex lies
/// outside it (m).
pub fn simplify(hv: &[Vector]) -> (Vec<Vector>, f32) {
    if hv.len() <= MAX_VERTICES {
        return (hv.to_vec(), 0.0);
    }
    let mut chosen: Vec<usize> = Vec::new();
    for x in [-1.0f32, 0.0, 1.0] {
        for y in [-1.0f32, 0.0, 1.0] {
            for z in [-1.0f32, 0.0, 1.0] {
                let d = Vector::new(x, y, z);
                if d == Vector::ZERO {
                    continue;
                }
                let i = (0..hv.len()).max_by(|&a, &b| hv[a].dot(d).total_cmp(&hv[b].dot(d))).expect("not empty");
                if !chosen.contains(&i) {
                    chosen.push(i);
                }
            }
        }
    }
    let mut deviation = f64::INFINITY;
    while chosen.len() < MAX_VERTICES {
        let pts: Vec<Vector> = chosen.iter().map(|&i| hv[i]).collect();
        let (v, t) = convex_hull(&pts);
        let (far, d) = (0..hv.len())
            .filter(|i| !chosen.contains(i))
            .map(|i| (i, if t.len() < 4 { f64::INFINITY } else { beyond(&v, &t, hv[i]) }))
            .max_by(|a, b| a.1.total_cmp(&b.1))
            .expect("more vertices than chosen");
        deviation = d;
        if d <= SIMPLIFY_TOLERANCE as f64 {
            break;
        }
        chosen.push(far);
    }
    if chosen.len() == MAX_VERTICES {
        let pts: Vec<Vector> = chosen.iter().map(|&i| hv[i]).collect();
        let (v, t) = convex_hull(&pts);
        deviation = (0..hv.len()).map(|i| beyond(&v, &t, hv[i])).fold(0.0, f64::max);
    }
    chosen.sort_unstable();
    (chosen.iter().map(|&i| hv[i]).collect(), deviation.max(0.0) as f32)
}

impl ConvexPiece {
    /// The convex hull of `points` (mesh frame), simplified to at most `MAX_VERTICES` vertices
    /// (`simplify`), or None when it is flat or degenerate.
    pub fn from_points(points: &[Vector]) -> Option<Self> {
        let (hv, hi) = convex_hull(points);
        if hi.len() < 4 {
            return None;
        }
        let (kept, deviation) = simplify(&hv);
        let (hv, hi) = if kept.len() < hv.len() { convex_hull(&kept) } else { (hv, hi) };
        if hi.len() < 4 {
            return None;
        }
        // the origin: the hull's box centre when inside it, else the vertices' mean
        let (lo, hi_) = hv.iter().fold((Vector::splat(f32::MAX), Vector::splat(f32::MIN)), |(l, h), &p| (l.min(p), h.max(p)));
        let mid = (lo + hi_) * 0.5;
        let inside = hi.iter().all(|&t| {
            let n = hull_normal(&hv, t);
            dot(n, sub(v64(mid), v64(hv[t[0] as usize]))) < -1e-9 * (1.0 + v64(hi_ - lo).iter().fold(0.0, |a: f64, x| a.max(*x)))
        });
        let center = if inside { mid } else { hv.iter().copied().sum::<Vector>() / hv.len() as f32 };
        let local: Vec<Vector> = hv.iter().map(|&p| p - center).collect();
        let (points, triangles) = convex_hull(&local);
        Self::from_parts(center, points, triangles).map(|p| ConvexPiece { deviation, ..p })
    }

    /// The piece of given hull vertices (piece frame) and outward triangles, its frame's origin
    /// at `center` in the mesh frame (as `from_points` made them: a cache's copy).
    pub fn from_parts(center: Vector, points: Vec<Vector>, triangles: Vec<[u32; 3]>) -> Option<Self> {
        if triangles.len() < 4 || triangles.iter().flatten().any(|&i| i as usize >= points.len()) {
            return None;
        }
        let poly = ConvexPolyhedron::from_convex_hull(&points)?;
        let volume = {
            use rapier3d::parry::shape::Shape;
            poly.mass_properties(1.0).mass() as f64
        };
        if volume.is_nan() || volume <= 0.0 {
            return None;
        }
        let mut edges = HashSet::new();
        for t in &triangles {
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                edges.insert([a.min(b), a.max(b)]);
            }
        }
        let mut edges: Vec<[u32; 2]> = edges.into_iter().collect();
        edges.sort_unstable();
        let mut normals: Vec<V3> = Vec::new();
        for &t in &triangles {
            let n = hull_normal(&points, t);
            if !normals.iter().any(|m| d2(*m, n) < 1e-18) {
                normals.push(n);
            }
        }
        let half_extents = points.iter().fold(Vector::ZERO, |h, p| h.max(p.abs()));
        Some(ConvexPiece { points, triangles, edges, normals, center, half_extents, volume, deviation: 0.0, poly })
    }

    /// The piece at `world` (its frame in the object frame), in f64.
    pub(crate) fn placed(&self, world: &Pose) -> Piece64<'_> {
        let r = world.rotation;
        let (c, ax) = (v64(world.translation), [v64(r * Vector::X), v64(r * Vector::Y), v64(r * Vector::Z)]);
        let at = |p: V3| add(c, add(scale(ax[0], p[0]), add(scale(ax[1], p[1]), scale(ax[2], p[2]))));
        let turn = |n: V3| add(scale(ax[0], n[0]), add(scale(ax[1], n[1]), scale(ax[2], n[2])));
        let v: Vec<V3> = self.points.iter().map(|&p| at(v64(p))).collect();
        let dirs = self.edges.iter().map(|e| sub(v[e[1] as usize], v[e[0] as usize])).collect();
        Piece64 { normals: self.normals.iter().map(|&n| turn(n)).collect(), dirs, v, piece: self }
    }
}

/// A piece placed in the object frame, in f64.
pub(crate) struct Piece64<'a> {
    pub v: Vec<V3>,
    pub normals: Vec<V3>,
    /// Edge directions (unnormalised), in the order of `piece.edges`.
    pub dirs: Vec<V3>,
    pub piece: &'a ConvexPiece,
}

impl Piece64<'_> {
    fn interval(&self, axis: V3) -> (f64, f64) {
        self.v.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &p| {
            let x = dot(p, axis);
            (lo.min(x), hi.max(x))
        })
    }

    /// Whether the (solid) piece and triangle `t` intersect: no separating axis among the
    /// piece's face normals, the triangle's normal and the cross products of their edges.
    /// Touching counts as intersecting.
    pub fn crosses_triangle(&self, t: [V3; 3]) -> bool {
        let separated = |axis: V3| {
            let (lo, hi) = self.interval(axis);
            let p = [dot(t[0], axis), dot(t[1], axis), dot(t[2], axis)];
            p[0].min(p[1]).min(p[2]) > hi || p[0].max(p[1]).max(p[2]) < lo
        };
        let f = [sub(t[1], t[0]), sub(t[2], t[1]), sub(t[0], t[2])];
        if separated(cross(f[0], f[1])) || self.normals.iter().any(|&n| separated(n)) {
            return false;
        }
        // (a zero cross product of parallel edges separates nothing: every projection is 0)
        !self.dirs.iter().any(|&d| f.iter().any(|&e| separated(cross(d, e))))
    }

    /// Exact closest points (on the piece, on the triangle) of the piece and a triangle that do
    /// not intersect: the minimum over the piece's vertices against the triangle, the triangle's
    /// vertices against the piece's faces, and every pair of edges.
    pub fn closest_to_triangle(&self, t: [V3; 3]) -> (f64, V3, V3) {
        let mut best = (f64::INFINITY, self.v[0], t[0]);
        let mut consider = |pp: V3, pt: V3| {
            let d = d2(pp, pt);
            if d < best.0 {
                best = (d, pp, pt);
            }
        };
        for &p in &self.v {
            consider(p, closest_on_triangle(p, t[0], t[1], t[2]));
        }
        for f in &self.piece.triangles {
            let [a, b, c] = f.map(|i| self.v[i as usize]);
            for &q in &t {
                consider(closest_on_triangle(q, a, b, c), q);
            }
        }
        for e in &self.piece.edges {
            let (a, b) = (self.v[e[0] as usize], self.v[e[1] as usize]);
            for k in 0..3 {
                let (pp, pt) = closest_segments(a, b, t[k], t[(k + 1) % 3]);
                consider(pp, pt);
            }
        }
        (best.0.sqrt(), best.1, best.2)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    /// A random convex piece: the hull of 12 points in a 2 x 1 x 1.5 cm box, off the origin.
    pub(crate) fn random_piece(rng: &mut Rng) -> ConvexPiece {
        let pts: Vec<Vector> = (0..12)
            .map(|_| Vector::new(rng.range(-0.01, 0.01) as f32, rng.range(-0.005, 0.005) as f32, rng.range(-0.0075, 0.0075) as f32))
            .map(|p| p + Vector::new(0.03, -0.01, 0.02))
            .collect();
        ConvexPiece::from_points(&pts).unwrap()
    }

    #[test]
    fn a_cube_piece_has_its_box_and_volume() {
        let pts: Vec<Vector> = (0..8).map(|i| Vector::new((i & 1) as f32, (i >> 1 & 1) as f32, (i >> 2 & 1) as f32) * 0.02).collect();
        let p = ConvexPiece::from_points(&pts).unwrap();
        assert_eq!(p.center, Vector::splat(0.01));
        assert_eq!(p.half_extents, Vector::splat(0.01));
        assert!((p.volume - 8e-6).abs() < 1e-10);
        assert_eq!(p.normals.len(), 6);
        assert!(ConvexPiece::from_points(&pts[..4].iter().map(|p| p * Vector::new(1.0, 1.0, 0.0)).collect::<Vec<_>>()).is_none(), "flat");
    }

    #[test]
    fn a_hull_of_many_vertices_is_simplified_within_its_deviation() {
        // 600 points on a 2 cm sphere: every one a hull vertex
        let mut rng = Rng::for_item(11, 0, 0);
        let pts: Vec<Vector> = (0..600).map(|_| rng.direction() * 0.02).collect();
        let p = ConvexPiece::from_points(&pts).unwrap();
        assert_eq!(p.points.len(), MAX_VERTICES);
        assert!(p.deviation > 0.0 && p.deviation < 0.004, "{}", p.deviation);
        // the kept vertices are input points; every input point within the deviation outside
        let placed: Vec<Vector> = p.points.iter().map(|&q| q + p.center).collect();
        assert!(placed.iter().all(|q| pts.iter().any(|r| (*q - *r).length() < 1e-7)));
        let worst = pts.iter().map(|&r| beyond(&p.points, &p.triangles, r - p.center)).fold(0.0, f64::max);
        assert!((worst - p.deviation as f64).abs() < 1e-6, "{worst} vs {}", p.deviation);
        // a hull with few vertices is kept whole
        let few: Vec<Vector> = pts[..20].to_vec();
        let q = ConvexPiece::from_points(&few).unwrap();
        assert_eq!((q.points.len(), q.deviation), (20, 0.0));
    }

    #[test]
    fn separating_axes_and_closest_points_agree_with_brute_force() {
        // the piece against random triangles: intersecting exactly when the closest distance of
        // a dense sampling of both is ~0, and the exact distance never above the sampled one
        let mut rng = Rng::for_item(3, 0, 0);
        let piece = random_piece(&mut rng);
        let world =
            Pose::from_parts(Vector::new(0.01, 0.0, -0.02), rapier3d::math::Rotation::from_scaled_axis(Vector::new(0.4, -0.3, 0.2)));
        let placed = piece.placed(&world);
        let (mut hits, mut misses) = (0, 0);
        for _ in 0..300 {
            let c = v64(world * Vector::ZERO);
            let t: [V3; 3] = std::array::from_fn(|_| {
                let d = rng.direction();
                add(c, scale(v64(d), rng.range(0.0, 0.03)))
            });
            // the triangle and the piece, sampled: the hull by convex combinations of vertices
            let mut sampled = f64::INFINITY;
            for _ in 0..3000 {
                let w: Vec<f64> = (0..placed.v.len()).map(|_| rng.range(0.0, 1.0).powi(8)).collect();
                let sw: f64 = w.iter().sum();
                let p = placed.v.iter().zip(&w).fold([0.0; 3], |a, (v, &wi)| add(a, scale(*v, wi / sw)));
                let (mut u, mut v) = (rng.range(0.0, 1.0), rng.range(0.0, 1.0));
                if u + v > 1.0 {
                    (u, v) = (1.0 - u, 1.0 - v);
                }
                let q = add(t[0], add(scale(sub(t[1], t[0]), u), scale(sub(t[2], t[0]), v)));
                sampled = sampled.min(d2(p, q).sqrt());
            }
            if placed.crosses_triangle(t) {
                hits += 1;
                continue;
            }
            misses += 1;
            let (d, pp, pt) = placed.closest_to_triangle(t);
            assert!(d > 0.0 && d <= sampled + 1e-12, "exact {d} vs sampled {sampled}");
            // the witness points lie on the triangle and in the piece (every face plane)
            assert!((d2(pp, pt).sqrt() - d).abs() < 1e-15);
            for f in &piece.triangles {
                let [a, b, c] = f.map(|i| placed.v[i as usize]);
                let n = cross(sub(b, a), sub(c, a));
                assert!(dot(n, sub(pp, a)) <= 1e-12 * dot(n, n).sqrt(), "witness outside the piece");
            }
        }
        assert!(hits > 20 && misses > 20, "{hits} crossing, {misses} apart");
    }

    /// The pieces of an L-shaped block (two 4 x 2 x 1 cm bars at a right angle), decomposed, as
    /// placed hand shapes in the hand frame.
    fn l_block() -> Vec<crate::hand::PlacedBox> {
        let mut v = Vec::new();
        let mut f: Vec<[u32; 3]> = Vec::new();
        // an extruded L: the outline in xy, 1 cm deep in z
        let outline = [[0.0, 0.0], [0.04, 0.0], [0.04, 0.02], [0.02, 0.02], [0.02, 0.04], [0.0, 0.04]];
        for z in [0.0, 0.01] {
            for p in outline {
                v.push([p[0], p[1], z]);
            }
        }
        let n = outline.len() as u32;
        for (a, b, c) in [(0, 1, 2), (0, 2, 3), (0, 3, 5), (3, 4, 5)] {
            f.push([a, c, b]);
            f.push([a + n, b + n, c + n]);
        }
        for i in 0..n {
            let j = (i + 1) % n;
            f.push([i, j, j + n]);
            f.push([i, j + n, i + n]);
        }
        let raw = crate::mesh::formats::RawMesh { vertices: v, triangles: f };
        let pieces = crate::mesh::loader::decompose(&raw, [1.0; 3], &crate::sim::DecompositionParams::default()).unwrap();
        assert!(pieces.len() >= 2, "an L is not convex: {} pieces", pieces.len());
        let total: f64 = pieces.iter().map(|p| p.volume).sum();
        assert!((total - 12e-6).abs() < 0.15 * 12e-6, "the pieces' volume {total} vs the L's 1.2e-5");
        let pieces: &'static [ConvexPiece] = Box::leak(pieces.into_boxed_slice());
        pieces
            .iter()
            .map(|p| crate::hand::PlacedBox {
                link: 0,
                pose: Pose::from_translation(p.center),
                cuboid: rapier3d::parry::shape::Cuboid::new(p.half_extents),
                round: Some(crate::urdf::Round::Convex(p)),
            })
            .collect()
    }

    #[test]
    fn hand_distance_to_pieces_is_the_brute_force_minimum() {
        use crate::distance::hand_distance;
        let obj = crate::obb::tests::torus(0.05, 0.015, 48, 24);
        let shapes = l_block();
        let mut rng = Rng::for_item(4, 0, 0);
        let mut checked = 0;
        while checked < 40 {
            let pose = Pose::from_parts(rng.direction() * rng.range(0.02, 0.12) as f32, rng.rotation());
            if crate::collision::hand_intersects(&obj, &pose, &shapes) {
                continue;
            }
            let r = hand_distance(&obj, &pose, &shapes);
            let mut brute = f64::INFINITY;
            for b in &shapes {
                let Some(crate::urdf::Round::Convex(piece)) = b.round else { unreachable!() };
                let placed = piece.placed(&(pose * b.pose));
                for t in 0..obj.mesh.indices().len() as u32 {
                    let tri = obj.mesh.triangle(t);
                    brute = brute.min(placed.closest_to_triangle([v64(tri.a), v64(tri.b), v64(tri.c)]).0);
                }
            }
            assert!((r.distance as f64 - brute).abs() < 1e-7, "pose {checked}: {} vs brute force {brute}", r.distance);
            // the witnesses: on the closest piece, and that far apart
            assert!(((r.hand_point - r.object_point).length() - r.distance).abs() < 1e-6);
            let b = &shapes[r.closest_box];
            let Some(crate::urdf::Round::Convex(piece)) = b.round else { unreachable!() };
            let local = (pose * b.pose).inverse() * r.hand_point;
            assert!(piece.triangles.iter().all(|t| {
                let n = hull_normal(&piece.points, *t);
                dot(n, sub(v64(local), v64(piece.points[t[0] as usize]))) < 1e-6
            }));
            checked += 1;
        }
    }

    #[test]
    fn a_cube_piece_is_measured_as_the_cube_itself() {
        // the piece's separating axes against parry's cuboid-triangle test, and its closest
        // points against the boxes' exact ones, on random triangles about a 2 cm cube
        use crate::obb::Box64;
        use rapier3d::parry::query;
        use rapier3d::parry::shape::{Cuboid, Triangle};
        let pts: Vec<Vector> =
            (0..8).map(|i| Vector::new((i & 1) as f32 - 0.5, (i >> 1 & 1) as f32 - 0.5, (i >> 2 & 1) as f32 - 0.5) * 0.02).collect();
        let piece = ConvexPiece::from_points(&pts).unwrap();
        assert_eq!(piece.center, Vector::ZERO);
        let cube = Cuboid::new(Vector::splat(0.01));
        let placed_box = |w: &Pose| crate::hand::PlacedBox { link: 0, pose: *w, cuboid: cube, round: None };
        let mut rng = Rng::for_item(10, 0, 0);
        let (mut crossing, mut apart) = (0, 0);
        for _ in 0..5000 {
            let world = Pose::from_parts(rng.direction() * 0.02, rng.rotation());
            let t: [Vector; 3] = std::array::from_fn(|_| rng.direction() * rng.range(0.0, 0.04) as f32);
            let placed = piece.placed(&world);
            let ours = placed.crosses_triangle(t.map(v64));
            let parry = query::intersection_test(&world, &cube, &Pose::IDENTITY, &Triangle::new(t[0], t[1], t[2])).unwrap().intersecting;
            let (d, _, _) = placed.closest_to_triangle(t.map(v64));
            if !ours && d < 1e-6 {
                continue; // touching: f32 tests may go either way
            }
            assert_eq!(ours, parry, "triangle {t:?} at {world:?}");
            if ours {
                crossing += 1;
            } else {
                let want = crate::distance::tests::box_triangle_distance(&Box64::new(&world, &placed_box(&world)), t.map(v64));
                assert!((d - want).abs() < 1e-12, "{d} vs the box's {want}");
                apart += 1;
            }
        }
        assert!(crossing > 500 && apart > 500, "{crossing} crossing, {apart} apart");
    }

    #[test]
    fn the_gradient_to_pieces_matches_finite_differences() {
        use crate::distance::hand_distance;
        use crate::math::twist_step;
        let (v, f) = crate::object::ObjectShape::box_mesh([0.06, 0.05, 0.04]);
        let obj = crate::object::ObjectShape::new(&v, &f).unwrap();
        let shapes = l_block();
        let mut rng = Rng::for_item(5, 0, 0);
        for case in 0..12 {
            let pose = Pose::from_parts(rng.direction() * 0.08, rng.rotation());
            let r = hand_distance(&obj, &pose, &shapes);
            if r.distance < 0.003 {
                continue;
            }
            let eps = 1e-4f32;
            for k in 0..6 {
                let step = |s: f32| twist_step(&pose, k, eps * s);
                let fd =
                    (hand_distance(&obj, &step(1.0), &shapes).distance - hand_distance(&obj, &step(-1.0), &shapes).distance) / (2.0 * eps);
                assert!(
                    (fd - r.gradient[k]).abs() < 3e-3 * (1.0 + r.gradient[k].abs()),
                    "case {case}, component {k}: fd {fd} vs {}",
                    r.gradient[k]
                );
            }
        }
    }

    #[test]
    fn a_piece_inside_a_closed_object_is_minus_its_distance_to_the_surface() {
        use crate::collision::hand_intersects;
        use crate::distance::hand_distance;
        let (v, f) = crate::object::ObjectShape::box_mesh([0.2, 0.2, 0.2]);
        let big = crate::object::ObjectShape::new(&v, &f).unwrap();
        let shapes = l_block();
        // wholly inside the 20 cm cube, 3 cm from its nearest face: minus that distance
        let inside = Pose::from_translation(Vector::new(0.0, 0.0, 0.1 - 0.03 - 0.01));
        assert!(hand_intersects(&big, &inside, &shapes));
        let r = hand_distance(&big, &inside, &shapes);
        assert!((r.distance + 0.03).abs() < 1e-6, "{}", r.distance);
    }
}
