//! Grasp labelling by physics (paper III.A, with rapier): a free-floating underactuated hand
//! (any hand of [`crate::hand`]) closes on a free-floating object in zero gravity, then shakes it.
//!
//! - [`fingers`]: the underactuated finger controller (coupling table, after-contact rules,
//!   blocking from real contacts, force limit).
//! - [`decomposition`]: the object's convex decomposition and mass, computed once and cached.
//! - [`world`]: the rapier world of a grasp: the hand rig (fixed palm, jointed motorised
//!   phalanges; built once, cloned per grasp) and the object.
//! - [`protocol`]: closing, the failed/loose/robust criteria, the shakes, blow-up checks, batches.
//! - [`params`]: every parameter with its default.
//!
//! Frames: a grasp pose is the hand frame in the object frame. The world of a grasp is the
//! initial hand frame (palm at the origin); outputs are in the hand frame, replays in the
//! object's initial frame.

pub mod contacts;
pub mod cputime;
pub mod decomposition;
pub mod fingers;
pub mod params;
pub mod protocol;
pub mod world;

#[cfg(test)]
mod hand_tests;
#[cfg(test)]
mod tests;

pub use decomposition::{DecompositionParams, SimObject};
pub use fingers::FingerStop;
pub use params::SimParams;
pub use protocol::{GraspOutcome, InvalidKind, Label, PhaseTimes, Replay, Simulator};

use crate::error::Result;
use crate::hand::HandModel;
use crate::object::ObjectShape;
use rapier3d::math::Pose;
use std::sync::Arc;

/// Labels `grasps` (hand poses in the object frame) of one object, in parallel on the current
/// rayon pool. Grasp i's shakes come from (seed, i); results do not depend on the thread count.
/// The object's decomposition is computed on first use and cached.
pub fn simulate(
    hand: &HandModel,
    shape: &Arc<ObjectShape>,
    grasps: &[Pose],
    seed: u64,
    params: &SimParams,
    decomposition: &DecompositionParams,
) -> Result<Vec<GraspOutcome>> {
    let obj = decomposition::cached(shape, decomposition)?;
    let sim = Simulator::new(hand, &obj, params.clone())?;
    Ok(sim.run_batch(grasps, seed))
}

/// Simulates grasp `index` of a batch (same seed, same outcome as in [`simulate`]) and records
/// its time series.
pub fn replay(
    hand: &HandModel,
    shape: &Arc<ObjectShape>,
    grasp: &Pose,
    seed: u64,
    index: u64,
    params: &SimParams,
    decomposition: &DecompositionParams,
) -> Result<(GraspOutcome, Replay)> {
    let obj = decomposition::cached(shape, decomposition)?;
    let sim = Simulator::new(hand, &obj, params.clone())?;
    let mut r = Replay::default();
    let out = sim.run(grasp, seed, index, Some(&mut r));
    Ok((out, r))
}
