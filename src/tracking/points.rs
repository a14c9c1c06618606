//! What the tracker saw, marker by marker, and how sure each frame's pose
//! is: the raw marker points (`markers.*`, the table DLTdv and DeepLabCut
//! users redo kinematics from) and the first-order propagation of each
//! marker centre's noise through the top plate's rigid fit.

use super::geometry::{line_ends, PlaneMap};
use super::plates::PlateFit;
use crate::detection::Blob;
use crate::kinematics::{self, Rigid};
use crate::rig::PlateMarkers;
use nalgebra::{DMatrix, Matrix2, Matrix3, Vector2};

/// The eight marker points of a frame, in the table's order: each plate's
/// two dots (the rig file's first and second) and its line's two ends (the
/// rig file's `line[0]` and `line[1]`).
pub const MARKER_NAMES: [&str; 8] = [
    "base_dot_left",
    "base_dot_right",
    "base_line_a",
    "base_line_b",
    "top_dot_left",
    "top_dot_right",
    "top_line_a",
    "top_line_b",
];

/// One marker point in one frame.
#[derive(Debug, Clone, Copy)]
pub struct MarkerRow {
    pub frame: usize,
    /// Index into `MARKER_NAMES`.
    pub marker: usize,
    /// Distorted pixel position (OpenCV's convention: pixel centres at
    /// integers); NaN when not found.
    pub u_px: f64,
    pub v_px: f64,
    /// In the motion plane P (mm); NaN when not found.
    pub x_mm: f64,
    pub y_mm: f64,
    pub found: bool,
}

/// A frame's rows with no marker found (before the markers were acquired).
pub(super) fn none_found(frame: usize) -> [MarkerRow; 8] {
    std::array::from_fn(|marker| MarkerRow {
        frame,
        marker,
        u_px: f64::NAN,
        v_px: f64::NAN,
        x_mm: f64::NAN,
        y_mm: f64::NAN,
        found: false,
    })
}

/// One plate's four marker rows in a frame: from its fit when all three
/// blobs were found (the fit's points), else from whichever blobs were
/// (`blobs`, in the layout's order; the line's ends under `hint`).
#[allow(clippy::too_many_arguments)]
pub(super) fn plate_rows(
    frame: usize,
    first: usize,
    fit: Option<&PlateFit>,
    blobs: &[Option<Blob>],
    map: &PlaneMap,
    m: &PlateMarkers,
    to_p: &Rigid,
    hint: &Matrix2<f64>,
) -> [MarkerRow; 4] {
    let blank = none_found(frame);
    let mut rows: [MarkerRow; 4] = std::array::from_fn(|k| blank[first + k]);
    let mut put = |k: usize, q: Vector2<f64>, uv: Vector2<f64>| {
        let p = to_p.apply(q);
        rows[k] = MarkerRow {
            frame,
            marker: first + k,
            u_px: uv.x,
            v_px: uv.y,
            x_mm: p.x,
            y_mm: p.y,
            found: true,
        };
    };
    let (dots, line, points) = match fit {
        Some(f) => (
            [Some(f.blobs[0]), Some(f.blobs[1])],
            Some(f.blobs[2]),
            Some(f.points),
        ),
        None => ([blobs[0], blobs[1]], blobs[2], None),
    };
    for (k, d) in dots.iter().enumerate() {
        if let Some(d) = d {
            let c = Vector2::new(d.x, d.y);
            put(
                k,
                points.map(|p| p[k]).unwrap_or_else(|| map.to_plane(c)),
                c,
            );
        }
    }
    if let Some(l) = line {
        let ends = points
            .map(|p| [p[2], p[3]])
            .unwrap_or_else(|| line_ends(&l, map, m, hint));
        for (k, q) in ends.into_iter().enumerate() {
            put(2 + k, q, map.to_image(q));
        }
    }
    rows
}

/// The local Jacobian of the image-to-plane map at `px` (mm per px).
fn plane_jacobian(map: &PlaneMap, px: Vector2<f64>) -> Matrix2<f64> {
    let h = 0.5;
    let p0 = map.to_plane(px);
    let dx = (map.to_plane(px + Vector2::new(h, 0.0)) - p0) / h;
    let dy = (map.to_plane(px + Vector2::new(0.0, h)) - p0) / h;
    Matrix2::from_columns(&[dx, dy])
}

fn blob_cov(b: &Blob) -> Matrix2<f64> {
    Matrix2::new(b.cov[0], b.cov[1], b.cov[1], b.cov[2])
}

/// Frames either side whose fit residuals pool into a frame's point
/// variance.
const POOL_FRAMES: usize = 15;

/// Per frame, the variance (mm^2 per coordinate) of a fit point's error as
/// the plate's rigid-fit residuals show it: the median squared residual
/// over the frame and its neighbours, as an unbiased variance (8
/// coordinates, 3 fitted, and the median of a chi-square of 5 degrees of
/// freedom is 0.87 of its mean). NaN where no neighbour was fitted.
pub(super) fn point_variance(fits: &[Option<PlateFit>]) -> Vec<f64> {
    let r2: Vec<f64> = fits
        .iter()
        .map(|f| f.map(|f| f.residual * f.residual).unwrap_or(f64::NAN))
        .collect();
    (0..r2.len())
        .map(|k| {
            let lo = k.saturating_sub(POOL_FRAMES);
            let hi = (k + POOL_FRAMES + 1).min(r2.len());
            let mut w: Vec<f64> = r2[lo..hi]
                .iter()
                .copied()
                .filter(|x| x.is_finite())
                .collect();
            // residual^2 is the mean over 4 points of |r|^2: 8 coordinates.
            kinematics::median(&mut w) * 8.0 / 5.0 / 0.87 / 2.0
        })
        .collect()
}

/// The covariance of a plate fit's angle (rad) and translation (mm, board
/// frame): the larger of the blobs' pixel noise propagated through the fit
/// (`fit_covariance`) and `point_var` on every fit coordinate, both through
/// the fit's Jacobian, computed once.
pub(super) fn pose_covariance(
    fit: &PlateFit,
    map: &PlaneMap,
    m: &PlateMarkers,
    mirror: bool,
    point_var: f64,
) -> Matrix3<f64> {
    let g = kinematics::fit_jacobian(&kinematics::layout(m), &fit.pose, mirror);
    let noise = fit_covariance(fit, map, &g);
    let c = &g * g.transpose() * point_var;
    let spread = Matrix3::from_fn(|i, j| c[(i, j)]);
    if spread[(0, 0)] > noise[(0, 0)] {
        spread
    } else {
        noise
    }
}

/// The error of the run's base pose (the median of its per-frame fits),
/// which every frame's pose shares, in two parts: one frame's fit
/// covariance (`pose_covariance`, its residuals pooled over the run) is
/// split into what changes from frame to frame (the spread of the base
/// angle's second differences), which the median over n frames divides by
/// n and which goes into each frame's sd, and what does not (the rest: a
/// fixed pattern of compression and the pixel grid), a systematic term the
/// median keeps, reported once per run. Returns (random, systematic).
pub(super) fn base_covariance(
    fits: &[Option<PlateFit>],
    map: &PlaneMap,
    m: &PlateMarkers,
    mirror: bool,
) -> (Matrix3<f64>, Matrix3<f64>) {
    let good: Vec<&PlateFit> = fits.iter().flatten().collect();
    let Some(mid) = good.get(good.len() / 2) else {
        return (Matrix3::zeros(), Matrix3::zeros());
    };
    let mut r2: Vec<f64> = good.iter().map(|f| f.residual * f.residual).collect();
    let pv = kinematics::median(&mut r2) * 8.0 / 5.0 / 0.87 / 2.0;
    let one = pose_covariance(mid, map, m, mirror, pv);
    let angles: Vec<f64> = good.iter().map(|f| f.pose.angle()).collect();
    let mut d2: Vec<f64> = angles
        .windows(3)
        .map(|w| (w[1] - 0.5 * (w[0] + w[2])).powi(2) / 1.5)
        .collect();
    // The median of a chi-square of one degree of freedom is 0.455 of its mean.
    let total = one[(0, 0)];
    let random = (kinematics::median(&mut d2) / 0.455).min(total);
    if !(random.is_finite() && total > 0.0) {
        return (Matrix3::zeros(), one);
    }
    let n = good.len() as f64;
    (one * (random / n / total), one * ((total - random) / total))
}

/// The covariance of a plate fit's angle (rad) and translation (mm, board
/// frame) from its blobs' noise: each dot centre's covariance and the
/// line's centre and direction mapped into the plane, then through the
/// rigid fit's Jacobian.
fn fit_covariance(fit: &PlateFit, map: &PlaneMap, g: &DMatrix<f64>) -> Matrix3<f64> {
    let mut cq = DMatrix::<f64>::zeros(8, 8);
    for k in 0..2 {
        let b = &fit.blobs[k];
        let a = plane_jacobian(map, Vector2::new(b.x, b.y));
        let c = a * blob_cov(b) * a.transpose();
        cq.view_mut((2 * k, 2 * k), (2, 2)).copy_from(&c);
    }
    // The line's ends: centre -/+ half the layout length along its
    // direction; the direction turns with the blob's angle, scaled by the
    // map's local stretch.
    let l = &fit.blobs[2];
    let a = plane_jacobian(map, Vector2::new(l.x, l.y));
    let cc = a * blob_cov(l) * a.transpose();
    let e = Vector2::new(l.angle.cos(), l.angle.sin());
    let dphi = a.determinant() / (a * e).norm_squared();
    let (q2, q3) = (fit.points[2], fit.points[3]);
    let half = 0.5 * (q3 - q2).norm();
    let perp = {
        let d = (q3 - q2) / (2.0 * half).max(1e-12);
        Vector2::new(-d.y, d.x)
    };
    let turn = perp * perp.transpose() * (half * half * dphi * dphi * l.angle_var);
    for (i, j, sign) in [(2, 2, 1.0), (3, 3, 1.0), (2, 3, -1.0), (3, 2, -1.0)] {
        cq.view_mut((2 * i, 2 * j), (2, 2))
            .copy_from(&(cc + turn * sign));
    }
    let c = g * cq * g.transpose();
    Matrix3::from_fn(|i, j| c[(i, j)])
}
