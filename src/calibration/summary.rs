//! The human summary `tracker calibrate` prints.

use super::file::{CameraFile, ViewRms};
use super::Detections;
use crate::rig::Rig;
use nalgebra::Vector3;
use std::path::Path;

/// The human summary `tracker calibrate` prints: the frames and their
/// boards, the lens with its uncertainty, the residuals, the motion plane,
/// the warnings.
pub fn summary(cam: &CameraFile, det: &Detections, rig: &Rig) -> String {
    let mut s = frames(det, rig);
    s += &lens(cam);
    s += &residuals(cam);
    s += &plane(cam, rig);
    for w in &cam.warnings {
        s += &format!("warning: {w}\n");
    }
    s
}

/// A path's file name, for the listing.
fn file_name(path: &str) -> String {
    Path::new(path)
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| path.to_string())
}

/// The frames and the boards found in each.
fn frames(det: &Detections, rig: &Rig) -> String {
    let mut s = format!(
        "frames: {} ({}x{})\n",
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
        s += &format!(
            "  {}: {} board(s) {}\n",
            file_name(&f.source),
            names.len(),
            names.join(", ")
        );
    }
    s
}

/// The lens model and its parameters, each with its standard deviation.
fn lens(cam: &CameraFile) -> String {
    let i = &cam.intrinsics;
    let sd = cam.std_devs.clone().unwrap_or_default();
    // A standard deviation, to the precision its value is printed at; a
    // parameter the model holds has none.
    let pm = |k: usize, digits: usize| match sd.get(k) {
        Some(v) if *v > 0.0 => format!(" +- {v:.digits$}"),
        Some(_) => " (fixed)".to_string(),
        None => String::new(),
    };
    let mut s = format!(
        "lens model: {} ({} distinct board poses)\n",
        cam.model, cam.distinct_poses
    );
    s += &format!(
        "  fx {:.2}{}  fy {:.2}{}  cx {:.2}{}  cy {:.2}{} px\n",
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
    s + &format!("  {}\n", dist.join("  "))
}

/// The reprojection error overall, per board, and the worst three views.
fn residuals(cam: &CameraFile) -> String {
    let mut s = format!(
        "RMS reprojection error: {:.3} px overall\n",
        cam.avg_reprojection_error
    );
    for (b, r) in &cam.board_rms {
        s += &format!("  board {b}: {r:.3} px\n");
    }
    if cam.coverage.is_finite() {
        let n = super::COVERAGE_GRID;
        s += &format!(
            "  the corners cover {:.0} % of the image ({n}x{n} cells with a corner)\n",
            100.0 * cam.coverage
        );
    }
    let mut worst: Vec<&ViewRms> = cam.views.iter().collect();
    worst.sort_by(|a, b| b.rms_px.total_cmp(&a.rms_px));
    for v in worst.iter().take(3) {
        let name = Path::new(&v.frame)
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        s += &format!(
            "  worst: {name} {} {:.3} px{}\n",
            v.board,
            v.rms_px,
            if v.used { "" } else { " (dropped)" }
        );
    }
    s
}

/// The motion plane and its uncertainty, or why it is not fixed.
fn plane(cam: &CameraFile, rig: &Rig) -> String {
    match (&cam.plane, &cam.uncertainty) {
        (Some(p), u) => {
            let mut s = format!(
                "motion plane: from board '{}' (offset {} mm), {:.0} mm from the camera, corner RMS {:.3} px\n",
                p.board,
                p.offset_mm,
                Vector3::from(p.tvec).norm(),
                p.rms_px
            );
            match u {
                Some(u) => s += &format!(
                    "  from the intrinsics' uncertainty: plane map +- {:.3} mm, bending angle +- {:.3} deg (1 sigma)\n",
                    u.plane_mm, u.angle_deg
                ),
                None => s += "  uncertainty: - (the intrinsics have no covariance: a lens file without covariance_intrinsics, or a fit that could not state one)\n",
            }
            s
        }
        (None, _) if rig.reference().is_none() => {
            "motion plane: not fixed (the rig file has no reference board: a lens-only set)\n"
                .into()
        }
        (None, _) => "motion plane: not fixed (the reference board was not found)\n".into(),
    }
}
