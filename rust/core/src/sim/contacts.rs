//! A contact dispatcher that guards the simulation against bogus deep contacts.
//!
//! parry's persistent convex-convex manifolds (GJK warm-started from the previous normal, EPA
//! when GJK reports an intersection) occasionally return, for a box near a convex hull, a
//! contact several centimetres deep with a wrong normal while the shapes are in fact apart
//! (seen: -44 mm reported where the exact query gives +1.8 mm). The solver then fires the
//! object away. This dispatcher delegates everything to parry's default one and, whenever a
//! convex pair's manifold claims a penetration deeper than [`CHECK_DEPTH`], checks it with the
//! one-shot exact query; a manifold deeper than the truth by more than [`TOLERANCE`] is rebuilt
//! from scratch, and if that is still wrong it is replaced by the exact contact point.

use rapier3d::geometry::{ContactData, ContactManifoldData};
use rapier3d::math::{Pose, Real, Vector};
use rapier3d::parry::query::details::ShapeCastOptions;
use rapier3d::parry::query::details::{contact_manifolds_composite_shape_shape, NormalConstraints};
use rapier3d::parry::query::{
    ClosestPoints, Contact, ContactManifold, ContactManifoldsWorkspace, DefaultQueryDispatcher, NonlinearRigidMotion,
    PersistentQueryDispatcher, QueryDispatcher, ShapeCastHit, ShapeDistance, ShapeIntersection, TrackedContact, Unsupported,
};
use rapier3d::parry::shape::{PackedFeatureId, Shape, ShapeType};

/// Manifolds deeper than this (m) are checked against the exact query.
pub const CHECK_DEPTH: Real = 0.002;
/// A manifold deeper than the exact penetration by more than this (m) is wrong.
pub const TOLERANCE: Real = 0.002;

type Manifold = ContactManifold<ContactManifoldData, ContactData>;

/// parry's default dispatcher with the deep-contact check.
#[derive(Clone, Copy, Debug, Default)]
pub struct CheckedDispatcher;

impl QueryDispatcher for CheckedDispatcher {
    fn intersection_test(&self, pos12: &Pose, g1: &dyn Shape, g2: &dyn Shape) -> Result<ShapeIntersection, Unsupported> {
        DefaultQueryDispatcher.intersection_test(pos12, g1, g2)
    }

    fn distance(&self, pos12: &Pose, g1: &dyn Shape, g2: &dyn Shape) -> Result<ShapeDistance, Unsupported> {
        DefaultQueryDispatcher.distance(pos12, g1, g2)
    }

    fn contact(&self, pos12: &Pose, g1: &dyn Shape, g2: &dyn Shape, prediction: Real) -> Result<Option<Contact>, Unsupported> {
        DefaultQueryDispatcher.contact(pos12, g1, g2, prediction)
    }

    fn closest_points(&self, pos12: &Pose, g1: &dyn Shape, g2: &dyn Shape, max_dist: Real) -> Result<ClosestPoints, Unsupported> {
        DefaultQueryDispatcher.closest_points(pos12, g1, g2, max_dist)
    }

    fn cast_shapes(
        &self,
        pos12: &Pose,
        local_vel12: Vector,
        g1: &dyn Shape,
        g2: &dyn Shape,
        options: ShapeCastOptions,
    ) -> Result<Option<ShapeCastHit>, Unsupported> {
        DefaultQueryDispatcher.cast_shapes(pos12, local_vel12, g1, g2, options)
    }

    fn cast_shapes_nonlinear(
        &self,
        motion1: &NonlinearRigidMotion,
        g1: &dyn Shape,
        motion2: &NonlinearRigidMotion,
        g2: &dyn Shape,
        start_time: Real,
        end_time: Real,
        stop_at_penetration: bool,
    ) -> Result<Option<ShapeCastHit>, Unsupported> {
        DefaultQueryDispatcher.cast_shapes_nonlinear(motion1, g1, motion2, g2, start_time, end_time, stop_at_penetration)
    }
}

fn deepest(m: &Manifold) -> Real {
    m.points.iter().map(|p| p.dist).fold(Real::MAX, Real::min)
}

impl PersistentQueryDispatcher<ContactManifoldData, ContactData> for CheckedDispatcher {
    fn contact_manifolds(
        &self,
        pos12: &Pose,
        g1: &dyn Shape,
        g2: &dyn Shape,
        prediction: Real,
        manifolds: &mut Vec<Manifold>,
        workspace: &mut Option<ContactManifoldsWorkspace>,
    ) -> Result<(), Unsupported> {
        let special = |s: &dyn Shape| matches!(s.shape_type(), ShapeType::TriMesh | ShapeType::HeightField | ShapeType::Voxels);
        let (c1, c2) = (g1.as_composite_shape(), g2.as_composite_shape());
        if special(g1) || special(g2) || (c1.is_some() && c2.is_some()) {
            return DefaultQueryDispatcher.contact_manifolds(pos12, g1, g2, prediction, manifolds, workspace);
        }
        // the composite recursion comes back to `self` for each convex pair
        if let Some(c1) = c1 {
            contact_manifolds_composite_shape_shape(self, pos12, c1, g2, prediction, manifolds, workspace, false);
        } else if let Some(c2) = c2 {
            contact_manifolds_composite_shape_shape(self, &pos12.inverse(), c2, g1, prediction, manifolds, workspace, true);
        } else {
            if manifolds.is_empty() {
                manifolds.push(ContactManifold::new());
            }
            return self.contact_manifold_convex_convex(pos12, g1, g2, None, None, prediction, &mut manifolds[0]);
        }
        Ok(())
    }

    fn contact_manifold_convex_convex(
        &self,
        pos12: &Pose,
        g1: &dyn Shape,
        g2: &dyn Shape,
        nc1: Option<&dyn NormalConstraints>,
        nc2: Option<&dyn NormalConstraints>,
        prediction: Real,
        manifold: &mut Manifold,
    ) -> Result<(), Unsupported> {
        DefaultQueryDispatcher.contact_manifold_convex_convex(pos12, g1, g2, nc1, nc2, prediction, manifold)?;
        let d = deepest(manifold);
        if d >= -CHECK_DEPTH || nc1.is_some() || nc2.is_some() {
            return Ok(());
        }
        let exact = DefaultQueryDispatcher.contact(pos12, g1, g2, prediction)?;
        let truth = exact.map_or(Real::MAX, |c| c.dist);
        if d >= truth - TOLERANCE {
            return Ok(());
        }
        // rebuild without the cached normal and points
        manifold.clear();
        manifold.local_n1 = Vector::ZERO;
        manifold.local_n2 = Vector::ZERO;
        DefaultQueryDispatcher.contact_manifold_convex_convex(pos12, g1, g2, nc1, nc2, prediction, manifold)?;
        if deepest(manifold) >= truth - TOLERANCE {
            return Ok(());
        }
        manifold.clear();
        match exact {
            Some(c) => {
                manifold.local_n1 = c.normal1;
                manifold.local_n2 = c.normal2;
                manifold.points.push(TrackedContact::new(c.point1, c.point2, PackedFeatureId::UNKNOWN, PackedFeatureId::UNKNOWN, c.dist));
            }
            None => {
                manifold.local_n1 = Vector::ZERO;
                manifold.local_n2 = Vector::ZERO;
            }
        }
        Ok(())
    }
}
