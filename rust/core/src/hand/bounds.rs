//! The physical ranges of the numbers a hand's actuation file and the simulation take
//! (docs/hands.md, "Physical bounds"). Each is wide enough for any real hand and narrow enough that
//! a typo (2550 for 255) or an absurd value (a friction of 1e308) is refused at load, with the
//! range in the message, instead of giving a dataset of failed grasps.

use std::fmt;

/// A closed or half-open interval of a quantity, with its unit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Range {
    pub lo: f64,
    pub hi: f64,
    /// Whether `lo` itself is excluded (`(lo, hi]`) or allowed (`[lo, hi]`).
    pub lo_open: bool,
    pub unit: &'static str,
}

impl Range {
    /// `(lo, hi]`.
    pub const fn above(lo: f64, hi: f64, unit: &'static str) -> Self {
        Range { lo, hi, lo_open: true, unit }
    }

    /// `[lo, hi]`.
    pub const fn within(lo: f64, hi: f64, unit: &'static str) -> Self {
        Range { lo, hi, lo_open: false, unit }
    }

    /// Whether `x` is finite and inside.
    pub fn contains(&self, x: f64) -> bool {
        x.is_finite() && (if self.lo_open { x > self.lo } else { x >= self.lo }) && x <= self.hi
    }
}

impl fmt::Display for Range {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let open = if self.lo_open { "(" } else { "[" };
        let unit = if self.unit.is_empty() { String::new() } else { format!(" {}", self.unit) };
        write!(f, "{open}{}, {}]{unit}", num(self.lo), num(self.hi))
    }
}

/// A number as a person writes it: 1e4, 0.01, 255, 1e-6.
pub fn num(x: f64) -> String {
    if x != 0.0 && x.is_finite() && !(1e-3..1e4).contains(&x.abs()) {
        format!("{x:e}")
    } else {
        format!("{x}")
    }
}

/// The finger command at closed: 255 on the Robotiq and Barrett controllers, 1 or 100 on others.
pub const COMMAND_MAX: Range = Range::above(0.0, 1e4, "");
/// How fast the command grows (per second).
pub const CLOSING_SPEED: Range = Range::above(0.0, 1e6, "per s");
/// A free close, `command_max / closing_speed`: real hands take 0.05 s (fast parallel grippers)
/// to a few seconds.
pub const FREE_CLOSING_TIME: Range = Range::within(0.01, 5.0, "s");
/// Grip force at a pad: from a gentle pinch to the strongest industrial grippers.
pub const GRIP_FORCE: Range = Range::above(0.0, 1e4, "N");
/// Fraction of a joint's torque limit at which a touching phalanx counts as blocked: 0 would
/// block a phalanx at its first touch, above 1 never.
pub const BLOCK_TORQUE_FRACTION: Range = Range::above(0.0, 1.0, "");
/// Coulomb friction between hand and object: rubber on rubber is about 1 to 2.
pub const FRICTION: Range = Range::above(0.0, 10.0, "");
pub const RESTITUTION: Range = Range::within(0.0, 1.0, "");
/// The distance within which a phalanx counts as touching.
pub const PADDING: Range = Range::within(0.0, 0.01, "m");
/// Contact stiffness: soft silicone pads (1e3 N/m: a 10 N grip sinks 1 cm) to steel (1e9).
pub const STIFFNESS: Range = Range::within(1e3, 1e9, "N/m");
/// A prismatic drive's position error at its force limit.
pub const SATURATION_ERROR_M: Range = Range::above(0.0, 0.01, "m");
/// A revolute drive's angle error at its torque limit.
pub const SATURATION_ERROR_DEG: Range = Range::above(0.0, 30.0, "deg");
/// How far the hand frame, a pad's point, may lie from its link's origin.
pub const REACH: Range = Range::within(0.0, 1.0, "m");
/// How far from 1 the length of a direction given as a unit vector (the approach, the x axis, a
/// pad's normal) may be.
pub const UNIT_TOLERANCE: f64 = 1e-6;
/// The least angle between the palm's x axis and its approach.
pub const X_AXIS_MIN_ANGLE_DEG: f64 = 10.0;
/// The physics step: at most 1/50 s (a free close of 0.01 s takes at least a step).
pub const DT: Range = Range::above(0.0, 0.02, "s");
/// Solver substeps per step, a hand's default: refinement doubles them up to twice
/// (`SimParams::max_refinements`), and the simulation takes at most 256.
pub const SOLVER_ITERATIONS: (usize, usize) = (1, 64);
/// PGS iterations per substep.
pub const PGS_ITERATIONS: (usize, usize) = (1, 64);
/// Stabilization iterations per substep (0: rapier's position correction by the velocity pass).
pub const STABILIZATION_ITERATIONS: (usize, usize) = (0, 64);
/// A posture joint's factor.
pub const POSTURE_FACTOR: Range = Range::within(-10.0, 10.0, "");
/// How far a rule may turn a joint over the whole stroke (a rate x `command_max`): two turns.
pub const RULE_STROKE_DEG: Range = Range::within(0.0, 720.0, "deg");
/// How far a rule may slide a joint over the whole stroke.
pub const RULE_STROKE_M: Range = Range::within(0.0, 1.0, "m");
/// `lock_and_curl`'s distal gain.
pub const DISTAL_GAIN_DEG: Range = Range::within(0.0, 360.0, "deg");

// The simulation's own parameters (`sim::SimParams::validate`).

/// Object density: foams (from about 10) to tungsten (19 300).
pub const OBJECT_DENSITY: Range = Range::above(1.0, 3e4, "kg/m^3");
/// Object mass: a gram to 100 kg.
pub const OBJECT_MASS: Range = Range::within(1e-3, 100.0, "kg");
pub const CONTACT_DAMPING_RATIO: Range = Range::within(0.0, 10.0, "");
/// The rest and settle windows, the closing phase and a shake.
pub const SETTLE_TIME: Range = Range::within(0.0, 10.0, "s");
pub const REST_SPEED: Range = Range::within(0.0, 1.0, "m/s");
pub const REST_ANGULAR_SPEED: Range = Range::within(0.0, 100.0, "rad/s");
/// Distances of the protocol: a shake's amplitude, the region margin, the slip that counts as
/// loose; half a metre is beyond any hand.
pub const PROTOCOL_DISTANCE: Range = Range::within(0.0, 0.5, "m");
pub const SLIP_DISTANCE: Range = Range::above(0.0, 0.5, "m");
/// A shake's peak acceleration, amplitude x 2 pi^2 / duration^2: 100 g.
pub const SHAKE_ACCELERATION: Range = Range::above(0.0, 1000.0, "m/s^2");
/// Blow-up limits.
pub const MAX_SPEED: Range = Range::above(0.0, 1000.0, "m/s");
pub const MAX_ANGULAR_SPEED: Range = Range::above(0.0, 1e5, "rad/s");
/// Penetration and drift limits, and the refinement's tolerance.
pub const MAX_DEPTH: Range = Range::above(0.0, 0.1, "m");

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_contain_and_print_their_bounds() {
        assert!(COMMAND_MAX.contains(255.0) && COMMAND_MAX.contains(1e4));
        assert!(!COMMAND_MAX.contains(0.0) && !COMMAND_MAX.contains(1e308) && !COMMAND_MAX.contains(f64::NAN));
        assert!(RESTITUTION.contains(0.0) && !RESTITUTION.contains(-1e-9));
        assert_eq!(COMMAND_MAX.to_string(), "(0, 1e4]");
        assert_eq!(STIFFNESS.to_string(), "[1000, 1e9] N/m");
        assert_eq!(FREE_CLOSING_TIME.to_string(), "[0.01, 5] s");
        assert_eq!(num(255.0), "255");
        assert_eq!(num(1e-6), "1e-6");
    }
}
