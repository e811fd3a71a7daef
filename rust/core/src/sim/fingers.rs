//! The underactuated finger controller: one command g per finger, turned into joint targets by
//! the finger's coupling curves and its contact rule (docs/hands.md): Klamp't's lock-and-curl for
//! the RobotiQ 3-finger (docs/robotiq_3f.md), a breakaway clutch, or a rigid mimic. The blocking of each
//! phalanx is decided from the simulation's own contacts and joint loads.
//!
//! The controller is a small state machine run before every physics step. Its decisions rest on
//! forces and on windows of fixed length in seconds, never on the step itself, so that they
//! converge as the step is refined:
//! 1. a phalanx that touches the object (a real rapier contact) while the object's contact
//!    forces on it oppose its closing with a torque, about its own joint, of at least
//!    `block_torque_fraction` of that joint's torque limit (mean over the last `block_window`
//!    seconds) becomes *blocked* at the current g: Klamp't's link that "locks on contact", the
//!    force read from the contact instead of from the motor's lag;
//! 2. the finger stops when its last phalanx is blocked (unless its finger type's `stop` is
//!    `force_limit`: then the last phalanx is never blocked), or when one of its joint motors has
//!    been at its torque limit (the drive force reached the grip-force setting) for
//!    `saturation_time` seconds, or when g reaches its maximum;
//! 3. otherwise g advances at the closing speed and the targets follow the finger's rule.
//!
//! Values are in the controller's units: degrees for revolute joints, metres for prismatic ones.
//! Breakaway: phalanx k blocked at g_k stops joints 0..=k where they are; each joint j > k moves
//! on from its value at g_k at its `after_per_g` rate. Mimic: the curves, whatever touches.
//!
//! Lock-and-curl (angles in degrees; `table` is the unobstructed coupling table of the hand file):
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
//! Two slips of Klamp't's code are not copied (docs/robotiq_3f.md): theta1 = 90 in the medial-blocked branch
//! (it is the frozen theta1, at most 70), and the stray factor in the scissor command (the
//! scissor is fixed here).

use crate::hand::{HandModel, Rule, StopRule};

/// Why a finger no longer advances its command.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FingerStop {
    /// Still closing.
    Running = 0,
    /// The command reached its maximum without the finger stopping.
    Closed = 1,
    /// The last (distal) phalanx was blocked by the object.
    DistalBlocked = 2,
    /// A joint motor of the finger reached its torque limit (drive force at the grip setting).
    ForceLimit = 3,
}

/// The coupling a finger needs, in the controller's units, read once from the hand.
#[derive(Clone, Debug)]
pub struct Coupling {
    /// For each joint, its curve's (g, value) breakpoints.
    pub table: Vec<(Vec<f64>, Vec<f64>)>,
    /// Joint limits, from the URDF.
    pub lower: Vec<f64>,
    pub upper: Vec<f64>,
    pub rule: Rule,
    /// What stops the finger before `command_max`.
    pub stop: StopRule,
    pub command_max: f64,
}

impl Coupling {
    /// Reads the coupling of finger `f`.
    pub fn of(hand: &HandModel, f: usize) -> Self {
        let fing = &hand.fingers[f];
        let table = fing.coupling.iter().map(|c| (c.g.clone(), c.values.clone())).collect();
        let limit = |k: usize, upper: bool| {
            let j = &hand.urdf.joints[fing.joints[k]];
            fing.from_joint(k, if upper { j.upper } else { j.lower })
        };
        let n = fing.joints.len();
        Coupling {
            table,
            lower: (0..n).map(|k| limit(k, false)).collect(),
            upper: (0..n).map(|k| limit(k, true)).collect(),
            rule: fing.rule.clone(),
            stop: fing.stop,
            command_max: hand.params.command_max,
        }
    }

    /// Number of joints.
    pub fn len(&self) -> usize {
        self.table.len()
    }

    /// Whether the finger has no joints (never: the hand refuses one).
    pub fn is_empty(&self) -> bool {
        self.table.is_empty()
    }

    /// The unobstructed values at command g, clamped to the joint limits.
    pub fn table(&self, g: f64) -> Vec<f64> {
        (0..self.len()).map(|k| self.table_at(k, g)).collect()
    }

    fn table_at(&self, k: usize, g: f64) -> f64 {
        crate::math::interp(g, &self.table[k].0, &self.table[k].1).clamp(self.lower[k], self.upper[k])
    }

    /// Lock-and-curl's rates (medial rate, distal gain).
    fn lock_and_curl(&self) -> (f64, f64) {
        match self.rule {
            Rule::LockAndCurl { medial_rate_deg_per_g, distal_gain_deg } => (medial_rate_deg_per_g, distal_gain_deg),
            _ => unreachable!("lock-and-curl state on another rule"),
        }
    }

    /// The distal curl from (gs, th3s) evaluated at g (lock-and-curl).
    fn curl(&self, g: f64, gs: f64, th3s: f64) -> f64 {
        let rest = self.command_max - g;
        let th = if rest <= 1e-9 { self.upper[2] } else { th3s + self.lock_and_curl().1 * (g - gs).max(0.0) / rest };
        th.clamp(th3s.min(self.upper[2]), self.upper[2])
    }
}

/// What each rule remembers of the blocks so far.
#[derive(Clone, Debug)]
enum RuleState {
    LockAndCurl {
        /// Commanded angles (deg) when the proximal was blocked.
        prox_anchor: [f64; 3],
        /// Commanded angles (deg) when the medial was blocked.
        medial_anchor: [f64; 3],
        /// Start (g, theta3) of the distal curl after a proximal block, once the medial hit its limit.
        curl_after_prox: Option<(f64, f64)>,
    },
    /// The most distal blocked phalanx so far, the command then and the values then.
    Breakaway {
        anchor: Option<(usize, f64, Vec<f64>)>,
    },
    Mimic,
}

/// The state of one finger's controller.
#[derive(Clone, Debug)]
pub struct FingerController {
    pub coupling: Coupling,
    /// The current command.
    pub g: f64,
    /// Command at which each phalanx was blocked (None: free).
    pub blocked_at: Vec<Option<f64>>,
    state: RuleState,
    pub stop: FingerStop,
    /// Seconds for which a motor of the finger has been at its torque limit without a break.
    saturated_for: f64,
    /// Each phalanx's resisting load (fraction of its joint's limit) over the last `block_window`.
    resistance: Vec<MovingMean>,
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

/// What the simulation measured for one finger in the last step, for its controller (one entry
/// per phalanx).
#[derive(Clone, Debug, Default)]
pub struct FingerSense {
    /// Whether each phalanx touches the object (within the contact distance).
    pub contact: Vec<bool>,
    /// The load with which the object's contact forces oppose the closing of each phalanx's
    /// joint (torque about a revolute joint, force along a prismatic one), as a fraction of that
    /// joint's limit (>= 0).
    pub resistance: Vec<f64>,
    /// Whether each joint motor acted at its limit.
    pub saturated: Vec<bool>,
}

/// The step-independent rules' settings, from the simulation parameters.
#[derive(Clone, Copy, Debug)]
pub struct ControlRules {
    /// Closing speed of the command (g per s).
    pub speed: f64,
    /// Resisting load (fraction of the joint's limit) that blocks a touching phalanx.
    pub block_torque_fraction: f64,
    /// Seconds a motor stays at its limit before the finger stops.
    pub saturation_time: f64,
}

impl FingerController {
    /// A controller whose resisting loads are averaged over `window` steps.
    pub fn new(coupling: Coupling, window: usize) -> Self {
        let n = coupling.len();
        let state = match coupling.rule {
            Rule::LockAndCurl { .. } => RuleState::LockAndCurl { prox_anchor: [0.0; 3], medial_anchor: [0.0; 3], curl_after_prox: None },
            Rule::Breakaway { .. } => RuleState::Breakaway { anchor: None },
            Rule::Mimic => RuleState::Mimic,
        };
        FingerController {
            coupling,
            g: 0.0,
            blocked_at: vec![None; n],
            state,
            stop: FingerStop::Running,
            saturated_for: 0.0,
            resistance: (0..n).map(|_| MovingMean::new(window)).collect(),
        }
    }

    /// Whether the command still advances.
    pub fn running(&self) -> bool {
        self.stop == FingerStop::Running
    }

    /// The commanded values at the current command and blocking state.
    pub fn command(&self) -> Vec<f64> {
        self.command_at(self.g)
    }

    /// The commanded values at command g, given the current blocking state.
    pub fn command_at(&self, g: f64) -> Vec<f64> {
        let c = &self.coupling;
        match &self.state {
            RuleState::Mimic | RuleState::Breakaway { anchor: None } => c.table(g),
            RuleState::Breakaway { anchor: Some((k, gk, a)) } => {
                let Rule::Breakaway { after_per_g } = &c.rule else { unreachable!("breakaway state on another rule") };
                (0..c.len())
                    .map(|j| match after_per_g[j] {
                        Some(rate) if j > *k => (a[j] + rate * (g - gk).max(0.0)).clamp(c.lower[j], c.upper[j]),
                        _ => a[j],
                    })
                    .collect()
            }
            RuleState::LockAndCurl { prox_anchor, medial_anchor, curl_after_prox } => {
                self.lock_and_curl_at(g, prox_anchor, medial_anchor, *curl_after_prox).to_vec()
            }
        }
    }

    /// Klamp't's rules (the module's doc) at command g.
    fn lock_and_curl_at(&self, g: f64, prox: &[f64; 3], medial: &[f64; 3], curl_after_prox: Option<(f64, f64)>) -> [f64; 3] {
        let c = &self.coupling;
        if let Some(g2) = self.blocked_at[1] {
            let a = medial;
            return [a[0], a[1], c.curl(g, g2, a[2])];
        }
        if let Some(g1) = self.blocked_at[0] {
            let a = prox;
            let medial_rate = c.lock_and_curl().0;
            let th1 = a[0];
            let th2 = (a[1] + medial_rate * (g - g1).max(0.0)).min(c.upper[1]);
            if th2 < c.upper[1] {
                return [th1, th2, (-th1 - th2).max(c.lower[2]).min(a[2].max(c.lower[2]))];
            }
            // the medial is at its limit: the distal curls from where it is.
            let (gs, th3s) = curl_after_prox.unwrap_or_else(|| {
                let gs = g1 + (c.upper[1] - a[1]) / medial_rate;
                (gs, (-th1 - c.upper[1]).max(c.lower[2]))
            });
            return [th1, c.upper[1], c.curl(g, gs, th3s)];
        }
        [0, 1, 2].map(|k| c.table_at(k, g))
    }

    /// One control tick before a physics step of `dt` seconds, from what the last step
    /// measured. Returns the new commanded values and their rates (per s) for the motors.
    pub fn tick(&mut self, dt: f64, rules: &ControlRules, sense: &FingerSense) -> (Vec<f64>, Vec<f64>) {
        let before = self.command();
        for (m, &r) in self.resistance.iter_mut().zip(&sense.resistance) {
            m.push(r);
        }
        let last = self.coupling.len() - 1;
        // with a force-limit stop the last phalanx is never blocked: it pushes on until a motor stalls
        let blockable = if self.coupling.stop == StopRule::ForceLimit { last } else { last + 1 };
        if self.running() {
            for i in 0..blockable {
                if self.blocked_at[i].is_none() && sense.contact[i] && self.resistance[i].mean() >= rules.block_torque_fraction {
                    self.block(i, &before);
                }
            }
            if self.blocked_at[last].is_some() {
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
            self.start_curl_after_prox();
            if self.g >= gmax {
                self.stop = FingerStop::Closed;
            }
        }
        let after = self.command();
        let rate = (0..after.len()).map(|k| if dt > 0.0 { (after[k] - before[k]) / dt } else { 0.0 }).collect();
        (after, rate)
    }

    /// Lock-and-curl: the medial reaching its limit after a proximal block starts the distal
    /// curl at the current command.
    fn start_curl_after_prox(&mut self) {
        let RuleState::LockAndCurl { prox_anchor: a, curl_after_prox, .. } = &mut self.state else { return };
        if let (Some(g1), None, None) = (self.blocked_at[0], self.blocked_at[1], *curl_after_prox) {
            let c = &self.coupling;
            let medial_rate = c.lock_and_curl().0;
            if a[1] + medial_rate * (self.g - g1) >= c.upper[1] {
                let gs = g1 + (c.upper[1] - a[1]) / medial_rate;
                *curl_after_prox = Some((gs, (-a[0] - c.upper[1]).max(c.lower[2])));
            }
        }
    }

    /// Marks phalanx `i` blocked at the current command, whose values are `cmd`.
    fn block(&mut self, i: usize, cmd: &[f64]) {
        self.blocked_at[i] = Some(self.g);
        let medial_free = self.blocked_at.get(1).is_none_or(|b| b.is_none());
        match &mut self.state {
            RuleState::LockAndCurl { prox_anchor, medial_anchor, .. } => match i {
                0 if medial_free => prox_anchor.copy_from_slice(cmd),
                1 => medial_anchor.copy_from_slice(cmd),
                _ => {}
            },
            RuleState::Breakaway { anchor } => {
                if anchor.as_ref().is_none_or(|(k, _, _)| i > *k) {
                    *anchor = Some((i, self.g, cmd.to_vec()));
                }
            }
            RuleState::Mimic => {}
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn finger() -> FingerController {
        FingerController::new(Coupling::of(&HandModel::default(), 0), 1)
    }

    const RULES: ControlRules = ControlRules { speed: 1.0, block_torque_fraction: 0.02, saturation_time: 0.03 };

    /// Runs a finger at 1 unit of g per tick, link i touching and resisting from g = at[i].
    fn run(at: [Option<f64>; 3], until: f64) -> FingerController {
        let mut f = finger();
        while f.running() && f.g < until {
            let contact: Vec<bool> = at.iter().map(|a| a.is_some_and(|a| f.g >= a)).collect();
            let resistance = contact.iter().map(|&c| if c { 0.1 } else { 0.0 }).collect();
            let sense = FingerSense { contact, resistance, saturated: vec![false; 3] };
            f.tick(1.0, &RULES, &sense);
        }
        f
    }

    #[test]
    fn a_touch_without_resistance_or_a_push_without_contact_blocks_nothing() {
        let mut f = finger();
        for k in 0..100 {
            let touch = FingerSense { contact: vec![true; 3], resistance: vec![0.019; 3], saturated: vec![false; 3] };
            let push = FingerSense { contact: vec![false; 3], resistance: vec![1.0; 3], saturated: vec![false; 3] };
            f.tick(1.0, &RULES, if k % 2 == 0 { &touch } else { &push });
        }
        assert_eq!(f.blocked_at, vec![None; 3]);
    }

    #[test]
    fn resistance_is_judged_over_the_window() {
        // one step of 1 over a window of 10: a mean of 0.1 blocks, a mean of 0.01 does not
        let mut f = FingerController::new(Coupling::of(&HandModel::default(), 0), 10);
        let quiet = FingerSense { contact: vec![true, false, false], resistance: vec![0.0; 3], saturated: vec![false; 3] };
        for _ in 0..9 {
            f.tick(1.0, &RULES, &quiet);
        }
        let r = |x| FingerSense { resistance: vec![x, 0.0, 0.0], ..quiet.clone() };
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
            let sense = FingerSense { contact: vec![false; 3], resistance: vec![0.0; 3], saturated: vec![k >= 1, false, false] };
            f.tick(0.01, &rules, &sense);
        }
        assert_eq!(f.stop, FingerStop::ForceLimit, "saturated for 0.03 s");
    }

    /// A two-joint finger with a breakaway clutch: 0 -> 60 deg and 0 -> 20 deg over the command,
    /// the distal flexing on at 0.5 deg per unit of g once the proximal is blocked.
    fn breakaway() -> FingerController {
        breakaway_stopping_at(StopRule::DistalBlocked)
    }

    fn breakaway_stopping_at(stop: StopRule) -> FingerController {
        let coupling = Coupling {
            table: vec![(vec![0.0, 255.0], vec![0.0, 60.0]), (vec![0.0, 255.0], vec![0.0, 20.0])],
            lower: vec![0.0, 0.0],
            upper: vec![90.0, 60.0],
            rule: Rule::Breakaway { after_per_g: vec![None, Some(0.5)] },
            stop,
            command_max: 255.0,
        };
        FingerController::new(coupling, 1)
    }

    #[test]
    fn a_blocked_proximal_breaks_away_and_the_distal_flexes_on() {
        let mut f = breakaway();
        let touching = |prox: bool, dist: bool| FingerSense {
            contact: vec![prox, dist],
            resistance: vec![if prox { 0.1 } else { 0.0 }, if dist { 0.1 } else { 0.0 }],
            saturated: vec![false; 2],
        };
        while f.g < 51.0 - 1e-9 {
            f.tick(1.0, &RULES, &touching(f.g >= 50.0, false));
        }
        assert_eq!(f.blocked_at[0], Some(50.0));
        let (p0, d0) = (60.0 * 50.0 / 255.0, 20.0 * 50.0 / 255.0);
        let c = f.command_at(100.0);
        assert!((c[0] - p0).abs() < 1e-9, "the proximal stays at {p0}: {c:?}");
        assert!((c[1] - (d0 + 25.0)).abs() < 1e-9, "the distal flexes on at 0.5 deg per g: {c:?}");
        assert!((f.command_at(250.0)[1] - 60.0).abs() < 1e-9, "up to its limit");
        while f.running() && f.g < 150.0 {
            f.tick(1.0, &RULES, &touching(true, f.g >= 120.0));
        }
        assert_eq!(f.stop, FingerStop::DistalBlocked);
        assert!((f.command()[1] - (d0 + 0.5 * 70.0)).abs() < 1e-9, "{:?}", f.command());
    }

    #[test]
    fn with_a_force_limit_stop_a_loaded_fingertip_pushes_on_until_its_motor_stalls() {
        // the distal touches and resists from g = 120 (enough to block it), the proximal never:
        // the finger goes on closing on its curves, then stops when a motor has been saturated
        // for the saturation time
        let mut f = breakaway_stopping_at(StopRule::ForceLimit);
        let sense = |g: f64, stalled: bool| FingerSense {
            contact: vec![false, g >= 120.0],
            resistance: vec![0.0, if g >= 120.0 { 0.5 } else { 0.0 }],
            saturated: vec![false, stalled],
        };
        while f.running() && f.g < 150.0 {
            f.tick(1.0, &RULES, &sense(f.g, false));
        }
        assert_eq!(f.stop, FingerStop::Running, "not stopped by the loaded fingertip");
        assert_eq!(f.blocked_at, vec![None, None]);
        let c = f.command();
        assert!((c[0] - 60.0 * 150.0 / 255.0).abs() < 1e-9 && (c[1] - 20.0 * 150.0 / 255.0).abs() < 1e-9, "{c:?}");
        f.tick(0.02, &RULES, &sense(f.g, true));
        assert_eq!(f.stop, FingerStop::Running);
        f.tick(0.02, &RULES, &sense(f.g, true));
        assert_eq!(f.stop, FingerStop::ForceLimit, "saturated for 0.04 s");
        // the default stops at the block
        let mut d = breakaway();
        while d.running() && d.g < 150.0 {
            d.tick(1.0, &RULES, &sense(d.g, false));
        }
        assert_eq!((d.stop, d.blocked_at[1]), (FingerStop::DistalBlocked, Some(120.0)));
    }
}
