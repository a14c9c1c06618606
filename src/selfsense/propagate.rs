//! The map's own uncertainty carried through a prediction: each channel's
//! offset and gain moved by one standard error either way, the log
//! predicted again, and the changes combined with the two parameters'
//! correlation. One error shared by every sample of a log (a systematic
//! error), stated beside each sample's own noise.

use super::log::CapacitanceLog;
use super::map::{Channel, Map};
use super::physical::Drift;
use super::predict::predict;
use super::rolls::Rolls;

/// What the map's parameters' errors move a prediction by (one sd).
#[derive(Debug, Clone, PartialEq)]
pub struct MapUncertainty {
    /// Each sample's angle (deg).
    pub alpha_se_deg: Vec<f64>,
    /// The log's drift (fraction a minute).
    pub drift_se_per_min: f64,
}

impl MapUncertainty {
    /// The drift's standard error from the channels' noise (`drift`'s)
    /// and the map's errors together.
    pub fn drift_total_se(&self, drift: &Drift) -> f64 {
        drift.se_per_min.hypot(self.drift_se_per_min)
    }
}

/// A prediction's change for one sd of one parameter.
struct Change {
    alpha: Vec<f64>,
    drift: f64,
}

/// Half the difference between the predictions with channel `k`'s
/// parameter moved one sd up and one sd down (`shift` moves it by its
/// argument in sd).
fn change(
    map: &Map,
    rolls: &Rolls,
    log: &CapacitanceLog,
    k: usize,
    shift: fn(&mut Channel, f64),
) -> Change {
    let at = |s: f64| {
        let mut m = map.clone();
        shift(if k == 0 { &mut m.left } else { &mut m.right }, s);
        predict(&m, rolls, log)
    };
    let (up, down) = (at(1.0), at(-1.0));
    Change {
        alpha: up
            .samples
            .iter()
            .zip(&down.samples)
            .map(|(u, d)| 0.5 * (u.alpha_deg - d.alpha_deg))
            .collect(),
        drift: 0.5 * (up.drift.per_min - down.drift.per_min),
    }
}

/// The map's uncertainty through the prediction of `log` (the two
/// channels' parameters taken as independent of each other).
pub fn propagate(map: &Map, rolls: &Rolls, log: &CapacitanceLog) -> MapUncertainty {
    let mut var_alpha = vec![0.0; log.times().len()];
    let mut var_drift = 0.0;
    for k in 0..2 {
        let ch = map.channels()[k];
        let p = change(map, rolls, log, k, |c, s| c.offset_pf += s * c.offset_se_pf);
        let g = change(map, rolls, log, k, |c, s| c.gain_pf += s * c.gain_se_pf);
        for (v, (a, b)) in var_alpha.iter_mut().zip(p.alpha.iter().zip(&g.alpha)) {
            *v += ch.variance_of(*a, *b);
        }
        var_drift += ch.variance_of(p.drift, g.drift);
    }
    MapUncertainty {
        alpha_se_deg: var_alpha.into_iter().map(f64::sqrt).collect(),
        drift_se_per_min: var_drift.sqrt(),
    }
}
