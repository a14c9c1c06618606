//! What the fit's uncertainty is: the intrinsics' covariance with every
//! view's pose eliminated, and what it means at the robot (the plane map in
//! millimetres, the bending angle in degrees).

use super::file::{PlaneFix, Uncertainty};
use super::views::{cv_intrinsics, pose_and_rms, reference_points, Slots, View};
use crate::camera::{Intrinsics, Pose};
use crate::error::{Error, Result};
use crate::rig::Rig;
use nalgebra::{DMatrix, Matrix2, SVector, Vector2, Vector3};
use opencv::calib3d;
use opencv::core::{Mat, Vector};
use opencv::prelude::*;

/// The fitted directions of the intrinsics in slot space (fx, fy, cx, cy,
/// k1, k2, p1, p2, k3, k4, k5, k6), as the calibration's flags free them:
/// one focal length when the aspect ratio is fixed.
fn fitted_directions(intr: &Intrinsics, flags: i32) -> Vec<SVector<f64, 12>> {
    use calib3d::*;
    let unit = |i: usize| SVector::<f64, 12>::from_fn(|r, _| f64::from(u8::from(r == i)));
    let free = |flag: i32| flags & flag == 0;
    let mut basis = Vec::new();
    if free(CALIB_FIX_ASPECT_RATIO) {
        basis.extend([unit(0), unit(1)]);
    } else {
        basis.push(unit(0) + unit(1) * (intr.fy / intr.fx));
    }
    if free(CALIB_FIX_PRINCIPAL_POINT) {
        basis.extend([unit(2), unit(3)]);
    }
    for (flag, slot) in [(CALIB_FIX_K1, 4), (CALIB_FIX_K2, 5), (CALIB_FIX_K3, 8)] {
        if free(flag) {
            basis.push(unit(slot));
        }
    }
    if free(CALIB_ZERO_TANGENT_DIST) {
        basis.extend([unit(6), unit(7)]);
    }
    if !free(CALIB_RATIONAL_MODEL) {
        basis.extend([unit(9), unit(10), unit(11)]);
    }
    basis
}

/// One view's Jacobian of its projected corners: against the fitted
/// intrinsic directions (`a`) and against its own pose (`b`, 6 columns).
fn view_jacobian(
    v: &View,
    (rvec, tvec): (&Mat, &Mat),
    (k, d): (&Mat, &Mat),
    basis: &[SVector<f64, 12>],
) -> Result<(DMatrix<f64>, DMatrix<f64>)> {
    let n = basis.len();
    let (mut img, mut jac) = (Mat::default(), Mat::default());
    calib3d::project_points(&v.object, rvec, tvec, k, d, &mut img, &mut jac, 0.0)
        .map_err(Error::cv("the calibration's Jacobian"))?;
    let rows = jac.rows() as usize;
    let at = |r: usize, c: usize| -> Result<f64> {
        Ok(*jac
            .at_2d::<f64>(r as i32, c as i32)
            .map_err(Error::cv("the calibration's Jacobian"))?)
    };
    let (mut a, mut b) = (
        DMatrix::<f64>::zeros(rows, n),
        DMatrix::<f64>::zeros(rows, 6),
    );
    for r in 0..rows {
        for c in 0..6 {
            b[(r, c)] = at(r, c)?;
        }
        let mut slots = SVector::<f64, 12>::zeros();
        for (s, o) in slots.iter_mut().enumerate().take(jac.cols() as usize - 6) {
            *o = at(r, 6 + s)?;
        }
        for (j, e) in basis.iter().enumerate() {
            a[(r, j)] = slots.dot(e);
        }
    }
    Ok((a, b))
}

/// The covariance of the fitted intrinsics, correlations included: the
/// fit's Jacobian (OpenCV's projectPoints) with every view's pose
/// eliminated (Schur complement), scaled by the residual variance. The
/// standard deviations alone overstate what the intrinsics' uncertainty does
/// at the robot several times over, because errors in fx, fy and k1, k2
/// largely cancel. `None` when the information matrix is singular.
pub(super) fn intrinsic_covariance(
    sel: &[&View],
    rvecs: &Vector<Mat>,
    tvecs: &Vector<Mat>,
    intr: &Intrinsics,
    flags: i32,
    rms: f64,
) -> Result<Option<Slots>> {
    let basis = fitted_directions(intr, flags);
    let n = basis.len();
    let (k, d) = cv_intrinsics(intr)?;
    let mut info = DMatrix::<f64>::zeros(n, n);
    let mut rows_total = 0;
    for (i, v) in sel.iter().enumerate() {
        let (rvec, tvec) = (
            rvecs.get(i).map_err(Error::cv("a view's pose"))?,
            tvecs.get(i).map_err(Error::cv("a view's pose"))?,
        );
        let (a, b) = view_jacobian(v, (&rvec, &tvec), (&k, &d), &basis)?;
        let rows = a.nrows();
        let Some(pose_inv) = (b.transpose() * &b).try_inverse() else {
            return Ok(None);
        };
        let atb = a.transpose() * &b;
        info += a.transpose() * &a - &atb * pose_inv * atb.transpose();
        rows_total += rows;
    }
    let dof = rows_total.saturating_sub(n + 6 * sel.len()).max(1);
    // rms is over points (both coordinates): per coordinate, rms^2 N / dof.
    let sigma2 = rms * rms * (rows_total / 2) as f64 / dof as f64;
    let Some(cov) = info.try_inverse() else {
        return Ok(None);
    };
    let mut slots = Slots::zeros();
    for (i, ei) in basis.iter().enumerate() {
        for (j, ej) in basis.iter().enumerate() {
            slots += ei * ej.transpose() * (sigma2 * cov[(i, j)]);
        }
    }
    Ok(Some(slots))
}

/// What the intrinsics' uncertainty means at the robot: the intrinsics
/// moved by one standard deviation along each principal axis of their
/// covariance, the plane refitted, and the change of the image-to-plane map
/// over the central image area measured once a rigid motion is taken out
/// (the base markers fix origin and rotation); combined in quadrature.
pub(super) fn plane_uncertainty(
    intr: &Intrinsics,
    cov: &Slots,
    views: &[View],
    used: &[bool],
    rig: &Rig,
    plane: &PlaneFix,
) -> Result<Uncertainty> {
    let (obj, img) = reference_points(views, used, rig);
    let offset = Vector3::new(0.0, 0.0, -plane.offset_mm);
    let grid: Vec<Vector2<f64>> = (0..=8)
        .flat_map(|j| (0..=8).map(move |i| (i, j)))
        .map(|(i, j)| {
            Vector2::new(
                intr.width as f64 * (0.25 + 0.5 * i as f64 / 8.0),
                intr.height as f64 * (0.2 + 0.6 * j as f64 / 8.0),
            )
        })
        .collect();
    let map = |c: &Intrinsics| -> Result<Vec<Vector2<f64>>> {
        let (pose, _) = pose_and_rms(c, &obj, &img)?;
        let pose = Pose {
            r: pose.r,
            t: pose.t + pose.r * offset,
        };
        let fix = PlaneFix {
            rvec: pose.rvec().into(),
            tvec: pose.t.into(),
            ..plane.clone()
        };
        Ok(grid.iter().map(|p| fix.image_to_plane(c, *p)).collect())
    };
    let nominal = map(intr)?;
    let (mut mm2, mut deg2) = (0.0, 0.0);
    // One standard deviation along each principal axis of the covariance.
    let eig = cov.symmetric_eigen();
    for (lambda, axis) in eig.eigenvalues.iter().zip(eig.eigenvectors.column_iter()) {
        if *lambda <= 0.0 || !lambda.is_finite() {
            continue;
        }
        let step = axis * lambda.sqrt();
        let mut c = *intr;
        c.fx += step[0];
        c.fy += step[1];
        c.cx += step[2];
        c.cy += step[3];
        for (o, s) in c.dist.iter_mut().zip(step.iter().skip(4)) {
            *o += s;
        }
        let moved = map(&c)?;
        let (mm, deg) = non_rigid_change(&nominal, &moved);
        mm2 += mm * mm;
        deg2 += deg * deg;
    }
    Ok(Uncertainty {
        plane_mm: mm2.sqrt(),
        angle_deg: deg2.sqrt(),
    })
}

/// Largest residual (mm) between two point sets once the best rigid motion
/// is taken out, and the largest change (degrees) in direction of a 30 mm
/// segment anywhere relative to the fit.
fn non_rigid_change(a: &[Vector2<f64>], b: &[Vector2<f64>]) -> (f64, f64) {
    let n = a.len() as f64;
    let ca = a.iter().sum::<Vector2<f64>>() / n;
    let cb = b.iter().sum::<Vector2<f64>>() / n;
    let mut m = Matrix2::zeros();
    for (p, q) in a.iter().zip(b) {
        m += (q - cb) * (p - ca).transpose();
    }
    let angle = (m[(1, 0)] - m[(0, 1)]).atan2(m[(0, 0)] + m[(1, 1)]);
    let (s, c) = angle.sin_cos();
    let rot = Matrix2::new(c, -s, s, c);
    let fitted: Vec<Vector2<f64>> = a.iter().map(|p| rot * (p - ca) + cb).collect();
    let mm = fitted
        .iter()
        .zip(b)
        .map(|(f, q)| (f - q).norm())
        .fold(0.0, f64::max);
    // Direction changes of the segments between neighbouring grid points.
    let mut deg: f64 = 0.0;
    for i in 0..a.len() {
        for j in [i + 1, i + 9] {
            if j >= a.len() || (j == i + 1 && j % 9 == 0) {
                continue;
            }
            let u = fitted[j] - fitted[i];
            let v = b[j] - b[i];
            let d = (u.x * v.y - u.y * v.x).atan2(u.dot(&v));
            deg = deg.max(d.abs().to_degrees());
        }
    }
    (mm, deg)
}
