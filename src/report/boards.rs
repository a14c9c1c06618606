//! Printable pages at true scale: each chessboard of a rig file, in SVG
//! (editable text) and PDF, with a white border of a square on every side
//! (the detector needs it), a caption saying what the board is, and a
//! 50 mm scale bar to check that the printer did not scale it; and the
//! plate markers (dots and lines of both plates, each plate's frame drawn
//! with its axes), to cut out and glue on the plates.
//!
//! The squares follow the rig's convention (and the synthetic rig's): the
//! board's origin is its first inner corner, x along its columns, y along
//! its rows, and the square just before the origin is black.

use crate::error::{Error, Result};
use crate::rig::{Board, Rig};
use std::fmt::Write;
use std::path::{Path, PathBuf};

/// A paper size.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Paper {
    A4,
    A3,
    Letter,
}

impl std::str::FromStr for Paper {
    type Err = Error;

    /// Parses `a4`, `a3` or `letter`.
    fn from_str(s: &str) -> Result<Paper> {
        match s.to_ascii_lowercase().as_str() {
            "a4" => Ok(Paper::A4),
            "a3" => Ok(Paper::A3),
            "letter" => Ok(Paper::Letter),
            _ => Err(Error::invalid(
                format!("paper '{s}'"),
                "expected a4, a3 or letter",
            )),
        }
    }
}

impl Paper {
    /// Portrait width and height (mm).
    fn size_mm(self) -> (f64, f64) {
        match self {
            Paper::A4 => (210.0, 297.0),
            Paper::A3 => (297.0, 420.0),
            Paper::Letter => (215.9, 279.4),
        }
    }

    fn name(self) -> &'static str {
        match self {
            Paper::A4 => "A4",
            Paper::A3 => "A3",
            Paper::Letter => "letter",
        }
    }
}

/// The length of the scale bar (mm).
pub const SCALE_BAR_MM: f64 = 50.0;
/// The page margin every printer keeps (mm).
const MARGIN_MM: f64 = 12.0;
/// Room for the caption above the board and the scale bar below it (mm).
const CAPTION_MM: f64 = 16.0;
const FOOTER_MM: f64 = 24.0;

/// One page: filled black rectangles and text, in mm from the top left.
#[derive(Debug, Clone, PartialEq)]
pub struct Sheet {
    pub width_mm: f64,
    pub height_mm: f64,
    /// x, y, width, height (mm).
    pub rects: Vec<[f64; 4]>,
    /// Filled discs: centre x, y and radius (mm).
    pub discs: Vec<[f64; 3]>,
    /// Filled polygons (mm): the plate markers' lines.
    pub polygons: Vec<Vec<[f64; 2]>>,
    /// Polygons filled light grey (mm): guides such as a frame's axes,
    /// too light for the marker detector.
    pub guides: Vec<Vec<[f64; 2]>>,
    /// x (left), y (baseline), size (pt), text.
    pub texts: Vec<(f64, f64, f64, String)>,
    /// Where the board's origin (its first inner corner) lies on the page (mm).
    pub origin_mm: [f64; 2],
    /// The scale bar's rectangle (one of `rects`).
    pub scale_bar: [f64; 4],
}

/// The board's page: the smallest orientation of `paper` that holds it,
/// or an error saying how large it is.
pub fn sheet(board: &Board, paper: Paper) -> Result<Sheet> {
    let s = board.square_mm;
    let [nc, nr] = board.inner_corners.map(|n| n as f64);
    // The squares span (nc + 1) x (nr + 1); a square of white around them.
    let (bw, bh) = ((nc + 3.0) * s, (nr + 3.0) * s);
    let (pw, ph) = paper.size_mm();
    let fits = |w: f64, h: f64| {
        bw <= w - 2.0 * MARGIN_MM && bh <= h - 2.0 * MARGIN_MM - CAPTION_MM - FOOTER_MM
    };
    let (w, h) = if fits(pw, ph) {
        (pw, ph)
    } else if fits(ph, pw) {
        (ph, pw)
    } else {
        return Err(Error::invalid(
            format!("board '{}'", board.name),
            format!(
                "{bw:.0} x {bh:.0} mm with its white border: it does not fit on {} \
                 with {MARGIN_MM} mm margins; choose a larger paper, or have it printed at that size",
                paper.name()
            ),
        ));
    };
    // The board centred in the room between caption and footer, on whole
    // millimetres.
    let left = (0.5 * (w - bw)).floor();
    let top = (MARGIN_MM + CAPTION_MM + 0.5 * (h - 2.0 * MARGIN_MM - CAPTION_MM - FOOTER_MM - bh))
        .floor();
    let origin = [left + 2.0 * s, top + 2.0 * s];
    let mut rects = Vec::new();
    for m in 0..=board.inner_corners[0] {
        for n in 0..=board.inner_corners[1] {
            if (m + n) % 2 == 0 {
                rects.push([
                    origin[0] + (m as f64 - 1.0) * s,
                    origin[1] + (n as f64 - 1.0) * s,
                    s,
                    s,
                ]);
            }
        }
    }
    let bar_y = h - MARGIN_MM - 8.0;
    let bar = scale_bar_rects(bar_y);
    let scale_bar = bar[0];
    rects.extend(bar);
    let texts = captions(board, paper, bar_y);
    Ok(Sheet {
        width_mm: w,
        height_mm: h,
        rects,
        discs: Vec::new(),
        polygons: Vec::new(),
        guides: Vec::new(),
        texts,
        origin_mm: origin,
        scale_bar,
    })
}

/// The scale bar at the foot of a page: its rectangle and the ticks each
/// 10 mm.
fn scale_bar_rects(bar_y: f64) -> Vec<[f64; 4]> {
    let mut r = vec![[MARGIN_MM, bar_y, SCALE_BAR_MM, 2.0]];
    for k in 0..=5 {
        r.push([MARGIN_MM + 10.0 * k as f64 - 0.2, bar_y - 3.0, 0.4, 3.0]);
    }
    r
}

/// A filled bar of width `w` from `a` to `b` (mm, page coordinates).
fn bar(a: [f64; 2], b: [f64; 2], w: f64) -> Vec<[f64; 2]> {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let n = dx.hypot(dy).max(1e-9);
    let (nx, ny) = (-dy / n * w / 2.0, dx / n * w / 2.0);
    vec![
        [a[0] + nx, a[1] + ny],
        [b[0] + nx, b[1] + ny],
        [b[0] - nx, b[1] - ny],
        [a[0] - nx, a[1] - ny],
    ]
}

/// An arrow of an axis from `o` along the unit page direction `d`.
fn arrow(o: [f64; 2], d: [f64; 2], len: f64) -> Vec<Vec<[f64; 2]>> {
    let tip = [o[0] + d[0] * len, o[1] + d[1] * len];
    let back = [tip[0] - d[0] * 2.5, tip[1] - d[1] * 2.5];
    let side = [-d[1] * 1.0, d[0] * 1.0];
    vec![
        bar(o, back, 0.3),
        vec![
            tip,
            [back[0] + side[0], back[1] + side[1]],
            [back[0] - side[0], back[1] - side[1]],
        ],
    ]
}

/// The page of the plate markers: the base plate's in the motion-plane
/// frame P and the top plate's in the top plate's frame T, each at true
/// scale around its frame's origin (x to the right, y up, 15 mm axes), with
/// a caption giving the sizes and distances to measure on the print.
pub fn marker_sheet(m: &crate::rig::Markers, paper: Paper) -> Result<Sheet> {
    let (w, h) = paper.size_mm();
    let bar_y = h - MARGIN_MM - 8.0;
    let mut sh = Sheet {
        width_mm: w,
        height_mm: h,
        rects: scale_bar_rects(bar_y),
        discs: Vec::new(),
        polygons: Vec::new(),
        guides: Vec::new(),
        texts: vec![
            (MARGIN_MM, MARGIN_MM + 5.0, 14.0, "tracker plate markers".to_string()),
            (
                MARGIN_MM,
                MARGIN_MM + 11.0,
                10.0,
                "print at 100 % (no \"fit to page\"); glue each plate's markers on so that its grey axes lie on the plate's frame".to_string(),
            ),
        ],
        origin_mm: [0.0, 0.0],
        scale_bar: scale_bar_rects(bar_y)[0],
    };
    sh.texts.push((
        MARGIN_MM + SCALE_BAR_MM + 4.0,
        bar_y + 2.0,
        10.0,
        format!("{SCALE_BAR_MM} mm: measure it ({} paper)", paper.name()),
    ));
    let room = (h - 2.0 * MARGIN_MM - CAPTION_MM - FOOTER_MM) / 2.0;
    let plates = [
        (&m.base, "base plate, frame P"),
        (&m.top, "top plate, frame T"),
    ];
    for (k, (plate, name)) in plates.into_iter().enumerate() {
        let top = MARGIN_MM + CAPTION_MM + k as f64 * room;
        draw_plate(&mut sh, plate, name, top, room)?;
    }
    Ok(sh)
}

/// One plate's markers centred in the band from `top` of height `room`.
fn draw_plate(
    sh: &mut Sheet,
    p: &crate::rig::PlateMarkers,
    name: &str,
    top: f64,
    room: f64,
) -> Result<()> {
    let r = p.dot_diameter_mm / 2.0;
    let xs = [
        p.dots[0][0],
        p.dots[1][0],
        p.line[0][0],
        p.line[1][0],
        0.0,
        15.0,
    ];
    let ys = [
        p.dots[0][1],
        p.dots[1][1],
        p.line[0][1],
        p.line[1][1],
        0.0,
        15.0,
    ];
    let span = |v: &[f64]| {
        let lo = v.iter().copied().fold(f64::INFINITY, f64::min) - r - 3.0;
        let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max) + r + 3.0;
        (lo, hi)
    };
    let ((x0, x1), (y0, y1)) = (span(&xs), span(&ys));
    if x1 - x0 > sh.width_mm - 2.0 * MARGIN_MM || y1 - y0 > room - 12.0 {
        return Err(Error::invalid(
            format!("the {name}'s markers"),
            format!(
                "{:.0} x {:.0} mm: they do not fit on half a page; choose a larger paper",
                x1 - x0,
                y1 - y0
            ),
        ));
    }
    // The frame's origin on the page: the markers' box centred; y up.
    let o = [
        0.5 * sh.width_mm - 0.5 * (x0 + x1),
        top + 10.0 + 0.5 * (room - 12.0) + 0.5 * (y0 + y1),
    ];
    let at = |q: [f64; 2]| [o[0] + q[0], o[1] - q[1]];
    for d in p.dots {
        let c = at(d);
        sh.discs.push([c[0], c[1], r]);
    }
    sh.polygons
        .push(bar(at(p.line[0]), at(p.line[1]), p.line_width_mm));
    sh.guides.extend(arrow(o, [1.0, 0.0], 15.0));
    sh.guides.extend(arrow(o, [0.0, -1.0], 15.0));
    sh.texts.push((o[0] + 15.5, o[1] + 1.2, 8.0, "x".into()));
    sh.texts.push((o[0] - 3.2, o[1] - 13.0, 8.0, "y".into()));
    let apart = (p.dots[1][0] - p.dots[0][0]).hypot(p.dots[1][1] - p.dots[0][1]);
    let length = (p.line[1][0] - p.line[0][0]).hypot(p.line[1][1] - p.line[0][1]);
    sh.texts.push((
        MARGIN_MM,
        top + 5.0,
        10.0,
        format!(
            "{name}: dots {} mm across, {} mm apart (centre to centre); line {} x {} mm",
            num(p.dot_diameter_mm),
            num(apart),
            num(length),
            num(p.line_width_mm)
        ),
    ));
    Ok(())
}

/// The page's texts: the board's name and grid, how to print it, and what
/// the scale bar (at `bar_y`) must measure.
fn captions(board: &Board, paper: Paper, bar_y: f64) -> Vec<(f64, f64, f64, String)> {
    let s = board.square_mm;
    let role = match board.role {
        crate::rig::BoardRole::Reference => "reference board (lies in the motion plane)",
        crate::rig::BoardRole::Calibration => "calibration board",
    };
    vec![
        (
            MARGIN_MM,
            MARGIN_MM + 5.0,
            14.0,
            format!(
                "tracker board '{}': {} x {} inner corners, {} mm squares",
                board.name, board.inner_corners[0], board.inner_corners[1], s
            ),
        ),
        (
            MARGIN_MM,
            MARGIN_MM + 11.0,
            10.0,
            format!("{role}; print at 100 % (no \"fit to page\"), glue flat"),
        ),
        (
            MARGIN_MM + SCALE_BAR_MM + 4.0,
            bar_y + 2.0,
            10.0,
            format!(
                "{SCALE_BAR_MM} mm: measure it; a square must measure {s} mm ({} paper)",
                paper.name()
            ),
        ),
    ]
}

fn num(x: f64) -> String {
    let t = format!("{x:.3}");
    t.trim_end_matches('0').trim_end_matches('.').to_string()
}

fn xml_escape(t: &str) -> String {
    t.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// The page as SVG, sized in millimetres (user units are mm).
pub fn to_svg(sh: &Sheet) -> String {
    let mut o = String::new();
    let (w, h) = (num(sh.width_mm), num(sh.height_mm));
    let _ = writeln!(
        o,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}mm" height="{h}mm" viewBox="0 0 {w} {h}">"#
    );
    let _ = writeln!(o, r#"<rect width="{w}" height="{h}" fill="white"/>"#);
    let _ = writeln!(o, r#"<g fill="black" shape-rendering="crispEdges">"#);
    for r in &sh.rects {
        let _ = writeln!(
            o,
            r#"<rect x="{}" y="{}" width="{}" height="{}"/>"#,
            num(r[0]),
            num(r[1]),
            num(r[2]),
            num(r[3])
        );
    }
    for [x, y, r] in &sh.discs {
        let _ = writeln!(
            o,
            r#"<circle cx="{}" cy="{}" r="{}"/>"#,
            num(*x),
            num(*y),
            num(*r)
        );
    }
    let polygons = |o: &mut String, polys: &[Vec<[f64; 2]>]| {
        for p in polys {
            let pts: Vec<String> = p
                .iter()
                .map(|q| format!("{},{}", num(q[0]), num(q[1])))
                .collect();
            let _ = writeln!(o, r#"<polygon points="{}"/>"#, pts.join(" "));
        }
    };
    polygons(&mut o, &sh.polygons);
    let _ = writeln!(o, "</g>");
    if !sh.guides.is_empty() {
        let _ = writeln!(o, r##"<g fill="#b3b3b3">"##);
        polygons(&mut o, &sh.guides);
        let _ = writeln!(o, "</g>");
    }
    for (x, y, pt, text) in &sh.texts {
        let _ = writeln!(
            o,
            r#"<text x="{}" y="{}" font-family="Helvetica, Arial, sans-serif" font-size="{}">{}</text>"#,
            num(*x),
            num(*y),
            num(pt * 25.4 / 72.0),
            xml_escape(text)
        );
    }
    o.push_str("</svg>\n");
    o
}

/// The name of the plate markers' page (`plate-markers.svg`, `.pdf`).
pub const MARKER_PAGE: &str = "plate-markers";

/// Writes `<board>.svg` and `<board>.pdf` into `out` for every board of
/// the rig, and the plate markers' page when the rig has markers; returns
/// the files written.
pub fn write_boards(rig: &Rig, out: &Path, paper: Paper) -> Result<Vec<PathBuf>> {
    if let Some(b) = rig.boards.iter().find(|b| {
        b.name.is_empty()
            || !b
                .name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
    }) {
        return Err(Error::invalid(
            format!("board name '{}'", b.name),
            "cannot name a file: use letters, digits, '-' and '_'",
        ));
    }
    if rig.boards.iter().any(|b| b.name == MARKER_PAGE) {
        return Err(Error::invalid(
            format!("board name '{MARKER_PAGE}'"),
            "is the plate markers' page: name the board otherwise",
        ));
    }
    let mut sheets: Vec<(&str, Sheet)> = rig
        .boards
        .iter()
        .map(|b| sheet(b, paper).map(|s| (b.name.as_str(), s)))
        .collect::<Result<_>>()?;
    if let Some(m) = &rig.markers {
        sheets.push((MARKER_PAGE, marker_sheet(m, paper)?));
    }
    let mut written = Vec::new();
    for (name, sh) in sheets {
        let svg = out.join(format!("{name}.svg"));
        crate::io::write_bytes(&svg, to_svg(&sh).as_bytes())?;
        let pdf = out.join(format!("{name}.pdf"));
        crate::io::write_bytes(&pdf, &super::print::svg_to_pdf(&to_svg(&sh))?)?;
        written.extend([svg, pdf]);
    }
    Ok(written)
}
