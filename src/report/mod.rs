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

/// What `summary.json` holds for one run.
#[derive(Debug, Clone, serde::Serialize)]
pub struct RunSummary {
    pub run: String,
    pub a_mm: f64,
    pub c_mm: f64,
    pub t_mm: f64,
    pub class: String,
    pub margin: f64,
    pub reason: String,
    pub cycles: usize,
    pub frames: usize,
    pub frames_flagged: usize,
    /// Per side (RIG.md's sign): the extreme angle on the pushed side
    /// while on (the maximum bending angle), the mean and standard
    /// deviation of the plateaus (the settled on-level), the mean held
    /// angle (degrees).
    pub peak_left_deg: f64,
    pub plateau_left_deg: f64,
    pub plateau_left_sd_deg: f64,
    pub held_left_deg: f64,
    pub peak_right_deg: f64,
    pub plateau_right_deg: f64,
    pub plateau_right_sd_deg: f64,
    pub held_right_deg: f64,
    pub segmentation: crate::cycles::Segmentation,
    pub model: Option<ModelJoin>,
}

/// The model's prediction for the run's parameters, and measured minus
/// predicted.
#[derive(Debug, Clone, serde::Serialize)]
pub struct ModelJoin {
    pub preset: String,
    /// The model's quasi-static angle at full voltage (its `peak_deg`),
    /// which is what the measured plateau settles to.
    pub predicted_plateau_deg: f64,
    pub predicted_held_deg: f64,
    pub predicted_class: String,
    /// Mean over both sides of the plateau's magnitude, minus the
    /// predicted plateau.
    pub plateau_diff_deg: f64,
    /// Mean held angle on the pushed side, minus the predicted held angle.
    pub held_diff_deg: f64,
    pub error: Option<String>,
    pub parameters: crate::model::ModelParams,
}

impl RunSummary {
    pub fn new(
        params: &crate::params::RunParams,
        cycles: &crate::cycles::Cycles,
        frames: usize,
        flagged: usize,
        model: Option<(&crate::model::ModelParams, crate::model::Preset)>,
    ) -> RunSummary {
        use crate::protocol::Side;
        let l = cycles.side_stats(Side::Left);
        let r = cycles.side_stats(Side::Right);
        let measured_plateau = 0.5 * (l.plateau_deg.abs() + r.plateau_deg.abs());
        let measured_held = 0.5 * (-l.held_deg + r.held_deg);
        let model = model.map(|(mp, preset)| match crate::model::predict(mp, params) {
            Ok(p) => ModelJoin {
                preset: preset.as_str().into(),
                predicted_plateau_deg: p.peak_magnitude(),
                predicted_held_deg: p.held_magnitude(),
                predicted_class: p.class.as_str().into(),
                plateau_diff_deg: measured_plateau - p.peak_magnitude(),
                held_diff_deg: measured_held - p.held_magnitude(),
                error: None,
                parameters: *mp,
            },
            Err(e) => ModelJoin {
                preset: preset.as_str().into(),
                predicted_plateau_deg: f64::NAN,
                predicted_held_deg: f64::NAN,
                predicted_class: "none".into(),
                plateau_diff_deg: f64::NAN,
                held_diff_deg: f64::NAN,
                error: Some(e.to_string()),
                parameters: *mp,
            },
        });
        RunSummary {
            run: params.name(),
            a_mm: params.a_mm,
            c_mm: params.c_mm,
            t_mm: params.t_mm,
            class: cycles.class.clone(),
            margin: cycles.margin,
            reason: cycles.reason.clone(),
            cycles: cycles.activations.len(),
            frames,
            frames_flagged: flagged,
            peak_left_deg: l.peak_deg,
            plateau_left_deg: l.plateau_deg,
            plateau_left_sd_deg: l.plateau_sd_deg,
            held_left_deg: l.held_deg,
            peak_right_deg: r.peak_deg,
            plateau_right_deg: r.plateau_deg,
            plateau_right_sd_deg: r.plateau_sd_deg,
            held_right_deg: r.held_deg,
            segmentation: cycles.segmentation.clone(),
            model,
        }
    }

    /// The short table printed on the terminal.
    pub fn text(&self) -> String {
        let mut s = format!(
            "{}: {} (margin {:.2}; {}), {} cycles, {} of {} frames flagged\n",
            self.run,
            self.class,
            self.margin,
            self.reason,
            self.cycles,
            self.frames_flagged,
            self.frames
        );
        s += &format!(
            "  {:<6} {:>9} {:>17} {:>9}\n",
            "side", "peak", "plateau +- sd", "held"
        );
        for (side, p, m, sd, h) in [
            (
                "left",
                self.peak_left_deg,
                self.plateau_left_deg,
                self.plateau_left_sd_deg,
                self.held_left_deg,
            ),
            (
                "right",
                self.peak_right_deg,
                self.plateau_right_deg,
                self.plateau_right_sd_deg,
                self.held_right_deg,
            ),
        ] {
            let sd = if sd.is_finite() {
                format!("{sd:<4.2}")
            } else {
                "-   ".to_string()
            };
            s += &format!("  {side:<6} {p:>9.2} {m:>10.2} +- {sd} {h:>9.2}   (degrees)\n");
        }
        if let Some(m) = &self.model {
            s += &format!(
                "  model ({}, quasi-static): plateau {:.2}, held {:.2}, {}; measured - predicted: plateau {:+.2}, held {:+.2}\n",
                m.preset, m.predicted_plateau_deg, m.predicted_held_deg, m.predicted_class, m.plateau_diff_deg, m.held_diff_deg
            );
        }
        for n in &self.segmentation.notes {
            s += &format!("  note: {n}\n");
        }
        s
    }
}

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
        let mut chart = ChartBuilder::on(root)
            .caption(&self.title, ("sans-serif", 18))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(50)
            .build_cartesian_2d(0.0..tmax, y0..y1)
            .map_err(s)?;
        chart
            .configure_mesh()
            .x_desc("time (s)")
            .y_desc("bending angle alpha (deg)")
            .draw()
            .map_err(s)?;
        let left = RGBColor(70, 110, 220);
        let right = RGBColor(220, 90, 60);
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
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()
            .map_err(s)?;
        Ok(())
    }
}

/// The campaign's three figures: peak against c (a panel per t_B, a series
/// per a, the model's curve beside the points), peak against t_B by class
/// with the threshold angle per t_B, and measured against predicted.
pub fn campaign_figures(
    out: &Path,
    rows: &[crate::batch::CampaignRow],
    model: Option<&crate::model::ModelParams>,
) -> Result<()> {
    write_figure(&out.join("peak_vs_c"), &PeakVsC { rows, model })?;
    write_figure(&out.join("peak_vs_t"), &PeakVsT(rows))?;
    write_figure(
        &out.join("measured_vs_predicted"),
        &MeasuredVsPredicted(rows),
    )
}

fn distinct(v: impl Iterator<Item = f64>) -> Vec<f64> {
    let mut v: Vec<f64> = v.filter(|x| x.is_finite()).collect();
    v.sort_by(|a, b| a.total_cmp(b));
    v.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
    v
}

struct PeakVsC<'a> {
    rows: &'a [crate::batch::CampaignRow],
    model: Option<&'a crate::model::ModelParams>,
}

impl Figure for PeakVsC<'_> {
    fn size(&self) -> (u32, u32) {
        (1200, 800)
    }

    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, plotters::coord::Shift>,
    ) -> std::result::Result<(), String> {
        let ts = distinct(self.rows.iter().map(|r| r.t_mm));
        let as_ = distinct(self.rows.iter().map(|r| r.a_mm));
        let cs = distinct(self.rows.iter().map(|r| r.c_mm));
        let (cmin, cmax) = (
            cs.first().copied().unwrap_or(18.0) - 1.0,
            cs.last().copied().unwrap_or(30.0) + 1.0,
        );
        let ymax = self
            .rows
            .iter()
            .map(|r| r.plateau().max(r.model_plateau))
            .filter(|x| x.is_finite())
            .fold(1.0, f64::max)
            * 1.15;
        let cols = 2usize;
        let panels = root.split_evenly((ts.len().div_ceil(cols).max(1), cols));
        for (panel, t) in panels.iter().zip(&ts) {
            let mut chart = ChartBuilder::on(panel)
                .caption(format!("t_B = {t:.2} mm"), ("sans-serif", 16))
                .margin(8)
                .x_label_area_size(30)
                .y_label_area_size(40)
                .build_cartesian_2d(cmin..cmax, 0.0..ymax)
                .map_err(s)?;
            chart
                .configure_mesh()
                .x_desc("c (mm)")
                .y_desc("plateau angle (deg)")
                .draw()
                .map_err(s)?;
            for (k, a) in as_.iter().enumerate() {
                let colour = Palette99::pick(k).to_rgba();
                if let Some(m) = self.model {
                    let curve: Vec<(f64, f64)> = (0..=24)
                        .map(|i| cmin + 1.0 + (cmax - cmin - 2.0) * i as f64 / 24.0)
                        .filter_map(|c| {
                            crate::model::predict(
                                m,
                                &crate::params::RunParams {
                                    a_mm: *a,
                                    c_mm: c,
                                    t_mm: *t,
                                },
                            )
                            .ok()
                            .map(|p| (c, p.peak_magnitude()))
                        })
                        .collect();
                    chart
                        .draw_series(LineSeries::new(curve, colour.mix(0.6).stroke_width(2)))
                        .map_err(s)?;
                }
                let pts: Vec<(f64, f64)> = self
                    .rows
                    .iter()
                    .filter(|r| {
                        (r.t_mm - t).abs() < 1e-9
                            && (r.a_mm - a).abs() < 1e-9
                            && r.plateau().is_finite()
                    })
                    .map(|r| (r.c_mm, r.plateau()))
                    .collect();
                chart
                    .draw_series(pts.iter().map(|&p| Circle::new(p, 5, colour.filled())))
                    .map_err(s)?
                    .label(format!("a = {a} mm (points measured, line model)"))
                    .legend(move |(x, y)| Circle::new((x + 8, y), 5, colour.filled()));
            }
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .draw()
                .map_err(s)?;
        }
        Ok(())
    }
}

struct PeakVsT<'a>(&'a [crate::batch::CampaignRow]);

impl Figure for PeakVsT<'_> {
    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, plotters::coord::Shift>,
    ) -> std::result::Result<(), String> {
        let rows = self.0;
        let ts = distinct(rows.iter().map(|r| r.t_mm));
        let (t0, t1) = (
            ts.first().copied().unwrap_or(1.35) - 0.03,
            ts.last().copied().unwrap_or(1.5) + 0.03,
        );
        let ymax = rows
            .iter()
            .map(|r| r.plateau())
            .filter(|x| x.is_finite())
            .fold(1.0, f64::max)
            * 1.15;
        let mut chart = ChartBuilder::on(root)
            .caption(
                "max angle against t_B, by class (bar: threshold angle)",
                ("sans-serif", 18),
            )
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(50)
            .build_cartesian_2d(t0..t1, 0.0..ymax)
            .map_err(s)?;
        chart
            .configure_mesh()
            .x_desc("t_B (mm)")
            .y_desc("plateau angle (deg)")
            .draw()
            .map_err(s)?;
        for (class, colour) in [
            ("monostable", RGBColor(70, 110, 220)),
            ("bistable", RGBColor(220, 90, 60)),
            ("latched", RGBColor(120, 40, 140)),
            ("unclear", RGBColor(130, 130, 130)),
        ] {
            let pts: Vec<(f64, f64)> = rows
                .iter()
                .filter(|r| r.class == class && r.plateau().is_finite())
                .map(|r| (r.t_mm, r.plateau()))
                .collect();
            if pts.is_empty() {
                continue;
            }
            chart
                .draw_series(pts.iter().map(|&p| Circle::new(p, 5, colour.filled())))
                .map_err(s)?
                .label(class)
                .legend(move |(x, y)| Circle::new((x + 8, y), 5, colour.filled()));
        }
        // Threshold per t_B: midway between the largest mono-stable and the
        // smallest bi-stable angle, where both are seen.
        for t in &ts {
            let at = |c: &str| -> Vec<f64> {
                rows.iter()
                    .filter(|r| (r.t_mm - t).abs() < 1e-9 && r.class == c)
                    .map(|r| r.plateau())
                    .collect()
            };
            let mono = at("monostable").into_iter().fold(f64::NAN, f64::max);
            let bi = at("bistable").into_iter().fold(f64::NAN, f64::min);
            if mono.is_finite() && bi.is_finite() {
                let th = 0.5 * (mono + bi);
                chart
                    .draw_series(std::iter::once(PathElement::new(
                        vec![(t - 0.015, th), (t + 0.015, th)],
                        BLACK.stroke_width(3),
                    )))
                    .map_err(s)?;
            }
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

struct MeasuredVsPredicted<'a>(&'a [crate::batch::CampaignRow]);

impl Figure for MeasuredVsPredicted<'_> {
    fn size(&self) -> (u32, u32) {
        (640, 600)
    }

    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, plotters::coord::Shift>,
    ) -> std::result::Result<(), String> {
        let pts: Vec<(f64, f64)> = self
            .0
            .iter()
            .filter(|r| r.plateau().is_finite() && r.model_plateau.is_finite())
            .map(|r| (r.model_plateau, r.plateau()))
            .collect();
        let m = pts.iter().map(|p| p.0.max(p.1)).fold(1.0, f64::max) * 1.1;
        let mut chart = ChartBuilder::on(root)
            .caption(
                "measured plateau against the model's quasi-static angle",
                ("sans-serif", 18),
            )
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(50)
            .build_cartesian_2d(0.0..m, 0.0..m)
            .map_err(s)?;
        chart
            .configure_mesh()
            .x_desc("predicted (deg)")
            .y_desc("measured (deg)")
            .draw()
            .map_err(s)?;
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![(0.0, 0.0), (m, m)],
                BLACK.mix(0.5),
            )))
            .map_err(s)?;
        chart
            .draw_series(pts.iter().map(|&p| Circle::new(p, 4, BLUE.filled())))
            .map_err(s)?;
        Ok(())
    }
}

/// `report.html`: one self-contained page (figures inlined) with the
/// campaign table, the figures, each run's angle figure, and what failed or
/// was flagged.
pub fn campaign_html(
    out: &Path,
    rows: &[crate::batch::CampaignRow],
    failed: &[(String, String)],
) -> Result<()> {
    use base64::Engine;
    let img = |p: &Path| -> String {
        std::fs::read(p)
            .map(|b| {
                format!(
                    "<img src=\"data:image/png;base64,{}\">",
                    base64::engine::general_purpose::STANDARD.encode(b)
                )
            })
            .unwrap_or_else(|_| format!("<p>(missing figure {})</p>", p.display()))
    };
    let esc = |t: &str| {
        t.replace('&', "&amp;")
            .replace('<', "&lt;")
            .replace('>', "&gt;")
    };
    let mut h = String::from(
        "<!DOCTYPE html><html><head><meta charset=\"utf-8\"><title>tracker campaign report</title>\
         <style>body{font-family:sans-serif;margin:2em}table{border-collapse:collapse}td,th{border:1px solid #bbb;padding:2px 6px;text-align:right}\
         img{max-width:100%}</style></head><body><h1>Campaign report</h1>",
    );
    h += &format!(
        "<p>{} runs merged from {}.</p>",
        rows.len(),
        esc(&out.display().to_string())
    );
    h += "<h2>Runs</h2><table><tr><th>run</th><th>class</th><th>margin</th><th>peak left</th><th>peak right</th><th>plateau left</th><th>plateau right</th><th>held left</th><th>held right</th><th>cycles</th><th>flagged</th><th>model plateau</th><th>model class</th><th>plateau - model</th></tr>";
    for r in rows {
        h += &format!(
            "<tr><td>{}</td><td>{}</td><td>{:.2}</td><td>{:.2}</td><td>{:.2}</td><td>{:.2}</td><td>{:.2}</td><td>{:.2}</td><td>{:.2}</td><td>{}</td><td>{}</td><td>{:.2}</td><td>{}</td><td>{:+.2}</td></tr>",
            esc(&r.run), esc(&r.class), r.margin, r.peak_left, r.peak_right, r.plateau_left, r.plateau_right, r.held_left, r.held_right, r.cycles, r.frames_flagged, r.model_plateau, esc(&r.model_class), r.plateau_diff
        );
    }
    h += "</table>";
    if !failed.is_empty() {
        h += "<h2>Failed</h2><ul>";
        for (run, why) in failed {
            h += &format!("<li><b>{}</b>: {}</li>", esc(run), esc(why));
        }
        h += "</ul>";
    }
    let flagged: Vec<&crate::batch::CampaignRow> =
        rows.iter().filter(|r| r.frames_flagged > 0.0).collect();
    if !flagged.is_empty() {
        h += "<h2>Flagged frames</h2><ul>";
        for r in flagged {
            h += &format!(
                "<li>{}: {} frames flagged</li>",
                esc(&r.run),
                r.frames_flagged
            );
        }
        h += "</ul>";
    }
    h += "<h2>Figures</h2>";
    for f in ["peak_vs_c", "peak_vs_t", "measured_vs_predicted"] {
        h += &img(&out.join(format!("{f}.png")));
    }
    h += "<h2>Each run</h2>";
    for r in rows {
        h += &format!(
            "<h3>{}</h3>{}",
            esc(&r.run),
            img(&out.join(&r.run).join("angle.png"))
        );
    }
    h += "</body></html>\n";
    crate::io::write_bytes(&out.join("report.html"), h.as_bytes())
}
