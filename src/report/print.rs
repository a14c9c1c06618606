//! The print geometry of every figure and its three files: a journal's
//! column (85 mm) or page (175 mm) width at 300 dpi, written as a PNG that
//! carries its resolution, an SVG sized in millimetres, and a PDF made from
//! that SVG with its text kept as text.

use crate::error::{Error, Result};
use plotters::prelude::*;
use std::path::Path;

/// The resolution figures are drawn at: a pixel is 1/300 inch in print.
pub const DPI: f64 = 300.0;

/// A figure's printed width.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Width {
    /// One column of a two-column journal page.
    Column,
    /// The full text width.
    Page,
}

impl Width {
    pub fn mm(self) -> f64 {
        match self {
            Width::Column => 85.0,
            Width::Page => 175.0,
        }
    }
}

/// A figure's printed size.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Print {
    pub width: Width,
    pub height_mm: f64,
}

impl Print {
    pub fn new(width: Width, height_mm: f64) -> Print {
        Print { width, height_mm }
    }

    /// The canvas in pixels at [`DPI`].
    pub fn pixels(self) -> (u32, u32) {
        let px = |mm: f64| (mm / 25.4 * DPI).round() as u32;
        (px(self.width.mm()), px(self.height_mm))
    }
}

/// Points (1/72 inch) in pixels at [`DPI`].
pub fn px(pt: f64) -> f64 {
    pt * DPI / 72.0
}

/// The size a plotters text style takes so that the text's em is `pt`
/// points in the SVG and the PDF: plotters writes a size divided by 1.24
/// as the SVG's font-size (in the PNG the em comes out about 6 % larger).
pub fn font_size(pt: f64) -> f64 {
    px(pt) * 1.24
}

/// A figure drawn at its print size on any plotters backend.
pub trait Figure {
    fn print(&self) -> Print;
    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, plotters::coord::Shift>,
    ) -> Result<()>;
}

const FONT_PATHS: [&str; 2] = [
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
];

/// The figure font (DejaVu Sans), registered with plotters once; an error
/// says how to install it.
pub fn font() -> Result<&'static [u8]> {
    static FONT: std::sync::OnceLock<std::result::Result<&'static [u8], String>> =
        std::sync::OnceLock::new();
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
        let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
        plotters::style::register_font("sans-serif", FontStyle::Normal, bytes)
            .map_err(|_| "the figure font does not load".to_string())?;
        Ok(bytes)
    })
    .clone()
    .map_err(Error::Internal)
}

/// Writes `<stem>.png` (300 dpi), `<stem>.svg` (sized in mm) and
/// `<stem>.pdf`, each atomically.
pub fn write_figure(stem: &Path, fig: &impl Figure) -> Result<()> {
    let font = font()?;
    let print = fig.print();
    let (w, h) = print.pixels();
    let png = stem.with_extension("png");
    let mut rgb = vec![255u8; 3 * w as usize * h as usize];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
        fig.draw(&root).map_err(in_file(&png))?;
        root.present().map_err(|e| in_file(&png)(drawn(e)))?;
    }
    crate::io::write_bytes(&png, &encode_png(&rgb, (w, h)).map_err(in_file(&png))?)?;
    let svg_path = stem.with_extension("svg");
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (w, h)).into_drawing_area();
        root.fill(&WHITE)
            .map_err(|e| in_file(&svg_path)(drawn(e)))?;
        fig.draw(&root).map_err(in_file(&svg_path))?;
        root.present().map_err(|e| in_file(&svg_path)(drawn(e)))?;
    }
    let svg = sized_in_mm(&svg, print);
    let pdf_path = stem.with_extension("pdf");
    let pdf = to_pdf(&svg, font).map_err(in_file(&pdf_path))?;
    crate::io::write_bytes(&svg_path, svg.as_bytes())?;
    crate::io::write_bytes(&pdf_path, &pdf)
}

/// An RGB canvas as PNG bytes with its resolution (pixels per metre).
fn encode_png(rgb: &[u8], (w, h): (u32, u32)) -> Result<Vec<u8>> {
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, w, h);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let per_metre = (DPI / 0.0254).round() as u32;
        enc.set_pixel_dims(Some(png::PixelDimensions {
            xppu: per_metre,
            yppu: per_metre,
            unit: png::Unit::Meter,
        }));
        let mut writer = enc.write_header().map_err(drawn)?;
        writer.write_image_data(rgb).map_err(drawn)?;
    }
    Ok(out)
}

/// The SVG's width and height in millimetres, its pixels kept as the
/// view box, so that it opens at its printed size.
fn sized_in_mm(svg: &str, print: Print) -> String {
    let (w, h) = print.pixels();
    svg.replacen(
        &format!("width=\"{w}\" height=\"{h}\""),
        &format!(
            "width=\"{}mm\" height=\"{}mm\"",
            print.width.mm(),
            print.height_mm
        ),
        1,
    )
}

/// The SVG as a one-page PDF at its printed size, the figure font
/// embedded.
/// An SVG page (sized in mm) as PDF, its text in the figure font: the one
/// PDF writer of the figures and the printable boards.
pub(super) fn svg_to_pdf(svg: &str) -> Result<Vec<u8>> {
    to_pdf(svg, font()?)
}

fn to_pdf(svg: &str, font: &'static [u8]) -> Result<Vec<u8>> {
    let mut options = svg2pdf::usvg::Options::default();
    let db = options.fontdb_mut();
    db.load_font_data(font.to_vec());
    let family = db
        .faces()
        .next()
        .and_then(|f| f.families.first().map(|n| n.0.clone()))
        .ok_or_else(|| Error::Internal("the figure font has no family name".into()))?;
    db.set_sans_serif_family(family);
    let tree = svg2pdf::usvg::Tree::from_str(svg, &options).map_err(drawn)?;
    // usvg reads millimetres at 96 px per inch; at 96 dpi the page is
    // the figure's printed size.
    let page = svg2pdf::PageOptions { dpi: 96.0 };
    svg2pdf::to_pdf(&tree, svg2pdf::ConversionOptions::default(), page).map_err(drawn)
}

/// A drawing error made one about the figure's file.
fn in_file(path: &Path) -> impl Fn(Error) -> Error + '_ {
    move |e| match e {
        Error::Draw(msg) => Error::bad_file(path, format!("drawing the figure: {msg}")),
        other => other,
    }
}

/// A plotters error as the library's.
pub fn drawn<E: std::fmt::Display>(e: E) -> Error {
    Error::Draw(e.to_string())
}
