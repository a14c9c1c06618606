//! Leave-one-run-out: each run's angles predicted from its capacitances by
//! maps fitted without it (the physical one, which knows the design, and
//! the pooled polynomial, which does not), against the tracked angle; and
//! what the capacitance noise allows there.

use super::map::Map;
use super::physical::Drift;
use super::predict::AnglePrediction;

/// How far predicted angles are from the tracked ones.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Errors {
    /// RMS over the frames (deg).
    pub rms_deg: f64,
    /// The largest, in size (deg).
    pub worst_deg: f64,
}

impl Errors {
    pub fn of(d: impl IntoIterator<Item = f64>) -> Errors {
        let (mut n, mut ss, mut worst) = (0usize, 0.0, 0.0f64);
        for x in d {
            n += 1;
            ss += x * x;
            worst = worst.max(x.abs());
        }
        Errors {
            rms_deg: if n > 0 {
                (ss / n as f64).sqrt()
            } else {
                f64::NAN
            },
            worst_deg: if n > 0 { worst } else { f64::NAN },
        }
    }
}

/// One tracked frame beside its predictions.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameCheck {
    /// Video time (s).
    pub t_s: f64,
    pub alpha_deg: f64,
    pub alpha_sd_deg: f64,
    /// The physical map's angle and its SE (deg); NaN where the log does
    /// not reach.
    pub physical_deg: f64,
    pub physical_se_deg: f64,
    /// The polynomial's angle (deg); NaN without one.
    pub polynomial_deg: f64,
}

/// One held-out run.
#[derive(Debug, Clone, PartialEq)]
pub struct RunCheck {
    /// The run's log's drift as the held-out map's prediction found it.
    pub drift: Drift,
    pub frames: Vec<FrameCheck>,
    pub physical: Errors,
    pub polynomial: Errors,
    /// What the noise allows: the RMS over frames of the prediction's SE
    /// and the tracked angle's sd together (deg).
    pub noise_rms_deg: f64,
}

/// The tracked frame: video time, angle and its sd.
pub type Tracked = (f64, f64, f64);

/// Checks a held-out run: `prediction` from the map fitted without it,
/// `frames` tracked, the capacitances at each frame `c_at` (the meter's
/// clock is video time plus `offset_s`).
pub fn check(
    map: &Map,
    prediction: &AnglePrediction,
    frames: &[Tracked],
    c_at: &dyn Fn(f64) -> Option<[f64; 2]>,
    offset_s: f64,
) -> RunCheck {
    let checks: Vec<FrameCheck> = frames
        .iter()
        .map(|&(t, alpha, sd)| {
            let (p, se) = prediction.at(t + offset_s).unwrap_or((f64::NAN, f64::NAN));
            let poly = match (&map.polynomial, c_at(t + offset_s)) {
                (Some(poly), Some(c)) => poly.angle(c),
                _ => f64::NAN,
            };
            FrameCheck {
                t_s: t,
                alpha_deg: alpha,
                alpha_sd_deg: sd,
                physical_deg: p,
                physical_se_deg: se,
                polynomial_deg: poly,
            }
        })
        .collect();
    let p = pooled(&checks.iter().collect::<Vec<_>>());
    RunCheck {
        drift: prediction.drift,
        physical: p.physical,
        polynomial: p.polynomial,
        noise_rms_deg: p.noise_rms_deg,
        frames: checks,
    }
}

/// Both maps' errors over some frames, and what the noise allows there.
pub struct Pooled {
    pub physical: Errors,
    pub polynomial: Errors,
    pub noise_rms_deg: f64,
}

/// Pools `frames` (a run's, or a class's): each map over the frames it
/// predicted, the noise over the frames the log reaches.
pub fn pooled(frames: &[&FrameCheck]) -> Pooled {
    let reached: Vec<&&FrameCheck> = frames
        .iter()
        .filter(|f| f.physical_deg.is_finite())
        .collect();
    let noise = reached
        .iter()
        .map(|f| f.physical_se_deg.powi(2) + f.alpha_sd_deg.powi(2))
        .sum::<f64>()
        / reached.len().max(1) as f64;
    Pooled {
        physical: Errors::of(reached.iter().map(|f| f.physical_deg - f.alpha_deg)),
        polynomial: Errors::of(
            frames
                .iter()
                .filter(|f| f.polynomial_deg.is_finite())
                .map(|f| f.polynomial_deg - f.alpha_deg),
        ),
        noise_rms_deg: noise.sqrt(),
    }
}
