//! The underactuated finger controller: one command g per finger, turned into three joint-angle
//! targets by the hand's coupling table and Klamp't's after-contact rules (docs/hand.md), with the
//! blocking of each phalanx decided from the simulation's own contacts and joint angles.
//!
//! The controller is a small state machine run before every physics step. Its decisions rest on
//! forces and on windows of fixed length in seconds, never on the step itself, so that they
//! converge as the step is refined:
//! 1. a phalanx that touches the object (a real rapier contact) while the object's contact
//!    forces on it oppose its closing with a torque, about its own joint, of at least
//!    `block_torque_fraction` of that joint's torque limit (mean over the last `block_window`
//!    seconds) becomes *blocked* at the current g: Klamp't's link that "locks on contact", the
//!    force read from the contact instead of from the motor's lag;
//! 2. the finger stops when its distal is blocked, or when one of its joint motors has been at
//!    its torque limit (the drive force reached the grip-force setting) for `saturation_time`
//!    seconds, or when g reaches its maximum;
//! 3. otherwise g advances at the closing speed and the targets follow the rules below.
//!
//! Rules (angles in degrees; `table` is the unobstructed coupling table of the hand file):
//! - nothing blocked: `table(g)`;
//! - proximal blocked at g1: theta1 frozen at its value at g1; the medial curls at
//!   `medial_rate` deg per unit of g from its value at g1; the distal keeps its orientation with
//!   respect to the palm, `theta3 = max(-theta1 - theta2, theta3_min)`; once the medial reaches
//!   its upper limit, the distal curls (below);
//! - medial blocked at g2 (whatever the proximal): theta1 and theta2 frozen at their values at
//!   g2, the distal curls (below);
//! - distal curl from (g_s, theta3_s): `theta3 = min(theta3_max, theta3_s + distal_gain *
//!   (g - g_s) / (command_max - g))`. Klamp't restarts the curl from theta3_min
//!   (`theta3_min + distal_gain (g - ofs) / (255 - g)`, ofs = g1 + 100 or g2), which is the same
//!   curve when the curl starts at theta3_min (always so after a proximal block: the distal has
//!   reached theta3_min by the time the medial reaches its limit) and otherwise jumps the distal
//!   outward; here it starts from where the distal is, so the command stays continuous.
//!
//! Two slips of Klamp't's code are not copied (docs/hand.md): theta1 = 90 in the medial-blocked branch
//! (it is the frozen theta1, at most 70), and the stray factor in the scissor command (the
//! scissor is fixed here).

use crate::hand::HandModel;

/// Why a finger no longer advances its command.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FingerStop {
    /// Still closing.
    Running = 0,
    /// The command reached its maximum without the finger stopping.
    Closed = 1,
    /// The distal phalanx was blocked by the object.
    DistalBlocked = 2,
    /// A joint motor of the finger reached its torque limit (drive force at the grip setting).
    ForceLimit = 3,
}

/// The coupling parameters a finger needs, in degrees and command units, read once from the hand.
#[derive(Clone, Debug)]
pub struct Coupling {
    /// Coupling table: for each joint, (g, deg) breakpoints.
    pub table: [(Vec<f64>, Vec<f64>); 3],
    /// Joint limits (deg), from the URDF.
    pub lower: [f64; 3],
    pub upper: [f64; 3],
    pub medial_rate: f64,
    pub distal_gain: f64,
    pub command_max: f64,
}

impl Coupling {
    /// Reads the coupling of finger `f` (all fingers share the table; limits are the finger's).
    pub fn of(hand: &HandModel, f: usize) -> Self {
        let u = &hand.params.unobstructed;
        let table = [&u.theta1, &u.theta2, &u.theta3].map(|c| (c.g.clone(), c.deg.clone()));
        let joints = hand.fingers[f].joints;
        let lower = joints.map(|j| hand.urdf.joints[j].lower.to_degrees());
        let upper = joints.map(|j| hand.urdf.joints[j].upper.to_degrees());
        Coupling {
            table,
            lower,
            upper,
            medial_rate: hand.params.after_contact.medial_rate_deg_per_g,
            distal_gain: hand.params.after_contact.distal_gain_deg,
            command_max: hand.params.command_max,
        }
    }

    /// The unobstructed angles (deg) at command g, clamped to the joint limits.
    pub fn table(&self, g: f64) -> [f64; 3] {
        std::array::from_fn(|k| crate::math::interp(g, &self.table[k].0, &self.table[k].1).clamp(self.lower[k], self.upper[k]))
    }

    /// The distal curl from (gs, th3s) evaluated at g.
    fn curl(&self, g: f64, gs: f64, th3s: f64) -> f64 {
        let rest = self.command_max - g;
        let th = if rest <= 1e-9 { self.upper[2] } else { th3s + self.distal_gain * (g - gs).max(0.0) / rest };
        th.clamp(th3s.min(self.upper[2]), self.upper[2])
    }
}

/// The state of one finger's controller.
#[derive(Clone, Debug)]
pub struct FingerController {
    pub coupling: Coupling,
    /// The current command.
    pub g: f64,
    /// Command at which each phalanx was blocked (None: free).
    pub blocked_at: [Option<f64>; 3],
    /// Commanded angles (deg) when the proximal was blocked.
    prox_anchor: [f64; 3],
    /// Commanded angles (deg) when the medial was blocked.
    medial_anchor: [f64; 3],
    /// Start (g, theta3) of the distal curl after a proximal block, once the medial hit its limit.
    curl_after_prox: Option<(f64, f64)>,
    pub stop: FingerStop,
    /// Seconds for which a motor of the finger has been at its torque limit without a break.
    saturated_for: f64,
    /// Each phalanx's resisting contact torque (fraction of its joint's limit) over the last
    /// `block_window`.
    resistance: [MovingMean; 3],
}

/// The mean of the last `len` values pushed (fewer at first).
#[derive(Clone, Debug)]
pub struct MovingMean {
    values: std::collections::VecDeque<f64>,
    len: usize,
    sum: f64,
}

impl MovingMean {
    /// A mean over `len` >= 1 values.
    pub fn new(len: usize) -> Self {
        MovingMean { values: std::collections::VecDeque::with_capacity(len.max(1)), len: len.max(1), sum: 0.0 }
    }

    /// The number of steps of `dt` in a window of `seconds` (at least 1).
    pub fn steps(seconds: f64, dt: f64) -> usize {
        ((seconds / dt).round() as usize).max(1)
    }

    pub fn push(&mut self, x: f64) {
        if self.values.len() == self.len {
            self.sum -= self.values.pop_front().unwrap_or(0.0);
        }
        self.values.push_back(x);
        self.sum += x;
    }

    /// The mean over the window (0 before any value).
    pub fn mean(&self) -> f64 {
        if self.values.is_empty() {
            0.0
        } else {
            self.sum / self.values.len() as f64
        }
    }
}

/// What the simulation measured for one finger in the last step, for its controller.
#[derive(Clone, Copy, Debug, Default)]
pub struct FingerSense {
    /// Whether each phalanx touches the object (within the contact distance).
    pub contact: [bool; 3],
    /// The torque with which the object's contact forces on each phalanx oppose the closing of
    /// its joint, as a fraction of that joint's torque limit (>= 0).
    pub resistance: [f64; 3],
    /// Whether each joint motor acted at its torque limit.
    pub saturated: [bool; 3],
}

/// The step-independent rules' settings, from the simulation parameters.
#[derive(Clone, Copy, Debug)]
pub struct ControlRules {
    /// Closing speed of the command (g per s).
    pub speed: f64,
    /// Resisting torque (fraction of the joint's limit) that blocks a touching phalanx.
    pub block_torque_fraction: f64,
    /// Seconds a motor stays at its limit before the finger stops.
    pub saturation_time: f64,
}

impl FingerController {
    /// A controller whose resisting torques are averaged over `window` steps.
    pub fn new(coupling: Coupling, window: usize) -> Self {
        FingerController {
            coupling,
            g: 0.0,
            blocked_at: [None; 3],
            prox_anchor: [0.0; 3],
            medial_anchor: [0.0; 3],
            curl_after_prox: None,
            stop: FingerStop::Running,
            saturated_for: 0.0,
            resistance: std::array::from_fn(|_| MovingMean::new(window)),
        }
    }

    /// Whether the command still advances.
    pub fn running(&self) -> bool {
        self.stop == FingerStop::Running
    }

    /// The commanded angles (deg) at the current command and blocking state.
    pub fn command(&self) -> [f64; 3] {
        self.command_at(self.g)
    }

    /// The commanded angles (deg) at command g, given the current blocking state.
    pub fn command_at(&self, g: f64) -> [f64; 3] {
        let c = &self.coupling;
        if let Some(g2) = self.blocked_at[1] {
            let a = self.medial_anchor;
            return [a[0], a[1], c.curl(g, g2, a[2])];
        }
        if let Some(g1) = self.blocked_at[0] {
            let a = self.prox_anchor;
            let th1 = a[0];
            let th2 = (a[1] + c.medial_rate * (g - g1).max(0.0)).min(c.upper[1]);
            if th2 < c.upper[1] {
                return [th1, th2, (-th1 - th2).max(c.lower[2]).min(a[2].max(c.lower[2]))];
            }
            // the medial is at its limit: the distal curls from where it is.
            let (gs, th3s) = self.curl_after_prox.unwrap_or_else(|| {
                let gs = g1 + (c.upper[1] - a[1]) / c.medial_rate;
                (gs, (-th1 - c.upper[1]).max(c.lower[2]))
            });
            return [th1, c.upper[1], c.curl(g, gs, th3s)];
        }
        c.table(g)
    }

    /// One control tick before a physics step of `dt` seconds, from what the last step
    /// measured. Returns the new commanded angles (deg) and their rates (deg/s) for the motors.
    pub fn tick(&mut self, dt: f64, rules: &ControlRules, sense: &FingerSense) -> ([f64; 3], [f64; 3]) {
        let before = self.command();
        for (m, &r) in self.resistance.iter_mut().zip(&sense.resistance) {
            m.push(r);
        }
        if self.running() {
            for i in 0..3 {
                if self.blocked_at[i].is_none() && sense.contact[i] && self.resistance[i].mean() >= rules.block_torque_fraction {
                    self.block(i, before);
                }
            }
            if self.blocked_at[2].is_some() {
                self.stop = FingerStop::DistalBlocked;
            }
        }
        if self.running() {
            if sense.saturated.iter().any(|&s| s) {
                self.saturated_for += dt;
                // a tolerance for the sum of steps that make up the time exactly
                if self.saturated_for >= rules.saturation_time * (1.0 - 1e-9) {
                    self.stop = FingerStop::ForceLimit;
                }
            } else {
                self.saturated_for = 0.0;
            }
        }
        if self.running() {
            let gmax = self.coupling.command_max;
            self.g = (self.g + rules.speed * dt).min(gmax);
            // the medial reaching its limit after a proximal block starts the distal curl here.
            if let (Some(g1), None, None) = (self.blocked_at[0], self.blocked_at[1], self.curl_after_prox) {
                let c = &self.coupling;
                let a = self.prox_anchor;
                if a[1] + c.medial_rate * (self.g - g1) >= c.upper[1] {
                    let gs = g1 + (c.upper[1] - a[1]) / c.medial_rate;
                    self.curl_after_prox = Some((gs, (-a[0] - c.upper[1]).max(c.lower[2])));
                }
            }
            if self.g >= gmax {
                self.stop = FingerStop::Closed;
            }
        }
        let after = self.command();
        let rate = std::array::from_fn(|k| if dt > 0.0 { (after[k] - before[k]) / dt } else { 0.0 });
        (after, rate)
    }

    /// Marks phalanx `i` blocked at the current command, whose angles are `cmd`.
    fn block(&mut self, i: usize, cmd: [f64; 3]) {
        self.blocked_at[i] = Some(self.g);
        match i {
            0 if self.blocked_at[1].is_none() => self.prox_anchor = cmd,
            1 => self.medial_anchor = cmd,
            _ => {}
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn finger() -> FingerController {
        FingerController::new(Coupling::of(&HandModel::robotiq(), 0), 1)
    }

    const RULES: ControlRules = ControlRules { speed: 1.0, block_torque_fraction: 0.02, saturation_time: 0.03 };

    /// Runs a finger at 1 unit of g per tick, link i touching and resisting from g = at[i].
    fn run(at: [Option<f64>; 3], until: f64) -> FingerController {
        let mut f = finger();
        while f.running() && f.g < until {
            let contact = at.map(|a| a.is_some_and(|a| f.g >= a));
            let sense = FingerSense { contact, resistance: contact.map(|c| if c { 0.1 } else { 0.0 }), saturated: [false; 3] };
            f.tick(1.0, &RULES, &sense);
        }
        f
    }

    #[test]
    fn a_touch_without_resistance_or_a_push_without_contact_blocks_nothing() {
        let mut f = finger();
        for k in 0..100 {
            let touch = FingerSense { contact: [true; 3], resistance: [0.019; 3], saturated: [false; 3] };
            let push = FingerSense { contact: [false; 3], resistance: [1.0; 3], saturated: [false; 3] };
            f.tick(1.0, &RULES, if k % 2 == 0 { &touch } else { &push });
        }
        assert_eq!(f.blocked_at, [None; 3]);
    }

    #[test]
    fn resistance_is_judged_over_the_window() {
        // one step of 1 over a window of 10: a mean of 0.1 blocks, a mean of 0.01 does not
        let mut f = FingerController::new(Coupling::of(&HandModel::robotiq(), 0), 10);
        let quiet = FingerSense { contact: [true, false, false], resistance: [0.0; 3], saturated: [false; 3] };
        for _ in 0..9 {
            f.tick(1.0, &RULES, &quiet);
        }
        let r = |x| FingerSense { resistance: [x, 0.0, 0.0], ..quiet };
        f.tick(1.0, &RULES, &r(0.15));
        assert_eq!(f.blocked_at[0], None, "a mean of 0.015");
        f.tick(1.0, &RULES, &r(0.06));
        assert!(f.blocked_at[0].is_some(), "a mean of 0.021");
    }

    #[test]
    fn free_finger_follows_the_table() {
        let f = run([None; 3], 300.0);
        assert_eq!(f.stop, FingerStop::Closed);
        let c = f.command();
        assert!((c[0] - 70.0).abs() < 1e-9 && (c[1] - 90.0).abs() < 1e-9 && (c[2] + 55.0).abs() < 1e-9, "{c:?}");
        let h = finger();
        let a = h.command_at(50.0);
        assert!((a[0] - 25.0).abs() < 1e-9 && a[1] == 0.0 && (a[2] + 25.0).abs() < 1e-9);
    }

    #[test]
    fn proximal_block_lets_medial_then_distal_curl() {
        let f = run([Some(60.0), None, None], 200.0);
        let g1 = f.blocked_at[0].unwrap();
        assert!((g1 - 60.0).abs() < 1e-9);
        let c = f.command_at(100.0);
        assert!((c[0] - 30.0).abs() < 1e-9, "theta1 frozen at 0.5 g1");
        assert!((c[1] - 36.0).abs() < 1e-9, "theta2 = 0.9 (g - g1)");
        assert!((c[2] + 55.0).abs() < 1e-9, "distal parallel: max(-66, -55)");
        let c = f.command_at(80.0);
        assert!((c[2] + 48.0).abs() < 1e-9, "distal keeps orientation: -30 - 18");
        // medial at its limit at g1 + 100 = 160; distal curls after.
        let f = run([Some(60.0), None, None], 220.0);
        let c = f.command_at(180.0);
        assert!((c[1] - 90.0).abs() < 1e-9);
        let want = -55.0 + 98.0 * (180.0 - 160.0) / (255.0 - 180.0);
        assert!((c[2] - want).abs() < 1e-6, "{} vs {want}", c[2]);
        assert!(c[2] > -55.0);
        assert!((f.command()[2] - 43.0).abs() < 1e-6, "curled to its limit at g = {}", f.g);
    }

    #[test]
    fn medial_block_curls_the_distal_and_distal_block_stops() {
        let f = run([None, Some(120.0), None], 200.0);
        let c = f.command();
        assert!((c[0] - 60.0).abs() < 1e-9 && c[1] == 0.0);
        assert!(c[2] > -55.0, "distal curls: {c:?}");
        let f = run([None, Some(120.0), Some(170.0)], 250.0);
        assert_eq!(f.stop, FingerStop::DistalBlocked);
        assert!((f.g - 170.0).abs() < 1.0 + 1e-9);
    }

    #[test]
    fn saturation_stops_the_finger() {
        let mut f = finger();
        let rules = ControlRules { speed: 255.0, ..RULES };
        for k in 0..4 {
            assert_eq!(f.stop, FingerStop::Running, "{k} ticks");
            f.tick(0.01, &rules, &FingerSense { saturated: [k >= 1, false, false], ..Default::default() });
        }
        assert_eq!(f.stop, FingerStop::ForceLimit, "saturated for 0.03 s");
    }
}
