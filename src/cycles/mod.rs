//! Actuation cycles and stability: segments a run's angle series into its
//! activations (from the amplifier's voltage log, or from the angle's own
//! motion and the known protocol), checks that the segmentation explains
//! the motion, measures each activation, and classifies the run as
//! mono-stable, bi-stable or latched, or `unclear` with the reason when the
//! data cannot support a class.

mod arrow;
mod segment;
mod voltage;

pub use voltage::VoltageLog;

use crate::error::{Error, Result};
use crate::protocol::{Phase, Protocol, Side, Stability};
use serde::{Deserialize, Serialize};

/// Classification thresholds on the retained fraction r of each activation
/// (its held angle on the pushed side over the run's median plateau
/// magnitude), and the checks a segmentation must pass.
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
    /// The share of the motion the phases must explain the way they say
    /// (coherence, -1 to 1).
    pub min_coherence: f64,
    /// The phase must explain the motion this much better than its shift
    /// onto the off-edges with the sides swapped (contrast, -1 to 1).
    pub min_contrast: f64,
}

impl Default for Thresholds {
    fn default() -> Self {
        Thresholds {
            returns_below: 0.2,
            stays_above: 0.2,
            latched_below: 0.25,
            max_flagged: 0.2,
            min_coherence: 0.8,
            min_contrast: 0.25,
        }
    }
}

impl Thresholds {
    /// Checks that the thresholds are numbers in range and do not
    /// contradict each other.
    pub fn validate(&self) -> Result<()> {
        let unit = |name: &str, v: f64| {
            if v.is_finite() && v > 0.0 && v < 1.0 {
                Ok(())
            } else {
                Err(Error::invalid(
                    name,
                    format!("must be a number between 0 and 1 (exclusive), not {v}"),
                ))
            }
        };
        unit("returns_below", self.returns_below)?;
        unit("stays_above", self.stays_above)?;
        unit("latched_below", self.latched_below)?;
        unit("max_flagged", self.max_flagged)?;
        unit("min_coherence", self.min_coherence)?;
        unit("min_contrast", self.min_contrast)?;
        if self.returns_below > self.stays_above {
            return Err(Error::invalid(
                "the thresholds",
                format!(
                    "returns_below ({}) is above stays_above ({}): an activation could be both returned and stayed",
                    self.returns_below, self.stays_above
                ),
            ));
        }
        Ok(())
    }
}

/// One activation.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Activation {
    pub index: usize,
    pub side: Side,
    pub t_on_s: f64,
    pub t_off_s: f64,
    /// Median angle over the half second before t_on.
    pub angle_before_deg: f64,
    /// Extreme angle in the pushed direction while on (a parabola through
    /// the extreme sample and its neighbours), and its time.
    pub peak_deg: f64,
    pub t_peak_s: f64,
    /// The settled on-level: median angle over the last half second on.
    pub plateau_deg: f64,
    /// The measurement's standard deviations of the peak (the per-frame sd
    /// at the peak's frame) and of the plateau (the median per-frame sd
    /// over its window, not divided by the frames: at rest they repeat the
    /// same error); NaN until `attach_sd`.
    pub peak_sd_deg: f64,
    pub plateau_sd_deg: f64,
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

/// How the on-phases were found, and how well they explain the motion.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Segmentation {
    /// "voltage log", "angle and protocol", or "none".
    pub source: String,
    /// The protocol's timing used (the motion-only fit's, or the one the
    /// log's edges are checked against).
    pub protocol: Protocol,
    /// Time of the first on-edge inside the video (s).
    #[serde(deserialize_with = "crate::io::nan_if_null")]
    pub leadin_s: f64,
    /// The side of that activation.
    pub first: Option<Side>,
    /// Offset applied to the voltage log's clock (s), if any.
    pub log_offset_s: Option<f64>,
    /// Every on-phase that overlaps the video, measured or not (one cut by
    /// the video's start or end is not).
    pub phases: Vec<Phase>,
    /// The angle's frame-to-frame noise (robust standard deviation, deg).
    #[serde(deserialize_with = "crate::io::nan_if_null")]
    pub noise_deg: f64,
    /// How much of the motion the phases explain the way they say, from -1
    /// to 1: (motion the right way - motion the wrong way or late) / all
    /// motion, segment by segment (docs/cycles.md, "Classification").
    #[serde(deserialize_with = "crate::io::nan_if_null")]
    pub coherence: f64,
    /// How much better the phases explain the motion than the phases
    /// shifted onto the off-edges with the sides swapped, from -1 to 1: 1
    /// when every on- and off-phase moves the angle the way it should and
    /// the shifted phases explain none of it, 0 when no better than them
    /// (docs/cycles.md, "Classification").
    #[serde(deserialize_with = "crate::io::nan_if_null")]
    pub contrast: f64,
    pub notes: Vec<String>,
}

/// A run's cycles and class.
#[derive(Debug, Clone, Serialize)]
pub struct Cycles {
    pub segmentation: Segmentation,
    pub activations: Vec<Activation>,
    pub class: Stability,
    /// How far the deciding activation is from its threshold, as a
    /// fraction of the way to the ideal case, 0 to 1 (docs/cycles.md); NaN when
    /// unclear.
    pub margin: f64,
    pub reason: String,
}

/// The angle series: time, angle (NaN where flagged).
#[derive(Clone, Copy)]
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

    /// The part of the series the voltage log covers (all of it when the
    /// log covers the video to within half a second at either end; else a
    /// note says what is left out: the motion outside the log has no edges
    /// to be measured by, and is not judged against the log).
    fn covered_by(&self, log: &VoltageLog, notes: &mut Vec<String>) -> Series<'_> {
        let (t0, t1) = (log.t[0], log.t[log.t.len() - 1]);
        let (from, to) = (self.t.first().copied(), self.t.last().copied());
        let (Some(from), Some(to)) = (from, to) else {
            return *self;
        };
        if t0 <= from + 0.5 && t1 >= to - 0.5 {
            return *self;
        }
        notes.push(format!(
            "the voltage log covers {t0:.2} to {t1:.2} s but the video {from:.2} to {to:.2} s: \
             only the motion from {:.2} to {:.2} s is segmented and measured",
            t0.max(from),
            t1.min(to)
        ));
        let (i, j) = (self.index(t0), self.t.partition_point(|x| *x <= t1));
        let j = j.max(i);
        Series {
            t: &self.t[i..j],
            alpha: &self.alpha[i..j],
        }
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

    /// The frame-to-frame noise: a robust standard deviation of the
    /// differences of consecutive valid samples, over the square root of 2
    /// (motion is rare enough not to move the median).
    fn noise(&self) -> f64 {
        let mut d: Vec<f64> = self
            .alpha
            .windows(2)
            .filter(|w| w[0].is_finite() && w[1].is_finite())
            .map(|w| w[1] - w[0])
            .collect();
        let m = crate::kinematics::median(&mut d);
        let mut dev: Vec<f64> = d.iter().map(|x| (x - m).abs()).collect();
        1.4826 * crate::kinematics::median(&mut dev) / std::f64::consts::SQRT_2
    }
}

/// The cycles of an angle series under the standard protocol and
/// thresholds, without a voltage log (`flagged`: the fraction of frames
/// flagged).
pub fn analyse_standard(t: &[f64], alpha: &[f64], flagged: f64) -> Cycles {
    analyse(
        &Series { t, alpha },
        &Protocol::default(),
        None,
        &Thresholds::default(),
        flagged,
    )
}

/// Segments the run, checks the segmentation against the motion, measures
/// each activation and classifies the run. `flagged` is the fraction of
/// flagged frames.
pub fn analyse(
    s: &Series,
    p: &Protocol,
    log: Option<&VoltageLog>,
    th: &Thresholds,
    flagged: f64,
) -> Cycles {
    let mut notes = Vec::new();
    let covered;
    let s = match log {
        Some(log) => {
            covered = s.covered_by(log, &mut notes);
            &covered
        }
        None => s,
    };
    let noise = s.noise();
    let noise = if noise.is_finite() { noise } else { 0.0 };
    // What "more than the noise" means for a level (a median of many
    // frames) and for one sample's departure from a level.
    let tol = (6.0 * noise).max(0.1);
    let onset_thr = (5.0 * noise).max(0.15);
    let mut suspect = None;
    let (source, phases, log_offset_s) =
        find_phases(s, p, log, onset_thr, &mut notes, &mut suspect);
    let t0 = s.t.first().copied().unwrap_or(0.0);
    let first = phases.iter().find(|x| x.t_on > t0);
    if let Some(ph) = phases.first().filter(|x| x.t_on <= t0) {
        notes.push(format!(
            "the video starts inside a {} activation (on since {:.2} s); it is not measured",
            ph.side.as_str(),
            ph.t_on
        ));
    }
    let w = segment::level_window(&phases, p);
    let coherence = segment::coherence(s, &phases, w);
    let contrast = segment::contrast(s, &phases, w, coherence);
    let acts = measure(s, &phases, p);
    let backwards = arrow::backwards(s, &acts, noise);
    let inconsistent = check(&acts, backwards.as_deref(), coherence, contrast, tol, th).map(|why| {
        // A log's phases that explain the motion the other way round.
        if source == "voltage log" && coherence < -th.min_coherence && backwards.is_none() {
            format!(
                "the motion goes the other way from the voltage log's rolls (coherence {coherence:.2}): \
                 the video is mirrored or plays backwards, or the log's left and right columns are swapped"
            )
        } else {
            why
        }
    });
    let (class, margin, reason) = match suspect.or(inconsistent) {
        Some(why) if !acts.is_empty() => (Stability::Unclear, f64::NAN, why),
        _ => classify(&acts, th, flagged),
    };
    Cycles {
        segmentation: Segmentation {
            source: source.into(),
            protocol: *p,
            leadin_s: first.map(|x| x.t_on).unwrap_or(f64::NAN),
            first: first.map(|x| x.side),
            log_offset_s,
            phases: phases
                .iter()
                .filter(|x| x.t_off > t0 && x.t_on < s.end())
                .copied()
                .collect(),
            noise_deg: noise,
            coherence,
            contrast,
            notes,
        },
        activations: acts,
        class,
        margin,
        reason,
    }
}

/// The on-phases, from the log or fitted to the motion under the protocol,
/// and their source: "voltage log", "angle and protocol" or "none"; the
/// log's clock offset when one was applied.
fn find_phases(
    s: &Series,
    p: &Protocol,
    log: Option<&VoltageLog>,
    onset_thr: f64,
    notes: &mut Vec<String>,
    suspect: &mut Option<String>,
) -> (&'static str, Vec<Phase>, Option<f64>) {
    if s.t.len() < 2 {
        return ("none", Vec::new(), None);
    }
    if let Some(log) = log {
        let (ph, off) = segment::from_log(s, log, onset_thr, notes, suspect);
        return ("voltage log", ph, off);
    }
    match segment::fit_protocol(s, p, onset_thr, notes) {
        Some(ph) => ("angle and protocol", ph, None),
        None => {
            notes.push("no motion matching the protocol was found".into());
            ("none", Vec::new(), None)
        }
    }
}

/// An activation is measured when the video holds at least this much
/// before it (its angle before is the median of up to half a second).
pub const MIN_BEFORE_S: f64 = 0.1;

/// Measures each complete activation (its on-phase inside the video, with
/// at least `MIN_BEFORE_S` before it).
fn measure(s: &Series, phases: &[Phase], p: &Protocol) -> Vec<Activation> {
    let mut acts = Vec::new();
    for (k, ph) in phases.iter().enumerate() {
        let (t_on, t_off, side) = (ph.t_on, ph.t_off, ph.side);
        if t_on < s.t[0] + MIN_BEFORE_S || t_off > s.end() {
            continue;
        }
        let next = phases
            .get(k + 1)
            .map(|n| n.t_on)
            .unwrap_or(t_off + p.off_s)
            .min(s.end());
        let sign = side.sign();
        let before = s.median(t_on - 0.5, t_on);
        if !before.is_finite() {
            continue;
        }
        let on: Vec<(f64, f64)> = s.window(t_on, t_off);
        let Some((t_peak, peak)) = extreme(&on, sign, s.dt()) else {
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
            t_on_s: t_on,
            t_off_s: t_off,
            angle_before_deg: before,
            peak_deg: peak,
            t_peak_s: t_peak,
            plateau_deg: plateau,
            peak_sd_deg: f64::NAN,
            plateau_sd_deg: f64::NAN,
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
    acts
}

/// The extreme angle towards `sign` while on, and its time: the samples
/// smoothed by a local quadratic over 0.07 s either side (at least one
/// sample; Savitzky-Golay), the extreme of the smoothed values, and the
/// vertex of the parabola through it and its two neighbours when that lies
/// between them. Smoothing first keeps the noisiest sample from being
/// picked as the peak; over 0.07 s a damped peak is a parabola closely
/// enough that the smoothing does not flatten it (docs/cycles.md).
fn extreme(on: &[(f64, f64)], sign: f64, dt: f64) -> Option<(f64, f64)> {
    let n = ((0.07 / dt).round() as usize).max(1);
    let smooth: Vec<f64> = (0..on.len())
        .map(|j| {
            let pts = &on[j.saturating_sub(n)..(j + n + 1).min(on.len())];
            quadratic(pts, on[j].0).map(|c| c[0]).unwrap_or(on[j].1)
        })
        .collect();
    let i = (0..on.len()).max_by(|&a, &b| (sign * smooth[a]).total_cmp(&(sign * smooth[b])))?;
    let raw = (on[i].0, smooth[i]);
    if i == 0 || i + 1 == on.len() {
        return Some(raw);
    }
    let three: Vec<(f64, f64)> = (i - 1..=i + 1).map(|k| (on[k].0, smooth[k])).collect();
    let Some(c) = quadratic(&three, raw.0) else {
        return Some(raw);
    };
    if sign * c[2] < 0.0 {
        let xv = -c[1] / (2.0 * c[2]);
        if xv >= three[0].0 - raw.0 && xv <= three[2].0 - raw.0 {
            return Some((raw.0 + xv, c[0] + c[1] * xv + c[2] * xv * xv));
        }
    }
    Some(raw)
}

/// Least-squares y = c0 + c1 x + c2 x^2 with x = t - `at`; None under three
/// points or when singular.
fn quadratic(pts: &[(f64, f64)], at: f64) -> Option<nalgebra::Vector3<f64>> {
    if pts.len() < 3 {
        return None;
    }
    let mut m = nalgebra::Matrix3::<f64>::zeros();
    let mut v = nalgebra::Vector3::<f64>::zeros();
    for &(t, y) in pts {
        let x = t - at;
        let row = nalgebra::Vector3::new(1.0, x, x * x);
        m += row * row.transpose();
        v += row * y;
    }
    m.lu().solve(&v)
}

/// The checks a segmentation must pass before any class is given (docs/cycles.md,
/// "Consistency before any class"): no activation moves the angle away from its pushed
/// side by more than `tol`, the angle follows the protocol at all, its
/// time runs forwards (`backwards`: why not, from `arrow`), the phases
/// explain most of the motion the way they say, and clearly better than
/// their shifted twin.
/// Returns why it fails.
fn check(
    acts: &[Activation],
    backwards: Option<&str>,
    coherence: f64,
    contrast: f64,
    tol: f64,
    th: &Thresholds,
) -> Option<String> {
    for a in acts {
        let away = -a.side.sign() * (a.plateau_deg - a.angle_before_deg);
        if away > tol {
            return Some(format!(
                "inconsistent segmentation: activation {} ({} roll at {:.2} s) moved the angle {away:.2} deg away from its pushed side",
                a.index,
                a.side.as_str(),
                a.t_on_s
            ));
        }
    }
    let largest = acts
        .iter()
        .map(|a| (a.plateau_deg - a.angle_before_deg).abs())
        .fold(0.0, f64::max);
    if largest < 10.0 * tol {
        return Some(format!(
            "the angle does not follow the protocol: no activation moved it more than {largest:.2} deg (noise level {tol:.2} deg)"
        ));
    }
    if let Some(why) = backwards {
        return Some(why.to_string());
    }
    if coherence.is_nan() || coherence < th.min_coherence {
        return Some(format!(
            "inconsistent segmentation: the on- and off-phases explain only part of the motion the way they should (coherence {coherence:.2}, {:.2} needed)",
            th.min_coherence
        ));
    }
    if contrast.is_nan() || contrast < th.min_contrast {
        return Some(format!(
            "inconsistent segmentation: the on-phases explain the motion no better than the same phases moved onto the off-edges with the sides swapped (contrast {contrast:.2}, {:.2} needed)",
            th.min_contrast
        ));
    }
    None
}

/// The rule (docs/cycles.md, "Classification"). The margin is how far the deciding
/// retained fraction lies past its threshold, as a fraction of the way
/// from the threshold to the ideal case (0 back at rest, 1 held whole, -1
/// held whole on the other side), clamped to [0, 1].
fn classify(acts: &[Activation], th: &Thresholds, flagged: f64) -> (Stability, f64, String) {
    let unclear = |why: String| (Stability::Unclear, f64::NAN, why);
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
            "{} complete activation(s) with a held angle; both sides are needed",
            r.len()
        ));
    }
    let min = r.iter().map(|x| x.1).fold(f64::MAX, f64::min);
    let max = r.iter().map(|x| x.1).fold(f64::MIN, f64::max);
    let unit = |x: f64| x.clamp(0.0, 1.0);
    if min < -th.latched_below {
        return (
            Stability::Latched,
            unit((-th.latched_below - min) / (1.0 - th.latched_below)),
            format!("an activation left it on the other side (retained {min:.2})"),
        );
    }
    if max < th.returns_below {
        return (
            Stability::Monostable,
            unit((th.returns_below - max) / th.returns_below),
            format!("every activation returned to rest (retained at most {max:.2})"),
        );
    }
    if min > th.stays_above {
        return (
            Stability::Bistable,
            unit((min - th.stays_above) / (1.0 - th.stays_above)),
            format!("every activation stayed where it was pushed (retained at least {min:.2})"),
        );
    }
    unclear(format!(
        "activations disagree (retained {min:.2} to {max:.2})"
    ))
}

impl Cycles {
    /// Makes the run `unclear` for a reason found outside the angle series
    /// (the camera moved since its calibration); the activations stay
    /// measured.
    pub fn set_unclear(&mut self, why: String) {
        self.class = Stability::Unclear;
        self.margin = f64::NAN;
        self.reason = why;
    }

    /// The per-activation table.
    pub fn table(&self) -> polars::prelude::DataFrame {
        use polars::prelude::*;
        let a = &self.activations;
        let f = |g: &dyn Fn(&Activation) -> f64| a.iter().map(g).collect::<Vec<f64>>();
        df!(
            "index" => a.iter().map(|x| x.index as u32).collect::<Vec<_>>(),
            "side" => a.iter().map(|x| x.side.as_str()).collect::<Vec<_>>(),
            "t_on_s" => f(&|x| x.t_on_s),
            "t_off_s" => f(&|x| x.t_off_s),
            "angle_before_deg" => f(&|x| x.angle_before_deg),
            "peak_deg" => f(&|x| x.peak_deg),
            "t_peak_s" => f(&|x| x.t_peak_s),
            "plateau_deg" => f(&|x| x.plateau_deg),
            "peak_sd_deg" => f(&|x| x.peak_sd_deg),
            "plateau_sd_deg" => f(&|x| x.plateau_sd_deg),
            "held_deg" => f(&|x| x.held_deg),
            "rise_s" => f(&|x| x.rise_s),
            "overshoot" => f(&|x| x.overshoot),
            "settling_s" => f(&|x| x.settling_s),
            "retained" => f(&|x| x.retained),
        )
        .expect("columns of equal length")
    }

    /// Each activation's peak and plateau measurement sd from the per-frame
    /// sd `sd` at times `t` (the series `analyse` was given).
    pub fn attach_sd(&mut self, t: &[f64], sd: &[f64]) {
        let window = |a: f64, b: f64| -> Vec<f64> {
            t.iter()
                .zip(sd)
                .filter(|(t, s)| **t >= a && **t <= b && s.is_finite())
                .map(|p| *p.1)
                .collect()
        };
        for a in &mut self.activations {
            a.plateau_sd_deg = crate::kinematics::median(&mut window(a.t_off_s - 0.5, a.t_off_s));
            a.peak_sd_deg = t
                .iter()
                .zip(sd)
                .filter(|p| p.1.is_finite())
                .min_by(|x, y| {
                    (x.0 - a.t_peak_s)
                        .abs()
                        .total_cmp(&(y.0 - a.t_peak_s).abs())
                })
                .map(|p| *p.1)
                .unwrap_or(f64::NAN);
        }
    }

    /// One side's figures over its activations.
    pub fn side_stats(&self, side: Side) -> SideStats {
        let v: Vec<&Activation> = self.activations.iter().filter(|a| a.side == side).collect();
        let mean = |x: &[f64]| {
            if x.is_empty() {
                f64::NAN
            } else {
                x.iter().sum::<f64>() / x.len() as f64
            }
        };
        let plateaus: Vec<f64> = v.iter().map(|a| a.plateau_deg).collect();
        let plateau = mean(&plateaus);
        let sd = if plateaus.len() < 2 {
            f64::NAN
        } else {
            (plateaus.iter().map(|x| (x - plateau).powi(2)).sum::<f64>()
                / (plateaus.len() - 1) as f64)
                .sqrt()
        };
        let held: Vec<f64> = v
            .iter()
            .map(|a| a.held_deg)
            .filter(|h| h.is_finite())
            .collect();
        let meas: Vec<f64> = v.iter().map(|a| a.plateau_sd_deg).collect();
        SideStats {
            plateau_meas_sd_deg: mean(&meas),
            peak_deg: v
                .iter()
                .map(|a| a.peak_deg)
                .max_by(|a, b| (side.sign() * a).total_cmp(&(side.sign() * b)))
                .unwrap_or(f64::NAN),
            plateau_deg: plateau,
            plateau_sd_deg: sd,
            held_deg: mean(&held),
        }
    }
}

/// One side's figures over its activations (degrees, the rig's sign).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SideStats {
    /// The extreme angle on the pushed side while on, over all of them.
    pub peak_deg: f64,
    /// Mean and standard deviation of the plateaus (NaN under two).
    pub plateau_deg: f64,
    pub plateau_sd_deg: f64,
    /// The plateaus' mean measurement sd (`Activation::plateau_sd_deg`).
    pub plateau_meas_sd_deg: f64,
    /// Mean held angle.
    pub held_deg: f64,
}

impl SideStats {
    /// A side with no activation measured: every figure NaN.
    pub fn unmeasured() -> SideStats {
        SideStats {
            peak_deg: f64::NAN,
            plateau_deg: f64::NAN,
            plateau_sd_deg: f64::NAN,
            plateau_meas_sd_deg: f64::NAN,
            held_deg: f64::NAN,
        }
    }

    /// The uncertainty of one activation's plateau on this side: the
    /// activations' spread and their measurement sd combined, or
    /// whichever is known (NaN when neither is).
    pub fn plateau_uncertainty_deg(&self) -> f64 {
        let (spread, meas) = (self.plateau_sd_deg, self.plateau_meas_sd_deg);
        match (spread.is_finite(), meas.is_finite()) {
            (true, true) => spread.hypot(meas),
            (true, false) => spread,
            (false, _) => meas,
        }
    }
}
