//! The physics model's figures: one design's sweep, and a grid's angles against c.

use super::{chart, legend, s, series, Figure};
use plotters::prelude::*;

/// The model's angle against voltage over the up and down sweep.
pub struct SweepFigure<'a>(pub &'a crate::model::Prediction);

impl Figure for SweepFigure<'_> {
    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, plotters::coord::Shift>,
    ) -> std::result::Result<(), String> {
        let p = self.0;
        let all = p.up.iter().chain(&p.down);
        let (lo, hi) = all.clone().fold((0.0f64, 0.0f64), |(l, h), q| {
            (l.min(q.alpha_deg), h.max(q.alpha_deg))
        });
        let vmax = p.up.iter().map(|q| q.v).fold(1.0, f64::max);
        let title = format!(
            "{}: model, left roll actuated ({}, peak {:.1} deg, held {:.1} deg)",
            p.params.name(),
            p.class.as_str(),
            p.peak_deg,
            p.held_deg
        );
        let mut chart = chart(
            root,
            title,
            18,
            0.0..vmax,
            (lo - 2.0)..(hi + 2.0),
            "voltage on the left roll (V)",
            "bending angle alpha (deg)",
        )?;
        chart
            .draw_series(LineSeries::new(
                p.up.iter().map(|q| (q.v, q.alpha_deg)),
                BLUE.stroke_width(2),
            ))
            .map_err(s)?
            .label("voltage up")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLUE.stroke_width(2)));
        chart
            .draw_series(LineSeries::new(
                p.down.iter().map(|q| (q.v, q.alpha_deg)),
                RED.stroke_width(2),
            ))
            .map_err(s)?
            .label("voltage down")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RED.stroke_width(2)));
        if let Some(v) = p.snap_v {
            chart
                .draw_series(std::iter::once(PathElement::new(
                    vec![(v, lo - 2.0), (v, hi + 2.0)],
                    BLACK.mix(0.4),
                )))
                .map_err(s)?
                .label(format!("snap at {v:.0} V"))
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK.mix(0.4)));
        }
        legend(&mut chart)?;
        Ok(())
    }
}

/// Predicted peak angle against c, one line per (a, t_B).
pub struct GridFigure<'a>(pub &'a [crate::model::Prediction]);

impl Figure for GridFigure<'_> {
    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, plotters::coord::Shift>,
    ) -> std::result::Result<(), String> {
        let preds = self.0;
        let (cmin, cmax) = if preds.is_empty() {
            // No design was solved: an empty chart over RIG.md's range.
            (18.0, 30.0)
        } else {
            preds.iter().fold((f64::MAX, f64::MIN), |(l, h), p| {
                (l.min(p.params.c_mm), h.max(p.params.c_mm))
            })
        };
        let pmax = preds.iter().map(|p| p.peak_deg.abs()).fold(1.0, f64::max);
        let mut chart = chart(
            root,
            "model: peak bending angle against c",
            18,
            (cmin - 1.0)..(cmax + 1.0),
            0.0..(pmax * 1.1),
            "c (mm)",
            "peak angle (deg)",
        )?;
        let mut keys: Vec<(i64, i64)> = preds
            .iter()
            .map(|p| {
                (
                    (p.params.a_mm * 100.0) as i64,
                    (p.params.t_mm * 100.0) as i64,
                )
            })
            .collect();
        keys.sort();
        keys.dedup();
        for (k, (a, t)) in keys.iter().enumerate() {
            let mut pts: Vec<(f64, f64)> = preds
                .iter()
                .filter(|p| {
                    (p.params.a_mm * 100.0) as i64 == *a && (p.params.t_mm * 100.0) as i64 == *t
                })
                .map(|p| (p.params.c_mm, p.peak_deg.abs()))
                .collect();
            pts.sort_by(|x, y| x.0.total_cmp(&y.0));
            let colour = series(k);
            chart
                .draw_series(LineSeries::new(pts.clone(), colour.stroke_width(2)))
                .map_err(s)?
                .label(format!(
                    "a = {} mm, t_B = {:.2} mm",
                    a / 100,
                    *t as f64 / 100.0
                ))
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
                });
            chart
                .draw_series(pts.iter().map(|&q| Circle::new(q, 3, colour.filled())))
                .map_err(s)?;
        }
        legend(&mut chart)?;
        Ok(())
    }
}

/// One design's outputs in `out`: `<run>_sweep.png/.svg` and `<run>.json`.
pub fn write_design(out: &std::path::Path, pr: &crate::model::Prediction) -> crate::Result<()> {
    let name = pr.params.name();
    super::write_figure(&out.join(format!("{name}_sweep")), &SweepFigure(pr))?;
    crate::io::write_json(&out.join(format!("{name}.json")), pr)
}

/// A grid's outputs in `out`: `predictions.parquet/.csv` and
/// `predictions.png/.svg`.
pub fn write_grid(
    out: &std::path::Path,
    p: &crate::model::ModelParams,
    preset: crate::model::Preset,
    designs: &[crate::params::RunParams],
    preds: &[Result<crate::model::Prediction, crate::model::ModelError>],
) -> crate::Result<()> {
    let mut df = crate::model::predictions_table(p, preset, designs, preds);
    crate::io::write_table(&mut df, out, "predictions")?;
    let ok: Vec<crate::model::Prediction> = preds
        .iter()
        .filter_map(|r| r.as_ref().ok().cloned())
        .collect();
    super::write_figure(&out.join("predictions"), &GridFigure(&ok))
}
