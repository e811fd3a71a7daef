//! Poses and small math helpers.
//!
//! Convention (docs/architecture.md): a pose crossing the API is a 4x4 homogeneous transform in float64,
//! row-major (numpy/trimesh order). Inside the core, poses are parry's `Pose` (f32, glam).
//! A gradient with respect to a pose is taken with respect to a twist (v, w) applied on the left,
//! in the frame the pose is expressed in: `T' = exp([w]x, v) * T`.

use crate::error::{Error, Result};
use rapier3d::glamx::{DMat3, DQuat};
use rapier3d::math::{Pose, Rotation, Vector};

/// Tolerance on the orthonormality of the rotation block of an input pose.
pub const ROTATION_TOLERANCE: f64 = 1e-4;

/// Parses one row-major 4x4 transform, checking it is finite, rigid and homogeneous.
pub fn pose_from_rows(m: &[f64]) -> Result<Pose> {
    if m.len() != 16 {
        return Err(Error::Invalid(format!("a pose has 16 entries, got {}", m.len())));
    }
    if let Some(i) = m.iter().position(|x| !x.is_finite()) {
        return Err(Error::Invalid(format!("pose entry ({}, {}) is not finite: {}", i / 4, i % 4, m[i])));
    }
    let r = |i: usize, j: usize| m[4 * i + j];
    let bottom = [r(3, 0), r(3, 1), r(3, 2), r(3, 3)];
    if (bottom[0].abs() + bottom[1].abs() + bottom[2].abs() + (bottom[3] - 1.0).abs()) > 1e-9 {
        return Err(Error::Invalid(format!("pose bottom row must be [0, 0, 0, 1], got {bottom:?}")));
    }
    // glam matrices are column-major: columns are the rotated axes.
    let rot = DMat3::from_cols_array(&[r(0, 0), r(1, 0), r(2, 0), r(0, 1), r(1, 1), r(2, 1), r(0, 2), r(1, 2), r(2, 2)]);
    let rtr = rot.transpose() * rot;
    let err = (rtr - DMat3::IDENTITY).to_cols_array().iter().fold(0.0f64, |a, x| a.max(x.abs()));
    if err > ROTATION_TOLERANCE || rot.determinant() < 0.0 {
        return Err(Error::Invalid(format!(
            "pose rotation block is not a rotation (|R^T R - I| = {err:.2e}, det = {:.4})",
            rot.determinant()
        )));
    }
    Ok(pose_from_matrix(&rot, [r(0, 3), r(1, 3), r(2, 3)]))
}

/// The core's pose of a float64 rotation matrix (a rotation, unchecked) and translation.
pub fn pose_from_matrix(rot: &DMat3, t: [f64; 3]) -> Pose {
    let q = DQuat::from_mat3(rot).normalize();
    Pose::from_parts(
        Vector::new(t[0] as f32, t[1] as f32, t[2] as f32),
        Rotation::from_xyzw(q.x as f32, q.y as f32, q.z as f32, q.w as f32).normalize(),
    )
}

/// Parses `n` consecutive row-major 4x4 transforms.
pub fn poses_from_rows(m: &[f64]) -> Result<Vec<Pose>> {
    if !m.len().is_multiple_of(16) {
        return Err(Error::Invalid(format!("poses must be (n, 4, 4); got {} values", m.len())));
    }
    m.chunks_exact(16).enumerate().map(|(i, c)| pose_from_rows(c).map_err(|e| e.within(format_args!("pose {i}")))).collect()
}

/// Writes a pose as a row-major 4x4 transform.
pub fn pose_to_rows(p: &Pose) -> [f64; 16] {
    let q = p.rotation;
    let q = DQuat::from_xyzw(q.x as f64, q.y as f64, q.z as f64, q.w as f64).normalize();
    let m = DMat3::from_quat(q);
    let t = p.translation;
    let (c0, c1, c2) = (m.x_axis, m.y_axis, m.z_axis);
    [c0.x, c1.x, c2.x, t.x as f64, c0.y, c1.y, c2.y, t.y as f64, c0.z, c1.z, c2.z, t.z as f64, 0.0, 0.0, 0.0, 1.0]
}

/// Rotation from URDF roll-pitch-yaw: R = Rz(yaw) * Ry(pitch) * Rx(roll).
pub fn rotation_from_rpy(roll: f64, pitch: f64, yaw: f64) -> Rotation {
    let q = DQuat::from_rotation_z(yaw) * DQuat::from_rotation_y(pitch) * DQuat::from_rotation_x(roll);
    let q = q.normalize();
    Rotation::from_xyzw(q.x as f32, q.y as f32, q.z as f32, q.w as f32).normalize()
}

/// Piecewise-linear interpolation through (xs, ys), clamped at both ends.
pub fn interp(x: f64, xs: &[f64], ys: &[f64]) -> f64 {
    debug_assert_eq!(xs.len(), ys.len());
    if x <= xs[0] {
        return ys[0];
    }
    for k in 1..xs.len() {
        if x <= xs[k] {
            let t = (x - xs[k - 1]) / (xs[k] - xs[k - 1]);
            return ys[k - 1] + t * (ys[k] - ys[k - 1]);
        }
    }
    ys[ys.len() - 1]
}

/// `pose` moved by `h` along coordinate `k` of the twist (v, w) of the convention above (applied on
/// the left): what finite differences of a pose gradient step by.
#[cfg(test)]
pub(crate) fn twist_step(pose: &Pose, k: usize, h: f32) -> Pose {
    let mut xi = [0.0f32; 6];
    xi[k] = h;
    Pose::from_parts(Vector::new(xi[0], xi[1], xi[2]), Rotation::from_scaled_axis(Vector::new(xi[3], xi[4], xi[5]))) * *pose
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_roundtrip() {
        let p = Pose::from_parts(Vector::new(0.1, -0.2, 0.3), rotation_from_rpy(0.3, -1.1, 2.0));
        let rows = pose_to_rows(&p);
        let q = pose_from_rows(&rows).unwrap();
        assert!((q.translation - p.translation).length() < 1e-6);
        assert!(q.rotation.angle_between(p.rotation) < 1e-5);
    }

    #[test]
    fn rejects_bad_poses() {
        let mut rows = pose_to_rows(&Pose::IDENTITY);
        rows[3] = f64::NAN;
        assert!(pose_from_rows(&rows).is_err());
        let mut rows = pose_to_rows(&Pose::IDENTITY);
        rows[0] = 2.0;
        assert!(pose_from_rows(&rows).is_err());
        assert!(pose_from_rows(&[0.0; 15]).is_err());
    }

    #[test]
    fn a_bad_pose_of_many_is_named_once() {
        let mut rows = [pose_to_rows(&Pose::IDENTITY), pose_to_rows(&Pose::IDENTITY)].concat();
        rows[16 + 3] = f64::NAN;
        let msg = poses_from_rows(&rows).unwrap_err().to_string();
        assert!(msg.starts_with("invalid input: pose 1: pose entry (0, 3)"), "{msg}");
        assert_eq!(msg.matches("invalid input").count(), 1, "{msg}");
    }

    #[test]
    fn rpy_matches_urdf_convention() {
        // roll about x first, then pitch about y, then yaw about z (extrinsic).
        let r = rotation_from_rpy(0.0, 0.0, std::f64::consts::FRAC_PI_2);
        let v = r * Vector::X;
        assert!((v - Vector::Y).length() < 1e-6);
        let r = rotation_from_rpy(std::f64::consts::FRAC_PI_2, 0.0, std::f64::consts::FRAC_PI_2);
        // Rz(90) Rx(90): y -> z (Rx) -> z (Rz)
        assert!(((r * Vector::Y) - Vector::Z).length() < 1e-6);
    }

    #[test]
    fn interp_is_clamped_and_linear() {
        let xs = [0.0, 140.0, 255.0];
        let ys = [0.0, 70.0, 70.0];
        assert_eq!(interp(-5.0, &xs, &ys), 0.0);
        assert!((interp(70.0, &xs, &ys) - 35.0).abs() < 1e-12);
        assert_eq!(interp(300.0, &xs, &ys), 70.0);
    }
}
