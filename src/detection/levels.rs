//! A window's grey levels: its white and black (percentiles of its
//! histogram) and its pixel noise on the white face.

use super::frame::{Gray, Window};

/// The 8-bit rounding noise (grey levels, one sd): a floor under every
/// noise estimate, since a flat compressed patch shows none.
pub(super) const QUANTISATION_SD: f64 = 0.288_675;

/// The window's pixel noise (grey levels, one sd) from differences of
/// horizontally adjacent pixels both brighter than `bright` (the white
/// face, off the markers' edges): the root mean square of the differences
/// within four times their median absolute value (edges and specks left
/// out), over the square root of two.
pub(super) fn noise(img: &Gray, win: Window, bright: f64, hist: &mut Vec<u32>) -> f64 {
    hist.clear();
    hist.resize(256, 0);
    let mut n = 0u32;
    // Both pixels at or above `bright` (a whole grey level).
    let bright = bright.ceil().clamp(0.0, 256.0) as u16;
    for y in win.y0..win.y1 {
        for ab in img.row(y, win.x0, win.x1).windows(2) {
            let (a, b) = (ab[0], ab[1]);
            if (a as u16) >= bright && (b as u16) >= bright {
                hist[a.abs_diff(b) as usize] += 1;
                n += 1;
            }
        }
    }
    if n < 16 {
        return QUANTISATION_SD;
    }
    let mut acc = 0;
    let med = hist
        .iter()
        .position(|&c| {
            acc += c;
            2 * acc > n
        })
        .unwrap_or(0);
    let cut = (4 * med).clamp(3, 255);
    let (mut m, mut ss) = (0.0, 0.0);
    for (d, &c) in hist.iter().enumerate().take(cut + 1) {
        m += c as f64;
        ss += c as f64 * (d * d) as f64;
    }
    (ss / m.max(1.0) / 2.0).sqrt().max(QUANTISATION_SD)
}

/// Local white and black levels of a window: the 90th and 2nd percentiles.
pub(super) fn levels(img: &Gray, win: Window, hist: &mut Vec<u32>) -> (f64, f64) {
    hist.clear();
    hist.resize(256, 0);
    histogram(img, win, hist);
    percentiles(hist)
}

/// Adds the window's grey levels to `hist` (256 bins).
pub(super) fn histogram(img: &Gray, win: Window, hist: &mut [u32]) {
    for y in win.y0..win.y1 {
        for &v in img.row(y, win.x0, win.x1) {
            hist[v as usize] += 1;
        }
    }
}

/// The white and black levels of a histogram: its 90th and 2nd
/// percentiles.
pub(super) fn percentiles(hist: &[u32]) -> (f64, f64) {
    let n: u32 = hist.iter().sum();
    let pct = |p: f64| {
        let target = (p * n as f64) as u32;
        let mut acc = 0;
        for (v, c) in hist.iter().enumerate() {
            acc += c;
            if acc > target {
                return v as f64;
            }
        }
        255.0
    };
    (pct(0.9), pct(0.02))
}
