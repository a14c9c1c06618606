//! What a live capture saw: every frame's pose, the latency from each
//! frame's arrival to its line, the frames dropped; at its end the cycles
//! and class of the angle series, and the series saved as a table.

use crate::cycles::{self, Cycles};
use crate::error::{Error, Result};
use crate::tracking::LivePose;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// The frames of a live capture.
#[derive(Debug, Default)]
pub struct Capture {
    rows: Vec<(usize, f64, LivePose)>,
    /// Milliseconds from each frame's arrival to its line written, sorted
    /// once the capture has ended.
    latency_ms: Vec<f64>,
    dropped: usize,
}

/// The end of a capture: its cycles and class, and the table written.
pub struct Ending {
    pub cycles: Cycles,
    pub written: Option<PathBuf>,
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    sorted[((p * (sorted.len() - 1) as f64).round() as usize).min(sorted.len() - 1)]
}

impl Capture {
    pub(super) fn push(&mut self, frame: usize, t_s: f64, pose: LivePose, latency: Duration) {
        self.rows.push((frame, t_s, pose));
        self.latency_ms.push(latency.as_secs_f64() * 1e3);
    }

    pub(super) fn finish(&mut self, dropped: usize) {
        self.latency_ms.sort_by(f64::total_cmp);
        self.dropped = dropped;
    }

    /// Frames tracked, dropped, and the latency's p50, p99 and max.
    pub fn line(&self) -> String {
        let l = &self.latency_ms;
        format!(
            "{} frames tracked, {} dropped; latency p50 {:.3} ms, p99 {:.3} ms, max {:.3} ms",
            self.rows.len(),
            self.dropped,
            percentile(l, 0.5),
            percentile(l, 0.99),
            l.last().copied().unwrap_or(f64::NAN)
        )
    }

    /// The cycles and class of the angle series under the default
    /// protocol, and the series written as `<dir>/angles.{parquet,csv}`
    /// when `dir` is given.
    pub fn end(&self, dir: Option<&Path>) -> Result<Ending> {
        let t: Vec<f64> = self.rows.iter().map(|r| r.1).collect();
        let alpha: Vec<f64> = self.rows.iter().map(|r| r.2.alpha_deg).collect();
        let flagged = self.rows.iter().filter(|r| !r.2.ok).count();
        let flagged = flagged as f64 / self.rows.len().max(1) as f64;
        let cycles = cycles::analyse_standard(&t, &alpha, flagged);
        let written = match dir {
            Some(dir) => {
                // Written whole or not at all, the folder held meanwhile.
                let (_folder, run) = crate::io::hold_run_folder(dir)?;
                let staged = crate::io::StagedDir::new(run.dir())?;
                self.write_angles(staged.path())?;
                staged.commit()?;
                Some(dir.join("angles"))
            }
            None => None,
        };
        Ok(Ending { cycles, written })
    }

    fn write_angles(&self, dir: &Path) -> Result<()> {
        use polars::prelude::*;
        let rows = &self.rows;
        let mut df = df!(
            "frame" => rows.iter().map(|r| r.0 as u32).collect::<Vec<_>>(),
            "t_s" => rows.iter().map(|r| r.1).collect::<Vec<_>>(),
            "alpha_deg" => rows.iter().map(|r| r.2.alpha_deg).collect::<Vec<_>>(),
            "x_mm" => rows.iter().map(|r| r.2.x_mm).collect::<Vec<_>>(),
            "y_mm" => rows.iter().map(|r| r.2.y_mm).collect::<Vec<_>>(),
            "ok" => rows.iter().map(|r| r.2.ok).collect::<Vec<_>>(),
        )
        .map_err(|source| Error::Table {
            path: dir.join("angles"),
            source,
        })?;
        crate::io::write_table(&mut df, dir, "angles")
    }
}
