//! The capacitance meter's clock against the video's, from the whole
//! record: each roll's capacitance follows its stretch, so at the right
//! offset every frame's capacitance lies on one line against the stretch
//! the tracker measured, and at a wrong one the moving frames part from
//! it. The offset is the least of that misfit over every offset the two
//! spans allow, refined to a fraction of a frame, with its standard error.

use super::log::CapacitanceLog;
use crate::error::{Error, Result};
use crate::io::Loaded;
use nalgebra::{Matrix3, Vector3};

/// One tracked frame joined to the capacitances.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackedFrame {
    /// Video time (s).
    pub t_s: f64,
    pub alpha_deg: f64,
    /// The tracked angle's own sd (deg).
    pub alpha_sd_deg: f64,
    /// Left and right stretch from the tracked pose.
    pub stretch: [f64; 2],
}

/// The meter's clock.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeterClock {
    /// Meter time minus video time (s).
    pub offset_s: f64,
    /// Its standard error (s).
    pub se_s: f64,
    /// How much of the run's tracked span (s) the log does not cover at
    /// this offset (a meter started late or stopped early): those frames
    /// are left out of the map.
    pub uncovered_s: f64,
}

/// The least share of the motion's frames a candidate offset must find
/// in the log: a log may miss the ends of the margins about the motion.
const MIN_COVERED: f64 = 0.9;

/// Each channel's residuals (left's frames, then right's) about its line
/// against stretch and time, the capacitances read at video time + `d`
/// (None for a frame the log does not reach); None when the log reaches
/// fewer than `MIN_COVERED` of the frames.
fn residuals(frames: &[TrackedFrame], log: &CapacitanceLog, d: f64) -> Option<Vec<Option<f64>>> {
    let c: Vec<Option<[f64; 2]>> = frames.iter().map(|f| log.mean(f.t_s + d, 0.0)).collect();
    let covered = c.iter().flatten().count();
    if (covered as f64) < MIN_COVERED * frames.len() as f64 {
        return None;
    }
    let mut out = Vec::with_capacity(2 * frames.len());
    for k in 0..2 {
        let row = |f: &TrackedFrame| Vector3::new(1.0, f.stretch[k], f.t_s);
        let (mut m, mut v) = (Matrix3::<f64>::zeros(), Vector3::<f64>::zeros());
        for (f, c) in frames.iter().zip(&c) {
            if let Some(c) = c {
                let r = row(f);
                m += r * r.transpose();
                v += r * c[k];
            }
        }
        let beta = m.try_inverse()? * v;
        out.extend(
            frames
                .iter()
                .zip(&c)
                .map(|(f, c)| c.map(|c| c[k] - row(f).dot(&beta))),
        );
    }
    Some(out)
}

/// The residuals' sum of squares, scaled to every frame (a few frames
/// past the log's end do not make an offset look better).
fn misfit(frames: &[TrackedFrame], log: &CapacitanceLog, d: f64) -> Option<f64> {
    residuals(frames, log, d).map(|r| {
        let n = r.iter().flatten().count().max(1) as f64;
        r.iter().flatten().map(|x| x * x).sum::<f64>() * r.len() as f64 / n
    })
}

/// The coarse grid's step (s) over the offsets the spans allow, and the
/// window and parabola's span of the fine search about its best.
const COARSE_S: f64 = 0.01;
const FINE_WINDOW_S: f64 = 0.05;
const PARABOLA_S: f64 = 0.03;

/// The frames that fix the clock, which the log must cover: those of the
/// run's motion, from a second before the angle first leaves its starting
/// level by a tenth of its range to a second after it last comes to its
/// final one. The idle frames either side fix nothing, and a meter
/// started late or stopped early misses only them.
fn needed(frames: &[TrackedFrame]) -> &[TrackedFrame] {
    let (first, last) = (frames[0], frames[frames.len() - 1]);
    let (lo, hi) = frames
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), f| {
            (l.min(f.alpha_deg), h.max(f.alpha_deg))
        });
    let step = 0.1 * (hi - lo);
    let start = frames
        .iter()
        .position(|f| (f.alpha_deg - first.alpha_deg).abs() > step)
        .unwrap_or(0);
    let end = frames
        .iter()
        .rposition(|f| (f.alpha_deg - last.alpha_deg).abs() > step)
        .unwrap_or(frames.len() - 1);
    let a = frames.partition_point(|f| f.t_s < frames[start].t_s - 1.0);
    let b = frames.partition_point(|f| f.t_s <= frames[end].t_s + 1.0);
    &frames[a..b.max(a + 1)]
}

/// The meter's clock from the record of the run's motion (`needed`).
/// Errors, naming the log, when the log cannot hold the motion at any
/// offset or the record does not fix one. What of the run the log leaves
/// uncovered at the offset found is in `MeterClock::uncovered_s`.
pub fn find(frames: &[TrackedFrame], log: &Loaded<CapacitanceLog>) -> Result<MeterClock> {
    let path = log.path();
    if frames.is_empty() {
        return Err(Error::log(path, "its run has no tracked frames"));
    }
    let (l0, l1) = log.span();
    let all = frames;
    let frames = needed(all);
    let (first, last) = (frames[0], frames[frames.len() - 1]);
    // Offsets at which the log holds `MIN_COVERED` of those frames at
    // least (a log that misses the end of the last settling).
    let slack = (1.0 - MIN_COVERED) * (last.t_s - first.t_s);
    let (lo, hi) = (l0 - first.t_s - slack, l1 - last.t_s + slack);
    let too_short = || {
        Error::log(
            path,
            format!(
                "the log spans {:.2} s, shorter than its run's motion ({:.2} s, from {:.2} to {:.2} s of the video): it must cover every activation",
                l1 - l0,
                last.t_s - first.t_s,
                first.t_s,
                last.t_s
            ),
        )
    };
    if hi < lo {
        return Err(too_short());
    }
    let n = ((hi - lo) / COARSE_S).ceil() as usize;
    let coarse = (0..=n)
        .map(|i| lo + (hi - lo) * i as f64 / n.max(1) as f64)
        .filter_map(|d| misfit(frames, log, d).map(|m| (d, m)))
        .min_by(|a, b| a.1.total_cmp(&b.1));
    // A log shorter than the motion cannot be placed over all of it.
    let short = l1 - l0 < last.t_s - first.t_s;
    let unfixed = || {
        if short {
            return too_short();
        }
        Error::log(
            path,
            "the record does not fix the meter's clock against the video (the angle hardly moves, or the capacitances do not follow it)",
        )
    };
    let (guess, _) = coarse.ok_or_else(unfixed)?;
    let least = crate::signal::least(
        |d| misfit(frames, log, d),
        guess,
        FINE_WINDOW_S,
        0.002,
        PARABOLA_S,
    )
    .ok_or_else(unfixed)?;
    let r = residuals(frames, log, least.offset).ok_or_else(unfixed)?;
    let sse: f64 = r.iter().flatten().map(|x| x * x).sum();
    let var = sse / (r.len().saturating_sub(6)).max(1) as f64;
    let formal = (2.0 * var / least.curvature * crate::signal::correlation_factor(&r)).sqrt();
    let (v0, v1) = (all[0].t_s, all[all.len() - 1].t_s);
    let covered = (l1 - least.offset).min(v1) - (l0 - least.offset).max(v0);
    Ok(MeterClock {
        offset_s: least.offset,
        se_s: formal.max(block_jackknife(frames, log, least.offset)),
        uncovered_s: ((v1 - v0) - covered.max(0.0)).max(0.0),
    })
}

/// The blocks of frames the offset is re-fitted without.
const BLOCKS: usize = 8;

/// The offset's jackknife standard error over `BLOCKS` stretches of the
/// run, each left out in turn: the tracking's errors are shared by
/// neighbouring frames, which the residuals' scatter understates. 0 when
/// fewer than all but two of the blocks can be left out (the motion that
/// fixes the clock is in too few of them).
fn block_jackknife(frames: &[TrackedFrame], log: &CapacitanceLog, offset: f64) -> f64 {
    let n = frames.len();
    let fits: Vec<f64> = (0..BLOCKS)
        .filter_map(|k| {
            let (a, b) = (k * n / BLOCKS, (k + 1) * n / BLOCKS);
            let kept: Vec<TrackedFrame> = frames[..a].iter().chain(&frames[b..]).copied().collect();
            let misfit = |d| misfit(&kept, log, d);
            crate::signal::least(misfit, offset, FINE_WINDOW_S / 2.0, 0.002, PARABOLA_S)
                .map(|l| l.offset)
        })
        .collect();
    if fits.len() + 2 < BLOCKS {
        return 0.0;
    }
    let m = fits.len() as f64;
    let mean = fits.iter().sum::<f64>() / m;
    ((m - 1.0) / m * fits.iter().map(|x| (x - mean).powi(2)).sum::<f64>()).sqrt()
}
