//! The load cell's log: time on its own clock, rope force, and where a
//! lab records one, a trigger (the camera's record output) that marks the
//! video's first frame on the log's clock. Read once, checked, and read
//! back as the force's mean over any span of time.

use crate::error::Result;
use crate::io::Loaded;
use crate::signal::{LogFile, Signal};
use std::path::Path;

/// The log's column names.
#[derive(Debug, Clone, PartialEq)]
pub struct LogColumns {
    /// Time (s, the log's clock).
    pub time: String,
    /// Rope force (N).
    pub force: String,
    /// A trigger level that rises when the video's first frame is taken.
    pub trigger: String,
    /// The trigger column must be there (it was named); otherwise it is
    /// used when the log has it.
    pub trigger_required: bool,
    /// The force column's unit (newtons unless stated).
    pub unit: super::ForceUnit,
    /// Whether the unit was stated (`--force-unit`): a stiffness far from
    /// the model's is then a warning, not a refusal.
    pub unit_stated: bool,
}

impl Default for LogColumns {
    fn default() -> LogColumns {
        LogColumns {
            time: "t_s".into(),
            force: "force_N".into(),
            trigger: "trigger".into(),
            trigger_required: false,
            unit: super::ForceUnit::Newton,
            unit_stated: false,
        }
    }
}

/// Where the trigger put the video's first frame on the log's clock.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Trigger {
    /// The first rising edge (s, the log's clock), between the samples
    /// either side of it.
    pub edge_s: f64,
    /// Its standard error (s): the edge lies anywhere between two samples.
    pub se_s: f64,
}

/// A load cell's log: time (s, its own clock) and rope force (N).
#[derive(Debug, Clone)]
pub struct ForceLog {
    pub force: Signal,
    pub trigger: Option<Trigger>,
}

impl ForceLog {
    /// A log of these samples (times increasing), without a trigger.
    pub fn new(t: Vec<f64>, force: Vec<f64>) -> ForceLog {
        ForceLog {
            force: Signal::new(t, force),
            trigger: None,
        }
    }

    /// Reads a CSV log with these columns: the times must increase, and a
    /// trigger column (when there, or named) must rise once at least.
    pub fn load(path: &Path, columns: &LogColumns) -> Result<Loaded<ForceLog>> {
        let file = LogFile::read(path, &[&columns.time, &columns.force])?;
        let t = file.times(&columns.time, "load-cell log", 10)?;
        let to_newtons = columns.unit.newtons();
        let force: Vec<f64> = file
            .finite(&columns.force)?
            .into_iter()
            .map(|f| f * to_newtons)
            .collect();
        let trigger = if file.has(&columns.trigger) || columns.trigger_required {
            let level = file.finite(&columns.trigger)?;
            Some(first_edge(&t, &level).ok_or_else(|| {
                file.fault(format!(
                    "column '{}' never rises (from its low level to its high one): no trigger to time the video by",
                    columns.trigger
                ))
            })?)
        } else {
            None
        };
        Ok(file.holding(ForceLog {
            trigger,
            ..ForceLog::new(t, force)
        }))
    }

    /// The force's mean over `t - half` to `t + half` (the log's clock;
    /// `Signal::mean`).
    pub(super) fn mean(&self, t: f64, half: f64) -> Option<f64> {
        self.force.mean(t, half)
    }
}

/// The first rise of a level through the middle of its range, between
/// the two samples either side of it; None when it never rises.
fn first_edge(t: &[f64], level: &[f64]) -> Option<Trigger> {
    let lo = level.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = level.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if hi.is_nan() || lo.is_nan() || hi <= lo {
        return None;
    }
    let mid = 0.5 * (lo + hi);
    let i = (1..t.len()).find(|&i| level[i - 1] < mid && level[i] >= mid)?;
    let dt = t[i] - t[i - 1];
    Some(Trigger {
        edge_s: 0.5 * (t[i - 1] + t[i]),
        se_s: dt / 12f64.sqrt(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_trigger_edge_is_between_the_samples_either_side() {
        let t: Vec<f64> = (0..100).map(|k| k as f64 * 0.01).collect();
        let level: Vec<f64> = t
            .iter()
            .map(|&t| if t >= 0.4321 { 5.0 } else { 0.0 })
            .collect();
        let e = first_edge(&t, &level).unwrap();
        assert!((e.edge_s - 0.435).abs() < 1e-9 && (e.se_s - 0.01 / 12f64.sqrt()).abs() < 1e-12);
        assert!(first_edge(&t, &vec![1.0; 100]).is_none());
    }
}
