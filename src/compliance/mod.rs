//! `tracker compliance`: the module's moment against its angle, from a
//! tracked video and a load cell's log (the paper's figures 16 and 17).
//!
//! Owns the load-cell log, its clock offset against the video, the moment
//! of the rope's force about the top plate's centre of mass, and the
//! stiffness regions of a moment-angle curve (the measured one and the
//! model's alike).

mod clock;
mod hysteresis;
mod log;
mod onset;
mod regions;
mod unit;

pub use clock::{Clock, ClockFrom};
pub use hysteresis::{measure as run_hysteresis, Hysteresis};
pub use log::{ForceLog, LogColumns, Trigger};
use onset::timed;
pub use onset::MIN_SIGNAL_TO_NOISE;
use regions::line_fit;
pub use regions::{
    regions, regions_table, regions_text, run_regions, slope_over, Region, BIN_DEG, MIN_REGION_DEG,
};
pub use unit::{implausible, ForceUnit, Implausible, MAX_STIFFNESS_RATIO};

use crate::error::{Error, Result};
use crate::io::{Loaded, Origin};
use crate::rig::Rope;
use crate::tracking::Row;
use nalgebra::Vector2;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Which way the rope was moving the plate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Branch {
    /// Away from where the plate started, up to the furthest angle.
    Loading,
    /// Back again.
    Unloading,
}

impl Branch {
    pub fn as_str(&self) -> &'static str {
        match self {
            Branch::Loading => "loading",
            Branch::Unloading => "unloading",
        }
    }
}

/// One frame of the compliance run.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Sample {
    pub t_s: f64,
    pub alpha_deg: f64,
    /// Rope force at the frame's time (N), NaN outside the log.
    pub force_n: f64,
    /// Moment of the rope's force about the top plate's centre of mass
    /// (N m, counter-clockwise positive like alpha).
    pub moment_nm: f64,
    pub branch: Branch,
    /// False where the frame is flagged or the log does not reach.
    pub ok: bool,
}

/// The moment arm of the rope about the centre of mass (m): the rope's
/// unit direction from its tie point towards the pulley, crossed with the
/// centre of mass to tie point vector, for the top plate at (x, y, alpha).
pub fn lever_m(rope: &Rope, x_mm: f64, y_mm: f64, alpha_deg: f64) -> f64 {
    let v = |p: [f64; 2]| Vector2::new(p[0], p[1]);
    let tie = v(crate::kinematics::on_plate(
        rope.attach_mm,
        x_mm,
        y_mm,
        alpha_deg,
    ));
    let com = v(crate::kinematics::on_plate(
        rope.centre_of_mass_mm,
        x_mm,
        y_mm,
        alpha_deg,
    ));
    let dir = (v(rope.pulley_mm) - tie).normalize();
    let arm = tie - com;
    1e-3 * (arm.x * dir.y - arm.y * dir.x)
}

/// How the log's clock offset is had.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ClockSource {
    /// From the log's trigger column when it has one (the record checks
    /// it), else found from the record (the onsets start the search).
    Record,
    /// Given (s, log time minus video time): a measured offset.
    Given(f64),
}

/// The widest a clock's standard error may be for a result (s): a third
/// of a frame at 30 frames/s.
pub const MAX_CLOCK_SE_S: f64 = 0.01;

/// The frames joined with the log: the log's clock (log time minus video
/// time, from the whole record unless given), each frame's force and
/// moment, and its branch. Errors when the log and the video do not
/// overlap, a signal is too weak to time, or the record does not fix the
/// clock.
pub fn join(
    rows: &[Row],
    log: &Loaded<ForceLog>,
    rope: &Rope,
    source: ClockSource,
) -> Result<(Vec<Sample>, Clock)> {
    let good: Vec<&Row> = rows.iter().filter(|r| r.ok).collect();
    let t: Vec<f64> = good.iter().map(|r| r.t_s).collect();
    let a: Vec<f64> = good.iter().map(|r| r.alpha_deg).collect();
    let (v0, v1) = (rows[0].t_s, rows[rows.len() - 1].t_s);
    let start = a.iter().take(5).sum::<f64>() / a.len().clamp(1, 5) as f64;
    one_way(&a, start, log.origin())?;
    // Each frame's force is the log's mean over the frame's own time.
    let half = 0.5 * (v1 - v0) / (rows.len().max(2) - 1) as f64;
    let record = || record_clock(&good, (&t, &a), log, rope, (v0, v1, half));
    let clock = match (source, log.trigger) {
        (ClockSource::Given(offset), _) => {
            check_clocks(offset, (v0, v1), log)?;
            Clock {
                offset_s: offset,
                se_s: f64::NAN,
                from: ClockFrom::Given,
                warning: None,
            }
        }
        (ClockSource::Record, Some(trigger)) => {
            let clock = trigger_clock(trigger, v0, record(), log.origin());
            check_clocks(clock.offset_s, (v0, v1), log)?;
            clock
        }
        (ClockSource::Record, None) => record()?,
    };
    let branch = branches(&a, start);
    let mut k = 0;
    let samples: Vec<Sample> = rows
        .iter()
        .map(|r| {
            let force = log.mean(r.t_s + clock.offset_s, half).unwrap_or(f64::NAN);
            let moment = force * lever_m(rope, r.x_mm, r.y_mm, r.alpha_deg);
            // A flagged frame takes the branch of the good one before it.
            while k + 1 < t.len() && t[k + 1] <= r.t_s {
                k += 1;
            }
            Sample {
                t_s: r.t_s,
                alpha_deg: r.alpha_deg,
                force_n: force,
                moment_nm: moment,
                branch: branch.get(k).copied().unwrap_or(Branch::Loading),
                ok: r.ok && moment.is_finite(),
            }
        })
        .collect();
    Ok((samples, clock))
}

/// The clock from the record: the onsets' difference as the start, then
/// the offset that brings every good frame's moment (times `t`, angles
/// `a`) onto one curve.
fn record_clock(
    good: &[&Row],
    (t, a): (&[f64], &[f64]),
    log: &Loaded<ForceLog>,
    rope: &Rope,
    (v0, v1, half): (f64, f64, f64),
) -> Result<Clock> {
    let span = (v0, v1);
    let angle = timed(t, a, "the video's angle", "deg", log.origin())?;
    let force = timed(
        log.force.times(),
        log.force.values(),
        "the rope's force",
        "N",
        log.origin(),
    )?;
    let guess = force - angle;
    check_clocks(guess, span, log)?;
    let points: Vec<clock::Point> = good
        .iter()
        .map(|r| clock::Point {
            t_s: r.t_s,
            alpha_deg: r.alpha_deg,
            lever_m: lever_m(rope, r.x_mm, r.y_mm, r.alpha_deg),
        })
        .collect();
    let fitted = clock::fit(&points, log, guess, 0.5, half)
        .filter(|c| c.se_s <= MAX_CLOCK_SE_S)
        .ok_or_else(|| {
            Error::log(
                log.path(),
                format!(
                    "the record does not fix the log's clock: no offset within 0.5 s of the onsets' {guess:+.3} s brings the loading and unloading branches onto one curve to {MAX_CLOCK_SE_S} s (the angle must come back over the angles it went out through); give --offset if it is known"
                ),
            )
        })?;
    check_clocks(fitted.offset_s, span, log)?;
    Ok(fitted)
}

/// The clock from the log's trigger (its edge is the video's first frame,
/// at `v0`), with a warning when the record fixes another offset.
fn trigger_clock(trigger: Trigger, v0: f64, record: Result<Clock>, log: &Origin) -> Clock {
    let offset = trigger.edge_s - v0;
    let warning = match record {
        Ok(r) => {
            let d = r.offset_s - offset;
            let allowed =
                (3.0 * (r.se_s.powi(2) + trigger.se_s.powi(2)).sqrt()).max(MAX_CLOCK_SE_S);
            (d.abs() > allowed).then(|| {
                format!(
                    "{}: the trigger puts the video's first frame at {offset:+.4} s on the log's clock, but the record's branches meet at {:+.4} s ({:+.1} ms apart, more than {:.1} ms): is the trigger the camera's, and does it rise at the first frame?",
                    log,
                    r.offset_s,
                    1e3 * d,
                    1e3 * allowed
                )
            })
        }
        Err(_) => None,
    };
    Clock {
        offset_s: offset,
        se_s: trigger.se_s,
        from: ClockFrom::Trigger,
        warning,
    }
}

/// Each good frame's branch, the drive's turns found with a dead band:
/// the angle (in the pull's direction, away from `start`) turns back once
/// it has come `band` from its furthest since the last turn, and out again
/// once it has gone `band` from its least; the frames since that extreme
/// take the new branch. The band is a twentieth of the angle's range, at
/// least half a degree: far above the tracking's noise at a hold.
fn branches(a: &[f64], start: f64) -> Vec<Branch> {
    let far = a.iter().copied().fold(start, |m, x| {
        if (x - start).abs() > (m - start).abs() {
            x
        } else {
            m
        }
    });
    let dir = if far >= start { 1.0 } else { -1.0 };
    let band = (0.05 * (far - start).abs()).max(0.5);
    let mut out = vec![Branch::Loading; a.len()];
    let mut current = Branch::Loading;
    // The extreme since the last turn, and where it was.
    let mut extreme = (0usize, a.first().map_or(0.0, |&x| dir * x));
    for i in 0..a.len() {
        let x = dir * a[i];
        let (turned, further) = match current {
            Branch::Loading => (x < extreme.1 - band, x > extreme.1),
            Branch::Unloading => (x > extreme.1 + band, x < extreme.1),
        };
        if further {
            extreme = (i, x);
        } else if turned {
            current = match current {
                Branch::Loading => Branch::Unloading,
                Branch::Unloading => Branch::Loading,
            };
            for o in &mut out[extreme.0 + 1..i] {
                *o = current;
            }
            extreme = (i, x);
        }
        out[i] = current;
    }
    out
}

/// Checks the log's clock `offset` against the video's (`v0` to `v1`):
/// within `MAX_CLOCK_OFFSET_S`, and the two overlapping by half the video.
fn check_clocks(offset: f64, (v0, v1): (f64, f64), log: &Loaded<ForceLog>) -> Result<()> {
    if offset.abs() > MAX_CLOCK_OFFSET_S {
        return Err(Error::log(
            log.path(),
            format!(
                "the pull starts {offset:+.1} s later in the log than in the video: more than the {MAX_CLOCK_OFFSET_S} s two clocks of one run can differ by (another run's log, or a log of another clock?)"
            ),
        ));
    }
    let (l0, l1) = log.force.span();
    let (l0, l1) = (l0 - offset, l1 - offset);
    if l1 <= v0 || l0 >= v1 || (l1.min(v1) - l0.max(v0)) < 0.5 * (v1 - v0) {
        return Err(Error::log(
            log.path(),
            format!(
                "covers {:.2} to {:.2} s of the video's clock (offset {offset:+.3} s) but the video runs {v0:.2} to {v1:.2} s: they overlap by less than half the video",
                l0, l1
            ),
        ));
    }
    Ok(())
}

/// The most the load cell's clock and the camera's may differ by (s).
pub const MAX_CLOCK_OFFSET_S: f64 = 10.0;

/// How far the angle may go the other way from its start, as a fraction
/// of its furthest excursion, in a compliance run (a rope pulls one way).
pub const MAX_BACKWARDS: f64 = 0.25;

/// Checks that the angle moves one way from its start, as a rope pulls
/// it: an actuation video (both rolls, both ways) is not a compliance run.
fn one_way(alpha: &[f64], start: f64, log: &Origin) -> Result<()> {
    let up = alpha.iter().fold(0.0f64, |m, a| m.max(a - start));
    let down = alpha.iter().fold(0.0f64, |m, a| m.max(start - a));
    if up.min(down) > MAX_BACKWARDS * up.max(down) && up.max(down) > 1.0 {
        return Err(Error::log(
            log.path(),
            format!(
                "the video's angle moves both ways from its start (+{up:.1} and -{down:.1} deg) but a rope pulls one way: is the video a compliance run, and this its log?"
            ),
        ));
    }
    Ok(())
}

/// What a compliance run gave.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ComplianceRun {
    pub run: String,
    pub video: String,
    pub log: String,
    /// Load-cell clock minus the video's (s).
    pub log_offset_s: f64,
    /// Its standard error from the record (s); null when it was given.
    #[serde(default)]
    pub log_offset_se_s: Option<f64>,
    /// "record" (fitted from the whole record), "trigger" (the log's
    /// trigger column) or "given".
    #[serde(default)]
    pub log_offset_from: String,
    /// What the run's inputs left in doubt (a trigger the record
    /// disagrees with).
    #[serde(default)]
    pub warnings: Vec<String>,
    pub frames: usize,
    pub frames_flagged: usize,
    pub regions: Vec<Region>,
    /// The loop's area and largest gap; null when the branches share too
    /// few angles.
    #[serde(default)]
    pub hysteresis: Option<Hysteresis>,
    /// The model used for the predicted stiffness, if any.
    pub model: Option<crate::model::ModelParams>,
    pub model_error: Option<String>,
    pub provenance: crate::io::Provenance,
}

impl ComplianceRun {
    /// A compliance run's result, read back from its `compliance.json`.
    pub fn load(path: &Path) -> Result<ComplianceRun> {
        let text = crate::io::read_input_text(path)?;
        serde_json::from_str(&text)
            .map_err(|e| Error::log(path, format!("not a compliance result: {e}")))
    }

    /// The result as text: frames and clock, a line per region, the
    /// hysteresis.
    pub fn text(&self) -> String {
        let se = self.log_offset_se_s.map_or("given".to_string(), |se| {
            format!("± {:.1} ms from the {}", 1e3 * se, self.log_offset_from)
        });
        let hysteresis = match &self.hysteresis {
            Some(h) => format!(
                "hysteresis over {:.1} to {:.1} deg: loop {:+.2e} ± {:.1e} mJ a pull, largest gap {:.2e} ± {:.1e} N m at {:.1} deg",
                h.from_deg, h.to_deg, h.area_mj, h.area_se_mj, h.gap_nm, h.gap_se_nm, h.gap_at_deg
            ),
            None => "hysteresis: - (the branches share too few angles)".to_string(),
        };
        format!(
            "{}: {} frames, {} flagged; load-cell clock offset {:+.4} s ({se})\n{}{hysteresis}\n",
            self.run,
            self.frames,
            self.frames_flagged,
            self.log_offset_s,
            regions_text(&self.regions)
        )
    }
}

/// The table of a compliance run: one row per frame.
pub fn table(samples: &[Sample]) -> polars::prelude::DataFrame {
    use polars::prelude::*;
    let f = |g: fn(&Sample) -> f64| samples.iter().map(g).collect::<Vec<f64>>();
    df!(
        "t_s" => f(|s| s.t_s),
        "alpha_deg" => f(|s| s.alpha_deg),
        "force_N" => f(|s| s.force_n),
        "moment_Nm" => f(|s| s.moment_nm),
        "branch" => samples.iter().map(|s| s.branch.as_str()).collect::<Vec<_>>(),
        "ok" => samples.iter().map(|s| s.ok).collect::<Vec<_>>(),
    )
    .expect("columns of equal length")
}
#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn holds_keep_their_branch_and_turns_are_found_where_they_are() {
        // Out from 0 to 10 degrees with a hold at 5, a hold at the turn,
        // back, a rest, and out again: every frame jittered by ±0.2
        // degrees (far more than the tracking's), which flips the sign of
        // the rate at every hold.
        let path = |t: f64| match t {
            t if t < 1.0 => 0.0,
            t if t < 2.0 => 5.0 * (t - 1.0),
            t if t < 3.0 => 5.0,
            t if t < 4.0 => 5.0 + 5.0 * (t - 3.0),
            t if t < 5.0 => 10.0,
            t if t < 7.0 => 10.0 - 5.0 * (t - 5.0),
            t if t < 8.0 => 0.0,
            t => (5.0 * (t - 8.0)).min(10.0),
        };
        let t: Vec<f64> = (0..300).map(|i| i as f64 / 30.0).collect();
        let a: Vec<f64> = t
            .iter()
            .enumerate()
            .map(|(i, &t)| path(t) + if i % 2 == 0 { 0.2 } else { -0.2 })
            .collect();
        // A hold at the turn (4 to 5 s) or at rest (7 to 8 s) is the plate
        // standing still: it goes with the branch after it.
        let b = branches(&a, 0.0);
        for (i, &t) in t.iter().enumerate() {
            let want = if (4.05..=6.95).contains(&t) {
                Branch::Unloading
            } else if !(3.95..=7.05).contains(&t) {
                Branch::Loading
            } else {
                continue;
            };
            assert_eq!(b[i], want, "t {t}");
        }
        // A pull towards negative angles: the same, mirrored.
        let m: Vec<f64> = a.iter().map(|x| -x).collect();
        assert_eq!(branches(&m, 0.0), b);
    }
}
