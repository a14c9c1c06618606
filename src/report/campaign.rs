//! The campaign's figures and its one-page HTML report.

use super::print::px;
use super::{
    captioned, chart, class_colour, drawn, legend_band, radius, series, stroke, text, write_figure,
    Chart, Figure, Key, Mark, Print, Width, DOT_PT, GREY, LEGEND_PT, LINE_PT,
};
use crate::error::Result;
use crate::model::ModelCurve;
use crate::protocol::Stability;
use crate::summary::RunSummary;
use plotters::prelude::*;
use std::path::Path;

/// The campaign's three figures: plateau against c (`plateau_vs_c`, a
/// panel per t_B, a series per a, the model's `curves` beside the points),
/// plateau against t_B by class with the threshold angle per t_B
/// (`plateau_vs_t`), and measured against predicted.
pub fn campaign_figures(out: &Path, rows: &[RunSummary], curves: &[ModelCurve]) -> Result<()> {
    let points: Vec<Plateau> = rows
        .iter()
        .map(|r| Plateau {
            a_mm: r.a_mm,
            c_mm: r.c_mm,
            t_mm: r.t_mm,
            deg: r.plateau(),
            sd_deg: r.plateau_sd(),
            latched_sides: (r.class == crate::protocol::Stability::Latched).then(|| {
                [
                    r.sides.left.plateau_deg.abs(),
                    r.sides.right.plateau_deg.abs(),
                ]
            }),
        })
        .collect();
    write_figure(
        &out.join("plateau_vs_c"),
        &PlateauVsC {
            title: "plateau angle against c, measured and modelled",
            points: &points,
            curves: &[("model (quasi-static)", curves, false)],
        },
    )?;
    write_figure(&out.join("plateau_vs_t"), &PlateauVsT(rows))?;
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
    /// A latched run's two rolls' plateau magnitudes, drawn each as what
    /// it is (one roll bends it, the other cannot bring it back: their
    /// mean means nothing); None for any other run.
    pub latched_sides: Option<[f64; 2]>,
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
        &PlateauVsC {
            title: "plateau angle against c, measured, and modelled before and after the fit",
            points,
            curves: &[
                ("model before the fit", start, true),
                ("model fitted", fitted, false),
            ],
        },
    )
}

/// Plateau against c; each curve set is (legend label, curves, dashed).
struct PlateauVsC<'a> {
    title: &'a str,
    points: &'a [Plateau],
    curves: &'a [(&'a str, &'a [ModelCurve], bool)],
}

/// An error bar shorter than this share of the y axis hides under its
/// dot (a dot's radius is about 1 % of a panel's height).
const HIDDEN_BAR: f64 = 0.015;

/// A measured point with its error bar (± the pooled activation spread,
/// when the run repeats a side).
fn point_with_bar<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    (x, y): (f64, f64),
    sd: f64,
    colour: RGBColor,
) -> Result<()> {
    if sd.is_finite() && sd > 0.0 {
        chart
            .draw_series(std::iter::once(ErrorBar::new_vertical(
                x,
                y - sd,
                y,
                y + sd,
                colour.stroke_width(stroke(0.6)),
                radius(2.0) as u32,
            )))
            .map_err(drawn)?;
    }
    chart
        .draw_series(std::iter::once(Circle::new(
            (x, y),
            radius(DOT_PT),
            colour.filled(),
        )))
        .map_err(drawn)?;
    Ok(())
}

/// A latched run's two rolls' plateaus, hollow, joined by a thin line.
fn latched_point<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    c: f64,
    sides: [f64; 2],
    colour: RGBColor,
) -> Result<()> {
    chart
        .draw_series(LineSeries::new(
            [(c, sides[0]), (c, sides[1])],
            colour.mix(0.6).stroke_width(stroke(0.4)),
        ))
        .map_err(drawn)?;
    chart
        .draw_series(
            sides
                .iter()
                .filter(|y| y.is_finite())
                .map(|&y| Circle::new((c, y), radius(DOT_PT), colour.stroke_width(stroke(0.6)))),
        )
        .map_err(drawn)?;
    Ok(())
}

/// A run's measured plateau at `x`: its dot and bar, or a latched run's
/// two rolls' plateaus (`latched_point`).
fn run_point<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    x: f64,
    r: &RunSummary,
    colour: RGBColor,
) -> Result<()> {
    if r.class == crate::protocol::Stability::Latched {
        let sides = [
            r.sides.left.plateau_deg.abs(),
            r.sides.right.plateau_deg.abs(),
        ];
        latched_point(chart, x, sides, colour)
    } else {
        point_with_bar(chart, (x, r.plateau()), r.plateau_sd(), colour)
    }
}

/// A class's legend entry: latched runs are drawn hollow, each roll's
/// plateau apart.
fn class_key(label: String, class: Stability) -> Key {
    if class == Stability::Latched {
        Key::new(
            format!("{label} (each roll's plateau)"),
            class_colour(class),
            Mark::Ring,
        )
    } else {
        Key::new(label, class_colour(class), Mark::Dot)
    }
}

/// "n = 2" beside the dots of a design measured more than once (its
/// trials drawn one over another).
fn trials<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    points: &[&Plateau],
    colour: RGBColor,
) -> Result<()> {
    let cs = crate::io::distinct(points.iter().map(|p| p.c_mm));
    for c in cs {
        let at: Vec<&&Plateau> = points
            .iter()
            .filter(|p| (p.c_mm - c).abs() < 1e-9)
            .collect();
        if at.len() < 2 {
            continue;
        }
        let y = at.iter().map(|p| p.deg).sum::<f64>() / at.len() as f64;
        let (x0, x1) = (chart.x_range().start, chart.x_range().end);
        chart
            .draw_series(std::iter::once(Text::new(
                format!("n = {}", at.len()),
                (c + 0.012 * (x1 - x0), y),
                text::style(LEGEND_PT).color(&colour),
            )))
            .map_err(drawn)?;
    }
    Ok(())
}

impl PlateauVsC<'_> {
    /// The legend: a colour per a, the measured points (saying when
    /// their bars are too small to see), latched runs' sides, each curve
    /// set.
    fn keys(&self, as_: &[f64], ymax: f64) -> Vec<Key> {
        let mut keys: Vec<Key> = as_
            .iter()
            .enumerate()
            .map(|(k, a)| Key::new(format!("a = {} mm", text::number(*a)), series(k), Mark::Dot))
            .collect();
        let largest = self
            .points
            .iter()
            .filter(|p| p.latched_sides.is_none())
            .map(|p| p.sd_deg)
            .filter(|x| x.is_finite())
            .fold(f64::NAN, f64::max);
        let measured = if largest.is_finite() && largest < HIDDEN_BAR * ymax {
            format!(
                "measured plateau (± activation sd, at most {}°: inside the dot)",
                text::number(largest)
            )
        } else {
            "measured plateau ± activation sd".to_string()
        };
        keys.push(Key::new(measured, BLACK, Mark::Dot));
        if self.points.iter().any(|p| p.latched_sides.is_some()) {
            keys.push(Key::new("latched: each roll's plateau", BLACK, Mark::Ring));
        }
        for (label, _, dash) in self.curves {
            let mark = if *dash { Mark::Dashed } else { Mark::Line };
            keys.push(Key::new(*label, GREY, mark));
        }
        keys
    }
    /// The panels' rows and columns: two columns when there are several.
    fn grid(&self) -> (usize, usize) {
        let n = crate::io::distinct(self.points.iter().map(|p| p.t_mm)).len();
        let cols = if n > 1 { 2 } else { 1 };
        (n.div_ceil(cols).max(1), cols)
    }
}

impl Figure for PlateauVsC<'_> {
    fn print(&self) -> Print {
        match self.grid() {
            (rows, 2) => Print::new(Width::Page, 22.0 + 58.0 * rows as f64),
            _ => Print::new(Width::Column, 85.0),
        }
    }

    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, plotters::coord::Shift>,
    ) -> Result<()> {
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
        let area = legend_band(root, self.title, &self.keys(&as_, ymax))?;
        let panels = area.split_evenly(self.grid());
        let same = |x: f64, y: f64| (x - y).abs() < 1e-9;
        for (panel, t) in panels.iter().zip(&ts) {
            let panel = captioned(panel, &format!("t_{{B}} = {t:.2} mm"))?;
            let mut chart = chart(
                &panel,
                cmin..cmax,
                0.0..ymax,
                "c (mm)",
                "plateau angle α (°)",
            )?;
            for (k, a) in as_.iter().enumerate() {
                let colour = series(k);
                for (_, curves, dash) in self.curves {
                    for curve in curves
                        .iter()
                        .filter(|m| same(m.a_mm, *a) && same(m.t_mm, *t))
                    {
                        let style = colour.mix(0.6).stroke_width(stroke(LINE_PT));
                        let pts = curve.points.iter().copied();
                        if *dash {
                            chart
                                .draw_series(DashedLineSeries::new(
                                    pts,
                                    px(4.0) as u32,
                                    px(2.5) as u32,
                                    style,
                                ))
                                .map_err(drawn)?;
                        } else {
                            chart
                                .draw_series(LineSeries::new(pts, style))
                                .map_err(drawn)?;
                        }
                    }
                }
                let here: Vec<&Plateau> = self
                    .points
                    .iter()
                    .filter(|p| same(p.t_mm, *t) && same(p.a_mm, *a) && p.deg.is_finite())
                    .collect();
                for p in &here {
                    match p.latched_sides {
                        Some(sides) => latched_point(&mut chart, p.c_mm, sides, colour)?,
                        None => point_with_bar(&mut chart, (p.c_mm, p.deg), p.sd_deg, colour)?,
                    }
                }
                trials(&mut chart, &here, colour)?;
            }
        }
        Ok(())
    }
}

struct PlateauVsT<'a>(&'a [RunSummary]);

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

impl Figure for PlateauVsT<'_> {
    fn print(&self) -> Print {
        Print::new(Width::Column, 80.0)
    }

    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, plotters::coord::Shift>,
    ) -> Result<()> {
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
        let mut keys: Vec<Key> = Stability::ALL
            .into_iter()
            .filter(|c| rows.iter().any(|r| r.class == *c))
            .map(|c| class_key(c.as_str().to_string(), c))
            .collect();
        if !thresholds.is_empty() {
            // Drawn only at a t_B where both classes were measured.
            keys.push(Key::new("threshold between the classes", BLACK, Mark::Line));
        }
        let area = legend_band(root, "plateau angle against t_{B}, by class", &keys)?;
        let mut chart = chart(
            &area,
            t0..t1,
            0.0..ymax,
            "t_{B} (mm)",
            "plateau angle α (°)",
        )?;
        for class in Stability::ALL {
            for r in rows
                .iter()
                .filter(|r| r.class == class && r.plateau().is_finite())
            {
                run_point(&mut chart, r.t_mm, r, class_colour(class))?;
            }
        }
        for (t, th) in thresholds {
            chart
                .draw_series(std::iter::once(PathElement::new(
                    vec![(t - 0.015, th), (t + 0.015, th)],
                    BLACK.stroke_width(stroke(1.2)),
                )))
                .map_err(drawn)?;
            chart
                .draw_series(std::iter::once(Text::new(
                    format!("{th:.1}°"),
                    (t + 0.017, th),
                    text::style(LEGEND_PT),
                )))
                .map_err(drawn)?;
        }
        Ok(())
    }
}

struct MeasuredVsPredicted<'a>(&'a [RunSummary]);

impl Figure for MeasuredVsPredicted<'_> {
    fn print(&self) -> Print {
        Print::new(Width::Column, 90.0)
    }

    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, plotters::coord::Shift>,
    ) -> Result<()> {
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
        let mut keys: Vec<Key> = Stability::ALL
            .into_iter()
            .filter(|c| rows.iter().any(|r| r.class == *c))
            .map(|c| class_key(format!("measured {}", c.as_str()), c))
            .collect();
        keys.push(Key::new("measured = predicted", GREY, Mark::Line));
        let area = legend_band(root, "measured plateau against the model's", &keys)?;
        let mut chart = chart(
            &area,
            0.0..m,
            0.0..m,
            "predicted quasi-static angle (°)",
            "measured plateau α (°)",
        )?;
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![(0.0, 0.0), (m, m)],
                BLACK.mix(0.5).stroke_width(stroke(0.5)),
            )))
            .map_err(drawn)?;
        for class in Stability::ALL {
            for r in rows.iter().filter(|r| r.class == class) {
                run_point(&mut chart, r.model_plateau(), r, class_colour(class))?;
            }
        }
        Ok(())
    }
}
