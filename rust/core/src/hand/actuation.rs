//! The actuation file (JSON) beside a hand's URDF: the palm frame, the fingers and the joints each
//! one drives, their coupling curves, the contact-dependent rule of each finger, the force limits,
//! and the commands the qualified sampler tests (docs/hands.md).
//!
//! Keys that start with `_` are comments and ignored anywhere; any other unknown key is an error,
//! so that a misspelt setting is never silently replaced by a default.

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
/// (prismatic).
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct CurveFile {
    pub g: Vec<f64>,
    pub deg: Option<Vec<f64>>,
    pub m: Option<Vec<f64>>,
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

/// A kind of finger: the curves of its joints and its rule.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct FingerTypeFile {
    pub coupling: Vec<CurveFile>,
    pub rule: Rule,
}

/// A finger: a chain of joints from the palm outward, each moving the next phalanx.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct FingerFile {
    pub name: String,
    #[serde(rename = "type")]
    pub finger_type: String,
    pub joints: Vec<String>,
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
        if !(finite(self.command_max) && self.command_max > 0.0 && finite(self.closing_speed_g_per_s) && self.closing_speed_g_per_s > 0.0) {
            return bad("command_max and closing_speed_g_per_s must be positive and finite".into());
        }
        let gf = &self.grip_force_n;
        if !(gf.min.is_finite() && gf.max.is_finite() && 0.0 < gf.min && gf.min <= gf.default && gf.default <= gf.max) {
            return bad(format!("grip force needs 0 < min <= default <= max, all finite, got {gf:?}"));
        }
        if !(finite(self.block_torque_fraction) && (0.0..=1.0).contains(&self.block_torque_fraction)) {
            return bad(format!("block_torque_fraction must be in [0, 1], got {}", self.block_torque_fraction));
        }
        let c = &self.contact;
        let nonneg = [c.friction, c.restitution, c.padding_m].iter().all(|x| finite(*x) && *x >= 0.0);
        if !(nonneg && finite(c.stiffness_n_per_m) && c.stiffness_n_per_m > 0.0) {
            return bad(format!("contact settings must be finite, >= 0, with a positive stiffness, got {c:?}"));
        }
        if let Some(s) = self.saturation_error_m {
            if !(finite(s) && s > 0.0) {
                return bad(format!("saturation_error_m must be positive, got {s}"));
            }
        }
        if let Some(s) = &self.sampler {
            if s.closing.is_empty() || s.closing.iter().any(|g| !(0.0..=self.command_max).contains(g)) {
                return bad(format!("sampler.closing must be commands in [0, {}], got {:?}", self.command_max, s.closing));
            }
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
        }
    }
}

impl CurveFile {
    /// The curve in the units of its joint (`prismatic`: m, else deg), checked.
    pub fn resolve(&self, joint: &str, prismatic: bool) -> Result<Curve> {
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
        Ok(Curve { g: self.g.clone(), values: values.clone() })
    }
}

impl Rule {
    /// Checks the rule against a finger of `n` joints (`prismatic` per joint).
    pub fn check(&self, finger: &str, prismatic: &[bool]) -> Result<()> {
        let bad = |m: String| Err(Error::Hand(format!("finger {finger}: {m}")));
        match self {
            Rule::LockAndCurl { medial_rate_deg_per_g, distal_gain_deg } => {
                if prismatic.len() != 3 || prismatic.iter().any(|&p| p) {
                    return bad(format!("rule lock_and_curl needs exactly 3 revolute joints, the finger has {}", prismatic.len()));
                }
                if !(finite(*medial_rate_deg_per_g) && *medial_rate_deg_per_g > 0.0 && finite(*distal_gain_deg) && *distal_gain_deg >= 0.0)
                {
                    return bad("lock_and_curl needs medial_rate_deg_per_g > 0 and distal_gain_deg >= 0".into());
                }
            }
            Rule::Breakaway { after_per_g } => {
                if after_per_g.len() != prismatic.len() {
                    return bad(format!("rule breakaway lists {} rates for {} joints", after_per_g.len(), prismatic.len()));
                }
                if after_per_g.iter().flatten().any(|r| !r.is_finite()) {
                    return bad("breakaway rates must be finite (or null)".into());
                }
            }
            Rule::Mimic => {}
        }
        Ok(())
    }
}
