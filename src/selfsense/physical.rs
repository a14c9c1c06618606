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
            let (mut num, mut den) = (0.0, 0.0);
            for s in r {
                for (k, (p, g)) in pk.iter().enumerate() {
                    let m = p + g * s.stretch[k];
                    num += s.tau_min * m * (s.c_pf[k] - m);
                    den += (s.tau_min * m).powi(2);
                }
            }
            let new = if den > 0.0 { num / den } else { 0.0 };
            moved = moved.max((new - *e).abs());
            *e = new;
        }
        if moved < 1e-12 {
            break;
        }
    }
    Some(with_errors(runs, pk, drift))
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
