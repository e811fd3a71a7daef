//! The object's dynamics shapes: a convex decomposition (VHACD, parry) computed once per object
//! and kept in a process-wide cache, plus mass properties from the mesh itself.
//!
//! A rigid body in rapier collides well only with convex pieces (a triangle mesh has no inside,
//! and a dynamic one is slow and leaky), so the object collides as a compound of convex hulls.
//! A closed mesh that is already convex (its hull's volume within `convex_tolerance` of its own)
//! is one hull, with no decomposition. The mass and inertia come from the mesh (closed meshes),
//! or from the hulls (open meshes, which have no volume of their own).

use crate::error::{Error, Result};
use crate::object::ObjectShape;
use rapier3d::math::{Pose, Vector};
use rapier3d::parry::mass_properties::MassProperties;
use rapier3d::parry::shape::SharedShape;
use rapier3d::parry::transformation::convex_hull;
use rapier3d::parry::transformation::vhacd::{VHACDParameters, VHACD};
use rapier3d::parry::transformation::voxelization::FillMode;
use std::sync::{Arc, Mutex, OnceLock, Weak};

/// Parameters of the convex decomposition.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DecompositionParams {
    /// VHACD voxel resolution along the longest axis. Default 64 (parry's default).
    pub resolution: u32,
    /// VHACD concavity tolerance (fraction of the object's size). Default 0.01 (parry's).
    pub concavity: f32,
    /// At most this many hulls. Default 24.
    pub max_hulls: u32,
    /// A closed mesh whose convex hull is at most this fraction larger in volume is convex: one
    /// hull. Default 0.02.
    pub convex_tolerance: f64,
}

impl Default for DecompositionParams {
    fn default() -> Self {
        DecompositionParams { resolution: 64, concavity: 0.01, max_hulls: 24, convex_tolerance: 0.02 }
    }
}

impl DecompositionParams {
    pub fn validate(&self) -> Result<()> {
        if !(8..=512).contains(&self.resolution) {
            return Err(Error::Invalid(format!("decomposition resolution {} must be in 8..=512", self.resolution)));
        }
        if !(self.concavity.is_finite() && self.concavity > 0.0) || self.max_hulls == 0 {
            return Err(Error::Invalid("decomposition concavity must be > 0 and max_hulls >= 1".into()));
        }
        if !(self.convex_tolerance.is_finite() && self.convex_tolerance >= 0.0) {
            return Err(Error::Invalid("decomposition convex_tolerance must be >= 0".into()));
        }
        Ok(())
    }
}

/// An object ready for dynamics: its convex parts (object frame) and unit-density mass properties.
#[derive(Clone, Debug)]
pub struct SimObject {
    pub shape: Arc<ObjectShape>,
    /// Vertices of each convex part, in the object frame.
    pub parts: Vec<Vec<Vector>>,
    /// The compound collision shape (reference counted: shared by every world).
    pub collider: SharedShape,
    /// Mass properties at density 1 (mass = volume, m^3), about the object frame.
    pub unit_mass: MassProperties,
}

fn hull_volume(points: &[Vector]) -> f64 {
    let (v, i) = convex_hull(points);
    if i.is_empty() {
        return 0.0;
    }
    MassProperties::from_trimesh(1.0, &v, &i).mass() as f64
}

impl SimObject {
    /// Decomposes `shape` into convex parts (slow: tens to hundreds of ms for a concave mesh).
    pub fn new(shape: Arc<ObjectShape>, p: &DecompositionParams) -> Result<Self> {
        p.validate()?;
        let verts = &shape.vertices;
        let convex = shape.solid && shape.volume > 0.0 && hull_volume(verts) <= shape.volume * (1.0 + p.convex_tolerance);
        let parts: Vec<Vec<Vector>> = if convex {
            vec![verts.clone()]
        } else {
            let vp = VHACDParameters {
                resolution: p.resolution,
                concavity: p.concavity,
                max_convex_hulls: p.max_hulls,
                fill_mode: if shape.solid { FillMode::default() } else { FillMode::SurfaceOnly },
                ..VHACDParameters::default()
            };
            let d = VHACD::decompose(&vp, verts, &shape.indices, true);
            d.compute_exact_convex_hulls(verts, &shape.indices).into_iter().map(|(v, _)| v).filter(|v| v.len() >= 4).collect()
        };
        Self::from_parts(shape, parts)
    }

    /// An object from given convex parts (e.g. a decomposition saved on disk).
    pub fn from_parts(shape: Arc<ObjectShape>, parts: Vec<Vec<Vector>>) -> Result<Self> {
        let mut shapes = Vec::new();
        let mut kept = Vec::new();
        for (i, part) in parts.into_iter().enumerate() {
            if part.iter().any(|p| !p.is_finite()) {
                return Err(Error::Invalid(format!("convex part {i} has non-finite vertices")));
            }
            if let Some(s) = SharedShape::convex_hull(&part) {
                shapes.push((Pose::IDENTITY, s));
                kept.push(part);
            }
        }
        if shapes.is_empty() {
            return Err(Error::Mesh("the convex decomposition produced no usable hull (flat or degenerate object?)".into()));
        }
        let collider = SharedShape::compound(shapes);
        let unit_mass = if shape.solid && shape.volume > 0.0 {
            MassProperties::from_trimesh(1.0, &shape.vertices, &shape.indices)
        } else {
            collider.mass_properties(1.0)
        };
        if !(unit_mass.mass() > 0.0 && unit_mass.mass().is_finite() && unit_mass.principal_inertia().is_finite()) {
            return Err(Error::Mesh("the object has no volume to give it a mass (flat mesh?)".into()));
        }
        Ok(SimObject { shape, parts: kept, collider, unit_mass })
    }

    /// Mass properties for a density (kg/m^3) or, when given, a total mass (kg).
    pub fn mass_properties(&self, density: f64, mass: Option<f64>) -> MassProperties {
        let m0 = self.unit_mass.mass() as f64;
        let scale = match mass {
            Some(m) => m / m0,
            None => density,
        } as f32;
        MassProperties::with_principal_inertia_frame(
            self.unit_mass.local_com,
            self.unit_mass.mass() * scale,
            self.unit_mass.principal_inertia() * scale,
            self.unit_mass.principal_inertia_local_frame,
        )
    }
}

type Slot = Arc<OnceLock<std::result::Result<Arc<SimObject>, Error>>>;

/// The process-wide cache: one decomposition per (object, parameters). Entries hold a weak
/// reference to the object, so the key (its address) cannot be reused while the entry lives,
/// and entries of dropped objects are purged.
static CACHE: Mutex<Vec<(Weak<ObjectShape>, DecompositionParams, Slot)>> = Mutex::new(Vec::new());

fn slot(shape: &Arc<ObjectShape>, p: &DecompositionParams) -> Slot {
    let mut cache = CACHE.lock().unwrap_or_else(|e| e.into_inner());
    cache.retain(|(w, _, _)| w.strong_count() > 0);
    if let Some((_, _, s)) = cache.iter().find(|(w, q, _)| std::ptr::eq(w.as_ptr(), Arc::as_ptr(shape)) && q == p) {
        return s.clone();
    }
    let s: Slot = Arc::new(OnceLock::new());
    cache.push((Arc::downgrade(shape), *p, s.clone()));
    s
}

/// The decomposition of `shape`, computed on first use and cached in memory.
pub fn cached(shape: &Arc<ObjectShape>, p: &DecompositionParams) -> Result<Arc<SimObject>> {
    let s = slot(shape, p);
    s.get_or_init(|| SimObject::new(shape.clone(), p).map(Arc::new)).clone()
}

/// Puts given parts (e.g. loaded from disk) in the cache for `shape`, replacing nothing that is
/// already there. Returns the cached object.
pub fn insert_parts(shape: &Arc<ObjectShape>, p: &DecompositionParams, parts: Vec<Vec<Vector>>) -> Result<Arc<SimObject>> {
    let s = slot(shape, p);
    s.get_or_init(|| SimObject::from_parts(shape.clone(), parts).map(Arc::new)).clone()
}

/// Whether a decomposition of `shape` with `p` is already cached.
pub fn is_cached(shape: &Arc<ObjectShape>, p: &DecompositionParams) -> bool {
    let cache = CACHE.lock().unwrap_or_else(|e| e.into_inner());
    cache.iter().any(|(w, q, s)| std::ptr::eq(w.as_ptr(), Arc::as_ptr(shape)) && q == p && s.get().is_some())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cube(s: f64) -> Arc<ObjectShape> {
        let (v, f) = ObjectShape::box_mesh([s, s, s]);
        Arc::new(ObjectShape::new(&v, &f).unwrap())
    }

    #[test]
    fn convex_object_is_one_hull_with_mesh_mass() {
        let o = SimObject::new(cube(0.1), &DecompositionParams::default()).unwrap();
        assert_eq!(o.parts.len(), 1);
        assert!((o.unit_mass.mass() - 1e-3).abs() < 1e-7);
        let m = o.mass_properties(500.0, None);
        assert!((m.mass() - 0.5).abs() < 1e-5);
        // cube inertia m s^2 / 6
        let i = m.principal_inertia();
        assert!((i.x - 0.5 * 0.01 / 6.0).abs() < 1e-6, "{i:?}");
        let m = o.mass_properties(500.0, Some(2.0));
        assert!((m.mass() - 2.0).abs() < 1e-5);
    }

    #[test]
    fn concave_object_is_decomposed_and_cached_once() {
        // an L made of two boxes: not convex.
        let (mut v, mut f) = ObjectShape::box_mesh([0.1, 0.02, 0.02]);
        let (v2, f2) = ObjectShape::box_mesh([0.02, 0.1, 0.02]);
        let n = v.len() as i64;
        v.extend(v2.iter().map(|p| [p[0] + 0.04, p[1] + 0.06, p[2]]));
        f.extend(f2.iter().map(|t| [t[0] + n, t[1] + n, t[2] + n]));
        let s = Arc::new(ObjectShape::new(&v, &f).unwrap());
        let p = DecompositionParams::default();
        assert!(!is_cached(&s, &p));
        let a = cached(&s, &p).unwrap();
        assert!(a.parts.len() >= 2, "{} parts", a.parts.len());
        assert!(is_cached(&s, &p));
        let b = cached(&s, &p).unwrap();
        assert!(Arc::ptr_eq(&a, &b));
        // the cached parts can be re-inserted for another shape (e.g. read from disk)
        let s2 = Arc::new(ObjectShape::new(&v, &f).unwrap());
        let c = insert_parts(&s2, &p, a.parts.clone()).unwrap();
        assert_eq!(c.parts.len(), a.parts.len());
        assert!(!Arc::ptr_eq(&a, &c));
    }
}
