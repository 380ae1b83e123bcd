//! Rigid transforms as a rotation matrix and a translation.
//!
//! The kinematics compose many elementary rotations per pose; a plain
//! `Matrix3` keeps that cheap and exact (no quaternion round trips).

use nalgebra::{Matrix3, Vector3};

/// A rigid transform `x ↦ r·x + p`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Frame {
    /// Rotation part.
    pub r: Matrix3<f64>,
    /// Translation part.
    pub p: Vector3<f64>,
}

impl Frame {
    /// The identity transform.
    pub(crate) fn identity() -> Self {
        Frame {
            r: Matrix3::identity(),
            p: Vector3::zeros(),
        }
    }

    /// A transform from a translation and roll, pitch, yaw (`R = Rz(yaw)·Ry(pitch)·Rx(roll)`).
    pub(crate) fn from_xyz_rpy(xyz: [f64; 3], rpy: [f64; 3]) -> Self {
        Frame {
            r: rot_z(rpy[2]) * rot_y(rpy[1]) * rot_x(rpy[0]),
            p: Vector3::from(xyz),
        }
    }

    /// `self · other`.
    pub(crate) fn mul(&self, other: &Frame) -> Frame {
        Frame {
            r: self.r * other.r,
            p: self.r * other.p + self.p,
        }
    }

    /// The inverse transform.
    pub fn inverse(&self) -> Frame {
        let rt = self.r.transpose();
        Frame {
            r: rt,
            p: -(rt * self.p),
        }
    }

    /// Applies the transform to a point.
    pub fn point(&self, x: &Vector3<f64>) -> Vector3<f64> {
        self.r * x + self.p
    }

    /// Right-multiplies by a rotation about the local x axis.
    pub(crate) fn rotate_x(&self, angle: f64) -> Frame {
        Frame {
            r: self.r * rot_x(angle),
            p: self.p,
        }
    }

    /// Right-multiplies by a rotation about the local y axis.
    pub(crate) fn rotate_y(&self, angle: f64) -> Frame {
        Frame {
            r: self.r * rot_y(angle),
            p: self.p,
        }
    }

    /// Right-multiplies by a rotation about the local z axis.
    pub(crate) fn rotate_z(&self, angle: f64) -> Frame {
        Frame {
            r: self.r * rot_z(angle),
            p: self.p,
        }
    }

    /// Right-multiplies by a translation expressed in the local axes.
    pub(crate) fn translate(&self, d: &Vector3<f64>) -> Frame {
        Frame {
            r: self.r,
            p: self.p + self.r * d,
        }
    }
}

/// Roll, pitch, yaw of `r = Rz(yaw)·Ry(pitch)·Rx(roll)` (the assets'
/// `rpy`); pitch by `atan2`, so it keeps full precision near ±90°.
pub(crate) fn rpy_of(r: &Matrix3<f64>) -> [f64; 3] {
    let pitch = (-r[(2, 0)]).atan2(r[(0, 0)].hypot(r[(1, 0)]));
    let yaw = r[(1, 0)].atan2(r[(0, 0)]);
    let m = (rot_z(yaw) * rot_y(pitch)).transpose() * r;
    let roll = m[(2, 1)].atan2(m[(1, 1)]);
    [roll, pitch, yaw]
}

/// Rotation about x.
pub fn rot_x(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c)
}

/// Rotation about y.
pub fn rot_y(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c)
}

/// Rotation about z.
pub fn rot_z(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
}

/// The rotation vector (axis·angle) of a rotation matrix.
///
/// Uses `atan2` of the skew and symmetric parts, so small angles keep full
/// relative precision (an `acos` of the trace loses half the digits there).
pub fn log_rotation(r: &Matrix3<f64>) -> Vector3<f64> {
    let v = Vector3::new(
        r[(2, 1)] - r[(1, 2)],
        r[(0, 2)] - r[(2, 0)],
        r[(1, 0)] - r[(0, 1)],
    ) * 0.5;
    let s = v.norm();
    let c = ((r.trace() - 1.0) * 0.5).clamp(-1.0, 1.0);
    let angle = s.atan2(c);
    if c > -0.9 {
        // θ/sin θ is smooth here; at θ → 0 it tends to 1.
        return if s < 1e-300 { v } else { v * (angle / s) };
    }
    // Near π the skew part vanishes: take the axis from the symmetric part,
    // R = I + (1 − cos θ)(n nᵀ − I) + sin θ [n]×, and its sign from the skew part.
    let b = (r + r.transpose()) * 0.5 - Matrix3::identity() * c;
    let k = (0..3)
        .max_by(|&i, &j| b[(i, i)].total_cmp(&b[(j, j)]))
        .unwrap_or(0);
    let mut n: Vector3<f64> = b.column(k).into();
    n /= n.norm();
    if n.dot(&v) < 0.0 {
        n = -n;
    }
    n * angle
}

/// The angle of a rotation matrix, in radians, accurate for small angles.
pub(crate) fn rotation_angle(r: &Matrix3<f64>) -> f64 {
    log_rotation(r).norm()
}
