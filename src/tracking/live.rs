//! The tracker frame by frame, for `tracker live`: each frame's pose as
//! soon as the frame is in, with no look at later frames. The markers are
//! acquired as analyse acquires them; the base is the plate lower in the
//! image (no motion has been seen yet) and its pose the median of its
//! first `BASE_FRAMES` fits, then fixed.

use super::base::median_pose;
use super::geometry::{geometry, gray, PlaneMap};
use super::plates::fit_layout;
use super::tracker::Tracker;
use crate::detection::Expected;
use crate::error::Result;
use crate::kinematics::Rigid;
use crate::rig::Markers;

/// Base fits whose median fixes the base pose.
const BASE_FRAMES: usize = 15;

/// The calibration's geometry for frames of one size.
pub struct LiveGeometry {
    map: PlaneMap,
    expected: Expected,
    markers: Markers,
    max_residual_mm: f64,
}

impl LiveGeometry {
    /// The geometry of `cam` and `rig` for `width` x `height` frames; a
    /// frame whose top-plate fit residual exceeds `max_residual_mm` is
    /// flagged.
    pub fn new(
        setup: &super::Setup,
        (width, height): (u32, u32),
        max_residual_mm: f64,
    ) -> Result<LiveGeometry> {
        let markers = setup.rig.markers()?.clone();
        let frames = crate::io::Origin::Stream("-".into());
        let (map, expected) = geometry(setup.cam, &frames, (width, height), &markers)?;
        Ok(LiveGeometry {
            map,
            expected,
            markers,
            max_residual_mm,
        })
    }
}

/// One frame's pose in P (NaN and `ok = false` when not measured).
#[derive(Debug, Clone, Copy)]
pub struct LivePose {
    pub alpha_deg: f64,
    pub x_mm: f64,
    pub y_mm: f64,
    pub ok: bool,
}

/// The frame-by-frame tracker.
pub struct Live<'a> {
    geo: &'a LiveGeometry,
    tracker: Tracker<'a>,
    base_plate: usize,
    base_fits: Vec<Rigid>,
    base: Option<Rigid>,
}

impl<'a> Live<'a> {
    /// A tracker ready for its first frame: the worker threads of the
    /// whole-frame search are started now, not on the first frame's time.
    pub fn new(geo: &'a LiveGeometry) -> Live<'a> {
        rayon::broadcast(|_| ());
        Live {
            geo,
            tracker: Tracker::new(&geo.map, &geo.markers, geo.expected),
            base_plate: 0,
            base_fits: Vec::new(),
            base: None,
        }
    }

    /// Tracks one grey frame (`index` counts frames seen, dropped ones
    /// included) and returns its pose.
    pub fn frame(&mut self, frame: &opencv::core::Mat, index: usize) -> Result<LivePose> {
        let none = LivePose {
            alpha_deg: f64::NAN,
            x_mm: f64::NAN,
            y_mm: f64::NAN,
            ok: false,
        };
        let img = gray(frame)?;
        if self.tracker.tracks.is_none() {
            if !self.tracker.acquire(&img) {
                return Ok(none);
            }
            self.base_plate = self.tracker.lower_plate();
        }
        let found = self.tracker.track(&img, index);
        let (map, m, mirror) = (&self.geo.map, &self.geo.markers, self.tracker.mirror);
        let plate = |p: usize| -> Option<[crate::detection::Blob; 3]> {
            Some([found[3 * p]?, found[3 * p + 1]?, found[3 * p + 2]?])
        };
        if self.base_fits.len() < BASE_FRAMES {
            if let Some(b) = plate(self.base_plate) {
                self.base_fits
                    .push(fit_layout(b, map, &m.base, mirror).pose);
                self.base = Some(median_pose(&self.base_fits, mirror));
            }
        }
        let (Some(base), Some(top)) = (self.base, plate(1 - self.base_plate)) else {
            return Ok(none);
        };
        let fit = fit_layout(top, map, &m.top, mirror);
        if fit.residual > self.geo.max_residual_mm {
            return Ok(none);
        }
        let to_p = base.inverse();
        let pose = Rigid {
            r: to_p.r * fit.pose.r,
            t: to_p.apply(fit.pose.t),
        };
        Ok(LivePose {
            alpha_deg: pose.angle().to_degrees(),
            x_mm: pose.t.x,
            y_mm: pose.t.y,
            ok: true,
        })
    }
}
