//! Which way the video's time runs. A plate driven by a voltage step
//! starts to move at the step and then settles: its motion after the
//! steepest moment of each swing (the overshoot, the ringing, the slow
//! approach to the new level) outlasts its motion before it (the gentle
//! start of a damped response). Played backwards, every swing is led by
//! that settling instead. A mono-stable run looks the same either way in
//! every other respect (rest, swing, hold, swing back), so this is the one
//! thing that tells a video reversed in time; bi-stable and latched runs
//! reversed also fail the segmentation's own checks.
//!
//! Each swing of more than `MIN_SWING_NOISE` times the noise is read in a
//! window either side of its steepest moment (0.45 of the shorter phase
//! beside it, at most a second): the mean departure
//! from the far level before it (over the window before) and from the far
//! level after it (over the window after), in units of the swing. Their
//! difference over its noise is the swing's arrow z: positive when the
//! motion settles after the swing, as a causal response does.

use super::{Activation, Series};

/// A swing counts when it exceeds this many times the frame noise (and
/// half a degree).
const MIN_SWING_NOISE: f64 = 20.0;

/// The span either side of a sample over which a swing's slope is taken (s).
const SLOPE_SPAN_S: f64 = 0.05;

/// The run plays backwards when its median swing's arrow z is below
/// minus this, with at least `MIN_BACKWARD_SWINGS` swings past it. Over
/// the random runs of the tests (15 to 120 fps, 0.8 to 2 Hz, damping 0.4
/// to 0.9) the lowest median forwards was +5 and the highest backwards -5:
/// a reversed run that is not caught has swings too fast for its frames.
const CLEAR_Z: f64 = 4.0;

/// See `CLEAR_Z`.
const MIN_BACKWARD_SWINGS: usize = 2;

/// One swing: when its phase's edge is, which way it goes (+1 up), and
/// how much time its phases leave either side of the edge.
struct Swing {
    edge: f64,
    sign: f64,
    room: f64,
}

/// Why the run's motion says its video plays backwards in time, if it does
/// (None when it runs forwards or when the swings are too fast for the
/// frames to tell).
pub(super) fn backwards(s: &Series, acts: &[Activation], noise: f64) -> Option<String> {
    let mut z: Vec<f64> = swings(s, acts)
        .iter()
        .filter_map(|w| arrow_z(s, w, noise))
        .collect();
    let led = z.iter().filter(|&&z| z < -CLEAR_Z).count();
    let median = crate::kinematics::median(&mut z);
    let clear = median < -CLEAR_Z;
    if led < MIN_BACKWARD_SWINGS || !clear {
        return None;
    }
    Some(format!(
        "the motion runs ahead of its steps: {led} of {} swings settle before they happen, not after \
         (median arrow z {median:.1}; the plate moves before each step and lies still after it): \
         the video plays backwards in time",
        z.len()
    ))
}

/// The on- and off-swings of the measured activations, each with the time
/// its neighbouring phases leave.
fn swings(s: &Series, acts: &[Activation]) -> Vec<Swing> {
    let start = s.t.first().copied().unwrap_or(0.0);
    let mut out = Vec::new();
    for (i, a) in acts.iter().enumerate() {
        let before = i.checked_sub(1).map(|j| acts[j].t_off_s).unwrap_or(start);
        let after = acts.get(i + 1).map(|n| n.t_on_s).unwrap_or(s.end());
        let on = a.t_off_s - a.t_on_s;
        let sign = a.side.sign();
        out.push(Swing {
            edge: a.t_on_s,
            sign,
            room: (a.t_on_s - before).min(on),
        });
        out.push(Swing {
            edge: a.t_off_s,
            sign: -sign,
            room: on.min(after - a.t_off_s),
        });
    }
    out
}

/// The swing's arrow z (None when it is too small or its windows too
/// sparse to read).
fn arrow_z(s: &Series, w: &Swing, noise: f64) -> Option<f64> {
    let half = (0.45 * w.room).min(1.0);
    let steep = steepest(s, w, half)?;
    let before = s.window(steep - half, steep);
    let after: Vec<(f64, f64)> = s
        .window(steep, steep + half + 1e-9)
        .into_iter()
        .filter(|p| p.0 > steep)
        .collect();
    let from = s.median(steep - half, steep - 0.75 * half);
    let to = s.median(steep + 0.75 * half, steep + half + 1e-9);
    let swing = to - from;
    if before.len() < 4
        || after.len() < 4
        || (w.sign * swing).is_nan()
        || w.sign * swing <= (MIN_SWING_NOISE * noise).max(0.5)
    {
        return None;
    }
    let departure = |pts: &[(f64, f64)], level: f64| {
        pts.iter().map(|p| (p.1 - level).abs()).sum::<f64>() / (pts.len() as f64 * swing.abs())
    };
    let d = departure(&after, to) - departure(&before, from);
    let se = noise.max(1e-3) / swing.abs()
        * (1.0 / before.len() as f64 + 1.0 / after.len() as f64).sqrt();
    Some(d / se)
}

/// The time of the swing's steepest moment, in its direction, within
/// `half` of its edge: the largest slope over `SLOPE_SPAN_S` either side
/// (at least a frame), so that one noisy frame does not pick it.
fn steepest(s: &Series, w: &Swing, half: f64) -> Option<f64> {
    let pts = s.window(w.edge - half - SLOPE_SPAN_S, w.edge + half + SLOPE_SPAN_S);
    let m = ((SLOPE_SPAN_S / s.dt()).round() as usize).max(1);
    (m..pts.len().saturating_sub(m))
        .filter(|&k| (pts[k].0 - w.edge).abs() <= half)
        .max_by(|&a, &b| {
            let slope =
                |k: usize| w.sign * (pts[k + m].1 - pts[k - m].1) / (pts[k + m].0 - pts[k - m].0);
            slope(a).total_cmp(&slope(b))
        })
        .map(|k| pts[k].0)
}
