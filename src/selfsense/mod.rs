//! Self-sensing: the rolls' capacitances as the angle sensor, taught by the
//! camera. A campaign's tracked angles and its capacitance logs give each
//! log's clock (`clock`), the physical map from stretch to capacitance with
//! its standard errors (`physical`, over the stretches of `rolls`) and a
//! data-driven polynomial beside it (`poly`), kept as a file (`map`); the
//! angle follows from capacitance alone (`predict`), with what the map's
//! own errors move it by (`propagate`), and each run is checked by maps
//! fitted without it (`validate`).

mod clock;
mod log;
mod map;
mod physical;
mod plausible;
mod poly;
mod predict;
mod propagate;
mod rolls;
mod tables;
mod validate;

pub use clock::{MeterClock, TrackedFrame};
pub use log::{CapacitanceLog, CapacitanceUnit};
pub use map::{Channel, Fitted, Map, Span, FORMAT};
pub use physical::Drift;
pub use plausible::{implausible, MAX_DRIFT_PER_MIN, MAX_MEDIAN_MISFIT};
pub use poly::Polynomial;
pub use predict::{predict, AnglePrediction, Estimate, Stream};
pub use propagate::{propagate, MapUncertainty};
pub use rolls::{RollGeometry, Rolls};
pub use validate::{Errors, FrameCheck, RunCheck};

use crate::error::{Error, Result};
use crate::io::Loaded;
use crate::params::RunParams;
use crate::protocol::Stability;
use rayon::prelude::*;

/// One tracked run with its capacitance log.
#[derive(Debug, Clone)]
pub struct SensedRun {
    pub name: String,
    pub design: RunParams,
    /// The class the run was measured to have.
    pub class: Stability,
    /// Its good frames (flagged ones left out).
    pub frames: Vec<TrackedFrame>,
    pub log: Loaded<CapacitanceLog>,
}

/// One run's part in the fit and its check.
#[derive(Debug, Clone, PartialEq)]
pub struct RunResult {
    pub name: String,
    pub design: RunParams,
    pub class: Stability,
    pub clock: MeterClock,
    /// The drift the campaign's fit gave the run's log.
    pub drift: Drift,
    /// Held out: its angles from maps fitted on the other runs.
    pub check: RunCheck,
}

/// A class's runs held out, pooled.
#[derive(Debug, Clone, PartialEq)]
pub struct ClassResult {
    pub class: Stability,
    pub runs: usize,
    pub frames: usize,
    pub physical: Errors,
    pub polynomial: Errors,
    pub noise_rms_deg: f64,
}

/// The campaign's self-sensing calibration.
#[derive(Debug, Clone, PartialEq)]
pub struct Calibration {
    pub map: Map,
    pub runs: Vec<RunResult>,
    pub classes: Vec<ClassResult>,
}

/// A map holds across a campaign's designs when every class's held-out
/// RMS is within this of what the noise allows (deg).
pub const HOLDS_WITHIN_DEG: f64 = 0.1;

/// The fewest runs a map is fitted and cross-validated on.
pub const MIN_RUNS: usize = 3;

/// A run's frames as the physical fit's samples (minutes since the log
/// began, the tracked stretches, the capacitances at the frame's time on
/// the meter's clock), each with its tracked angle.
fn samples(run: &SensedRun, clock: &MeterClock) -> Vec<(physical::Sample, f64)> {
    let t0 = run.log.span().0;
    run.frames
        .iter()
        .filter_map(|f| {
            let t = f.t_s + clock.offset_s;
            let sample = physical::Sample {
                tau_min: (t - t0) / 60.0,
                stretch: f.stretch,
                c_pf: run.log.mean(t, 0.0)?,
            };
            Some((sample, f.alpha_deg))
        })
        .collect()
}

/// The map fitted to these runs' samples (`all[i]` for the runs in
/// `keep`), the polynomial beside it.
fn fit_map(
    runs: &[SensedRun],
    all: &[Vec<(physical::Sample, f64)>],
    keep: &[usize],
    geometry: RollGeometry,
) -> Result<(Map, Vec<Drift>)> {
    let chosen: Vec<Vec<physical::Sample>> = keep
        .iter()
        .map(|&i| all[i].iter().map(|s| s.0).collect())
        .collect();
    let fit = physical::fit(&chosen).ok_or_else(|| {
        Error::Fit("the stretches do not vary: the runs' angles never move".into())
    })?;
    let points: Vec<([f64; 2], f64)> = keep
        .iter()
        .flat_map(|&i| all[i].iter().map(|(s, alpha)| (s.c_pf, *alpha)))
        .collect();
    let designs = || keep.iter().map(|&i| &runs[i].design);
    let map = Map {
        format: FORMAT.into(),
        left: fit.channels[0],
        right: fit.channels[1],
        geometry,
        fitted: Fitted {
            runs: keep.len(),
            a_mm: Span::of(designs().map(|d| d.a_mm)),
            c_mm: Span::of(designs().map(|d| d.c_mm)),
            t_mm: Span::of(designs().map(|d| d.t_mm)),
            alpha_deg: Span::of(
                keep.iter()
                    .flat_map(|&i| runs[i].frames.iter().map(|f| f.alpha_deg)),
            ),
        },
        polynomial: Polynomial::fit(&points),
    };
    Ok((map, fit.drifts))
}

/// Fits the campaign's map and checks every run held out. `progress` is
/// told each run done (its clock, then its check).
pub fn calibrate(
    runs: &[SensedRun],
    geometry: RollGeometry,
    progress: &(dyn Fn() + Sync),
) -> Result<Calibration> {
    if runs.len() < MIN_RUNS {
        return Err(Error::invalid(
            "self-sensing",
            format!(
                "{} run(s) with a capacitance log; a map is fitted and cross-validated on at least {MIN_RUNS}",
                runs.len()
            ),
        ));
    }
    let clocks: Vec<MeterClock> = runs
        .par_iter()
        .map(|r| {
            let c = clock::find(&r.frames, &r.log);
            progress();
            c
        })
        .collect::<Result<_>>()?;
    let all: Vec<Vec<(physical::Sample, f64)>> = runs
        .iter()
        .zip(&clocks)
        .map(|(r, c)| samples(r, c))
        .collect();
    let every: Vec<usize> = (0..runs.len()).collect();
    let (mut map, drifts) = fit_map(runs, &all, &every, geometry)?;
    let held: Vec<(RunCheck, Map)> = (0..runs.len())
        .into_par_iter()
        .map(|i| {
            let others: Vec<usize> = every.iter().copied().filter(|&j| j != i).collect();
            let (held, _) = fit_map(runs, &all, &others, geometry)?;
            let r = &runs[i];
            let prediction = predict(&held, &held.rolls(&r.design), &r.log);
            let tracked: Vec<validate::Tracked> = r
                .frames
                .iter()
                .map(|f| (f.t_s, f.alpha_deg, f.alpha_sd_deg))
                .collect();
            let c_at = |t: f64| r.log.mean(t, 0.0);
            progress();
            let check = validate::check(&held, &prediction, &tracked, &c_at, clocks[i].offset_s);
            Ok((check, held))
        })
        .collect::<Result<_>>()?;
    let maps: Vec<&Map> = held.iter().map(|h| &h.1).collect();
    jackknife(&mut map, &maps);
    let drifts = drift_errors(&map, &drifts, &all);
    let checks = held.into_iter().map(|h| h.0);
    let results: Vec<RunResult> = runs
        .iter()
        .zip(clocks)
        .zip(drifts)
        .zip(checks)
        .map(|(((r, clock), drift), check)| RunResult {
            name: r.name.clone(),
            design: r.design,
            class: r.class,
            clock,
            drift,
            check,
        })
        .collect();
    let classes = by_class(&results);
    Ok(Calibration {
        map,
        runs: results,
        classes,
    })
}

/// Raises each channel parameter's standard error to its jackknife over
/// runs where that is larger (`held[i]` fitted without run i): the
/// tracking's errors in the stretches are shared by a run's frames and
/// differ from run to run, which the residuals' own scatter understates.
/// The offset's and gain's correlation is then the jackknife's too.
fn jackknife(map: &mut Map, held: &[&Map]) {
    let n = held.len() as f64;
    let cov = |a: &dyn Fn(&Map) -> f64, b: &dyn Fn(&Map) -> f64| {
        let (ma, mb) = (
            held.iter().map(|m| a(m)).sum::<f64>() / n,
            held.iter().map(|m| b(m)).sum::<f64>() / n,
        );
        (n - 1.0) / n * held.iter().map(|m| (a(m) - ma) * (b(m) - mb)).sum::<f64>()
    };
    for (k, ch) in [&mut map.left, &mut map.right].into_iter().enumerate() {
        let p = |m: &Map| m.channels()[k].offset_pf;
        let g = |m: &Map| m.channels()[k].gain_pf;
        let (sp, sg) = (cov(&p, &p).sqrt(), cov(&g, &g).sqrt());
        if sp > ch.offset_se_pf || sg > ch.gain_se_pf {
            ch.offset_gain_correlation = cov(&p, &g) / (sp * sg).max(1e-300);
        }
        ch.offset_se_pf = ch.offset_se_pf.max(sp);
        ch.gain_se_pf = ch.gain_se_pf.max(sg);
    }
}

/// Each run's drift with its whole standard error (`physical::drift_se`),
/// once the map's own errors are known.
fn drift_errors(map: &Map, drifts: &[Drift], all: &[Vec<(physical::Sample, f64)>]) -> Vec<Drift> {
    drifts
        .iter()
        .zip(all)
        .map(|(d, frames)| {
            let run: Vec<physical::Sample> = frames.iter().map(|f| f.0).collect();
            Drift {
                per_min: d.per_min,
                se_per_min: physical::drift_se(&run, map.channels(), d.se_per_min),
            }
        })
        .collect()
}

/// The held-out checks pooled by class.
fn by_class(runs: &[RunResult]) -> Vec<ClassResult> {
    let mut classes: Vec<Stability> = runs.iter().map(|r| r.class).collect();
    classes.sort_by_key(|c| c.as_str());
    classes.dedup();
    classes
        .into_iter()
        .map(|class| {
            let of: Vec<&RunResult> = runs.iter().filter(|r| r.class == class).collect();
            let frames: Vec<&FrameCheck> = of
                .iter()
                .flat_map(|r| r.check.frames.iter())
                .filter(|f| f.physical_deg.is_finite())
                .collect();
            let p = validate::pooled(&frames);
            ClassResult {
                class,
                runs: of.len(),
                frames: frames.len(),
                physical: p.physical,
                polynomial: p.polynomial,
                noise_rms_deg: p.noise_rms_deg,
            }
        })
        .collect()
}
