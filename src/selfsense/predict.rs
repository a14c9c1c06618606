//! The angle from the capacitances alone: at each of the log's samples the
//! angle whose stretches (the beam of constant curvature, the design's
//! pivots) give the two capacitances best, weighted by each channel's
//! noise; the log's drift (one gain change per minute for both rolls,
//! from its first sample) found with them, the two channels telling a
//! common gain from a bend, which moves them apart. Each angle carries
//! its standard error: the channels' noise through the map's slopes, and
//! the drift's own uncertainty.

use super::log::CapacitanceLog;
use super::map::Map;
use super::physical::Drift;
use super::rolls::Rolls;

/// One sample's angle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    /// The meter's clock (s).
    pub t_s: f64,
    pub alpha_deg: f64,
    /// Its standard error (deg).
    pub se_deg: f64,
}

/// The angle at every sample of a log, and the log's drift.
#[derive(Debug, Clone, PartialEq)]
pub struct AnglePrediction {
    pub samples: Vec<Estimate>,
    pub drift: Drift,
}

impl AnglePrediction {
    /// The angle and its SE at time `t` (the meter's clock), interpolated
    /// between samples; None outside the log.
    pub fn at(&self, t: f64) -> Option<(f64, f64)> {
        let i = self.samples.partition_point(|s| s.t_s <= t);
        if i == 0 || i >= self.samples.len() {
            return None;
        }
        let (a, b) = (&self.samples[i - 1], &self.samples[i]);
        let w = (t - a.t_s) / (b.t_s - a.t_s);
        Some((
            a.alpha_deg * (1.0 - w) + b.alpha_deg * w,
            a.se_deg.max(b.se_deg),
        ))
    }
}

/// The widest angle searched (deg).
const MAX_DEG: f64 = 85.0;

/// The weighted misfit of capacitances `c` (drift removed) at `alpha`.
fn chi2(map: &Map, rolls: &Rolls, c: [f64; 2], alpha: f64) -> f64 {
    let m = map.capacitance(rolls, alpha, 1.0);
    let ch = map.channels();
    (0..2)
        .map(|k| ((c[k] - m[k]) / ch[k].noise_pf).powi(2))
        .sum()
}

/// The angle whose capacitances match `c` (drift removed) best, by
/// Gauss-Newton from `guess`, or from a scan of every degree when that
/// does not settle.
fn solve(map: &Map, rolls: &Rolls, c: [f64; 2], guess: Option<f64>) -> f64 {
    let ch = map.channels();
    let newton = |mut a: f64| {
        for _ in 0..8 {
            let m = map.capacitance(rolls, a, 1.0);
            let s = rolls.slope_at(a);
            let (mut num, mut den) = (0.0, 0.0);
            for k in 0..2 {
                let j = ch[k].gain_pf * s[k] / ch[k].noise_pf;
                num += j * (c[k] - m[k]) / ch[k].noise_pf;
                den += j * j;
            }
            let step = num / den;
            a = (a + step).clamp(-MAX_DEG, MAX_DEG);
            if step.abs() < 1e-7 {
                return Some(a);
            }
        }
        None
    };
    if let Some(a) = guess.and_then(newton) {
        if chi2(map, rolls, c, a) < 100.0 {
            return a;
        }
    }
    let start = (-85..=85)
        .map(f64::from)
        .min_by(|a, b| chi2(map, rolls, c, *a).total_cmp(&chi2(map, rolls, c, *b)))
        .expect("a range of angles");
    newton(start).unwrap_or(start)
}

/// The angles of every sample of `log` for `rolls`' design.
pub fn predict(map: &Map, rolls: &Rolls, log: &CapacitanceLog) -> AnglePrediction {
    let t = log.times();
    let t0 = t[0];
    let tau: Vec<f64> = t.iter().map(|x| (x - t0) / 60.0).collect();
    let mut alpha: Vec<Option<f64>> = vec![None; t.len()];
    let mut e = 0.0;
    for _ in 0..12 {
        let mut prev = None;
        for j in 0..t.len() {
            let g = 1.0 + e * tau[j];
            let c = log.sample(j).map(|x| x / g);
            let a = solve(map, rolls, c, alpha[j].or(prev));
            alpha[j] = Some(a);
            prev = Some(a);
        }
        let (mut num, mut den) = (0.0, 0.0);
        for j in 0..t.len() {
            let m = map.capacitance(rolls, alpha[j].unwrap_or(0.0), 1.0);
            let c = log.sample(j);
            for (k, ch) in map.channels().iter().enumerate() {
                let w = 1.0 / ch.noise_pf.powi(2);
                num += w * tau[j] * m[k] * (c[k] - m[k]);
                den += w * (tau[j] * m[k]).powi(2);
            }
        }
        let new = if den > 0.0 { num / den } else { 0.0 };
        let moved = (new - e).abs();
        e = new;
        if moved < 1e-10 {
            break;
        }
    }
    with_errors(map, rolls, t, &tau, &alpha, e)
}

/// A sample's directions in the channels' noise units: the drift's (how
/// the capacitances move with the drift, `a`) and the angle's (`b`).
fn directions(map: &Map, rolls: &Rolls, alpha: f64, tau: f64, e: f64) -> ([f64; 2], [f64; 2]) {
    let ch = map.channels();
    let (m, s) = (map.capacitance(rolls, alpha, 1.0), rolls.slope_at(alpha));
    let g = 1.0 + e * tau;
    let a = [0, 1].map(|k| tau * m[k] / ch[k].noise_pf);
    let b = [0, 1].map(|k| g * ch[k].gain_pf * s[k] / ch[k].noise_pf);
    (a, b)
}

fn dot(x: [f64; 2], y: [f64; 2]) -> f64 {
    x[0] * y[0] + x[1] * y[1]
}

/// The drift's information a sample adds: what the angle cannot absorb.
fn drift_information((a, b): ([f64; 2], [f64; 2])) -> f64 {
    dot(a, a) - dot(a, b).powi(2) / dot(b, b)
}

/// A sample's angle SE: its own, and what the drift's SE `se_e` moves it by.
fn angle_se((a, b): ([f64; 2], [f64; 2]), se_e: f64) -> f64 {
    let bb = dot(b, b);
    let shift = dot(a, b) / bb;
    let drift = if se_e.is_finite() { shift * se_e } else { 0.0 };
    (1.0 / bb + drift.powi(2)).sqrt()
}

/// Each sample's SE and the drift's.
fn with_errors(
    map: &Map,
    rolls: &Rolls,
    t: &[f64],
    tau: &[f64],
    alpha: &[Option<f64>],
    e: f64,
) -> AnglePrediction {
    let dirs: Vec<([f64; 2], [f64; 2])> = (0..t.len())
        .map(|j| directions(map, rolls, alpha[j].unwrap_or(0.0), tau[j], e))
        .collect();
    let info: f64 = dirs.iter().map(|d| drift_information(*d)).sum();
    let se_e = if info > 0.0 {
        info.powf(-0.5)
    } else {
        f64::NAN
    };
    let samples = (0..t.len())
        .map(|j| Estimate {
            t_s: t[j],
            alpha_deg: alpha[j].unwrap_or(f64::NAN),
            se_deg: angle_se(dirs[j], se_e),
        })
        .collect();
    AnglePrediction {
        samples,
        drift: Drift {
            per_min: e,
            se_per_min: se_e,
        },
    }
}

/// The angle sample by sample as the capacitances arrive (`tracker live
/// --capacitance`): each sample's angle from the previous one's, the
/// drift re-fitted over the samples so far.
pub struct Stream<'m> {
    map: &'m Map,
    rolls: Rolls,
    t0: Option<f64>,
    prev: Option<f64>,
    /// The drift's normal equations and information so far.
    num: f64,
    den: f64,
    info: f64,
}

impl<'m> Stream<'m> {
    pub fn new(map: &'m Map, rolls: Rolls) -> Stream<'m> {
        Stream {
            map,
            rolls,
            t0: None,
            prev: None,
            num: 0.0,
            den: 0.0,
            info: 0.0,
        }
    }

    /// The drift so far.
    pub fn drift(&self) -> Drift {
        Drift {
            per_min: if self.den > 0.0 {
                self.num / self.den
            } else {
                0.0
            },
            se_per_min: if self.info > 0.0 {
                self.info.powf(-0.5)
            } else {
                f64::NAN
            },
        }
    }

    /// The angle of the sample `c` (pF) taken at `t` (s, the meter's clock).
    pub fn push(&mut self, t: f64, c: [f64; 2]) -> Estimate {
        let t0 = *self.t0.get_or_insert(t);
        let tau = (t - t0) / 60.0;
        let e = self.drift().per_min;
        let g = 1.0 + e * tau;
        let alpha = solve(self.map, &self.rolls, c.map(|x| x / g), self.prev);
        self.prev = Some(alpha);
        let m = self.map.capacitance(&self.rolls, alpha, 1.0);
        for (k, ch) in self.map.channels().iter().enumerate() {
            let w = 1.0 / ch.noise_pf.powi(2);
            self.num += w * tau * m[k] * (c[k] - m[k]);
            self.den += w * (tau * m[k]).powi(2);
        }
        let d = directions(self.map, &self.rolls, alpha, tau, e);
        self.info += drift_information(d);
        Estimate {
            t_s: t,
            alpha_deg: alpha,
            se_deg: angle_se(d, self.drift().se_per_min),
        }
    }
}
