//! The amplifier's voltage log: when each roll was powered, on the log's
//! clock, read from its CSV file and checked against the video it is
//! joined with.

use crate::error::{Error, Result};
use crate::io::Loaded;
use crate::protocol::{Phase, Side};
use crate::signal::Columns;
use std::path::Path;

/// A voltage log: time and the two voltages.
#[derive(Debug, Clone)]
pub struct VoltageLog {
    pub t: Vec<f64>,
    pub left: Vec<f64>,
    pub right: Vec<f64>,
}

impl VoltageLog {
    /// Reads a CSV log: the times increasing, every value finite.
    pub fn load(path: &Path, columns: &Columns) -> Result<Loaded<VoltageLog>> {
        let read = columns.read(path, "voltage log", 2)?;
        Ok(read.map(|[t, left, right]| VoltageLog { t, left, right }))
    }

    /// Whether both voltages are zero throughout (no activation logged).
    pub fn is_silent(&self) -> bool {
        self.left.iter().chain(&self.right).all(|v| *v == 0.0)
    }
}

impl Loaded<VoltageLog> {
    /// Checks the log against the video it is joined with (`video_s`: the
    /// video's first and last frame times): a log that spans twenty times
    /// the video, or that ends before the video starts or starts after it
    /// ends, is not this video's (or its times are not in seconds).
    pub fn check_against(&self, (from, to): (f64, f64)) -> Result<()> {
        let path = self.path();
        let (t0, t1) = (self.t[0], self.t[self.t.len() - 1]);
        let span = (to - from).max(1e-9);
        if t1 - t0 > 20.0 * span {
            return Err(Error::log(
                path,
                format!(
                    "the log spans {:.1} s, the video {span:.1} s: its time column is not in seconds (milliseconds?), or it is another run's log",
                    t1 - t0
                ),
            ));
        }
        if t1 < from || t0 > to {
            return Err(Error::log(
                path,
                format!(
                    "the log's times ({t0:.1} to {t1:.1} s) and the video's ({from:.1} to {to:.1} s) do not overlap"
                ),
            ));
        }
        Ok(())
    }
}

impl VoltageLog {
    /// On-phases (start, end, side), with edges where the voltage crosses
    /// half its largest value.
    pub(super) fn phases(&self) -> Vec<Phase> {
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
                        out.push(Phase {
                            t_on: s,
                            t_off: cross(i),
                            side,
                        });
                        start = None;
                    }
                    _ => {}
                }
            }
            if let Some(s) = start {
                out.push(Phase {
                    t_on: s,
                    t_off: *self.t.last().expect("two rows"),
                    side,
                });
            }
        }
        out.sort_by(|a, b| a.t_on.total_cmp(&b.t_on));
        out
    }
}
