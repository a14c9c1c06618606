//! The calibration's figure: each corner's residual over the image, with
//! the image cells the corners cover shaded.

use super::print::px;
use super::{
    drawn, legend_band, series, stroke, text, Figure, Key, Mark, Print, Width, LABEL_PT, LEGEND_PT,
    TICK_PT,
};
use crate::error::Result;
use plotters::prelude::*;
use plotters::style::text_anchor::HPos;

/// What the residuals figure shows.
pub struct Residuals<'a> {
    /// Each used corner's board (index into `boards`), image position and
    /// residual (px).
    pub corners: &'a [(usize, nalgebra::Vector2<f64>, nalgebra::Vector2<f64>)],
    pub boards: &'a [String],
    /// The image's size (px) and the calibration's RMS (px).
    pub size: (u32, u32),
    pub rms: f64,
    /// The coverage grid's cells (row by row), whether a corner lies in
    /// each, and the share covered.
    pub cells: &'a [bool],
    pub coverage: f64,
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

impl Residuals<'_> {
    /// The longest arrow's magnification (a twentieth of the image
    /// width) and the scale arrow's residual (a round value about half
    /// the largest), px.
    fn gain_and_key(&self) -> (f64, f64) {
        let max = self.corners.iter().map(|r| r.2.norm()).fold(1e-9, f64::max);
        let gain = (self.size.0 as f64 / 20.0 / max).max(1.0).round();
        let m = 0.5 * max;
        let p = 10f64.powf(m.log10().floor());
        (gain, (m / p).round().max(1.0) * p)
    }
}

/// Each corner's residual vector, magnified, over the image: a colour per
/// board, arrowheads, a scale arrow; the covered cells shaded; the worst
/// views named below.
impl Figure for Residuals<'_> {
    fn print(&self) -> Print {
        let (w, h) = (self.size.0 as f64, self.size.1.max(1) as f64);
        Print::new(Width::Page, 175.0 * 1.08 * h / w + 45.0)
    }

    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, plotters::coord::Shift>,
    ) -> Result<()> {
        let max = self.corners.iter().map(|r| r.2.norm()).fold(0.0, f64::max);
        let (gain, key_px) = self.gain_and_key();
        let mut keys: Vec<Key> = self
            .boards
            .iter()
            .enumerate()
            .map(|(i, n)| Key::new(format!("board '{n}'"), series(i), Mark::Line))
            .collect();
        keys.push(Key::new(
            format!("{key_px} px residual (arrows \u{D7}{gain})"),
            BLACK,
            Mark::Line,
        ));
        keys.push(Key::new(
            format!(
                "cell holding a corner ({:.0} % covered)",
                100.0 * self.coverage
            ),
            series(2),
            Mark::Band,
        ));
        let title = format!(
            "corner residuals over the image: RMS {:.3} px, largest {:.3} px",
            self.rms, max
        );
        let area = legend_band(root, &title, &keys)?;
        let note_h = px(1.6 * LEGEND_PT) as i32 * (self.worst.len() as i32 + 1);
        let (top, bottom) = area.split_vertically(area.dim_in_pixel().1 as i32 - note_h);
        draw_arrows(&top, self, gain, key_px)?;
        let mut lines = vec!["worst views:".to_string()];
        lines.extend(self.worst.iter().cloned());
        let row = px(1.6 * LEGEND_PT) as i32;
        for (k, l) in lines.iter().enumerate() {
            let y = row * k as i32 + row / 2;
            text::draw(&bottom, l, LEGEND_PT, (px(4.0) as i32, y), HPos::Left)?;
        }
        Ok(())
    }
}

/// The covered cells, then the arrows over the image, a colour per
/// board, with the scale arrow at the lower left.
fn draw_arrows<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    fig: &Residuals,
    gain: f64,
    key_px: f64,
) -> Result<()> {
    let (w, h) = (fig.size.0 as f64, fig.size.1 as f64);
    let mut chart = ChartBuilder::on(area)
        .margin(px(3.0) as i32)
        .x_label_area_size((px(TICK_PT) * 1.6 + px(LABEL_PT) * 1.5) as i32)
        .y_label_area_size((px(TICK_PT) * 3.0 + px(LABEL_PT) * 1.6) as i32)
        // A strip below the image for the scale arrow, clear of corners.
        .build_cartesian_2d(0.0..w, (1.08 * h)..0.0)
        .map_err(drawn)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc("x (px)")
        .y_desc("y (px)")
        .axis_desc_style(text::style(LABEL_PT))
        .label_style(text::style(TICK_PT))
        .x_label_formatter(&|v| text::tick(*v, 0))
        .y_label_formatter(&|v| text::tick(*v, 0))
        .draw()
        .map_err(drawn)?;
    let n = crate::calibration::COVERAGE_GRID;
    let (cw, ch) = (w / n as f64, h / n as f64);
    chart
        .draw_series(fig.cells.iter().enumerate().filter(|c| *c.1).map(|(k, _)| {
            let (i, j) = ((k % n) as f64, (k / n) as f64);
            Rectangle::new(
                [(i * cw, j * ch), ((i + 1.0) * cw, (j + 1.0) * ch)],
                series(2).mix(0.12).filled(),
            )
        }))
        .map_err(drawn)?;
    for (bi, _) in fig.boards.iter().enumerate() {
        let colour = series(bi);
        chart
            .draw_series(fig.corners.iter().filter(|r| r.0 == bi).map(|(_, p, r)| {
                PathElement::new(
                    arrow((p.x, p.y), (gain * r.x, gain * r.y)),
                    colour.stroke_width(stroke(0.4)),
                )
            }))
            .map_err(drawn)?;
    }
    let at = (0.04 * w, 1.04 * h);
    chart
        .draw_series(std::iter::once(PathElement::new(
            arrow(at, (gain * key_px, 0.0)),
            BLACK.stroke_width(stroke(0.8)),
        )))
        .map_err(drawn)?;
    // The scale arrow's own label: its residual and the magnification.
    chart
        .draw_series(std::iter::once(Text::new(
            format!(
                "{} px residual, drawn ×{}",
                text::number(key_px),
                text::number(gain)
            ),
            (at.0 + gain * key_px + 0.01 * w, at.1 - 0.012 * h),
            text::style(TICK_PT),
        )))
        .map_err(drawn)?;
    Ok(())
}
