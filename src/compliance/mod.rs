//! `tracker compliance`: the module's moment against its angle, from a
//! tracked video and a load cell's log (the paper's figures 16 and 17).
//!
//! Owns the load-cell log, its clock offset against the video, the moment
//! of the rope's force about the top plate's centre of mass, and the
//! stiffness regions of a moment-angle curve (the measured one and the
//! model's alike).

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

/// When a signal leaves its starting level: a line fitted to its first
/// rise (from four noise levels to a quarter of its swing) extended back to
/// the level. The noise is the median absolute step over the first half
/// second.
fn onset(t: &[f64], y: &[f64]) -> Option<f64> {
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
    let noise = crate::kinematics::median(&mut steps).max(1e-12);
    let dev: Vec<f64> = y.iter().map(|v| v - level).collect();
    let swing = dev
        .iter()
        .copied()
        .fold(0.0f64, |m, v| if v.abs() > m.abs() { v } else { m });
    let sign = swing.signum();
    let lo = (4.0 * noise).max(0.02 * swing.abs());
    let hi = 0.25 * swing.abs();
    // Crossing found on a 5-sample running mean (a noisy log's single
    // samples cross early); the line is fitted to the raw samples.
    let mean5 = |i: usize| {
        let w = &dev[i.saturating_sub(2)..(i + 3).min(dev.len())];
        w.iter().sum::<f64>() / w.len() as f64
    };
    let first = (0..y.len()).find(|&i| sign * mean5(i) > lo)?;
    let pts: Vec<(f64, f64)> = (first..y.len())
        .take_while(|&i| sign * dev[i] < hi)
        .map(|i| (t[i], sign * dev[i]))
        .collect();
    if pts.len() < 2 {
        return None;
    }
    let (k, b) = line_fit(&pts)?.0;
    (k > 0.0).then(|| -b / k)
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

/// The frames joined with the log: the log's clock offset (log time minus
/// video time, from the two onsets), each frame's force and moment, and
/// its branch. Errors when the log and the video do not overlap.
pub fn join(
    rows: &[Row],
    log: &ForceLog,
    rope: &Rope,
    log_path: &Path,
) -> Result<(Vec<Sample>, f64)> {
    let good: Vec<&Row> = rows.iter().filter(|r| r.ok).collect();
    let t: Vec<f64> = good.iter().map(|r| r.t_s).collect();
    let a: Vec<f64> = good.iter().map(|r| r.alpha_deg).collect();
    let angle_onset = onset(&t, &a).ok_or_else(|| {
        Error::bad_file(
            log_path,
            "the video's angle does not leave its starting level: no pull to time this load-cell log against",
        )
    })?;
    let force_onset = onset(&log.t, &log.force).ok_or_else(|| {
        Error::bad_file(
            log_path,
            "the force does not leave its starting level: no pull to time it against the video",
        )
    })?;
    let offset = force_onset - angle_onset;
    let (v0, v1) = (rows[0].t_s, rows[rows.len() - 1].t_s);
    check_clocks(offset, (v0, v1), log, log_path)?;
    // The furthest angle from the start ends the loading branch.
    let start = a.iter().take(5).sum::<f64>() / a.len().min(5) as f64;
    let turn = good
        .iter()
        .max_by(|p, q| {
            (p.alpha_deg - start)
                .abs()
                .total_cmp(&(q.alpha_deg - start).abs())
        })
        .map(|r| r.t_s)
        .unwrap_or(v1);
    let samples: Vec<Sample> = rows
        .iter()
        .map(|r| {
            let force = log.at(r.t_s + offset).unwrap_or(f64::NAN);
            let moment = force * lever_m(rope, r.x_mm, r.y_mm, r.alpha_deg);
            Sample {
                t_s: r.t_s,
                alpha_deg: r.alpha_deg,
                force_n: force,
                moment_nm: moment,
                branch: if r.t_s <= turn {
                    Branch::Loading
                } else {
                    Branch::Unloading
                },
                ok: r.ok && moment.is_finite(),
            }
        })
        .collect();
    one_way(&a, start, log_path)?;
    Ok((samples, offset))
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

/// The regions of both branches of a joined run.
pub fn run_regions(samples: &[Sample]) -> Vec<Region> {
    [Branch::Loading, Branch::Unloading]
        .into_iter()
        .flat_map(|b| {
            let pts: Vec<(f64, f64)> = samples
                .iter()
                .filter(|s| s.ok && s.branch == b)
                .map(|s| (s.alpha_deg, s.moment_nm))
                .collect();
            regions(b, &pts)
        })
        .collect()
}

/// What a compliance run gave.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ComplianceRun {
    pub run: String,
    pub video: String,
    pub log: String,
    /// Load-cell clock minus the video's (s).
    pub log_offset_s: f64,
    pub frames: usize,
    pub frames_flagged: usize,
    pub regions: Vec<Region>,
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
        "samples" => regions.iter().map(|r| r.samples as u32).collect::<Vec<_>>(),
        "predicted_Nm_per_deg" => f(|r| r.predicted_nm_per_deg.unwrap_or(f64::NAN)),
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
        let o = onset(&t, &y).unwrap();
        assert!((o - 1.234).abs() < 0.005, "{o}");
    }
}
