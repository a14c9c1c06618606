//! The human summary `tracker calibrate` prints.

use super::file::{CameraFile, ViewRms};
use super::Detections;
use crate::rig::Rig;
use nalgebra::Vector3;
use std::path::Path;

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
