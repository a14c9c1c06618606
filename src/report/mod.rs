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

/// A figure that can be drawn on any plotters backend.
pub trait Figure {
    fn size(&self) -> (u32, u32) {
        (900, 560)
    }
    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, plotters::coord::Shift>,
    ) -> std::result::Result<(), String>;
}

/// Draws a figure twice, as `<stem>.png` and `<stem>.svg`, each written
/// atomically.
pub fn write_figure(stem: &Path, fig: &impl Figure) -> Result<()> {
    font()?;
    let size = fig.size();
    let png = stem.with_extension("png");
    crate::io::write_atomic(&png, |tmp| {
        let tmp_png = tmp.with_extension("png");
        {
            let root = BitMapBackend::new(&tmp_png, size).into_drawing_area();
            root.fill(&WHITE)
                .map_err(|e| plot_err(&png)(e.to_string()))?;
            fig.draw(&root).map_err(plot_err(&png))?;
            root.present().map_err(|e| plot_err(&png)(e.to_string()))?;
        }
        std::fs::rename(&tmp_png, tmp).map_err(|e| Error::io(&png, e))
    })?;
    let svg = stem.with_extension("svg");
    let mut text = String::new();
    {
        let root = SVGBackend::with_string(&mut text, size).into_drawing_area();
        root.fill(&WHITE)
            .map_err(|e| plot_err(&svg)(e.to_string()))?;
        fig.draw(&root).map_err(plot_err(&svg))?;
        root.present().map_err(|e| plot_err(&svg)(e.to_string()))?;
    }
    crate::io::write_bytes(&svg, text.as_bytes())
}

fn s<E: std::fmt::Display>(e: E) -> String {
    e.to_string()
}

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
        let mut chart = ChartBuilder::on(root)
            .caption(title, ("sans-serif", 18))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(50)
            .build_cartesian_2d(0.0..vmax, (lo - 2.0)..(hi + 2.0))
            .map_err(s)?;
        chart
            .configure_mesh()
            .x_desc("voltage on the left roll (V)")
            .y_desc("bending angle alpha (deg)")
            .draw()
            .map_err(s)?;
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
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()
            .map_err(s)?;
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
        let (cmin, cmax) = preds.iter().fold((f64::MAX, f64::MIN), |(l, h), p| {
            (l.min(p.params.c_mm), h.max(p.params.c_mm))
        });
        let pmax = preds.iter().map(|p| p.peak_deg.abs()).fold(1.0, f64::max);
        let mut chart = ChartBuilder::on(root)
            .caption("model: peak bending angle against c", ("sans-serif", 18))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(50)
            .build_cartesian_2d((cmin - 1.0)..(cmax + 1.0), 0.0..(pmax * 1.1))
            .map_err(s)?;
        chart
            .configure_mesh()
            .x_desc("c (mm)")
            .y_desc("peak angle (deg)")
            .draw()
            .map_err(s)?;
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
            let colour = Palette99::pick(k).to_rgba();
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
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()
            .map_err(s)?;
        Ok(())
    }
}
