//! Parameters of the grasp simulation, with their documented defaults.

use crate::error::{Error, Result};
use crate::hand::bounds::{self, num, Range};
use crate::hand::HandModel;

/// Every knob of the simulation protocol (paper III.A). Units: SI.
#[derive(Clone, Debug, PartialEq)]
pub struct SimParams {
    // --- physics ---
    /// Physics time step (s), also the control tick of the fingers. Default 1/120, or the hand
    /// file's `simulation.dt` (as the three solver settings below); in (0, 0.02].
    ///
    /// The solver settings (`dt`, `solver_iterations`, `pgs_iterations`,
    /// `stabilization_iterations`, `simplified_friction`) are chosen by label agreement with
    /// converged labels (1/1920 s, 16 substeps x 4 PGS iterations, Coulomb friction per contact
    /// point), per unit of cost: `grasp6d bench convergence` measures them, and the chaos floor
    /// of marginal grasps, which no setting can pass; `docs/results/sim_convergence.json` holds
    /// the figures.
    pub dt: f32,
    /// Solver substeps per step (rapier's `num_solver_iterations`: each one rebuilds and solves
    /// the constraints). Default 3; 1 to 256 (also once refined, x 2^`max_refinements`).
    pub solver_iterations: usize,
    /// Projected Gauss-Seidel iterations inside each substep. Default 2; 1 to 64.
    pub pgs_iterations: usize,
    /// Stabilization (position-correction) iterations inside each substep; 0 leaves rapier's
    /// position correction to the velocity pass. Default 1 (rapier's); 0 to 64.
    pub stabilization_iterations: usize,
    /// Contact stiffness (N/m), the same for every object: a grip of F newtons sinks a phalanx
    /// F / stiffness into the object once the contact is resolved. rapier's soft contacts are
    /// set by a natural frequency, which makes the stiffness proportional to the mass a contact
    /// moves (light objects sank millimetres); each grasp's world converts this stiffness to the
    /// frequency sqrt(k / m) / 2 pi of its own masses (see `GraspWorld::new`). Default: the hand
    /// file's (2e6 N/m, Klamp't's); in `bounds::STIFFNESS`, [1e3, 1e9] N/m (silicone to steel).
    pub contact_stiffness: f64,
    /// Damping ratio of the contacts (dimensionless, so mass-independent too). Default 1; in [0, 10].
    pub contact_damping_ratio: f32,
    /// rapier's simplified friction (one Coulomb friction constraint per contact manifold, at
    /// its centre, plus a twist constraint about the normal) instead of one friction
    /// constraint per contact point. Default false: per point agrees better with the converged
    /// labels at about the same cost.
    pub simplified_friction: bool,
    /// Coulomb friction coefficient between hand and object. Default: the hand file's (1.0, as
    /// in Klamp't); in (0, 10] (rubber on rubber is about 1 to 2).
    pub friction: f32,
    /// Object density (kg/m^3) used for its mass and inertia when `object_mass` is None.
    /// Default 500: a household object of solid plastic or wood, somewhat hollow. In (1, 3e4]
    /// kg/m^3 (foams to tungsten).
    pub object_density: f64,
    /// Object mass (kg), overriding the density (the inertia is scaled to it); in [1e-3, 100] kg.
    pub object_mass: Option<f64>,
    // --- hand ---
    /// Grip force setting per finger (N): each joint motor's torque limit is this force times
    /// the joint's lever to the fingertip pad (see `HandRig`). Default: the hand file's (30 N);
    /// must lie in the hand's range (the RobotiQ's 15 to 60 N), itself within (0, 1e4] N.
    pub grip_force: f64,
    /// A touching phalanx is blocked once the object's contact forces oppose its closing with a
    /// torque about its joint of at least this fraction of the joint's torque limit, on average
    /// over `block_window`. Default: the hand file's (0.02: Klamp't blocks a touching link that
    /// lags its command by 0.04 deg, and the motors here reach their limit at a 2 deg lag); in
    /// (0, 1]: 0 would block a phalanx at its first touch, above 1 never.
    pub block_torque_fraction: f64,
    /// The window (s) over which a phalanx's resisting torque is averaged: an impact's impulse
    /// counts as the same force at every step. Default 1/60 s; in (0, 1] s.
    pub block_window: f32,
    /// Joint error (deg) at which a joint motor reaches its torque limit: the motors' stiffness is
    /// torque limit / this. Default 2 deg; in (0, 30] deg.
    pub saturation_error_deg: f64,
    /// Time (s) a joint motor must act at its torque limit without a break for its finger to stop
    /// (the drive force reached the grip setting). Default 0.025 s; in (0, 1] s.
    pub saturation_time: f32,
    /// Closing speed of the command (g per s). Default: the hand file's (255: closed in 1 s); in
    /// (0, 1e6], with a free close, command_max / closing_speed, of 0.01 to 5 s.
    pub closing_speed: f64,
    /// The hand's posture value (rad), fixed during the simulation: the RobotiQ's scissor angle
    /// of fingers 1 and 2 (default 0, its basic mode), the Barrett's spread; each posture joint
    /// is held at its factor times this. Default: the hand file's; every posture joint within its
    /// limits.
    pub posture: f64,
    // --- protocol ---
    /// Closing phase length (s): the command reaches its maximum after command_max /
    /// closing_speed (1 s), then the fingers hold. Default 1.25 s; in (0, 60] s and at least the
    /// free close, command_max / closing_speed.
    pub closing_time: f32,
    /// The closing phase ends early when every finger has stopped and the object has been at
    /// rest this long (s). Default 0.1 s; in [0, 10] s.
    pub settle_time: f32,
    /// Mean speed (m/s) of the object's centre of mass relative to the hand, over the last
    /// `settle_time`, below which it is at rest ("not moving"). Default 0.01; in [0, 1] m/s.
    pub rest_speed: f32,
    /// Mean spin (rad/s) over the last `settle_time` below which the object is at rest. Default
    /// 1: "still moving" means knocked away, and an object that only turns slowly in the grip
    /// (a ring about its axis, say) is left to the shakes to judge. In [0, 100] rad/s.
    pub rest_angular_speed: f32,
    /// Number of shakes. Default 10 (the paper); at most 1000.
    pub shakes: u32,
    /// Shake amplitude (m): each shake moves the hand by a displacement whose x, y, z (hand
    /// frame) are uniform in [-a, a], and back. Default 0.04 m; in [0, 0.5] m, with a peak
    /// acceleration (`shake_duration`) of at most 1000 m/s^2 (100 g).
    pub shake_amplitude: f32,
    /// Duration (s) of one shake, out and back along a smooth (1 - cos) profile: the peak
    /// acceleration of an axis is a * 2 pi^2 / T^2 (12.6 m/s^2, 1.3 g, at the defaults).
    /// Default 0.25 s; in (0, 60] s.
    pub shake_duration: f32,
    /// Loose criterion: the object's centre of mass, in the hand frame, moves farther than this
    /// (m) from where it was at the end of closing. Default 0.03 m; in (0, 0.5] m.
    pub slip_distance: f32,
    /// Loose criterion: the centre of mass leaves the hand region (the convex hull of the palm
    /// and finger boxes at the end of closing, grown by this margin, m) having been inside it.
    /// Default 0.01 m; in [0, 0.5] m.
    pub region_margin: f32,
    /// A phalanx is "in contact" when a contact point with the object is within this distance
    /// (m). Default: the hand file's collision padding (1 mm); in [0, 0.01] m.
    pub contact_distance: f32,
    // --- sanity (invalid) ---
    /// Any body faster than this (m/s) is a runaway: invalid. Default 20; in (0, 1000].
    pub max_speed: f32,
    /// Any body spinning faster than this (rad/s) is a runaway: invalid. Default 500; in (0, 1e5].
    pub max_angular_speed: f32,
    /// A hand-object penetration deeper than this (m) is a blow-up: invalid. Default 0.01; in
    /// (0, 0.1].
    pub max_penetration: f32,
    /// A joint whose anchors separate by more than this (m) broke: invalid. Default 0.01; in
    /// (0, 0.1].
    pub max_joint_drift: f32,
    // --- refinement ---
    /// The solver has not resolved a grasp whose closing ends with a phalanx more than this (m)
    /// inside the object, or that blew up (non-finite, runaway, deeper than `max_penetration`):
    /// such a grasp is simulated again with twice the substeps (same step, same control, same
    /// shakes). A geometric tolerance, independent of the step. Default 0.001 (1 mm); in (0, 0.1].
    pub penetration_tolerance: f32,
    /// How many times an unresolved grasp may be simulated again, doubling the substeps each
    /// time; one still unresolved after that is invalid (`unresolved`). 0 turns refinement off.
    /// Default 2 (up to 4 times the substeps); at most 5.
    pub max_refinements: u32,
    // --- recording ---
    /// Record one replay frame every this many steps (replay only). Default 4; at least 1.
    pub record_every: u32,
}

impl SimParams {
    /// The defaults for `hand`: grip force, friction, thresholds and speed from its file, and the
    /// step and solver iterations its file's `simulation` states (else the global defaults).
    pub fn for_hand(hand: &HandModel) -> Self {
        let p = &hand.params;
        let s = &p.simulation;
        SimParams {
            dt: s.dt.map_or(1.0 / 120.0, |dt| dt as f32),
            solver_iterations: s.solver_iterations.unwrap_or(3),
            pgs_iterations: s.pgs_iterations.unwrap_or(2),
            stabilization_iterations: s.stabilization_iterations.unwrap_or(1),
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

    /// Checks every parameter against its range (each field's doc; `hand::bounds`), naming the
    /// first bad one and its range.
    pub fn validate(&self, hand: &HandModel) -> Result<()> {
        self.validate_solver()?;
        self.validate_hand(hand)?;
        self.validate_protocol()
    }

    /// The step, the solver and the contacts.
    fn validate_solver(&self) -> Result<()> {
        within32("dt", self.dt, bounds::DT)?;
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
        within("contact_stiffness", self.contact_stiffness, bounds::STIFFNESS)?;
        within32("contact_damping_ratio", self.contact_damping_ratio, bounds::CONTACT_DAMPING_RATIO)?;
        within32("friction", self.friction, bounds::FRICTION)?;
        within("object_density", self.object_density, bounds::OBJECT_DENSITY)?;
        if let Some(m) = self.object_mass {
            within("object_mass", m, bounds::OBJECT_MASS)?;
        }
        Ok(())
    }

    /// The hand's settings, within its ranges.
    fn validate_hand(&self, hand: &HandModel) -> Result<()> {
        let gf = &hand.params.grip_force_n;
        if !(self.grip_force.is_finite() && gf.min <= self.grip_force && self.grip_force <= gf.max) {
            return bad("grip_force", self.grip_force, &format!("in [{}, {}] N (the hand's range)", gf.min, gf.max));
        }
        within("block_torque_fraction", self.block_torque_fraction, bounds::BLOCK_TORQUE_FRACTION)?;
        within("saturation_error_deg", self.saturation_error_deg, bounds::SATURATION_ERROR_DEG)?;
        for (n, v) in [("block_window", self.block_window), ("saturation_time", self.saturation_time)] {
            if !(pos(v as f64) && v <= 1.0) {
                return bad(n, v, "in (0, 1] s");
            }
        }
        within("closing_speed", self.closing_speed, bounds::CLOSING_SPEED)?;
        let free = hand.params.command_max / self.closing_speed;
        if !bounds::FREE_CLOSING_TIME.contains(free) {
            let want = format!(
                "such that the free-closing time command_max / closing_speed (here {} s) is in {}",
                num(free),
                bounds::FREE_CLOSING_TIME
            );
            return bad("closing_speed", self.closing_speed, &want);
        }
        if (self.closing_time as f64) < free {
            let want =
                format!("at least the free-closing time command_max / closing_speed = {} s, so that the fingers can close", num(free));
            return bad("closing_time", self.closing_time, &want);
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
        within32("settle_time", self.settle_time, bounds::SETTLE_TIME)?;
        within32("rest_speed", self.rest_speed, bounds::REST_SPEED)?;
        within32("rest_angular_speed", self.rest_angular_speed, bounds::REST_ANGULAR_SPEED)?;
        within32("shake_amplitude", self.shake_amplitude, bounds::PROTOCOL_DISTANCE)?;
        within32("region_margin", self.region_margin, bounds::PROTOCOL_DISTANCE)?;
        within32("contact_distance", self.contact_distance, bounds::PADDING)?;
        if self.shakes > 1000 {
            return bad("shakes", self.shakes, "at most 1000");
        }
        if !(pos(self.shake_duration as f64) && self.shake_duration <= 60.0) {
            return bad("shake_duration", self.shake_duration, "in (0, 60] s");
        }
        let accel = self.shake_amplitude as f64 * 2.0 * std::f64::consts::PI.powi(2) / (self.shake_duration as f64).powi(2);
        if self.shake_amplitude > 0.0 && !bounds::SHAKE_ACCELERATION.contains(accel) {
            let v = format!("{} m over {} s", self.shake_amplitude, self.shake_duration);
            let want = format!(
                "a shake whose peak acceleration amplitude x 2 pi^2 / duration^2 (here {accel:.0} m/s^2) is in {}",
                bounds::SHAKE_ACCELERATION
            );
            return bad("shake_amplitude", v, &want);
        }
        within32("slip_distance", self.slip_distance, bounds::SLIP_DISTANCE)?;
        within32("max_speed", self.max_speed, bounds::MAX_SPEED)?;
        within32("max_angular_speed", self.max_angular_speed, bounds::MAX_ANGULAR_SPEED)?;
        within32("max_penetration", self.max_penetration, bounds::MAX_DEPTH)?;
        within32("max_joint_drift", self.max_joint_drift, bounds::MAX_DEPTH)?;
        within32("penetration_tolerance", self.penetration_tolerance, bounds::MAX_DEPTH)?;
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

/// `name = value` inside `range`, or the error naming both.
fn within(name: &str, value: f64, range: Range) -> Result<()> {
    if range.contains(value) {
        Ok(())
    } else {
        bad(name, num(value), &format!("in {range}"))
    }
}

/// `within` for an f32 parameter, written as its shortest decimal (0.1, not 0.100000001).
fn within32(name: &str, value: f32, range: Range) -> Result<()> {
    within(name, value.to_string().parse().unwrap_or(value as f64), range)
}

fn pos(x: f64) -> bool {
    x.is_finite() && x > 0.0
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hand::actuation::tests::edited;
    use crate::hand::SHIPPED;
    use serde_json::json;

    #[test]
    fn a_hand_file_states_its_step_and_iterations_and_nothing_else_changes() {
        let h = HandModel::shipped("robotiq_2f85").unwrap();
        let d = SimParams::for_hand(&h);
        let (dt, it, pgs, stab) = (d.dt, d.solver_iterations, d.pgs_iterations, d.stabilization_iterations);
        assert_eq!((dt, it, pgs, stab), (1.0 / 120.0, 3, 2, 1), "without the section: the global defaults");
        let only_dt = HandModel::from_text(SHIPPED[1].urdf, &edited("/simulation", json!({"dt": 0.002}))).unwrap();
        assert_eq!(SimParams::for_hand(&only_dt), SimParams { dt: 0.002, ..d.clone() });
        let all = json!({"dt": 1.0 / 480.0, "solver_iterations": 8, "pgs_iterations": 3, "stabilization_iterations": 0});
        let s = HandModel::from_text(SHIPPED[1].urdf, &edited("/simulation", all)).unwrap();
        let p = SimParams::for_hand(&s);
        let want = SimParams { dt: 1.0 / 480.0, solver_iterations: 8, pgs_iterations: 3, stabilization_iterations: 0, ..d };
        assert_eq!(p, want);
        p.validate(&s).unwrap();
        // the largest a file may state still validates once refined (x 2^max_refinements)
        let most = HandModel::from_text(SHIPPED[1].urdf, &edited("/simulation", json!({"solver_iterations": 64}))).unwrap();
        SimParams::for_hand(&most).validate(&most).unwrap();
    }

    #[test]
    fn every_default_is_valid_and_each_parameter_outside_its_range_is_refused_with_it() {
        for s in SHIPPED {
            let h = HandModel::shipped(s.name).unwrap();
            SimParams::for_hand(&h).validate(&h).unwrap();
        }
        let h = HandModel::default();
        let d = SimParams::for_hand(&h);
        let cases: Vec<(SimParams, &str)> = vec![
            (SimParams { friction: 1e30, ..d.clone() }, "friction = 1e30: must be in (0, 10]"),
            (SimParams { friction: 0.0, ..d.clone() }, "friction = 0: must be in (0, 10]"),
            (SimParams { contact_stiffness: 1.0, ..d.clone() }, "contact_stiffness = 1: must be in [1000, 1e9] N/m"),
            (SimParams { contact_damping_ratio: -1.0, ..d.clone() }, "contact_damping_ratio = -1: must be in [0, 10]"),
            (SimParams { object_density: 1.0, ..d.clone() }, "object_density = 1: must be in (1, 3e4] kg/m^3"),
            (SimParams { object_density: 1e5, ..d.clone() }, "object_density = 1e5: must be in (1, 3e4] kg/m^3"),
            (SimParams { object_mass: Some(1e3), ..d.clone() }, "object_mass = 1000: must be in [0.001, 100] kg"),
            (SimParams { grip_force: 600.0, ..d.clone() }, "grip_force = 600: must be in [15, 60] N"),
            (SimParams { block_torque_fraction: 0.0, ..d.clone() }, "block_torque_fraction = 0: must be in (0, 1]"),
            (SimParams { saturation_error_deg: 90.0, ..d.clone() }, "saturation_error_deg = 90: must be in (0, 30] deg"),
            (SimParams { closing_speed: 1e308, ..d.clone() }, "closing_speed = 1e308: must be in (0, 1e6] per s"),
            (SimParams { closing_speed: 25.5, ..d.clone() }, "closing_speed = 25.5: must be such that the free-closing time command_max / closing_speed (here 10 s) is in [0.01, 5] s"),
            (SimParams { closing_speed: 100.0, ..d.clone() }, "closing_time = 1.25: must be at least the free-closing time command_max / closing_speed = 2.55 s"),
            (SimParams { settle_time: 100.0, ..d.clone() }, "settle_time = 100: must be in [0, 10] s"),
            (SimParams { rest_speed: 5.0, ..d.clone() }, "rest_speed = 5: must be in [0, 1] m/s"),
            (SimParams { rest_angular_speed: 1e3, ..d.clone() }, "rest_angular_speed = 1000: must be in [0, 100] rad/s"),
            (SimParams { shake_amplitude: 2.0, ..d.clone() }, "shake_amplitude = 2: must be in [0, 0.5] m"),
            (SimParams { shake_duration: 0.01, ..d.clone() }, "shake_amplitude = 0.04 m over 0.01 s: must be a shake whose peak acceleration amplitude x 2 pi^2 / duration^2 (here 7896 m/s^2) is in (0, 1000] m/s^2"),
            (SimParams { region_margin: -0.1, ..d.clone() }, "region_margin = -0.1: must be in [0, 0.5] m"),
            (SimParams { contact_distance: 0.1, ..d.clone() }, "contact_distance = 0.1: must be in [0, 0.01] m"),
            (SimParams { slip_distance: 0.0, ..d.clone() }, "slip_distance = 0: must be in (0, 0.5] m"),
            (SimParams { max_speed: 1e4, ..d.clone() }, "max_speed = 1e4: must be in (0, 1000] m/s"),
            (SimParams { max_angular_speed: 1e6, ..d.clone() }, "max_angular_speed = 1e6: must be in (0, 1e5] rad/s"),
            (SimParams { max_penetration: 1.0, ..d.clone() }, "max_penetration = 1: must be in (0, 0.1] m"),
            (SimParams { max_joint_drift: 0.0, ..d.clone() }, "max_joint_drift = 0: must be in (0, 0.1] m"),
            (SimParams { penetration_tolerance: 0.5, ..d.clone() }, "penetration_tolerance = 0.5: must be in (0, 0.1] m"),
            (SimParams { dt: 0.1, ..d.clone() }, "dt = 0.1: must be in (0, 0.02] s"),
        ];
        for (p, want) in cases {
            let e = p.validate(&h).unwrap_err().to_string();
            assert!(e.contains(&format!("simulation parameter {want}")), "{want}: {e}");
        }
    }
}
