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
use crate::places::CampaignDir;
use polars::prelude::*;
use serde::Serialize;
use std::path::PathBuf;

/// The load cell's noise is drawn from this range (N, standard
/// deviation), log-uniformly.
pub const FORCE_NOISE_N: (f64, f64) = (1e-4, 1e-3);

/// How a drive moves through a stroke.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Profile {
    /// The angle at a constant rate.
    ConstantRate,
    /// The rope at a constant speed (a linear drive): the angle's rate
    /// follows the rope's lever.
    ConstantRope,
    /// A raised-cosine position profile in each half of the stroke (at
    /// rest half-way, at the turn and at the start).
    Smooth,
}

/// The drive's protocol for one run: where it starts and turns, how fast
/// it goes and how (`Profile`), whether it holds half-way out, how long
/// it waits at the turn, and how many times it pulls.
#[derive(Debug, Clone, Serialize)]
pub struct Ramp {
    pub from_deg: f64,
    pub to_deg: f64,
    /// The mean angle rate out and back (degrees/s).
    pub speed_deg_per_s: f64,
    pub leadin_s: f64,
    pub hold_s: f64,
    pub profile: Profile,
    /// A hold half-way out (s; 0: none).
    pub mid_hold_s: f64,
    pub pulls: usize,
    /// The rest at the start angle between pulls (s).
    pub rest_s: f64,
    /// For `ConstantRope`: the stroke's angle fraction at each 1/200 of
    /// the rope's travel.
    #[serde(skip)]
    rope_map: Vec<f64>,
}

/// The raised cosine from 0 to 1 over `u` in 0 to 1.
fn raised_cosine(u: f64) -> f64 {
    0.5 * (1.0 - (std::f64::consts::PI * u.clamp(0.0, 1.0)).cos())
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

    /// The angle fraction where the rope has gone `u` (0 to 1) of its
    /// travel.
    fn by_rope(&self, u: f64) -> f64 {
        let n = self.rope_map.len() - 1;
        let x = u.clamp(0.0, 1.0) * n as f64;
        let i = (x.floor() as usize).min(n - 1);
        let w = x - i as f64;
        self.rope_map[i] * (1.0 - w) + self.rope_map[i + 1] * w
    }

    /// The out stroke's angle fraction at `u` (0 to 1) of its moving time.
    fn out(&self, u: f64) -> f64 {
        let u = u.clamp(0.0, 1.0);
        match self.profile {
            Profile::ConstantRate => u,
            Profile::ConstantRope => self.by_rope(u),
            Profile::Smooth if u < 0.5 => 0.5 * raised_cosine(2.0 * u),
            Profile::Smooth => 0.5 + 0.5 * raised_cosine(2.0 * u - 1.0),
        }
    }

    /// The stroke back's angle fraction at `u` (0 to 1) of its time.
    fn back(&self, u: f64) -> f64 {
        let u = u.clamp(0.0, 1.0);
        match self.profile {
            Profile::ConstantRate => 1.0 - u,
            Profile::ConstantRope => self.by_rope(1.0 - u),
            Profile::Smooth => 1.0 - raised_cosine(u),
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
        let (half, mid) = (0.5 * tr, self.mid_hold_s);
        let f = if t < tr + mid {
            let moving = if t < half {
                t
            } else if t < half + mid {
                half
            } else {
                t - mid
            };
            self.out(moving / tr)
        } else if t < tr + mid + self.hold_s {
            1.0
        } else {
            self.back((t - tr - mid - self.hold_s) / tr)
        };
        a0 + (a1 - a0) * f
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
    /// The largest rope force over the drive (N), and its ratio to the
    /// noise (a bi-stable design's is drawn from 10 to 20 half the time).
    pub peak_force_n: f64,
    pub signal_to_noise: f64,
    /// The load cell's rate (samples/s).
    pub log_rate_hz: f64,
    /// Whether the log has a trigger column (rising at the video's first
    /// frame).
    pub trigger: bool,
    /// The rope (the campaign's), and the way it pulls (+1: towards
    /// positive angles).
    pub rope: crate::rig::Rope,
    pub direction: f64,
    /// The model's moment-angle curve over the ramp, cut into regions as
    /// `tracker compliance` cuts the measured one.
    pub regions: Vec<compliance::Region>,
}

/// Where the drive starts and turns for a design pulled towards `dir`
/// (+1: positive angles, the rope on the plate's left; -1: negative): from
/// its stable state furthest the other way at 0 V (upright for a
/// mono-stable design), 12 degrees for a mono-stable design; a bi-stable
/// one until the holding moment, past its peak, falls to a fifth of it
/// (the rope would go slack where it changes sign). The model's curve is
/// returned sorted by angle.
pub(super) fn ramp_ends(p: &ModelParams, d: &RunParams, dir: f64) -> Result<Ends> {
    let pr = model::predict(p, d)?;
    let from = dir
        * pr.stable_unactuated_deg
            .iter()
            .map(|a| dir * a)
            .fold(f64::INFINITY, f64::min)
            .min(0.0);
    let angles: Vec<f64> = (0..=800).map(|k| from + dir * k as f64 * 0.05).collect();
    let mut curve = model::moment_curve(p, d, &angles)?;
    let pull = |i: usize| dir * curve[i].moment_nm;
    let to = if pr.bistable_unactuated {
        // The first peak: where the moment stops rising.
        let peak_i = (1..curve.len())
            .find(|&i| pull(i) < pull(i - 1))
            .map_or(curve.len() - 1, |i| i - 1);
        let peak = pull(peak_i);
        (peak_i..curve.len())
            .find(|&i| pull(i) < 0.2 * peak)
            .map(|i| curve[i].alpha_deg)
            .unwrap_or(from + dir * 25.0)
    } else {
        from + dir * 12.0
    };
    curve.sort_by(|x, y| x.alpha_deg.total_cmp(&y.alpha_deg));
    Ok(Ends {
        from,
        to,
        curve,
        bistable: pr.bistable_unactuated,
    })
}

/// A design's drive: where it starts and turns (degrees), the model's
/// moment over it, and whether the design is bi-stable.
pub(super) struct Ends {
    from: f64,
    to: f64,
    curve: Vec<model::MomentPoint>,
    bistable: bool,
}

/// The campaign's rope, drawn as labs tie it: on the plate's left or
/// right (so pulling towards positive or negative angles), tied anywhere
/// on the plate's outer third, running to a pulley below and beside the
/// rig; drawn again until, over every compliance design's drive, it pulls
/// its way with an arm of 5 mm or more and passes 3 mm or more from
/// every marker.
pub(super) fn draw_rope(
    rig: &crate::rig::Rig,
    model: &ModelParams,
    designs: &[RunParams],
    seed: u64,
) -> Result<crate::rig::Rope> {
    let mut rng = SplitMix::new(seed ^ 0x0009_0BE5);
    let l = super::Platform::default().beam_length_mm;
    for _ in 0..200 {
        let dir = if rng.uniform() < 0.5 { 1.0 } else { -1.0 };
        let rope = crate::rig::Rope {
            attach_mm: [
                -dir * (22.0 + 10.0 * rng.uniform()),
                2.0 + 26.0 * rng.uniform(),
            ],
            pulley_mm: [
                -dir * (40.0 + 35.0 * rng.uniform()),
                -40.0 - 45.0 * rng.uniform(),
            ],
            ..crate::rig::Rope::default()
        };
        let mut fits = true;
        for d in designs {
            let Ends { from, to, .. } = ramp_ends(model, d, dir)?;
            fits &= (0..=40).all(|k| {
                let a = from + (to - from) * k as f64 / 40.0;
                let (x, y) = tip_pose(a, l);
                dir * compliance::lever_m(&rope, x, y, a) > 0.005
                    && clear_of_markers(rig, &rope, a, (x, y), 3.0)
            });
        }
        if fits {
            return Ok(rope);
        }
    }
    Err(crate::error::Error::invalid(
        "synth --compliance",
        "no rope drawn in 200 tries clears the markers over every design's drive",
    ))
}

/// Whether the rope, the plate at angle `a` with its origin at `tip`,
/// passes `gap` mm or more from every marker of both plates.
fn clear_of_markers(
    rig: &crate::rig::Rig,
    rope: &crate::rig::Rope,
    a: f64,
    tip: (f64, f64),
    gap: f64,
) -> bool {
    let Some(m) = &rig.markers else {
        return true;
    };
    let to_p = |p: [f64; 2]| crate::kinematics::on_plate(p, tip.0, tip.1, a);
    let rope_seg = (to_p(rope.attach_mm), rope.pulley_mm);
    let far = |plate: &crate::rig::PlateMarkers, map: &dyn Fn([f64; 2]) -> [f64; 2]| {
        let dots = plate
            .dots
            .iter()
            .all(|d| distance(map(*d), rope_seg) > 0.5 * plate.dot_diameter_mm + gap);
        let [p, q] = plate.line;
        let line = (0..=20).all(|k| {
            let w = k as f64 / 20.0;
            let pt = [p[0] + w * (q[0] - p[0]), p[1] + w * (q[1] - p[1])];
            distance(map(pt), rope_seg) > 0.5 * plate.line_width_mm + gap
        });
        dots && line
    };
    far(&m.top, &to_p) && far(&m.base, &|p| p)
}

/// The distance from `p` to the segment `(a, b)` (mm).
fn distance(p: [f64; 2], (a, b): ([f64; 2], [f64; 2])) -> f64 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let w = (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / (dx * dx + dy * dy)).clamp(0.0, 1.0);
    ((p[0] - a[0] - w * dx).powi(2) + (p[1] - a[1] - w * dy).powi(2)).sqrt()
}

impl Ramp {
    /// A drive from `from` to `to` (degrees) drawn as labs vary it: 1 to 6
    /// degrees/s (faster where one pull out and back would take over
    /// 16 s), at a constant angle rate, a constant rope speed or smoothly,
    /// half the time a hold half-way out, 1 to 5 pulls (as many as fit in
    /// 30 s), a lead-in of 0.8 to 2 s. `rope_mm` is the rope's length from
    /// its tie point to the pulley at an angle.
    fn draw(from: f64, to: f64, rope_mm: &dyn Fn(f64) -> f64, rng: &mut SplitMix) -> Ramp {
        let range = (to - from).abs();
        let profile = match (3.0 * rng.uniform()).floor() as u32 {
            0 => Profile::ConstantRate,
            1 => Profile::ConstantRope,
            _ => Profile::Smooth,
        };
        let mut r = Ramp {
            from_deg: from,
            to_deg: to,
            speed_deg_per_s: (1.0 + 5.0 * rng.uniform()).max(2.0 * range / 16.0),
            leadin_s: 0.8 + 1.2 * rng.uniform(),
            hold_s: 0.5,
            profile,
            mid_hold_s: if rng.uniform() < 0.5 { 0.0 } else { 0.5 },
            pulls: 1 + (5.0 * rng.uniform()).floor().min(4.0) as usize,
            rest_s: 0.8,
            rope_map: rope_map(from, to, rope_mm),
        };
        r.pulls = r.pulls.min(((30.0 / r.pull()).floor() as usize).max(1));
        r
    }
}

/// The stroke's angle fraction at each 1/200 of the rope's travel from
/// `from` to `to` (its length monotonic over the stroke: the rope pulls
/// one way), by inverting the length on a fine grid of angles.
fn rope_map(from: f64, to: f64, rope_mm: &dyn Fn(f64) -> f64) -> Vec<f64> {
    let n = 2000;
    let len: Vec<f64> = (0..=n)
        .map(|k| rope_mm(from + (to - from) * k as f64 / n as f64))
        .collect();
    let (l0, l1) = (len[0], len[n]);
    (0..=200)
        .map(|j| {
            let target = j as f64 / 200.0;
            let progress = |k: usize| (len[k] - l0) / (l1 - l0);
            let k = (1..=n).find(|&k| progress(k) >= target).unwrap_or(n);
            let (p0, p1) = (progress(k - 1), progress(k));
            let w = if p1 > p0 {
                (target - p0) / (p1 - p0)
            } else {
                1.0
            };
            ((k - 1) as f64 + w.clamp(0.0, 1.0)) / n as f64
        })
        .collect()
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
    let l = scene.platform.beam_length_mm;
    let (x0, y0) = tip_pose(0.0, l);
    let dir = compliance::lever_m(&rope, x0, y0, 0.0).signum();
    let renderer = Renderer::new(scene, rig);
    let mut rng = SplitMix::new(opts.seed ^ io::fnv1a(name.as_bytes()) ^ 0xC0);
    let Ends {
        from,
        to,
        curve,
        bistable,
    } = ramp_ends(model, params, dir)?;
    let ramp = Ramp::draw(from, to, &|a| rope_length(&rope, l, a), &mut rng);
    let moment_at = |a: f64| interpolate(&curve, a);
    let force_at = |t: f64| {
        let a = ramp.alpha(t);
        let (x, y) = tip_pose(a, l);
        moment_at(a) / compliance::lever_m(&rope, x, y, a)
    };
    let duration = ramp.duration();
    let cell = LoadCell::draw(&ramp, &force_at, bistable, &mut rng);
    let frames = (duration * opts.fps).round() as usize;
    let region = renderer.moving_region(params, from.abs().max(to.abs()) + 2.0);
    let (w, h) = (scene.camera.width as usize, scene.camera.height as usize);
    let video = CampaignDir::new(&opts.out).compliance_video(&name, opts.format.extension());
    let mut sink = super::open_video(opts, scene, &video)?;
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
    let log = CampaignDir::force_log_of(&video);
    write_force_log(&log, duration, &cell, &force_at, &mut rng)?;
    let on_ramp: Vec<(f64, f64)> = curve
        .iter()
        .filter(|m| dir * (m.alpha_deg - to) <= 1e-9 && dir * (m.alpha_deg - from) >= -1e-9)
        .map(|m| (m.alpha_deg, m.moment_nm))
        .collect();
    let json = ComplianceTruth {
        run: name.clone(),
        ramp,
        log_offset_s: cell.offset_s,
        force_noise_n: cell.noise_n,
        peak_force_n: cell.peak_n,
        signal_to_noise: cell.peak_n / cell.noise_n,
        log_rate_hz: cell.rate_hz,
        trigger: cell.trigger,
        rope,
        direction: dir,
        regions: compliance::regions(Branch::Loading, &on_ramp),
    };
    let json_file = CampaignDir::new(&opts.out).truth(&format!("compliance_{name}.json"));
    io::write_json(&json_file, &json)?;
    Ok(vec![video, log, truth_csv, json_file])
}

/// The rope's length from its tie point to the pulley (mm), the plate at
/// angle `a` on a beam `l` mm long.
fn rope_length(rope: &crate::rig::Rope, l: f64, a: f64) -> f64 {
    let (x, y) = tip_pose(a, l);
    let tie = crate::kinematics::on_plate(rope.attach_mm, x, y, a);
    (rope.pulley_mm[0] - tie[0]).hypot(rope.pulley_mm[1] - tie[1])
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
    let path = CampaignDir::new(&opts.out).truth(&format!("compliance_{name}.csv"));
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
/// rate (samples/s), noise (N, standard deviation), the largest force it
/// sees, and whether it logs the camera's trigger.
struct LoadCell {
    offset_s: f64,
    rate_hz: f64,
    noise_n: f64,
    peak_n: f64,
    trigger: bool,
}

impl LoadCell {
    /// A load cell drawn as labs have them: 0.2 to 1.5 s off either way,
    /// 100 to 1000 samples/s, noise in `FORCE_NOISE_N` (for a bi-stable
    /// design half the time a tenth to a twentieth of the peak force
    /// instead: the weak pulls labs measure), a trigger column half the
    /// time.
    fn draw(
        ramp: &Ramp,
        force_at: &dyn Fn(f64) -> f64,
        bistable: bool,
        rng: &mut SplitMix,
    ) -> LoadCell {
        let offset_s = (0.2 + 1.3 * rng.uniform()) * if rng.uniform() < 0.5 { -1.0 } else { 1.0 };
        let rate_hz = 100.0 * (10f64).powf(rng.uniform());
        let (lo, hi) = FORCE_NOISE_N;
        let mut noise_n = lo * (hi / lo).powf(rng.uniform());
        let n = (ramp.duration() * 100.0) as usize;
        let peak_n = (0..=n)
            .map(|k| force_at(k as f64 / 100.0).abs())
            .fold(0.0, f64::max);
        if bistable && rng.uniform() < 0.5 {
            noise_n = peak_n / (10.0 + 10.0 * rng.uniform());
        }
        LoadCell {
            offset_s,
            rate_hz,
            noise_n,
            peak_n,
            trigger: rng.uniform() < 0.5,
        }
    }
}

/// The load cell's log on its own clock, from half a second before the
/// video to after it, with its noise, and a trigger column (0 V before
/// the video's first frame, 5 V from it) if it has one.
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
    if cell.trigger {
        let level: Vec<f64> = log_t
            .iter()
            .map(|&tl| if tl >= cell.offset_s { 5.0 } else { 0.0 })
            .collect();
        log.with_column(Column::new("trigger".into(), level))
            .expect("a column of the log's length");
    }
    io::write_csv(&mut log, path)
}
