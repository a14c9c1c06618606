//! A run's figure: the angle over time with its cycles.

use super::{chart, legend, s, series, Figure};
use plotters::prelude::*;

/// The angle over time with the on-phases shaded by side, peaks and held
/// levels marked, the class in the title.
pub struct AngleFigure<'a> {
    pub t: &'a [f64],
    pub alpha: &'a [f64],
    pub cycles: &'a crate::cycles::Cycles,
    pub title: String,
}

impl Figure for AngleFigure<'_> {
    fn size(&self) -> (u32, u32) {
        (1100, 500)
    }

    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, plotters::coord::Shift>,
    ) -> std::result::Result<(), String> {
        let valid: Vec<(f64, f64)> = self
            .t
            .iter()
            .zip(self.alpha)
            .filter(|p| p.1.is_finite())
            .map(|(a, b)| (*a, *b))
            .collect();
        let (lo, hi) = valid
            .iter()
            .fold((-1.0f64, 1.0f64), |(l, h), p| (l.min(p.1), h.max(p.1)));
        let pad = 0.08 * (hi - lo);
        let (y0, y1) = (lo - pad, hi + pad);
        let tmax = self.t.last().copied().unwrap_or(1.0);
        let mut chart = chart(
            root,
            &self.title,
            18,
            0.0..tmax,
            y0..y1,
            "time (s)",
            "bending angle alpha (deg)",
        )?;
        let (left, right) = (series(0), series(1));
        for a in &self.cycles.segmentation.phases {
            let c = if a.side == crate::protocol::Side::Left {
                left
            } else {
                right
            };
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(a.t_on.max(0.0), y0), (a.t_off.min(tmax), y1)],
                    c.mix(0.15).filled(),
                )))
                .map_err(s)?;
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
                .draw_series(LineSeries::new(seg, BLACK.stroke_width(1)))
                .map_err(s)?;
        }
        for a in &self.cycles.activations {
            let c = if a.side == crate::protocol::Side::Left {
                left
            } else {
                right
            };
            chart
                .draw_series(std::iter::once(TriangleMarker::new(
                    (a.t_peak_s, a.peak_deg),
                    6,
                    c.filled(),
                )))
                .map_err(s)?;
            if a.held_deg.is_finite() {
                // Over the window it is measured in: the last second before
                // the next activation.
                let seg = &self.cycles.segmentation;
                let next = seg
                    .phases
                    .iter()
                    .map(|p| p.t_on)
                    .find(|&t| t > a.t_off_s)
                    .unwrap_or(a.t_off_s + seg.protocol.off_s)
                    .min(tmax);
                chart
                    .draw_series(std::iter::once(PathElement::new(
                        vec![(next - 1.0, a.held_deg), (next, a.held_deg)],
                        c.stroke_width(3),
                    )))
                    .map_err(s)?;
            }
        }
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(0.0, y0), (0.0, y0)],
                left.mix(0.3).filled(),
            )))
            .map_err(s)?
            .label("left roll on")
            .legend(move |(x, y)| {
                Rectangle::new([(x, y - 5), (x + 15, y + 5)], left.mix(0.3).filled())
            });
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(0.0, y0), (0.0, y0)],
                right.mix(0.3).filled(),
            )))
            .map_err(s)?
            .label("right roll on")
            .legend(move |(x, y)| {
                Rectangle::new([(x, y - 5), (x + 15, y + 5)], right.mix(0.3).filled())
            });
        legend(&mut chart)?;
        Ok(())
    }
}
