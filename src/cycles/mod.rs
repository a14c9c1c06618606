//! Actuation cycles and stability: segments a run's angle series into its
//! activations (from the amplifier's voltage log, or from the angle's own
//! motion and the known protocol), measures each one, and classifies the
//! run as mono-stable, bi-stable or latched.

use crate::error::{Error, Result};
use crate::synth::Stability;
use serde::Serialize;
use std::path::Path;

/// Which roll was on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Side {
    Left,
    Right,
}

impl Side {
    /// The sign of the angle this side pushes towards (RIG.md: the left roll
    /// bends to negative alpha).
    pub fn sign(&self) -> f64 {
        match self {
            Side::Left => -1.0,
            Side::Right => 1.0,
        }
    }

    pub fn as_str(&self) -> &'static str {
        match self {
            Side::Left => "left",
            Side::Right => "right",
        }
    }

    fn other(&self) -> Side {
        match self {
            Side::Left => Side::Right,
            Side::Right => Side::Left,
        }
    }
}

/// The actuation protocol's durations (RIG.md), all options.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Protocol {
    pub on_s: f64,
    pub off_s: f64,
}

impl Default for Protocol {
    fn default() -> Self {
        Protocol {
            on_s: 2.0,
            off_s: 4.0,
        }
    }
}

/// Classification thresholds on the retained fraction r of each activation:
/// its held angle on the pushed side over the run's median plateau
/// magnitude.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Thresholds {
    /// Every activation below this returns to rest: mono-stable.
    pub returns_below: f64,
    /// Every activation above this stays where it was pushed: bi-stable.
    pub stays_above: f64,
    /// An activation below minus this stays on the other side: latched.
    pub latched_below: f64,
    /// A run with a larger fraction of flagged frames is `unclear`.
    pub max_flagged: f64,
}

impl Default for Thresholds {
    fn default() -> Self {
        Thresholds {
            returns_below: 0.2,
            stays_above: 0.2,
            latched_below: 0.25,
            max_flagged: 0.2,
        }
    }
}

/// One activation.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Activation {
    pub index: usize,
    pub side: Side,
    pub t_on: f64,
    pub t_off: f64,
    /// Median angle over the half second before t_on.
    pub angle_before_deg: f64,
    /// Extreme angle in the pushed direction while on, and its time.
    pub peak_deg: f64,
    pub t_peak: f64,
    /// Median angle over the last half second of the on-phase.
    pub plateau_deg: f64,
    /// Median angle over the last second before the next activation.
    pub held_deg: f64,
    /// 10 % to 90 % of the swing from angle_before to the plateau (s).
    pub rise_s: f64,
    /// (peak - plateau) / swing.
    pub overshoot: f64,
    /// From t_on until it stays within 2 % of the swing of the plateau (s).
    pub settling_s: f64,
    /// Held angle on the pushed side over the run's median plateau
    /// magnitude: about 0 returns to rest, about 1 stays, negative stays on
    /// the other side.
    pub retained: f64,
}

/// How the on-phases were found.
#[derive(Debug, Clone, Serialize)]
pub struct Segmentation {
    pub source: String,
    /// Lead-in before the first activation (s).
    pub leadin_s: f64,
    pub first: Side,
    /// Offset applied to the voltage log's clock (s), if any.
    pub log_offset_s: Option<f64>,
    pub notes: Vec<String>,
}

/// A run's cycles and class.
#[derive(Debug, Clone, Serialize)]
pub struct Cycles {
    pub segmentation: Segmentation,
    pub activations: Vec<Activation>,
    pub class: String,
    /// Distance of the deciding statistic from its threshold (retained
    /// fraction units; larger is surer). NaN when unclear.
    pub margin: f64,
    pub reason: String,
}

/// A voltage log: time and the two voltages.
#[derive(Debug, Clone)]
pub struct VoltageLog {
    pub t: Vec<f64>,
    pub left: Vec<f64>,
    pub right: Vec<f64>,
}

impl VoltageLog {
    /// Reads a CSV log; `columns` names time, left and right.
    pub fn load(path: &Path, columns: [&str; 3]) -> Result<VoltageLog> {
        let df = crate::io::read_csv(path)?;
        let t = crate::io::f64_column(&df, columns[0], path)?;
        let left = crate::io::f64_column(&df, columns[1], path)?;
        let right = crate::io::f64_column(&df, columns[2], path)?;
        if t.len() < 2 {
            return Err(Error::bad_file(
                path,
                "the voltage log has fewer than two rows",
            ));
        }
        if t.windows(2).any(|w| w[1] <= w[0]) {
            return Err(Error::bad_file(
                path,
                format!("column '{}' is not increasing", columns[0]),
            ));
        }
        Ok(VoltageLog { t, left, right })
    }

    /// On-phases (start, end, side), with edges where the voltage crosses
    /// half its largest value.
    fn phases(&self) -> Vec<(f64, f64, Side)> {
        let max = self
            .left
            .iter()
            .chain(&self.right)
            .fold(0.0f64, |m, v| m.max(v.abs()));
        let half = 0.5 * max;
        let mut out = Vec::new();
        for (v, side) in [(&self.left, Side::Left), (&self.right, Side::Right)] {
            let mut start = None;
            for i in 0..v.len() {
                let on = v[i].abs() > half;
                let cross = |i: usize| {
                    if i == 0 {
                        return self.t[0];
                    }
                    let (a, b) = (v[i - 1].abs() - half, v[i].abs() - half);
                    self.t[i - 1] + (self.t[i] - self.t[i - 1]) * a / (a - b)
                };
                match (on, start) {
                    (true, None) => start = Some(cross(i)),
                    (false, Some(s)) => {
                        out.push((s, cross(i), side));
                        start = None;
                    }
                    _ => {}
                }
            }
            if let Some(s) = start {
                out.push((s, *self.t.last().expect("two rows"), side));
            }
        }
        out.sort_by(|a, b| a.0.total_cmp(&b.0));
        out
    }
}

/// The angle series: time, angle (NaN where flagged).
pub struct Series<'a> {
    pub t: &'a [f64],
    pub alpha: &'a [f64],
}

impl Series<'_> {
    fn dt(&self) -> f64 {
        if self.t.len() < 2 {
            return 1.0 / 30.0;
        }
        (self.t[self.t.len() - 1] - self.t[0]) / (self.t.len() - 1) as f64
    }

    /// Index of the first sample at or after time `t`.
    fn index(&self, t: f64) -> usize {
        self.t.partition_point(|x| *x < t)
    }

    /// Valid angles in [a, b).
    fn window(&self, a: f64, b: f64) -> Vec<(f64, f64)> {
        let (i, j) = (self.index(a), self.index(b));
        (i..j.min(self.t.len()))
            .filter(|&k| self.alpha[k].is_finite())
            .map(|k| (self.t[k], self.alpha[k]))
            .collect()
    }

    fn median(&self, a: f64, b: f64) -> f64 {
        let mut v: Vec<f64> = self.window(a, b).iter().map(|p| p.1).collect();
        crate::kinematics::median(&mut v)
    }

    fn end(&self) -> f64 {
        self.t.last().copied().unwrap_or(0.0)
    }
}

/// The first time after `t0` (within `within` s) that the angle leaves its
/// level before `t0` by more than `thr` degrees, towards `sign`.
fn onset(s: &Series, t0: f64, within: f64, sign: f64, thr: f64) -> Option<f64> {
    let before = s.median(t0 - 0.5, t0 - 0.05);
    if !before.is_finite() {
        return None;
    }
    s.window(t0 - 0.05, t0 + within)
        .iter()
        .find(|p| sign * (p.1 - before) > thr)
        .map(|p| {
            // Back to where the motion began: one sample before the crossing.
            p.0 - 0.5 * s.dt()
        })
}

/// Finds the protocol's phase and first side from the angle's motion.
fn fit_protocol(s: &Series, p: &Protocol) -> Option<(f64, Side)> {
    let half = p.on_s + p.off_s;
    let end = s.end();
    let dt = s.dt();
    let mut best: Option<(f64, f64, Side)> = None;
    let mut lead = 0.0;
    while lead < end - p.on_s {
        for first in [Side::Left, Side::Right] {
            let mut score = 0.0;
            let mut k = 0;
            let mut side = first;
            loop {
                let t_on = lead + k as f64 * half;
                if t_on + 0.5 > end {
                    break;
                }
                let a = s.median(t_on - 0.3, t_on);
                let b = s.median(t_on + 0.3, t_on + 0.6);
                if a.is_finite() && b.is_finite() {
                    score += side.sign() * (b - a);
                }
                side = side.other();
                k += 1;
            }
            if best.map(|b| score > b.0).unwrap_or(true) {
                best = Some((score, lead, first));
            }
        }
        lead += dt;
    }
    best.filter(|b| b.0 > 0.0).map(|b| (b.1, b.2))
}

/// Segments the run, measures each activation and classifies the run.
/// `flagged` is the fraction of flagged frames.
pub fn analyse(
    s: &Series,
    p: &Protocol,
    log: Option<&VoltageLog>,
    th: &Thresholds,
    flagged: f64,
) -> Cycles {
    let half = p.on_s + p.off_s;
    let noise_thr = 0.15;
    let mut notes = Vec::new();
    let mut phases: Vec<(f64, f64, Side)> = Vec::new();
    let segmentation = match log {
        Some(log) => {
            let (t0, t1) = (log.t[0], *log.t.last().expect("two rows"));
            if t0 > s.t[0] + 0.5 || t1 < s.end() - 0.5 {
                notes.push(format!(
                    "the voltage log covers {t0:.2} to {t1:.2} s but the video {:.2} to {:.2} s",
                    s.t[0],
                    s.end()
                ));
            }
            phases = log.phases();
            // A clock offset: the motion's onsets against the log's edges.
            let mut d: Vec<f64> = phases
                .iter()
                .filter_map(|(on, _, side)| {
                    onset(s, on - 1.0, 2.0, side.sign(), noise_thr).map(|o| o - on)
                })
                .collect();
            let offset = crate::kinematics::median(&mut d);
            let spread = d.iter().map(|x| (x - offset).abs()).fold(0.0, f64::max);
            let mut applied = None;
            if d.len() >= 2 && offset.abs() > 2.0 * s.dt() {
                if spread < 2.0 * s.dt() {
                    notes.push(format!("the voltage log's clock is offset by {offset:+.3} s from the video's motion; applied"));
                    for ph in &mut phases {
                        ph.0 += offset;
                        ph.1 += offset;
                    }
                    applied = Some(offset);
                } else {
                    notes.push(format!("the voltage log's edges and the motion disagree by {offset:+.3} s (not consistent; not applied)"));
                }
            }
            let first = phases.first().map(|p| p.2).unwrap_or(Side::Left);
            Segmentation {
                source: "voltage log".into(),
                leadin_s: phases.first().map(|p| p.0).unwrap_or(f64::NAN),
                first,
                log_offset_s: applied,
                notes: Vec::new(),
            }
        }
        None => match fit_protocol(s, p) {
            Some((lead, first)) => {
                // Refine the phase on the motion onsets.
                let mut d = Vec::new();
                let mut side = first;
                let mut k = 0;
                while lead + k as f64 * half + 0.5 < s.end() {
                    let t_on = lead + k as f64 * half;
                    if let Some(o) = onset(s, t_on - 0.3, 0.8, side.sign(), noise_thr) {
                        d.push(o - t_on);
                    }
                    side = side.other();
                    k += 1;
                }
                let shift = if d.is_empty() {
                    0.0
                } else {
                    crate::kinematics::median(&mut d)
                };
                let lead = lead + shift;
                let mut side = first;
                let mut k = 0;
                while lead + k as f64 * half < s.end() {
                    let t_on = lead + k as f64 * half;
                    phases.push((t_on, t_on + p.on_s, side));
                    side = side.other();
                    k += 1;
                }
                Segmentation {
                    source: "angle and protocol".into(),
                    leadin_s: lead,
                    first,
                    log_offset_s: None,
                    notes: Vec::new(),
                }
            }
            None => {
                notes.push("no motion matching the protocol was found".into());
                Segmentation {
                    source: "none".into(),
                    leadin_s: f64::NAN,
                    first: Side::Left,
                    log_offset_s: None,
                    notes: Vec::new(),
                }
            }
        },
    };
    // Measure each complete activation (its on-phase inside the video).
    let mut acts = Vec::new();
    for (k, &(t_on, t_off, side)) in phases.iter().enumerate() {
        if t_on < s.t[0] + 0.5 || t_off > s.end() {
            continue;
        }
        let next = phases
            .get(k + 1)
            .map(|p| p.0)
            .unwrap_or(t_off + p.off_s)
            .min(s.end());
        let sign = side.sign();
        let before = s.median(t_on - 0.5, t_on);
        let on: Vec<(f64, f64)> = s.window(t_on, t_off);
        let Some(&(t_peak, peak)) = on
            .iter()
            .max_by(|a, b| (sign * a.1).total_cmp(&(sign * b.1)))
        else {
            continue;
        };
        let plateau = s.median(t_off - 0.5, t_off);
        let held = if next - t_off >= 1.0 {
            s.median(next - 1.0, next)
        } else {
            f64::NAN
        };
        let swing = plateau - before;
        let at = |f: f64| on.iter().find(|q| (q.1 - before) / swing >= f).map(|q| q.0);
        let rise = match (at(0.1), at(0.9)) {
            (Some(a), Some(b)) => b - a,
            _ => f64::NAN,
        };
        let settle = on
            .iter()
            .rposition(|q| (q.1 - plateau).abs() > 0.02 * swing.abs())
            .map(|i| on.get(i + 1).map(|q| q.0).unwrap_or(t_off) - t_on)
            .unwrap_or(0.0);
        acts.push(Activation {
            index: acts.len(),
            side,
            t_on,
            t_off,
            angle_before_deg: before,
            peak_deg: peak,
            t_peak,
            plateau_deg: plateau,
            held_deg: held,
            rise_s: rise,
            overshoot: (peak - plateau) / swing,
            settling_s: settle,
            retained: sign * held,
        });
    }
    // Retained: the held angle on the pushed side over the run's typical
    // deflection (the median plateau magnitude).
    let mut mags: Vec<f64> = acts.iter().map(|a| a.plateau_deg.abs()).collect();
    let scale = crate::kinematics::median(&mut mags);
    for a in &mut acts {
        a.retained /= scale;
    }
    let (class, margin, reason) = classify(&acts, th, flagged);
    let mut segmentation = segmentation;
    segmentation.notes = notes;
    Cycles {
        segmentation,
        activations: acts,
        class,
        margin,
        reason,
    }
}

/// The rule (README, "Classification").
fn classify(acts: &[Activation], th: &Thresholds, flagged: f64) -> (String, f64, String) {
    let unclear = |why: String| ("unclear".to_string(), f64::NAN, why);
    if flagged > th.max_flagged {
        return unclear(format!(
            "{:.0} % of the frames are flagged",
            100.0 * flagged
        ));
    }
    let r: Vec<(Side, f64)> = acts
        .iter()
        .filter(|a| a.retained.is_finite())
        .map(|a| (a.side, a.retained))
        .collect();
    if r.len() < 2 || !r.iter().any(|x| x.0 == Side::Left) || !r.iter().any(|x| x.0 == Side::Right)
    {
        return unclear(format!(
            "{} complete activation(s); both sides are needed",
            r.len()
        ));
    }
    let min = r.iter().map(|x| x.1).fold(f64::MAX, f64::min);
    let max = r.iter().map(|x| x.1).fold(f64::MIN, f64::max);
    if min < -th.latched_below {
        return (
            Stability::Latched.as_str().into(),
            -th.latched_below - min,
            format!("an activation left it on the other side (retained {min:.2})"),
        );
    }
    if max < th.returns_below {
        return (
            Stability::Monostable.as_str().into(),
            th.returns_below - max,
            format!("every activation returned to rest (retained at most {max:.2})"),
        );
    }
    if min > th.stays_above {
        return (
            Stability::Bistable.as_str().into(),
            min - th.stays_above,
            format!("every activation stayed where it was pushed (retained at least {min:.2})"),
        );
    }
    unclear(format!(
        "activations disagree (retained {min:.2} to {max:.2})"
    ))
}

impl Cycles {
    /// The per-activation table.
    pub fn table(&self) -> polars::prelude::DataFrame {
        use polars::prelude::*;
        let a = &self.activations;
        let f = |g: &dyn Fn(&Activation) -> f64| a.iter().map(g).collect::<Vec<f64>>();
        df!(
            "index" => a.iter().map(|x| x.index as u32).collect::<Vec<_>>(),
            "side" => a.iter().map(|x| x.side.as_str()).collect::<Vec<_>>(),
            "t_on" => f(&|x| x.t_on),
            "t_off" => f(&|x| x.t_off),
            "angle_before_deg" => f(&|x| x.angle_before_deg),
            "peak_deg" => f(&|x| x.peak_deg),
            "t_peak" => f(&|x| x.t_peak),
            "plateau_deg" => f(&|x| x.plateau_deg),
            "held_deg" => f(&|x| x.held_deg),
            "rise_s" => f(&|x| x.rise_s),
            "overshoot" => f(&|x| x.overshoot),
            "settling_s" => f(&|x| x.settling_s),
            "retained" => f(&|x| x.retained),
        )
        .expect("columns of equal length")
    }

    /// Per side: (max |plateau|, mean, std) of the plateau on the pushed
    /// side, and the mean held angle.
    pub fn side_stats(&self, side: Side) -> (f64, f64, f64, f64) {
        let v: Vec<&Activation> = self.activations.iter().filter(|a| a.side == side).collect();
        if v.is_empty() {
            return (f64::NAN, f64::NAN, f64::NAN, f64::NAN);
        }
        let p: Vec<f64> = v.iter().map(|a| a.plateau_deg).collect();
        let n = p.len() as f64;
        let mean = p.iter().sum::<f64>() / n;
        let sd = (p.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0).max(1.0)).sqrt();
        let max = p
            .iter()
            .fold(0.0f64, |m, x| if x.abs() > m.abs() { *x } else { m });
        let held: Vec<f64> = v
            .iter()
            .map(|a| a.held_deg)
            .filter(|h| h.is_finite())
            .collect();
        let held_mean = if held.is_empty() {
            f64::NAN
        } else {
            held.iter().sum::<f64>() / held.len() as f64
        };
        (max, mean, sd, held_mean)
    }
}
