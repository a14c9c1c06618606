//! The calibration's figure: each corner's residual.

use super::{font, plot_err};
use crate::error::{Error, Result};
use plotters::prelude::*;
use std::path::Path;

/// Each corner's residual vector, magnified, over the image (PNG).
/// `res` holds each corner's image position and residual (px), `size` the
/// image's, `rms` the calibration's.
pub fn residuals_figure(
    res: &[(nalgebra::Vector2<f64>, nalgebra::Vector2<f64>)],
    size: (u32, u32),
    rms: f64,
    path: &Path,
) -> Result<()> {
    font()?;
    let (w, h) = (size.0 as f64, size.1 as f64);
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
                        rms, max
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
