//! Figures (PNG and SVG, plotters) and reports: they draw what they are
//! given and compute nothing. Text is drawn with the DejaVu Sans font that
//! `scripts/setup.sh` installs.

mod calibration;
mod campaign;
mod model;
mod run;

pub use calibration::{residuals_figure, Residuals};
pub use campaign::{campaign_figures, campaign_html};
pub use model::{write_design, write_grid, GridFigure, SweepFigure};
pub use run::AngleFigure;

use crate::error::{Error, Result};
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

/// A chart with its caption and labelled axes: the set-up every figure
/// shares (smaller margins under a small caption, for panels).
#[allow(clippy::too_many_arguments)]
fn chart<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, plotters::coord::Shift>,
    caption: impl AsRef<str>,
    size: u32,
    x: std::ops::Range<f64>,
    y: std::ops::Range<f64>,
    x_desc: &str,
    y_desc: &str,
) -> std::result::Result<
    ChartContext<
        'a,
        DB,
        Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
    >,
    String,
> {
    let (margin, xa, ya) = if size < 18 { (8, 30, 40) } else { (12, 40, 50) };
    let mut c = ChartBuilder::on(area)
        .caption(caption.as_ref(), ("sans-serif", size))
        .margin(margin)
        .x_label_area_size(xa)
        .y_label_area_size(ya)
        .build_cartesian_2d(x, y)
        .map_err(s)?;
    c.configure_mesh()
        .x_desc(x_desc)
        .y_desc(y_desc)
        .draw()
        .map_err(s)?;
    Ok(c)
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

/// The chart's legend, in a light box.
fn legend<'a, DB: DrawingBackend + 'a>(
    chart: &mut ChartContext<
        'a,
        DB,
        Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
    >,
) -> std::result::Result<(), String> {
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(s)
}

fn s<E: std::fmt::Display>(e: E) -> String {
    e.to_string()
}
