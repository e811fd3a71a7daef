//! Objects: a validated triangle mesh in its own frame (centred at its centre of mass) and the
//! parry shape built from it once, shared by every later query (it is reference counted).

use crate::error::{Error, Result};
use rapier3d::math::Vector;
use rapier3d::parry::bounding_volume::Aabb;
use rapier3d::parry::query::PointQuery;
use rapier3d::parry::shape::{TriMesh, TriMeshFlags};
use std::collections::HashMap;
use std::sync::Arc;

/// Smallest and largest accepted object extent (bounding-box diagonal, m).
pub const MIN_EXTENT: f64 = 1e-3;
pub const MAX_EXTENT: f64 = 5.0;

/// An object ready for queries.
#[derive(Clone, Debug)]
pub struct ObjectShape {
    /// Vertices in the object frame (centre of mass at the origin).
    pub vertices: Vec<Vector>,
    /// Triangles, outward-oriented when the mesh is closed.
    pub indices: Vec<[u32; 3]>,
    /// Where the centre of mass was in the input mesh's coordinates.
    pub input_center: [f64; 3],
    /// Enclosed volume (m^3); 0 when the mesh is not closed.
    pub volume: f64,
    /// Whether every edge is shared by exactly two consistently oriented triangles.
    pub watertight: bool,
    /// Watertight and enclosing a volume: the mesh bounds a solid, so inside tests are meaningful
    /// (a flat, two-sided sheet is watertight but not solid).
    pub solid: bool,
    /// Number of zero-area triangles dropped from the input.
    pub dropped_faces: usize,
    /// The parry mesh with its BVH (and pseudo-normals when watertight, for inside tests).
    pub mesh: Arc<TriMesh>,
    /// Largest vertex distance from the origin.
    pub radius: f32,
}

/// Checks the arrays (non-empty, finite, indices in range, a plausible size); returns the
/// bounding-box diagonal (m).
fn check_input(vertices: &[[f64; 3]], faces: &[[i64; 3]]) -> Result<f64> {
    if vertices.is_empty() || faces.is_empty() {
        return Err(Error::Mesh(format!("empty mesh ({} vertices, {} faces)", vertices.len(), faces.len())));
    }
    if let Some(i) = vertices.iter().position(|v| v.iter().any(|x| !x.is_finite())) {
        return Err(Error::Mesh(format!("vertex {i} is not finite: {:?}", vertices[i])));
    }
    let nv = vertices.len() as i64;
    if let Some(i) = faces.iter().position(|f| f.iter().any(|&k| k < 0 || k >= nv)) {
        return Err(Error::Mesh(format!("face {i} indexes a vertex outside 0..{nv}: {:?}", faces[i])));
    }
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    for v in vertices {
        for k in 0..3 {
            lo[k] = lo[k].min(v[k]);
            hi[k] = hi[k].max(v[k]);
        }
    }
    let extent = ((hi[0] - lo[0]).powi(2) + (hi[1] - lo[1]).powi(2) + (hi[2] - lo[2]).powi(2)).sqrt();
    if !(MIN_EXTENT..=MAX_EXTENT).contains(&extent) {
        return Err(Error::Mesh(format!(
            "absurd size: bounding-box diagonal {extent:.3e} m is outside [{MIN_EXTENT}, {MAX_EXTENT}] m (wrong units or scale?)"
        )));
    }
    Ok(extent)
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

fn norm(a: [f64; 3]) -> f64 {
    (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt()
}

/// The faces with three distinct vertices and a non-zero area, and how many were dropped.
fn proper_faces(vertices: &[[f64; 3]], faces: &[[i64; 3]], extent: f64) -> Result<(Vec<[u32; 3]>, usize)> {
    let v = |k: i64| vertices[k as usize];
    let area_tol = (extent * 1e-7).powi(2);
    let mut indices: Vec<[u32; 3]> = Vec::with_capacity(faces.len());
    for f in faces {
        let n = cross(sub(v(f[1]), v(f[0])), sub(v(f[2]), v(f[0])));
        if norm(n) > area_tol && f[0] != f[1] && f[1] != f[2] && f[0] != f[2] {
            indices.push([f[0] as u32, f[1] as u32, f[2] as u32]);
        }
    }
    if indices.is_empty() {
        return Err(Error::Mesh(format!("all {} faces are degenerate (zero area)", faces.len())));
    }
    let dropped = faces.len() - indices.len();
    Ok((indices, dropped))
}

/// Merges exactly coincident vertices (so that watertightness is judged on topology),
/// renumbering `indices`; returns the merged vertices.
fn merge_coincident(vertices: &[[f64; 3]], indices: &mut [[u32; 3]]) -> Vec<[f64; 3]> {
    let mut remap: HashMap<[u64; 3], u32> = HashMap::new();
    let mut merged: Vec<[f64; 3]> = Vec::new();
    let mut index_of = vec![u32::MAX; vertices.len()];
    for t in indices.iter_mut() {
        for k in t.iter_mut() {
            let i = *k as usize;
            if index_of[i] == u32::MAX {
                let p = vertices[i];
                let key = [p[0].to_bits(), p[1].to_bits(), p[2].to_bits()];
                index_of[i] = *remap.entry(key).or_insert_with(|| {
                    merged.push(p);
                    (merged.len() - 1) as u32
                });
            }
            *k = index_of[i];
        }
    }
    merged
}

/// Six times the signed volume with its first moment (divergence theorem), and the area with
/// its first moment (the fallback centroid of a surface).
fn volume_integrals(vertices: &[[f64; 3]], indices: &[[u32; 3]]) -> (f64, [f64; 3], f64, [f64; 3]) {
    let (mut vol6, mut c_vol, mut area, mut c_area) = (0.0, [0.0; 3], 0.0, [0.0; 3]);
    for t in indices {
        let (a, b, c) = (vertices[t[0] as usize], vertices[t[1] as usize], vertices[t[2] as usize]);
        let d = a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0]) + a[2] * (b[0] * c[1] - b[1] * c[0]);
        let s = norm(cross(sub(b, a), sub(c, a))) * 0.5;
        vol6 += d;
        area += s;
        for k in 0..3 {
            c_vol[k] += d * (a[k] + b[k] + c[k]);
            c_area[k] += s * (a[k] + b[k] + c[k]) / 3.0;
        }
    }
    (vol6, c_vol, area, c_area)
}

fn is_watertight(indices: &[[u32; 3]]) -> bool {
    // every directed edge appears once, and its reverse appears once.
    let mut count: HashMap<(u32, u32), u32> = HashMap::with_capacity(indices.len() * 3);
    for t in indices {
        for k in 0..3 {
            *count.entry((t[k], t[(k + 1) % 3])).or_default() += 1;
        }
    }
    count.iter().all(|(&(a, b), &c)| c == 1 && count.get(&(b, a)) == Some(&1))
}

impl ObjectShape {
    /// Builds an object from vertices (m) and triangle indices, validating them.
    ///
    /// Zero-area triangles are dropped. A closed mesh whose triangles face inward is flipped.
    /// The object frame has its origin at the centre of mass (uniform density) of a closed mesh,
    /// or at the area-weighted surface centroid of an open one.
    pub fn new(vertices: &[[f64; 3]], faces: &[[i64; 3]]) -> Result<Self> {
        let extent = check_input(vertices, faces)?;
        let (mut indices, dropped_faces) = proper_faces(vertices, faces, extent)?;
        let merged = merge_coincident(vertices, &mut indices);
        let watertight = is_watertight(&indices);
        let (vol6, c_vol, area, c_area) = volume_integrals(&merged, &indices);
        let volume_ok = watertight && vol6.abs() / 6.0 > 1e-6 * extent.powi(3);
        if watertight && vol6 < 0.0 {
            for t in indices.iter_mut() {
                t.swap(1, 2);
            }
        }
        let center = if volume_ok { c_vol.map(|x| x / (4.0 * vol6)) } else { c_area.map(|x| x / area) };
        let verts: Vec<Vector> =
            merged.iter().map(|p| Vector::new((p[0] - center[0]) as f32, (p[1] - center[1]) as f32, (p[2] - center[2]) as f32)).collect();
        let flags = if volume_ok { TriMeshFlags::ORIENTED } else { TriMeshFlags::empty() };
        let mesh = TriMesh::with_flags(verts.clone(), indices.clone(), flags)
            .map_err(|e| Error::Mesh(format!("parry refused the mesh: {e:?}")))?;
        let radius = verts.iter().map(|p| p.length()).fold(0.0, f32::max);
        Ok(ObjectShape {
            vertices: verts,
            indices,
            input_center: center,
            volume: if volume_ok { vol6.abs() / 6.0 } else { 0.0 },
            watertight,
            solid: volume_ok,
            dropped_faces,
            mesh: Arc::new(mesh),
            radius,
        })
    }

    /// Axis-aligned bounds in the object frame.
    pub fn aabb(&self) -> Aabb {
        self.mesh.local_aabb()
    }

    /// Whether a point (object frame) is inside the solid. Always false for meshes that bound
    /// no solid (open, or flat), which have no inside.
    pub fn contains(&self, p: Vector) -> bool {
        self.solid && self.mesh.local_aabb().contains_local_point(p) && self.mesh.contains_local_point(p)
    }

    /// An axis-aligned box of the given size (m), centred at the origin (for tests and fixtures).
    pub fn box_mesh(size: [f64; 3]) -> (Vec<[f64; 3]>, Vec<[i64; 3]>) {
        let h = size.map(|s| s * 0.5);
        let v: Vec<[f64; 3]> = (0..8)
            .map(|i| [if i & 1 == 0 { -h[0] } else { h[0] }, if i & 2 == 0 { -h[1] } else { h[1] }, if i & 4 == 0 { -h[2] } else { h[2] }])
            .collect();
        let f = vec![
            [0, 2, 1],
            [1, 2, 3],
            [4, 5, 6],
            [5, 7, 6],
            [0, 1, 4],
            [1, 5, 4],
            [2, 6, 3],
            [3, 6, 7],
            [0, 4, 2],
            [2, 4, 6],
            [1, 3, 5],
            [3, 7, 5],
        ];
        (v, f)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_is_centred_closed_and_has_its_volume() {
        let (mut v, f) = ObjectShape::box_mesh([0.1, 0.2, 0.3]);
        for p in v.iter_mut() {
            p[0] += 1.0;
        }
        let o = ObjectShape::new(&v, &f).unwrap();
        assert!(o.watertight);
        assert!((o.volume - 0.006).abs() < 1e-9);
        assert!((o.input_center[0] - 1.0).abs() < 1e-12 && o.input_center[1].abs() < 1e-12);
        assert!(o.contains(Vector::new(0.04, 0.09, 0.14)));
        assert!(!o.contains(Vector::new(0.06, 0.0, 0.0)));
    }

    #[test]
    fn inverted_box_is_flipped() {
        let (v, mut f) = ObjectShape::box_mesh([0.1, 0.1, 0.1]);
        for t in f.iter_mut() {
            t.swap(1, 2);
        }
        let o = ObjectShape::new(&v, &f).unwrap();
        assert!(o.contains(Vector::ZERO));
    }

    #[test]
    fn refuses_bad_meshes() {
        let (mut v, f) = ObjectShape::box_mesh([0.1, 0.1, 0.1]);
        assert!(matches!(ObjectShape::new(&[], &f), Err(Error::Mesh(_))));
        assert!(ObjectShape::new(&v, &[[0, 1, 99]]).is_err());
        assert!(ObjectShape::new(&v, &[[0, 0, 1]]).unwrap_err().to_string().contains("degenerate"));
        let big: Vec<[f64; 3]> = v.iter().map(|p| p.map(|x| x * 1000.0)).collect();
        assert!(ObjectShape::new(&big, &f).unwrap_err().to_string().contains("absurd"));
        v[3][1] = f64::NAN;
        assert!(ObjectShape::new(&v, &f).unwrap_err().to_string().contains("not finite"));
    }

    #[test]
    fn open_mesh_is_accepted_without_inside() {
        let (v, f) = ObjectShape::box_mesh([0.1, 0.1, 0.1]);
        let o = ObjectShape::new(&v, &f[..10]).unwrap();
        assert!(!o.watertight);
        assert!(!o.contains(Vector::ZERO));
        assert_eq!(o.volume, 0.0);
    }

    #[test]
    fn flat_two_sided_sheet_has_no_inside() {
        let v = [[0.0, 0.0, 0.0], [0.05, 0.0, 0.0], [0.0, 0.05, 0.0]];
        let o = ObjectShape::new(&v, &[[0, 1, 2], [0, 2, 1]]).unwrap();
        assert!(o.watertight && !o.solid);
        assert!(!o.contains(Vector::new(0.01, 0.01, 0.2)));
    }
}
