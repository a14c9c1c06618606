//! The load cell's clock against the video's, from the whole record: in a
//! quasi-static test the moment is a function of the angle alone, so at
//! the right offset every frame's moment (loading, unloading, every pull)
//! falls on one curve, and at a wrong one the branches part (the force
//! read early on the way out and late on the way back). The offset is the
//! one that brings them together, found to a fraction of a frame, with its
//! standard error; the onsets of force and angle only start the search.

use super::ForceLog;

/// The clock's offset, as the record fixes it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Clock {
    /// Load-cell time minus video time (s).
    pub offset_s: f64,
    /// Its standard error (s).
    pub se_s: f64,
}

/// Angle bins the one curve is the mean of (degrees).
const BIN_DEG: f64 = 0.25;

/// One frame for the fit: its time, angle and the rope's lever (m).
#[derive(Debug, Clone, Copy)]
pub struct Point {
    pub t_s: f64,
    pub alpha_deg: f64,
    pub lever_m: f64,
}

/// The squared spread of the frames' moments about their angle bins'
/// means at offset `offset`, the frames used and the bins that hold two
/// or more; None where the log does not reach enough frames.
fn misfit(points: &[Point], log: &ForceLog, offset: f64) -> Option<(f64, usize, usize)> {
    let lo = points
        .iter()
        .map(|p| p.alpha_deg)
        .fold(f64::INFINITY, f64::min);
    let mut bins: std::collections::BTreeMap<i64, (f64, f64, usize)> = Default::default();
    let mut n = 0;
    for p in points {
        let Some(f) = log.at(p.t_s + offset) else {
            continue;
        };
        let m = f * p.lever_m;
        let b = bins
            .entry(((p.alpha_deg - lo) / BIN_DEG).floor() as i64)
            .or_insert((0.0, 0.0, 0));
        b.0 += m;
        b.1 += m * m;
        b.2 += 1;
        n += 1;
    }
    if n < points.len() / 2 {
        return None;
    }
    let (mut sse, mut used) = (0.0, 0);
    for (s, s2, k) in bins.values() {
        if *k >= 2 {
            sse += s2 - s * s / *k as f64;
            used += 1;
        }
    }
    Some((sse, n, used))
}

/// The offset within `window` s of `guess` at which the frames' moments
/// agree best: a search every `step` s, refined by the parabola through
/// the best and its neighbours. None when the record cannot fix it (the
/// misfit has no minimum inside the window: the branches never meet, or
/// the angle never comes back over the angles it went out through).
pub fn fit(points: &[Point], log: &ForceLog, guess: f64, window: f64) -> Option<Clock> {
    let step = 0.002;
    let k = (window / step).ceil() as i64;
    let cost: Vec<(f64, f64)> = (-k..=k)
        .filter_map(|i| {
            let d = guess + i as f64 * step;
            misfit(points, log, d).map(|m| (d, m.0))
        })
        .collect();
    let best =
        (1..cost.len().saturating_sub(1)).min_by(|&i, &j| cost[i].1.total_cmp(&cost[j].1))?;
    if cost.iter().any(|c| c.1 < cost[best].1) {
        // The least is at the window's edge.
        return None;
    }
    let (y0, y1, y2) = (cost[best - 1].1, cost[best].1, cost[best + 1].1);
    let curv = (y0 - 2.0 * y1 + y2) / (step * step);
    if curv.is_nan() || curv <= 0.0 {
        return None;
    }
    let offset = cost[best].0 + 0.5 * step * (y0 - y2) / (y0 - 2.0 * y1 + y2);
    let (sse, n, bins) = misfit(points, log, offset)?;
    let dof = n.saturating_sub(bins + 1).max(1) as f64;
    let var = sse.max(0.0) / dof;
    // The misfit is a sum of squares: near its least it is
    // sse + curv/2 (d - offset)^2, and the offset's variance is
    // 2 var / curv.
    Some(Clock {
        offset_s: offset,
        se_s: (2.0 * var / curv).sqrt(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_offset_that_joins_the_branches_is_found() {
        // Out to 10 degrees and back at a smooth rate; the moment 0.01 N m
        // per degree; the log 0.3172 s ahead, 500 Hz, the lever 0.02 m.
        let alpha = |t: f64| 10.0 * (1.0 - (std::f64::consts::PI * t / 4.0).cos()) / 2.0;
        let points: Vec<Point> = (0..=240)
            .map(|i| {
                let t = i as f64 / 30.0;
                Point {
                    t_s: t,
                    alpha_deg: alpha(t.min(8.0)),
                    lever_m: 0.02,
                }
            })
            .collect();
        let truth = 0.3172;
        let mut noise = 1u64;
        let t: Vec<f64> = (0..5000).map(|k| -1.0 + k as f64 / 500.0).collect();
        let force: Vec<f64> = t
            .iter()
            .map(|&tl| {
                noise = noise.wrapping_mul(6364136223846793005).wrapping_add(1);
                let n = ((noise >> 33) as f64 / (1u64 << 31) as f64 - 0.5) * 1e-4;
                let tv = (tl - truth).clamp(0.0, 8.0);
                0.01 * alpha(tv) / 0.02 + n
            })
            .collect();
        let log = ForceLog { t, force };
        let c = fit(&points, &log, truth + 0.2, 0.5).unwrap();
        assert!((c.offset_s - truth).abs() < 0.002, "{c:?}");
        assert!(c.se_s > 0.0 && c.se_s < 0.005, "{c:?}");
        // A pull that never comes back: nothing fixes the clock.
        let out: Vec<Point> = points.iter().take(120).copied().collect();
        let one_way = fit(&out, &log, truth, 0.5);
        assert!(
            one_way.is_none_or(|c| c.se_s > super::super::MAX_CLOCK_SE_S),
            "{one_way:?}"
        );
    }
}
