//! One frame, inspected (`tracker inspect`): every dark blob the
//! whole-frame search considered, each accepted one named by the marker it
//! is, each other one with the reason it was not taken, and for every
//! marker not found where it should have been and the nearest rejected
//! blob there. The first thing to run on a new rig when "markers not found".

use super::geometry::{line_ends, PlaneMap};
use super::plates::{find_plates, fit_layout, identify, PlateFound};
use crate::detection::{self, Blob, Candidate, Expected, Gray, Kind};
use crate::kinematics;
use crate::rig::{Markers, PlateMarkers};
use nalgebra::Vector2;

/// The six markers, as `inspect` names them.
pub const MARKERS: [&str; 6] = [
    "base_dot_left",
    "base_dot_right",
    "base_line",
    "top_dot_left",
    "top_dot_right",
    "top_line",
];

/// What one considered blob turned out to be.
#[derive(Debug, Clone, PartialEq)]
pub enum Label {
    /// The marker of this index into `MARKERS`.
    Marker(usize),
    /// A marker's shape, but in no plate's layout.
    Stray,
    /// Not a marker's shape: why.
    Rejected(String),
}

/// One marker's finding.
#[derive(Debug, Clone)]
pub struct MarkerFinding {
    /// Where it was found (px), if it was.
    pub found: Option<Vector2<f64>>,
    /// Where its plate's other markers put it (px), when it was not found
    /// and they were enough to tell.
    pub expected: Option<Vector2<f64>>,
    /// For a missing marker: what is there instead.
    pub note: String,
}

/// A frame's inspection.
#[derive(Debug, Clone)]
pub struct Inspection {
    pub expected: Expected,
    pub blobs: Vec<(Candidate, Label)>,
    pub markers: [MarkerFinding; 6],
}

/// A plate found in part: its line and one dot, in the layout's order
/// where that dot is `dot` (0 or 1); the other dot's predicted position
/// (px).
struct Partial {
    dot: usize,
    blobs: [Blob; 2],
    missing_px: Vector2<f64>,
    residual: f64,
}

/// The best partial plate of layout `m` among the blobs (a line and one
/// dot fitted with the line's ends), not using `taken`.
fn partial_plate(
    blobs: &[Blob],
    map: &PlaneMap,
    m: &PlateMarkers,
    mirror: bool,
    taken: &[Blob],
) -> Option<Partial> {
    let free = |b: &&Blob| !taken.iter().any(|t| t.x == b.x && t.y == b.y);
    let layout = kinematics::layout(m);
    let mut best: Option<Partial> = None;
    for l in blobs.iter().filter(|b| b.kind == Kind::Line).filter(free) {
        // The line's ends, either way round (one frame gives no hint of the
        // plate's rotation).
        let e = line_ends(l, map, m, &nalgebra::Matrix2::identity());
        for d in blobs.iter().filter(|b| b.kind == Kind::Dot).filter(free) {
            for dot in 0..2 {
                for ends in [e, [e[1], e[0]]] {
                    let from = [layout[dot], layout[2], layout[3]];
                    let to = [map.to_plane(Vector2::new(d.x, d.y)), ends[0], ends[1]];
                    let (pose, residual) = kinematics::fit(&from, &to, mirror);
                    if residual < 1.0 && best.as_ref().is_none_or(|p| residual < p.residual) {
                        best = Some(Partial {
                            dot,
                            blobs: [*d, *l],
                            missing_px: map.to_image(pose.apply(layout[1 - dot])),
                            residual,
                        });
                    }
                }
            }
        }
    }
    best
}

/// Inspects one frame: see the module's doc.
pub(super) fn inspect(img: &Gray, map: &PlaneMap, markers: &Markers, e: Expected) -> Inspection {
    let cands = detection::candidates(img, &e);
    let shaped: Vec<Blob> = cands
        .iter()
        .filter(|c| c.verdict.is_ok())
        .map(|c| c.blob)
        .collect();
    let mirror = map.mirrored();
    let mut markers_found: [MarkerFinding; 6] = std::array::from_fn(|_| MarkerFinding {
        found: None,
        expected: None,
        note: String::new(),
    });
    let plates = whole_plates(&shaped, map, markers);
    let mut named: Vec<(Blob, usize)> = Vec::new();
    for (p, plate) in plates.iter().enumerate() {
        if let Some(f) = plate {
            // In the order of its own layout (the dots' order follows the fit).
            let m = if p == 0 { &markers.base } else { &markers.top };
            let fit = fit_layout(f.blobs, map, m, mirror);
            for k in 0..3 {
                named.push((fit.blobs[k], 3 * p + k));
            }
        }
    }
    for p in (0..2).filter(|&p| plates[p].is_none()) {
        let m = if p == 0 { &markers.base } else { &markers.top };
        let taken: Vec<Blob> = named.iter().map(|n| n.0).collect();
        match partial_plate(&shaped, map, m, mirror, &taken) {
            Some(part) => {
                named.push((part.blobs[0], 3 * p + part.dot));
                named.push((part.blobs[1], 3 * p + 2));
                markers_found[3 * p + 1 - part.dot].expected = Some(part.missing_px);
            }
            None => {
                for k in 0..3 {
                    markers_found[3 * p + k].note =
                        "its plate was not found (fewer than a line and a dot in its layout)"
                            .into();
                }
            }
        }
    }
    for (b, k) in &named {
        markers_found[*k].found = Some(Vector2::new(b.x, b.y));
    }
    let blobs: Vec<(Candidate, Label)> = cands
        .into_iter()
        .map(|c| {
            let label = match (
                &c.verdict,
                named
                    .iter()
                    .find(|n| n.0.x == c.blob.x && n.0.y == c.blob.y),
            ) {
                (_, Some((_, k))) => Label::Marker(*k),
                (Ok(_), None) => Label::Stray,
                (Err(why), None) => Label::Rejected(why.clone()),
            };
            (c, label)
        })
        .collect();
    for f in markers_found.iter_mut().filter(|f| f.found.is_none()) {
        if let Some(at) = f.expected {
            f.note = why_missing(at, &blobs, 3.0 * e.dot_radius);
        }
    }
    Inspection {
        expected: e,
        blobs,
        markers: markers_found,
    }
}

/// The whole plates among the marker-shaped blobs, base then top.
fn whole_plates(shaped: &[Blob], map: &PlaneMap, markers: &Markers) -> [Option<PlateFound>; 2] {
    let mirror = map.mirrored();
    match identify(shaped, map, markers, markers.beam_length_mm) {
        // The default layouts are congruent, and one frame shows no motion:
        // the base is the plate lower in the image, as analyse decides a
        // run without motion.
        Some((b, t)) if mean_y(&b) >= mean_y(&t) => [Some(b), Some(t)],
        Some((b, t)) => [Some(t), Some(b)],
        None => {
            // One plate whole at most: the base if its layout fits, else the top.
            let b = find_plates(shaped, map, &markers.base, mirror)
                .into_iter()
                .next();
            let t = find_plates(shaped, map, &markers.top, mirror)
                .into_iter()
                .find(|t| b.as_ref().is_none_or(|b| !shares(b, t)));
            match (b, t) {
                (Some(b), Some(t)) if t.residual < b.residual => [None, Some(t)],
                (Some(b), _) => [Some(b), None],
                (None, t) => [None, t],
            }
        }
    }
}

/// Why a marker expected at `at` was not found: the nearest blob that is
/// not a marker within `reach` px and what became of it, or that there is
/// none.
fn why_missing(at: Vector2<f64>, blobs: &[(Candidate, Label)], reach: f64) -> String {
    let near = blobs
        .iter()
        .filter(|(_, l)| !matches!(l, Label::Marker(_)))
        .map(|(c, l)| ((Vector2::new(c.blob.x, c.blob.y) - at).norm(), l))
        .min_by(|a, b| a.0.total_cmp(&b.0));
    let what = |l: &Label| match l {
        Label::Rejected(why) => format!("rejected: {why}"),
        _ => "marker-shaped, but it did not fit the plate's layout".to_string(),
    };
    match near {
        Some((d, l)) if d < reach => {
            format!("the nearest dark blob, {d:.1} px away, {}", what(l))
        }
        Some((d, l)) => format!(
            "no dark blob within {reach:.0} px (covered, out of view, or under 40 grey levels \
             of contrast); the nearest, {d:.0} px away, {}",
            what(l)
        ),
        None => format!("no dark blob within {reach:.0} px, nor anywhere else"),
    }
}

fn mean_y(p: &PlateFound) -> f64 {
    p.blobs.iter().map(|b| b.y).sum::<f64>() / 3.0
}

fn shares(a: &PlateFound, b: &PlateFound) -> bool {
    a.blobs
        .iter()
        .any(|x| b.blobs.iter().any(|y| x.x == y.x && x.y == y.y))
}

/// The inspection as a text table: the expected sizes, each marker's
/// finding, then every blob considered.
pub fn table(ins: &Inspection) -> String {
    let e = &ins.expected;
    let mut t = format!(
        "expected: dots {:.1} px across, lines {:.1} px long and {:.1} px wide\n\n",
        2.0 * e.dot_radius,
        e.line_length,
        e.line_width
    );
    t += "marker             found at (px)        note\n";
    for (k, f) in ins.markers.iter().enumerate() {
        let at = match (f.found, f.expected) {
            (Some(p), _) => format!("{:8.2} {:8.2}", p.x, p.y),
            (None, Some(p)) => format!("missing (expected {:.0} {:.0})", p.x, p.y),
            (None, None) => "missing".to_string(),
        };
        t += &format!("{:<18} {:<20} {}\n", MARKERS[k], at, f.note);
    }
    t += "\nblob      x        y   area px  length px  width px  verdict\n";
    for (n, (c, l)) in ins.blobs.iter().enumerate() {
        let b = &c.blob;
        let verdict = match l {
            Label::Marker(k) => MARKERS[*k].to_string(),
            Label::Stray => "marker-shaped, in no plate's layout".to_string(),
            Label::Rejected(why) => format!("rejected: {why}"),
        };
        t += &format!(
            "{n:>4} {:8.1} {:8.1} {:9.1} {:10.1} {:9.1}  {verdict}\n",
            b.x, b.y, b.area, b.major, b.minor
        );
    }
    t
}
