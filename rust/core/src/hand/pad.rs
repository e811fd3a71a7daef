//! A finger's pad: the grasping face whose centre sets the levers (and so the torque limits) of
//! its joints, and whose normal the loader checks against the grasp (`conventions`). The
//! actuation file names it per finger (`PadFile`); without one it is the +y face of the first
//! collision box of the finger's last phalanx (docs/hands.md, "The pad").

use super::actuation::{PadFile, FACES};
use crate::error::{Error, Result};
use crate::urdf::{JointKind, Urdf};
use rapier3d::math::{Pose, Vector};

/// A pad in the frame of its finger's last phalanx.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pad {
    /// The centre of the grasping face.
    pub point: Vector,
    /// Its outward normal (unit).
    pub normal: Vector,
}

impl Pad {
    /// The pad's centre and normal in the frame where the phalanx is at `phalanx`.
    pub fn placed(&self, phalanx: &Pose) -> (Vector, Vector) {
        (*phalanx * self.point, phalanx.rotation * self.normal)
    }
}

/// The pose of link `link` in the frame of `phalanx`, when `link` is `phalanx` or hangs from it
/// through fixed joints only.
fn fixed_to(urdf: &Urdf, link: usize, phalanx: usize) -> Option<Pose> {
    let mut pose = Pose::IDENTITY;
    let mut at = link;
    while at != phalanx {
        let j = urdf.joints.iter().find(|j| j.child == urdf.links[at].name)?;
        if j.kind != JointKind::Fixed {
            return None;
        }
        pose = j.origin * pose;
        at = urdf.link_index(&j.parent).ok()?;
    }
    Some(pose)
}

/// Finger `finger`'s pad as its file names it (`file`), or the default, on its last phalanx
/// `phalanx` (a URDF link index). A named link may be a fixed link the reader merged into the
/// phalanx: a point and normal are then in its own frame, and box numbers count the shapes of the
/// link it became part of (the phalanx's own first, then the merged ones).
pub fn resolve(urdf: &Urdf, finger: &str, phalanx: usize, file: Option<&PadFile>) -> Result<Pad> {
    let bad = |m: String| Error::Hand(format!("finger {finger}: pad: {m}"));
    let default = PadFile::default();
    let file = file.unwrap_or(&default);
    // the link whose shapes are numbered, the named frame in it (a merged link's, at its fixed
    // frame), and that link's frame in the phalanx (None: the phalanx itself)
    let (link, frame, in_phalanx) = match &file.link {
        None => (phalanx, Pose::IDENTITY, None),
        Some(name) => {
            let (l, frame) = urdf.resolve_link(name).map_err(|e| bad(e.to_string()))?;
            let pose = fixed_to(urdf, l, phalanx).ok_or_else(|| {
                bad(format!("link {name} is neither the finger's last phalanx {} nor fixed to it", urdf.links[phalanx].name))
            })?;
            (l, frame, Some(pose))
        }
    };
    let (point, normal) = match (&file.point, &file.normal) {
        (Some(p), Some(n)) => {
            let v = |a: &[f64; 3]| Vector::new(a[0] as f32, a[1] as f32, a[2] as f32);
            (frame * v(p), frame.rotation * v(n))
        }
        _ => {
            let face = file.face.as_deref().unwrap_or("+y");
            let k = file.shape.unwrap_or(0);
            let l = &urdf.links[link];
            let b = l.boxes.get(k).ok_or_else(|| {
                bad(format!("link {} has {} collision shapes, no shape {k} (box numbers start at 0)", l.name, l.boxes.len()))
            })?;
            let axis = Vector::from_array(FACES.iter().find(|f| f.0 == face).expect("checked by the file").1);
            // the face centre, as `b.origin * (0, half y, 0)` for the default face (the simulation's
            // levers have always been measured to that point)
            (b.origin * (axis * b.half_extents), b.origin.rotation * axis)
        }
    };
    Ok(match in_phalanx {
        None => Pad { point, normal: normal.normalize() },
        Some(t) => Pad { point: t * point, normal: (t.rotation * normal).normalize() },
    })
}
