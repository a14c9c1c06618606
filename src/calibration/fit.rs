//! The calibration fit: lens model choice, OpenCV's calibrateCameraExtended,
//! outlier views dropped and refitted, the reference plane's pose, and what
//! the intrinsics' uncertainty means at the robot.

use super::covariance::{intrinsic_covariance, plane_uncertainty};
use super::coverage::{coverage, coverage_warning};
use super::file::{CameraFile, FixedLens, PlaneFix, ViewRms};
use super::views::{mat_to_vec, pose_and_rms, reference_points, view_points, Slots, View};
use super::Detections;
use crate::camera::{Intrinsics, Pose};
use crate::error::{Error, Result};
use crate::rig::Rig;
use nalgebra::{Vector2, Vector3};
use opencv::calib3d;
use opencv::core::{Mat, Point2f, Point3f, Size, TermCriteria, Vector};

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

impl std::str::FromStr for LensModel {
    type Err = Error;

    fn from_str(s: &str) -> Result<LensModel> {
        Ok(match s {
            "auto" => LensModel::Auto,
            "minimal" => LensModel::Minimal,
            "reduced" => LensModel::Reduced,
            "no-k3" => LensModel::NoK3,
            "full" => LensModel::Full,
            "rational" => LensModel::Rational,
            _ => {
                return Err(Error::invalid(
                    format!("lens model '{s}'"),
                    "expected auto, minimal, reduced, no-k3, full or rational",
                ))
            }
        })
    }
}

impl LensModel {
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

    /// OpenCV's calibrateCamera flags for this model.
    pub(super) fn flags(&self) -> i32 {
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
    /// A lens to hold fixed (from a hand-held set): then only the views'
    /// poses and the plane are fitted, and the lens's covariance is what
    /// the plane's and the angle's uncertainty come from.
    pub fixed: Option<crate::io::Loaded<FixedLens>>,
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

/// Board poses that differ by under this many pixels are the same pose.
const SAME_POSE_PX: f64 = 2.0;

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

/// Calibrates from detections. The rig's origin is recorded in the output.
pub fn calibrate(
    det: &Detections,
    rig: &crate::io::Loaded<Rig>,
    opts: &Options,
) -> Result<CameraFile> {
    let views = views_of(det, rig);
    let poses = distinct_poses(det);
    let mut warnings = det.left_out.clone();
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
    let model = choose_model(opts, poses, &mut warnings)?;
    let size = Size::new(det.width as i32, det.height as i32);
    let (fit, used) = fit_dropping_outliers(&views, size, model, opts, det, rig, &mut warnings)?;
    let view_rms = every_view_rms(&views, &used, &fit, det, rig)?;
    precision_warnings(&fit, &mut warnings);
    let covered = coverage(&views, &used, det.width, det.height);
    if opts.fixed.is_none() {
        warnings.extend(coverage_warning(covered));
    }
    let plane = fix_plane(&views, &used, &fit.intr, rig, &mut warnings)?;
    let uncertainty = match (&plane, &fit.cov) {
        (Some(p), Some(c)) => Some(plane_uncertainty(&fit.intr, c, &views, &used, rig, p)?),
        _ => None,
    };
    if let Some(why) = uncertainty.as_ref().and_then(|u| u.too_large()) {
        return Err(Error::invalid(
            format!("the calibration ({} model, {poses} distinct poses)", model.as_str()),
            format!(
                "{why}: add frames with the boards at other poses (tilted), fix the lens from a hand-held set (--intrinsics), or use a simpler --model"
            ),
        ));
    }
    let board_rms = per_board_rms(&views, &view_rms, rig, &mut warnings);
    Ok(CameraFile {
        image_width: det.width,
        image_height: det.height,
        intrinsics: fit.intr,
        avg_reprojection_error: fit.rms,
        model: if opts.fixed.is_some() {
            "fixed".into()
        } else {
            model.as_str().into()
        },
        std_devs: fit.std.map(|s| s.to_vec()),
        covariance: fit.cov.map(|c| c.transpose().as_slice().to_vec()),
        views: view_rms,
        board_rms,
        plane,
        uncertainty,
        rig_file: rig.origin().stored(),
        warnings,
        distinct_poses: poses,
        coverage: covered,
    })
}

/// Every board found in every frame, as a view.
fn views_of(det: &Detections, rig: &Rig) -> Vec<View> {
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
    views
}

/// The lens model: as asked, or (auto) what the distinct poses support;
/// too few poses for the model asked for is an error.
fn choose_model(opts: &Options, poses: usize, warnings: &mut Vec<String>) -> Result<LensModel> {
    let model = match (opts.model, &opts.fixed) {
        (_, Some(_)) => return Ok(opts.model),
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
    // Each pose gives 6 unknowns and 2 per corner; the lens needs its own.
    let need = match model {
        LensModel::Minimal => 1,
        LensModel::Reduced => 3,
        _ => 2,
    };
    if poses < need {
        return Err(Error::invalid(
            format!("the {} lens model", model.as_str()),
            format!(
                "too few views: {poses} distinct board pose(s); need at least {need} \
                 (or the minimal lens model)"
            ),
        ));
    }
    Ok(model)
}

/// The fit, then again without the views whose RMS exceeds `drop_ratio`
/// times the median (with four views or more). Returns the fit and which
/// views it used.
fn fit_dropping_outliers(
    views: &[View],
    size: Size,
    model: LensModel,
    opts: &Options,
    det: &Detections,
    rig: &Rig,
    warnings: &mut Vec<String>,
) -> Result<(Fit, Vec<bool>)> {
    let mut used: Vec<bool> = vec![true; views.len()];
    let fit = run_fit(views, &used, size, model, opts.fixed.as_deref())?;
    if views.len() < 4 {
        return Ok((fit, used));
    }
    let mut errs: Vec<f64> = fit.per_view.to_vec();
    errs.sort_by(|a, b| a.total_cmp(b));
    let median = errs[errs.len() / 2];
    let limit = (opts.drop_ratio * median).max(0.3);
    let dropped: Vec<usize> = (0..views.len())
        .filter(|&i| fit.per_view[i] > limit)
        .collect();
    if dropped.is_empty() {
        return Ok((fit, used));
    }
    for &i in &dropped {
        used[i] = false;
        warnings.push(format!(
            "dropped view {} board '{}' (RMS {:.3} px > {:.1} x median {:.3} px) and refitted",
            det.frames[views[i].frame].source,
            rig.boards[views[i].board].name,
            fit.per_view[i],
            opts.drop_ratio,
            median
        ));
    }
    Ok((
        run_fit(views, &used, size, model, opts.fixed.as_deref())?,
        used,
    ))
}

/// Every view's RMS (dropped ones against the final fit) and pose with
/// the final intrinsics.
fn every_view_rms(
    views: &[View],
    used: &[bool],
    fit: &Fit,
    det: &Detections,
    rig: &Rig,
) -> Result<Vec<ViewRms>> {
    let mut out = Vec::new();
    let mut k = 0;
    for (i, v) in views.iter().enumerate() {
        let (pose, own_rms) = pose_and_rms(&fit.intr, &v.object, &v.image)?;
        let rms = if used[i] {
            k += 1;
            fit.per_view[k - 1]
        } else {
            own_rms
        };
        out.push(ViewRms {
            frame: det.frames[v.frame].source.clone(),
            board: rig.boards[v.board].name.clone(),
            rms_px: rms,
            used: used[i],
            rvec: pose.rvec().into(),
            tvec: pose.t.into(),
        });
    }
    Ok(out)
}

/// Warnings for a focal length known to worse than 0.5 % or a principal
/// point to worse than 2 px.
fn precision_warnings(fit: &Fit, warnings: &mut Vec<String>) {
    let (intr, Some(s)) = (&fit.intr, &fit.std) else {
        return;
    };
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

/// The motion plane: the reference board's pose from all its used views
/// with the final intrinsics, moved by `plane_offset_mm` towards the
/// camera. None (with a warning) when the board was never found.
fn fix_plane(
    views: &[View],
    used: &[bool],
    intr: &Intrinsics,
    rig: &Rig,
    warnings: &mut Vec<String>,
) -> Result<Option<PlaneFix>> {
    let Some(reference) = rig.reference() else {
        return Ok(None);
    };
    let (obj, img) = reference_points(views, used, rig);
    if obj.is_empty() {
        warnings.push(format!(
            "the reference board '{}' was not found in any frame: the motion plane is not fixed",
            reference.name
        ));
        return Ok(None);
    }
    let (pose, rms) = pose_and_rms(intr, &obj, &img)?;
    // The marker plane lies plane_offset_mm in front of the board (towards
    // the camera: the board's -z).
    let offset = Vector3::new(0.0, 0.0, -reference.plane_offset_mm);
    let pose = Pose {
        r: pose.r,
        t: pose.t + pose.r * offset,
    };
    Ok(Some(PlaneFix {
        board: reference.name.clone(),
        offset_mm: reference.plane_offset_mm,
        rvec: pose.rvec().into(),
        tvec: pose.t.into(),
        rms_px: rms,
    }))
}

/// Each board's RMS over its used views (a warning for a board never found).
fn per_board_rms(
    views: &[View],
    view_rms: &[ViewRms],
    rig: &Rig,
    warnings: &mut Vec<String>,
) -> Vec<(String, f64)> {
    let mut out = Vec::new();
    for (bi, b) in rig.boards.iter().enumerate() {
        let errs: Vec<(f64, usize)> = views
            .iter()
            .zip(view_rms)
            .filter(|(v, r)| v.board == bi && r.used)
            .map(|(v, r)| (r.rms_px, v.image.len()))
            .collect();
        if errs.is_empty() {
            warnings.push(format!("board '{}' was never found", b.name));
            continue;
        }
        let n: usize = errs.iter().map(|e| e.1).sum();
        let ss: f64 = errs.iter().map(|e| e.0 * e.0 * e.1 as f64).sum();
        out.push((b.name.clone(), (ss / n as f64).sqrt()));
    }
    out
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

/// The fit with the lens held: each view's pose and RMS under it; its
/// covariance (and standard deviations) are the lens's own.
fn fixed_fit(sel: &[&View], lens: &FixedLens) -> Result<Fit> {
    let intr = &lens.intrinsics;
    let mut per_view = Vec::new();
    let (mut ss, mut n) = (0.0, 0usize);
    for v in sel {
        let (_, rms) = pose_and_rms(intr, &v.object, &v.image)?;
        ss += rms * rms * v.image.len() as f64;
        n += v.image.len();
        per_view.push(rms);
    }
    let cov = lens
        .covariance
        .as_deref()
        .filter(|c| c.len() == 144)
        .map(Slots::from_row_slice);
    Ok(Fit {
        intr: *intr,
        rms: (ss / n.max(1) as f64).sqrt(),
        per_view,
        std: cov.map(|c| std::array::from_fn(|i| c[(i, i)].max(0.0).sqrt())),
        cov,
    })
}

/// The intrinsics' standard deviations as OpenCV reports them (12), the
/// two focal lengths' made one when a single focal length was fitted.
fn intrinsic_sd(sd_in: &Mat, flags: i32, intr: &Intrinsics) -> Result<[f64; 12]> {
    let sd = mat_to_vec(sd_in)?;
    let mut std = [0.0; 12];
    for (o, v) in std.iter_mut().zip(&sd) {
        *o = *v;
    }
    if flags & calib3d::CALIB_FIX_ASPECT_RATIO != 0 {
        // One focal length fitted: OpenCV reports its deviation on one of
        // the two.
        let f = std[0].max(std[1]);
        std[0] = f;
        std[1] = f * (intr.fy / intr.fx);
    }
    Ok(std)
}

fn run_fit(
    views: &[View],
    used: &[bool],
    size: Size,
    model: LensModel,
    fixed: Option<&FixedLens>,
) -> Result<Fit> {
    let sel: Vec<&View> = views
        .iter()
        .zip(used)
        .filter(|(_, u)| **u)
        .map(|(v, _)| v)
        .collect();
    if let Some(lens) = fixed {
        return fixed_fit(&sel, lens);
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
    let intr = intrinsics_from(&k, &d, size)?;
    let std = intrinsic_sd(&sd_in, flags, &intr)?;
    let cov = intrinsic_covariance(&sel, &rvecs, &tvecs, &intr, flags, rms)?;
    Ok(Fit {
        intr,
        rms,
        per_view: mat_to_vec(&per_view)?,
        std: Some(std),
        cov,
    })
}

/// A corner's board (index in the rig file), image position and residual
/// (px).
pub type CornerResidual = (usize, Vector2<f64>, Vector2<f64>);

/// Every used corner's board (index in the rig file), position and
/// residual (detected minus reprojected, pixels), each view's pose refitted
/// with the final intrinsics.
pub fn residuals(cam: &CameraFile, det: &Detections, rig: &Rig) -> Result<Vec<CornerResidual>> {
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
                out.push((v.board, *c, c - px));
            }
        }
    }
    Ok(out)
}
