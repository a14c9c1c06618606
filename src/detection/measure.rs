//! A component measured as a blob: its intensity-weighted centroid and
//! second moments, and their uncertainty from the frame's pixel noise.

use super::blob::{Blob, Kind};
use super::components::Component;
use super::frame::{Gray, Window};

/// How far a component is grown before it is measured (pixels).
const GROW: usize = 2;

/// A box of the frame (columns `x0..x0 + w`, rows `y0..y0 + h`) and a mask
/// over it, row-major.
struct Masked<'a> {
    x0: usize,
    y0: usize,
    w: usize,
    h: usize,
    mask: &'a [u8],
}

impl Masked<'_> {
    /// The pixels under the mask, row-major.
    fn pixels(&self) -> impl Iterator<Item = (usize, usize)> + '_ {
        (self.y0..self.y0 + self.h).flat_map(move |y| {
            (self.x0..self.x0 + self.w)
                .filter(move |&x| self.mask[(y - self.y0) * self.w + x - self.x0] != 0)
                .map(move |x| (x, y))
        })
    }
}

/// Grows `comp` by `GROW` pixels into `mask` over its grown bounding box.
fn grow<'a>(comp: &Component, win: Window, mask: &'a mut Vec<u8>) -> Masked<'a> {
    let (bx0, by0) = (
        comp.x_min.saturating_sub(GROW).max(win.x0),
        comp.y_min.saturating_sub(GROW).max(win.y0),
    );
    let (bx1, by1) = (
        (comp.x_max + GROW + 1).min(win.x1),
        (comp.y_max + GROW + 1).min(win.y1),
    );
    let (bw, bh) = (bx1 - bx0, by1 - by0);
    mask.clear();
    mask.resize(bw * bh, 0);
    for &(y, s, e) in &comp.runs {
        let (c0, c1) = (
            s.saturating_sub(GROW).max(bx0) - bx0,
            (e + GROW).min(bx1) - bx0,
        );
        for my in y.saturating_sub(GROW).max(by0)..(y + GROW + 1).min(by1) {
            mask[(my - by0) * bw + c0..(my - by0) * bw + c1].fill(1);
        }
    }
    Masked {
        x0: bx0,
        y0: by0,
        w: bw,
        h: bh,
        mask,
    }
}

/// Measures the blob of `comp`: intensity-weighted centroid and second
/// moments over the component grown by two pixels, weights the darkness
/// below the local white, clamped to the local contrast; and their
/// uncertainty from pixel noise `sigma` (grey levels).
pub(super) fn measure(
    img: &Gray,
    comp: &Component,
    (white, black): (f64, f64),
    sigma: f64,
    mask: &mut Vec<u8>,
    win: Window,
) -> Blob {
    let m = grow(comp, win, mask);
    let span = (white - black).max(1.0);
    let (mut s, mut sx, mut sy) = (0.0, 0.0, 0.0);
    let (mut sxx, mut syy, mut sxy) = (0.0, 0.0, 0.0);
    for (x, y) in m.pixels() {
        let v = img.at(x, y) as f64;
        let wgt = (white - v).clamp(0.0, span);
        let (fx, fy) = (x as f64, y as f64);
        s += wgt;
        sx += wgt * fx;
        sy += wgt * fy;
        sxx += wgt * fx * fx;
        syy += wgt * fy * fy;
        sxy += wgt * fx * fy;
    }
    let (cx, cy) = (sx / s, sy / s);
    let (mxx, myy, mxy) = (sxx / s - cx * cx, syy / s - cy * cy, sxy / s - cx * cy);
    let common = ((mxx - myy).powi(2) / 4.0 + mxy * mxy).sqrt();
    let l1 = (mxx + myy) / 2.0 + common;
    let l2 = ((mxx + myy) / 2.0 - common).max(0.0);
    let angle = 0.5 * (2.0 * mxy).atan2(mxx - myy);
    // First-order noise propagation: a pixel whose weight is not clamped
    // moves the centroid by (x - c) / s and the orientation by
    // (along * across) / (s (l1 - l2)) per grey level.
    let (sa, ca) = angle.sin_cos();
    let (mut vxx, mut vxy, mut vyy, mut vang) = (0.0, 0.0, 0.0, 0.0);
    for (x, y) in m.pixels() {
        let w = white - img.at(x, y) as f64;
        if w <= 0.0 || w >= span {
            continue;
        }
        let (dx, dy) = (x as f64 - cx, y as f64 - cy);
        vxx += dx * dx;
        vxy += dx * dy;
        vyy += dy * dy;
        let (along, across) = (dx * ca + dy * sa, -dx * sa + dy * ca);
        vang += (along * across).powi(2);
    }
    let k = (sigma / s).powi(2);
    Blob {
        kind: Kind::Dot,
        x: cx,
        y: cy,
        cov: [k * vxx, k * vxy, k * vyy],
        angle_var: k * vang / (l1 - l2).max(1e-9).powi(2),
        angle,
        area: s / span,
        // A uniform rectangle of length L has variance L^2 / 12.
        major: (12.0 * l1).sqrt(),
        minor: (12.0 * l2).sqrt(),
        contrast: span,
    }
}
