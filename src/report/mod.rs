//! Figures (PNG and SVG, plotters) and reports: they draw what they are
//! given and compute nothing. Text is drawn with the DejaVu Sans font that
//! `scripts/setup.sh` installs.

pub mod boards;
mod calibration;
mod campaign;
mod compliance;
mod html;
mod model;
mod overlay;
mod run;

pub use calibration::{residuals_figure, Residuals};
pub use campaign::{campaign_figures, fit_figure, Plateau};
pub use compliance::ComplianceFigure;
pub use html::campaign_html;
pub use model::{write_design, write_grid, GridFigure, SweepFigure};
pub use overlay::{inspection_png, write_overlay, CROSS_BGR};
pub use run::{AngleFigure, ModelLevels};

use crate::error::{Error, Result};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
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
    .map_err(Error::Internal)
}

/// A drawing error made one about the figure's file.
fn plot_err(path: &Path) -> impl Fn(Error) -> Error + '_ {
    move |e| match e {
        Error::Draw(msg) => Error::bad_file(path, format!("drawing the figure: {msg}")),
        other => other,
    }
}

/// A figure that can be drawn on any plotters backend.
pub trait Figure {
    fn size(&self) -> (u32, u32) {
        (900, 560)
    }
    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, plotters::coord::Shift>,
    ) -> Result<()>;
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
            root.fill(&WHITE).map_err(|e| plot_err(&png)(drawn(e)))?;
            fig.draw(&root).map_err(plot_err(&png))?;
            root.present().map_err(|e| plot_err(&png)(drawn(e)))?;
        }
        std::fs::rename(&tmp_png, tmp).map_err(|e| Error::io(&png, e))
    })?;
    let svg = stem.with_extension("svg");
    let mut text = String::new();
    {
        let root = SVGBackend::with_string(&mut text, size).into_drawing_area();
        root.fill(&WHITE).map_err(|e| plot_err(&svg)(drawn(e)))?;
        fig.draw(&root).map_err(plot_err(&svg))?;
        root.present().map_err(|e| plot_err(&svg)(drawn(e)))?;
    }
    crate::io::write_bytes(&svg, text.as_bytes())
}

/// Text sizes that survive a figure scaled into one column of a
/// two-column paper (a 900 px figure printed 85 mm wide).
const TITLE_PT: u32 = 22;
const LABEL_PT: u32 = 18;
const TICK_PT: u32 = 16;

/// The chart type every figure draws on.
type Chart<'a, DB> = ChartContext<
    'a,
    DB,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

/// A chart with its caption and labelled axes: the set-up every figure
/// shares (a light grid of major lines only; smaller margins and text
/// under a small caption, for panels).
#[allow(clippy::too_many_arguments)]
fn chart<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, plotters::coord::Shift>,
    caption: impl AsRef<str>,
    size: u32,
    x: std::ops::Range<f64>,
    y: std::ops::Range<f64>,
    x_desc: &str,
    y_desc: &str,
) -> Result<Chart<'a, DB>> {
    let panel = size < TITLE_PT;
    let (margin, xa, ya) = if panel { (8, 44, 56) } else { (14, 52, 66) };
    let (label, tick) = if panel {
        (LABEL_PT - 2, TICK_PT - 2)
    } else {
        (LABEL_PT, TICK_PT)
    };
    let mut b = ChartBuilder::on(area);
    if !caption.as_ref().is_empty() {
        b.caption(caption.as_ref(), ("sans-serif", size));
    }
    let mut c = b
        .margin(margin)
        .x_label_area_size(xa)
        .y_label_area_size(ya)
        .build_cartesian_2d(x, y)
        .map_err(drawn)?;
    c.configure_mesh()
        .x_desc(x_desc)
        .y_desc(y_desc)
        .axis_desc_style(("sans-serif", label))
        .label_style(("sans-serif", tick))
        .bold_line_style(BLACK.mix(0.12))
        .light_line_style(TRANSPARENT)
        .x_labels(8)
        .y_labels(7)
        .draw()
        .map_err(drawn)?;
    Ok(c)
}

/// How a legend entry is drawn.
#[derive(Clone, Copy)]
enum Mark {
    Dot,
    Triangle,
    Line,
    Dashed,
    Band,
    Cross,
}

/// One legend entry.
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

/// A legend key's mark, 24 px wide from `x`, centred on `y`.
fn draw_mark<DB: DrawingBackend>(
    top: &DrawingArea<DB, plotters::coord::Shift>,
    k: &Key,
    (x, y): (i32, i32),
) -> Result<()> {
    let c = k.colour;
    match k.mark {
        Mark::Dot => top.draw(&Circle::new((x + 12, y), 6, c.filled())),
        Mark::Triangle => top.draw(&TriangleMarker::new((x + 12, y), 7, c.filled())),
        Mark::Line => top.draw(&PathElement::new(
            vec![(x, y), (x + 24, y)],
            c.stroke_width(3),
        )),
        Mark::Dashed => top
            .draw(&PathElement::new(
                vec![(x, y), (x + 9, y)],
                c.stroke_width(2),
            ))
            .and_then(|_| {
                top.draw(&PathElement::new(
                    vec![(x + 15, y), (x + 24, y)],
                    c.stroke_width(2),
                ))
            }),
        Mark::Band => top.draw(&Rectangle::new(
            [(x, y - 8), (x + 24, y + 8)],
            c.mix(0.3).filled(),
        )),
        Mark::Cross => top.draw(&Cross::new((x + 12, y), 6, c.stroke_width(2))),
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
    const ROW: i32 = 28;
    let title_h = if title.is_empty() {
        0
    } else {
        TITLE_PT as i32 + 16
    };
    let width = root.dim_in_pixel().0 as i32;
    let text_w = |k: &Key| (k.label.chars().count() as f64 * 0.56 * TICK_PT as f64) as i32;
    let mut rows: Vec<Vec<&Key>> = vec![Vec::new()];
    let mut x = 20;
    for k in keys {
        let w = 30 + text_w(k) + 24;
        if x + w > width - 10 && !rows.last().is_some_and(|r| r.is_empty()) {
            rows.push(Vec::new());
            x = 20;
        }
        rows.last_mut().expect("one row").push(k);
        x += w;
    }
    let band = title_h
        + if keys.is_empty() {
            0
        } else {
            ROW * rows.len() as i32 + 8
        };
    let (top, rest) = root.split_vertically(band as u32);
    let centred = |size: u32, h: HPos| {
        ("sans-serif", size)
            .into_font()
            .into_text_style(root)
            .pos(Pos::new(h, VPos::Center))
    };
    if !title.is_empty() {
        top.draw(&Text::new(
            title.to_string(),
            (width / 2, 8 + TITLE_PT as i32 / 2),
            centred(TITLE_PT, HPos::Center),
        ))
        .map_err(drawn)?;
    }
    let font = centred(TICK_PT, HPos::Left);
    for (r, row) in rows.iter().enumerate() {
        let y = title_h + 6 + ROW * r as i32 + ROW / 2;
        let mut x = 20;
        for k in row {
            draw_mark(&top, k, (x, y))?;
            top.draw(&Text::new(k.label.clone(), (x + 30, y), font.clone()))
                .map_err(drawn)?;
            x += 30 + text_w(k) + 24;
        }
    }
    Ok(rest)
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
            10,
            6,
            colour.stroke_width(2),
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
fn class_colour(class: &str) -> RGBColor {
    match class {
        "monostable" => SERIES[0],
        "bistable" => SERIES[1],
        "latched" => SERIES[3],
        _ => RGBColor(130, 130, 130),
    }
}

/// A plotters error as the library's.
fn drawn<E: std::fmt::Display>(e: E) -> Error {
    Error::Draw(e.to_string())
}
