//! Figures (plotters; PNG, SVG and PDF at a journal's column or page
//! width) and reports: they draw what they are given and compute nothing.
//! Text is drawn with the DejaVu Sans font that `scripts/setup.sh`
//! installs.

pub mod boards;
mod calibration;
mod campaign;
mod compliance;
mod html;
mod model;
mod overlay;
mod print;
mod run;
mod selfsense;
mod text;

pub use calibration::Residuals;
pub use campaign::{campaign_figures, fit_figure, Plateau};
pub use compliance::ComplianceFigure;
pub use html::{campaign_html, LeftOut};
pub use model::{write_design, write_grid, GridFigure, SweepFigure};
pub use overlay::{inspection_png, write_overlay, CROSS_BGR};
pub use print::{write_figure, Figure, Print, Width};
pub use run::{AngleFigure, ModelLevels};
pub use selfsense::SelfsenseFigure;

use crate::error::Result;
use crate::protocol::Stability;
use plotters::coord::ranged1d::Ranged;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::text_anchor::HPos;
use print::{drawn, px};
use text::{LABEL_PT, LEGEND_PT, TICK_PT, TITLE_PT};

/// A stroke `pt` points wide, in whole pixels.
fn stroke(pt: f64) -> u32 {
    px(pt).round().max(1.0) as u32
}

/// A marker's radius of `pt` points, in pixels.
fn radius(pt: f64) -> i32 {
    px(pt).round().max(1.0) as i32
}

/// A data point's radius (pt).
const DOT_PT: f64 = 1.6;
/// A data line's width (pt).
const LINE_PT: f64 = 0.8;
/// About how many ticks the y axis gets; the x axis gets one per
/// [`X_TICK_PT`] of its width.
const Y_TICKS: usize = 6;
const X_TICK_PT: f64 = 36.0;

/// The chart type every figure draws on.
type Chart<'a, DB> = ChartContext<
    'a,
    DB,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

/// `area` with `caption` drawn across its top: the area left below.
fn captioned<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    caption: &str,
) -> Result<DrawingArea<DB, plotters::coord::Shift>> {
    let h = px(1.8 * LABEL_PT) as i32;
    let (top, rest) = area.split_vertically(h);
    let w = top.dim_in_pixel().0 as i32;
    text::draw(&top, caption, LABEL_PT, (w / 2, h / 2), HPos::Center)?;
    Ok(rest)
}

/// The ticks' labels on one axis and the widest of them (px).
fn ticks<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    range: std::ops::Range<f64>,
    n: usize,
) -> (usize, i32) {
    let d = text::decimals(range.clone(), n);
    let widest = RangedCoordf64::from(range)
        .key_points(n)
        .iter()
        .map(|v| text::width(area, &text::tick(*v, d), TICK_PT))
        .max()
        .unwrap_or(0);
    (d, widest)
}

/// A chart with labelled axes filling `area`: the set-up every figure
/// shares (a light grid of major lines only, ticks with the decimals
/// they need, room for every label). `x_desc` may hold subscripts
/// (`t_{B}`).
fn chart<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, plotters::coord::Shift>,
    x: std::ops::Range<f64>,
    y: std::ops::Range<f64>,
    x_desc: &str,
    y_desc: &str,
) -> Result<Chart<'a, DB>> {
    let x_ticks = ((area.dim_in_pixel().0 as f64 / px(X_TICK_PT)) as usize).clamp(4, 12);
    let (xd, x_widest) = ticks(area, x.clone(), x_ticks);
    let (yd, y_widest) = ticks(area, y.clone(), Y_TICKS);
    let tick_h = px(TICK_PT);
    let label_h = px(LABEL_PT);
    let mut c = ChartBuilder::on(area)
        .margin_top(px(3.0) as i32)
        .margin_left(px(2.0) as i32)
        .margin_right((x_widest / 2 + px(3.0) as i32).max(px(6.0) as i32))
        .margin_bottom(px(2.0) as i32)
        .x_label_area_size((tick_h * 1.6 + label_h * 1.5) as i32)
        .y_label_area_size(y_widest + (px(4.0) + label_h * 1.6) as i32)
        .build_cartesian_2d(x, y)
        .map_err(drawn)?;
    c.configure_mesh()
        .y_desc(y_desc)
        .axis_desc_style(text::style(LABEL_PT))
        .label_style(text::style(TICK_PT))
        .x_label_formatter(&|v| text::tick(*v, xd))
        .y_label_formatter(&|v| text::tick(*v, yd))
        .bold_line_style(BLACK.mix(0.12))
        .light_line_style(TRANSPARENT)
        .x_labels(x_ticks)
        .y_labels(Y_TICKS)
        .draw()
        .map_err(drawn)?;
    let (xr, yr) = c.plotting_area().get_pixel_range();
    let base = area.get_base_pixel();
    let at = (
        (xr.start + xr.end) / 2 - base.0,
        yr.end - base.1 + (tick_h * 1.5 + label_h * 0.8) as i32,
    );
    text::draw(area, x_desc, LABEL_PT, at, HPos::Center)?;
    Ok(c)
}

/// How a legend entry is drawn.
#[derive(Clone, Copy)]
enum Mark {
    Dot,
    /// A hollow dot.
    Ring,
    Triangle,
    Line,
    Dashed,
    /// A thick dotted bar.
    Dotted,
    Band,
    Cross,
}

/// One legend entry; its label may hold subscripts (`t_{B}`).
struct Key {
    label: String,
    colour: RGBColor,
    mark: Mark,
}

impl Key {
    fn new(label: impl Into<String>, colour: RGBColor, mark: Mark) -> Key {
        Key {
            label: label.into(),
            colour,
            mark,
        }
    }
}

/// A legend mark's width (pt) and the gap after it and after its label.
const MARK_PT: f64 = 11.0;
const GAP_PT: f64 = 3.0;

/// A legend key's mark, [`MARK_PT`] wide from `x`, centred on `y`.
fn draw_mark<DB: DrawingBackend>(
    top: &DrawingArea<DB, plotters::coord::Shift>,
    k: &Key,
    (x, y): (i32, i32),
) -> Result<()> {
    let c = k.colour;
    let w = px(MARK_PT) as i32;
    let mid = (x + w / 2, y);
    match k.mark {
        Mark::Dot => top.draw(&Circle::new(mid, radius(DOT_PT), c.filled())),
        Mark::Ring => top.draw(&Circle::new(
            mid,
            radius(DOT_PT),
            c.stroke_width(stroke(0.6)),
        )),
        Mark::Triangle => top.draw(&TriangleMarker::new(mid, radius(2.0), c.filled())),
        Mark::Line => top.draw(&PathElement::new(
            vec![(x, y), (x + w, y)],
            c.stroke_width(stroke(1.2)),
        )),
        Mark::Dashed => top
            .draw(&PathElement::new(
                vec![(x, y), (x + 3 * w / 8, y)],
                c.stroke_width(stroke(LINE_PT)),
            ))
            .and_then(|_| {
                top.draw(&PathElement::new(
                    vec![(x + 5 * w / 8, y), (x + w, y)],
                    c.stroke_width(stroke(LINE_PT)),
                ))
            }),
        Mark::Dotted => {
            let d = px(1.6) as i32;
            (0..w / (2 * d) + 1)
                .map(|i| x + 2 * i * d)
                .filter(|x0| x0 + d <= x + w)
                .try_for_each(|x0| {
                    top.draw(&PathElement::new(
                        vec![(x0, y), (x0 + d, y)],
                        c.stroke_width(stroke(1.6)),
                    ))
                })
        }
        Mark::Band => {
            let hh = px(0.35 * LEGEND_PT) as i32;
            top.draw(&Rectangle::new(
                [(x, y - hh), (x + w, y + hh)],
                c.mix(0.3).filled(),
            ))
        }
        Mark::Cross => top.draw(&Cross::new(
            mid,
            radius(DOT_PT),
            c.stroke_width(stroke(0.5)),
        )),
    }
    .map_err(drawn)
}

/// Draws the figure's title and its legend in a band across the top of
/// `root`, outside the data, and returns the area left for the chart(s).
/// Entries wrap onto as many rows as they need.
fn legend_band<DB: DrawingBackend>(
    root: &DrawingArea<DB, plotters::coord::Shift>,
    title: &str,
    keys: &[Key],
) -> Result<DrawingArea<DB, plotters::coord::Shift>> {
    let row = px(1.7 * LEGEND_PT) as i32;
    let width = root.dim_in_pixel().0 as i32;
    let lines = wrap(root, title, TITLE_PT, width - px(8.0) as i32);
    let line_h = px(1.35 * TITLE_PT) as i32;
    let title_h = if lines.is_empty() {
        0
    } else {
        line_h * lines.len() as i32 + px(0.6 * TITLE_PT) as i32
    };
    let (left, mark, gap) = (px(4.0) as i32, px(MARK_PT) as i32, px(GAP_PT) as i32);
    let entry_w = |k: &Key| mark + gap + text::width(root, &k.label, LEGEND_PT) + 3 * gap;
    let mut rows: Vec<Vec<&Key>> = vec![Vec::new()];
    let mut x = left;
    for k in keys {
        let w = entry_w(k);
        if x + w > width - left && !rows.last().is_some_and(|r| r.is_empty()) {
            rows.push(Vec::new());
            x = left;
        }
        rows.last_mut().expect("one row").push(k);
        x += w;
    }
    let band = title_h
        + if keys.is_empty() {
            0
        } else {
            row * rows.len() as i32 + px(2.0) as i32
        };
    let (top, rest) = root.split_vertically(band as u32);
    for (i, line) in lines.iter().enumerate() {
        let y = px(0.3 * TITLE_PT) as i32 + line_h * i as i32 + line_h / 2;
        text::draw(&top, line, TITLE_PT, (width / 2, y), HPos::Center)?;
    }
    for (r, entries) in rows.iter().enumerate() {
        let y = title_h + row * r as i32 + row / 2;
        let mut x = left;
        for k in entries {
            draw_mark(&top, k, (x, y))?;
            text::draw(&top, &k.label, LEGEND_PT, (x + mark + gap, y), HPos::Left)?;
            x += entry_w(k);
        }
    }
    Ok(rest)
}

/// `label` broken at spaces into lines at most `max` pixels wide at `pt`.
fn wrap<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    label: &str,
    pt: f64,
    max: i32,
) -> Vec<String> {
    let mut lines: Vec<String> = Vec::new();
    for word in label.split_whitespace() {
        match lines.last_mut() {
            Some(line) if text::width(area, &format!("{line} {word}"), pt) <= max => {
                line.push(' ');
                line.push_str(word);
            }
            _ => lines.push(word.to_string()),
        }
    }
    lines
}

/// A dashed horizontal level from `x0` to `x1`.
fn dashed<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    (x0, x1): (f64, f64),
    y: f64,
    colour: RGBColor,
) -> Result<()> {
    chart
        .draw_series(DashedLineSeries::new(
            [(x0, y), (x1, y)],
            px(4.0) as u32,
            px(2.5) as u32,
            colour.stroke_width(stroke(LINE_PT)),
        ))
        .map_err(drawn)?;
    Ok(())
}

/// Okabe and Ito's colour-blind-safe palette, without its yellow (too
/// light on white): series colours.
const SERIES: [RGBColor; 7] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(86, 180, 233),
    RGBColor(230, 159, 0),
    RGBColor(0, 0, 0),
];

/// Reference lines and model curves drawn in one colour.
const GREY: RGBColor = RGBColor(120, 120, 120);

/// The `k`-th series colour.
fn series(k: usize) -> RGBColor {
    SERIES[k % SERIES.len()]
}

/// The colour of a stability class, the same in every figure.
fn class_colour(class: Stability) -> RGBColor {
    match class {
        Stability::Monostable => SERIES[0],
        Stability::Bistable => SERIES[1],
        Stability::Latched => SERIES[3],
        Stability::Unclear => RGBColor(130, 130, 130),
    }
}
