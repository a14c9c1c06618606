//! When a signal leaves its starting level: the onsets of the video's
//! angle and the log's force, whose difference starts the clock's search,
//! with the signal's noise measured so that a pull too weak to time is
//! refused with both figures.

use super::line_fit;
use crate::error::{Error, Result};
use crate::io::Origin;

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

/// When a signal leaves its starting level, or an error about the log
/// saying why it cannot be timed (`what` names the signal, `unit` its
/// unit).
pub(super) fn timed(t: &[f64], y: &[f64], what: &str, unit: &str, log: &Origin) -> Result<f64> {
    match onset(t, y) {
        Some(Onset::At(x)) => Ok(x),
        Some(Onset::TooWeak { swing, noise }) => Err(Error::log(
            log.path(),
            format!(
                "{what} moves {swing:.3e} {unit} from its starting level, {:.1} times its noise ({noise:.2e} {unit}): at least {MIN_SIGNAL_TO_NOISE} times is needed to time the log against the video (give --offset if the clocks' offset is known)",
                swing / noise
            ),
        )),
        None => Err(Error::log(
            log.path(),
            format!("{what} does not leave its starting level: no pull to time the log against the video"),
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
