//! The calibration's figure: each corner's residual.

use super::{drawn, font, plot_err};
use crate::error::{Error, Result};
use plotters::prelude::*;
use std::path::Path;

/// What the residuals figure shows.
pub struct Residuals<'a> {
    /// Each used corner's board (index into `boards`), image position and
    /// residual (px).
    pub corners: &'a [(usize, nalgebra::Vector2<f64>, nalgebra::Vector2<f64>)],
    pub boards: &'a [String],
    /// The image's size (px) and the calibration's RMS (px).
    pub size: (u32, u32),
    pub rms: f64,
    /// The worst views, as the summary names them.
    pub worst: &'a [String],
}

/// A residual's arrow from `from` along `d`: the shaft, then a head of two
/// short strokes.
fn arrow(from: (f64, f64), d: (f64, f64)) -> Vec<(f64, f64)> {
    let tip = (from.0 + d.0, from.1 + d.1);
    let len = (d.0 * d.0 + d.1 * d.1).sqrt().max(1e-9);
    let (ux, uy) = (d.0 / len, d.1 / len);
    let hl = (0.3 * len).min(6.0);
    let (c, s) = (0.9f64.cos(), 0.9f64.sin());
    let back = |sg: f64| {
        (
            tip.0 - hl * (ux * c - sg * uy * s),
            tip.1 - hl * (uy * c + sg * ux * s),
        )
    };
    vec![from, tip, back(1.0), tip, back(-1.0)]
}

/// Each corner's residual vector, magnified, over the image (PNG): a
/// colour per board, arrowheads, a scale arrow, the worst views named.
pub fn residuals_figure(fig: &Residuals, path: &Path) -> Result<()> {
    font()?;
    let (w, h) = (fig.size.0 as f64, fig.size.1 as f64);
    let max = fig.corners.iter().map(|r| r.2.norm()).fold(1e-9, f64::max);
    let extra = 30 * (fig.worst.len() as u32 + 1);
    crate::io::write_atomic(path, |tmp| {
        let tmp_png = tmp.with_extension("png");
        {
            let root = BitMapBackend::new(&tmp_png, (1000, (1000.0 * h / w) as u32 + 60 + extra))
                .into_drawing_area();
            let e = plot_err(path);
            root.fill(&WHITE).map_err(|x| e(drawn(x)))?;
            let (top, bottom) = root.split_vertically((1000.0 * h / w) as u32 + 60);
            draw_arrows(&top, fig, max).map_err(&e)?;
            let style = ("sans-serif", 16).into_font();
            let mut lines = vec!["worst views:".to_string()];
            lines.extend(fig.worst.iter().cloned());
            for (k, l) in lines.iter().enumerate() {
                bottom
                    .draw_text(l, &style.clone().into(), (20, 5 + 28 * k as i32))
                    .map_err(|x| e(drawn(x)))?;
            }
            root.present().map_err(|x| e(drawn(x)))?;
        }
        std::fs::rename(&tmp_png, tmp).map_err(|x| Error::io(path, x))
    })
}

/// The arrows over the image, a colour per board, with the scale arrow
/// (a round residual about half the largest) at the lower left.
fn draw_arrows<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    fig: &Residuals,
    max: f64,
) -> Result<()> {
    let (w, h) = (fig.size.0 as f64, fig.size.1 as f64);
    // Longest arrow a twentieth of the image width.
    let gain = (w / 20.0 / max).max(1.0).round();
    let key_px = {
        let m = 0.5 * max;
        let p = 10f64.powf(m.log10().floor());
        (m / p).round().max(1.0) * p
    };
    let mut chart = ChartBuilder::on(area)
        .caption(
            format!(
                "corner residuals x{gain} (RMS {:.3} px, largest {:.3} px)",
                fig.rms, max
            ),
            ("sans-serif", 20),
        )
        .margin(10)
        .x_label_area_size(30)
        .y_label_area_size(45)
        .build_cartesian_2d(0.0..w, h..0.0)
        .map_err(drawn)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc("x (px)")
        .y_desc("y (px)")
        .draw()
        .map_err(drawn)?;
    for (bi, name) in fig.boards.iter().enumerate() {
        let colour = super::series(bi);
        chart
            .draw_series(fig.corners.iter().filter(|r| r.0 == bi).map(|(_, p, r)| {
                PathElement::new(
                    arrow((p.x, p.y), (gain * r.x, gain * r.y)),
                    colour.stroke_width(1),
                )
            }))
            .map_err(drawn)?
            .label(format!("board '{name}'"))
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 16, y)], colour.stroke_width(2))
            });
    }
    let at = (0.04 * w, 0.95 * h);
    chart
        .draw_series(std::iter::once(PathElement::new(
            arrow(at, (gain * key_px, 0.0)),
            BLACK.stroke_width(2),
        )))
        .map_err(drawn)?
        .label(format!("{key_px} px residual (arrow at x{gain})"))
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], BLACK.stroke_width(2)));
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(drawn)
}
