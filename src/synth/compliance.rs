//! Synthetic compliance runs: the top plate driven by the rope through an
//! angle ramp out and back at 0 V, the rope drawn, and a load-cell log
//! made from the model's holding moment through the rope's geometry, with
//! noise and a clock offset. The truth (moment, force, the regions'
//! stiffness) is written beside it.

use super::{exposure_angles, render, tip_pose, Options, Renderer, Scene, SplitMix};
use crate::compliance::{self, Branch};
use crate::error::Result;
use crate::io;
use crate::model::{self, ModelParams};
use crate::params::RunParams;
use polars::prelude::*;
use serde::Serialize;
use std::path::PathBuf;

/// Load-cell noise, standard deviation (N).
pub const FORCE_NOISE_N: f64 = 2e-4;

/// The drive's protocol for one run: where it starts and turns, how fast
/// it goes, how (at a constant angle rate, or smoothly with raised-cosine
/// acceleration), whether it holds half-way out, how long it waits at the
/// turn, and how many times it pulls.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Ramp {
    pub from_deg: f64,
    pub to_deg: f64,
    /// The mean angle rate out and back (degrees/s).
    pub speed_deg_per_s: f64,
    pub leadin_s: f64,
    pub hold_s: f64,
    /// Raised-cosine position profile (zero rate at both ends of each
    /// stroke) instead of a constant rate.
    pub smooth: bool,
    /// A hold half-way out (s; 0: none).
    pub mid_hold_s: f64,
    pub pulls: usize,
    /// The rest at the start angle between pulls (s).
    pub rest_s: f64,
}

impl Ramp {
    fn duration(&self) -> f64 {
        self.leadin_s + self.pulls as f64 * self.pull() - self.rest_s + 1.0
    }

    /// One stroke's travel time (s).
    fn travel(&self) -> f64 {
        (self.to_deg - self.from_deg).abs() / self.speed_deg_per_s
    }

    /// One pull and the rest after it (s).
    fn pull(&self) -> f64 {
        2.0 * self.travel() + self.mid_hold_s + self.hold_s + self.rest_s
    }

    /// A stroke's progress (0 to 1) at `s` of its travel (0 to 1).
    fn profile(&self, s: f64) -> f64 {
        let s = s.clamp(0.0, 1.0);
        if self.smooth {
            0.5 * (1.0 - (std::f64::consts::PI * s).cos())
        } else {
            s
        }
    }

    /// The angle at time t: held, then each pull out (with its mid-way
    /// hold), held at the turn, back, and rested.
    fn alpha(&self, t: f64) -> f64 {
        let (a0, a1, tr) = (self.from_deg, self.to_deg, self.travel());
        let t = t - self.leadin_s;
        if t <= 0.0 {
            return a0;
        }
        let k = (t / self.pull()).floor();
        if k >= self.pulls as f64 {
            return a0;
        }
        let t = t - k * self.pull();
        let half = 0.5 * tr;
        let out = if t < half {
            0.5 * self.profile(t / half)
        } else if t < half + self.mid_hold_s {
            0.5
        } else if t < tr + self.mid_hold_s {
            0.5 + 0.5 * self.profile((t - half - self.mid_hold_s) / half)
        } else if t < tr + self.mid_hold_s + self.hold_s {
            1.0
        } else {
            1.0 - self.profile((t - tr - self.mid_hold_s - self.hold_s) / tr)
        };
        a0 + (a1 - a0) * out
    }
}

/// The truth of one compliance run (`truth/compliance_<run>.json`).
#[derive(Debug, Clone, Serialize)]
pub struct ComplianceTruth {
    pub run: String,
    pub ramp: Ramp,
    /// Load-cell clock minus video clock (s).
    pub log_offset_s: f64,
    pub force_noise_n: f64,
    /// The load cell's rate (samples/s).
    pub log_rate_hz: f64,
    /// The model's moment-angle curve over the ramp, cut into regions as
    /// `tracker compliance` cuts the measured one.
    pub regions: Vec<compliance::Region>,
}

/// Where the drive starts and turns for a design: from its left-most
/// stable state at 0 V (upright for a mono-stable design) towards
/// positive angles, 12 degrees for a mono-stable design; a bi-stable one
/// until the holding moment, past its peak, falls to a fifth of it (the
/// rope would go slack where it changes sign).
pub(super) fn ramp_ends(
    p: &ModelParams,
    d: &RunParams,
) -> Result<(f64, f64, Vec<model::MomentPoint>)> {
    let pr = model::predict(p, d)?;
    let from = pr
        .stable_unactuated_deg
        .iter()
        .copied()
        .fold(f64::INFINITY, f64::min)
        .min(0.0);
    let angles: Vec<f64> = (0..=800).map(|k| from + k as f64 * 0.05).collect();
    let curve = model::moment_curve(p, d, &angles)?;
    let to = if pr.bistable_unactuated {
        // The first peak: where the moment stops rising.
        let peak_i = (1..curve.len())
            .find(|&i| curve[i].moment_nm < curve[i - 1].moment_nm)
            .map_or(curve.len() - 1, |i| i - 1);
        let peak = curve[peak_i].moment_nm;
        curve[peak_i..]
            .iter()
            .find(|m| m.moment_nm < 0.2 * peak)
            .map(|m| m.alpha_deg)
            .unwrap_or(from + 25.0)
    } else {
        from + 12.0
    };
    Ok((from, to, curve))
}

impl Ramp {
    /// A drive from `from` to `to` (degrees) drawn as labs vary it: 2 to 6
    /// degrees/s, a constant rate or a smooth profile, half the time a
    /// hold half-way out, 1 to 3 pulls (as many as fit in 40 s), a
    /// lead-in of 0.8 to 2 s.
    fn draw(from: f64, to: f64, rng: &mut SplitMix) -> Ramp {
        let mut r = Ramp {
            from_deg: from,
            to_deg: to,
            speed_deg_per_s: 2.0 + 4.0 * rng.uniform(),
            leadin_s: 0.8 + 1.2 * rng.uniform(),
            hold_s: 0.5,
            smooth: rng.uniform() < 0.5,
            mid_hold_s: if rng.uniform() < 0.5 { 0.0 } else { 0.5 },
            pulls: 1 + (3.0 * rng.uniform()).floor().min(2.0) as usize,
            rest_s: 0.8,
        };
        r.pulls = r.pulls.min(((40.0 / r.pull()).floor() as usize).max(1));
        r
    }
}

/// Renders one compliance run: `compliance/<run>.<ext>`, its load-cell
/// log `compliance/<run>_force.csv`, and the truth.
pub fn write_compliance_run(
    opts: &Options,
    scene: &Scene,
    rig: &crate::rig::Rig,
    params: &RunParams,
    model: &ModelParams,
    progress: &dyn Fn(u64),
) -> Result<Vec<PathBuf>> {
    let name = params.name();
    let rope = rig.rope.unwrap_or_default();
    let renderer = Renderer::new(scene, rig);
    let mut rng = SplitMix::new(opts.seed ^ io::fnv1a(name.as_bytes()) ^ 0xC0);
    let (from, to, curve) = ramp_ends(model, params)?;
    let ramp = Ramp::draw(from, to, &mut rng);
    let offset = (0.2 + 1.3 * rng.uniform()) * if rng.uniform() < 0.5 { -1.0 } else { 1.0 };
    // The load cell: 100 to 1000 samples/s, its noise half to twice the
    // nominal.
    let log_rate = 100.0 * (10f64).powf(rng.uniform());
    let noise = FORCE_NOISE_N * 2f64.powf(2.0 * rng.uniform() - 1.0);
    let moment_at = |a: f64| interpolate(&curve, a);
    let l = scene.platform.beam_length_mm;
    let force_at = |t: f64| {
        let a = ramp.alpha(t);
        let (x, y) = tip_pose(a, l);
        moment_at(a) / compliance::lever_m(&rope, x, y, a)
    };
    let duration = ramp.duration();
    let frames = (duration * opts.fps).round() as usize;
    let region = renderer.moving_region(params, from.abs().max(to.abs()) + 2.0);
    let (w, h) = (scene.camera.width as usize, scene.camera.height as usize);
    let (video, mut sink) = super::open_video(opts, scene, &format!("compliance/{name}"))?;
    let mut rows: Vec<[f64; 6]> = Vec::with_capacity(frames);
    for i in 0..frames {
        let t = i as f64 / opts.fps;
        let alphas = exposure_angles(|t| ramp.alpha(t), t, opts.effects.exposure_s);
        let sharp = renderer.frame(&region, params, &alphas);
        let img = render::finish(
            &sharp,
            w,
            h,
            &opts.effects,
            opts.seed ^ ((i as u64) << 20) ^ io::fnv1a(name.as_bytes()) ^ 0xC0,
        );
        sink.write(&img)?;
        let a = ramp.alpha(t);
        let (x, y) = tip_pose(a, l);
        rows.push([t, a, x, y, moment_at(a), force_at(t)]);
        progress(1);
    }
    sink.finish()?;
    let truth_csv = write_truth(opts, &name, &rows)?;
    let log_path = opts.out.join(format!("compliance/{name}_force.csv"));
    let cell = LoadCell {
        offset_s: offset,
        rate_hz: log_rate,
        noise_n: noise,
    };
    write_force_log(&log_path, duration, &cell, &force_at, &mut rng)?;
    let on_ramp: Vec<(f64, f64)> = curve
        .iter()
        .filter(|m| m.alpha_deg <= to + 1e-9)
        .map(|m| (m.alpha_deg, m.moment_nm))
        .collect();
    let json = ComplianceTruth {
        run: name.clone(),
        ramp,
        log_offset_s: offset,
        force_noise_n: noise,
        log_rate_hz: log_rate,
        regions: compliance::regions(Branch::Loading, &on_ramp),
    };
    let json_path = opts.out.join(format!("truth/compliance_{name}.json"));
    io::write_json(&json_path, &json)?;
    Ok(vec![video, log_path, truth_csv, json_path])
}

/// `truth/compliance_<run>.csv`: every frame's true angle, tip, moment
/// and rope force.
fn write_truth(opts: &Options, name: &str, rows: &[[f64; 6]]) -> Result<PathBuf> {
    let col = |k: usize| rows.iter().map(|r| r[k]).collect::<Vec<f64>>();
    let mut truth = df!(
        "t_s" => col(0),
        "alpha_deg" => col(1),
        "x_mm" => col(2),
        "y_mm" => col(3),
        "moment_Nm" => col(4),
        "force_N" => col(5),
    )
    .expect("columns of equal length");
    let path = opts.out.join(format!("truth/compliance_{name}.csv"));
    io::write_csv(&mut truth, &path)?;
    Ok(path)
}

/// The moment at angle `a` (degrees), linear between the curve's points.
fn interpolate(curve: &[model::MomentPoint], a: f64) -> f64 {
    let i = curve
        .partition_point(|m| m.alpha_deg < a)
        .clamp(1, curve.len() - 1);
    let (m0, m1) = (curve[i - 1], curve[i]);
    let w = (a - m0.alpha_deg) / (m1.alpha_deg - m0.alpha_deg);
    m0.moment_nm + w * (m1.moment_nm - m0.moment_nm)
}

/// A synthetic load cell: its clock's offset (s ahead of the video's),
/// rate (samples/s) and noise (N, standard deviation).
struct LoadCell {
    offset_s: f64,
    rate_hz: f64,
    noise_n: f64,
}

/// The load cell's log on its own clock, from half a second before the
/// video to after it, with its noise.
fn write_force_log(
    path: &std::path::Path,
    duration: f64,
    cell: &LoadCell,
    force_at: &dyn Fn(f64) -> f64,
    rng: &mut SplitMix,
) -> Result<()> {
    let n = ((duration + 1.0) * cell.rate_hz).round() as usize;
    let log_t: Vec<f64> = (0..n)
        .map(|k| cell.offset_s - 0.5 + k as f64 / cell.rate_hz)
        .collect();
    let log_f: Vec<f64> = log_t
        .iter()
        .map(|&tl| force_at(tl - cell.offset_s) + cell.noise_n * rng.gaussian() as f64)
        .collect();
    let mut log = df!("t_s" => &log_t, "force_N" => &log_f).expect("columns of equal length");
    io::write_csv(&mut log, path)
}
