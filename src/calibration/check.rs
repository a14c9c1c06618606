//! Whether a run's camera is still its calibration's: the reference board
//! found in a frame of the run, its corners taken through the camera
//! file's lens and plane onto the board's own plane, and their distance
//! from where the board's grid puts them. A camera moved, bumped or
//! refocused since the calibration, a video mirrored or flipped, or a
//! camera file of another rig moves them by millimetres; a camera that
//! held still leaves them within the corners' own noise.

use super::detect::{find_board_of, Refine};
use super::file::CameraFile;
use crate::error::Result;
use crate::rig::Rig;
use nalgebra::{Vector2, Vector3};
use serde::{Deserialize, Serialize};

/// The least tolerance on the reference board's corners (mm, RMS): the
/// corners' own noise in one compressed frame is a tenth of it.
pub const MIN_TOLERANCE_MM: f64 = 0.5;

/// How many of the calibration's stated plane uncertainties (one sd) the
/// corners may move by before the camera counts as moved.
pub const TOLERANCE_SDS: f64 = 3.0;

/// The check of one run's camera against its calibration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CameraCheck {
    /// RMS distance (mm) of the reference board's corners from their
    /// place in the calibration; NaN when not checked.
    #[serde(deserialize_with = "crate::io::nan_if_null")]
    pub offset_mm: f64,
    /// The largest offset that still counts as the calibration's camera:
    /// `MIN_TOLERANCE_MM`, or `TOLERANCE_SDS` times the calibration's
    /// stated plane uncertainty when that is larger.
    #[serde(deserialize_with = "crate::io::nan_if_null")]
    pub tolerance_mm: f64,
    /// Why the check could not be made, when it could not.
    pub unchecked: Option<String>,
}

impl CameraCheck {
    fn unchecked(why: impl Into<String>) -> CameraCheck {
        CameraCheck {
            offset_mm: f64::NAN,
            tolerance_mm: f64::NAN,
            unchecked: Some(why.into()),
        }
    }

    /// Why the run cannot be measured with this calibration, if the board
    /// moved past the tolerance.
    pub fn moved(&self) -> Option<String> {
        let held = self.offset_mm <= self.tolerance_mm;
        if self.unchecked.is_some() || held {
            return None;
        }
        let off = if self.offset_mm.is_finite() {
            format!(
                "the reference board lies {:.2} mm (RMS) from where the calibration puts it, past the {:.2} mm tolerance",
                self.offset_mm, self.tolerance_mm
            )
        } else {
            "the reference board's corners do not map onto its plane through the calibration".into()
        };
        Some(format!(
            "{off}: the camera was moved or bumped since the calibration, the video is mirrored or flipped, \
             or the camera file is another rig's"
        ))
    }
}

/// Checks a grey frame of a run against the camera file: the reference
/// board's corners against the calibration's plane.
pub fn check_camera(gray: &opencv::core::Mat, cam: &CameraFile, rig: &Rig) -> Result<CameraCheck> {
    let Some(plane) = &cam.plane else {
        return Ok(CameraCheck::unchecked(
            "the camera file has no motion plane",
        ));
    };
    let Some(ri) = rig.boards.iter().position(|b| b.name == plane.board) else {
        return Ok(CameraCheck::unchecked(format!(
            "the rig file has no board '{}', the camera file's reference",
            plane.board
        )));
    };
    let board = &rig.boards[ri];
    let Some(view) = find_board_of(gray, rig, &Refine::default(), ri)? else {
        return Ok(CameraCheck::unchecked(format!(
            "the reference board '{}' is not in the run's first frame",
            board.name
        )));
    };
    // The board's own pose: the marker plane's, moved back by its offset.
    let p = plane.pose();
    let t = p.t + p.r * Vector3::new(0.0, 0.0, plane.offset_mm);
    let (rt, o) = (p.r.transpose(), -(p.r.transpose() * t));
    let intr = &cam.intrinsics;
    let nc = board.inner_corners[0] as usize;
    let sq: f64 = view
        .corners
        .iter()
        .enumerate()
        .map(|(k, px)| {
            let n = intr.undistort(intr.to_normalised(*px));
            let d = rt * Vector3::new(n.x, n.y, 1.0);
            let s = -o.z / d.z;
            let on = Vector2::new(o.x + s * d.x, o.y + s * d.y);
            let grid = Vector2::new((k % nc) as f64, (k / nc) as f64) * board.square_mm;
            (on - grid).norm_squared()
        })
        .sum();
    let stated = cam.uncertainty.map(|u| u.plane_mm).unwrap_or(0.0);
    Ok(CameraCheck {
        offset_mm: (sq / view.corners.len().max(1) as f64).sqrt(),
        tolerance_mm: MIN_TOLERANCE_MM.max(TOLERANCE_SDS * stated),
        unchecked: None,
    })
}
