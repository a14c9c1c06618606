//! Finding the plate markers in a grey frame: dark blobs on the plates'
//! white faces, measured to sub-pixel precision. Dots are round blobs of the
//! expected size, lines thin elongated blobs of the expected length;
//! everything else dark (rolls, beam, cables, plate edges, chessboard
//! squares) is rejected by shape. Per frame only small windows around the
//! predicted positions are examined; the whole frame is searched only to
//! acquire or re-acquire markers.

/// A borrowed 8-bit frame read as grey: one channel (`channel` of
/// `channels` interleaved; the green of a BGR frame is its luminance for
/// black markers on white plates, with no conversion pass).
#[derive(Clone, Copy)]
pub struct Gray<'a> {
    pub w: usize,
    pub h: usize,
    pub px: &'a [u8],
    pub channels: usize,
    pub channel: usize,
}

impl Gray<'_> {
    #[inline]
    pub fn at(&self, x: usize, y: usize) -> u8 {
        self.px[(y * self.w + x) * self.channels + self.channel]
    }
}

/// What kind of marker.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    Dot,
    Line,
}

/// Expected marker sizes in the image (pixels).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Expected {
    pub dot_radius: f64,
    pub line_length: f64,
    pub line_width: f64,
}

impl Expected {
    fn area(&self, kind: Kind) -> f64 {
        match kind {
            Kind::Dot => std::f64::consts::PI * self.dot_radius * self.dot_radius,
            Kind::Line => self.line_length * self.line_width,
        }
    }
}

/// A measured blob.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Blob {
    pub kind: Kind,
    /// Intensity-weighted centroid (pixels, OpenCV convention).
    pub x: f64,
    pub y: f64,
    /// Orientation of the major axis (radians, image coordinates).
    pub angle: f64,
    /// Area below the mid threshold (pixels).
    pub area: f64,
    /// Major and minor axis lengths from the second moments (pixels).
    pub major: f64,
    pub minor: f64,
    /// Local white minus the blob's darkest level.
    pub contrast: f64,
    /// The centroid's covariance from the frame's own pixel noise
    /// (`cov_xx`, `cov_xy`, `cov_yy`, px^2): each pixel whose weight is not
    /// clamped moves the centroid by its offset over the total weight.
    pub cov: [f64; 3],
    /// The variance of `angle` from the same noise (rad^2).
    pub angle_var: f64,
}

/// The 8-bit rounding noise (grey levels, one sd): a floor under every
/// noise estimate, since a flat compressed patch shows none.
const QUANTISATION_SD: f64 = 0.288_675;

/// The window's pixel noise (grey levels, one sd) from differences of
/// horizontally adjacent pixels both brighter than `bright` (the white
/// face, off the markers' edges): the root mean square of the differences
/// within four times their median absolute value (edges and specks left
/// out), over the square root of two.
#[allow(clippy::too_many_arguments)]
fn noise(
    img: &Gray,
    x0: usize,
    y0: usize,
    x1: usize,
    y1: usize,
    bright: f64,
    hist: &mut Vec<u32>,
) -> f64 {
    hist.clear();
    hist.resize(256, 0);
    let mut n = 0u32;
    for y in y0..y1 {
        for x in x0..x1.saturating_sub(1) {
            let (a, b) = (img.at(x, y), img.at(x + 1, y));
            if a as f64 >= bright && b as f64 >= bright {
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

/// A dark connected component in a window, with its pixel list.
struct Component {
    pixels: Vec<(usize, usize)>,
    touches_border: bool,
}

/// Classifies a blob's shape as a dot or a line of the expected size, or
/// says why it is neither (with its measures against the expected ones).
fn classify(b: &Blob, e: &Expected) -> std::result::Result<Kind, String> {
    let ratio = b.major / b.minor.max(1e-6);
    let dot_area = b.area / e.area(Kind::Dot);
    let dot_size = b.major / (2.0 * e.dot_radius);
    let line_area = b.area / e.area(Kind::Line);
    let line_length = b.major / e.line_length;
    if ratio < 1.5 && (dot_area - 1.0).abs() < 0.45 && (dot_size - 1.0).abs() < 0.4 {
        return Ok(Kind::Dot);
    }
    if ratio > 3.0 && (line_area - 1.0).abs() < 0.5 && (line_length - 1.0).abs() < 0.3 {
        return Ok(Kind::Line);
    }
    let pct = |x: f64| format!("{:.0} %", 100.0 * x);
    Err(if ratio < 1.5 {
        if dot_area < 1.0 {
            format!("round but too small: {} of a dot's area", pct(dot_area))
        } else {
            format!("round but too large: {} of a dot's area", pct(dot_area))
        }
    } else if ratio > 3.0 {
        if (line_length - 1.0).abs() >= 0.3 {
            format!(
                "thin but of the wrong length: {} of a line's",
                pct(line_length)
            )
        } else {
            format!(
                "thin but of the wrong width: {} of a line's area",
                pct(line_area)
            )
        }
    } else {
        format!("not round (length / width {ratio:.1}) and not thin")
    })
}

/// Measures the blob of `comp`: intensity-weighted centroid and second
/// moments over the component grown by two pixels, weights the darkness
/// below the local white, clamped to the local contrast; and their
/// uncertainty from pixel noise `sigma` (grey levels).
#[allow(clippy::too_many_arguments)]
fn measure(
    img: &Gray,
    comp: &Component,
    white: f64,
    black: f64,
    sigma: f64,
    mask: &mut Vec<u8>,
    x0: usize,
    y0: usize,
    ww: usize,
    wh: usize,
) -> Blob {
    mask.clear();
    mask.resize(ww * wh, 0);
    let grow = 2isize;
    for &(x, y) in &comp.pixels {
        let (lx, ly) = ((x - x0) as isize, (y - y0) as isize);
        for dy in -grow..=grow {
            for dx in -grow..=grow {
                let (mx, my) = (lx + dx, ly + dy);
                if mx >= 0 && my >= 0 && (mx as usize) < ww && (my as usize) < wh {
                    mask[my as usize * ww + mx as usize] = 1;
                }
            }
        }
    }
    let span = (white - black).max(1.0);
    let (mut s, mut sx, mut sy) = (0.0, 0.0, 0.0);
    let (mut sxx, mut syy, mut sxy) = (0.0, 0.0, 0.0);
    for ly in 0..wh {
        for lx in 0..ww {
            if mask[ly * ww + lx] == 0 {
                continue;
            }
            let (x, y) = (x0 + lx, y0 + ly);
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
    for ly in 0..wh {
        for lx in 0..ww {
            if mask[ly * ww + lx] == 0 {
                continue;
            }
            let w = white - img.at(x0 + lx, y0 + ly) as f64;
            if w <= 0.0 || w >= span {
                continue;
            }
            let (dx, dy) = ((x0 + lx) as f64 - cx, (y0 + ly) as f64 - cy);
            vxx += dx * dx;
            vxy += dx * dy;
            vyy += dy * dy;
            let (along, across) = (dx * ca + dy * sa, -dx * sa + dy * ca);
            vang += (along * across).powi(2);
        }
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

/// Dark components (below the mid level between `white` and `black`) in a
/// window, by 8-connected flood fill.
fn components(
    img: &Gray,
    x0: usize,
    y0: usize,
    x1: usize,
    y1: usize,
    thr: u8,
    seen: &mut Vec<u8>,
) -> Vec<Component> {
    let (ww, wh) = (x1 - x0, y1 - y0);
    seen.clear();
    seen.resize(ww * wh, 0);
    let mut out = Vec::new();
    let mut stack = Vec::new();
    for ly in 0..wh {
        for lx in 0..ww {
            if seen[ly * ww + lx] != 0 || img.at(x0 + lx, y0 + ly) >= thr {
                continue;
            }
            let mut comp = Component {
                pixels: Vec::new(),
                touches_border: false,
            };
            seen[ly * ww + lx] = 1;
            stack.push((lx, ly));
            while let Some((cx, cy)) = stack.pop() {
                comp.pixels.push((x0 + cx, y0 + cy));
                if cx == 0 || cy == 0 || cx + 1 == ww || cy + 1 == wh {
                    comp.touches_border = true;
                }
                for dy in -1i64..=1 {
                    for dx in -1i64..=1 {
                        let (nx, ny) = (cx as i64 + dx, cy as i64 + dy);
                        if nx < 0 || ny < 0 || nx >= ww as i64 || ny >= wh as i64 {
                            continue;
                        }
                        let (nx, ny) = (nx as usize, ny as usize);
                        let i = ny * ww + nx;
                        if seen[i] == 0 && img.at(x0 + nx, y0 + ny) < thr {
                            seen[i] = 1;
                            stack.push((nx, ny));
                        }
                    }
                }
            }
            out.push(comp);
        }
    }
    out
}

/// Scratch buffers reused between calls.
#[derive(Default)]
pub struct Scratch {
    seen: Vec<u8>,
    mask: Vec<u8>,
    hist: Vec<u32>,
}

/// Local white and black levels of a window: the 90th and 2nd percentiles.
fn levels(
    img: &Gray,
    x0: usize,
    y0: usize,
    x1: usize,
    y1: usize,
    hist: &mut Vec<u32>,
) -> (f64, f64) {
    hist.clear();
    hist.resize(256, 0);
    for y in y0..y1 {
        for x in x0..x1 {
            hist[img.at(x, y) as usize] += 1;
        }
    }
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

/// Whether a blob found while tracking can be the marker of `kind`:
/// motion blur of up to `blur` pixels may lengthen it (its integrated
/// darkness, measured against the marker's sharp contrast, is kept).
fn accepts(b: &Blob, e: &Expected, kind: Kind, blur: f64) -> bool {
    let area_ok = (b.area / e.area(kind) - 1.0).abs() < 0.45;
    match kind {
        Kind::Dot => {
            let d = 2.0 * e.dot_radius;
            area_ok && (b.minor / d - 1.0).abs() < 0.4 && b.major < 1.4 * d + blur
        }
        Kind::Line => {
            area_ok
                && b.major > 0.7 * e.line_length
                && b.major < 1.3 * e.line_length + blur
                && b.minor < 1.8 * e.line_width + blur
                && b.minor < 0.6 * e.dot_radius * 2.0 + blur
        }
    }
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
    let x0 = (px - half).floor().max(0.0) as usize;
    let y0 = (py - half).floor().max(0.0) as usize;
    let x1 = ((px + half).ceil().max(0.0) as usize + 1).min(img.w);
    let y1 = ((py + half).ceil().max(0.0) as usize + 1).min(img.h);
    if x1 <= x0 + 4 || y1 <= y0 + 4 {
        return None;
    }
    let (white, black) = levels(img, x0, y0, x1, y1, &mut scratch.hist);
    let span = contrast.unwrap_or(white - black);
    if white - black < 40.0f64.min(0.25 * span) {
        return None;
    }
    let thr = ((white + black) / 2.0).round() as u8;
    let bright = white - 0.15 * (white - black);
    let sigma = noise(img, x0, y0, x1, y1, bright, &mut scratch.hist);
    let comps = components(img, x0, y0, x1, y1, thr, &mut scratch.seen);
    let mut best: Option<(f64, Blob)> = None;
    for c in comps
        .iter()
        .filter(|c| !c.touches_border && c.pixels.len() >= 4)
    {
        let b = measure(
            img,
            c,
            white,
            white - span,
            sigma,
            &mut scratch.mask,
            x0,
            y0,
            x1 - x0,
            y1 - y0,
        );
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
    // marker lies wholly inside at least one tile.
    let tile = (4.0 * e.line_length.max(4.0 * e.dot_radius)).ceil() as usize;
    let step = (tile / 2).max(8);
    let rows: Vec<usize> = (0..img.h).step_by(step).collect();
    let per_row: Vec<Vec<Candidate>> = rows
        .par_iter()
        .map_init(Scratch::default, |scratch, &y0| {
            row_candidates(img, e, y0, tile, step, scratch)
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

/// The blobs of one row of tiles (top edge `y0`), in tile order, each as
/// often as a tile sees it.
fn row_candidates(
    img: &Gray,
    e: &Expected,
    y0: usize,
    tile: usize,
    step: usize,
    scratch: &mut Scratch,
) -> Vec<Candidate> {
    let mut out = Vec::new();
    let mut x0 = 0;
    while x0 < img.w {
        let (x1, y1) = ((x0 + tile).min(img.w), (y0 + tile).min(img.h));
        let (white, black) = levels(img, x0, y0, x1, y1, &mut scratch.hist);
        if white - black >= 40.0 {
            let thr = ((white + black) / 2.0).round() as u8;
            let bright = white - 0.15 * (white - black);
            let sigma = noise(img, x0, y0, x1, y1, bright, &mut scratch.hist);
            for c in components(img, x0, y0, x1, y1, thr, &mut scratch.seen) {
                if c.touches_border || c.pixels.len() < 4 {
                    continue;
                }
                let b = measure(
                    img,
                    &c,
                    white,
                    black,
                    sigma,
                    &mut scratch.mask,
                    x0,
                    y0,
                    x1 - x0,
                    y1 - y0,
                );
                let verdict = classify(&b, e);
                let blob = Blob {
                    kind: *verdict.as_ref().unwrap_or(&Kind::Dot),
                    ..b
                };
                out.push(Candidate { blob, verdict });
            }
        }
        x0 += step;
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
