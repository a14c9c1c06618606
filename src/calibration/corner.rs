//! Sub-pixel chessboard corners by fitting a model of the blurred
//! X-junction to the pixels around each corner.
//!
//! cornerSubPix (the gradient-orthogonality estimator) locks onto the pixel
//! grid: measured on the synthetic rig at 0.7 px blur, its corners are off
//! the truth by up to 0.05 px per axis, a fixed pattern that repeats in every
//! still of a fixed rig and so never averages out, and that a lens fit reads
//! as distortion. Here the corner is instead the centre of
//!
//!   I(x) = a + b tanh(n1 . (x - p) / s) tanh(n2 . (x - p) / s),
//!
//! two blurred edges crossing at p with normals n1, n2, fitted by weighted
//! least squares over a disc around p. A straight X-junction is symmetric
//! about its centre under any blur, and so is the model, so whatever the
//! model's profile misses does not shift p.

use nalgebra::{SMatrix, SVector, Vector2};

/// An 8-bit grey image borrowed row by row.
pub(crate) struct GrayView<'a> {
    pub data: &'a [u8],
    pub width: usize,
    pub height: usize,
    pub stride: usize,
}

/// Why a corner fit was not accepted.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum FitFailure {
    /// The disc around the corner leaves the image.
    AtBorder,
    /// The fit did not settle, or settled on something that is not a
    /// corner (no contrast, an implausible blur, far from the start).
    NoCorner,
}

type Params = SVector<f64, 7>;

/// Refines the corner near `start`, whose two grid lines run along `u` and
/// `v` (image directions, any length), fitting the pixels within `radius`.
pub(crate) fn fit_corner(
    img: &GrayView,
    start: Vector2<f64>,
    u: Vector2<f64>,
    v: Vector2<f64>,
    radius: f64,
) -> Result<Vector2<f64>, FitFailure> {
    let r = radius.ceil() as i64 + 2;
    let (x0, y0) = (start.x.round() as i64 - r, start.y.round() as i64 - r);
    if x0 < 0 || y0 < 0 || x0 + 2 * r >= img.width as i64 || y0 + 2 * r >= img.height as i64 {
        return Err(FitFailure::AtBorder);
    }
    let mut pixels = Vec::with_capacity(((2 * r + 1) * (2 * r + 1)) as usize);
    for y in y0..=y0 + 2 * r {
        for x in x0..=x0 + 2 * r {
            let value = img.data[y as usize * img.stride + x as usize] as f64;
            pixels.push((Vector2::new(x as f64, y as f64), value));
        }
    }
    let normal = |d: Vector2<f64>| d.y.atan2(d.x) + std::f64::consts::FRAC_PI_2;
    let mut q = Params::from_column_slice(&[start.x, start.y, normal(u), normal(v), 0.0, 0.0, 1.0]);
    // Offset and contrast from the start: both enter linearly.
    let (mut sw, mut si, mut sm, mut smm, mut sim) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for (x, i) in &pixels {
        let w = weight_at(x, start, radius);
        let m = shape(x, &q);
        sw += w;
        si += w * i;
        sm += w * m;
        smm += w * m * m;
        sim += w * i * m;
    }
    let det = sw * smm - sm * sm;
    if det.abs() < 1e-9 {
        return Err(FitFailure::NoCorner);
    }
    q[4] = (si * smm - sm * sim) / det;
    q[5] = (sw * sim - sm * si) / det;
    // The weights follow the estimate: three passes, each a damped
    // Gauss-Newton fit with the disc held where the last pass left it.
    for _ in 0..3 {
        q = gauss_newton(&pixels, q, radius)?;
    }
    let p = Vector2::new(q[0], q[1]);
    let contrast = q[5].abs();
    if (p - start).norm() > 1.5 || !(0.2..=4.0).contains(&q[6].abs()) || contrast < 10.0 {
        return Err(FitFailure::NoCorner);
    }
    Ok(p)
}

/// One pass of damped Gauss-Newton from `q`, the weights' disc held at
/// its centre: at most 30 steps, each kept only when it lowers the cost.
fn gauss_newton(
    pixels: &[(Vector2<f64>, f64)],
    mut q: Params,
    radius: f64,
) -> Result<Params, FitFailure> {
    let centre = Vector2::new(q[0], q[1]);
    let mut lambda = 1e-3;
    let mut cost = cost_of(pixels, &q, centre, radius);
    for _ in 0..30 {
        let (mut jtj, mut jtr) = (SMatrix::<f64, 7, 7>::zeros(), Params::zeros());
        for (x, i) in pixels {
            let w = weight_at(x, centre, radius);
            if w == 0.0 {
                continue;
            }
            let (m, j) = model(x, &q);
            jtj += w * j * j.transpose();
            jtr += w * (i - m) * j;
        }
        let mut damped = jtj;
        for k in 0..7 {
            damped[(k, k)] *= 1.0 + lambda;
        }
        let Some(step) = damped.cholesky().map(|c| c.solve(&jtr)) else {
            return Err(FitFailure::NoCorner);
        };
        let trial = q + step;
        let trial_cost = cost_of(pixels, &trial, centre, radius);
        if trial_cost < cost {
            q = trial;
            cost = trial_cost;
            lambda = (lambda * 0.3).max(1e-9);
            if step[0].hypot(step[1]) < 1e-6 {
                break;
            }
        } else {
            lambda *= 10.0;
            if lambda > 1e6 {
                break;
            }
        }
    }
    Ok(q)
}

/// A smooth disc: Gaussian weights cut at `radius`.
fn weight_at(x: &Vector2<f64>, centre: Vector2<f64>, radius: f64) -> f64 {
    let d2 = (x - centre).norm_squared();
    if d2 > radius * radius {
        0.0
    } else {
        (-d2 / (0.5 * radius * radius)).exp()
    }
}

fn cost_of(pixels: &[(Vector2<f64>, f64)], q: &Params, centre: Vector2<f64>, radius: f64) -> f64 {
    pixels
        .iter()
        .map(|(x, i)| {
            let r = i - (q[4] + q[5] * shape(x, q));
            weight_at(x, centre, radius) * r * r
        })
        .sum()
}

/// The junction's unit-contrast shape at `x`.
fn shape(x: &Vector2<f64>, q: &Params) -> f64 {
    let d = x - Vector2::new(q[0], q[1]);
    let (s1, c1) = q[2].sin_cos();
    let (s2, c2) = q[3].sin_cos();
    ((c1 * d.x + s1 * d.y) / q[6]).tanh() * ((c2 * d.x + s2 * d.y) / q[6]).tanh()
}

/// The model's value at `x` and its derivatives in the parameters.
fn model(x: &Vector2<f64>, q: &Params) -> (f64, Params) {
    let d = x - Vector2::new(q[0], q[1]);
    let (s1, c1) = q[2].sin_cos();
    let (s2, c2) = q[3].sin_cos();
    let s = q[6];
    let (d1, d2) = (c1 * d.x + s1 * d.y, c2 * d.x + s2 * d.y);
    let (t1, t2) = ((d1 / s).tanh(), (d2 / s).tanh());
    let (g1, g2) = ((1.0 - t1 * t1) / s, (1.0 - t2 * t2) / s);
    let b = q[5];
    let j = Params::from_column_slice(&[
        -b * (t2 * g1 * c1 + t1 * g2 * c2),
        -b * (t2 * g1 * s1 + t1 * g2 * s2),
        b * t2 * g1 * (-s1 * d.x + c1 * d.y),
        b * t1 * g2 * (-s2 * d.x + c2 * d.y),
        1.0,
        t1 * t2,
        -b * (t2 * g1 * d1 + t1 * g2 * d2) / s,
    ]);
    (q[4] + b * t1 * t2, j)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An X-junction drawn with 16 x 16 supersampling, edges along `u`, `v`.
    fn junction(p: Vector2<f64>, u: Vector2<f64>, v: Vector2<f64>) -> Vec<u8> {
        let (n1, n2) = (Vector2::new(-u.y, u.x), Vector2::new(-v.y, v.x));
        let mut img = vec![0u8; 40 * 40];
        for y in 0..40 {
            for x in 0..40 {
                let mut s = 0.0f64;
                for k in 0..256 {
                    let q = Vector2::new(
                        x as f64 - 0.5 + ((k % 16) as f64 + 0.5) / 16.0,
                        y as f64 - 0.5 + ((k / 16) as f64 + 0.5) / 16.0,
                    ) - p;
                    s += if n1.dot(&q) * n2.dot(&q) > 0.0 {
                        220.0
                    } else {
                        30.0
                    };
                }
                img[y * 40 + x] = (s / 256.0).round() as u8;
            }
        }
        img
    }

    /// The hardest case for any estimator: perfectly sharp edges, skewed by
    /// perspective, at ten sub-pixel phases. The fit is held to 0.035 px
    /// and to under half of cornerSubPix's worst error on the same images.
    #[test]
    fn finds_sharp_skewed_junctions() {
        use opencv::core::{Mat, Point2f, Size, TermCriteria, Vector};
        let (u, v) = (Vector2::new(1.0, 0.2), Vector2::new(-0.5, 1.0));
        let (mut worst, mut worst_subpix): (f64, f64) = (0.0, 0.0);
        for k in 0..10 {
            let p = Vector2::new(19.0 + 0.1 * k as f64, 20.0 + 0.037 * k as f64);
            let data = junction(p, u, v);
            let img = GrayView {
                data: &data,
                width: 40,
                height: 40,
                stride: 40,
            };
            let got = fit_corner(&img, p + Vector2::new(0.4, -0.3), u, v, 7.0).unwrap();
            worst = worst.max((got - p).norm());
            let m = Mat::new_rows_cols_with_data(40, 40, &data).unwrap();
            let mut pts =
                Vector::<Point2f>::from_iter([Point2f::new(p.x as f32 + 0.4, p.y as f32 - 0.3)]);
            opencv::imgproc::corner_sub_pix(
                &m,
                &mut pts,
                Size::new(7, 7),
                Size::new(-1, -1),
                TermCriteria::new(3, 100, 1e-6).unwrap(),
            )
            .unwrap();
            let q = pts.get(0).unwrap();
            worst_subpix = worst_subpix.max((Vector2::new(q.x as f64, q.y as f64) - p).norm());
        }
        assert!(
            worst < 0.035 && worst < worst_subpix / 2.0,
            "worst {worst} px, cornerSubPix {worst_subpix} px"
        );
    }
}
