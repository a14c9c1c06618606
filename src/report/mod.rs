//! Figures (PNG and SVG, plotters) and reports. Text is drawn with the
//! DejaVu Sans font that `scripts/setup.sh` installs.

use crate::calibration::{self, CameraFile, Detections};
use crate::error::{Error, Result};
use crate::rig::Rig;
use plotters::prelude::*;
use std::path::Path;
use std::sync::OnceLock;

const FONT_PATHS: [&str; 2] = [
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
];

/// Registers the figure font once; an error says how to install it.
fn font() -> Result<()> {
    static FONT: OnceLock<std::result::Result<(), String>> = OnceLock::new();
    FONT.get_or_init(|| {
        let bytes = FONT_PATHS
            .iter()
            .find_map(|p| std::fs::read(p).ok())
            .ok_or_else(|| {
                format!(
                    "no figure font at {}: run scripts/setup.sh (fonts-dejavu-core)",
                    FONT_PATHS[0]
                )
            })?;
        plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            Box::leak(bytes.into_boxed_slice()),
        )
        .map_err(|_| "the figure font does not load".to_string())
    })
    .clone()
    .map_err(Error::BadValue)
}

fn plot_err(path: &Path) -> impl Fn(String) -> Error + '_ {
    move |e| Error::bad_file(path, format!("drawing the figure: {e}"))
}

/// Each corner's residual vector, magnified, over the image (PNG).
pub fn residuals_figure(cam: &CameraFile, det: &Detections, rig: &Rig, path: &Path) -> Result<()> {
    font()?;
    let res = calibration::residuals(cam, det, rig)?;
    let (w, h) = (cam.image_width as f64, cam.image_height as f64);
    let max = res.iter().map(|r| r.1.norm()).fold(1e-9, f64::max);
    // Longest arrow a twentieth of the image width.
    let gain = (w / 20.0 / max).max(1.0).round();
    crate::io::write_atomic(path, |tmp| {
        let tmp_png = tmp.with_extension("png");
        {
            let root = BitMapBackend::new(&tmp_png, (1000, (1000.0 * h / w) as u32 + 60))
                .into_drawing_area();
            let e = plot_err(path);
            root.fill(&WHITE).map_err(|x| e(x.to_string()))?;
            let mut chart = ChartBuilder::on(&root)
                .caption(
                    format!(
                        "corner residuals x{gain} (RMS {:.3} px, largest {:.3} px)",
                        cam.avg_reprojection_error, max
                    ),
                    ("sans-serif", 20),
                )
                .margin(10)
                .x_label_area_size(30)
                .y_label_area_size(45)
                .build_cartesian_2d(0.0..w, h..0.0)
                .map_err(|x| e(x.to_string()))?;
            chart
                .configure_mesh()
                .disable_mesh()
                .x_desc("x (px)")
                .y_desc("y (px)")
                .draw()
                .map_err(|x| e(x.to_string()))?;
            chart
                .draw_series(res.iter().map(|(p, r)| {
                    PathElement::new(
                        vec![(p.x, p.y), (p.x + gain * r.x, p.y + gain * r.y)],
                        RED.stroke_width(1),
                    )
                }))
                .map_err(|x| e(x.to_string()))?;
            chart
                .draw_series(
                    res.iter()
                        .map(|(p, _)| Circle::new((p.x, p.y), 1, BLUE.filled())),
                )
                .map_err(|x| e(x.to_string()))?;
            root.present().map_err(|x| e(x.to_string()))?;
        }
        std::fs::rename(&tmp_png, tmp).map_err(|x| Error::io(path, x))
    })
}
