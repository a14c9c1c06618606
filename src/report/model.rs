//! The physics model's figures: one design's sweep, and a grid's angles against c.

use super::print::px;
use super::{
    chart, drawn, legend_band, radius, series, stroke, text, Figure, Key, Mark, Print, Width,
    DOT_PT, GREY, LINE_PT,
};
use crate::error::Result;
use plotters::prelude::*;

/// The model's angle against voltage over the up and down sweep.
pub struct SweepFigure<'a>(pub &'a crate::model::Prediction);

impl Figure for SweepFigure<'_> {
    fn print(&self) -> Print {
        Print::new(Width::Column, 80.0)
    }

    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, plotters::coord::Shift>,
    ) -> Result<()> {
        let p = self.0;
        let all = p.up.iter().chain(&p.down);
        let (lo, hi) = all.clone().fold((0.0f64, 0.0f64), |(l, h), q| {
            (l.min(q.alpha_deg), h.max(q.alpha_deg))
        });
        let vmax = p.up.iter().map(|q| q.v).fold(1.0, f64::max);
        let title = format!(
            "{}: model, left roll actuated ({}, peak {}°, held {}°)",
            p.params.name(),
            p.class.as_str(),
            text::tick(p.peak_deg, 1),
            text::tick(p.held_deg, 1)
        );
        let (up, down) = (series(0), series(1));
        let mut keys = vec![
            Key::new("voltage up (wide)", up, Mark::Line),
            Key::new("voltage down (dashed, over it)", down, Mark::Dashed),
        ];
        if let Some(v) = p.snap_v {
            keys.push(Key::new(format!("snap at {v:.0} V"), GREY, Mark::Line));
        }
        let area = legend_band(root, &title, &keys)?;
        let mut chart = chart(
            &area,
            0.0..vmax,
            (lo - 2.0)..(hi + 2.0),
            "voltage on the left roll (V)",
            "bending angle α (°)",
        )?;
        // Where the branches coincide (below the snap, and everywhere on a
        // mono-stable design) the wide light "up" shows under the dashed
        // "down".
        chart
            .draw_series(LineSeries::new(
                p.up.iter().map(|q| (q.v, q.alpha_deg)),
                up.mix(0.55).stroke_width(stroke(3.0 * LINE_PT)),
            ))
            .map_err(drawn)?;
        chart
            .draw_series(DashedLineSeries::new(
                p.down.iter().map(|q| (q.v, q.alpha_deg)),
                px(4.0) as u32,
                px(2.5) as u32,
                down.stroke_width(stroke(LINE_PT)),
            ))
            .map_err(drawn)?;
        if let Some(v) = p.snap_v {
            chart
                .draw_series(std::iter::once(PathElement::new(
                    vec![(v, lo - 2.0), (v, hi + 2.0)],
                    GREY.stroke_width(stroke(0.5)),
                )))
                .map_err(drawn)?;
        }
        Ok(())
    }
}

/// Predicted peak angle against c, one line per (a, t_B).
pub struct GridFigure<'a>(pub &'a [crate::model::Prediction]);

impl Figure for GridFigure<'_> {
    fn print(&self) -> Print {
        Print::new(Width::Column, 90.0)
    }

    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, plotters::coord::Shift>,
    ) -> Result<()> {
        let preds = self.0;
        let (cmin, cmax) = if preds.is_empty() {
            // No design was solved: an empty chart over the rig's range.
            (18.0, 30.0)
        } else {
            preds.iter().fold((f64::MAX, f64::MIN), |(l, h), p| {
                (l.min(p.params.c_mm), h.max(p.params.c_mm))
            })
        };
        let pmax = preds.iter().map(|p| p.peak_deg.abs()).fold(1.0, f64::max);
        // A colour per t_B, a line style per a (solid, then dashed), as in
        // the paper's figure 14.
        let key = |x: f64| (x * 100.0).round() as i64;
        let sorted = |f: fn(&crate::model::Prediction) -> f64| {
            let mut v: Vec<i64> = preds.iter().map(|p| key(f(p))).collect();
            v.sort();
            v.dedup();
            v
        };
        let ts = sorted(|p| p.params.t_mm);
        let as_ = sorted(|p| p.params.a_mm);
        let legend = grid_keys(&ts, &as_);
        let area = legend_band(root, "model: peak bending angle against c", &legend)?;
        let mut chart = chart(
            &area,
            (cmin - 1.0)..(cmax + 1.0),
            0.0..(pmax * 1.1),
            "c (mm)",
            "peak bending angle α (°)",
        )?;
        for (ti, t) in ts.iter().enumerate() {
            for (ai, a) in as_.iter().enumerate() {
                let mut pts: Vec<(f64, f64)> = preds
                    .iter()
                    .filter(|p| key(p.params.a_mm) == *a && key(p.params.t_mm) == *t)
                    .map(|p| (p.params.c_mm, p.peak_deg.abs()))
                    .collect();
                pts.sort_by(|x, y| x.0.total_cmp(&y.0));
                let colour = series(ti);
                if ai % 2 == 0 {
                    chart
                        .draw_series(LineSeries::new(
                            pts.clone(),
                            colour.stroke_width(stroke(LINE_PT)),
                        ))
                        .map_err(drawn)?;
                } else {
                    chart
                        .draw_series(DashedLineSeries::new(
                            pts.clone(),
                            px(4.0) as u32,
                            px(2.5) as u32,
                            colour.stroke_width(stroke(LINE_PT)),
                        ))
                        .map_err(drawn)?;
                }
                chart
                    .draw_series(
                        pts.iter()
                            .map(|&q| Circle::new(q, radius(0.7 * DOT_PT), colour.filled())),
                    )
                    .map_err(drawn)?;
            }
        }
        Ok(())
    }
}

/// The grid figure's legend: a colour per t_B, a line style per a (keys
/// in hundredths of a millimetre).
fn grid_keys(ts: &[i64], as_: &[i64]) -> Vec<Key> {
    let mut legend: Vec<Key> = ts
        .iter()
        .enumerate()
        .map(|(k, t)| {
            Key::new(
                format!("t_{{B}} = {:.2} mm", *t as f64 / 100.0),
                series(k),
                Mark::Line,
            )
        })
        .collect();
    legend.extend(as_.iter().enumerate().map(|(k, a)| {
        let mark = if k % 2 == 0 { Mark::Line } else { Mark::Dashed };
        Key::new(
            format!("a = {} mm", text::number(*a as f64 / 100.0)),
            GREY,
            mark,
        )
    }));
    legend
}

/// One design's outputs in `out`: `<run>_sweep.{png,svg,pdf}` and `<run>.json`,
/// all or none.
pub fn write_design(out: &std::path::Path, pr: &crate::model::Prediction) -> crate::Result<()> {
    let name = pr.params.name();
    let held = crate::io::FolderLock::shared(out)?;
    let staged = crate::io::StagedFiles::new(&held, &name)?;
    let dir = staged.path();
    super::write_figure(&dir.join(format!("{name}_sweep")), &SweepFigure(pr))?;
    crate::io::write_json(&dir.join(format!("{name}.json")), pr)?;
    staged.commit()
}

/// A grid's outputs in `out`: `predictions.parquet/.csv` and
/// `predictions.{png,svg,pdf}`, all or none.
pub fn write_grid(
    out: &std::path::Path,
    p: &crate::model::ModelParams,
    preset: crate::model::Preset,
    designs: &[crate::params::RunParams],
    preds: &[Result<crate::model::Prediction, crate::model::ModelError>],
) -> crate::Result<()> {
    let held = crate::io::FolderLock::shared(out)?;
    let staged = crate::io::StagedFiles::new(&held, "predictions")?;
    let mut df = crate::model::predictions_table(p, preset, designs, preds);
    crate::io::write_table(&mut df, staged.path(), "predictions")?;
    let ok: Vec<crate::model::Prediction> = preds
        .iter()
        .filter_map(|r| r.as_ref().ok().cloned())
        .collect();
    super::write_figure(&staged.path().join("predictions"), &GridFigure(&ok))?;
    staged.commit()
}
