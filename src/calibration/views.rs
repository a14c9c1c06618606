//! The calibration's shared pieces: a view (one board in one frame), its
//! object and image points, a planar target's pose, and OpenCV matrices as
//! numbers.

use crate::camera::{Intrinsics, Pose};
use crate::error::{Error, Result};
use nalgebra::{SMatrix, Vector2, Vector3};
use opencv::calib3d;
use opencv::core::{Mat, Point2f, Point3f, Vector, CV_64F};
use opencv::prelude::*;

pub(super) struct View {
    pub frame: usize,
    pub board: usize,
    pub object: Vector<Point3f>,
    pub image: Vector<Point2f>,
}

/// A view's object points (the board's inner corners in its own frame, mm,
/// row by row) and image points.
pub(super) fn view_points(
    b: &crate::rig::Board,
    v: &super::BoardView,
) -> (Vector<Point3f>, Vector<Point2f>) {
    let nc = b.inner_corners[0] as usize;
    let object = (0..v.corners.len())
        .map(|k| {
            Point3f::new(
                ((k % nc) as f64 * b.square_mm) as f32,
                ((k / nc) as f64 * b.square_mm) as f32,
                0.0,
            )
        })
        .collect();
    let image = v
        .corners
        .iter()
        .map(|c| Point2f::new(c.x as f32, c.y as f32))
        .collect();
    (object, image)
}

/// A covariance over the twelve intrinsic slots fx, fy, cx, cy, k1, k2,
/// p1, p2, k3, k4, k5, k6.
pub(super) type Slots = SMatrix<f64, 12, 12>;

pub(super) fn mat_to_vec(m: &Mat) -> Result<Vec<f64>> {
    let mut v = Vec::new();
    let n = m.total();
    let mut m64 = Mat::default();
    m.convert_to(&mut m64, CV_64F, 1.0, 0.0)
        .map_err(Error::cv("converting a matrix"))?;
    for i in 0..n {
        v.push(
            *m64.at::<f64>(i as i32)
                .map_err(Error::cv("reading a matrix"))?,
        );
    }
    Ok(v)
}

/// A planar target's pose from its corners, and the RMS reprojection error.
pub(super) fn pose_and_rms(
    intr: &Intrinsics,
    obj: &Vector<Point3f>,
    img: &Vector<Point2f>,
) -> Result<(Pose, f64)> {
    let (k, d) = cv_intrinsics(intr)?;
    let (mut rvec, mut tvec) = (Mat::default(), Mat::default());
    calib3d::solve_pnp(
        obj,
        img,
        &k,
        &d,
        &mut rvec,
        &mut tvec,
        false,
        calib3d::SOLVEPNP_IPPE,
    )
    .map_err(Error::cv("fitting a board's pose"))?;
    calib3d::solve_pnp_refine_lm_def(obj, img, &k, &d, &mut rvec, &mut tvec)
        .map_err(Error::cv("refining a board's pose"))?;
    let r = mat_to_vec(&rvec)?;
    let t = mat_to_vec(&tvec)?;
    let pose = Pose::from_rvec(
        Vector3::new(r[0], r[1], r[2]),
        Vector3::new(t[0], t[1], t[2]),
    );
    let mut ss = 0.0;
    for (o, i) in obj.iter().zip(img.iter()) {
        let px = intr.project(pose.r * Vector3::new(o.x as f64, o.y as f64, o.z as f64) + pose.t);
        ss += (px - Vector2::new(i.x as f64, i.y as f64)).norm_squared();
    }
    Ok((pose, (ss / obj.len().max(1) as f64).sqrt()))
}

/// OpenCV matrices of intrinsics.
pub(crate) fn cv_intrinsics(i: &Intrinsics) -> Result<(Mat, Mat)> {
    let k = Mat::from_slice_2d(&[[i.fx, 0.0, i.cx], [0.0, i.fy, i.cy], [0.0, 0.0, 1.0]])
        .map_err(Error::cv("camera matrix"))?;
    let d = Mat::from_slice(&i.dist)
        .map_err(Error::cv("distortion"))?
        .try_clone()
        .map_err(Error::cv("distortion"))?;
    Ok((k, d))
}

/// The object and image points of every used view of the reference board
/// (none without one).
pub(super) fn reference_points(
    views: &[View],
    used: &[bool],
    rig: &crate::rig::Rig,
) -> (Vector<Point3f>, Vector<Point2f>) {
    let Some(ri) = rig
        .boards
        .iter()
        .position(|b| b.role == crate::rig::BoardRole::Reference)
    else {
        return (Vector::new(), Vector::new());
    };
    views
        .iter()
        .enumerate()
        .filter(|(i, v)| v.board == ri && used[*i])
        .flat_map(|(_, v)| v.object.iter().zip(v.image.iter()))
        .unzip()
}
