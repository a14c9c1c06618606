//! The frame-to-frame tracker: the six markers acquired by shape in the
//! whole frame, then each followed in a small window around its
//! constant-velocity prediction, a plate whose layout breaks dropped and
//! re-acquired.

use super::geometry::PlaneMap;
use super::plates::{find_plates, fit_layout, identify, PlateFit, PlateFound};
use super::Row;
use crate::detection::{self, Blob, Expected, Gray, Kind, Scratch};
use crate::rig::{Markers, PlateMarkers};
use nalgebra::Vector2;

/// A marker's tracking state.
#[derive(Debug, Clone, Copy)]
pub(super) struct MarkerTrack {
    pub(super) kind: Kind,
    /// Sharp contrast seen at acquisition.
    pub(super) contrast: f64,
    pub(super) last: Vector2<f64>,
    pub(super) velocity: Vector2<f64>,
    pub(super) missing: usize,
}

impl MarkerTrack {
    fn predict(&self) -> Vector2<f64> {
        self.last + self.velocity * (1 + self.missing) as f64
    }
}

/// Per-frame measurements before the base pose is known.
pub(super) struct Measured {
    pub(super) row: Row,
    /// The six markers: plate A's dots and line, then plate B's.
    pub(super) blobs: [Option<Blob>; 6],
}

/// Fits layout `m` to plate `plate`'s blobs in every frame where all
/// three were found; both dot orders are tried.
pub(super) fn fit_frames(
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

/// The frame-to-frame tracker: the six marker tracks (plate A's dots and
/// line, then plate B's), the detector's scratch buffers, and what it has
/// measured so far.
pub(super) struct Tracker<'a> {
    pub(super) map: &'a PlaneMap,
    pub(super) markers: &'a Markers,
    pub(super) expected: Expected,
    pub(super) mirror: bool,
    pub(super) scratch: Scratch,
    pub(super) tracks: Option<[MarkerTrack; 6]>,
    pub(super) measured: Vec<Measured>,
    /// Frames before the markers were found.
    pub(super) pending: Vec<Row>,
    pub(super) dot_sizes: Vec<f64>,
    pub(super) line_sizes: Vec<f64>,
}

impl<'a> Tracker<'a> {
    pub(super) fn new(map: &'a PlaneMap, markers: &'a Markers, expected: Expected) -> Tracker<'a> {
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
    pub(super) fn frame(&mut self, img: &Gray, blank: Row) {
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
    pub(super) fn track(&mut self, img: &Gray, index: usize) -> [Option<Blob>; 6] {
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
    pub(super) fn acquire(&mut self, img: &Gray) -> bool {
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

    /// Which plate (0 or 1) is lower in the image: the base, when no motion
    /// tells them apart.
    pub(super) fn lower_plate(&self) -> usize {
        let tr = self.tracks.as_ref().expect("acquired");
        let y = |p: usize| (0..3).map(|k| tr[3 * p + k].last.y).sum::<f64>();
        if y(0) >= y(1) {
            0
        } else {
            1
        }
    }
}
