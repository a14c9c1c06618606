//! Finding the plate markers in a grey frame: dark blobs on the plates'
//! white faces, measured to sub-pixel precision. Dots are round blobs of the
//! expected size, lines thin elongated blobs of the expected length;
//! everything else dark (rolls, beam, cables, plate edges, chessboard
//! squares) is rejected by shape. Per frame only small windows around the
//! predicted positions are examined; the whole frame is searched only to
//! acquire or re-acquire markers.

/// A borrowed 8-bit grey frame, row-major, one byte per pixel.
#[derive(Clone, Copy)]
pub struct Gray<'a> {
    pub w: usize,
    pub h: usize,
    pub px: &'a [u8],
}

impl Gray<'_> {
    #[inline]
    pub fn at(&self, x: usize, y: usize) -> u8 {
        self.px[y * self.w + x]
    }

    /// Row `y`'s pixels from column `x0` to `x1` (exclusive).
    #[inline]
    fn row(&self, y: usize, x0: usize, x1: usize) -> &[u8] {
        &self.px[y * self.w + x0..y * self.w + x1]
    }
}

/// A window of a frame: columns `x0..x1`, rows `y0..y1`.
#[derive(Debug, Clone, Copy)]
struct Window {
    x0: usize,
    y0: usize,
    x1: usize,
    y1: usize,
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
fn noise(img: &Gray, win: Window, bright: f64, hist: &mut Vec<u32>) -> f64 {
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

/// A dark connected component in a window: its runs of pixels (row,
/// first column, one past the last; frame coordinates), its bounding box
/// and pixel count.
struct Component {
    runs: Vec<(usize, usize, usize)>,
    pixels: usize,
    /// Bounding box, inclusive (frame coordinates).
    x_min: usize,
    x_max: usize,
    y_min: usize,
    y_max: usize,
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
fn measure(
    img: &Gray,
    comp: &Component,
    (white, black): (f64, f64),
    sigma: f64,
    mask: &mut Vec<u8>,
    win: Window,
) -> Blob {
    // The component grown by `GROW` pixels, within its bounding box so
    // grown (clipped to the window); the sums below run over it in
    // row-major order.
    const GROW: usize = 2;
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
    let span = (white - black).max(1.0);
    let (mut s, mut sx, mut sy) = (0.0, 0.0, 0.0);
    let (mut sxx, mut syy, mut sxy) = (0.0, 0.0, 0.0);
    for y in by0..by1 {
        for x in bx0..bx1 {
            if mask[(y - by0) * bw + x - bx0] == 0 {
                continue;
            }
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
    for y in by0..by1 {
        for x in bx0..bx1 {
            if mask[(y - by0) * bw + x - bx0] == 0 {
                continue;
            }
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

/// Dark components (below `thr`) in a window, 8-connected: each row's
/// runs of dark pixels, joined to the runs they touch in the row above
/// (union-find over runs). In the order of their first pixel, row-major.
fn components(img: &Gray, win: Window, thr: u8, scratch: &mut Scratch) -> Vec<Component> {
    let Window { x0, y0, x1, y1 } = win;
    let (runs, parent) = (&mut scratch.runs, &mut scratch.parent);
    runs.clear();
    parent.clear();
    fn root(parent: &mut [usize], mut i: usize) -> usize {
        while parent[i] != i {
            parent[i] = parent[parent[i]];
            i = parent[i];
        }
        i
    }
    // Runs of the row above: indices into `runs`.
    let mut above = 0..0;
    for y in y0..y1 {
        let first = runs.len();
        let line = img.row(y, x0, x1);
        let mut i = 0;
        while let Some(p) = line[i..].iter().position(|&v| v < thr) {
            let start = i + p;
            i = line[start..]
                .iter()
                .position(|&v| v >= thr)
                .map_or(line.len(), |q| start + q);
            let (s, x) = (x0 + start, x0 + i);
            let me = runs.len();
            runs.push((y, s, x));
            parent.push(me);
            // Runs above within one column of this one (8-connected);
            // those ending left of it cannot touch later runs either.
            while above.start < above.end && runs[above.start].2 < s {
                above.start += 1;
            }
            for k in above.clone() {
                if runs[k].1 > x {
                    break;
                }
                let (a, b) = (root(parent, k), root(parent, me));
                // The older run stays the root: the component's first.
                parent[a.max(b)] = a.min(b);
            }
        }
        above = first..runs.len();
    }
    // Roots are each component's first run, so the components come out
    // in the order of their first pixel.
    let mut index = vec![usize::MAX; runs.len()];
    let mut out: Vec<Component> = Vec::new();
    for (k, &(y, s, e)) in runs.iter().enumerate() {
        let r = root(parent, k);
        if index[r] == usize::MAX {
            index[r] = out.len();
            out.push(Component {
                runs: Vec::new(),
                pixels: 0,
                x_min: s,
                x_max: e - 1,
                y_min: y,
                y_max: y,
                touches_border: false,
            });
        }
        let c = &mut out[index[r]];
        c.runs.push((y, s, e));
        c.pixels += e - s;
        c.x_min = c.x_min.min(s);
        c.x_max = c.x_max.max(e - 1);
        c.y_max = y;
        c.touches_border |= y == y0 || y + 1 == y1 || s == x0 || e == x1;
    }
    out
}

/// Scratch buffers reused between calls.
#[derive(Default)]
pub struct Scratch {
    runs: Vec<(usize, usize, usize)>,
    parent: Vec<usize>,
    mask: Vec<u8>,
    hist: Vec<u32>,
}

/// Local white and black levels of a window: the 90th and 2nd percentiles.
fn levels(img: &Gray, win: Window, hist: &mut Vec<u32>) -> (f64, f64) {
    hist.clear();
    hist.resize(256, 0);
    histogram(img, win, hist);
    percentiles(hist)
}

/// Adds the window's grey levels to `hist` (256 bins).
fn histogram(img: &Gray, win: Window, hist: &mut [u32]) {
    for y in win.y0..win.y1 {
        for &v in img.row(y, win.x0, win.x1) {
            hist[v as usize] += 1;
        }
    }
}

/// The white and black levels of a histogram: its 90th and 2nd
/// percentiles.
fn percentiles(hist: &[u32]) -> (f64, f64) {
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
    for c in components(img, win, thr, scratch) {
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
