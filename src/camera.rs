//! The pinhole camera with OpenCV's distortion model (k1, k2, p1, p2, k3 and
//! the rational k4..k6), its pose, and exact projection and undistortion. Shared by the
//! synthetic rig (which renders through it) and the measuring stages.

use nalgebra::{Matrix3, Vector2, Vector3};
use serde::{Deserialize, Serialize};

/// Intrinsics and distortion of a camera, in OpenCV's conventions: pixel
/// centres at integer coordinates, `u = fx * x + cx` for normalised `x`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Intrinsics {
    pub width: u32,
    pub height: u32,
    // A non-finite value, which JSON writes as null, reads back as NaN so
    // that the camera file's check can name it.
    #[serde(deserialize_with = "crate::io::nan_if_null")]
    pub fx: f64,
    #[serde(deserialize_with = "crate::io::nan_if_null")]
    pub fy: f64,
    #[serde(deserialize_with = "crate::io::nan_if_null")]
    pub cx: f64,
    #[serde(deserialize_with = "crate::io::nan_if_null")]
    pub cy: f64,
    /// k1, k2, p1, p2, k3, k4, k5, k6 (OpenCV's order; k4..k6 are the
    /// rational model's denominator, zero otherwise).
    pub dist: [f64; 8],
}

impl Intrinsics {
    /// Applies the distortion to normalised image coordinates.
    pub fn distort(&self, p: Vector2<f64>) -> Vector2<f64> {
        let [k1, k2, p1, p2, k3, k4, k5, k6] = self.dist;
        let (x, y) = (p.x, p.y);
        let r2 = x * x + y * y;
        let radial =
            (1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))) / (1.0 + r2 * (k4 + r2 * (k5 + r2 * k6)));
        Vector2::new(
            x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x),
            y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y,
        )
    }

    /// Inverts [`Intrinsics::distort`] by Newton's method (numerical
    /// Jacobian, exact residual), to machine precision wherever the model is
    /// invertible (inside the image for any lab lens).
    pub fn undistort(&self, d: Vector2<f64>) -> Vector2<f64> {
        let mut p = d;
        let e = 1e-7;
        for _ in 0..30 {
            let f = self.distort(p) - d;
            if f.norm() < 1e-16 {
                break;
            }
            let jx = (self.distort(p + Vector2::new(e, 0.0))
                - self.distort(p - Vector2::new(e, 0.0)))
                / (2.0 * e);
            let jy = (self.distort(p + Vector2::new(0.0, e))
                - self.distort(p - Vector2::new(0.0, e)))
                / (2.0 * e);
            let det = jx.x * jy.y - jy.x * jx.y;
            if det.abs() < 1e-12 {
                break;
            }
            let step = Vector2::new(
                (jy.y * f.x - jy.x * f.y) / det,
                (-jx.y * f.x + jx.x * f.y) / det,
            );
            p -= step;
            if step.norm() < 1e-16 {
                break;
            }
        }
        p
    }

    /// A point in the camera frame to where the lens puts it in the image.
    pub fn project(&self, c: Vector3<f64>) -> Vector2<f64> {
        self.to_pixel(self.distort(Vector2::new(c.x / c.z, c.y / c.z)))
    }

    /// Normalised coordinates to pixels (no distortion applied).
    pub fn to_pixel(&self, n: Vector2<f64>) -> Vector2<f64> {
        Vector2::new(self.fx * n.x + self.cx, self.fy * n.y + self.cy)
    }

    /// Pixels to normalised coordinates (no distortion removed).
    pub fn to_normalised(&self, px: Vector2<f64>) -> Vector2<f64> {
        Vector2::new((px.x - self.cx) / self.fx, (px.y - self.cy) / self.fy)
    }

    /// A distorted pixel to its ideal (undistorted) pixel position.
    pub fn undistort_pixel(&self, px: Vector2<f64>) -> Vector2<f64> {
        self.to_pixel(self.undistort(self.to_normalised(px)))
    }

    /// An ideal pixel position to where the lens puts it.
    pub fn distort_pixel(&self, px: Vector2<f64>) -> Vector2<f64> {
        self.to_pixel(self.distort(self.to_normalised(px)))
    }

    /// The camera matrix K.
    pub fn k(&self) -> Matrix3<f64> {
        Matrix3::new(self.fx, 0.0, self.cx, 0.0, self.fy, self.cy, 0.0, 0.0, 1.0)
    }
}

/// A rigid transform taking points of a frame into the camera frame:
/// `X_cam = r * X + t` (camera: x right, y down, z forward).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    pub r: Matrix3<f64>,
    pub t: Vector3<f64>,
}

impl Pose {
    /// Composes `self` (frame B to camera) with `inner` (frame A to frame B).
    pub fn compose(&self, inner: &Pose) -> Pose {
        Pose {
            r: self.r * inner.r,
            t: self.r * inner.t + self.t,
        }
    }

    /// The homography from this frame's z = 0 plane (mm) to ideal pixels.
    pub fn plane_homography(&self, k: &Intrinsics) -> Matrix3<f64> {
        let mut m = Matrix3::zeros();
        m.set_column(0, &self.r.column(0));
        m.set_column(1, &self.r.column(1));
        m.set_column(2, &self.t);
        k.k() * m
    }

    /// Rodrigues vector of the rotation (OpenCV's `rvec`).
    pub fn rvec(&self) -> Vector3<f64> {
        nalgebra::Rotation3::from_matrix_unchecked(self.r).scaled_axis()
    }

    /// The pose from a Rodrigues vector and a translation.
    pub fn from_rvec(rvec: Vector3<f64>, t: Vector3<f64>) -> Pose {
        Pose {
            r: *nalgebra::Rotation3::from_scaled_axis(rvec).matrix(),
            t,
        }
    }
}

/// Applies a homography to a 2-D point.
pub fn apply_h(h: &Matrix3<f64>, p: Vector2<f64>) -> Vector2<f64> {
    let q = h * Vector3::new(p.x, p.y, 1.0);
    Vector2::new(q.x / q.z, q.y / q.z)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cam() -> Intrinsics {
        Intrinsics {
            width: 1280,
            height: 720,
            fx: 1100.0,
            fy: 1100.0,
            cx: 640.0,
            cy: 360.0,
            dist: [-0.1, 0.02, 0.001, -0.0005, 0.001, 0.0, 0.0, 0.0],
        }
    }

    #[test]
    fn undistort_inverts_distort() {
        let c = cam();
        for &(x, y) in &[(0.0, 0.0), (0.5, 0.3), (-0.6, 0.35), (0.1, -0.33)] {
            let p = Vector2::new(x, y);
            let back = c.undistort(c.distort(p));
            assert!((back - p).norm() < 1e-13, "{p:?} -> {back:?}");
        }
    }

    #[test]
    fn rvec_round_trip() {
        let p = Pose::from_rvec(Vector3::new(0.1, -0.4, 0.2), Vector3::new(1.0, 2.0, 3.0));
        assert!((p.rvec() - Vector3::new(0.1, -0.4, 0.2)).norm() < 1e-12);
    }
}
