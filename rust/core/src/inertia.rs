//! Mass properties in f64: a link's mass, centre of mass and inertia tensor, moved between frames,
//! summed (the parallel-axis theorem) and turned back into principal moments and their frame, as
//! the URDF reader needs to fold a fixed link into its parent or to diagonalise a full tensor.

use rapier3d::glamx::{DMat3, DQuat, DVec3};
use rapier3d::math::{Pose, Rotation, Vector};
use rapier3d::parry::mass_properties::MassProperties;

/// Mass properties of a body: its mass (kg), centre of mass, and inertia tensor about the centre
/// of mass (kg m^2), both in the frame they are expressed in.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Inertia {
    pub mass: f64,
    pub com: DVec3,
    pub tensor: DMat3,
}

fn dquat(r: Rotation) -> DQuat {
    DQuat::from_xyzw(r.x as f64, r.y as f64, r.z as f64, r.w as f64).normalize()
}

fn dvec(v: Vector) -> DVec3 {
    DVec3::new(v.x as f64, v.y as f64, v.z as f64)
}

impl Inertia {
    /// Nothing: the identity of `add`.
    pub const ZERO: Inertia = Inertia { mass: 0.0, com: DVec3::ZERO, tensor: DMat3::ZERO };

    /// From principal moments `diag` in the frame `frame` (centre of mass at its origin).
    pub fn from_principal(mass: f64, frame: &Pose, diag: [f64; 3]) -> Self {
        let r = DMat3::from_quat(dquat(frame.rotation));
        let d = DMat3::from_diagonal(DVec3::from_array(diag));
        Inertia { mass, com: dvec(frame.translation), tensor: r * d * r.transpose() }
    }

    /// From parry's mass properties (f32).
    pub fn from_parry(mp: &MassProperties) -> Self {
        let inv = mp.inv_principal_inertia;
        let diag = [inv.x, inv.y, inv.z].map(|i| if i > 0.0 { 1.0 / i as f64 } else { 0.0 });
        let frame = Pose::from_parts(mp.local_com, mp.principal_inertia_local_frame);
        Self::from_principal(mp.mass() as f64, &frame, diag)
    }

    /// The same body expressed in the frame in which `pose` is given (`pose` maps this frame
    /// into that one).
    pub fn transformed(&self, pose: &Pose) -> Self {
        let r = DMat3::from_quat(dquat(pose.rotation));
        Inertia { mass: self.mass, com: r * self.com + dvec(pose.translation), tensor: r * self.tensor * r.transpose() }
    }

    /// The union of two bodies expressed in the same frame (parallel-axis theorem).
    pub fn add(&self, o: &Inertia) -> Self {
        let mass = self.mass + o.mass;
        if mass <= 0.0 {
            return Inertia { mass, com: self.com, tensor: self.tensor + o.tensor };
        }
        let com = (self.com * self.mass + o.com * o.mass) / mass;
        let shift = |b: &Inertia| {
            let d = b.com - com;
            DMat3::from_diagonal(DVec3::splat(d.length_squared())) * b.mass - outer(d, d) * b.mass
        };
        Inertia { mass, com, tensor: self.tensor + shift(self) + o.tensor + shift(o) }
    }

    /// The principal frame (centre of mass, principal axes) and the principal moments.
    pub fn principal(&self) -> (Pose, [f64; 3]) {
        let (vecs, vals) = symmetric_eigen(self.tensor);
        let q = DQuat::from_mat3(&vecs).normalize();
        let c = self.com;
        let frame = Pose::from_parts(
            Vector::new(c.x as f32, c.y as f32, c.z as f32),
            Rotation::from_xyzw(q.x as f32, q.y as f32, q.z as f32, q.w as f32).normalize(),
        );
        (frame, vals)
    }
}

fn outer(a: DVec3, b: DVec3) -> DMat3 {
    DMat3::from_cols(a * b.x, a * b.y, a * b.z)
}

/// Eigenvectors (the columns of a rotation) and eigenvalues of a symmetric 3x3 matrix, by cyclic
/// Jacobi rotations.
pub fn symmetric_eigen(m: DMat3) -> (DMat3, [f64; 3]) {
    let mut a = m.to_cols_array_2d(); // a[col][row]; symmetric, so a[i][j] = a[j][i]
    let mut v = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    let scale = a.iter().flatten().fold(0.0f64, |s, x| s.max(x.abs()));
    for _ in 0..64 {
        let off = a[0][1].abs() + a[0][2].abs() + a[1][2].abs();
        if off <= 1e-18 * scale || off == 0.0 {
            break;
        }
        for (p, q) in [(0, 1), (0, 2), (1, 2)] {
            if a[p][q] == 0.0 {
                continue;
            }
            let theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
            let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
            let t = if theta == 0.0 { 1.0 } else { t };
            let c = 1.0 / (t * t + 1.0).sqrt();
            let s = t * c;
            // A <- J^T A J, V <- V J, with J the rotation in the (p, q) plane
            for col in &mut a {
                let (akp, akq) = (col[p], col[q]);
                col[p] = c * akp - s * akq;
                col[q] = s * akp + c * akq;
            }
            let (rp, rq) = (a[p], a[q]);
            for k in 0..3 {
                a[p][k] = c * rp[k] - s * rq[k];
                a[q][k] = s * rp[k] + c * rq[k];
            }
            for row in &mut v {
                let (vp, vq) = (row[p], row[q]);
                row[p] = c * vp - s * vq;
                row[q] = s * vp + c * vq;
            }
        }
    }
    // v[row][col]: column j is the eigenvector of a[j][j]
    let col = |j: usize| DVec3::new(v[0][j], v[1][j], v[2][j]);
    let (c0, c1) = (col(0), col(1));
    let c2 = c0.cross(c1); // a right-handed frame (the third vector up to sign)
    (DMat3::from_cols(c0, c1, c2), [a[0][0], a[1][1], a[2][2]])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eigen_decomposes_a_full_tensor() {
        let m = DMat3::from_cols(DVec3::new(3.0, 1.0, 0.5), DVec3::new(1.0, 2.0, -0.3), DVec3::new(0.5, -0.3, 1.0));
        let (v, d) = symmetric_eigen(m);
        assert!((v.determinant() - 1.0).abs() < 1e-12);
        let back = v * DMat3::from_diagonal(DVec3::from_array(d)) * v.transpose();
        assert!((back - m).to_cols_array().iter().all(|x| x.abs() < 1e-12), "{back:?}");
    }

    #[test]
    fn two_point_masses_follow_the_parallel_axis_theorem() {
        let a = Inertia { mass: 1.0, com: DVec3::new(-1.0, 0.0, 0.0), tensor: DMat3::ZERO };
        let b = Inertia { mass: 1.0, com: DVec3::new(1.0, 0.0, 0.0), tensor: DMat3::ZERO };
        let s = a.add(&b);
        assert_eq!(s.com, DVec3::ZERO);
        // a dumbbell along x: nothing about x, 2 kg m^2 about y and z
        assert_eq!(s.tensor, DMat3::from_diagonal(DVec3::new(0.0, 2.0, 2.0)));
        let moved = s.transformed(&Pose::from_translation(Vector::new(0.0, 0.0, 1.0)));
        assert_eq!(moved.com, DVec3::new(0.0, 0.0, 1.0));
        assert_eq!(moved.tensor, s.tensor);
    }
}
