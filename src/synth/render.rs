//! Renders the scene into 8-bit grey frames. Every shape's outline is
//! carried through the lens exactly (edges subdivided to under a pixel in the
//! ideal image, every vertex distorted by the camera's model) and filled with
//! exact area coverage in the final image: the limit of infinite
//! supersampling, with no resampling step to shift edges. Then the image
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

/// A rectangle of pixels: x0..x1, y0..y1.
#[derive(Debug, Clone, Copy)]
pub struct MovingRegion {
    x0: usize,
    y0: usize,
    x1: usize,
    y1: usize,
}

/// A renderer for one scene; holds the static scene, drawn once.
pub struct Renderer<'a> {
    scene: &'a Scene,
    rig: &'a Rig,
    background: Image,
    sharp_static: Image,
}

impl<'a> Renderer<'a> {
    /// Draws the background and the static scene.
    pub fn new(scene: &'a Scene, rig: &'a Rig) -> Renderer<'a> {
        let (w, h) = (scene.camera.width as usize, scene.camera.height as usize);
        let mut background = Image::new(w, h, 0.0);
        background
            .px
            .par_chunks_mut(w)
            .enumerate()
            .for_each(|(y, row)| {
                for (x, v) in row.iter_mut().enumerate() {
                    *v = 105.0 + 55.0 * x as f32 / w as f32 + 25.0 * y as f32 / h as f32;
                }
            });
        let mut r = Renderer {
            scene,
            rig,
            sharp_static: background.clone(),
            background,
        };
        let mut img = r.background.clone();
        r.paint(&mut img, &scene.static_paints(rig), 0, 0);
        r.sharp_static = img;
        r
    }

    /// The outline of an ideal-image polygon in the distorted image, in the
    /// buffer coordinates of an image whose cell (0, 0) is pixel (ox, oy).
    fn outline(&self, poly: &[Vector2<f64>], ox: usize, oy: usize, out: &mut Vec<[f64; 2]>) {
        out.clear();
        let cam = &self.scene.camera;
        let (ox, oy) = (ox as f64 - 0.5, oy as f64 - 0.5);
        for i in 0..poly.len() {
            let (a, b) = (poly[i], poly[(i + 1) % poly.len()]);
            let n = ((b - a).norm() / 0.75).ceil().max(1.0) as usize;
            for k in 0..n {
                let p = cam.distort_pixel(a + (b - a) * (k as f64 / n as f64));
                out.push([p.x - ox, p.y - oy]);
            }
        }
    }

    /// Composites `paints` into `img`, whose cell (0, 0) is pixel (ox, oy).
    fn paint(&self, img: &mut Image, paints: &[Paint], ox: usize, oy: usize) {
        let mut layer = Layer::new(img.w, img.h);
        let mut pts = Vec::new();
        for p in paints {
            for poly in &p.polys {
                self.outline(poly, ox, oy, &mut pts);
                layer.polygon(&pts);
            }
            layer.composite(img, p.value);
        }
    }

    /// The background alone plus `paints` (used for hand-held board frames,
    /// where the whole scene changes every frame).
    pub fn still(&self, paints: &[Paint]) -> Vec<f32> {
        let mut img = self.background.clone();
        self.paint(&mut img, paints, 0, 0);
        img.px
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
        let (w, h) = (self.sharp_static.w, self.sharp_static.h);
        let clamp = |v: f64, hi: usize| v.clamp(0.0, hi as f64) as usize;
        let pad = 4.0;
        MovingRegion {
            x0: clamp((x0 - pad).floor(), w),
            y0: clamp((y0 - pad).floor(), h),
            x1: clamp((x1 + pad).ceil() + 1.0, w),
            y1: clamp((y1 + pad).ceil() + 1.0, h),
        }
    }

    /// A sharp frame of a run: the static scene with the moving parts drawn
    /// at each angle of `alphas_deg`, averaged (one angle: no motion blur).
    pub fn frame(&self, region: &MovingRegion, params: &RunParams, alphas_deg: &[f64]) -> Vec<f32> {
        let r = *region;
        let w = self.sharp_static.w;
        let (rw, rh) = (r.x1 - r.x0, r.y1 - r.y0);
        let mut crop = Image::new(rw, rh, 0.0);
        for y in 0..rh {
            let src = (r.y0 + y) * w + r.x0;
            crop.px[y * rw..(y + 1) * rw].copy_from_slice(&self.sharp_static.px[src..src + rw]);
        }
        let renders: Vec<Image> = alphas_deg
            .par_iter()
            .map(|&a| {
                let mut work = crop.clone();
                let paints = self.scene.moving_paints(self.rig, params, a);
                self.paint(&mut work, &paints, r.x0, r.y0);
                work
            })
            .collect();
        let inv = 1.0 / renders.len().max(1) as f32;
        let mut out = self.sharp_static.px.clone();
        for y in 0..rh {
            let row = &mut out[(r.y0 + y) * w + r.x0..(r.y0 + y) * w + r.x1];
            for (x, o) in row.iter_mut().enumerate() {
                *o = renders.iter().map(|im| im.px[y * rw + x]).sum::<f32>() * inv;
            }
        }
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
    let table = noise_table();
    let mut out = vec![0u8; w * h];
    out.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
        // Each row reads the shared table of normal samples from its own
        // random offset: independent-looking noise at no per-pixel cost.
        let mut rng = SplitMix::new(seed ^ (y as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15));
        let start = (rng.next_u64() % (table.len() - w.min(table.len() - 1)) as u64) as usize;
        let noise = &table[start..];
        for (x, o) in row.iter_mut().enumerate() {
            let n = if sigma > 0.0 { sigma * noise[x] } else { 0.0 };
            *o = (src[y * w + x] + n).round().clamp(0.0, 255.0) as u8;
        }
    });
    out
}

/// A fixed table of standard normal samples (2^21 of them, a few image
/// widths' worth per offset), drawn once.
fn noise_table() -> &'static [f32] {
    static TABLE: std::sync::OnceLock<Vec<f32>> = std::sync::OnceLock::new();
    TABLE.get_or_init(|| {
        let mut rng = SplitMix::new(0x006E_6F69_7365);
        (0..1 << 21).map(|_| rng.gaussian()).collect()
    })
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
