//! The searches: a marker near its prediction in a small window, and
//! every dark blob of the whole frame (tiled local thresholds, the rows of
//! tiles in parallel).

use super::blob::{Blob, Expected, Kind};
use super::classify::{accepts, classify};
use super::components::components;
use super::frame::{Gray, Window};
use super::levels::{histogram, levels, noise, percentiles};
use super::measure::measure;

/// Scratch buffers reused between calls.
#[derive(Default)]
pub struct Scratch {
    runs: Vec<(usize, usize, usize)>,
    parent: Vec<usize>,
    mask: Vec<u8>,
    hist: Vec<u32>,
}

/// The measured dark blobs of a window whose local levels are `white`
/// and `black`: components below the level midway, wholly inside the
/// window and of four pixels or more, their weights clamped at `floor`
/// (the black the darkness is measured to). In the order of their first
/// pixel.
fn blobs(
    img: &Gray,
    win: Window,
    (white, black): (f64, f64),
    floor: f64,
    scratch: &mut Scratch,
) -> Vec<Blob> {
    let thr = ((white + black) / 2.0).round() as u8;
    let bright = white - 0.15 * (white - black);
    // The noise only for a window with a blob to measure.
    let mut sigma = None;
    let mut out = Vec::new();
    for c in components(img, win, thr, (&mut scratch.runs, &mut scratch.parent)) {
        if c.touches_border || c.pixels < 4 {
            continue;
        }
        let sigma = *sigma.get_or_insert_with(|| noise(img, win, bright, &mut scratch.hist));
        out.push(measure(
            img,
            &c,
            (white, floor),
            sigma,
            &mut scratch.mask,
            win,
        ));
    }
    out
}

/// Looks for a marker of `kind` near (px, py) within a square window of
/// half-size `half`: the dark component of the right shape closest to the
/// prediction. `contrast` is the marker's sharp contrast (white minus black)
/// once known, which keeps the measured area right under motion blur of up
/// to `blur` pixels. `None` when there is none (occluded, out of view,
/// blurred beyond recognition).
#[allow(clippy::too_many_arguments)]
pub fn find_near(
    img: &Gray,
    kind: Kind,
    e: &Expected,
    px: f64,
    py: f64,
    half: f64,
    blur: f64,
    contrast: Option<f64>,
    scratch: &mut Scratch,
) -> Option<Blob> {
    if !(px.is_finite() && py.is_finite()) {
        return None;
    }
    let win = Window {
        x0: (px - half).floor().max(0.0) as usize,
        y0: (py - half).floor().max(0.0) as usize,
        x1: ((px + half).ceil().max(0.0) as usize + 1).min(img.w),
        y1: ((py + half).ceil().max(0.0) as usize + 1).min(img.h),
    };
    if win.x1 <= win.x0 + 4 || win.y1 <= win.y0 + 4 {
        return None;
    }
    let (white, black) = levels(img, win, &mut scratch.hist);
    let span = contrast.unwrap_or(white - black);
    if white - black < 40.0f64.min(0.25 * span) {
        return None;
    }
    let mut best: Option<(f64, Blob)> = None;
    for b in blobs(img, win, (white, black), white - span, scratch) {
        if !accepts(&b, e, kind, blur) {
            continue;
        }
        let d = (b.x - px).hypot(b.y - py);
        if best.as_ref().map(|(bd, _)| d < *bd).unwrap_or(true) {
            best = Some((
                d,
                Blob {
                    kind,
                    contrast: white - black,
                    ..b
                },
            ));
        }
    }
    best.map(|(_, b)| b)
}

/// A dark blob the whole-frame search considered: a marker's shape, or
/// why not.
#[derive(Debug, Clone)]
pub struct Candidate {
    pub blob: Blob,
    pub verdict: std::result::Result<Kind, String>,
}

/// Every dark blob in the whole frame (tiled local thresholds, so that
/// lighting gradients do not matter), classified. The rows of tiles are
/// searched in parallel (a whole-frame search is tracking's one slow step:
/// the first frame, a lost plate) and merged in row order, so the result
/// is the same as one pass's.
pub fn candidates(img: &Gray, e: &Expected) -> Vec<Candidate> {
    use rayon::prelude::*;
    // Tiles a few marker sizes wide, overlapping by half, so that every
    // marker lies wholly inside at least one tile. A tile is two by two
    // blocks of `step`, whose histograms are taken once.
    let step = ((2.0 * e.line_length.max(4.0 * e.dot_radius)).ceil() as usize).max(8);
    let (bw, bh) = (img.w.div_ceil(step), img.h.div_ceil(step));
    let blocks: Vec<Vec<[u32; 256]>> = (0..bh)
        .into_par_iter()
        .map(|by| {
            (0..bw)
                .map(|bx| {
                    let mut hist = [0u32; 256];
                    let win = Window {
                        x0: bx * step,
                        y0: by * step,
                        x1: ((bx + 1) * step).min(img.w),
                        y1: ((by + 1) * step).min(img.h),
                    };
                    histogram(img, win, &mut hist);
                    hist
                })
                .collect()
        })
        .collect();
    let per_row: Vec<Vec<Candidate>> = (0..bh)
        .into_par_iter()
        .map_init(Scratch::default, |scratch, by| {
            row_candidates(img, e, &blocks, by, step, scratch)
        })
        .collect();
    let mut found: Vec<Candidate> = Vec::new();
    for c in per_row.into_iter().flatten() {
        // A blob seen from two overlapping tiles: a marker's shape wins
        // over a rejection.
        match found
            .iter_mut()
            .find(|f| (f.blob.x - c.blob.x).hypot(f.blob.y - c.blob.y) <= 2.0)
        {
            Some(f) if f.verdict.is_err() && c.verdict.is_ok() => *f = c,
            Some(_) => {}
            None => found.push(c),
        }
    }
    found
}

/// The blobs of one row of tiles (the row of blocks `by` and the one
/// below), in tile order, each as often as a tile sees it.
fn row_candidates(
    img: &Gray,
    e: &Expected,
    blocks: &[Vec<[u32; 256]>],
    by: usize,
    step: usize,
    scratch: &mut Scratch,
) -> Vec<Candidate> {
    let mut out = Vec::new();
    let bw = blocks[by].len();
    for bx in 0..bw {
        let win = Window {
            x0: bx * step,
            y0: by * step,
            x1: ((bx + 2) * step).min(img.w),
            y1: ((by + 2) * step).min(img.h),
        };
        let mut hist = [0u32; 256];
        for row in &blocks[by..(by + 2).min(blocks.len())] {
            for b in &row[bx..(bx + 2).min(bw)] {
                for (h, v) in hist.iter_mut().zip(b) {
                    *h += v;
                }
            }
        }
        let (white, black) = percentiles(&hist);
        if white - black < 40.0 {
            continue;
        }
        for b in blobs(img, win, (white, black), black, scratch) {
            let verdict = classify(&b, e);
            let blob = Blob {
                kind: *verdict.as_ref().unwrap_or(&Kind::Dot),
                ..b
            };
            out.push(Candidate { blob, verdict });
        }
    }
    out
}

/// Every dot- or line-shaped blob in the whole frame.
pub fn find_all(img: &Gray, e: &Expected) -> Vec<Blob> {
    candidates(img, e)
        .into_iter()
        .filter(|c| c.verdict.is_ok())
        .map(|c| c.blob)
        .collect()
}
