//! Whether a capacitance log can be read through a map: at the angles
//! the prediction found, the two channels must agree with the map within
//! their noise (one angle and one drift explain two capacitances, so a
//! log whose columns are swapped, in another unit, or of other rolls
//! leaves a misfit no angle removes), and the drift must be a drift, not
//! a unit slip absorbed as a gain change. When the misfit is too large,
//! the likely cause is named: the columns swapped (the swapped log fits),
//! or the unit (the log's level a power of a thousand off the map's).

use super::log::CapacitanceLog;
use super::map::Map;
use super::predict::{predict, AnglePrediction};
use super::rolls::Rolls;

/// The largest median misfit (the two channels' squared residuals in
/// their noise, summed) a log of the map's rolls has: one degree of
/// freedom gives a median of 0.45 on the runs the map was fitted to, and
/// a run held out of the fit reaches about 10 (the map's own errors at
/// its design); a log read wrong (columns swapped, nF for pF) is past
/// 10,000.
pub const MAX_MEDIAN_MISFIT: f64 = 100.0;

/// The largest gain drift a meter has (a fraction a minute, 20 %): a
/// meter warming up drifts a few per cent in the first minutes.
pub const MAX_DRIFT_PER_MIN: f64 = 0.2;

/// The median misfit of the log's samples at the predicted angles and
/// drift.
fn median_misfit(map: &Map, rolls: &Rolls, log: &CapacitanceLog, p: &AnglePrediction) -> f64 {
    let t0 = log.times()[0];
    let ch = map.channels();
    let mut chi2: Vec<f64> = p
        .samples
        .iter()
        .enumerate()
        .map(|(j, e)| {
            let g = 1.0 + p.drift.per_min * (e.t_s - t0) / 60.0;
            let m = map.capacitance(rolls, e.alpha_deg, g);
            let c = log.sample(j);
            (0..2)
                .map(|k| ((c[k] - m[k]) / ch[k].noise_pf).powi(2))
                .sum()
        })
        .collect();
    crate::kinematics::median(&mut chi2)
}

/// Why the log cannot be read through this map, if it cannot: the
/// misfit past `MAX_MEDIAN_MISFIT` or the drift past `MAX_DRIFT_PER_MIN`,
/// with the likely cause. `unit` names the unit the log was read in.
pub fn implausible(
    map: &Map,
    rolls: &Rolls,
    log: &CapacitanceLog,
    p: &AnglePrediction,
    unit: &str,
) -> Option<String> {
    let misfit = median_misfit(map, rolls, log, p);
    let drift = p.drift.per_min;
    let fits = misfit <= MAX_MEDIAN_MISFIT;
    if fits && drift.abs() <= MAX_DRIFT_PER_MIN {
        return None;
    }
    let what = if fits {
        format!(
            "its drift, {:+.0} % a minute, is past the {:.0} % a meter drifts by",
            100.0 * drift,
            100.0 * MAX_DRIFT_PER_MIN
        )
    } else {
        format!(
            "its capacitances fit the map at no angle (median misfit {} in the channels' noise, past {MAX_MEDIAN_MISFIT})",
            if misfit >= 100.0 {
                format!("{misfit:.0}")
            } else {
                format!("{misfit:.1}")
            }
        )
    };
    Some(format!("{what}: {}", cause(map, rolls, log, unit)))
}

/// The likely cause of a log that does not fit: its columns swapped, its
/// unit, or a log of other rolls.
fn cause(map: &Map, rolls: &Rolls, log: &CapacitanceLog, unit: &str) -> String {
    let swapped = log.swapped();
    let p = predict(map, rolls, &swapped);
    if median_misfit(map, rolls, &swapped, &p) <= MAX_MEDIAN_MISFIT
        && p.drift.per_min.abs() <= MAX_DRIFT_PER_MIN
    {
        return "its left and right columns are swapped (name them the other way round with --capacitance-columns)".into();
    }
    // The log's level against the map's at rest, both channels.
    let rest = map.capacitance(rolls, 0.0, 1.0);
    let level = |k: usize| {
        let mut v: Vec<f64> = (0..log.times().len()).map(|j| log.sample(j)[k]).collect();
        crate::kinematics::median(&mut v) / rest[k]
    };
    let ratio = (level(0) * level(1)).abs().sqrt();
    for (factor, in_unit) in [(1e-3, "nF"), (1e3, "fF"), (1e-6, "uF")] {
        if (ratio / factor).ln().abs() < 3f64.ln() {
            return format!(
                "its values are {} the map's: the log is in {in_unit}, not {unit} (give --capacitance-unit {in_unit})",
                if factor < 1.0 { "a thousandth or less of" } else { "a thousand times" }
            );
        }
    }
    "it is not a log of the map's rolls (another rig's, or its columns are not the rolls' capacitances)".into()
}
