//! The tracker's measurements made into poses in the motion plane: which
//! plate is the base, its pose, and every frame's top-plate pose relative
//! to it with its standard deviations, flagged where its fit is poor.

use super::base::{median_pose, spread_deg};
use super::geometry::PlaneMap;
use super::plates::PlateFit;
use super::points::{self, MarkerRow};
use super::tracker::{fit_frames, Measured, Tracker};
use super::Row;
use crate::error::{Error, Result};
use crate::kinematics::{self, Rigid};
use crate::rig::Markers;
use nalgebra::Matrix3;
use std::path::Path;

/// What the tracker measured, in the motion plane.
pub(super) struct Poses {
    pub(super) rows: Vec<Row>,
    pub(super) markers: Vec<MarkerRow>,
    pub(super) base_alpha_sd_deg: f64,
    pub(super) base: Rigid,
    pub(super) base_residual: f64,
    pub(super) identified_by: &'static str,
    pub(super) seen_dot_px: f64,
    pub(super) seen_line_px: f64,
}

/// The base plate (0 or 1): the one that does not move; with no motion
/// at all, the one lower in the image. Also the rule that told them apart.
fn base_plate(t: &Tracker, fits: [&[Option<PlateFit>]; 2]) -> (usize, &'static str) {
    let (sa, sb) = (spread_deg(fits[0]), spread_deg(fits[1]));
    if sa.max(sb) >= 0.5 {
        (if sa <= sb { 0 } else { 1 }, "motion")
    } else {
        (t.lower_plate(), "image orientation (no motion seen)")
    }
}

/// The rows of every frame: which plate is the base, its pose (the median
/// over frames) and the top plate's pose relative to it, flagged where its
/// fit is poor.
pub(super) fn poses(t: Tracker, video: &Path, max_residual: f64) -> Result<Poses> {
    let (map, markers, mirror) = (t.map, t.markers, t.mirror);
    let fits = [0, 1].map(|p| fit_frames(&t.measured, p, &markers.base, map, mirror));
    let (base_plate, identified_by) = base_plate(&t, [&fits[0], &fits[1]]);
    let [fits_a, fits_b] = fits;
    let base_fits = if base_plate == 0 { fits_a } else { fits_b };
    let top_fits = fit_frames(&t.measured, 1 - base_plate, &markers.top, map, mirror);
    let bases: Vec<&PlateFit> = base_fits.iter().flatten().collect();
    if bases.is_empty() {
        return Err(Error::video(
            video,
            "the base plate's markers were never measured together",
        ));
    }
    let base_poses: Vec<Rigid> = bases.iter().map(|b| b.pose).collect();
    let base = median_pose(&base_poses, mirror);
    let mut residuals: Vec<f64> = bases.iter().map(|b| b.residual).collect();
    let base_residual = kinematics::median(&mut residuals);
    let (base_var, base_fixed) = points::base_covariance(&base_fits, map, &markers.base, mirror);
    let frames = Frames {
        map,
        markers,
        mirror,
        base_plate,
        base,
        to_p: base.inverse(),
        base_var,
        point_var: points::point_variance(&top_fits),
        max_residual,
    };
    let mut marker_rows: Vec<MarkerRow> = Vec::with_capacity(8 * t.measured.len());
    for r in &t.pending {
        marker_rows.extend(points::none_found(r.frame));
    }
    let mut rows: Vec<Row> = t.pending;
    let mut top_hint = base.r;
    for (k, m) in t.measured.iter().enumerate() {
        let fits = (&top_fits[k], &base_fits[k]);
        rows.push(frames.row(k, m, fits, &mut top_hint, &mut marker_rows));
    }
    let (mut dot_sizes, mut line_sizes) = (t.dot_sizes, t.line_sizes);
    Ok(Poses {
        rows,
        markers: marker_rows,
        base_alpha_sd_deg: base_fixed[(0, 0)].sqrt().to_degrees(),
        base,
        base_residual,
        identified_by,
        seen_dot_px: kinematics::median(&mut dot_sizes),
        seen_line_px: kinematics::median(&mut line_sizes),
    })
}

/// What every frame's pose is made with: the map, the base and its error,
/// the top plate's point variance per frame, the flagging threshold.
struct Frames<'a> {
    map: &'a PlaneMap,
    markers: &'a Markers,
    mirror: bool,
    base_plate: usize,
    base: Rigid,
    to_p: Rigid,
    base_var: Matrix3<f64>,
    point_var: Vec<f64>,
    max_residual: f64,
}

impl Frames<'_> {
    /// Frame `k`'s row, its eight marker rows added to `markers`;
    /// `top_hint` carries the top plate's last rotation (the sign of a line
    /// alone).
    fn row(
        &self,
        k: usize,
        m: &Measured,
        (top, basef): (&Option<PlateFit>, &Option<PlateFit>),
        top_hint: &mut nalgebra::Matrix2<f64>,
        markers: &mut Vec<MarkerRow>,
    ) -> Row {
        let (map, mk, to_p) = (self.map, self.markers, &self.to_p);
        let mut row = m.row;
        let plate = |p: usize| &m.blobs[p * 3..p * 3 + 3];
        let b = self.base_plate;
        let base_rows = points::plate_rows(
            row.frame,
            0,
            basef.as_ref(),
            plate(b),
            map,
            &mk.base,
            to_p,
            &self.base.r,
        );
        let top_rows = points::plate_rows(
            row.frame,
            4,
            top.as_ref(),
            plate(1 - b),
            map,
            &mk.top,
            to_p,
            top_hint,
        );
        markers.extend(base_rows);
        markers.extend(top_rows);
        if let Some(top) = top {
            *top_hint = top.pose.r;
            let pose = Rigid {
                r: to_p.r * top.pose.r,
                t: to_p.apply(top.pose.t),
            };
            row.residual_mm = top.residual;
            row.ok = top.residual <= self.max_residual;
            if row.ok {
                let cov =
                    points::pose_covariance(top, map, &mk.top, self.mirror, self.point_var[k])
                        + self.base_var;
                let ct = to_p.r * cov.fixed_view::<2, 2>(1, 1) * to_p.r.transpose();
                row.alpha_deg = pose.angle().to_degrees();
                row.x_mm = pose.t.x;
                row.y_mm = pose.t.y;
                row.alpha_sd_deg = cov[(0, 0)].sqrt().to_degrees();
                row.x_sd_mm = ct[(0, 0)].sqrt();
                row.y_sd_mm = ct[(1, 1)].sqrt();
            }
        }
        row
    }
}
