//! A run's figure: the angle over time with its cycles.

use super::print::px;
use super::{
    chart, dashed, drawn, legend_band, radius, series, stroke, Chart, Figure, Key, Mark, Print,
    Width, GREY, LINE_PT,
};
use crate::error::Result;
use crate::protocol::Side;
use plotters::prelude::*;

/// The model's levels drawn beside a run: magnitudes, signed per side.
pub struct ModelLevels {
    pub plateau_deg: f64,
    pub held_deg: f64,
}

/// The angle over time with every on-phase shaded by side; each
/// activation's peak (triangle), plateau (over its last 0.5 s on) and held
/// level (over the last second before the next activation) as the tables
/// name them; flagged frames as crosses along the bottom; the model's
/// quasi-static plateau and held angle as dashed levels; the class in the
/// title.
pub struct AngleFigure<'a> {
    pub t: &'a [f64],
    pub alpha: &'a [f64],
    pub cycles: &'a crate::cycles::Cycles,
    pub model: Option<ModelLevels>,
    pub title: String,
}

/// The window a plateau is measured in (see `cycles`).
const PLATEAU_WINDOW_S: f64 = 0.5;
/// A plateau's and a held level's bar width (pt).
const LEVEL_PT: f64 = 1.6;
/// The window a held level is measured in.
const HELD_WINDOW_S: f64 = 1.0;

fn side_colour(side: Side) -> RGBColor {
    match side {
        Side::Left => series(0),
        Side::Right => series(1),
    }
}

impl AngleFigure<'_> {
    fn keys(&self, flagged: bool) -> Vec<Key> {
        let mut keys = vec![
            Key::new("left roll on", series(0), Mark::Band),
            Key::new("right roll on", series(1), Mark::Band),
            Key::new("angle", BLACK, Mark::Line),
            Key::new("peak", GREY, Mark::Triangle),
            Key::new("plateau (last 0.5 s on)", GREY, Mark::Line),
            Key::new("held (last 1 s off)", GREY, Mark::Dotted),
        ];
        if flagged {
            keys.push(Key::new("flagged frame", RED, Mark::Cross));
        }
        if self.model.is_some() {
            keys.push(Key::new("model plateau / held", GREY, Mark::Dashed));
        }
        keys
    }

    fn levels<DB: DrawingBackend>(&self, chart: &mut Chart<'_, DB>, tmax: f64) -> Result<()> {
        let seg = &self.cycles.segmentation;
        for a in &self.cycles.activations {
            let c = side_colour(a.side);
            chart
                .draw_series(std::iter::once(TriangleMarker::new(
                    (a.t_peak_s, a.peak_deg),
                    radius(2.0),
                    c.filled(),
                )))
                .map_err(drawn)?;
            // The plateau a solid bar, the held level a dotted one.
            let mut level = |t0: f64, t1: f64, y: f64, dotted: bool| {
                let style = c.stroke_width(stroke(LEVEL_PT));
                let ends = [(t0, y), (t1, y)];
                let d = px(LEVEL_PT) as u32;
                if dotted {
                    chart
                        .draw_series(DashedLineSeries::new(ends, d, d, style))
                        .map(|_| ())
                } else {
                    chart.draw_series(LineSeries::new(ends, style)).map(|_| ())
                }
                .map_err(drawn)
            };
            level(
                a.t_off_s - PLATEAU_WINDOW_S,
                a.t_off_s,
                a.plateau_deg,
                false,
            )?;
            if a.held_deg.is_finite() {
                let next = seg
                    .phases
                    .iter()
                    .map(|p| p.t_on)
                    .find(|&t| t > a.t_off_s)
                    .unwrap_or(a.t_off_s + seg.protocol.off_s)
                    .min(tmax);
                level(next - HELD_WINDOW_S, next, a.held_deg, true)?;
            }
        }
        if let Some(m) = &self.model {
            for side in [Side::Left, Side::Right] {
                for y in [m.plateau_deg, m.held_deg] {
                    if y.is_finite() && y.abs() > 1e-9 {
                        dashed(chart, (0.0, tmax), side.sign() * y, side_colour(side))?;
                    }
                }
            }
            if m.held_deg.abs() <= 1e-9 {
                dashed(chart, (0.0, tmax), 0.0, GREY)?;
            }
        }
        Ok(())
    }
}

impl Figure for AngleFigure<'_> {
    fn print(&self) -> Print {
        Print::new(Width::Page, 80.0)
    }

    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, plotters::coord::Shift>,
    ) -> Result<()> {
        let flagged: Vec<f64> = self
            .t
            .iter()
            .zip(self.alpha)
            .filter(|p| !p.1.is_finite())
            .map(|p| *p.0)
            .collect();
        let model_max = self
            .model
            .as_ref()
            .map(|m| m.plateau_deg.abs().max(m.held_deg.abs()))
            .filter(|x| x.is_finite())
            .unwrap_or(0.0);
        let (lo, hi) = self.alpha.iter().filter(|a| a.is_finite()).fold(
            ((-1.0f64).min(-model_max), 1.0f64.max(model_max)),
            |(l, h), a| (l.min(*a), h.max(*a)),
        );
        let pad = 0.08 * (hi - lo);
        let (y0, y1) = (lo - pad, hi + pad);
        let tmax = self.t.last().copied().unwrap_or(1.0);
        let area = legend_band(root, &self.title, &self.keys(!flagged.is_empty()))?;
        let mut chart = chart(&area, 0.0..tmax, y0..y1, "time (s)", "bending angle α (°)")?;
        for a in &self.cycles.segmentation.phases {
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(a.t_on.max(0.0), y0), (a.t_off.min(tmax), y1)],
                    side_colour(a.side).mix(0.15).filled(),
                )))
                .map_err(drawn)?;
        }
        // The angle, broken where frames are flagged.
        let mut segs: Vec<Vec<(f64, f64)>> = vec![Vec::new()];
        for (t, a) in self.t.iter().zip(self.alpha) {
            if a.is_finite() {
                segs.last_mut().expect("one").push((*t, *a));
            } else if !segs.last().expect("one").is_empty() {
                segs.push(Vec::new());
            }
        }
        for seg in segs {
            chart
                .draw_series(LineSeries::new(
                    seg,
                    BLACK.stroke_width(stroke(0.6 * LINE_PT)),
                ))
                .map_err(drawn)?;
        }
        let mark_y = y0 + 0.03 * (y1 - y0);
        chart
            .draw_series(
                flagged
                    .iter()
                    .map(|&t| Cross::new((t, mark_y), radius(1.6), RED.stroke_width(stroke(0.5)))),
            )
            .map_err(drawn)?;
        self.levels(&mut chart, tmax)
    }
}
