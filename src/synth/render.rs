//! Renders the scene into 8-bit grey frames: exact-coverage rasterisation of
//! the ideal (undistorted) image at supersampling, lens distortion by
//! remapping every output sub-pixel through the exact inverse, then the image
//! effects (blur, noise). The static scene is drawn once; each frame redraws
//! only the region the moving parts can reach.

use super::raster::{Image, Layer};
use super::scene::{Paint, Scene};
use crate::params::RunParams;
use crate::rig::Rig;
use nalgebra::Vector2;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Image effects applied after rendering.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Effects {
    /// Standard deviation of additive Gaussian noise (grey levels).
    pub noise_sigma: f64,
    /// Standard deviation of the Gaussian optical blur (pixels).
    pub blur_sigma: f64,
    /// Exposure time (s): motion during it is integrated (motion blur).
    /// Zero renders each frame at its instant.
    pub exposure_s: f64,
    /// H.264 constant rate factor (lower is better); MJPEG uses it as its
    /// quality scale divided by 8.
    pub crf: u32,
}

impl Effects {
    /// No noise, no blur, no motion blur, near-lossless compression.
    pub fn clean() -> Effects {
        Effects {
            noise_sigma: 0.0,
            blur_sigma: 0.0,
            exposure_s: 0.0,
            crf: 10,
        }
    }
}

impl Default for Effects {
    /// What a lab camera gives: some sensor noise, slight optical blur, a
    /// short exposure and the encoder's usual compression.
    fn default() -> Self {
        Effects {
            noise_sigma: 2.0,
            blur_sigma: 0.7,
            exposure_s: 1.0 / 250.0,
            crf: 20,
        }
    }
}

/// A rectangle of cells: x0..x1, y0..y1.
#[derive(Debug, Clone, Copy)]
struct Rect {
    x0: usize,
    y0: usize,
    x1: usize,
    y1: usize,
}

/// A renderer for one scene; holds the remap table and the static scene.
pub struct Renderer<'a> {
    scene: &'a Scene,
    rig: &'a Rig,
    s: usize,
    w: usize,
    h: usize,
    /// For every output pixel, its s*s sub-pixel sample positions in the
    /// ideal buffer (cell-centre coordinates).
    map: Vec<[f32; 2]>,
    ideal_static: Image,
    sharp_static: Vec<f32>,
}

/// The region of a run's moving parts, prepared once per run.
pub struct MovingRegion {
    out: Rect,
    ideal: Rect,
}

const SUPERSAMPLE: usize = 2;

impl<'a> Renderer<'a> {
    /// Prepares the remap table and draws the static scene; `with_static`
    /// false leaves out the rig (for hand-held board frames, whose paints
    /// are drawn with [`Renderer::still`]).
    pub fn new(scene: &'a Scene, rig: &'a Rig) -> Renderer<'a> {
        let s = SUPERSAMPLE;
        let (w, h) = (scene.camera.width as usize, scene.camera.height as usize);
        let cam = scene.camera;
        let map: Vec<[f32; 2]> = (0..h)
            .into_par_iter()
            .flat_map_iter(|y| {
                (0..w).flat_map(move |x| {
                    (0..s * s).map(move |k| {
                        let (a, b) = ((k % s) as f64, (k / s) as f64);
                        let d = Vector2::new(
                            x as f64 + (a + 0.5) / s as f64 - 0.5,
                            y as f64 + (b + 0.5) / s as f64 - 0.5,
                        );
                        let u = cam.undistort_pixel(d);
                        [
                            (s as f64 * (u.x + 0.5) - 0.5) as f32,
                            (s as f64 * (u.y + 0.5) - 0.5) as f32,
                        ]
                    })
                })
            })
            .collect();
        let mut r = Renderer {
            scene,
            rig,
            s,
            w,
            h,
            map,
            ideal_static: Image::new(0, 0, 0.0),
            sharp_static: Vec::new(),
        };
        r.ideal_static = r.draw_ideal(&scene.static_paints(rig));
        r.sharp_static = r.remap_all(&r.ideal_static);
        r
    }

    /// A full ideal image: background gradient, then `paints` in order.
    fn draw_ideal(&self, paints: &[Paint]) -> Image {
        let (iw, ih) = (self.w * self.s, self.h * self.s);
        let mut img = Image::new(iw, ih, 0.0);
        img.px.par_chunks_mut(iw).enumerate().for_each(|(y, row)| {
            for (x, v) in row.iter_mut().enumerate() {
                *v = 105.0 + 55.0 * x as f32 / iw as f32 + 25.0 * y as f32 / ih as f32;
            }
        });
        self.paint(&mut img, paints, 0.0, 0.0);
        img
    }

    /// Composites `paints` (ideal pixel coordinates) into `img`, whose cell
    /// (0, 0) is the ideal buffer's cell (ox, oy).
    fn paint(&self, img: &mut Image, paints: &[Paint], ox: f64, oy: f64) {
        let s = self.s as f64;
        let mut layer = Layer::new(img.w, img.h);
        let mut pts = Vec::new();
        for p in paints {
            for poly in &p.polys {
                pts.clear();
                pts.extend(
                    poly.iter()
                        .map(|v| [s * (v.x + 0.5) - ox, s * (v.y + 0.5) - oy]),
                );
                layer.polygon(&pts);
            }
            layer.composite(img, p.value);
        }
    }

    /// Output pixel value from the ideal buffer `img` whose origin is cell
    /// (ox, oy) of the full ideal buffer.
    #[inline]
    fn sample(&self, img: &Image, pixel: usize, ox: f32, oy: f32) -> f32 {
        let n = self.s * self.s;
        let m = &self.map[pixel * n..(pixel + 1) * n];
        m.iter()
            .map(|q| img.bilinear(q[0] - ox, q[1] - oy))
            .sum::<f32>()
            / n as f32
    }

    fn remap_all(&self, img: &Image) -> Vec<f32> {
        let mut out = vec![0.0f32; self.w * self.h];
        out.par_chunks_mut(self.w).enumerate().for_each(|(y, row)| {
            for (x, v) in row.iter_mut().enumerate() {
                *v = self.sample(img, y * self.w + x, 0.0, 0.0);
            }
        });
        out
    }

    /// The static scene alone, sharp (no effects).
    pub fn static_frame(&self) -> Vec<f32> {
        self.sharp_static.clone()
    }

    /// A frame of the background alone plus `paints` (used for hand-held
    /// board frames, where the whole scene changes every frame).
    pub fn still(&self, paints: &[Paint]) -> Vec<f32> {
        self.remap_all(&self.draw_ideal(paints))
    }

    /// The region that the moving parts of a run reach for angles within
    /// `[-max_deg, max_deg]`.
    pub fn moving_region(&self, params: &RunParams, max_deg: f64) -> MovingRegion {
        let (mut x0, mut y0, mut x1, mut y1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
        let n = 24;
        for k in 0..=n {
            let a = -max_deg + 2.0 * max_deg * k as f64 / n as f64;
            for p in self.scene.moving_paints(self.rig, params, a) {
                for v in p.polys.iter().flatten() {
                    let d = self.scene.camera.distort_pixel(*v);
                    x0 = x0.min(d.x);
                    y0 = y0.min(d.y);
                    x1 = x1.max(d.x);
                    y1 = y1.max(d.y);
                }
            }
        }
        let pad = 4.0;
        let clamp = |v: f64, hi: usize| v.clamp(0.0, hi as f64) as usize;
        let out = Rect {
            x0: clamp((x0 - pad).floor(), self.w),
            y0: clamp((y0 - pad).floor(), self.h),
            x1: clamp((x1 + pad).ceil() + 1.0, self.w),
            y1: clamp((y1 + pad).ceil() + 1.0, self.h),
        };
        let (mut ix0, mut iy0, mut ix1, mut iy1) = (f32::MAX, f32::MAX, f32::MIN, f32::MIN);
        let n = self.s * self.s;
        for y in out.y0..out.y1 {
            for x in out.x0..out.x1 {
                let p = y * self.w + x;
                for q in &self.map[p * n..(p + 1) * n] {
                    ix0 = ix0.min(q[0]);
                    iy0 = iy0.min(q[1]);
                    ix1 = ix1.max(q[0]);
                    iy1 = iy1.max(q[1]);
                }
            }
        }
        let (iw, ih) = (self.ideal_static.w, self.ideal_static.h);
        let ideal = Rect {
            x0: clamp((ix0 - 2.0).floor() as f64, iw),
            y0: clamp((iy0 - 2.0).floor() as f64, ih),
            x1: clamp((ix1 + 3.0).ceil() as f64, iw),
            y1: clamp((iy1 + 3.0).ceil() as f64, ih),
        };
        MovingRegion { out, ideal }
    }

    /// A sharp frame of a run: the static scene with the moving parts drawn
    /// at each angle of `alphas_deg`, averaged (one angle: no motion blur).
    pub fn frame(&self, region: &MovingRegion, params: &RunParams, alphas_deg: &[f64]) -> Vec<f32> {
        let r = region.ideal;
        let (rw, rh) = (r.x1 - r.x0, r.y1 - r.y0);
        let mut crop = Image::new(rw, rh, 0.0);
        for y in 0..rh {
            let src = (r.y0 + y) * self.ideal_static.w + r.x0;
            crop.px[y * rw..(y + 1) * rw].copy_from_slice(&self.ideal_static.px[src..src + rw]);
        }
        let mut acc = Image::new(rw, rh, 0.0);
        let mut work = crop.clone();
        for &a in alphas_deg {
            work.px.copy_from_slice(&crop.px);
            let paints = self.scene.moving_paints(self.rig, params, a);
            self.paint(&mut work, &paints, r.x0 as f64, r.y0 as f64);
            for (s, v) in acc.px.iter_mut().zip(&work.px) {
                *s += v;
            }
        }
        let inv = 1.0 / alphas_deg.len().max(1) as f32;
        acc.px.iter_mut().for_each(|v| *v *= inv);
        let mut out = self.sharp_static.clone();
        let o = region.out;
        let (ox, oy) = (r.x0 as f32, r.y0 as f32);
        out[o.y0 * self.w..o.y1 * self.w]
            .par_chunks_mut(self.w)
            .enumerate()
            .for_each(|(j, row)| {
                let y = o.y0 + j;
                for x in o.x0..o.x1 {
                    row[x] = self.sample(&acc, y * self.w + x, ox, oy);
                }
            });
        out
    }
}

/// Applies blur and noise to a sharp frame and quantises it to 8 bits.
/// `seed` makes the noise reproducible.
pub fn finish(frame: &[f32], w: usize, h: usize, fx: &Effects, seed: u64) -> Vec<u8> {
    let blurred;
    let src = if fx.blur_sigma > 0.0 {
        blurred = gaussian_blur(frame, w, h, fx.blur_sigma as f32);
        &blurred
    } else {
        frame
    };
    let sigma = fx.noise_sigma as f32;
    let mut out = vec![0u8; w * h];
    out.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
        let mut rng = SplitMix::new(seed ^ (y as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15));
        for (x, o) in row.iter_mut().enumerate() {
            let n = if sigma > 0.0 {
                sigma * rng.gaussian()
            } else {
                0.0
            };
            *o = (src[y * w + x] + n).round().clamp(0.0, 255.0) as u8;
        }
    });
    out
}

/// Separable Gaussian blur, clamping at the borders.
fn gaussian_blur(src: &[f32], w: usize, h: usize, sigma: f32) -> Vec<f32> {
    let r = (3.0 * sigma).ceil() as isize;
    let mut k: Vec<f32> = (-r..=r)
        .map(|i| (-(i * i) as f32 / (2.0 * sigma * sigma)).exp())
        .collect();
    let sum: f32 = k.iter().sum();
    k.iter_mut().for_each(|v| *v /= sum);
    let mut tmp = vec![0.0f32; w * h];
    tmp.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
        let line = &src[y * w..(y + 1) * w];
        for (x, o) in row.iter_mut().enumerate() {
            let mut acc = 0.0;
            for (j, kv) in k.iter().enumerate() {
                let xi = (x as isize + j as isize - r).clamp(0, w as isize - 1) as usize;
                acc += kv * line[xi];
            }
            *o = acc;
        }
    });
    let mut out = vec![0.0f32; w * h];
    out.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
        for (j, kv) in k.iter().enumerate() {
            let yi = (y as isize + j as isize - r).clamp(0, h as isize - 1) as usize;
            let line = &tmp[yi * w..(yi + 1) * w];
            for (o, v) in row.iter_mut().zip(line) {
                *o += kv * v;
            }
        }
    });
    out
}

/// A small, fast, reproducible random generator (SplitMix64) for image noise
/// and the synthetic rig's choices; not for anything cryptographic.
pub struct SplitMix(u64);

impl SplitMix {
    pub fn new(seed: u64) -> SplitMix {
        SplitMix(seed)
    }

    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in (0, 1).
    pub fn uniform(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }

    /// Standard normal (Box-Muller).
    pub fn gaussian(&mut self) -> f32 {
        let (u, v) = (self.uniform(), self.uniform());
        ((-2.0 * u.ln()).sqrt() * (2.0 * std::f64::consts::PI * v).cos()) as f32
    }
}
