//! The self-sensing figure: each run's angle from its capacitances alone
//! (by the map fitted without it) against the tracked angle, and the
//! difference over time, by class.

use super::{
    captioned, chart, class_colour, drawn, legend_band, radius, stroke, Figure, Key, Mark, Print,
    Width, GREY, LINE_PT,
};
use crate::error::Result;
use crate::protocol::Stability;
use crate::selfsense::Calibration;
use plotters::prelude::*;

/// A campaign's held-out self-sensing check.
pub struct SelfsenseFigure<'a>(pub &'a Calibration);

impl SelfsenseFigure<'_> {
    /// Every held-out frame: class, time, tracked angle, predicted angle.
    fn points(&self) -> Vec<(Stability, f64, f64, f64)> {
        self.0
            .runs
            .iter()
            .flat_map(|r| {
                r.check
                    .frames
                    .iter()
                    .filter(|f| f.physical_deg.is_finite())
                    .map(move |f| (r.class, f.t_s, f.alpha_deg, f.physical_deg))
            })
            .collect()
    }
}

impl Figure for SelfsenseFigure<'_> {
    fn print(&self) -> Print {
        Print::new(Width::Page, 80.0)
    }

    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, plotters::coord::Shift>,
    ) -> Result<()> {
        let points = self.points();
        // In the order of their names, as the legend has always listed them.
        let mut classes: Vec<Stability> = points.iter().map(|p| p.0).collect();
        classes.sort_by_key(|c| c.as_str());
        classes.dedup();
        let mut keys: Vec<Key> = classes
            .iter()
            .map(|c| Key::new(c.as_str(), class_colour(*c), Mark::Dot))
            .collect();
        keys.push(Key::new("equal", GREY, Mark::Line));
        let area = legend_band(
            root,
            "Angle from the rolls' capacitances alone (each run by a map fitted without it)",
            &keys,
        )?;
        let (w, _) = area.dim_in_pixel();
        let (left, right) = area.split_horizontally(w / 2);
        let (a0, a1) = points
            .iter()
            .flat_map(|p| [p.2, p.3])
            .fold((-1.0f64, 1.0f64), |(a, b), x| (a.min(x), b.max(x)));
        let pad = 0.05 * (a1 - a0);
        let range = (a0 - pad)..(a1 + pad);
        let left = captioned(&left, "predicted against tracked")?;
        let mut c = chart(
            &left,
            range.clone(),
            range.clone(),
            "tracked angle α (°)",
            "angle from capacitance (°)",
        )?;
        c.draw_series(LineSeries::new(
            [(range.start, range.start), (range.end, range.end)],
            GREY.stroke_width(stroke(LINE_PT)),
        ))
        .map_err(drawn)?;
        for class in &classes {
            c.draw_series(
                points
                    .iter()
                    .filter(|p| p.0 == *class)
                    .map(|p| Circle::new((p.2, p.3), radius(0.5), class_colour(*class).filled())),
            )
            .map_err(drawn)?;
        }
        let right = captioned(&right, "difference over each run")?;
        let t1 = points.iter().map(|p| p.1).fold(1.0f64, f64::max);
        let d = points
            .iter()
            .map(|p| (p.3 - p.2).abs())
            .fold(0.01f64, f64::max)
            * 1.1;
        let mut c = chart(
            &right,
            0.0..t1,
            -d..d,
            "time in the run (s)",
            "from capacitance − tracked (°)",
        )?;
        c.draw_series(LineSeries::new(
            [(0.0, 0.0), (t1, 0.0)],
            GREY.stroke_width(stroke(LINE_PT)),
        ))
        .map_err(drawn)?;
        for class in &classes {
            c.draw_series(points.iter().filter(|p| p.0 == *class).map(|p| {
                Circle::new((p.1, p.3 - p.2), radius(0.5), class_colour(*class).filled())
            }))
            .map_err(drawn)?;
        }
        Ok(())
    }
}
