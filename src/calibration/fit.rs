//! The calibration fit: lens model choice, OpenCV's calibrateCameraExtended,
//! outlier views dropped and refitted, the reference plane's pose, and what
//! the intrinsics' uncertainty means at the robot.

use super::file::{CameraFile, PlaneFix, Uncertainty, ViewRms};
use super::Detections;
use crate::camera::{Intrinsics, Pose};
use crate::error::{Error, Result};
use crate::rig::{BoardRole, Rig};
use nalgebra::{DMatrix, Matrix2, SMatrix, SVector, Vector2, Vector3};
use opencv::calib3d;
use opencv::core::{Mat, Point2f, Point3f, Size, TermCriteria, Vector, CV_64F};
use opencv::prelude::*;
use std::path::Path;

/// Which lens parameters to fit.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LensModel {
    /// Choose from the views: `Minimal` under three distinct board poses,
    /// `Reduced` for fixed-rig stills (a few distinct poses), `Full` for a
    /// varied (hand-held) set.
    Auto,
    /// One focal length (fx = fy) and k1; principal point at the image
    /// centre, no tangential terms. All that one or two planes support.
    Minimal,
    /// fx, fy, cx, cy, k1, k2: no tangential terms, no k3. What three
    /// fixed planes in one view support. Measured on the synthetic rig,
    /// pinning the principal point at the image centre instead biases the
    /// plane map by 0.2 mm when the true one is 3 px off, and dropping k2
    /// biases it as much.
    Reduced,
    /// fx, fy, cx, cy, k1, k2, p1, p2 (k3 fixed at zero).
    NoK3,
    /// fx, fy, cx, cy, k1, k2, p1, p2, k3.
    Full,
    /// The full model plus the rational k4, k5, k6.
    Rational,
}

impl LensModel {
    pub fn parse(s: &str) -> Result<LensModel> {
        Ok(match s {
            "auto" => LensModel::Auto,
            "minimal" => LensModel::Minimal,
            "reduced" => LensModel::Reduced,
            "no-k3" => LensModel::NoK3,
            "full" => LensModel::Full,
            "rational" => LensModel::Rational,
            _ => {
                return Err(Error::BadValue(format!(
                    "--model {s}: expected auto, minimal, reduced, no-k3, full or rational"
                )))
            }
        })
    }

    pub fn as_str(&self) -> &'static str {
        match self {
            LensModel::Auto => "auto",
            LensModel::Minimal => "minimal",
            LensModel::Reduced => "reduced",
            LensModel::NoK3 => "no-k3",
            LensModel::Full => "full",
            LensModel::Rational => "rational",
        }
    }

    fn flags(&self) -> i32 {
        match self {
            LensModel::Auto | LensModel::Full => 0,
            LensModel::Minimal => {
                calib3d::CALIB_FIX_PRINCIPAL_POINT
                    | calib3d::CALIB_ZERO_TANGENT_DIST
                    | calib3d::CALIB_FIX_K3
                    | calib3d::CALIB_FIX_K2
                    | calib3d::CALIB_FIX_ASPECT_RATIO
            }
            LensModel::Reduced => calib3d::CALIB_ZERO_TANGENT_DIST | calib3d::CALIB_FIX_K3,
            LensModel::NoK3 => calib3d::CALIB_FIX_K3,
            LensModel::Rational => calib3d::CALIB_RATIONAL_MODEL,
        }
    }
}

/// How to calibrate.
#[derive(Debug, Clone)]
pub struct Options {
    pub model: LensModel,
    /// Intrinsics to hold fixed (from a hand-held session): then only the
    /// views' poses and the plane are fitted.
    pub fixed: Option<Intrinsics>,
    /// Views whose RMS exceeds this multiple of the median are dropped.
    pub drop_ratio: f64,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            model: LensModel::Auto,
            fixed: None,
            drop_ratio: 3.0,
        }
    }
}

struct View {
    frame: usize,
    board: usize,
    object: Vector<Point3f>,
    image: Vector<Point2f>,
}

/// Board poses that differ by under this many pixels are the same pose.
const SAME_POSE_PX: f64 = 2.0;

/// A view's object points (the board's inner corners in its own frame, mm,
/// row by row) and image points.
fn view_points(b: &crate::rig::Board, v: &super::BoardView) -> (Vector<Point3f>, Vector<Point2f>) {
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

/// Number of distinct board poses among the views.
fn distinct_poses(det: &Detections) -> usize {
    let mut seen: Vec<(usize, Vec<Vector2<f64>>)> = Vec::new();
    for f in &det.frames {
        for v in &f.views {
            let same = seen.iter().any(|(b, c)| {
                *b == v.board
                    && c.iter()
                        .zip(&v.corners)
                        .all(|(p, q)| (p - q).norm() < SAME_POSE_PX)
            });
            if !same {
                seen.push((v.board, v.corners.clone()));
            }
        }
    }
    seen.len()
}

/// Calibrates from detections. `rig_path` is recorded in the output.
pub fn calibrate(
    det: &Detections,
    rig: &Rig,
    rig_path: &Path,
    opts: &Options,
) -> Result<CameraFile> {
    let mut views = Vec::new();
    for (fi, f) in det.frames.iter().enumerate() {
        for v in &f.views {
            let (object, image) = view_points(&rig.boards[v.board], v);
            views.push(View {
                frame: fi,
                board: v.board,
                object,
                image,
            });
        }
    }
    let poses = distinct_poses(det);
    let mut warnings = Vec::new();
    for f in &det.frames {
        for v in f.views.iter().filter(|v| v.unfitted > 0) {
            warnings.push(format!(
                "{}: board '{}': the X-junction fit failed at {} of {} corners; cornerSubPix's estimate was kept there",
                f.source,
                rig.boards[v.board].name,
                v.unfitted,
                v.corners.len()
            ));
        }
    }
    let model = match (opts.model, &opts.fixed) {
        (_, Some(_)) => opts.model,
        (LensModel::Auto, None) if poses < 3 => {
            warnings.push(format!(
                "only {poses} distinct board pose(s): using the minimal lens model (one focal length, principal \
                 point at the image centre, k1); the plane map can be off by tenths of a millimetre; calibrate from \
                 a hand-held set (--intrinsics)"
            ));
            LensModel::Minimal
        }
        (LensModel::Auto, None) if poses < 8 => {
            warnings.push(format!(
                "only {poses} distinct board poses (fixed-rig stills): using the reduced lens model \
                 (no tangential terms, no k3); calibrate from a hand-held set (--intrinsics) for the full model"
            ));
            LensModel::Reduced
        }
        (LensModel::Auto, None) => LensModel::Full,
        (m, None) => m,
    };
    if opts.fixed.is_none() {
        // Each pose gives 6 unknowns and 2 per corner; the lens needs its own.
        let need = match model {
            LensModel::Minimal => 1,
            LensModel::Reduced => 3,
            _ => 2,
        };
        if poses < need {
            return Err(Error::BadValue(format!(
                "too few views for the {} lens model: {poses} distinct board pose(s); need at least {need} \
                 (or use --model minimal)",
                model.as_str()
            )));
        }
    }
    let size = Size::new(det.width as i32, det.height as i32);
    let mut dropped = Vec::new();
    let mut used: Vec<bool> = vec![true; views.len()];
    let mut fit = run_fit(&views, &used, size, model, opts.fixed.as_ref())?;
    if views.len() >= 4 {
        let mut errs: Vec<f64> = fit.per_view.to_vec();
        errs.sort_by(|a, b| a.total_cmp(b));
        let median = errs[errs.len() / 2];
        let limit = (opts.drop_ratio * median).max(0.3);
        let mut k = 0;
        for (i, u) in used.iter_mut().enumerate() {
            if *u {
                if fit.per_view[k] > limit {
                    *u = false;
                    dropped.push(i);
                }
                k += 1;
            }
        }
        if !dropped.is_empty() {
            for &i in &dropped {
                warnings.push(format!(
                    "dropped view {} board '{}' (RMS {:.3} px > {:.1} x median {:.3} px) and refitted",
                    det.frames[views[i].frame].source, rig.boards[views[i].board].name, fit.per_view[i], opts.drop_ratio, median
                ));
            }
            fit = run_fit(&views, &used, size, model, opts.fixed.as_ref())?;
        }
    }
    // Per-view RMS of every view (dropped ones against the final fit).
    let mut view_rms = Vec::new();
    let mut k = 0;
    for (i, v) in views.iter().enumerate() {
        let rms = if used[i] {
            k += 1;
            fit.per_view[k - 1]
        } else {
            let (_, r) = pose_and_rms(&fit.intr, &v.object, &v.image)?;
            r
        };
        view_rms.push(ViewRms {
            frame: det.frames[v.frame].source.clone(),
            board: rig.boards[v.board].name.clone(),
            rms_px: rms,
            used: used[i],
        });
    }
    let intr = fit.intr;
    let stds = fit.std;
    if let Some(s) = &stds {
        for (name, v, sd) in [("fx", intr.fx, s[0]), ("fy", intr.fy, s[1])] {
            if sd / v > 0.005 {
                warnings.push(format!(
                    "the focal length {name} is poorly determined: {v:.1} +- {sd:.1} px ({:.2} %); lengths and \
                     angles in the motion plane inherit this; add views with the boards tilted",
                    100.0 * sd / v
                ));
            }
        }
        for (name, v, sd) in [("cx", intr.cx, s[2]), ("cy", intr.cy, s[3])] {
            if sd > 2.0 {
                warnings.push(format!(
                    "the principal point {name} is poorly determined: {v:.1} +- {sd:.1} px; add views with the boards \
                     tilted, or calibrate the lens from a hand-held set (--intrinsics)"
                ));
            }
        }
    }
    let plane = match rig.reference() {
        Some(reference) => {
            let ri = rig
                .boards
                .iter()
                .position(|b| b.role == BoardRole::Reference)
                .expect("found above");
            let (obj, img): (Vector<Point3f>, Vector<Point2f>) = views
                .iter()
                .enumerate()
                .filter(|(i, v)| v.board == ri && used[*i])
                .flat_map(|(_, v)| v.object.iter().zip(v.image.iter()))
                .unzip();
            if obj.is_empty() {
                warnings.push(format!(
                    "the reference board '{}' was not found in any frame: the motion plane is not fixed",
                    reference.name
                ));
                None
            } else {
                let (pose, rms) = pose_and_rms(&intr, &obj, &img)?;
                // The marker plane lies plane_offset_mm in front of the board
                // (towards the camera: the board's -z).
                let offset = Vector3::new(0.0, 0.0, -reference.plane_offset_mm);
                let pose = Pose {
                    r: pose.r,
                    t: pose.t + pose.r * offset,
                };
                Some(PlaneFix {
                    board: reference.name.clone(),
                    offset_mm: reference.plane_offset_mm,
                    rvec: pose.rvec().into(),
                    tvec: pose.t.into(),
                    rms_px: rms,
                })
            }
        }
        None => None,
    };
    let uncertainty = match (&plane, &fit.cov) {
        (Some(p), Some(c)) => Some(plane_uncertainty(&intr, c, &views, &used, rig, p)?),
        _ => None,
    };
    let mut board_rms = Vec::new();
    for (bi, b) in rig.boards.iter().enumerate() {
        let errs: Vec<(f64, usize)> = views
            .iter()
            .zip(&view_rms)
            .filter(|(v, r)| v.board == bi && r.used)
            .map(|(v, r)| (r.rms_px, v.image.len()))
            .collect();
        if errs.is_empty() {
            warnings.push(format!("board '{}' was never found", b.name));
            continue;
        }
        let n: usize = errs.iter().map(|e| e.1).sum();
        let ss: f64 = errs.iter().map(|e| e.0 * e.0 * e.1 as f64).sum();
        board_rms.push((b.name.clone(), (ss / n as f64).sqrt()));
    }
    Ok(CameraFile {
        image_width: det.width,
        image_height: det.height,
        intrinsics: intr,
        avg_reprojection_error: fit.rms,
        model: if opts.fixed.is_some() {
            "fixed".into()
        } else {
            model.as_str().into()
        },
        std_devs: stds.map(|s| s.to_vec()),
        views: view_rms,
        board_rms,
        plane,
        uncertainty,
        rig_file: rig_path.to_string_lossy().into_owned(),
        warnings,
        distinct_poses: poses,
    })
}

struct Fit {
    intr: Intrinsics,
    rms: f64,
    per_view: Vec<f64>,
    /// Standard deviations of fx, fy, cx, cy, k1, k2, p1, p2, k3, k4, k5, k6.
    std: Option<[f64; 12]>,
    /// Their covariance (same order; zero rows for fixed ones).
    cov: Option<Slots>,
}

/// A covariance over the twelve intrinsic slots fx, fy, cx, cy, k1, k2,
/// p1, p2, k3, k4, k5, k6.
type Slots = SMatrix<f64, 12, 12>;

pub(crate) fn mat_to_vec(m: &Mat) -> Result<Vec<f64>> {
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

fn intrinsics_from(k: &Mat, d: &Mat, size: Size) -> Result<Intrinsics> {
    let k = mat_to_vec(k)?;
    let d = mat_to_vec(d)?;
    let mut dist = [0.0; 8];
    for (o, v) in dist.iter_mut().zip(&d) {
        *o = *v;
    }
    Ok(Intrinsics {
        width: size.width as u32,
        height: size.height as u32,
        fx: k[0],
        fy: k[4],
        cx: k[2],
        cy: k[5],
        dist,
    })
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

fn run_fit(
    views: &[View],
    used: &[bool],
    size: Size,
    model: LensModel,
    fixed: Option<&Intrinsics>,
) -> Result<Fit> {
    let sel: Vec<&View> = views
        .iter()
        .zip(used)
        .filter(|(_, u)| **u)
        .map(|(v, _)| v)
        .collect();
    if let Some(intr) = fixed {
        let mut per_view = Vec::new();
        let (mut ss, mut n) = (0.0, 0usize);
        for v in &sel {
            let (_, rms) = pose_and_rms(intr, &v.object, &v.image)?;
            ss += rms * rms * v.image.len() as f64;
            n += v.image.len();
            per_view.push(rms);
        }
        return Ok(Fit {
            intr: *intr,
            rms: (ss / n.max(1) as f64).sqrt(),
            per_view,
            std: None,
            cov: None,
        });
    }
    let obj: Vector<Vector<Point3f>> = sel.iter().map(|v| v.object.clone()).collect();
    let img: Vector<Vector<Point2f>> = sel.iter().map(|v| v.image.clone()).collect();
    let f0 = 1.2 * size.width.max(size.height) as f64;
    let mut k = Mat::from_slice_2d(&[
        [f0, 0.0, (size.width as f64 - 1.0) / 2.0],
        [0.0, f0, (size.height as f64 - 1.0) / 2.0],
        [0.0, 0.0, 1.0],
    ])
    .map_err(Error::cv("camera matrix"))?;
    let mut d = Mat::default();
    let (mut rvecs, mut tvecs) = (Vector::<Mat>::new(), Vector::<Mat>::new());
    let (mut sd_in, mut sd_ex, mut per_view) = (Mat::default(), Mat::default(), Mat::default());
    let mut flags = model.flags() | calib3d::CALIB_USE_INTRINSIC_GUESS;
    if sel.len() < 3 {
        flags |= calib3d::CALIB_FIX_ASPECT_RATIO;
    }
    let criteria = TermCriteria::new(
        opencv::core::TermCriteria_COUNT + opencv::core::TermCriteria_EPS,
        200,
        1e-12,
    )
    .map_err(Error::cv("criteria"))?;
    let rms = calib3d::calibrate_camera_extended(
        &obj,
        &img,
        size,
        &mut k,
        &mut d,
        &mut rvecs,
        &mut tvecs,
        &mut sd_in,
        &mut sd_ex,
        &mut per_view,
        flags,
        criteria,
    )
    .map_err(Error::cv("calibrating the camera"))?;
    let sd = mat_to_vec(&sd_in)?;
    let mut std = [0.0; 12];
    for (o, v) in std.iter_mut().zip(&sd) {
        *o = *v;
    }
    let intr = intrinsics_from(&k, &d, size)?;
    if flags & calib3d::CALIB_FIX_ASPECT_RATIO != 0 {
        // One focal length fitted: OpenCV reports its deviation on one of
        // the two.
        let f = std[0].max(std[1]);
        std[0] = f;
        std[1] = f * (intr.fy / intr.fx);
    }
    let cov = intrinsic_covariance(&sel, &rvecs, &tvecs, &intr, flags, rms)?;
    Ok(Fit {
        intr,
        rms,
        per_view: mat_to_vec(&per_view)?,
        std: Some(std),
        cov,
    })
}

/// The covariance of the fitted intrinsics, correlations included: the
/// fit's Jacobian (OpenCV's projectPoints) with every view's pose
/// eliminated (Schur complement), scaled by the residual variance. The
/// standard deviations alone overstate what the intrinsics' uncertainty does
/// at the robot several times over, because errors in fx, fy and k1, k2
/// largely cancel. `None` when the information matrix is singular.
fn intrinsic_covariance(
    sel: &[&View],
    rvecs: &Vector<Mat>,
    tvecs: &Vector<Mat>,
    intr: &Intrinsics,
    flags: i32,
    rms: f64,
) -> Result<Option<Slots>> {
    use calib3d::*;
    // The fitted directions in slot space.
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
    let n = basis.len();
    let (k, d) = cv_intrinsics(intr)?;
    let mut info = DMatrix::<f64>::zeros(n, n);
    let mut rows_total = 0;
    for (i, v) in sel.iter().enumerate() {
        let (rvec, tvec) = (
            rvecs.get(i).map_err(Error::cv("a view's pose"))?,
            tvecs.get(i).map_err(Error::cv("a view's pose"))?,
        );
        let (mut img, mut jac) = (Mat::default(), Mat::default());
        project_points(&v.object, &rvec, &tvec, &k, &d, &mut img, &mut jac, 0.0)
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

/// A planar target's pose from its corners, and the RMS reprojection error.
fn pose_and_rms(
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

/// What the intrinsics' uncertainty means at the robot: the intrinsics
/// moved by one standard deviation along each principal axis of their
/// covariance, the plane refitted, and the change of the image-to-plane map
/// over the central image area measured once a rigid motion is taken out
/// (the base markers fix origin and rotation); combined in quadrature.
fn plane_uncertainty(
    intr: &Intrinsics,
    cov: &Slots,
    views: &[View],
    used: &[bool],
    rig: &Rig,
    plane: &PlaneFix,
) -> Result<Uncertainty> {
    let ri = rig
        .boards
        .iter()
        .position(|b| b.role == BoardRole::Reference)
        .expect("plane implies a reference");
    let (obj, img): (Vector<Point3f>, Vector<Point2f>) = views
        .iter()
        .enumerate()
        .filter(|(i, v)| v.board == ri && used[*i])
        .flat_map(|(_, v)| v.object.iter().zip(v.image.iter()))
        .unzip();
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

/// Every used corner's position and its residual (detected minus
/// reprojected, pixels), each view's pose refitted with the final intrinsics.
pub fn residuals(
    cam: &CameraFile,
    det: &Detections,
    rig: &Rig,
) -> Result<Vec<(Vector2<f64>, Vector2<f64>)>> {
    let intr = cam.intrinsics;
    let mut out = Vec::new();
    for f in &det.frames {
        for v in &f.views {
            let used = cam
                .views
                .iter()
                .any(|r| r.frame == f.source && r.board == rig.boards[v.board].name && r.used);
            if !used {
                continue;
            }
            let (obj, img) = view_points(&rig.boards[v.board], v);
            let (pose, _) = pose_and_rms(&intr, &obj, &img)?;
            for (o, c) in obj.iter().zip(&v.corners) {
                let px = intr.project(pose.r * Vector3::new(o.x as f64, o.y as f64, 0.0) + pose.t);
                out.push((*c, c - px));
            }
        }
    }
    Ok(out)
}

/// The human summary `tracker calibrate` prints.
pub fn summary(cam: &CameraFile, det: &Detections, rig: &Rig) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "frames: {} ({}x{})",
        det.frames.len(),
        det.width,
        det.height
    );
    for f in &det.frames {
        let names: Vec<&str> = f
            .views
            .iter()
            .map(|v| rig.boards[v.board].name.as_str())
            .collect();
        let name = Path::new(&f.source)
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| f.source.clone());
        let _ = writeln!(s, "  {name}: {} board(s) {}", names.len(), names.join(", "));
    }
    let i = &cam.intrinsics;
    let sd = cam.std_devs.clone().unwrap_or_default();
    // A standard deviation, to the precision its value is printed at; a
    // parameter the model holds has none.
    let pm = |k: usize, digits: usize| match sd.get(k) {
        Some(v) if *v > 0.0 => format!(" +- {v:.digits$}"),
        Some(_) => " (fixed)".to_string(),
        None => String::new(),
    };
    let _ = writeln!(
        s,
        "lens model: {} ({} distinct board poses)",
        cam.model, cam.distinct_poses
    );
    let _ = writeln!(
        s,
        "  fx {:.2}{}  fy {:.2}{}  cx {:.2}{}  cy {:.2}{} px",
        i.fx,
        pm(0, 2),
        i.fy,
        pm(1, 2),
        i.cx,
        pm(2, 2),
        i.cy,
        pm(3, 2)
    );
    let names = ["k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6"];
    let dist: Vec<String> = names
        .iter()
        .enumerate()
        .filter(|(k, _)| *k < 5 || i.dist[*k] != 0.0)
        .map(|(k, n)| format!("{n} {:.5}{}", i.dist[k], pm(k + 4, 5)))
        .collect();
    let _ = writeln!(s, "  {}", dist.join("  "));
    let _ = writeln!(
        s,
        "RMS reprojection error: {:.3} px overall",
        cam.avg_reprojection_error
    );
    for (b, r) in &cam.board_rms {
        let _ = writeln!(s, "  board {b}: {r:.3} px");
    }
    let mut worst: Vec<&ViewRms> = cam.views.iter().collect();
    worst.sort_by(|a, b| b.rms_px.total_cmp(&a.rms_px));
    for v in worst.iter().take(3) {
        let name = Path::new(&v.frame)
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let _ = writeln!(
            s,
            "  worst: {name} {} {:.3} px{}",
            v.board,
            v.rms_px,
            if v.used { "" } else { " (dropped)" }
        );
    }
    match (&cam.plane, &cam.uncertainty) {
        (Some(p), u) => {
            let _ = writeln!(
                s,
                "motion plane: from board '{}' (offset {} mm), {:.0} mm from the camera, corner RMS {:.3} px",
                p.board,
                p.offset_mm,
                Vector3::from(p.tvec).norm(),
                p.rms_px
            );
            if let Some(u) = u {
                let _ = writeln!(
                    s,
                    "  from the intrinsics' uncertainty: plane map +- {:.3} mm, bending angle +- {:.3} deg (1 sigma)",
                    u.plane_mm, u.angle_deg
                );
            }
        }
        (None, _) if rig.reference().is_none() => {
            let _ = writeln!(
                s,
                "motion plane: not fixed (the rig file has no reference board: a lens-only set)"
            );
        }
        (None, _) => {
            let _ = writeln!(
                s,
                "motion plane: not fixed (the reference board was not found)"
            );
        }
    }
    for w in &cam.warnings {
        let _ = writeln!(s, "warning: {w}");
    }
    s
}
