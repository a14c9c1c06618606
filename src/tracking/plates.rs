//! The plates among a frame's blobs: each plate's layout fitted to its dots
//! and line, and which plate is the base and which the top.

use super::geometry::{line_ends, PlaneMap};
use crate::detection::{Blob, Kind};
use crate::kinematics::{self, Rigid};
use crate::rig::{Markers, PlateMarkers};
use nalgebra::{Matrix2, Vector2};

/// A candidate plate: dots and line found together in the layout's shape.
#[derive(Debug, Clone, Copy)]
pub(super) struct PlateFound {
    pub(super) blobs: [Blob; 3],
    pub(super) residual: f64,
}

/// A plate's four measured fit points (board frame, mm): its dot centres
/// and its line's ends.
pub(super) fn plate_points(
    blobs: &[Blob; 3],
    map: &PlaneMap,
    m: &PlateMarkers,
    hint: &Matrix2<f64>,
) -> [Vector2<f64>; 4] {
    let [a, b] = line_ends(&blobs[2], map, m, hint);
    [
        map.to_plane(Vector2::new(blobs[0].x, blobs[0].y)),
        map.to_plane(Vector2::new(blobs[1].x, blobs[1].y)),
        a,
        b,
    ]
}

/// One plate fitted in one frame: its blobs (dot, dot, line, in the
/// layout's order), the plate frame to board frame, the RMS residual (mm)
/// and the four measured fit points (board frame, mm).
#[derive(Debug, Clone, Copy)]
pub(super) struct PlateFit {
    pub(super) blobs: [Blob; 3],
    pub(super) pose: Rigid,
    pub(super) residual: f64,
    pub(super) points: [Vector2<f64>; 4],
}

/// Fits layout `m` to three blobs (dot, dot, line) in either dot order,
/// keeping the better. The dots alone give the rotation hint for the sign
/// of the line's direction.
pub(super) fn fit_layout(
    bl: [Blob; 3],
    map: &PlaneMap,
    m: &PlateMarkers,
    mirror: bool,
) -> PlateFit {
    let layout = kinematics::layout(m);
    [[bl[0], bl[1], bl[2]], [bl[1], bl[0], bl[2]]]
        .into_iter()
        .map(|bl| {
            let d = [
                map.to_plane(Vector2::new(bl[0].x, bl[0].y)),
                map.to_plane(Vector2::new(bl[1].x, bl[1].y)),
            ];
            let (r, _) = kinematics::fit(&layout[..2], &d, mirror);
            let points = plate_points(&bl, map, m, &r.r);
            let (pose, residual) = kinematics::fit(&layout, &points, mirror);
            PlateFit {
                blobs: bl,
                pose,
                residual,
                points,
            }
        })
        .min_by(|x, y| x.residual.total_cmp(&y.residual))
        .expect("two orders")
}

/// All plates of layout `m` among the blobs, best first.
pub(super) fn find_plates(
    blobs: &[Blob],
    map: &PlaneMap,
    m: &PlateMarkers,
    mirror: bool,
) -> Vec<PlateFound> {
    let dots: Vec<&Blob> = blobs.iter().filter(|b| b.kind == Kind::Dot).collect();
    let lines: Vec<&Blob> = blobs.iter().filter(|b| b.kind == Kind::Line).collect();
    let sep = (Vector2::from(m.dots[0]) - Vector2::from(m.dots[1])).norm();
    let mut out = Vec::new();
    for i in 0..dots.len() {
        for j in i + 1..dots.len() {
            let (a, b) = (
                map.to_plane(Vector2::new(dots[i].x, dots[i].y)),
                map.to_plane(Vector2::new(dots[j].x, dots[j].y)),
            );
            if ((a - b).norm() / sep - 1.0).abs() > 0.15 {
                continue;
            }
            for l in &lines {
                let f = fit_layout([*dots[i], *dots[j], **l], map, m, mirror);
                if f.residual < 1.0 {
                    out.push(PlateFound {
                        blobs: f.blobs,
                        residual: f.residual,
                    });
                }
            }
        }
    }
    out.sort_by(|a, b| a.residual.total_cmp(&b.residual));
    out
}

/// Identifies base and top plates among the blobs of one frame. Which is
/// which follows from the layouts: each plate's line lies on a known side of
/// its dots relative to the other plate, never from image position.
pub(super) fn identify(
    blobs: &[Blob],
    map: &PlaneMap,
    markers: &Markers,
    beam_mm: f64,
) -> Option<(PlateFound, PlateFound)> {
    let mirror = map.mirrored();
    let bases = find_plates(blobs, map, &markers.base, mirror);
    let tops = find_plates(blobs, map, &markers.top, mirror);
    let mid = |m: &PlateMarkers| (Vector2::from(m.dots[0]) + Vector2::from(m.dots[1])) / 2.0;
    let line_mid = |m: &PlateMarkers| (Vector2::from(m.line[0]) + Vector2::from(m.line[1])) / 2.0;
    // At rest T is at (0, beam) in P.
    let top_mid_p = mid(&markers.top) + Vector2::new(0.0, beam_mm);
    let d = top_mid_p - mid(&markers.base);
    let base_side = (line_mid(&markers.base) - mid(&markers.base))
        .dot(&d)
        .signum();
    let top_side = (line_mid(&markers.top) - mid(&markers.top))
        .dot(&-d)
        .signum();
    let side = |p: &PlateFound, other: &PlateFound| {
        let c = |q: &PlateFound, k: usize| Vector2::new(q.blobs[k].x, q.blobs[k].y);
        let m = map.to_plane((c(p, 0) + c(p, 1)) / 2.0);
        let o = map.to_plane((c(other, 0) + c(other, 1)) / 2.0);
        (map.to_plane(c(p, 2)) - m).dot(&(o - m)).signum()
    };
    let mut best: Option<(f64, PlateFound, PlateFound)> = None;
    for b in &bases {
        for t in &tops {
            let shared = b
                .blobs
                .iter()
                .any(|x| t.blobs.iter().any(|y| x.x == y.x && x.y == y.y));
            if shared {
                continue;
            }
            if side(b, t) != base_side || side(t, b) != top_side {
                continue;
            }
            let score = b.residual + t.residual;
            if best.as_ref().map(|x| score < x.0).unwrap_or(true) {
                best = Some((score, *b, *t));
            }
        }
    }
    best.map(|(_, b, t)| (b, t))
}
