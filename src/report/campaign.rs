//! The campaign's figures and its one-page HTML report.

use super::{
    chart, class_colour, legend_band, s, series, write_figure, Chart, Figure, Key, Mark, GREY,
    TICK_PT, TITLE_PT,
};
use crate::error::Result;
use crate::model::ModelCurve;
use crate::summary::{RunSummary, COLUMNS};
use plotters::prelude::*;
use std::path::Path;

/// The campaign's three figures: plateau against c (a panel per t_B, a
/// series per a, the model's `curves` beside the points), plateau against
/// t_B by class with the threshold angle per t_B, and measured against
/// predicted.
pub fn campaign_figures(out: &Path, rows: &[RunSummary], curves: &[ModelCurve]) -> Result<()> {
    let points: Vec<Plateau> = rows
        .iter()
        .map(|r| Plateau {
            a_mm: r.a_mm,
            c_mm: r.c_mm,
            t_mm: r.t_mm,
            deg: r.plateau(),
            sd_deg: r.plateau_sd(),
        })
        .collect();
    write_figure(
        &out.join("peak_vs_c"),
        &PeakVsC {
            title: "plateau angle against c: measured and model",
            points: &points,
            curves: &[("model (quasi-static)", curves, false)],
        },
    )?;
    write_figure(&out.join("peak_vs_t"), &PeakVsT(rows))?;
    write_figure(
        &out.join("measured_vs_predicted"),
        &MeasuredVsPredicted(rows),
    )
}

/// One run's measured plateau, as the plateau-against-c figure draws it.
#[derive(Debug, Clone, Copy)]
pub struct Plateau {
    pub a_mm: f64,
    pub c_mm: f64,
    pub t_mm: f64,
    pub deg: f64,
    /// The error bar's half height (NaN: none).
    pub sd_deg: f64,
}

/// The plateau-against-c figure of a model fit (the paper's figure 14):
/// the measured points, the starting model's curves dashed and the
/// fitted model's solid.
pub fn fit_figure(
    stem: &Path,
    points: &[Plateau],
    start: &[ModelCurve],
    fitted: &[ModelCurve],
) -> Result<()> {
    write_figure(
        stem,
        &PeakVsC {
            title: "plateau angle against c: measured, model before and after the fit",
            points,
            curves: &[
                ("model before the fit", start, true),
                ("model fitted", fitted, false),
            ],
        },
    )
}

/// Plateau against c; each curve set is (legend label, curves, dashed).
struct PeakVsC<'a> {
    title: &'a str,
    points: &'a [Plateau],
    curves: &'a [(&'a str, &'a [ModelCurve], bool)],
}

/// Classes in the order every figure lists them.
const CLASSES: [&str; 4] = ["monostable", "bistable", "latched", "unclear"];

/// A measured point with its error bar (± the pooled activation spread,
/// when the run repeats a side).
fn point_with_bar<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    (x, y): (f64, f64),
    sd: f64,
    colour: RGBColor,
) -> std::result::Result<(), String> {
    if sd.is_finite() && sd > 0.0 {
        chart
            .draw_series(std::iter::once(ErrorBar::new_vertical(
                x,
                y - sd,
                y,
                y + sd,
                colour.stroke_width(2),
                8,
            )))
            .map_err(s)?;
    }
    chart
        .draw_series(std::iter::once(Circle::new((x, y), 6, colour.filled())))
        .map_err(s)?;
    Ok(())
}

impl Figure for PeakVsC<'_> {
    fn size(&self) -> (u32, u32) {
        (1200, 860)
    }

    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, plotters::coord::Shift>,
    ) -> std::result::Result<(), String> {
        let axis = |f: fn(&Plateau) -> f64| crate::io::distinct(self.points.iter().map(f));
        let ts = axis(|p| p.t_mm);
        let as_ = axis(|p| p.a_mm);
        let cs = axis(|p| p.c_mm);
        let (cmin, cmax) = (
            cs.first().copied().unwrap_or(18.0) - 1.0,
            cs.last().copied().unwrap_or(30.0) + 1.0,
        );
        let all_curves = || self.curves.iter().flat_map(|c| c.1.iter());
        let ymax = self
            .points
            .iter()
            .map(|p| p.deg + p.sd_deg.max(0.0))
            .chain(all_curves().flat_map(|c| c.points.iter().map(|p| p.1)))
            .filter(|x| x.is_finite())
            .fold(1.0, f64::max)
            * 1.1;
        let mut keys: Vec<Key> = as_
            .iter()
            .enumerate()
            .map(|(k, a)| Key::new(format!("a = {a} mm"), series(k), Mark::Dot))
            .collect();
        keys.push(Key::new(
            "measured plateau ± activation sd",
            BLACK,
            Mark::Dot,
        ));
        for (label, _, dash) in self.curves {
            let mark = if *dash { Mark::Dashed } else { Mark::Line };
            keys.push(Key::new(*label, GREY, mark));
        }
        let area = legend_band(root, self.title, &keys)?;
        let cols = if ts.len() > 1 { 2usize } else { 1 };
        let panels = area.split_evenly((ts.len().div_ceil(cols).max(1), cols));
        let same = |x: f64, y: f64| (x - y).abs() < 1e-9;
        for (panel, t) in panels.iter().zip(&ts) {
            let mut chart = chart(
                panel,
                format!("t_B = {t:.2} mm"),
                18,
                cmin..cmax,
                0.0..ymax,
                "c (mm)",
                "plateau angle (deg)",
            )?;
            for (k, a) in as_.iter().enumerate() {
                let colour = series(k);
                for (_, curves, dash) in self.curves {
                    for curve in curves
                        .iter()
                        .filter(|m| same(m.a_mm, *a) && same(m.t_mm, *t))
                    {
                        let style = colour.mix(0.6).stroke_width(2);
                        let pts = curve.points.iter().copied();
                        if *dash {
                            chart
                                .draw_series(DashedLineSeries::new(pts, 10, 6, style))
                                .map_err(s)?;
                        } else {
                            chart.draw_series(LineSeries::new(pts, style)).map_err(s)?;
                        }
                    }
                }
                for p in self
                    .points
                    .iter()
                    .filter(|p| same(p.t_mm, *t) && same(p.a_mm, *a) && p.deg.is_finite())
                {
                    point_with_bar(&mut chart, (p.c_mm, p.deg), p.sd_deg, colour)?;
                }
            }
        }
        Ok(())
    }
}

struct PeakVsT<'a>(&'a [RunSummary]);

/// The threshold angle at one t_B, where the runs bracket it: midway
/// between the largest mono-stable plateau and the smallest bi-stable one,
/// when the first is below the second.
fn threshold(rows: &[RunSummary], t: f64) -> Option<f64> {
    let at = |c: &'static str| {
        rows.iter()
            .filter(move |r| (r.t_mm - t).abs() < 1e-9 && r.class.as_str() == c)
            .map(|r| r.plateau())
            .filter(|x| x.is_finite())
    };
    let mono = at("monostable").fold(f64::NAN, f64::max);
    let bi = at("bistable").fold(f64::NAN, f64::min);
    (mono < bi).then_some(0.5 * (mono + bi))
}

impl Figure for PeakVsT<'_> {
    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, plotters::coord::Shift>,
    ) -> std::result::Result<(), String> {
        let rows = self.0;
        let ts = crate::io::distinct(rows.iter().map(|r| r.t_mm));
        let (t0, t1) = (
            ts.first().copied().unwrap_or(1.35) - 0.03,
            ts.last().copied().unwrap_or(1.5) + 0.03,
        );
        let ymax = rows
            .iter()
            .map(|r| r.plateau() + r.plateau_sd().max(0.0))
            .filter(|x| x.is_finite())
            .fold(1.0, f64::max)
            * 1.1;
        let thresholds: Vec<(f64, f64)> = ts
            .iter()
            .filter_map(|&t| threshold(rows, t).map(|th| (t, th)))
            .collect();
        let mut keys: Vec<Key> = CLASSES
            .iter()
            .filter(|c| rows.iter().any(|r| r.class.as_str() == **c))
            .map(|c| Key::new(*c, class_colour(c), Mark::Dot))
            .collect();
        if !thresholds.is_empty() {
            keys.push(Key::new(
                "threshold (between the classes)",
                BLACK,
                Mark::Line,
            ));
        }
        let caption = if thresholds.len() == ts.len() {
            "plateau angle against t_B, by class".to_string()
        } else {
            // Say where no threshold could be drawn, and why.
            "plateau angle against t_B (no threshold where one class only)".to_string()
        };
        let area = legend_band(root, &caption, &keys)?;
        let mut chart = chart(
            &area,
            "",
            TITLE_PT,
            t0..t1,
            0.0..ymax,
            "t_B (mm)",
            "plateau angle (deg)",
        )?;
        for class in CLASSES {
            for r in rows
                .iter()
                .filter(|r| r.class.as_str() == class && r.plateau().is_finite())
            {
                point_with_bar(
                    &mut chart,
                    (r.t_mm, r.plateau()),
                    r.plateau_sd(),
                    class_colour(class),
                )?;
            }
        }
        for (t, th) in thresholds {
            chart
                .draw_series(std::iter::once(PathElement::new(
                    vec![(t - 0.015, th), (t + 0.015, th)],
                    BLACK.stroke_width(3),
                )))
                .map_err(s)?;
            chart
                .draw_series(std::iter::once(Text::new(
                    format!("{th:.1}°"),
                    (t + 0.017, th),
                    ("sans-serif", TICK_PT),
                )))
                .map_err(s)?;
        }
        Ok(())
    }
}

struct MeasuredVsPredicted<'a>(&'a [RunSummary]);

impl Figure for MeasuredVsPredicted<'_> {
    fn size(&self) -> (u32, u32) {
        (700, 720)
    }

    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, plotters::coord::Shift>,
    ) -> std::result::Result<(), String> {
        let rows: Vec<&RunSummary> = self
            .0
            .iter()
            .filter(|r| r.plateau().is_finite() && r.model_plateau().is_finite())
            .collect();
        let m = rows
            .iter()
            .map(|r| r.model_plateau().max(r.plateau() + r.plateau_sd().max(0.0)))
            .fold(1.0, f64::max)
            * 1.1;
        // Coloured by the measured class, one legend entry per class seen.
        let mut keys: Vec<Key> = CLASSES
            .iter()
            .filter(|c| rows.iter().any(|r| r.class.as_str() == **c))
            .map(|c| Key::new(format!("measured {c}"), class_colour(c), Mark::Dot))
            .collect();
        keys.push(Key::new("measured = predicted", GREY, Mark::Line));
        let area = legend_band(root, "plateau: measured against the model", &keys)?;
        let mut chart = chart(
            &area,
            "",
            TITLE_PT,
            0.0..m,
            0.0..m,
            "predicted quasi-static angle (deg)",
            "measured plateau (deg)",
        )?;
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![(0.0, 0.0), (m, m)],
                BLACK.mix(0.5),
            )))
            .map_err(s)?;
        for class in CLASSES {
            for r in rows.iter().filter(|r| r.class.as_str() == class) {
                point_with_bar(
                    &mut chart,
                    (r.model_plateau(), r.plateau()),
                    r.plateau_sd(),
                    class_colour(class),
                )?;
            }
        }
        Ok(())
    }
}

/// `report.html`: one self-contained page (figures inlined) with the
/// campaign table, the figures, each run's angle figure, and what failed or
/// was flagged.
pub fn campaign_html(
    out: &Path,
    rows: &[RunSummary],
    failed: &[(String, String)],
    stale: &[String],
    compliance: &[crate::compliance::ComplianceRun],
    provenance: &crate::io::Provenance,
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
    let mut h = String::from(
        "<!DOCTYPE html><html><head><meta charset=\"utf-8\"><title>tracker campaign report</title>\
         <style>body{font-family:sans-serif;margin:2em;max-width:1400px}\
         .wide{overflow-x:auto}table{border-collapse:collapse;font-size:0.9em}\
         td,th{border:1px solid #bbb;padding:2px 6px;text-align:right;white-space:nowrap;vertical-align:top}\
         td.text{text-align:left;white-space:normal;min-width:28em}th{background:#f2f2f2}\
         img{max-width:100%}figure{margin:1.5em 0}figcaption{max-width:60em}</style></head><body><h1>Campaign report</h1>",
    );
    h += &format!(
        "<p>{} run{} merged from {}.</p>",
        rows.len(),
        if rows.len() == 1 { "" } else { "s" },
        esc(&out.display().to_string())
    );
    h += "<h2>Runs</h2><p>Angles in degrees (RIG.md's sign: the right roll bends to positive \
          angles), lengths in millimetres. <i>peak</i>: the extreme angle on the pushed side while \
          on; <i>plateau</i>: the settled on-level (median of the last half second on); \
          <i>held</i>: the angle held after the voltage goes off. <i>model_*</i>: the quasi-static \
          model's prediction for the run's parameters; <i>plateau_diff_deg</i> and \
          <i>held_diff_deg</i>: measured minus predicted (on the plateau, as the model is \
          quasi-static). <i>margin</i>: 0 to 1, how far the deciding activation is past its \
          threshold towards the textbook case. Every column: docs/outputs.md.</p><div class=\"wide\"><table><tr>";
    for c in COLUMNS {
        // The column's meaning and unit (docs/outputs.md) on hover.
        let title = crate::io::column_doc("campaign", c.name)
            .map(|d| {
                format!(
                    "{} ({})",
                    d.meaning,
                    if d.unit.is_empty() {
                        "no unit"
                    } else {
                        &d.unit
                    }
                )
            })
            .unwrap_or_default();
        h += &format!("<th title=\"{}\">{}</th>", esc(&title), esc(c.name));
    }
    h += "</tr>";
    for r in rows {
        h += "<tr>";
        for c in COLUMNS {
            let cell = (c.value)(r);
            let class = if c.name == "reason" {
                " class=\"text\""
            } else {
                ""
            };
            h += &format!("<td{class}>{}</td>", esc(&cell.show()));
        }
        h += "</tr>";
    }
    h += "</table></div>";
    if !stale.is_empty() {
        h += &format!(
            "<h2>Stale</h2><p>Left out: results of runs no longer in the campaign: {}.</p>",
            esc(&stale.join(", "))
        );
    }
    if !failed.is_empty() {
        h += "<h2>Failed</h2><ul>";
        for (run, why) in failed {
            h += &format!("<li><b>{}</b>: {}</li>", esc(run), esc(why));
        }
        h += "</ul>";
    }
    let flagged: Vec<&RunSummary> = rows.iter().filter(|r| r.frames_flagged > 0).collect();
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
    for (f, caption) in [
        ("peak_vs_c", "Plateau angle against c, a panel per t_B and a series per a: measured points (bars: ± the standard deviation of one activation's plateau, when a side repeats), the model's quasi-static curve."),
        ("peak_vs_t", "Plateau angle against t_B by measured class, with the threshold angle per t_B (midway between the largest mono-stable and the smallest bi-stable plateau) where the runs bracket it; bars as above."),
        ("measured_vs_predicted", "Measured plateau against the model's quasi-static angle, coloured by measured class, bars as above; the line is equality."),
    ] {
        h += &format!(
            "<figure>{}<figcaption>{}</figcaption></figure>",
            img(&out.join(format!("{f}.png"))),
            esc(caption)
        );
    }
    h += "<h2>Each run</h2>";
    for r in rows {
        h += &format!(
            "<h3>{}</h3><figure>{}<figcaption>{}: {} (margin {:.2}; {}); {} of {} frames flagged. \
             On-phases shaded by side; peaks as triangles; plateaus and held levels as bars over \
             the windows they are measured in; flagged frames as red crosses along the bottom; \
             the model's plateau and held angle dashed.</figcaption></figure>",
            esc(&r.run),
            img(&out.join(&r.run).join("angle.png")),
            esc(&r.run),
            esc(r.class.as_str()),
            r.margin,
            esc(&r.reason),
            r.frames_flagged,
            r.frames
        );
    }
    if !compliance.is_empty() {
        h += "<h2>Compliance</h2><p>Moment of the rope's force about the top plate's centre \
              of mass against the bending angle, loading and unloading apart; the stiffness of \
              each region (split where the slope changes sign) from a linear fit, ± its standard \
              error, and the model's over the same range (0 V, quasi-static).</p>\
              <table><tr><th>run</th><th>branch</th><th>from (deg)</th><th>to (deg)</th>\
              <th>stiffness (N m/deg)</th><th>± (N m/deg)</th><th>model (N m/deg)</th></tr>";
        for c in compliance {
            for r in &c.regions {
                h += &format!(
                    "<tr><td>{}</td><td>{}</td><td>{:.2}</td><td>{:.2}</td><td>{:.4e}</td><td>{:.1e}</td><td>{}</td></tr>",
                    esc(&c.run),
                    r.branch.as_str(),
                    r.from_deg,
                    r.to_deg,
                    r.stiffness_nm_per_deg,
                    r.stiffness_se_nm_per_deg,
                    r.predicted_nm_per_deg
                        .map(|p| format!("{p:.4e}"))
                        .unwrap_or_else(|| "-".into())
                );
            }
        }
        h += "</table>";
        for c in compliance {
            h += &format!(
                "<h3>{0}</h3><figure>{1}<figcaption>{0}: moment against angle; load-cell clock \
                 offset {2:+.3} s; {3} of {4} frames flagged.</figcaption></figure>",
                esc(&c.run),
                img(&out.join("compliance").join(&c.run).join("compliance.png")),
                c.log_offset_s,
                c.frames_flagged,
                c.frames
            );
        }
    }
    h += &provenance_html(provenance);
    h += "</body></html>\n";
    crate::io::write_bytes(&out.join("report.html"), h.as_bytes())
}

/// Text escaped for HTML.
fn esc(t: &str) -> String {
    t.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// The report's provenance section.
fn provenance_html(provenance: &crate::io::Provenance) -> String {
    let mut h = String::new();
    h += "<h2>Provenance</h2><p>";
    h += &format!(
        "{}, {} UTC; command: <code>{}</code>",
        esc(&provenance.tool),
        esc(&provenance.created),
        esc(&provenance.command.join(" "))
    );
    if let Some(c) = &provenance.calibration {
        h += &format!(
            "<br>calibration: {} (lens model {}, RMS {:.3} px; stated plane map +- {:.3} mm, bending angle +- {:.3} deg)",
            esc(&c.path),
            esc(&c.model),
            c.rms_px,
            c.plane_uncertainty_mm,
            c.angle_uncertainty_deg
        );
    }
    h += "</p>";
    h
}
