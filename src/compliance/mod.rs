//! `tracker compliance`: the module's moment against its angle, from a
//! tracked video and a load cell's log (the paper's figures 16 and 17).
//!
//! Owns the load-cell log, its clock offset against the video, the moment
//! of the rope's force about the top plate's centre of mass, and the
//! stiffness regions of a moment-angle curve (the measured one and the
//! model's alike).

mod clock;
mod hysteresis;

pub use clock::Clock;
pub use hysteresis::{measure as run_hysteresis, Hysteresis};

use crate::error::{Error, Result};
use crate::rig::Rope;
use crate::tracking::Row;
use nalgebra::{Rotation2, Vector2};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// A load cell's log: time (s, its own clock) and rope force (N).
#[derive(Debug, Clone)]
pub struct ForceLog {
    pub t: Vec<f64>,
    pub force: Vec<f64>,
}

impl ForceLog {
    /// Reads a CSV log with a time and a force column (names given).
    pub fn load(path: &Path, time_col: &str, force_col: &str) -> Result<ForceLog> {
        let df = crate::io::read_csv(path)?;
        let t = crate::io::f64_column(&df, time_col, path)?;
        let force = crate::io::f64_column(&df, force_col, path)?;
        if t.len() < 10 {
            return Err(Error::bad_file(
                path,
                format!("{} rows: a load-cell log needs at least 10", t.len()),
            ));
        }
        if let Some(i) =
            (1..t.len()).find(|&i| t[i].partial_cmp(&t[i - 1]) != Some(std::cmp::Ordering::Greater))
        {
            return Err(Error::bad_file(
                path,
                format!(
                    "column '{time_col}' does not increase at row {} ({} after {})",
                    i + 1,
                    t[i],
                    t[i - 1]
                ),
            ));
        }
        Ok(ForceLog { t, force })
    }

    /// The force at time `t` (the log's clock), linearly interpolated; None
    /// outside the log.
    fn at(&self, t: f64) -> Option<f64> {
        let i = self.t.partition_point(|&x| x <= t);
        if i == 0 || i >= self.t.len() {
            return None;
        }
        let (t0, t1) = (self.t[i - 1], self.t[i]);
        let w = (t - t0) / (t1 - t0);
        Some(self.force[i - 1] * (1.0 - w) + self.force[i] * w)
    }
}

/// How a signal left its starting level, or why it did not.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Onset {
    At(f64),
    /// Its swing from the level and its noise (one sample's standard
    /// deviation): the swing is under [`MIN_SIGNAL_TO_NOISE`] noises.
    TooWeak {
        swing: f64,
        noise: f64,
    },
}

/// The least swing, in noise standard deviations, a signal must make to
/// be timed.
pub const MIN_SIGNAL_TO_NOISE: f64 = 8.0;

/// When a signal leaves its starting level, to start the clock's search:
/// the signal averaged over a tenth of a second either side, its noise
/// measured over its first half second (the median step, as a standard
/// deviation), and the first rise (from four of the averaged signal's
/// noises, or 5 % of the swing, to 30 % of it) fitted with a line
/// extended back to the level.
fn onset(t: &[f64], y: &[f64]) -> Option<Onset> {
    let early: Vec<usize> = (0..t.len()).take_while(|&i| t[i] < t[0] + 0.5).collect();
    if early.len() < 5 {
        return None;
    }
    let mut base: Vec<f64> = early.iter().map(|&i| y[i]).collect();
    let level = crate::kinematics::median(&mut base);
    let mut steps: Vec<f64> = early
        .windows(2)
        .map(|w| (y[w[1]] - y[w[0]]).abs())
        .collect();
    // The median of |a - b| for two draws of N(0, s) is 0.954 s.
    let noise = (crate::kinematics::median(&mut steps) / 0.954).max(1e-12);
    let rate = (early.len() - 1) as f64 / (t[early[early.len() - 1]] - t[0]).max(1e-9);
    let half = ((0.1 * rate).round() as usize).max(1);
    let smooth: Vec<f64> = (0..y.len())
        .map(|i| {
            let w = &y[i.saturating_sub(half)..(i + half + 1).min(y.len())];
            w.iter().sum::<f64>() / w.len() as f64 - level
        })
        .collect();
    let swing = smooth
        .iter()
        .copied()
        .fold(0.0f64, |m, v| if v.abs() > m.abs() { v } else { m });
    if swing.abs() < MIN_SIGNAL_TO_NOISE * noise {
        return Some(Onset::TooWeak {
            swing: swing.abs(),
            noise,
        });
    }
    let sign = swing.signum();
    let smooth_noise = noise / ((2 * half + 1) as f64).sqrt();
    let lo = (4.0 * smooth_noise).max(0.05 * swing.abs());
    let hi = 0.3 * swing.abs();
    let first = (0..y.len()).find(|&i| sign * smooth[i] > lo)?;
    let pts: Vec<(f64, f64)> = (first..y.len())
        .take_while(|&i| sign * smooth[i] < hi)
        .map(|i| (t[i], sign * smooth[i]))
        .collect();
    if pts.len() < 2 {
        return Some(Onset::At(t[first]));
    }
    let (k, b) = line_fit(&pts)?.0;
    Some(Onset::At(if k > 0.0 { -b / k } else { t[first] }))
}

/// Least-squares line y = k x + b through `pts`: ((k, b), standard error
/// of k). None with fewer than two distinct x.
fn line_fit(pts: &[(f64, f64)]) -> Option<((f64, f64), f64)> {
    let n = pts.len() as f64;
    let mx = pts.iter().map(|p| p.0).sum::<f64>() / n;
    let my = pts.iter().map(|p| p.1).sum::<f64>() / n;
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    if sxx.is_nan() || sxx <= 0.0 {
        return None;
    }
    let k = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum::<f64>() / sxx;
    let b = my - k * mx;
    let se = if pts.len() > 2 {
        let ss: f64 = pts.iter().map(|p| (p.1 - k * p.0 - b).powi(2)).sum();
        (ss / (n - 2.0) / sxx).sqrt()
    } else {
        f64::NAN
    };
    Some(((k, b), se))
}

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
    let rot = Rotation2::new(alpha_deg.to_radians());
    let origin = Vector2::new(x_mm, y_mm);
    let v = |p: [f64; 2]| Vector2::new(p[0], p[1]);
    let tie = origin + rot * v(rope.attach_mm);
    let com = origin + rot * v(rope.centre_of_mass_mm);
    let dir = (v(rope.pulley_mm) - tie).normalize();
    let arm = tie - com;
    1e-3 * (arm.x * dir.y - arm.y * dir.x)
}

/// How the log's clock offset is had.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ClockSource {
    /// Found from the record (the onsets start the search).
    Record,
    /// Given (s, log time minus video time): a lab's trigger or a
    /// measured offset.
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
    log: &ForceLog,
    rope: &Rope,
    log_path: &Path,
    source: ClockSource,
) -> Result<(Vec<Sample>, Clock)> {
    let good: Vec<&Row> = rows.iter().filter(|r| r.ok).collect();
    let t: Vec<f64> = good.iter().map(|r| r.t_s).collect();
    let a: Vec<f64> = good.iter().map(|r| r.alpha_deg).collect();
    let (v0, v1) = (rows[0].t_s, rows[rows.len() - 1].t_s);
    let start = a.iter().take(5).sum::<f64>() / a.len().clamp(1, 5) as f64;
    one_way(&a, start, log_path)?;
    let clock = match source {
        ClockSource::Given(offset) => {
            check_clocks(offset, (v0, v1), log, log_path)?;
            Clock {
                offset_s: offset,
                se_s: f64::NAN,
            }
        }
        ClockSource::Record => record_clock(&good, (&t, &a), log, rope, log_path, (v0, v1))?,
    };
    let branch = branches(&t, &a, start);
    let mut k = 0;
    let samples: Vec<Sample> = rows
        .iter()
        .map(|r| {
            let force = log.at(r.t_s + clock.offset_s).unwrap_or(f64::NAN);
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

/// When a signal leaves its starting level, or an error about the log
/// saying why it cannot be timed (`what` names the signal, `unit` its
/// unit).
fn timed(t: &[f64], y: &[f64], what: &str, unit: &str, log_path: &Path) -> Result<f64> {
    match onset(t, y) {
        Some(Onset::At(x)) => Ok(x),
        Some(Onset::TooWeak { swing, noise }) => Err(Error::bad_file(
            log_path,
            format!(
                "{what} moves {swing:.3e} {unit} from its starting level, {:.1} times its noise ({noise:.2e} {unit}): at least {MIN_SIGNAL_TO_NOISE} times is needed to time the log against the video (give --offset if the clocks' offset is known)",
                swing / noise
            ),
        )),
        None => Err(Error::bad_file(
            log_path,
            format!("{what} does not leave its starting level: no pull to time the log against the video"),
        )),
    }
}

/// The clock from the record: the onsets' difference as the start, then
/// the offset that brings every good frame's moment (times `t`, angles
/// `a`) onto one curve.
fn record_clock(
    good: &[&Row],
    (t, a): (&[f64], &[f64]),
    log: &ForceLog,
    rope: &Rope,
    log_path: &Path,
    span: (f64, f64),
) -> Result<Clock> {
    let angle = timed(t, a, "the video's angle", "deg", log_path)?;
    let force = timed(&log.t, &log.force, "the rope's force", "N", log_path)?;
    let guess = force - angle;
    check_clocks(guess, span, log, log_path)?;
    let points: Vec<clock::Point> = good
        .iter()
        .map(|r| clock::Point {
            t_s: r.t_s,
            alpha_deg: r.alpha_deg,
            lever_m: lever_m(rope, r.x_mm, r.y_mm, r.alpha_deg),
        })
        .collect();
    let fitted = clock::fit(&points, log, guess, 0.5)
        .filter(|c| c.se_s <= MAX_CLOCK_SE_S)
        .ok_or_else(|| {
            Error::bad_file(
                log_path,
                format!(
                    "the record does not fix the log's clock: no offset within 0.5 s of the onsets' {guess:+.3} s brings the loading and unloading branches onto one curve to {MAX_CLOCK_SE_S} s (the angle must come back over the angles it went out through); give --offset if it is known"
                ),
            )
        })?;
    check_clocks(fitted.offset_s, span, log, log_path)?;
    Ok(fitted)
}

/// Each good frame's branch: loading while the angle moves away from its
/// start, unloading while it comes back (over a tenth of a second either
/// side); a frame held still keeps the branch before it.
fn branches(t: &[f64], a: &[f64], start: f64) -> Vec<Branch> {
    let mut out = Vec::with_capacity(t.len());
    let mut current = Branch::Loading;
    // The pull's direction: towards its furthest angle.
    let far = a.iter().copied().fold(start, |m, x| {
        if (x - start).abs() > (m - start).abs() {
            x
        } else {
            m
        }
    });
    let dir = (far - start).signum();
    for i in 0..t.len() {
        let lo = t.partition_point(|&x| x < t[i] - 0.1);
        let hi = (t.partition_point(|&x| x <= t[i] + 0.1)).max(lo + 1) - 1;
        if hi > lo && t[hi] > t[lo] {
            let rate = dir * (a[hi] - a[lo]) / (t[hi] - t[lo]);
            // Faster than a tenth of a degree a second: moving.
            if rate > 0.1 {
                current = Branch::Loading;
            } else if rate < -0.1 {
                current = Branch::Unloading;
            }
        }
        out.push(current);
    }
    out
}

/// Checks the log's clock `offset` against the video's (`v0` to `v1`):
/// within `MAX_CLOCK_OFFSET_S`, and the two overlapping by half the video.
fn check_clocks(offset: f64, (v0, v1): (f64, f64), log: &ForceLog, log_path: &Path) -> Result<()> {
    if offset.abs() > MAX_CLOCK_OFFSET_S {
        return Err(Error::bad_file(
            log_path,
            format!(
                "the pull starts {offset:+.1} s later in the log than in the video: more than the {MAX_CLOCK_OFFSET_S} s two clocks of one run can differ by (another run's log, or a log of another clock?)"
            ),
        ));
    }
    let (l0, l1) = (log.t[0] - offset, log.t[log.t.len() - 1] - offset);
    if l1 <= v0 || l0 >= v1 || (l1.min(v1) - l0.max(v0)) < 0.5 * (v1 - v0) {
        return Err(Error::bad_file(
            log_path,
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
fn one_way(alpha: &[f64], start: f64, log_path: &Path) -> Result<()> {
    let up = alpha.iter().fold(0.0f64, |m, a| m.max(a - start));
    let down = alpha.iter().fold(0.0f64, |m, a| m.max(start - a));
    if up.min(down) > MAX_BACKWARDS * up.max(down) && up.max(down) > 1.0 {
        return Err(Error::bad_file(
            log_path,
            format!(
                "the video's angle moves both ways from its start (+{up:.1} and -{down:.1} deg) but a rope pulls one way: is the video a compliance run, and this its log?"
            ),
        ));
    }
    Ok(())
}

/// A stretch of a moment-angle curve of one sign of stiffness, and its
/// linear fit.
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
pub struct Region {
    pub branch: Branch,
    /// Angle range (degrees), low to high.
    pub from_deg: f64,
    pub to_deg: f64,
    /// Slope of the moment against the angle (N m per degree).
    #[serde(rename = "stiffness_Nm_per_deg")]
    pub stiffness_nm_per_deg: f64,
    /// Its standard error from the fit's residuals.
    #[serde(rename = "stiffness_se_Nm_per_deg")]
    pub stiffness_se_nm_per_deg: f64,
    /// The fitted line's moment at 0 degrees (N m).
    #[serde(rename = "intercept_Nm")]
    pub intercept_nm: f64,
    pub samples: usize,
    /// The model's slope over the same range, if the model was given.
    #[serde(rename = "predicted_Nm_per_deg")]
    pub predicted_nm_per_deg: Option<f64>,
    /// The pulls whose frames the region pools.
    #[serde(default = "one")]
    pub pulls: usize,
    /// With two pulls or more: each pull's slope over the same range,
    /// their mean, standard deviation and the mean's standard error.
    #[serde(default, rename = "pull_mean_Nm_per_deg")]
    pub pull_mean_nm_per_deg: Option<f64>,
    #[serde(default, rename = "pull_sd_Nm_per_deg")]
    pub pull_sd_nm_per_deg: Option<f64>,
    #[serde(default, rename = "pull_se_Nm_per_deg")]
    pub pull_se_nm_per_deg: Option<f64>,
}

fn one() -> usize {
    1
}

/// Width of the angle bins a curve is averaged in before its regions are
/// found and fitted (degrees).
pub const BIN_DEG: f64 = 0.1;

/// The narrowest region kept (degrees): a sign change of the slope over
/// less is noise.
pub const MIN_REGION_DEG: f64 = 1.0;

/// The mean point per `BIN_DEG` bin of points sorted by angle.
fn binned(pts: &[(f64, f64)]) -> Vec<(f64, f64)> {
    // Mean per 0.1 degree bin: frames the drive spends standing still
    // (before the pull, at the turn) would otherwise weigh their angle
    // over the rest of the curve's.
    let mut bins: Vec<(f64, f64, usize)> = Vec::new();
    for p in pts {
        let key = (p.0 / BIN_DEG).floor();
        match bins.last_mut() {
            Some(b) if (b.0 / b.2 as f64 / BIN_DEG).floor() == key => {
                b.0 += p.0;
                b.1 += p.1;
                b.2 += 1;
            }
            _ => bins.push((p.0, p.1, 1)),
        }
    }
    bins.iter()
        .map(|b| (b.0 / b.2 as f64, b.1 / b.2 as f64))
        .collect()
}

/// The regions' edges over binned points: the curve's ends and the angles
/// where the local slope (a line over each point's ±0.75 degree
/// neighbourhood) changes sign, less those that would leave a region
/// narrower than `MIN_REGION_DEG`.
fn region_edges(pts: &[(f64, f64)]) -> Vec<f64> {
    let half = 0.75;
    let slope: Vec<f64> = pts
        .iter()
        .map(|p| {
            let lo = pts.partition_point(|q| q.0 < p.0 - half);
            let hi = pts.partition_point(|q| q.0 <= p.0 + half);
            line_fit(&pts[lo..hi]).map(|f| f.0 .0).unwrap_or(f64::NAN)
        })
        .collect();
    // Boundaries where the slope changes sign.
    let mut cuts: Vec<f64> = Vec::new();
    for i in 1..pts.len() {
        let (s0, s1) = (slope[i - 1], slope[i]);
        if s0.is_finite() && s1.is_finite() && s0.signum() != s1.signum() && s0 != s1 {
            let w = s0 / (s0 - s1);
            cuts.push(pts[i - 1].0 + w * (pts[i].0 - pts[i - 1].0));
        }
    }
    let (first, last) = (pts[0].0, pts[pts.len() - 1].0);
    let mut edges = vec![first];
    edges.extend(cuts);
    edges.push(last);
    // Merge regions narrower than the minimum: drop the cut that makes
    // the narrowest one, until none is.
    loop {
        let narrow = (0..edges.len() - 1)
            .filter(|&i| edges[i + 1] - edges[i] < MIN_REGION_DEG)
            .min_by(|&i, &j| (edges[i + 1] - edges[i]).total_cmp(&(edges[j + 1] - edges[j])));
        let Some(i) = narrow else { break };
        if edges.len() <= 2 {
            break;
        }
        // Remove the inner edge of the narrow region (the one that is not
        // the curve's end).
        let remove = if i == 0 {
            1
        } else if i + 1 == edges.len() - 1 {
            i
        } else {
            i + 1
        };
        edges.remove(remove);
    }
    edges
}

/// The stiffness regions of one branch's (angle, moment) points, averaged
/// in `BIN_DEG` bins: the slope is taken from a line over each bin's ±0.75
/// degree neighbourhood,
/// the curve split where it changes sign (at the zero of the slope,
/// interpolated), regions narrower than `MIN_REGION_DEG` merged into their
/// neighbour, and each region fitted with a line.
pub fn regions(branch: Branch, points: &[(f64, f64)]) -> Vec<Region> {
    let mut pts: Vec<(f64, f64)> = points
        .iter()
        .copied()
        .filter(|p| p.0.is_finite() && p.1.is_finite())
        .collect();
    pts.sort_by(|p, q| p.0.total_cmp(&q.0));
    let raw = pts.clone();
    let pts = binned(&pts);
    if pts.len() < 5 {
        return Vec::new();
    }
    let edges = region_edges(&pts);
    edges
        .windows(2)
        .filter_map(|e| {
            let inside: Vec<(f64, f64)> = pts
                .iter()
                .copied()
                .filter(|p| p.0 >= e[0] && p.0 <= e[1])
                .collect();
            let ((k, b), se) = line_fit(&inside)?;
            Some(Region {
                branch,
                from_deg: e[0],
                to_deg: e[1],
                stiffness_nm_per_deg: k,
                stiffness_se_nm_per_deg: se,
                intercept_nm: b,
                samples: raw.iter().filter(|p| p.0 >= e[0] && p.0 <= e[1]).count(),
                predicted_nm_per_deg: None,
                pulls: 1,
                pull_mean_nm_per_deg: None,
                pull_sd_nm_per_deg: None,
                pull_se_nm_per_deg: None,
            })
        })
        .collect()
}

/// The slope of a curve's points over [from, to] (N m per degree).
pub fn slope_over(points: &[(f64, f64)], from: f64, to: f64) -> Option<f64> {
    let inside: Vec<(f64, f64)> = points
        .iter()
        .copied()
        .filter(|p| p.0 >= from && p.0 <= to && p.1.is_finite())
        .collect();
    line_fit(&inside).map(|f| f.0 .0)
}

/// Each sample's pull (0, 1, ...): a new one begins where loading starts
/// again after unloading.
fn pulls_of(samples: &[Sample]) -> Vec<usize> {
    let mut pull = 0;
    let mut last = Branch::Loading;
    samples
        .iter()
        .map(|s| {
            if s.ok {
                if last == Branch::Unloading && s.branch == Branch::Loading {
                    pull += 1;
                }
                last = s.branch;
            }
            pull
        })
        .collect()
}

/// The regions of both branches of a joined run, every pull's frames
/// pooled; with several pulls each region also gets each pull's slope
/// over its range: their mean, spread and standard error.
pub fn run_regions(samples: &[Sample]) -> Vec<Region> {
    let pull = pulls_of(samples);
    let pulls = pull.last().map_or(0, |p| p + 1);
    let points = |b: Branch, p: Option<usize>| -> Vec<(f64, f64)> {
        samples
            .iter()
            .zip(&pull)
            .filter(|(s, q)| s.ok && s.branch == b && p.is_none_or(|p| **q == p))
            .map(|(s, _)| (s.alpha_deg, s.moment_nm))
            .collect()
    };
    let mut out = Vec::new();
    for b in [Branch::Loading, Branch::Unloading] {
        for mut r in regions(b, &points(b, None)) {
            let each: Vec<f64> = (0..pulls)
                .filter_map(|p| {
                    let mut pts = points(b, Some(p));
                    pts.sort_by(|x, y| x.0.total_cmp(&y.0));
                    slope_over(&binned(&pts), r.from_deg, r.to_deg)
                })
                .collect();
            r.pulls = each.len().max(1);
            if each.len() >= 2 {
                let n = each.len() as f64;
                let mean = each.iter().sum::<f64>() / n;
                let sd = (each.iter().map(|k| (k - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
                r.pull_mean_nm_per_deg = Some(mean);
                r.pull_sd_nm_per_deg = Some(sd);
                r.pull_se_nm_per_deg = Some(sd / n.sqrt());
            }
            out.push(r);
        }
    }
    out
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
    /// "record" (fitted from the whole record) or "given" (--offset).
    #[serde(default)]
    pub log_offset_from: String,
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
            .map_err(|e| Error::bad_file(path, format!("not a compliance result: {e}")))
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

/// The regions as a table.
pub fn regions_table(regions: &[Region]) -> polars::prelude::DataFrame {
    use polars::prelude::*;
    let f = |g: fn(&Region) -> f64| regions.iter().map(g).collect::<Vec<f64>>();
    df!(
        "branch" => regions.iter().map(|r| r.branch.as_str()).collect::<Vec<_>>(),
        "from_deg" => f(|r| r.from_deg),
        "to_deg" => f(|r| r.to_deg),
        "stiffness_Nm_per_deg" => f(|r| r.stiffness_nm_per_deg),
        "stiffness_se_Nm_per_deg" => f(|r| r.stiffness_se_nm_per_deg),
        "samples" => regions.iter().map(|r| r.samples as i64).collect::<Vec<_>>(),
        "predicted_Nm_per_deg" => f(|r| r.predicted_nm_per_deg.unwrap_or(f64::NAN)),
        "pulls" => regions.iter().map(|r| r.pulls as i64).collect::<Vec<_>>(),
        "pull_sd_Nm_per_deg" => f(|r| r.pull_sd_nm_per_deg.unwrap_or(f64::NAN)),
    )
    .expect("columns of equal length")
}

/// The regions as text, one line each.
pub fn regions_text(regions: &[Region]) -> String {
    let mut s = String::new();
    for r in regions {
        s += &format!(
            "{:<9} {:>7.2} to {:>7.2} deg: stiffness {:+.4e} ± {:.1e} N m/deg",
            r.branch.as_str(),
            r.from_deg,
            r.to_deg,
            r.stiffness_nm_per_deg,
            r.stiffness_se_nm_per_deg
        );
        if let Some(p) = r.predicted_nm_per_deg {
            s += &format!(" (model {p:+.4e})");
        }
        s += "\n";
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn regions_split_where_the_slope_changes_sign() {
        // M = -(a - 2)^2 + 4 over 0..6: rising to 2 degrees, then falling.
        let pts: Vec<(f64, f64)> = (0..=600)
            .map(|i| {
                let a = i as f64 * 0.01;
                (a, 4.0 - (a - 2.0).powi(2))
            })
            .collect();
        let r = regions(Branch::Loading, &pts);
        assert_eq!(r.len(), 2, "{r:?}");
        assert!((r[0].to_deg - 2.0).abs() < 0.02, "{r:?}");
        assert!(r[0].stiffness_nm_per_deg > 0.0 && r[1].stiffness_nm_per_deg < 0.0);
        // A straight line: one region, its slope exact.
        let line: Vec<(f64, f64)> = (0..100)
            .map(|i| (i as f64 * 0.1, 0.3 * i as f64 * 0.1))
            .collect();
        let r = regions(Branch::Loading, &line);
        assert_eq!(r.len(), 1);
        assert!((r[0].stiffness_nm_per_deg - 0.3).abs() < 1e-12);
    }

    #[test]
    fn onset_extends_the_first_rise_back_to_the_level() {
        let t: Vec<f64> = (0..300).map(|i| i as f64 * 0.01).collect();
        let y: Vec<f64> = t
            .iter()
            .enumerate()
            .map(|(i, &t)| 2.0 * (t - 1.234).max(0.0) + if i % 2 == 0 { 1e-4 } else { -1e-4 })
            .collect();
        let Some(Onset::At(o)) = onset(&t, &y) else {
            panic!("no onset")
        };
        assert!((o - 1.234).abs() < 0.005, "{o}");
        // A step of five noises: too weak, both figures given.
        let mut r = 7u64;
        let noisy: Vec<f64> = t
            .iter()
            .map(|&t| {
                r = r
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                let u = (r >> 11) as f64 / (1u64 << 53) as f64;
                (if t > 1.5 { 5.0 } else { 0.0 }) + 3.4641 * (u - 0.5)
            })
            .collect();
        match onset(&t, &noisy) {
            Some(Onset::TooWeak { swing, noise }) => {
                assert!(
                    (noise - 1.0).abs() < 0.25 && swing < 8.0 * noise,
                    "{swing} {noise}"
                )
            }
            other => panic!("{other:?}"),
        }
    }
}
