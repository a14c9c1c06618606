//! `tracker analyse`, the measurement: finds the six plate markers by shape
//! in the first usable frame, tracks them frame to frame in small windows
//! (constant-velocity prediction, whole-frame search to re-acquire), maps
//! them into the motion plane through the calibration and turns them into
//! the top plate's pose per frame. A frame with a marker missing or a poor
//! fit is flagged, never filled in.

mod inspect;
mod live;
mod points;

pub use inspect::{table as inspection_table, Inspection, Label, MarkerFinding, MARKERS};
pub use live::{Live, LiveGeometry, LivePose};
pub use points::{MarkerRow, MARKER_NAMES};

use crate::source::{self, Source};

use crate::calibration::{CameraFile, PlaneFix};
use crate::camera::Intrinsics;
use crate::detection::{self, Blob, Expected, Gray, Kind, Scratch};
use crate::error::{Error, Result};
use crate::kinematics::{self, Rigid};
use crate::rig::{Markers, PlateMarkers, Rig};
use nalgebra::{Matrix2, Vector2, Vector3};
use opencv::prelude::*;
use serde::Serialize;
use std::path::Path;

/// Tracking options.
#[derive(Debug, Clone)]
pub struct Options {
    /// A frame whose top-plate fit residual exceeds this (mm) is flagged.
    pub max_residual_mm: f64,
    /// Frames searched for the markers before giving up.
    pub search_frames: usize,
    /// Frame rate assumed for a folder of stills.
    pub stills_fps: f64,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            max_residual_mm: 0.3,
            search_frames: 30,
            stills_fps: 30.0,
        }
    }
}

/// One frame's result.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Row {
    pub frame: usize,
    pub t_s: f64,
    pub alpha_deg: f64,
    pub x_mm: f64,
    pub y_mm: f64,
    /// One standard deviation of the pose from this frame's own pixel
    /// noise (README, "Uncertainty"); NaN where the pose is.
    pub alpha_sd_deg: f64,
    pub x_sd_mm: f64,
    pub y_sd_mm: f64,
    pub residual_mm: f64,
    pub markers_found: u32,
    pub ok: bool,
}

/// A whole run's track.
#[derive(Debug, Clone, Serialize)]
pub struct Track {
    pub video: String,
    pub frames: usize,
    pub fps: f64,
    pub frames_flagged: usize,
    /// Marker sizes expected from the calibration (pixels).
    pub expected_dot_diameter_px: f64,
    pub expected_line_length_px: f64,
    /// Marker sizes seen (median over frames, pixels).
    pub seen_dot_diameter_px: f64,
    pub seen_line_length_px: f64,
    pub calibration: String,
    pub base_angle_deg: f64,
    /// The base plate frame P's origin in the reference board's frame (mm).
    pub base_origin_mm: [f64; 2],
    pub base_residual_mm: f64,
    /// How the base plate was told from the top plate.
    pub identified_by: String,
    pub processing_s: f64,
    pub frames_per_second: f64,
    /// Set when the video ended early (truncated): where and why.
    pub stopped: Option<String>,
    /// The tool, command, inputs (video, rig) and calibration.
    pub provenance: crate::io::Provenance,
    /// Systematic angle errors shared by every frame, not in
    /// `alpha_sd_deg` (deg, one sd): the base pose's fixed-pattern part,
    /// and the calibration's own stated angle uncertainty.
    pub base_alpha_sd_deg: f64,
    pub calibration_alpha_sd_deg: f64,
    #[serde(skip)]
    pub rows: Vec<Row>,
    /// Eight rows per frame (`MARKER_NAMES`).
    #[serde(skip)]
    pub markers: Vec<MarkerRow>,
}

/// The image-to-plane geometry of a calibration.
struct PlaneMap {
    intr: Intrinsics,
    plane: PlaneFix,
}

impl PlaneMap {
    fn to_plane(&self, px: Vector2<f64>) -> Vector2<f64> {
        self.plane.image_to_plane(&self.intr, px)
    }

    fn to_image(&self, p: Vector2<f64>) -> Vector2<f64> {
        let pose = self.plane.pose();
        self.intr
            .project(pose.r * Vector3::new(p.x, p.y, 0.0) + pose.t)
    }

    /// Whether P (Z towards the camera) is the plane frame mirrored: true
    /// when the plane frame's z axis points away from the camera, as a
    /// chessboard's does seen from the front.
    fn mirrored(&self) -> bool {
        self.plane.pose().r[(2, 2)] > 0.0
    }

    /// Pixels per millimetre around an image point.
    fn scale_at(&self, px: Vector2<f64>) -> f64 {
        let p = self.to_plane(px);
        (self.to_image(p + Vector2::new(1.0, 0.0)) - self.to_image(p)).norm()
    }
}

/// Where a point of the motion plane P (mm) lands in the distorted image,
/// through the calibration and a run's base pose (`track.json`'s
/// `base_angle_deg` and `base_origin_mm`). None without a motion plane.
pub fn project_p(
    cam: &CameraFile,
    base_angle_deg: f64,
    base_origin_mm: [f64; 2],
    p: Vector2<f64>,
) -> Option<Vector2<f64>> {
    let map = PlaneMap {
        intr: cam.intrinsics,
        plane: cam.plane.clone()?,
    };
    let base = Rigid::from_parts(
        base_angle_deg.to_radians(),
        map.mirrored(),
        Vector2::from(base_origin_mm),
    );
    Some(map.to_image(base.apply(p)))
}

/// A candidate plate: dots and line found together in the layout's shape.
#[derive(Debug, Clone, Copy)]
struct PlateFound {
    blobs: [Blob; 3],
    residual: f64,
}

/// A plate's four measured fit points (board frame, mm): its dot centres
/// and its line's ends.
fn plate_points(
    blobs: &[Blob; 3],
    map: &PlaneMap,
    m: &PlateMarkers,
    hint: &Matrix2<f64>,
) -> [Vector2<f64>; 4] {
    let [a, b] = points::line_ends(&blobs[2], map, m, hint);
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
struct PlateFit {
    blobs: [Blob; 3],
    pose: Rigid,
    residual: f64,
    points: [Vector2<f64>; 4],
}

/// Fits layout `m` to three blobs (dot, dot, line) in either dot order,
/// keeping the better. The dots alone give the rotation hint for the sign
/// of the line's direction.
fn fit_layout(bl: [Blob; 3], map: &PlaneMap, m: &PlateMarkers, mirror: bool) -> PlateFit {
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
fn find_plates(blobs: &[Blob], map: &PlaneMap, m: &PlateMarkers, mirror: bool) -> Vec<PlateFound> {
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
fn identify(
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

/// A marker's tracking state.
#[derive(Debug, Clone, Copy)]
struct MarkerTrack {
    kind: Kind,
    /// Sharp contrast seen at acquisition.
    contrast: f64,
    last: Vector2<f64>,
    velocity: Vector2<f64>,
    missing: usize,
}

impl MarkerTrack {
    fn predict(&self) -> Vector2<f64> {
        self.last + self.velocity * (1 + self.missing) as f64
    }
}

/// Per-frame measurements before the base pose is known.
struct Measured {
    row: Row,
    /// The six markers: plate A's dots and line, then plate B's.
    blobs: [Option<Blob>; 6],
}

/// Fits layout `m` to plate `plate`'s blobs in every frame where all
/// three were found; both dot orders are tried.
fn fit_frames(
    measured: &[Measured],
    plate: usize,
    m: &PlateMarkers,
    map: &PlaneMap,
    mirror: bool,
) -> Vec<Option<PlateFit>> {
    measured
        .iter()
        .map(|f| {
            let b = &f.blobs[plate * 3..plate * 3 + 3];
            Some(fit_layout([b[0]?, b[1]?, b[2]?], map, m, mirror))
        })
        .collect()
}

/// A robust mean of angles (radians): the median of their differences from
/// the first, so that angles near +-180 degrees do not split.
fn median_angle(v: &[f64]) -> f64 {
    let Some(&first) = v.first() else {
        return f64::NAN;
    };
    let wrap = |a: f64| {
        (a + std::f64::consts::PI).rem_euclid(2.0 * std::f64::consts::PI) - std::f64::consts::PI
    };
    let mut d: Vec<f64> = v.iter().map(|a| wrap(a - first)).collect();
    first + kinematics::median(&mut d)
}

/// Spread (degrees) of a plate's rotation over the frames.
fn spread_deg(fits: &[Option<PlateFit>]) -> f64 {
    let a: Vec<f64> = fits.iter().flatten().map(|f| f.pose.angle()).collect();
    let m = median_angle(&a);
    a.iter()
        .map(|x| (x - m).sin().abs().asin().to_degrees())
        .fold(0.0, f64::max)
}

/// The frame-to-frame tracker: the six marker tracks (plate A's dots and
/// line, then plate B's), the detector's scratch buffers, and what it has
/// measured so far.
struct Tracker<'a> {
    map: &'a PlaneMap,
    markers: &'a Markers,
    expected: Expected,
    mirror: bool,
    scratch: Scratch,
    tracks: Option<[MarkerTrack; 6]>,
    measured: Vec<Measured>,
    /// Frames before the markers were found.
    pending: Vec<Row>,
    dot_sizes: Vec<f64>,
    line_sizes: Vec<f64>,
}

impl<'a> Tracker<'a> {
    fn new(map: &'a PlaneMap, markers: &'a Markers, expected: Expected) -> Tracker<'a> {
        Tracker {
            map,
            markers,
            expected,
            mirror: map.mirrored(),
            scratch: Scratch::default(),
            tracks: None,
            measured: Vec::new(),
            pending: Vec::new(),
            dot_sizes: Vec::new(),
            line_sizes: Vec::new(),
        }
    }

    /// One frame: acquires the markers if they are not yet, else tracks
    /// them and re-acquires a lost plate.
    fn frame(&mut self, img: &Gray, blank: Row) {
        if self.tracks.is_none() && !self.acquire(img) {
            self.pending.push(blank);
            return;
        }
        let found = self.track(img, blank.frame);
        let row = Row {
            markers_found: found.iter().filter(|f| f.is_some()).count() as u32,
            ..blank
        };
        self.measured.push(Measured { row, blobs: found });
    }

    /// The markers of frame `index` once acquired: each tracked in its
    /// window, a plate whose layout broke dropped, a lost plate
    /// re-acquired.
    fn track(&mut self, img: &Gray, index: usize) -> [Option<Blob>; 6] {
        let mut found = self.step(img);
        for plate in 0..2 {
            let broken = !self.consistent(plate, &found);
            if broken {
                // Two tracks on one blob, or one on a stray: the plate is
                // lost, whatever the windows found.
                let tr = self.tracks.as_mut().expect("acquired");
                for k in 0..3 {
                    found[plate * 3 + k] = None;
                    tr[plate * 3 + k].missing = tr[plate * 3 + k].missing.max(3);
                }
            }
            self.reacquire(img, plate, index, broken, &mut found);
        }
        found
    }

    /// Finds both plates by shape in the whole frame and starts their
    /// tracks, each marker with the sharp contrast of its own window.
    fn acquire(&mut self, img: &Gray) -> bool {
        let expected = self.expected;
        let blobs = detection::find_all(img, &expected);
        let beam = self.markers.beam_length_mm;
        let Some((b, t)) = identify(&blobs, self.map, self.markers, beam) else {
            return false;
        };
        let scratch = &mut self.scratch;
        let mut mk = |bl: &Blob| {
            let half = 2.2 * expected.dot_radius + 0.5 * expected.line_length;
            let contrast = detection::find_near(
                img, bl.kind, &expected, bl.x, bl.y, half, 2.0, None, scratch,
            )
            .map(|b| b.contrast)
            .unwrap_or(bl.contrast);
            MarkerTrack {
                kind: bl.kind,
                contrast,
                last: Vector2::new(bl.x, bl.y),
                velocity: Vector2::zeros(),
                missing: 0,
            }
        };
        self.tracks = Some([
            mk(&b.blobs[0]),
            mk(&b.blobs[1]),
            mk(&b.blobs[2]),
            mk(&t.blobs[0]),
            mk(&t.blobs[1]),
            mk(&t.blobs[2]),
        ]);
        true
    }

    /// Each marker in a small window around its constant-velocity
    /// prediction, then in a larger one around where it was last.
    fn step(&mut self, img: &Gray) -> [Option<Blob>; 6] {
        let expected = self.expected;
        let mut found: [Option<Blob>; 6] = [None; 6];
        let tr = self.tracks.as_mut().expect("acquired");
        for (k, t) in tr.iter_mut().enumerate() {
            let p = t.predict();
            let speed = t.velocity.norm();
            let size = match t.kind {
                Kind::Dot => 2.2 * expected.dot_radius,
                Kind::Line => 0.5 * expected.line_length + 2.0 * expected.line_width,
            };
            let mut half = size + 0.6 * speed + 4.0;
            // Motion blur lengthens a marker by at most its motion in a frame.
            let blur = speed + 2.0;
            let c = Some(t.contrast);
            let scratch = &mut self.scratch;
            let mut b =
                detection::find_near(img, t.kind, &expected, p.x, p.y, half, blur, c, scratch);
            if b.is_none() {
                half = 2.0 * half + 4.0 * speed;
                b = detection::find_near(
                    img, t.kind, &expected, t.last.x, t.last.y, half, blur, c, scratch,
                );
            }
            match b {
                Some(bl) => {
                    let now = Vector2::new(bl.x, bl.y);
                    t.velocity = if t.missing == 0 {
                        now - t.last
                    } else {
                        Vector2::zeros()
                    };
                    t.last = now;
                    t.missing = 0;
                    found[k] = Some(bl);
                    match bl.kind {
                        Kind::Dot => self.dot_sizes.push(bl.major),
                        Kind::Line => self.line_sizes.push(bl.major),
                    }
                }
                None => t.missing += 1,
            }
        }
        found
    }

    /// Whether the markers found for `plate` keep its layout: the
    /// distances between its dots and its line's centre, in the plane,
    /// within 15 % (at least a dot's diameter) of the rig file's. A fast
    /// swing can pull both dot windows onto one dot; this catches it.
    fn consistent(&self, plate: usize, found: &[Option<Blob>; 6]) -> bool {
        let m = if plate == 0 {
            &self.markers.base
        } else {
            &self.markers.top
        };
        let v = |p: [f64; 2]| Vector2::new(p[0], p[1]);
        let layout = [
            v(m.dots[0]),
            v(m.dots[1]),
            (v(m.line[0]) + v(m.line[1])) / 2.0,
        ];
        let seen: Vec<Option<Vector2<f64>>> = (0..3)
            .map(|k| found[plate * 3 + k].map(|b| self.map.to_plane(Vector2::new(b.x, b.y))))
            .collect();
        for (i, j) in [(0, 1), (0, 2), (1, 2)] {
            if let (Some(a), Some(b)) = (seen[i], seen[j]) {
                let want = (layout[i] - layout[j]).norm();
                if ((a - b).norm() - want).abs() > (0.15 * want).max(m.dot_diameter_mm) {
                    return false;
                }
            }
        }
        true
    }

    /// Re-acquires a plate lost for three frames or more by a whole-frame
    /// search (every fifth frame, or at once when its layout just broke),
    /// never taking the other plate's markers (the layouts may be
    /// congruent).
    fn reacquire(
        &mut self,
        img: &Gray,
        plate: usize,
        index: usize,
        broken: bool,
        found: &mut [Option<Blob>; 6],
    ) {
        let tr = self.tracks.as_mut().expect("acquired");
        let lost = (0..3).any(|k| tr[plate * 3 + k].missing >= 3);
        if !lost || !(broken || index.is_multiple_of(5)) {
            return;
        }
        let blobs = detection::find_all(img, &self.expected);
        let m = if plate == 0 {
            &self.markers.base
        } else {
            &self.markers.top
        };
        let last = (tr[plate * 3].last + tr[plate * 3 + 1].last) / 2.0;
        let other: Vec<Vector2<f64>> = (0..3).map(|k| tr[(1 - plate) * 3 + k].last).collect();
        let clear = 2.0 * self.expected.dot_radius;
        let centre = |p: &PlateFound| {
            (Vector2::new(p.blobs[0].x + p.blobs[1].x, p.blobs[0].y + p.blobs[1].y) / 2.0 - last)
                .norm()
        };
        let near = find_plates(&blobs, self.map, m, self.mirror)
            .into_iter()
            .filter(|p| {
                p.blobs.iter().all(|b| {
                    other
                        .iter()
                        .all(|o| (Vector2::new(b.x, b.y) - o).norm() > clear)
                })
            })
            .min_by(|a, b| centre(a).total_cmp(&centre(b)));
        if let Some(p) = near {
            for k in 0..3 {
                let bl = p.blobs[k];
                tr[plate * 3 + k] = MarkerTrack {
                    kind: bl.kind,
                    contrast: tr[plate * 3 + k].contrast,
                    last: Vector2::new(bl.x, bl.y),
                    velocity: Vector2::zeros(),
                    missing: 0,
                };
                found[plate * 3 + k] = Some(bl);
            }
        }
    }

    /// The rows of every frame: which plate is the base (the one that does
    /// not move; with no motion at all, the one lower in the image), its
    /// pose (the median over frames), and the top plate's pose relative to
    /// it, flagged where its fit is poor. Returns the rows, the base pose,
    /// its fit residual and the rule that told the plates apart.
    fn poses(self, video: &Path, max_residual: f64) -> Result<Poses> {
        let (map, markers, mirror) = (self.map, self.markers, self.mirror);
        let tr = self.tracks.as_ref().expect("acquired");
        let fits_a = fit_frames(&self.measured, 0, &markers.base, map, mirror);
        let fits_b = fit_frames(&self.measured, 1, &markers.base, map, mirror);
        let (sa, sb) = (spread_deg(&fits_a), spread_deg(&fits_b));
        let (base_plate, identified_by) = if sa.max(sb) >= 0.5 {
            (if sa <= sb { 0 } else { 1 }, "motion")
        } else {
            (
                if tr[0].last.y >= tr[3].last.y { 0 } else { 1 },
                "image orientation (no motion seen)",
            )
        };
        let base_fits = if base_plate == 0 { fits_a } else { fits_b };
        let top_fits = fit_frames(&self.measured, 1 - base_plate, &markers.top, map, mirror);
        let bases: Vec<&PlateFit> = base_fits.iter().flatten().collect();
        if bases.is_empty() {
            return Err(Error::bad_file(
                video,
                "the base plate's markers were never measured together",
            ));
        }
        let med = |f: &dyn Fn(&PlateFit) -> f64| {
            let mut v: Vec<f64> = bases.iter().map(|b| f(b)).collect();
            kinematics::median(&mut v)
        };
        let angles: Vec<f64> = bases.iter().map(|b| b.pose.angle()).collect();
        let base = Rigid::from_parts(
            median_angle(&angles),
            mirror,
            Vector2::new(med(&|b| b.pose.t.x), med(&|b| b.pose.t.y)),
        );
        let base_residual = med(&|b| b.residual);
        let to_p = base.inverse();
        let mut marker_rows: Vec<MarkerRow> = Vec::with_capacity(8 * self.measured.len());
        for r in &self.pending {
            marker_rows.extend(points::none_found(r.frame));
        }
        let mut rows: Vec<Row> = self.pending;
        let mut top_hint = base.r;
        let point_var = points::point_variance(&top_fits);
        let (base_var, base_fixed) =
            points::base_covariance(&base_fits, map, &markers.base, mirror);
        for (k, ((m, top), basef)) in self
            .measured
            .iter()
            .zip(&top_fits)
            .zip(&base_fits)
            .enumerate()
        {
            let mut row = m.row;
            let plate = |p: usize| &m.blobs[p * 3..p * 3 + 3];
            marker_rows.extend(points::plate_rows(
                row.frame,
                0,
                basef.as_ref(),
                plate(base_plate),
                map,
                &markers.base,
                &to_p,
                &base.r,
            ));
            marker_rows.extend(points::plate_rows(
                row.frame,
                4,
                top.as_ref(),
                plate(1 - base_plate),
                map,
                &markers.top,
                &to_p,
                &top_hint,
            ));
            if let Some(top) = top {
                top_hint = top.pose.r;
                let pose = Rigid {
                    r: to_p.r * top.pose.r,
                    t: to_p.apply(top.pose.t),
                };
                row.residual_mm = top.residual;
                row.ok = top.residual <= max_residual;
                if row.ok {
                    let cov = points::pose_covariance(top, map, &markers.top, mirror, point_var[k])
                        + base_var;
                    let ct = to_p.r * cov.fixed_view::<2, 2>(1, 1) * to_p.r.transpose();
                    row.alpha_deg = pose.angle().to_degrees();
                    row.x_mm = pose.t.x;
                    row.y_mm = pose.t.y;
                    row.alpha_sd_deg = cov[(0, 0)].sqrt().to_degrees();
                    row.x_sd_mm = ct[(0, 0)].sqrt();
                    row.y_sd_mm = ct[(1, 1)].sqrt();
                }
            }
            rows.push(row);
        }
        let mut dot_sizes = self.dot_sizes;
        let mut line_sizes = self.line_sizes;
        Ok(Poses {
            rows,
            markers: marker_rows,
            base_alpha_sd_deg: base_fixed[(0, 0)].sqrt().to_degrees(),
            base,
            base_residual,
            identified_by,
            seen_dot_px: kinematics::median(&mut dot_sizes),
            seen_line_px: kinematics::median(&mut line_sizes),
        })
    }
}

/// What the tracker measured, in the motion plane.
struct Poses {
    rows: Vec<Row>,
    markers: Vec<MarkerRow>,
    base_alpha_sd_deg: f64,
    base: Rigid,
    base_residual: f64,
    identified_by: &'static str,
    seen_dot_px: f64,
    seen_line_px: f64,
}

/// The image-to-plane map of a calibration, checked against the frames'
/// size, and the marker sizes it predicts.
fn geometry(
    cam: &CameraFile,
    cam_path: &Path,
    video: &Path,
    (width, height): (u32, u32),
    markers: &Markers,
) -> Result<(PlaneMap, Expected)> {
    let plane = cam.plane.clone().ok_or_else(|| {
        Error::bad_file(
            cam_path,
            "this calibration has no motion plane (no reference board was found when calibrating)",
        )
    })?;
    if (width, height) != (cam.image_width, cam.image_height) {
        return Err(Error::bad_file(
            video,
            format!(
                "frames are {}x{} but the calibration {} is for {}x{}",
                width,
                height,
                cam_path.display(),
                cam.image_width,
                cam.image_height
            ),
        ));
    }
    let map = PlaneMap {
        intr: cam.intrinsics,
        plane,
    };
    let scale = map.scale_at(Vector2::new(width as f64 / 2.0, height as f64 / 2.0));
    let expected = Expected {
        dot_radius: 0.5 * markers.top.dot_diameter_mm * scale,
        line_length: (Vector2::from(markers.top.line[0]) - Vector2::from(markers.top.line[1]))
            .norm()
            * scale,
        line_width: markers.top.line_width_mm * scale,
    };
    let dot = 2.0 * expected.dot_radius;
    if !(dot.is_finite() && dot >= 1.0 && dot <= width as f64 / 4.0) {
        return Err(Error::bad_file(
            cam_path,
            format!(
                "its motion plane puts the rig's {} mm dots at {dot:.1} px across in {}x{} frames: \
                 the plane or the focal length is wrong (or this is another camera's file)",
                markers.top.dot_diameter_mm, width, height
            ),
        ));
    }
    Ok((map, expected))
}

/// Analyses one video or folder of frames.
pub fn analyse(
    video: &Path,
    cam: &CameraFile,
    cam_path: &Path,
    rig: &Rig,
    rig_path: &Path,
    opts: &Options,
    progress: &dyn Fn(usize, usize),
) -> Result<Track> {
    let markers = rig.markers(rig_path)?;
    let src = Source::open(video, opts.stills_fps)?;
    let info = src.info.clone();
    let (map, expected) = geometry(cam, cam_path, video, (info.width, info.height), markers)?;
    let start = std::time::Instant::now();
    let (rx, handle) = src.start();
    let mut tracker = Tracker::new(&map, markers, expected);
    for frame in rx.iter() {
        if tracker.tracks.is_none() && frame.index >= opts.search_frames {
            break;
        }
        let img = gray(frame.image())?;
        let blank = Row {
            frame: frame.index,
            t_s: frame.t_s,
            alpha_deg: f64::NAN,
            x_mm: f64::NAN,
            y_mm: f64::NAN,
            alpha_sd_deg: f64::NAN,
            x_sd_mm: f64::NAN,
            y_sd_mm: f64::NAN,
            residual_mm: f64::NAN,
            markers_found: 0,
            ok: false,
        };
        tracker.frame(&img, blank);
        progress(frame.index + 1, info.frames);
    }
    drop(rx);
    let end = handle
        .join()
        .map_err(|_| Error::bad_file(video, "the decoding thread failed"))??;
    if tracker.tracks.is_none() {
        return Err(Error::bad_file(
            video,
            format!(
                "the plate markers were not found in the first {} frames (expected dots of {:.1} px and lines of {:.1} px from the calibration)",
                tracker.pending.len(),
                2.0 * expected.dot_radius,
                expected.line_length
            ),
        ));
    }
    let p = tracker.poses(video, opts.max_residual_mm)?;
    let elapsed = start.elapsed().as_secs_f64();
    Ok(Track {
        video: video.to_string_lossy().into_owned(),
        frames: p.rows.len(),
        fps: info.fps,
        frames_flagged: p.rows.iter().filter(|r| !r.ok).count(),
        expected_dot_diameter_px: 2.0 * expected.dot_radius,
        expected_line_length_px: expected.line_length,
        seen_dot_diameter_px: p.seen_dot_px,
        seen_line_length_px: p.seen_line_px,
        calibration: cam_path.to_string_lossy().into_owned(),
        base_angle_deg: p.base.angle().to_degrees(),
        base_origin_mm: [p.base.t.x, p.base.t.y],
        base_residual_mm: p.base_residual,
        identified_by: p.identified_by.into(),
        processing_s: elapsed,
        frames_per_second: p.rows.len() as f64 / elapsed.max(1e-9),
        stopped: match end {
            source::End::Complete => None,
            source::End::Truncated(why) => Some(why),
        },
        provenance: crate::io::Provenance::new(&[video, rig_path], Some(cam.reference(cam_path))),
        base_alpha_sd_deg: p.base_alpha_sd_deg,
        calibration_alpha_sd_deg: cam
            .uncertainty
            .as_ref()
            .map(|u| u.angle_deg)
            .unwrap_or(f64::NAN),
        rows: p.rows,
        markers: p.markers,
    })
}

/// A decoded grey frame read in place.
fn gray(m: &opencv::core::Mat) -> Result<Gray<'_>> {
    if m.typ() != opencv::core::CV_8UC1 {
        return Err(Error::BadValue(format!(
            "a frame of OpenCV type {} where a grey 8-bit one was expected",
            m.typ()
        )));
    }
    Ok(Gray {
        w: m.cols() as usize,
        h: m.rows() as usize,
        px: m.data_bytes().map_err(Error::cv("reading a frame"))?,
    })
}

/// Inspects one frame of `video` (`tracker inspect`): every dark blob the
/// whole-frame search considered and what became of it, and every marker
/// found or why not (see `inspect`'s module doc).
pub fn inspect_frame(
    frame: &opencv::core::Mat,
    video: &Path,
    cam: &CameraFile,
    cam_path: &Path,
    rig: &Rig,
    rig_path: &Path,
) -> Result<Inspection> {
    let markers = rig.markers(rig_path)?;
    let size = (frame.cols() as u32, frame.rows() as u32);
    let (map, expected) = geometry(cam, cam_path, video, size, markers)?;
    Ok(inspect::inspect(&gray(frame)?, &map, markers, expected))
}

impl Track {
    /// The per-frame table.
    pub fn table(&self) -> polars::prelude::DataFrame {
        use polars::prelude::*;
        let r = &self.rows;
        df!(
            "frame" => r.iter().map(|r| r.frame as u32).collect::<Vec<_>>(),
            "t_s" => r.iter().map(|r| r.t_s).collect::<Vec<_>>(),
            "alpha_deg" => r.iter().map(|r| r.alpha_deg).collect::<Vec<_>>(),
            "x_mm" => r.iter().map(|r| r.x_mm).collect::<Vec<_>>(),
            "y_mm" => r.iter().map(|r| r.y_mm).collect::<Vec<_>>(),
            "alpha_sd_deg" => r.iter().map(|r| r.alpha_sd_deg).collect::<Vec<_>>(),
            "x_sd_mm" => r.iter().map(|r| r.x_sd_mm).collect::<Vec<_>>(),
            "y_sd_mm" => r.iter().map(|r| r.y_sd_mm).collect::<Vec<_>>(),
            "residual_mm" => r.iter().map(|r| r.residual_mm).collect::<Vec<_>>(),
            "markers_found" => r.iter().map(|r| r.markers_found).collect::<Vec<_>>(),
            "ok" => r.iter().map(|r| r.ok).collect::<Vec<_>>(),
        )
        .expect("columns of equal length")
    }

    /// The raw marker points: eight rows per frame.
    pub fn markers_table(&self) -> polars::prelude::DataFrame {
        use polars::prelude::*;
        let m = &self.markers;
        df!(
            "frame" => m.iter().map(|r| r.frame as u32).collect::<Vec<_>>(),
            "marker" => m.iter().map(|r| MARKER_NAMES[r.marker]).collect::<Vec<_>>(),
            "u_px" => m.iter().map(|r| r.u_px).collect::<Vec<_>>(),
            "v_px" => m.iter().map(|r| r.v_px).collect::<Vec<_>>(),
            "x_mm" => m.iter().map(|r| r.x_mm).collect::<Vec<_>>(),
            "y_mm" => m.iter().map(|r| r.y_mm).collect::<Vec<_>>(),
            "found" => m.iter().map(|r| r.found).collect::<Vec<_>>(),
        )
        .expect("columns of equal length")
    }

    /// Writes `angles.*`, `markers.*` and `track.json` into `dir`.
    pub fn write(&self, dir: &Path) -> Result<()> {
        crate::io::write_table(&mut self.table(), dir, "angles")?;
        crate::io::write_table(&mut self.markers_table(), dir, "markers")?;
        crate::io::write_json(&dir.join("track.json"), self)
    }
}
