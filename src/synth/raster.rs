//! Exact-area-coverage rasterisation of polygons into a float image.
//!
//! Each polygon edge adds, to an accumulation buffer, the signed area it
//! sweeps in every cell it crosses; a running sum along each row then gives
//! every cell's exact covered fraction (nonzero winding, clamped to 1). Edges
//! are straight, so any shape is drawn as a polygon; circles use enough
//! vertices that the polygon's area error is far below a pixel's noise.
//! Polygons that share edges but do not overlap (the squares of a
//! chessboard) go into one layer, so their coverages add exactly.

/// A float image: row-major, `w * h` cells, cell (i, j) covers
/// `[i, i+1) x [j, j+1)` in buffer coordinates.
#[derive(Debug, Clone)]
pub struct Image {
    pub w: usize,
    pub h: usize,
    pub px: Vec<f32>,
}

impl Image {
    pub fn new(w: usize, h: usize, value: f32) -> Image {
        Image {
            w,
            h,
            px: vec![value; w * h],
        }
    }
}

/// One layer being rasterised: polygons added to it are composited onto an
/// image in one go, with one grey value.
pub struct Layer {
    w: usize,
    h: usize,
    stride: usize,
    acc: Vec<f64>,
    // Bounding box of touched cells: x0..x1, y0..y1 (exclusive ends).
    bx0: usize,
    bx1: usize,
    by0: usize,
    by1: usize,
}

impl Layer {
    /// A layer for an image of `w x h` cells.
    pub fn new(w: usize, h: usize) -> Layer {
        let stride = w + 2;
        Layer {
            w,
            h,
            stride,
            acc: vec![0.0; stride * h],
            bx0: usize::MAX,
            bx1: 0,
            by0: usize::MAX,
            by1: 0,
        }
    }

    /// Adds a closed polygon (vertices in buffer coordinates).
    pub fn polygon(&mut self, pts: &[[f64; 2]]) {
        for i in 0..pts.len() {
            let p = pts[i];
            let q = pts[(i + 1) % pts.len()];
            self.edge(p, q);
        }
    }

    /// Adds one directed edge, clipped to the buffer: the parts left of it
    /// run along x = 0, the parts right of it along x = w, which keeps the
    /// winding of every cell inside exact.
    fn edge(&mut self, p: [f64; 2], q: [f64; 2]) {
        let w = self.w as f64;
        let mut ts = [0.0, 1.0, 2.0, 2.0];
        let mut n = 2;
        let dx = q[0] - p[0];
        if dx != 0.0 {
            for bound in [0.0, w] {
                let t = (bound - p[0]) / dx;
                if t > 0.0 && t < 1.0 {
                    ts[n] = t;
                    n += 1;
                }
            }
        }
        let ts = &mut ts[..n];
        ts.sort_by(|a, b| a.total_cmp(b));
        for k in 0..n - 1 {
            let at = |t: f64| [(p[0] + t * dx).clamp(0.0, w), p[1] + t * (q[1] - p[1])];
            self.clipped_edge(at(ts[k]), at(ts[k + 1]));
        }
    }

    fn clipped_edge(&mut self, p: [f64; 2], q: [f64; 2]) {
        if p[1] == q[1] {
            return;
        }
        let (dir, a, b) = if p[1] < q[1] {
            (1.0, p, q)
        } else {
            (-1.0, q, p)
        };
        let h = self.h as f64;
        if b[1] <= 0.0 || a[1] >= h {
            return;
        }
        let dxdy = (b[0] - a[0]) / (b[1] - a[1]);
        let ya = a[1].max(0.0);
        let yb = b[1].min(h);
        let x_at = |y: f64| a[0] + (y - a[1]) * dxdy;
        let r0 = ya.floor() as usize;
        let r1 = (yb.ceil() as usize).min(self.h);
        self.by0 = self.by0.min(r0);
        self.by1 = self.by1.max(r1);
        for row in r0..r1 {
            let y0 = ya.max(row as f64);
            let y1 = yb.min(row as f64 + 1.0);
            if y1 <= y0 {
                continue;
            }
            let d = dir * (y1 - y0);
            let (xs, xe) = (x_at(y0), x_at(y1));
            let (xl, xr) = if xs < xe { (xs, xe) } else { (xe, xs) };
            let xl = xl.clamp(0.0, self.w as f64);
            let xr = xr.clamp(0.0, self.w as f64);
            let i0 = xl.floor() as usize;
            let i1 = xr.floor() as usize;
            self.bx0 = self.bx0.min(i0);
            self.bx1 = self.bx1.max(i1 + 2);
            let line = &mut self.acc[row * self.stride..(row + 1) * self.stride];
            // frac(i): the mean, over the edge piece, of the part of cell i
            // that lies right of the edge.
            let span = xr - xl;
            let frac = |i: usize| -> f64 {
                let e = i as f64 + 1.0;
                if span < 1e-12 {
                    (e - 0.5 * (xl + xr)).clamp(0.0, 1.0)
                } else {
                    (ramp(e - xl) - ramp(e - xr)) / span
                }
            };
            let mut prev = 0.0;
            for (i, cell) in line.iter_mut().enumerate().take(i1 + 1).skip(i0) {
                let f = frac(i);
                *cell += d * (f - prev);
                prev = f;
            }
            line[i1 + 1] += d * (1.0 - prev);
        }
    }

    /// Composites the layer onto `img` with grey value `value` (coverage
    /// `c`: `img = img (1 - c) + value c`) and clears the layer.
    pub fn composite(&mut self, img: &mut Image, value: f32) {
        debug_assert_eq!((img.w, img.h), (self.w, self.h));
        if self.by0 >= self.by1 {
            return;
        }
        let x1 = self.bx1.min(self.stride);
        for row in self.by0..self.by1 {
            let line = &mut self.acc[row * self.stride..(row + 1) * self.stride];
            let out = &mut img.px[row * self.w..(row + 1) * self.w];
            let mut sum = 0.0;
            for i in self.bx0..x1 {
                sum += line[i];
                line[i] = 0.0;
                if i < self.w {
                    let c = sum.abs().min(1.0) as f32;
                    if c > 0.0 {
                        out[i] += (value - out[i]) * c;
                    }
                }
            }
        }
        self.bx0 = usize::MAX;
        self.bx1 = 0;
        self.by0 = usize::MAX;
        self.by1 = 0;
    }
}

/// Integral of clamp(z, 0, 1) from -inf to z.
#[inline]
fn ramp(z: f64) -> f64 {
    if z <= 0.0 {
        0.0
    } else if z < 1.0 {
        0.5 * z * z
    } else {
        z - 0.5
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn coverage(pts: &[[f64; 2]], w: usize, h: usize) -> Image {
        let mut img = Image::new(w, h, 0.0);
        let mut layer = Layer::new(w, h);
        layer.polygon(pts);
        layer.composite(&mut img, 1.0);
        img
    }

    #[test]
    fn triangle_area_and_centroid_are_exact() {
        let tri = [[1.3, 1.7], [9.45, 2.2], [4.1, 8.9]];
        let img = coverage(&tri, 12, 12);
        let area: f64 = img.px.iter().map(|&v| v as f64).sum();
        let exact = 0.5
            * ((tri[1][0] - tri[0][0]) * (tri[2][1] - tri[0][1])
                - (tri[2][0] - tri[0][0]) * (tri[1][1] - tri[0][1]))
                .abs();
        assert!((area - exact).abs() < 1e-5, "{area} vs {exact}");
    }

    #[test]
    fn clipped_square_covers_inside_cells() {
        // A square that hangs over every border.
        let img = coverage(
            &[[-3.0, -2.0], [13.0, -2.0], [13.0, 9.5], [-3.0, 9.5]],
            10,
            10,
        );
        for j in 0..9 {
            for i in 0..10 {
                assert!((img.px[j * 10 + i] - 1.0).abs() < 1e-6);
            }
        }
        for i in 0..10 {
            assert!((img.px[90 + i] - 0.5).abs() < 1e-6);
        }
    }

    #[test]
    fn adjacent_squares_sum_exactly() {
        let mut img = Image::new(6, 6, 0.0);
        let mut layer = Layer::new(6, 6);
        layer.polygon(&[[1.5, 1.5], [3.25, 1.5], [3.25, 3.25], [1.5, 3.25]]);
        layer.polygon(&[[3.25, 3.25], [5.0, 3.25], [5.0, 5.0], [3.25, 5.0]]);
        layer.polygon(&[[3.25, 1.5], [5.0, 1.5], [5.0, 3.25], [3.25, 3.25]]);
        layer.composite(&mut img, 1.0);
        // The cell holding the shared corner is three-quarters covered.
        assert!((img.px[3 * 6 + 3] - 0.8125).abs() < 1e-6, "{}", img.px[21]);
    }
}
