//! Parameters of the grasp simulation, with their documented defaults.

use crate::error::{Error, Result};
use crate::hand::HandModel;

/// Every knob of the simulation protocol (paper III.A). Units: SI.
#[derive(Clone, Debug, PartialEq)]
pub struct SimParams {
    // --- physics ---
    /// Physics time step (s), also the control tick of the fingers. Default 1/120.
    ///
    /// The solver settings (`dt`, `solver_iterations`, `pgs_iterations`,
    /// `stabilization_iterations`, `simplified_friction`) are chosen by label agreement with
    /// converged labels (1/1920 s, 16 substeps x 4 PGS iterations, Coulomb friction per contact
    /// point), per unit of cost: `grasp6d bench convergence` measures them, and the chaos floor
    /// of marginal grasps, which no setting can pass; `docs/results/sim_convergence.json` holds
    /// the figures.
    pub dt: f32,
    /// Solver substeps per step (rapier's `num_solver_iterations`: each one rebuilds and solves
    /// the constraints). Default 3.
    pub solver_iterations: usize,
    /// Projected Gauss-Seidel iterations inside each substep. Default 2.
    pub pgs_iterations: usize,
    /// Stabilization (position-correction) iterations inside each substep; 0 leaves rapier's
    /// position correction to the velocity pass. Default 1 (rapier's).
    pub stabilization_iterations: usize,
    /// Contact stiffness (N/m), the same for every object: a grip of F newtons sinks a phalanx
    /// F / stiffness into the object once the contact is resolved. rapier's soft contacts are
    /// set by a natural frequency, which makes the stiffness proportional to the mass a contact
    /// moves (light objects sank millimetres); each grasp's world converts this stiffness to the
    /// frequency sqrt(k / m) / 2 pi of its own masses (see `GraspWorld::new`). Default: the hand
    /// file's (2e6 N/m, Klamp't's).
    pub contact_stiffness: f64,
    /// Damping ratio of the contacts (dimensionless, so mass-independent too). Default 1.
    pub contact_damping_ratio: f32,
    /// rapier's simplified friction (one Coulomb friction constraint per contact manifold, at
    /// its centre, plus a twist constraint about the normal) instead of one friction
    /// constraint per contact point. Default false: per point agrees better with the converged
    /// labels at about the same cost.
    pub simplified_friction: bool,
    /// Coulomb friction coefficient between hand and object. Default: the hand file's (1.0, as
    /// in Klamp't).
    pub friction: f32,
    /// Object density (kg/m^3) used for its mass and inertia when `object_mass` is None.
    /// Default 500: a household object of solid plastic or wood, somewhat hollow.
    pub object_density: f64,
    /// Object mass (kg), overriding the density (the inertia is scaled to it).
    pub object_mass: Option<f64>,
    // --- hand ---
    /// Grip force setting per finger (N): each joint motor's torque limit is this force times
    /// the joint's lever to the fingertip pad (see `HandRig`). Default: the hand file's (30 N);
    /// must lie in the hand's range (15 to 60 N).
    pub grip_force: f64,
    /// A touching phalanx is blocked once the object's contact forces oppose its closing with a
    /// torque about its joint of at least this fraction of the joint's torque limit, on average
    /// over `block_window`. Default: the hand file's (0.02: Klamp't blocks a touching link that
    /// lags its command by 0.04 deg, and the motors here reach their limit at a 2 deg lag).
    pub block_torque_fraction: f64,
    /// The window (s) over which a phalanx's resisting torque is averaged: an impact's impulse
    /// counts as the same force at every step. Default 1/60 s.
    pub block_window: f32,
    /// Joint error (deg) at which a joint motor reaches its torque limit: the motors' stiffness is
    /// torque limit / this. Default 2 deg.
    pub saturation_error_deg: f64,
    /// Time (s) a joint motor must act at its torque limit without a break for its finger to stop
    /// (the drive force reached the grip setting). Default 0.025 s.
    pub saturation_time: f32,
    /// Closing speed of the command (g per s). Default: the hand file's (255: closed in 1 s).
    pub closing_speed: f64,
    /// The hand's posture value (rad), fixed during the simulation: the RobotiQ's scissor angle
    /// of fingers 1 and 2 (default 0, its basic mode), the Barrett's spread; each posture joint
    /// is held at its factor times this. Default: the hand file's.
    pub posture: f64,
    // --- protocol ---
    /// Closing phase length (s): the command reaches its maximum after command_max /
    /// closing_speed (1 s), then the fingers hold. Default 1.25 s.
    pub closing_time: f32,
    /// The closing phase ends early when every finger has stopped and the object has been at
    /// rest this long (s). Default 0.1 s.
    pub settle_time: f32,
    /// Mean speed (m/s) of the object's centre of mass relative to the hand, over the last
    /// `settle_time`, below which it is at rest ("not moving"). Default 0.01.
    pub rest_speed: f32,
    /// Mean spin (rad/s) over the last `settle_time` below which the object is at rest. Default
    /// 1: "still moving" means knocked away, and an object that only turns slowly in the grip
    /// (a ring about its axis, say) is left to the shakes to judge.
    pub rest_angular_speed: f32,
    /// Number of shakes. Default 10 (the paper).
    pub shakes: u32,
    /// Shake amplitude (m): each shake moves the hand by a displacement whose x, y, z (hand
    /// frame) are uniform in [-a, a], and back. Default 0.04 m.
    pub shake_amplitude: f32,
    /// Duration (s) of one shake, out and back along a smooth (1 - cos) profile: the peak
    /// acceleration of an axis is a * 2 pi^2 / T^2 (12.6 m/s^2, 1.3 g, at the defaults).
    /// Default 0.25 s.
    pub shake_duration: f32,
    /// Loose criterion: the object's centre of mass, in the hand frame, moves farther than this
    /// (m) from where it was at the end of closing. Default 0.03 m.
    pub slip_distance: f32,
    /// Loose criterion: the centre of mass leaves the hand region (the convex hull of the palm
    /// and finger boxes at the end of closing, grown by this margin, m) having been inside it.
    /// Default 0.01 m.
    pub region_margin: f32,
    /// A phalanx is "in contact" when a contact point with the object is within this distance
    /// (m). Default: the hand file's collision padding (1 mm).
    pub contact_distance: f32,
    // --- sanity (invalid) ---
    /// Any body faster than this (m/s) is a runaway: invalid. Default 20.
    pub max_speed: f32,
    /// Any body spinning faster than this (rad/s) is a runaway: invalid. Default 500.
    pub max_angular_speed: f32,
    /// A hand-object penetration deeper than this (m) is a blow-up: invalid. Default 0.01.
    pub max_penetration: f32,
    /// A joint whose anchors separate by more than this (m) broke: invalid. Default 0.01.
    pub max_joint_drift: f32,
    // --- refinement ---
    /// The solver has not resolved a grasp whose closing ends with a phalanx more than this (m)
    /// inside the object, or that blew up (non-finite, runaway, deeper than `max_penetration`):
    /// such a grasp is simulated again with twice the substeps (same step, same control, same
    /// shakes). A geometric tolerance, independent of the step. Default 0.001 (1 mm).
    pub penetration_tolerance: f32,
    /// How many times an unresolved grasp may be simulated again, doubling the substeps each
    /// time; one still unresolved after that is invalid (`unresolved`). 0 turns refinement off.
    /// Default 2 (up to 4 times the substeps).
    pub max_refinements: u32,
    // --- recording ---
    /// Record one replay frame every this many steps (replay only). Default 4.
    pub record_every: u32,
}

impl SimParams {
    /// The defaults for `hand` (grip force, friction, thresholds and speed from its file).
    pub fn for_hand(hand: &HandModel) -> Self {
        let p = &hand.params;
        SimParams {
            dt: 1.0 / 120.0,
            solver_iterations: 3,
            pgs_iterations: 2,
            stabilization_iterations: 1,
            contact_stiffness: p.contact.stiffness_n_per_m,
            contact_damping_ratio: 1.0,
            friction: p.contact.friction as f32,
            simplified_friction: false,
            object_density: 500.0,
            object_mass: None,
            grip_force: p.grip_force_n.default,
            block_torque_fraction: p.block_torque_fraction,
            block_window: 1.0 / 60.0,
            saturation_error_deg: 2.0,
            saturation_time: 0.025,
            closing_speed: p.closing_speed_g_per_s,
            posture: hand.posture_default,
            closing_time: 1.25,
            settle_time: 0.1,
            rest_speed: 0.01,
            rest_angular_speed: 1.0,
            shakes: 10,
            shake_amplitude: 0.04,
            shake_duration: 0.25,
            slip_distance: 0.03,
            region_margin: 0.01,
            contact_distance: p.contact.padding_m as f32,
            max_speed: 20.0,
            max_angular_speed: 500.0,
            max_penetration: 0.01,
            max_joint_drift: 0.01,
            penetration_tolerance: 0.001,
            max_refinements: 2,
            record_every: 4,
        }
    }

    /// Checks every parameter, naming the first bad one.
    pub fn validate(&self, hand: &HandModel) -> Result<()> {
        self.validate_solver()?;
        self.validate_hand(hand)?;
        self.validate_protocol()
    }

    /// The step, the solver and the contacts.
    fn validate_solver(&self) -> Result<()> {
        if !(pos(self.dt as f64) && self.dt <= 0.02) {
            return bad("dt", self.dt, "in (0, 0.02] s");
        }
        if !(1..=256).contains(&self.solver_iterations) {
            return bad("solver_iterations", self.solver_iterations, "in 1..=256");
        }
        if self.solver_iterations << self.max_refinements.min(8) > 256 {
            let v = format!("{} with max_refinements {}", self.solver_iterations, self.max_refinements);
            return bad("solver_iterations", v, "at most 256 once refined (solver_iterations x 2^max_refinements)");
        }
        if !(1..=64).contains(&self.pgs_iterations) {
            return bad("pgs_iterations", self.pgs_iterations, "in 1..=64");
        }
        if self.stabilization_iterations > 64 {
            return bad("stabilization_iterations", self.stabilization_iterations, "in 0..=64");
        }
        if !(pos(self.contact_stiffness) && nonneg(self.contact_damping_ratio as f64)) {
            let v = format!("{} (damping ratio {})", self.contact_stiffness, self.contact_damping_ratio);
            return bad("contact_stiffness", v, "> 0 N/m, with a damping ratio >= 0");
        }
        if !nonneg(self.friction as f64) {
            return bad("friction", self.friction, ">= 0");
        }
        if !pos(self.object_density) {
            return bad("object_density", self.object_density, "> 0 kg/m^3");
        }
        if let Some(m) = self.object_mass {
            if !pos(m) {
                return bad("object_mass", m, "> 0 kg");
            }
        }
        Ok(())
    }

    /// The hand's settings, within its ranges.
    fn validate_hand(&self, hand: &HandModel) -> Result<()> {
        let gf = &hand.params.grip_force_n;
        if !(self.grip_force.is_finite() && gf.min <= self.grip_force && self.grip_force <= gf.max) {
            return bad("grip_force", self.grip_force, &format!("in [{}, {}] N (the hand's range)", gf.min, gf.max));
        }
        if !(nonneg(self.block_torque_fraction) && self.block_torque_fraction <= 1.0) {
            return bad("block_torque_fraction", self.block_torque_fraction, "in [0, 1]");
        }
        if !pos(self.saturation_error_deg) {
            return bad("saturation_error_deg", self.saturation_error_deg, "> 0");
        }
        for (n, v) in [("block_window", self.block_window), ("saturation_time", self.saturation_time)] {
            if !(pos(v as f64) && v <= 1.0) {
                return bad(n, v, "in (0, 1] s");
            }
        }
        if !pos(self.closing_speed) {
            return bad("closing_speed", self.closing_speed, "> 0");
        }
        if !self.posture.is_finite() {
            return bad("posture", self.posture, "finite");
        }
        if let Some((j, v)) = hand.posture_outside(self.posture) {
            let want = format!("such that joint {} (at {v}) stays within its limits [{}, {}]", j.name, j.lower, j.upper);
            return bad("posture", self.posture, &want);
        }
        Ok(())
    }

    /// The protocol's times, distances and blow-up limits.
    fn validate_protocol(&self) -> Result<()> {
        if !(pos(self.closing_time as f64) && self.closing_time <= 60.0) {
            return bad("closing_time", self.closing_time, "in (0, 60] s");
        }
        for (n, v) in [
            ("settle_time", self.settle_time),
            ("rest_speed", self.rest_speed),
            ("rest_angular_speed", self.rest_angular_speed),
            ("shake_amplitude", self.shake_amplitude),
            ("region_margin", self.region_margin),
            ("contact_distance", self.contact_distance),
        ] {
            if !nonneg(v as f64) {
                return bad(n, v, ">= 0");
            }
        }
        if self.shakes > 1000 {
            return bad("shakes", self.shakes, "at most 1000");
        }
        if !(pos(self.shake_duration as f64) && self.shake_duration <= 60.0) {
            return bad("shake_duration", self.shake_duration, "in (0, 60] s");
        }
        for (n, v) in [
            ("slip_distance", self.slip_distance),
            ("max_speed", self.max_speed),
            ("max_angular_speed", self.max_angular_speed),
            ("max_penetration", self.max_penetration),
            ("max_joint_drift", self.max_joint_drift),
            ("penetration_tolerance", self.penetration_tolerance),
        ] {
            if !pos(v as f64) {
                return bad(n, v, "> 0");
            }
        }
        if self.max_refinements > 5 {
            return bad("max_refinements", self.max_refinements, "at most 5 (32 times the substeps)");
        }
        if self.record_every == 0 {
            return bad("record_every", 0, ">= 1");
        }
        Ok(())
    }

    /// Number of physics steps in `t` seconds (at least 1).
    pub fn steps(&self, t: f32) -> u32 {
        ((t / self.dt).round() as u32).max(1)
    }
}

/// The error naming a bad parameter, its value and what it must be.
fn bad(name: &str, value: impl std::fmt::Display, want: &str) -> Result<()> {
    Err(Error::Invalid(format!("simulation parameter {name} = {value}: must be {want}")))
}

fn pos(x: f64) -> bool {
    x.is_finite() && x > 0.0
}

fn nonneg(x: f64) -> bool {
    x.is_finite() && x >= 0.0
}
