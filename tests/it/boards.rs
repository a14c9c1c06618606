//! `tracker boards`: each page, rendered from its SVG (librsvg) and from its
//! PDF (poppler's pdftoppm), holds a board our own detector finds, at the
//! stated square size; the 50 mm scale bar is 50 mm; the boards committed
//! under calibration/boards/ are what the command writes for
//! calibration/rig.toml. The plate markers' page prints each dot and line
//! at the rig file's size and place.

use crate::support;

use nalgebra::Vector2;
use opencv::prelude::*;
use tracker::calibration::{find_boards, Refine};
use tracker::report::boards::{
    marker_sheet, sheet, to_svg, write_boards, Paper, Sheet, MARKER_PAGE, SCALE_BAR_MM,
};
use tracker::rig::Rig;

/// Pixels per millimetre of the renderings (127 dpi).
const PX_PER_MM: f64 = 5.0;

fn rig() -> Rig {
    Rig::load(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/calibration/rig.toml"
    )))
    .unwrap()
    .into_inner()
}

/// The SVG page rendered at PX_PER_MM by librsvg's rsvg-convert (a
/// renderer independent of ours), as a grey image.
fn render_svg(sh: &Sheet, work: &std::path::Path) -> (usize, usize, Vec<u8>) {
    let (svg, png) = (work.join("page.svg"), work.join("page-svg.png"));
    std::fs::write(&svg, to_svg(sh)).unwrap();
    let (w, h) = (
        (sh.width_mm * PX_PER_MM).round() as u32,
        (sh.height_mm * PX_PER_MM).round() as u32,
    );
    let status = std::process::Command::new("rsvg-convert")
        .args(["-w", &w.to_string(), "-h", &h.to_string()])
        .args(["--background-color", "white", "-o"])
        .arg(&png)
        .arg(&svg)
        .status()
        .expect("rsvg-convert (librsvg2-bin) runs: scripts/setup.sh installs it");
    assert!(status.success(), "rsvg-convert failed on {}", svg.display());
    let img = tracker::source::read_gray(&png).unwrap();
    assert_eq!((img.cols() as u32, img.rows() as u32), (w, h));
    (w as usize, h as usize, img.data_bytes().unwrap().to_vec())
}

/// Finds board `i` of the rig in a rendered page and returns its mean
/// corner spacing (mm on the page) and where its first corner lies (mm).
fn measure(rig: &Rig, i: usize, (w, h, px): &(usize, usize, Vec<u8>)) -> (f64, Vector2<f64>) {
    let one = Rig {
        boards: vec![rig.boards[i].clone()],
        markers: None,
        rope: None,
    };
    let m = support::mat(px, *w, *h);
    let views = find_boards(&m, &one, &Refine::default()).unwrap();
    assert_eq!(views.len(), 1, "board '{}' not found", rig.boards[i].name);
    let c = &views[0].corners;
    let nc = rig.boards[i].inner_corners[0] as usize;
    let mut d = Vec::new();
    for (k, p) in c.iter().enumerate() {
        if (k + 1) % nc != 0 {
            d.push((c[k + 1] - p).norm());
        }
        if k + nc < c.len() {
            d.push((c[k + nc] - p).norm());
        }
    }
    let spacing = d.iter().sum::<f64>() / d.len() as f64 / PX_PER_MM;
    // Pixel centres: a page coordinate x mm is at pixel x * PX_PER_MM - 0.5.
    let first = c
        .iter()
        .fold(c[0], |m, p| if p.x + p.y < m.x + m.y { *p } else { m });
    (spacing, (first.add_scalar(0.5)) / PX_PER_MM)
}

/// The scale bar's length (mm) in a rendered page: the dark run along the
/// bar's middle row.
fn bar_length(sh: &Sheet, (w, _, px): &(usize, usize, Vec<u8>)) -> f64 {
    let bar = sh.scale_bar;
    let row = ((bar[1] + 0.5 * bar[3]) * PX_PER_MM) as usize;
    let line = &px[row * w..(row + 1) * w];
    // The first dark run (the caption beside the bar is text).
    let start = line.iter().position(|&v| v < 128).unwrap();
    let run = line[start..].iter().take_while(|&&v| v < 128).count();
    run as f64 / PX_PER_MM
}

#[test]
fn printed_boards_are_found_at_their_stated_size() {
    let rig = rig();
    let work = support::scratch("boards");
    let written = write_boards(&rig, &work, Paper::A4).unwrap();
    // Every board's page and the plate markers' page.
    assert_eq!(written.len(), 2 * rig.boards.len() + 2);
    for (i, b) in rig.boards.iter().enumerate() {
        let sh = sheet(b, Paper::A4).unwrap();
        let pdf = support::render_pdf(&work.join(format!("{}.pdf", b.name)), 127, &work);
        for (what, page) in [("svg", render_svg(&sh, &work)), ("pdf", pdf)] {
            let (spacing, first) = measure(&rig, i, &page);
            let rel = (spacing - b.square_mm).abs() / b.square_mm;
            assert!(
                rel < 0.001,
                "{} {what}: squares {spacing:.4} mm, stated {}",
                b.name,
                b.square_mm
            );
            let off = (first - Vector2::from(sh.origin_mm)).norm();
            assert!(
                off < 0.05,
                "{} {what}: first corner {off:.3} mm from the origin",
                b.name
            );
            let bar = bar_length(&sh, &page);
            eprintln!(
                "{} {what}: {spacing:.4} mm, first off {off:.3} mm, bar {bar:.2}",
                b.name
            );
            assert!(
                (bar - SCALE_BAR_MM).abs() <= 0.2,
                "{} {what}: scale bar {bar:.2} mm",
                b.name
            );
        }
    }
}

#[test]
fn committed_boards_are_what_the_command_writes() {
    let rig = rig();
    let work = support::scratch("boards-committed");
    for f in write_boards(&rig, &work, Paper::A4).unwrap() {
        let name = f.file_name().unwrap();
        let committed = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("calibration/boards")
            .join(name);
        assert_eq!(
            std::fs::read(&f).unwrap(),
            std::fs::read(&committed).unwrap_or_default(),
            "{} is stale: run `tracker boards`",
            committed.display()
        );
    }
}

#[test]
fn boards_that_do_not_fit_or_cannot_name_a_file_are_refused() {
    let mut rig = rig();
    rig.boards[1].square_mm = 25.0;
    let e = write_boards(&rig, &support::scratch("big"), Paper::A4)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("'left'") && e.contains("does not fit on A4"),
        "{e}"
    );
    // It fits on A3 in landscape.
    let sh = sheet(&rig.boards[1], Paper::A3).unwrap();
    assert!(sh.width_mm > sh.height_mm);
    let mut rig = self::rig();
    rig.boards[0].name = "../x".into();
    let e = write_boards(&rig, &support::scratch("name"), Paper::A4)
        .unwrap_err()
        .to_string();
    assert!(e.contains("cannot name a file"), "{e}");
}

/// The dark components of a rendered page (grey below 128; 4-connected):
/// each one's area (mm^2), centroid (mm, page coordinates) and extent
/// along x and y (mm).
fn dark_blobs((w, h, px): &(usize, usize, Vec<u8>)) -> Vec<(f64, Vector2<f64>, [f64; 2])> {
    let mut seen = vec![false; w * h];
    let mut blobs = Vec::new();
    for start in 0..w * h {
        if seen[start] || px[start] >= 128 {
            continue;
        }
        let (mut stack, mut pts) = (vec![start], Vec::new());
        seen[start] = true;
        while let Some(i) = stack.pop() {
            pts.push(((i % w) as f64, (i / w) as f64));
            let (x, y) = (i % w, i / w);
            let near = [
                (x > 0, i.wrapping_sub(1)),
                (x + 1 < *w, i + 1),
                (y > 0, i.wrapping_sub(*w)),
                (y + 1 < *h, i + w),
            ];
            for (ok, j) in near {
                if ok && !seen[j] && px[j] < 128 {
                    seen[j] = true;
                    stack.push(j);
                }
            }
        }
        let n = pts.len() as f64;
        let c = pts
            .iter()
            .fold(Vector2::zeros(), |a, p| a + Vector2::new(p.0, p.1))
            / n;
        let ext = |f: fn(&(f64, f64)) -> f64| {
            let v: Vec<f64> = pts.iter().map(f).collect();
            (v.iter().cloned().fold(f64::MIN, f64::max)
                - v.iter().cloned().fold(f64::MAX, f64::min)
                + 1.0)
                / PX_PER_MM
        };
        let area = n / (PX_PER_MM * PX_PER_MM);
        blobs.push((
            area,
            c.add_scalar(0.5) / PX_PER_MM,
            [ext(|p| p.0), ext(|p| p.1)],
        ));
    }
    blobs
}

#[test]
fn the_plate_markers_page_prints_every_marker_at_its_size_and_place() {
    let rig = rig();
    let m = rig.markers.as_ref().unwrap();
    let sh = marker_sheet(m, Paper::A4).unwrap();
    let work = support::scratch("markers-page");
    write_boards(&rig, &work, Paper::A4).unwrap();
    let pdf = support::render_pdf(&work.join(format!("{MARKER_PAGE}.pdf")), 127, &work);
    for (what, page) in [("svg", render_svg(&sh, &work)), ("pdf", pdf)] {
        let blobs = dark_blobs(&page);
        for (plate, disc) in [(&m.base, &sh.discs[0..2]), (&m.top, &sh.discs[2..4])] {
            let r = plate.dot_diameter_mm / 2.0;
            let mut found = Vec::new();
            for d in disc {
                let want = Vector2::new(d[0], d[1]);
                let (area, c, ext) = blobs
                    .iter()
                    .min_by(|a, b| (a.1 - want).norm().total_cmp(&(b.1 - want).norm()))
                    .unwrap();
                let area_err = (area / (std::f64::consts::PI * r * r) - 1.0).abs();
                eprintln!("{what}: dot at {:.3} mm from its place, area {area_err:.4} off, {:.2} x {:.2} mm", (c - want).norm(), ext[0], ext[1]);
                assert!(
                    (c - want).norm() < 0.05,
                    "{what}: a dot {:.3} mm off",
                    (c - want).norm()
                );
                assert!(area_err < 0.02, "{what}: a dot's area {area_err:.3} off");
                found.push(*c);
            }
            // The distance between the dots, as the rig file has it.
            let apart =
                (plate.dots[1][0] - plate.dots[0][0]).hypot(plate.dots[1][1] - plate.dots[0][1]);
            let measured = (found[1] - found[0]).norm();
            assert!(
                (measured - apart).abs() < 0.05,
                "{what}: dots {measured:.3} mm apart, stated {apart}"
            );
        }
        // The lines: the two blobs of their length and width.
        for plate in [&m.base, &m.top] {
            let len =
                (plate.line[1][0] - plate.line[0][0]).hypot(plate.line[1][1] - plate.line[0][1]);
            let hit = blobs.iter().any(|(area, _, ext)| {
                (ext[1] - len).abs() < 0.3
                    && (ext[0] - plate.line_width_mm).abs() < 0.3
                    && (area / (len * plate.line_width_mm) - 1.0).abs() < 0.05
            });
            assert!(hit, "{what}: no line of {len} x {} mm", plate.line_width_mm);
        }
        let bar = bar_length(&sh, &page);
        assert!(
            (bar - SCALE_BAR_MM).abs() <= 0.2,
            "{what}: scale bar {bar:.2} mm"
        );
    }
}
