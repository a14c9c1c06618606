//! The image-to-plane map of a calibration, checked against a video's
//! frames, and the geometry of blobs through it.

use crate::calibration::{CameraFile, PlaneFix};
use crate::camera::Intrinsics;
use crate::detection::{Blob, Expected, Gray};
use crate::error::{Error, Result};
use crate::io::{Loaded, Origin};
use crate::kinematics::{self, Rigid};
use crate::rig::{Markers, PlateMarkers};
use nalgebra::{Matrix2, Vector2, Vector3};
use opencv::prelude::*;

/// The image-to-plane geometry of a calibration.
pub(super) struct PlaneMap {
    pub(super) intr: Intrinsics,
    pub(super) plane: PlaneFix,
}

impl PlaneMap {
    pub(super) fn to_plane(&self, px: Vector2<f64>) -> Vector2<f64> {
        self.plane.image_to_plane(&self.intr, px)
    }

    pub(super) fn to_image(&self, p: Vector2<f64>) -> Vector2<f64> {
        let pose = self.plane.pose();
        self.intr
            .project(pose.r * Vector3::new(p.x, p.y, 0.0) + pose.t)
    }

    /// Whether P (Z towards the camera) is the plane frame mirrored: true
    /// when the plane frame's z axis points away from the camera, as a
    /// chessboard's does seen from the front.
    pub(super) fn mirrored(&self) -> bool {
        self.plane.pose().r[(2, 2)] > 0.0
    }

    /// Pixels per millimetre around an image point.
    pub(super) fn scale_at(&self, px: Vector2<f64>) -> f64 {
        let p = self.to_plane(px);
        (self.to_image(p + Vector2::new(1.0, 0.0)) - self.to_image(p)).norm()
    }
}

/// Where a point of the motion plane P (mm) lands in the distorted image,
/// through the calibration and a run's base pose (`track.json`'s
/// `base_angle_deg` and `base_origin_mm`). None without a motion plane.
pub fn project_p(
    cam: &CameraFile,
    base_angle_deg: f64,
    base_origin_mm: [f64; 2],
    p: Vector2<f64>,
) -> Option<Vector2<f64>> {
    let map = PlaneMap {
        intr: cam.intrinsics,
        plane: cam.plane.clone()?,
    };
    let base = Rigid::from_parts(
        base_angle_deg.to_radians(),
        map.mirrored(),
        Vector2::from(base_origin_mm),
    );
    Some(map.to_image(base.apply(p)))
}

/// The image-to-plane map of a calibration, checked against the frames'
/// size, and the marker sizes it predicts.
pub(super) fn geometry(
    cam: &Loaded<CameraFile>,
    video: &Origin,
    (width, height): (u32, u32),
    markers: &Markers,
) -> Result<(PlaneMap, Expected)> {
    let plane = cam.plane.clone().ok_or_else(|| {
        Error::camera(
            cam.path(),
            "this calibration has no motion plane (no reference board was found when calibrating)",
        )
    })?;
    if let Some(why) = cam.uncertainty.as_ref().and_then(|u| u.too_large()) {
        return Err(Error::camera(
            cam.path(),
            format!("{why}; calibrate again from more poses"),
        ));
    }
    if (width, height) != (cam.image_width, cam.image_height) {
        return Err(Error::camera(
            cam.path(),
            format!(
                "is a calibration for {}x{} images, but the frames of {} are {}x{}: a camera file of another camera or resolution",
                cam.image_width,
                cam.image_height,
                video,
                width,
                height
            ),
        ));
    }
    let map = PlaneMap {
        intr: cam.intrinsics,
        plane,
    };
    let scale = map.scale_at(Vector2::new(width as f64 / 2.0, height as f64 / 2.0));
    let expected = Expected {
        dot_radius: 0.5 * markers.top.dot_diameter_mm * scale,
        line_length: (Vector2::from(markers.top.line[0]) - Vector2::from(markers.top.line[1]))
            .norm()
            * scale,
        line_width: markers.top.line_width_mm * scale,
    };
    let dot = 2.0 * expected.dot_radius;
    if !(dot.is_finite() && dot >= 1.0 && dot <= width as f64 / 4.0) {
        return Err(Error::camera(
            cam.path(),
            format!(
                "its motion plane puts the rig's {} mm dots at {dot:.1} px across in {}x{} frames: \
                 the plane or the focal length is wrong (or this is another camera's file)",
                markers.top.dot_diameter_mm, width, height
            ),
        ));
    }
    Ok((map, expected))
}

/// A line blob's two ends in the board frame (mm): its measured centre and
/// direction, the layout's length, the direction's sign chosen to match
/// `line[0]` to `line[1]` under the rotation estimate `hint`.
pub(super) fn line_ends(
    line: &Blob,
    map: &PlaneMap,
    m: &PlateMarkers,
    hint: &Matrix2<f64>,
) -> [Vector2<f64>; 2] {
    let c = Vector2::new(line.x, line.y);
    let (s, co) = line.angle.sin_cos();
    let half = 0.25 * line.major;
    let a = map.to_plane(c - Vector2::new(co, s) * half);
    let b = map.to_plane(c + Vector2::new(co, s) * half);
    kinematics::line_ends(map.to_plane(c), (b - a).normalize(), m, hint)
}

/// A decoded grey frame read in place.
pub(super) fn gray(m: &opencv::core::Mat) -> Result<Gray<'_>> {
    if m.typ() != opencv::core::CV_8UC1 {
        return Err(Error::Internal(format!(
            "a frame of OpenCV type {} where a grey 8-bit one was expected",
            m.typ()
        )));
    }
    Ok(Gray {
        w: m.cols() as usize,
        h: m.rows() as usize,
        px: m.data_bytes().map_err(Error::cv("reading a frame"))?,
    })
}
