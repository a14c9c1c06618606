//! Capacitance logs of the synthetic runs (`capacitance/<run>.csv`), for
//! self-sensing: each roll's capacitance linear in its stretch (from the
//! run's true pose), with a parasitic offset, a gain drift common to both
//! rolls over the run, the meter's noise, its own rate and clock; the
//! truth in `truth/selfsense.json`.

use super::{RunTruth, SplitMix};
use crate::error::Result;
use crate::io;
use crate::model::ModelParams;
use crate::places::{CampaignDir, LogKind};
use crate::selfsense::{RollGeometry, Rolls};
use polars::prelude::*;
use serde::Serialize;
use std::path::{Path, PathBuf};

/// One channel's true map: C = offset + gain x stretch (pF), and the
/// meter's noise on it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ChannelTruth {
    pub offset_pf: f64,
    pub gain_pf: f64,
    pub noise_pf: f64,
}

/// The campaign's meter: one pair of rolls and cables throughout.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Meter {
    pub left: ChannelTruth,
    pub right: ChannelTruth,
    pub geometry: RollGeometry,
}

/// One run's log as drawn.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LogTruth {
    pub run: String,
    /// Meter time minus video time (s).
    pub offset_s: f64,
    /// Both gains' change per minute from the log's first sample (fraction).
    pub drift_per_min: f64,
    pub rate_hz: f64,
}

impl Meter {
    /// Drawn per campaign: each roll's gain within 15 % of a rolled
    /// elastomer's (n eta eps0 eps_r L1 L2 / L3 per unit stretch), a
    /// parasitic offset of 20 to 200 pF, the meter's noise 0.3 to 3 pF
    /// (log-uniform), each channel its own.
    pub fn draw(model: &ModelParams, beam_mm: f64, seed: u64) -> Meter {
        let mut rng = SplitMix::new(seed ^ 0xCA9AC1);
        let nominal =
            1e12 * model.n * model.alpha_e1 * model.eps0 * model.eps_r * model.L1 * model.L2
                / model.L3;
        let mut channel = || ChannelTruth {
            offset_pf: 20.0 + 180.0 * rng.uniform(),
            gain_pf: nominal * (0.85 + 0.3 * rng.uniform()),
            noise_pf: 0.3 * 10f64.powf(rng.uniform()),
        };
        Meter {
            left: channel(),
            right: channel(),
            geometry: RollGeometry {
                beam_mm,
                ..RollGeometry::of(model)
            },
        }
    }
}

/// Writes a run's capacitance log: the meter started 0.5 to 3 s before
/// the video and stopped 0.5 to 3 s after it, 50 to 1000 samples/s
/// (log-uniform), the drift -0.5 to 0.5 % a minute; drawn from the seed
/// and the run's name.
pub(super) fn write_log(
    out: &Path,
    meter: &Meter,
    run: &RunTruth,
    seed: u64,
) -> Result<(PathBuf, LogTruth)> {
    let name = run.spec.params.name();
    let mut rng = SplitMix::new(seed ^ 0xCA9 ^ io::fnv1a(name.as_bytes()));
    let lead = 0.5 + 2.5 * rng.uniform();
    let tail = 0.5 + 2.5 * rng.uniform();
    let rate_hz = 50.0 * 20f64.powf(rng.uniform());
    let drift = 0.005 * (2.0 * rng.uniform() - 1.0);
    let traj = super::simulate(&run.spec.response, &run.schedule, run.start, run.duration_s);
    let rolls = Rolls::new(meter.geometry, &run.spec.params);
    let n = ((lead + run.duration_s + tail) * rate_hz) as usize;
    let mut cols: [Vec<f64>; 3] = Default::default();
    for k in 0..n {
        let t_log = k as f64 / rate_hz;
        let t_video = (t_log - lead).clamp(0.0, run.duration_s);
        let s = rolls.stretch_at(traj.alpha_at(t_video));
        let gain = 1.0 + drift * t_log / 60.0;
        cols[0].push(t_log);
        for (i, ch) in [&meter.left, &meter.right].iter().enumerate() {
            let c = gain * (ch.offset_pf + ch.gain_pf * s[i]) + ch.noise_pf * rng.gaussian() as f64;
            cols[i + 1].push(c);
        }
    }
    let [t, left, right] = cols;
    let mut df = df!("t_s" => t, "c_left_pF" => left, "c_right_pF" => right)
        .expect("columns of equal length");
    let path = CampaignDir::new(out).log(LogKind::Capacitance, &name);
    io::write_csv(&mut df, &path)?;
    Ok((
        path,
        LogTruth {
            run: name,
            offset_s: lead,
            drift_per_min: drift,
            rate_hz,
        },
    ))
}

/// `truth/selfsense.json`: the meter and every log.
pub(super) fn write_truth(out: &Path, meter: &Meter, logs: &[LogTruth]) -> Result<PathBuf> {
    #[derive(Serialize)]
    struct Truth<'a> {
        #[serde(flatten)]
        meter: &'a Meter,
        logs: &'a [LogTruth],
    }
    let path = CampaignDir::new(out).truth("selfsense.json");
    io::write_json(&path, &Truth { meter, logs })?;
    Ok(path)
}
