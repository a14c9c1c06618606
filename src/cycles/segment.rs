//! Where the on-phases are: read from the voltage log or fitted to the
//! angle's own motion, and scored against the motion either way.
//!
//! The score of a phase list is the signed motion of its segments: over an
//! on-phase the angle must end further towards the pushed side than it
//! began, over the off-phase after it further away from that side (back to
//! rest, or relaxing onto the held state). Each segment's motion is the
//! level at its end (median of its last `w` seconds) minus the level at its
//! start. A phase shifted onto the off-edges with the sides swapped scores
//! the off-phases' relaxation minus the activations' motion: at most zero,
//! whatever the class, the lead-in or the protocol. A short-window term
//! (the motion just after each edge) sharpens the fit's timing.

use super::{Series, VoltageLog};
use crate::protocol::{Phase, Protocol, Schedule, Side};

/// The two parts of a phase list's score (degrees).
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct Score {
    /// Signed motion from each segment's start to its end.
    pub ends: f64,
    /// Signed motion just after each edge.
    pub starts: f64,
    /// Unsigned motion from each segment's start to its end.
    pub motion: f64,
}

/// The level window: half a second, less for short segments.
pub(super) fn level_window(phases: &[Phase], p: &Protocol) -> f64 {
    let mut shortest = p.on_s.min(p.off_s);
    for (k, ph) in phases.iter().enumerate() {
        shortest = shortest.min(ph.t_off - ph.t_on);
        if let Some(next) = phases.get(k + 1) {
            shortest = shortest.min(next.t_on - ph.t_off);
        }
    }
    (0.45 * shortest).clamp(2.0 / 30.0, 0.5)
}

/// Scores a phase list against the angle (see the module's doc). Each
/// segment is split in halves: the first half's motion counts with its
/// sign, the second half's against the score whichever way it goes (a
/// right phase's motion starts at its edges; a wrong one's falls inside
/// its segments).
pub(super) fn score(s: &Series, phases: &[Phase], w: f64) -> Score {
    let (t0, t1) = (s.t.first().copied().unwrap_or(0.0), s.end());
    let q = (0.5 * w).min(0.25);
    let mut sc = Score::default();
    for (k, ph) in phases.iter().enumerate() {
        let next = phases.get(k + 1).map(|n| n.t_on).unwrap_or(t1);
        let sign = ph.side.sign();
        for (a, b, sg) in [(ph.t_on, ph.t_off, sign), (ph.t_off, next, -sign)] {
            if a - w < t0 || b > t1 || b - a < 2.0 * w {
                continue;
            }
            let mid = 0.5 * (a + b);
            let before = s.median(a - w, a);
            let middle = s.median(mid - w, mid);
            let end = s.median(b - w, b);
            let early = s.median(a + q, a + 2.0 * q);
            if before.is_finite() && middle.is_finite() && end.is_finite() {
                sc.ends += sg * (middle - before) - (end - middle).abs();
                sc.motion += (middle - before).abs() + (end - middle).abs();
            }
            if before.is_finite() && early.is_finite() {
                sc.starts += sg * (early - before);
            }
        }
    }
    sc
}

/// The phase list shifted onto the off-edges with the sides swapped: the
/// reading of the same motion that a wrong phase would give.
pub(super) fn shifted(phases: &[Phase]) -> Vec<Phase> {
    phases
        .iter()
        .map(|p| Phase {
            t_on: p.t_off,
            t_off: p.t_off + (p.t_off - p.t_on),
            side: p.side.other(),
        })
        .collect()
}

/// How coherently a phase list explains the motion: its segment-end score
/// over the motion it sees (the sum of each segment's |end - start|), in
/// [-1, 1]: 1 when every segment moves the way the phases say, 0 when as
/// much goes one way as the other. NaN without motion.
pub(super) fn coherence(s: &Series, phases: &[Phase], w: f64) -> f64 {
    let sc = score(s, phases, w);
    if sc.motion < 1e-9 {
        f64::NAN
    } else {
        sc.ends / sc.motion
    }
}

/// How much better a phase list explains the motion than its shifted twin
/// (on at its off-edges, sides swapped): its `coherence` minus the twin's
/// (the twin's counted only when positive), in [-1, 1]. The true phases
/// of a mono-stable or bi-stable design score about 1; of a latched one,
/// whose relaxation after the held side's pull-back the twin also
/// explains, 0.4 or more; a phase no better than its twin about 0.
pub(super) fn contrast(s: &Series, phases: &[Phase], w: f64, coherence_of_phases: f64) -> f64 {
    coherence_of_phases - coherence(s, &shifted(phases), w).max(0.0)
}

/// Where the angle starts to leave its level before `t0` towards `sign`,
/// within `within` s: the first sample past `thr` degrees that the next
/// valid sample confirms, then back to where the motion began. A pushed
/// plate starts from rest, so its departure grows as the square of the
/// time since the edge: the start is the `te` whose k (t - te)^2 (zero
/// before te) fits the departures of the samples from four before the
/// crossing to the last under ten times `thr` and under 30 % of the swing
/// (at least the crossing and the next), least squares, searched over the
/// four samples before the crossing.
pub(super) fn onset(s: &Series, t0: f64, within: f64, sign: f64, thr: f64) -> Option<f64> {
    let before = s.median(t0 - 0.5, t0 - 0.05);
    if !before.is_finite() {
        return None;
    }
    let win = s.window(t0 - 0.05, t0 + within);
    let dep = |p: &(f64, f64)| sign * (p.1 - before);
    let i =
        (0..win.len().saturating_sub(1)).find(|&i| dep(&win[i]) > thr && dep(&win[i + 1]) > thr)?;
    let dt = s.dt();
    let cross = win[i].0;
    // The quadratic start holds for the first part of the swing only.
    let swing = sign * (s.median(cross + 0.3, cross + 0.6) - before);
    let upto = (10.0 * thr).min(0.3 * swing);
    // A swing more than half done one frame after it is first seen (a
    // snap at 12 fps) has no quadratic start to fit: its onset is not
    // timed.
    if win.get(i + 1).is_some_and(|p| dep(p) > 0.5 * swing) {
        return None;
    }
    let mut pts: Vec<(f64, f64)> = s
        .window(cross - 4.5 * dt, cross)
        .iter()
        .map(|p| (p.0, dep(p)))
        .collect();
    pts.extend(
        win[i..]
            .iter()
            .enumerate()
            .take_while(|(j, p)| *j < 2 || dep(p) < upto)
            .take(6)
            .map(|(_, p)| (p.0, dep(p))),
    );
    let sse = |te: f64| {
        let u: Vec<f64> = pts.iter().map(|p| (p.0 - te).max(0.0).powi(2)).collect();
        let uu: f64 = u.iter().map(|x| x * x).sum();
        let k = if uu > 0.0 {
            pts.iter().zip(&u).map(|(p, x)| p.1 * x).sum::<f64>() / uu
        } else {
            0.0
        };
        pts.iter()
            .zip(&u)
            .map(|(p, x)| (p.1 - k * x).powi(2))
            .sum::<f64>()
    };
    let steps = 80;
    (0..=steps)
        .map(|j| cross - 4.0 * dt * (1.0 - j as f64 / steps as f64))
        .min_by(|a, b| sse(*a).total_cmp(&sse(*b)))
}

/// The most a voltage log's clock may be off the video's and still be
/// taken as this run's log (s): the amplifier and the camera start within
/// a fraction of a second of each other.
pub const MAX_LOG_OFFSET_S: f64 = 0.5;

/// The on-phases from the voltage log, with its clock offset against the
/// video's motion measured and, when every edge agrees, applied; an offset
/// past `MAX_LOG_OFFSET_S` is not applied and makes `suspect` say why the
/// run is unclear.
pub(super) fn from_log(
    s: &Series,
    log: &VoltageLog,
    thr: f64,
    notes: &mut Vec<String>,
    suspect: &mut Option<String>,
) -> (Vec<Phase>, Option<f64>) {
    let mut phases = log.phases();
    let mut d: Vec<f64> = phases
        .iter()
        .filter_map(|p| onset(s, p.t_on - 1.0, 2.0, p.side.sign(), thr).map(|o| o - p.t_on))
        .collect();
    let offset = crate::kinematics::median(&mut d);
    let spread = d.iter().map(|x| (x - offset).abs()).fold(0.0, f64::max);
    let mut applied = None;
    if d.len() >= 2 && offset.abs() > MAX_LOG_OFFSET_S && spread < 2.0 * s.dt() {
        *suspect = Some(format!(
            "the voltage log's edges lead the motion by {offset:+.3} s, more than the {MAX_LOG_OFFSET_S} s a log recorded with this video can be off (another run's log?)"
        ));
    } else if d.len() >= 2 && offset.abs() > 2.0 * s.dt() {
        if spread < 2.0 * s.dt() {
            notes.push(format!(
                "the voltage log's clock is offset by {offset:+.3} s from the video's motion; applied"
            ));
            for ph in &mut phases {
                ph.t_on += offset;
                ph.t_off += offset;
            }
            applied = Some(offset);
        } else {
            notes.push(format!(
                "the voltage log's edges and the motion disagree by {offset:+.3} s (not consistent; not applied)"
            ));
        }
    }
    (phases, applied)
}

/// The on-edges' line `t_on = a + k h` from the motion's onsets `pts`
/// (activation k, onset time): the phase from their median shift off the
/// nominal edges (first at `t_on0`, every `half`), and the period from a
/// line through the inliers only when it differs from the protocol's
/// clearly and by at most 1 % (a camera clock a little off the
/// amplifier's); what was found goes into `notes`.
fn edge_line(
    pts: &[(f64, f64)],
    t_on0: f64,
    half: f64,
    dt: f64,
    notes: &mut Vec<String>,
) -> (f64, f64) {
    let nominal = |k: f64| t_on0 + k * half;
    let mut d: Vec<f64> = pts.iter().map(|(k, o)| o - nominal(*k)).collect();
    let shift = crate::kinematics::median(&mut d);
    let inliers: Vec<(f64, f64)> = pts
        .iter()
        .copied()
        .filter(|(k, o)| (o - nominal(*k) - shift).abs() <= 3.0 * dt)
        .collect();
    let (a, h) = (t_on0 + shift, half);
    if inliers.len() < 3 {
        return (a, h);
    }
    let n = inliers.len() as f64;
    let mk = inliers.iter().map(|x| x.0).sum::<f64>() / n;
    let mo = inliers.iter().map(|x| x.1).sum::<f64>() / n;
    let skk: f64 = inliers.iter().map(|x| (x.0 - mk).powi(2)).sum();
    let sko: f64 = inliers.iter().map(|x| (x.0 - mk) * (x.1 - mo)).sum();
    if skk <= 0.0 {
        return (a, h);
    }
    let fitted = sko / skk;
    let icpt = mo - fitted * mk;
    let rss: f64 = inliers
        .iter()
        .map(|x| (x.1 - icpt - fitted * x.0).powi(2))
        .sum();
    let se = (rss / (n - 2.0).max(1.0) / skk).sqrt();
    let ratio = fitted / half;
    // Only a clock difference the onsets show clearly is applied.
    if (fitted - half).abs() <= 3.0 * se.max(1e-6) {
        return (a, h);
    }
    if (ratio - 1.0).abs() <= 0.01 {
        notes.push(format!(
            "the activations come every {fitted:.4} s, not {half:.4} s: the video's clock runs {:+.2} % against the protocol's; edges fitted to it",
            100.0 * (1.0 / ratio - 1.0)
        ));
        (icpt, fitted)
    } else {
        notes.push(format!(
            "the motion's onsets suggest a period {:+.3} s off the protocol's {half:.3} s; the protocol's kept",
            fitted - half
        ));
        (a, h)
    }
}

/// Fits the protocol's phase (and first side, unless the protocol gives
/// it) to the angle's motion: every phase over a whole period, one sample
/// apart, scored; then each on-edge refined on the motion's onset and the
/// edges refitted as a line (lead-in and period), so that a camera clock a
/// little off the amplifier's does not drift the edges.
pub(super) fn fit_protocol(
    s: &Series,
    p: &Protocol,
    thr: f64,
    notes: &mut Vec<String>,
) -> Option<Vec<Phase>> {
    let (t0, t1) = (s.t[0], s.end());
    let half = p.half_period();
    let dt = s.dt();
    let steps = ((2.0 * half) / dt).ceil() as usize;
    let candidates =
        |phi: f64| Schedule::new(p, t0 + phi - 2.0 * half, Side::Left).phases(t0 - half, t1 + half);
    let first_inside = |ph: &[Phase]| ph.iter().find(|x| x.t_on > t0).map(|x| x.side);
    let w = level_window(&[], p);
    let mut best: Option<(f64, Vec<Phase>)> = None;
    for i in 0..steps {
        let ph = candidates(i as f64 * dt);
        if p.first.is_some() && first_inside(&ph) != p.first {
            continue;
        }
        let sc = score(s, &ph, w);
        let total = sc.ends + sc.starts;
        if best.as_ref().map(|b| total > b.0).unwrap_or(true) {
            best = Some((total, ph));
        }
    }
    let (total, ph) = best?;
    if total.is_nan() || total <= 0.0 {
        return None;
    }
    // Refine on the onsets, then fit t_on = a + k H.
    let pts: Vec<(f64, f64)> = ph
        .iter()
        .enumerate()
        .filter_map(|(k, x)| onset(s, x.t_on - 0.3, 0.9, x.side.sign(), thr).map(|o| (k as f64, o)))
        .collect();
    if pts.is_empty() {
        return Some(ph);
    }
    let (a, h) = edge_line(&pts, ph[0].t_on, half, dt, notes);
    let on = p.on_s * h / half;
    let fitted: Vec<Phase> = ph
        .iter()
        .enumerate()
        .map(|(k, x)| {
            let t_on = a + k as f64 * h;
            Phase {
                t_on,
                t_off: t_on + on,
                side: x.side,
            }
        })
        .filter(|x| x.t_off > t0 && x.t_on < t1)
        .collect();
    Some(trim_idle(s, fitted, w, 2.0 * thr, notes))
}

/// Drops the phases before the protocol started and after it stopped: the
/// leading and trailing ones over whose on- and off-phase the angle does
/// not move by more than `moved` degrees (a fitted protocol is periodic
/// and knows neither end of the run).
fn trim_idle(
    s: &Series,
    phases: Vec<Phase>,
    w: f64,
    moved: f64,
    notes: &mut Vec<String>,
) -> Vec<Phase> {
    let (t0, t1) = (s.t[0], s.end());
    let level_at_start = |a: f64| {
        if a - w >= t0 {
            s.median(a - w, a)
        } else {
            s.median(t0, t0 + w)
        }
    };
    let motion = |a: f64, b: f64| (s.median(b - w, b) - level_at_start(a)).abs();
    let idle = |k: usize| {
        let ph = &phases[k];
        let next = phases.get(k + 1).map(|n| n.t_on).unwrap_or(t1).min(t1);
        let on = if ph.t_off <= t1 {
            motion(ph.t_on, ph.t_off)
        } else {
            motion(ph.t_on, t1)
        };
        let off = if ph.t_off < next {
            motion(ph.t_off, next)
        } else {
            0.0
        };
        // NaN (no samples) counts as idle.
        let still = |m: f64| m.is_nan() || m <= moved;
        still(on) && still(off)
    };
    let first = (0..phases.len()).find(|&k| !idle(k));
    let last = (0..phases.len()).rev().find(|&k| !idle(k));
    match (first, last) {
        (Some(i), Some(j)) => {
            if i > 0 || j + 1 < phases.len() {
                notes.push(format!(
                    "{} fitted activation(s) before the first motion and {} after the last dropped as idle",
                    i,
                    phases.len() - 1 - j
                ));
            }
            phases[i..=j].to_vec()
        }
        _ => Vec::new(),
    }
}
