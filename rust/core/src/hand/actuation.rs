//! The actuation file (JSON) beside a hand's URDF: the palm frame, the fingers and the joints each
//! one drives, their coupling curves, the contact-dependent rule of each finger, the force limits,
//! and the commands the qualified sampler tests (docs/hands.md).
//!
//! Keys that start with `_` are comments and ignored anywhere; any other unknown key is an error,
//! so that a misspelt setting is never silently replaced by a default.

use super::bounds::{self, num, Range};
use crate::error::{Error, Result};
use serde::Deserialize;
use std::collections::BTreeMap;

/// A piecewise-linear curve of one joint: its position as a function of the finger's command g,
/// in the controller's units (deg for a revolute joint, m for a prismatic one).
#[derive(Clone, Debug, PartialEq)]
pub struct Curve {
    pub g: Vec<f64>,
    pub values: Vec<f64>,
}

/// A curve as written: `{"g": [...], "deg": [...]}` (revolute) or `{"g": [...], "m": [...]}`
/// (prismatic); or `{"mimic": true}`: the curve the joint's URDF `<mimic>` gives it from its
/// leader's (`HandModel`, docs/hands.md).
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct CurveFile {
    #[serde(default)]
    pub g: Vec<f64>,
    pub deg: Option<Vec<f64>>,
    pub m: Option<Vec<f64>>,
    #[serde(default)]
    pub mimic: bool,
}

/// How a finger's joints respond to contact (docs/hands.md, "Rules").
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Rule {
    /// The RobotiQ 3-finger's (Klamp't's emulator): three revolute joints; a blocked proximal
    /// lets the medial curl at `medial_rate_deg_per_g` with the distal kept parallel, a blocked
    /// medial lets the distal curl with gain `distal_gain_deg` (docs/robotiq_3f.md).
    LockAndCurl { medial_rate_deg_per_g: f64, distal_gain_deg: f64 },
    /// A breakaway clutch (Barrett's TorqueSwitch, the 2F-85's adaptive fingers): when phalanx k
    /// is blocked, joints 0..=k stop where they are and each joint j > k moves on from there at
    /// `after_per_g[j]` (deg or m per unit of g; null: it stays).
    Breakaway {
        #[serde(alias = "after_deg_per_g", alias = "after_m_per_g")]
        after_per_g: Vec<Option<f64>>,
    },
    /// A rigid mimic (a parallel jaw): the joints always follow their curves.
    Mimic,
}

/// Grip force setting per finger (N, at the fingertip pad).
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct GripForce {
    pub default: f64,
    pub min: f64,
    pub max: f64,
}

/// Contact settings of the hand's pads.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ContactParams {
    pub friction: f64,
    pub restitution: f64,
    pub padding_m: f64,
    /// Contact stiffness (N/m).
    pub stiffness_n_per_m: f64,
}

/// The hand frame in the palm link's frame: origin, approach axis (+z of the hand frame) and a
/// direction that fixes its +x (made orthogonal to the approach).
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PalmFile {
    pub link: String,
    #[serde(default)]
    pub origin: Option<[f64; 3]>,
    #[serde(default)]
    pub approach: Option<[f64; 3]>,
    #[serde(default)]
    pub x_axis: Option<[f64; 3]>,
}

/// Joints held fixed during a grasp at `default` x their factor (the RobotiQ's scissor, the
/// Barrett's spread).
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PostureFile {
    pub name: String,
    pub joints: BTreeMap<String, f64>,
    #[serde(default)]
    pub default: f64,
}

/// What the qualified sampler tests.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SamplerFile {
    /// Commands (same on every finger) at which the unobstructed closing hand is tested.
    pub closing: Vec<f64>,
}

/// What stops a closing finger before `command_max` (docs/hands.md, "Rules").
#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum StopRule {
    /// Its last phalanx blocked by the object, or a motor at its force limit (Klamp't's
    /// emulator, which senses the phalanges' contacts).
    #[default]
    DistalBlocked,
    /// A motor at its force limit only: the last phalanx is never blocked, so a touching
    /// fingertip pushes on until the drive stalls at the grip force (a hand that senses no
    /// contact, such as the Barrett, whose motors close until they stall).
    ForceLimit,
}

/// The hand's defaults for the simulation's numerics (docs/hands.md, "simulation"): the step and
/// the solver iterations its links need (light links under a strong grip need a smaller step).
/// Each one given replaces the global default (`SimParams::for_hand`); a parameter the user gives
/// replaces it in turn. Only these four: the rest of the protocol is the same for every hand.
#[derive(Clone, Debug, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SimulationFile {
    /// The physics step (s), in `bounds::DT`.
    #[serde(default)]
    pub dt: Option<f64>,
    /// Solver substeps per step, in `bounds::SOLVER_ITERATIONS` (refinement may double it twice).
    #[serde(default)]
    pub solver_iterations: Option<usize>,
    /// PGS iterations per substep, in `bounds::PGS_ITERATIONS`.
    #[serde(default)]
    pub pgs_iterations: Option<usize>,
    /// Stabilization iterations per substep, in `bounds::STABILIZATION_ITERATIONS`.
    #[serde(default)]
    pub stabilization_iterations: Option<usize>,
}

/// A kind of finger: the curves of its joints, its rule and what stops it.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct FingerTypeFile {
    pub coupling: Vec<CurveFile>,
    pub rule: Rule,
    #[serde(default)]
    pub stop: StopRule,
}

/// Where a finger's pad (its grasping face) is, in the frame of `link` (default: the finger's last
/// phalanx; else a link fixed to it): a `point` and an outward `normal` (a unit vector), or the
/// centre of a `face` ("+x", "-x", "+y", "-y", "+z" or "-z") of the link's collision box number
/// `box` (default 0). Without a pad, a finger's is face "+y" of box 0 of its last phalanx.
#[derive(Clone, Debug, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PadFile {
    #[serde(default)]
    pub link: Option<String>,
    #[serde(default)]
    pub point: Option<[f64; 3]>,
    #[serde(default)]
    pub normal: Option<[f64; 3]>,
    #[serde(default, rename = "box")]
    pub shape: Option<usize>,
    #[serde(default)]
    pub face: Option<String>,
}

/// The faces a pad can name, with their outward axes.
pub const FACES: [(&str, [f32; 3]); 6] = [
    ("+x", [1.0, 0.0, 0.0]),
    ("-x", [-1.0, 0.0, 0.0]),
    ("+y", [0.0, 1.0, 0.0]),
    ("-y", [0.0, -1.0, 0.0]),
    ("+z", [0.0, 0.0, 1.0]),
    ("-z", [0.0, 0.0, -1.0]),
];

/// A finger: a chain of joints from the palm outward, each moving the next phalanx, and its pad.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct FingerFile {
    pub name: String,
    #[serde(rename = "type")]
    pub finger_type: String,
    pub joints: Vec<String>,
    #[serde(default)]
    pub pad: Option<PadFile>,
}

/// The actuation file as written.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct HandFile {
    pub name: String,
    /// The URDF file beside this one (informative: the loader is given both).
    #[serde(default)]
    pub urdf: Option<String>,
    pub palm: PalmFile,
    pub command_max: f64,
    pub closing_speed_g_per_s: f64,
    pub grip_force_n: GripForce,
    pub block_torque_fraction: f64,
    pub contact: ContactParams,
    /// Joint error (m) at which a prismatic joint's drive reaches its force limit. Default 2 mm.
    #[serde(default)]
    pub saturation_error_m: Option<f64>,
    #[serde(default)]
    pub posture: Option<PostureFile>,
    #[serde(default)]
    pub sampler: Option<SamplerFile>,
    #[serde(default)]
    pub simulation: Option<SimulationFile>,
    pub finger_types: BTreeMap<String, FingerTypeFile>,
    pub fingers: Vec<FingerFile>,
}

/// The hand-wide settings the simulation and the sampler read.
#[derive(Clone, Debug, PartialEq)]
pub struct HandParams {
    pub name: String,
    pub palm_link: String,
    pub command_max: f64,
    pub closing_speed_g_per_s: f64,
    pub grip_force_n: GripForce,
    pub block_torque_fraction: f64,
    pub contact: ContactParams,
    pub saturation_error_m: f64,
    /// The sampler's closing commands.
    pub sampler_closing: Vec<f64>,
    /// The hand's simulation defaults (all None without the file's `simulation`).
    pub simulation: SimulationFile,
}

/// Drops every key starting with `_` (comments), at any depth.
fn strip_comments(v: &mut serde_json::Value) {
    match v {
        serde_json::Value::Object(m) => {
            m.retain(|k, _| !k.starts_with('_'));
            m.values_mut().for_each(strip_comments);
        }
        serde_json::Value::Array(a) => a.iter_mut().for_each(strip_comments),
        _ => {}
    }
}

fn finite(x: f64) -> bool {
    x.is_finite()
}

/// `key = x` inside `range`, or the error that names both.
pub fn check_in(key: &str, x: f64, range: Range) -> Result<()> {
    if range.contains(x) {
        Ok(())
    } else {
        Err(Error::Hand(format!("{key} = {}: must be in {range}", num(x))))
    }
}

/// `v` as written, for messages: [1e308, 0, 1].
fn vec3(v: &[f64; 3]) -> String {
    format!("[{}]", v.iter().map(|x| num(*x)).collect::<Vec<_>>().join(", "))
}

/// A direction given as a unit vector: finite, of length 1 within `bounds::UNIT_TOLERANCE`.
pub fn check_unit(key: &str, v: &[f64; 3]) -> Result<()> {
    let len = v.iter().map(|x| x * x).sum::<f64>().sqrt();
    if v.iter().all(|x| x.is_finite()) && (len - 1.0).abs() <= bounds::UNIT_TOLERANCE {
        return Ok(());
    }
    Err(Error::Hand(format!(
        "{key} = {}: must be a unit vector (length 1 within {}; its length is {})",
        vec3(v),
        num(bounds::UNIT_TOLERANCE),
        num(len)
    )))
}

/// A point within `bounds::REACH` of its frame's origin.
fn check_point(key: &str, v: &[f64; 3]) -> Result<()> {
    let len = v.iter().map(|x| x * x).sum::<f64>().sqrt();
    if v.iter().all(|x| x.is_finite()) && bounds::REACH.contains(len) {
        return Ok(());
    }
    Err(Error::Hand(format!("{key} = {}: must lie within {} m of its frame's origin", vec3(v), num(bounds::REACH.hi))))
}

impl HandFile {
    /// Parses and checks the hand-wide settings (the fingers are checked against the URDF by
    /// the model).
    pub fn parse(text: &str) -> Result<Self> {
        let mut v: serde_json::Value = serde_json::from_str(text).map_err(|e| Error::Hand(format!("actuation file: {e}")))?;
        strip_comments(&mut v);
        let f: HandFile = serde_json::from_value(v).map_err(|e| Error::Hand(format!("actuation file: {e}")))?;
        f.check()?;
        Ok(f)
    }

    fn check(&self) -> Result<()> {
        let bad = |m: String| Err(Error::Hand(m));
        if self.name.trim().is_empty() {
            return bad("the hand needs a name".into());
        }
        check_in("command_max", self.command_max, bounds::COMMAND_MAX)?;
        check_in("closing_speed_g_per_s", self.closing_speed_g_per_s, bounds::CLOSING_SPEED)?;
        let free = self.command_max / self.closing_speed_g_per_s;
        if !bounds::FREE_CLOSING_TIME.contains(free) {
            return bad(format!(
                "command_max / closing_speed_g_per_s = {} / {} = {} s, the free-closing time: must be in {}",
                num(self.command_max),
                num(self.closing_speed_g_per_s),
                num(free),
                bounds::FREE_CLOSING_TIME
            ));
        }
        let gf = &self.grip_force_n;
        check_in("grip_force_n.min", gf.min, bounds::GRIP_FORCE)?;
        check_in("grip_force_n.max", gf.max, bounds::GRIP_FORCE)?;
        check_in("grip_force_n.default", gf.default, bounds::GRIP_FORCE)?;
        if !(gf.min <= gf.default && gf.default <= gf.max) {
            return bad(format!("grip force needs min <= default <= max, got {gf:?}"));
        }
        check_in("block_torque_fraction", self.block_torque_fraction, bounds::BLOCK_TORQUE_FRACTION)?;
        let c = &self.contact;
        check_in("contact.friction", c.friction, bounds::FRICTION)?;
        check_in("contact.restitution", c.restitution, bounds::RESTITUTION)?;
        check_in("contact.padding_m", c.padding_m, bounds::PADDING)?;
        check_in("contact.stiffness_n_per_m", c.stiffness_n_per_m, bounds::STIFFNESS)?;
        if let Some(s) = self.saturation_error_m {
            check_in("saturation_error_m", s, bounds::SATURATION_ERROR_M)?;
        }
        self.check_palm()?;
        if let Some(p) = &self.posture {
            check_in(&format!("posture {}: default", p.name), p.default, Range::within(-1e3, 1e3, ""))?;
            for (j, f) in &p.joints {
                check_in(&format!("posture {}: the factor of joint {j}", p.name), *f, bounds::POSTURE_FACTOR)?;
            }
        }
        for (name, t) in &self.finger_types {
            for (k, c) in t.coupling.iter().enumerate() {
                if let Some(g) = c.g.iter().find(|g| !(0.0..=self.command_max).contains(*g)) {
                    return bad(format!(
                        "finger type {name}: coupling curve {k} has g = {}: must be in [0, command_max = {}]",
                        num(*g),
                        num(self.command_max)
                    ));
                }
            }
        }
        if let Some(s) = &self.sampler {
            if s.closing.is_empty() || s.closing.iter().any(|g| !(0.0..=self.command_max).contains(g)) {
                return bad(format!("sampler.closing must be commands in [0, {}], got {:?}", self.command_max, s.closing));
            }
        }
        if let Some(s) = &self.simulation {
            s.check()?;
        }
        if self.fingers.is_empty() {
            return bad("the hand needs at least one finger".into());
        }
        for (i, f) in self.fingers.iter().enumerate() {
            if self.fingers[..i].iter().any(|o| o.name == f.name) {
                return bad(format!("two fingers are called {:?}", f.name));
            }
            if !self.finger_types.contains_key(&f.finger_type) {
                let known: Vec<&String> = self.finger_types.keys().collect();
                return bad(format!("finger {}: unknown type {:?}; the file defines {known:?}", f.name, f.finger_type));
            }
            if f.joints.is_empty() {
                return bad(format!("finger {} names no joints", f.name));
            }
            if let Some(p) = &f.pad {
                p.check().map_err(|e| e.within(format!("finger {}: pad", f.name)))?;
            }
        }
        Ok(())
    }

    /// The hand frame's placement: an origin within reach, a unit approach, and a unit x axis at
    /// least `bounds::X_AXIS_MIN_ANGLE_DEG` from it.
    fn check_palm(&self) -> Result<()> {
        let p = &self.palm;
        if let Some(o) = &p.origin {
            check_point("palm.origin", o)?;
        }
        let z = p.approach.unwrap_or([0.0, 0.0, 1.0]);
        let x = p.x_axis.unwrap_or([1.0, 0.0, 0.0]);
        check_unit("palm.approach", &z)?;
        check_unit("palm.x_axis", &x)?;
        let cos: f64 = (0..3).map(|i| z[i] * x[i]).sum();
        let angle = cos.abs().min(1.0).acos().to_degrees();
        if angle < bounds::X_AXIS_MIN_ANGLE_DEG {
            return Err(Error::Hand(format!(
                "palm.x_axis = {} is {angle:.2} deg from the approach {}: must be at least {} deg from it",
                vec3(&x),
                vec3(&z),
                num(bounds::X_AXIS_MIN_ANGLE_DEG)
            )));
        }
        Ok(())
    }

    /// The hand-wide settings.
    pub fn params(&self) -> HandParams {
        let closing = match &self.sampler {
            Some(s) => s.closing.clone(),
            // a quarter closed to fully closed, in eighths
            None => (2..=8).map(|k| self.command_max * k as f64 / 8.0).collect(),
        };
        HandParams {
            name: self.name.clone(),
            palm_link: self.palm.link.clone(),
            command_max: self.command_max,
            closing_speed_g_per_s: self.closing_speed_g_per_s,
            grip_force_n: self.grip_force_n.clone(),
            block_torque_fraction: self.block_torque_fraction,
            contact: self.contact.clone(),
            saturation_error_m: self.saturation_error_m.unwrap_or(0.002),
            sampler_closing: closing,
            simulation: self.simulation.clone().unwrap_or_default(),
        }
    }
}

impl SimulationFile {
    /// Each value given within its range (`bounds`).
    fn check(&self) -> Result<()> {
        if let Some(dt) = self.dt {
            check_in("simulation.dt", dt, bounds::DT)?;
        }
        let counts = [
            ("solver_iterations", self.solver_iterations, bounds::SOLVER_ITERATIONS),
            ("pgs_iterations", self.pgs_iterations, bounds::PGS_ITERATIONS),
            ("stabilization_iterations", self.stabilization_iterations, bounds::STABILIZATION_ITERATIONS),
        ];
        for (key, v, (lo, hi)) in counts {
            if let Some(v) = v.filter(|v| !(lo..=hi).contains(v)) {
                return Err(Error::Hand(format!("simulation.{key} = {v}: must be in {lo}..={hi}")));
            }
        }
        Ok(())
    }
}

impl PadFile {
    /// Either a point and a unit normal, or a face (and a box number); the link is checked
    /// against the URDF by the model (`pad::resolve`).
    fn check(&self) -> Result<()> {
        let bad = |m: &str| Err(Error::Hand(m.to_string()));
        match (&self.point, &self.normal, &self.face) {
            (Some(p), Some(n), None) if self.shape.is_none() => {
                check_point("point", p)?;
                check_unit("normal", n)
            }
            (None, None, Some(f)) => {
                if FACES.iter().any(|(name, _)| name == f) {
                    Ok(())
                } else {
                    let names: Vec<&str> = FACES.iter().map(|f| f.0).collect();
                    Err(Error::Hand(format!("face {f:?}: must be one of {names:?}")))
                }
            }
            _ => bad("give either \"point\" and \"normal\", or \"face\" (with \"box\", default 0)"),
        }
    }
}

impl CurveFile {
    /// The curve in the units of its joint (`prismatic`: m, else deg), checked; None for a
    /// `{"mimic": true}` entry (its curve comes from the leader's).
    pub fn resolve(&self, joint: &str, prismatic: bool) -> Result<Option<Curve>> {
        if self.mimic {
            if !self.g.is_empty() || self.deg.is_some() || self.m.is_some() {
                return Err(Error::Hand(format!(
                    "coupling curve of joint {joint}: {{\"mimic\": true}} takes the curve from the URDF's <mimic>: give no \"g\", \"deg\" or \"m\" with it (or write the curve without \"mimic\")"
                )));
            }
            return Ok(None);
        }
        let (values, want, other) = if prismatic { (&self.m, "m", &self.deg) } else { (&self.deg, "deg", &self.m) };
        let kind = if prismatic { "prismatic" } else { "revolute" };
        let Some(values) = values else {
            let hint = if other.is_some() { format!(" (it gives the other unit; joint {joint} is {kind})") } else { String::new() };
            return Err(Error::Hand(format!("coupling curve of joint {joint}: needs \"{want}\" values{hint}")));
        };
        let ok = self.g.len() >= 2
            && self.g.len() == values.len()
            && self.g.iter().chain(values.iter()).all(|x| x.is_finite())
            && self.g.windows(2).all(|w| w[1] > w[0]);
        if !ok {
            return Err(Error::Hand(format!(
                "coupling curve of joint {joint}: needs >= 2 finite points with strictly increasing g and one value per g"
            )));
        }
        Ok(Some(Curve { g: self.g.clone(), values: values.clone() }))
    }
}

impl Rule {
    /// Checks the rule against a finger of `n` joints (`prismatic` per joint) closing to
    /// `command_max`.
    pub fn check(&self, finger: &str, prismatic: &[bool], command_max: f64) -> Result<()> {
        let bad = |m: String| Err(Error::Hand(format!("finger {finger}: {m}")));
        match self {
            Rule::LockAndCurl { medial_rate_deg_per_g, distal_gain_deg } => {
                if prismatic.len() != 3 || prismatic.iter().any(|&p| p) {
                    return bad(format!("rule lock_and_curl needs exactly 3 revolute joints, the finger has {}", prismatic.len()));
                }
                if !(finite(*medial_rate_deg_per_g) && *medial_rate_deg_per_g > 0.0) {
                    return bad(format!("medial_rate_deg_per_g = {}: must be > 0", num(*medial_rate_deg_per_g)));
                }
                stroke(finger, "medial_rate_deg_per_g", *medial_rate_deg_per_g, false, command_max)?;
                check_in("distal_gain_deg", *distal_gain_deg, bounds::DISTAL_GAIN_DEG).map_err(|e| e.within(format!("finger {finger}")))?;
            }
            Rule::Breakaway { after_per_g } => {
                if after_per_g.len() != prismatic.len() {
                    return bad(format!("rule breakaway lists {} rates for {} joints", after_per_g.len(), prismatic.len()));
                }
                for (k, r) in after_per_g.iter().enumerate() {
                    if let Some(r) = r {
                        stroke(finger, &format!("breakaway rate {k}"), *r, prismatic[k], command_max)?;
                    }
                }
            }
            Rule::Mimic => {}
        }
        Ok(())
    }
}

/// A rule's rate, per unit of g, whose stroke over the whole command (|rate| x `command_max`) stays
/// within `bounds::RULE_STROKE_DEG` (or `_M` for a prismatic joint).
fn stroke(finger: &str, what: &str, rate: f64, prismatic: bool, command_max: f64) -> Result<()> {
    let (range, unit) = if prismatic { (bounds::RULE_STROKE_M, "m") } else { (bounds::RULE_STROKE_DEG, "deg") };
    let total = rate.abs() * command_max;
    if range.contains(total) {
        return Ok(());
    }
    Err(Error::Hand(format!(
        "finger {finger}: {what} = {} {unit} per unit of g: its stroke over the command, |rate| x command_max = {}, must be in {range}",
        num(rate),
        num(total)
    )))
}

#[cfg(test)]
pub(crate) mod tests {
    use crate::hand::{HandModel, SHIPPED};
    use serde_json::{json, Value};

    /// The shipped 2F-85's actuation file with `path` (a JSON pointer) set to `value`.
    pub(crate) fn edited(path: &str, value: Value) -> String {
        let mut v: Value = serde_json::from_str(SHIPPED[1].actuation).unwrap();
        let (parent, key) = path.rsplit_once('/').unwrap();
        match v.pointer_mut(parent).unwrap_or_else(|| panic!("no {parent}")) {
            Value::Array(a) => a[key.parse::<usize>().unwrap()] = value,
            p => {
                p[key] = value;
            }
        }
        v.to_string()
    }

    #[test]
    fn values_outside_their_physical_range_are_refused_with_the_range() {
        let urdf = SHIPPED[1].urdf;
        let cases: &[(&str, Value, &str)] = &[
            ("/command_max", json!(1e308), "command_max = 1e308: must be in (0, 1e4]"),
            ("/command_max", json!(0.0), "command_max = 0: must be in (0, 1e4]"),
            ("/closing_speed_g_per_s", json!(-1.0), "closing_speed_g_per_s = -1: must be in (0, 1e6] per s"),
            ("/closing_speed_g_per_s", json!(25.5), "free-closing time: must be in [0.01, 5] s"),
            ("/grip_force_n/max", json!(2e4), "grip_force_n.max = 2e4: must be in (0, 1e4] N"),
            ("/grip_force_n/min", json!(0.0), "grip_force_n.min = 0: must be in (0, 1e4] N"),
            ("/block_torque_fraction", json!(0.0), "block_torque_fraction = 0: must be in (0, 1]"),
            ("/block_torque_fraction", json!(1.5), "block_torque_fraction = 1.5: must be in (0, 1]"),
            ("/contact/friction", json!(1e308), "contact.friction = 1e308: must be in (0, 10]"),
            ("/contact/friction", json!(0.0), "contact.friction = 0: must be in (0, 10]"),
            ("/contact/restitution", json!(2.0), "contact.restitution = 2: must be in [0, 1]"),
            ("/contact/padding_m", json!(0.5), "contact.padding_m = 0.5: must be in [0, 0.01] m"),
            ("/contact/stiffness_n_per_m", json!(10.0), "contact.stiffness_n_per_m = 10: must be in [1000, 1e9] N/m"),
            ("/palm/approach", json!([1e308, 0, 1]), "palm.approach = [1e308, 0, 1]: must be a unit vector"),
            ("/palm/approach", json!([0, 0, 2]), "palm.approach = [0, 0, 2]: must be a unit vector (length 1 within 1e-6"),
            (
                "/palm/x_axis",
                json!([0, 0.08715574274765817, 0.9961946980917455]),
                "is 5.00 deg from the approach [0, 0, 1]: must be at least 10",
            ),
            ("/palm/origin", json!([0, 0, 3]), "palm.origin = [0, 0, 3]: must lie within 1 m"),
            (
                "/finger_types/2f85_finger/coupling/0/g",
                json!([0, 2550]),
                "coupling curve 0 has g = 2550: must be in [0, command_max = 255]",
            ),
            ("/finger_types/2f85_finger/rule/after_deg_per_g/1", json!(10.0), "breakaway rate 1 = 10 deg per unit of g"),
            ("/simulation", json!({"dt": 0.05}), "simulation.dt = 0.05: must be in (0, 0.02] s"),
            ("/simulation", json!({"dt": 0.0}), "simulation.dt = 0: must be in (0, 0.02] s"),
            ("/simulation", json!({"solver_iterations": 100}), "simulation.solver_iterations = 100: must be in 1..=64"),
            ("/simulation", json!({"pgs_iterations": 0}), "simulation.pgs_iterations = 0: must be in 1..=64"),
            ("/simulation", json!({"stabilization_iterations": 65}), "simulation.stabilization_iterations = 65: must be in 0..=64"),
            ("/simulation", json!({"friction": 2.0}), "unknown field `friction`"),
        ];
        for (path, value, want) in cases {
            let e = HandModel::from_text(urdf, &edited(path, value.clone())).unwrap_err().to_string();
            assert!(e.contains(want), "{path} = {value}: {e}");
        }
        let sat = edited("/command_max", json!(255.0)).replacen('{', "{\"saturation_error_m\": 0.5, ", 1);
        assert!(HandModel::from_text(urdf, &sat).unwrap_err().to_string().contains("saturation_error_m = 0.5: must be in (0, 0.01] m"));
        let (u3, a3) = (SHIPPED[0].urdf, SHIPPED[0].actuation);
        let mut v: Value = serde_json::from_str(a3).unwrap();
        v["posture"]["joints"]["finger_1_joint_0"] = json!(100.0);
        let e = HandModel::from_text(u3, &v.to_string()).unwrap_err().to_string();
        assert!(e.contains("the factor of joint finger_1_joint_0 = 100: must be in [-10, 10]"), "{e}");
        let mut v: Value = serde_json::from_str(a3).unwrap();
        v["finger_types"]["robotiq_finger"]["rule"]["distal_gain_deg"] = json!(1000.0);
        let e = HandModel::from_text(u3, &v.to_string()).unwrap_err().to_string();
        assert!(e.contains("distal_gain_deg = 1000: must be in [0, 360] deg"), "{e}");
        // the shipped files, and the bounds' edges, load
        for s in SHIPPED {
            HandModel::shipped(s.name).unwrap();
        }
        HandModel::from_text(urdf, &edited("/contact/friction", json!(10.0))).unwrap();
        HandModel::from_text(urdf, &edited("/block_torque_fraction", json!(1.0))).unwrap();
    }

    #[test]
    fn a_pad_is_a_point_and_normal_or_a_face_and_nothing_else() {
        let urdf = SHIPPED[1].urdf;
        let cases: &[(Value, &str)] = &[
            (json!({"face": "+w"}), "finger left: pad: face \"+w\": must be one of"),
            (json!({"point": [0, 0, 0]}), "give either \"point\" and \"normal\", or \"face\""),
            (json!({"point": [0, 0, 0], "normal": [0, 2, 0]}), "normal = [0, 2, 0]: must be a unit vector"),
            (json!({"point": [0, 0, 0], "normal": [0, 1, 0], "face": "+y"}), "give either"),
            (json!({"face": "+y", "box": 7}), "has 2 collision shapes, no shape 7"),
            (json!({"link": "left_proximal", "face": "+y"}), "link left_proximal is neither the finger's last phalanx"),
            (json!({"link": "nope", "face": "+y"}), "nope"),
        ];
        for (pad, want) in cases {
            let e = HandModel::from_text(urdf, &edited("/fingers/0/pad", pad.clone()));
            let e = e.unwrap_err().to_string();
            assert!(e.contains(want), "{pad}: {e}");
        }
    }
}
