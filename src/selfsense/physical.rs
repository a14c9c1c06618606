//! The physical map fitted to a campaign: each roll's capacitance is a
//! parasitic offset plus a gain times its stretch (a rolled elastomer
//! thins as it lengthens, so its capacitance is linear in the stretch),
//! both rolls' gains drifting alike over a run (the dielectric's
//! permittivity with temperature): C_i = (p_i + k_i lambda_i)(1 + e tau),
//! tau the minutes since the run's log began and e the run's drift. The
//! four channel parameters are shared by every run, each run has its own
//! drift; all are fitted by least squares with their standard errors.

use super::map::Channel;
use nalgebra::{DMatrix, DVector};

/// One frame: minutes since its log began, both stretches (tracked) and
/// both capacitances (pF).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    pub tau_min: f64,
    pub stretch: [f64; 2],
    pub c_pf: [f64; 2],
}

/// A run's drift: the gains' change per minute (fraction) and its SE.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Drift {
    pub per_min: f64,
    pub se_per_min: f64,
}

/// The fitted channels and each run's drift.
#[derive(Debug, Clone, PartialEq)]
pub struct Physical {
    pub channels: [Channel; 2],
    pub drifts: Vec<Drift>,
}

/// The least-squares line c = p + k s: (p, k); None when degenerate.
fn line(points: impl Iterator<Item = (f64, f64)>) -> Option<(f64, f64)> {
    let (mut n, mut sx, mut sy, mut sxx, mut sxy) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for (x, y) in points {
        n += 1.0;
        sx += x;
        sy += y;
        sxx += x * x;
        sxy += x * y;
    }
    let det = n * sxx - sx * sx;
    if n < 3.0 || det.abs() <= 1e-12 * n * sxx.max(1e-300) {
        return None;
    }
    let k = (n * sxy - sx * sy) / det;
    Some(((sy - k * sx) / n, k))
}

/// Fits the channels and drifts to `runs` (each run's frames); None with
/// too few frames or stretches that do not vary.
pub fn fit(runs: &[Vec<Sample>]) -> Option<Physical> {
    let mut drift = vec![0.0; runs.len()];
    let mut pk = [(0.0, 0.0); 2];
    for _ in 0..50 {
        for (k, pk) in pk.iter_mut().enumerate() {
            let pts = runs.iter().zip(&drift).flat_map(|(r, e)| {
                r.iter()
                    .map(move |s| (s.stretch[k], s.c_pf[k] / (1.0 + e * s.tau_min)))
            });
            *pk = line(pts)?;
        }
        let mut moved = 0.0f64;
        for (r, e) in runs.iter().zip(drift.iter_mut()) {
            let new = drift_given(r, pk);
            moved = moved.max((new - *e).abs());
            *e = new;
        }
        if moved < 1e-12 {
            break;
        }
    }
    Some(with_errors(runs, pk, drift))
}

/// A run's drift for channels `pk` (offset, gain): the least-squares gain
/// change a minute.
fn drift_given(run: &[Sample], pk: [(f64, f64); 2]) -> f64 {
    let (mut num, mut den) = (0.0, 0.0);
    for s in run {
        for (k, (p, g)) in pk.iter().enumerate() {
            let m = p + g * s.stretch[k];
            num += s.tau_min * m * (s.c_pf[k] - m);
            den += (s.tau_min * m).powi(2);
        }
    }
    if den > 0.0 {
        num / den
    } else {
        0.0
    }
}

/// A run's drift beside a gain level of its own, for channels `pk`: the
/// least-squares (level, drift) of the capacitances' misfit.
fn drift_beside_level(run: &[Sample], pk: [(f64, f64); 2]) -> f64 {
    let (mut aa, mut ab, mut bb, mut ay, mut by) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for s in run {
        for (k, (p, g)) in pk.iter().enumerate() {
            let m = p + g * s.stretch[k];
            let (a, b, y) = (m, s.tau_min * m, s.c_pf[k] - m);
            aa += a * a;
            ab += a * b;
            bb += b * b;
            ay += a * y;
            by += b * y;
        }
    }
    let det = aa * bb - ab * ab;
    if det > 0.0 {
        (aa * by - ab * ay) / det
    } else {
        0.0
    }
}

/// Blocks of a run that the drift's jackknife leaves out in turn.
const BLOCKS: usize = 8;

/// How much of a run's drift information a gain level of its own would
/// leave (0 to 1): the part of the drift's direction (minutes times the
/// capacitance) that a constant gain change (the capacitance) cannot
/// take up.
fn beside_a_level(run: &[Sample], channels: [&Channel; 2]) -> f64 {
    let (mut a, mut b, mut c) = (0.0, 0.0, 0.0);
    for s in run {
        for (k, ch) in channels.iter().enumerate() {
            let m2 = ch.at(s.stretch[k]).powi(2) / ch.noise_pf.powi(2).max(1e-300);
            a += m2;
            b += s.tau_min * m2;
            c += s.tau_min.powi(2) * m2;
        }
    }
    (1.0 - b * b / (a * c).max(1e-300)).clamp(1e-6, 1.0)
}

/// A run's drift SE from its least-squares one (`formal`). A constant
/// error in a run's capacitances (the tracking's bias in that run's
/// stretches, the dielectric warmer at its start) looks like a drift, as
/// a run is short beside a minute: the least-squares SE is widened to
/// what the run would tell beside a gain level of its own. The larger of
/// that and a jackknife over blocks of the run (the tracking's errors
/// follow the motion), combined with what the channels' own errors (their
/// SEs and correlation) move the drift by.
pub fn drift_se(run: &[Sample], channels: [&Channel; 2], formal: f64) -> f64 {
    let pk = channels.map(|c| (c.offset_pf, c.gain_pf));
    let formal = formal / beside_a_level(run, channels).sqrt();
    let n = run.len();
    let jackknife = if n >= 2 * BLOCKS {
        let parts: Vec<f64> = (0..BLOCKS)
            .map(|b| {
                let (lo, hi) = (b * n / BLOCKS, (b + 1) * n / BLOCKS);
                let rest: Vec<Sample> = run[..lo].iter().chain(&run[hi..]).copied().collect();
                drift_beside_level(&rest, pk)
            })
            .collect();
        let mean = parts.iter().sum::<f64>() / BLOCKS as f64;
        let b = BLOCKS as f64;
        ((b - 1.0) / b * parts.iter().map(|x| (x - mean).powi(2)).sum::<f64>()).sqrt()
    } else {
        0.0
    };
    let mut var = 0.0;
    for (k, c) in channels.iter().enumerate() {
        let moved = |dp: f64, dg: f64| {
            let mut q = pk;
            q[k] = (q[k].0 + dp, q[k].1 + dg);
            drift_given(run, q)
        };
        let a = 0.5 * (moved(c.offset_se_pf, 0.0) - moved(-c.offset_se_pf, 0.0));
        let b = 0.5 * (moved(0.0, c.gain_se_pf) - moved(0.0, -c.gain_se_pf));
        var += c.variance_of(a, b);
    }
    formal.max(jackknife).hypot(var.sqrt())
}

/// The channels' noise from the residuals and every parameter's standard
/// error from the weighted normal equations at the solution, raised for
/// residuals correlated from frame to frame.
fn with_errors(runs: &[Vec<Sample>], pk: [(f64, f64); 2], drift: Vec<f64>) -> Physical {
    let m = |s: &Sample, k: usize| pk[k].0 + pk[k].1 * s.stretch[k];
    let mut series: [Vec<Option<f64>>; 2] = [Vec::new(), Vec::new()];
    for (r, e) in runs.iter().zip(&drift) {
        for s in r {
            for (k, out) in series.iter_mut().enumerate() {
                out.push(Some(s.c_pf[k] - m(s, k) * (1.0 + e * s.tau_min)));
            }
        }
        for out in series.iter_mut() {
            out.push(None);
        }
    }
    let n = runs.iter().map(|r| r.len()).sum::<usize>() as f64;
    // Each channel has its two parameters and half the drifts.
    let dof = (n - 2.0 - runs.len() as f64 / 2.0).max(1.0);
    let var: Vec<f64> = (0..2)
        .map(|k| series[k].iter().flatten().map(|x| x * x).sum::<f64>() / dof)
        .collect();
    let factor = (0..2)
        .map(|k| crate::signal::correlation_factor(&series[k]))
        .fold(1.0f64, f64::max);
    // Parameters: p_L, k_L, p_R, k_R, then one drift a run.
    let np = 4 + runs.len();
    let mut ata = DMatrix::<f64>::zeros(np, np);
    for (ri, (r, e)) in runs.iter().zip(&drift).enumerate() {
        for s in r {
            for k in 0..2 {
                let g = 1.0 + e * s.tau_min;
                let mut row = DVector::<f64>::zeros(np);
                row[2 * k] = g;
                row[2 * k + 1] = g * s.stretch[k];
                row[4 + ri] = s.tau_min * m(s, k);
                ata += (&row * row.transpose()) / var[k].max(1e-300);
            }
        }
    }
    let cov = ata
        .try_inverse()
        .unwrap_or_else(|| DMatrix::from_element(np, np, f64::NAN))
        * factor;
    let se = |i: usize| cov[(i, i)].max(0.0).sqrt();
    let channel = |k: usize| Channel {
        offset_pf: pk[k].0,
        offset_se_pf: se(2 * k),
        gain_pf: pk[k].1,
        gain_se_pf: se(2 * k + 1),
        offset_gain_correlation: cov[(2 * k, 2 * k + 1)] / (se(2 * k) * se(2 * k + 1)).max(1e-300),
        noise_pf: var[k].sqrt(),
    };
    Physical {
        channels: [channel(0), channel(1)],
        drifts: drift
            .iter()
            .enumerate()
            .map(|(i, e)| Drift {
                per_min: *e,
                se_per_min: se(4 + i),
            })
            .collect(),
    }
}
