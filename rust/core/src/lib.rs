//! grasp6d-core: the pure-Rust core of grasp6d. It knows nothing of Python.
//!
//! Data flow: [`hand`] (any hand from a URDF and an actuation file; the RobotiQ 3-finger of the paper is
//! the default) and [`object`] (validated meshes, shapes built
//! once) feed the geometry queries [`sampling`] (qualified grasps), [`distance`] (hand-object
//! signed distance and its gradient) and [`depth`] (top-down depth images), the physics in
//! [`sim`] (grasp labels), and [`planning`] (the planner's objective, with the learned network's
//! pose stage, and its BFGS).

pub mod collision;
pub mod depth;
pub mod distance;
pub mod error;
pub mod hand;
pub mod inertia;
pub mod math;
pub mod mesh;
pub mod obb;
pub mod object;
pub mod observed;
pub mod parallel;
pub mod planning;
pub mod rng;
pub mod sampling;
pub mod sim;
pub mod urdf;

pub use error::{Error, Result};
pub use hand::HandModel;
pub use object::ObjectShape;
/// The rapier (and through it parry) that the core is built with.
pub use rapier3d;
