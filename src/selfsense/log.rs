//! A capacitance meter's log: time on its own clock and each roll's
//! capacitance. Read once and checked, each fault named with its file and
//! column; read back at any time.

use crate::error::{Error, Result};
use crate::io::Loaded;
use crate::signal::{Columns, Signal};
use std::path::Path;

/// The fewest samples a log may have.
const MIN_ROWS: usize = 10;

/// The units a capacitance meter writes, with their size in picofarads.
const UNITS: [(&str, f64); 4] = [("pF", 1.0), ("nF", 1e3), ("fF", 1e-3), ("uF", 1e6)];

/// A capacitance log's unit: one of pF (the default), nF, fF, uF.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CapacitanceUnit {
    pub name: &'static str,
    pub picofarads: f64,
}

impl Default for CapacitanceUnit {
    fn default() -> Self {
        CapacitanceUnit {
            name: "pF",
            picofarads: 1.0,
        }
    }
}

impl CapacitanceUnit {
    pub fn parse(s: &str) -> Option<CapacitanceUnit> {
        UNITS.iter().find(|u| u.0 == s).map(|u| CapacitanceUnit {
            name: u.0,
            picofarads: u.1,
        })
    }

    /// The names, for a message.
    pub fn names() -> String {
        UNITS.map(|u| u.0).join(", ")
    }
}

/// A capacitance log: both rolls on one clock (pF, s).
#[derive(Debug, Clone)]
pub struct CapacitanceLog {
    /// Left, right.
    pub channels: [Signal; 2],
}

impl CapacitanceLog {
    /// A log of these samples (times increasing).
    pub fn new(t: Vec<f64>, left: Vec<f64>, right: Vec<f64>) -> CapacitanceLog {
        CapacitanceLog {
            channels: [Signal::new(t.clone(), left), Signal::new(t, right)],
        }
    }

    /// Reads a CSV log: the times must increase, every value be finite and
    /// each channel change (a constant channel is a meter not connected).
    pub fn load(path: &Path, columns: &Columns) -> Result<Loaded<CapacitanceLog>> {
        let read = columns.read(path, "capacitance log", MIN_ROWS)?;
        let [_, left, right] = &*read;
        for (name, v) in [(&columns.left, left), (&columns.right, right)] {
            if v.iter().all(|x| *x == v[0]) {
                return Err(Error::log(
                    path,
                    format!(
                        "column '{name}' is constant ({} pF): no roll is read on that channel",
                        v[0]
                    ),
                ));
            }
        }
        Ok(read.map(|[t, left, right]| CapacitanceLog::new(t, left, right)))
    }

    /// The log read in `unit`, in picofarads.
    pub fn in_unit(self, unit: CapacitanceUnit) -> CapacitanceLog {
        let scale = |c: &Signal| {
            Signal::new(
                c.times().to_vec(),
                c.values().iter().map(|v| v * unit.picofarads).collect(),
            )
        };
        CapacitanceLog {
            channels: [scale(&self.channels[0]), scale(&self.channels[1])],
        }
    }

    /// The log with its left and right channels exchanged.
    pub fn swapped(&self) -> CapacitanceLog {
        CapacitanceLog {
            channels: [self.channels[1].clone(), self.channels[0].clone()],
        }
    }

    /// The first and last sample's times (the meter's clock).
    pub fn span(&self) -> (f64, f64) {
        self.channels[0].span()
    }

    /// Both capacitances' means over `t - half` to `t + half` (`Signal::mean`).
    pub fn mean(&self, t: f64, half: f64) -> Option<[f64; 2]> {
        Some([
            self.channels[0].mean(t, half)?,
            self.channels[1].mean(t, half)?,
        ])
    }

    /// The sample times.
    pub fn times(&self) -> &[f64] {
        self.channels[0].times()
    }

    /// Sample `i` of both channels.
    pub fn sample(&self, i: usize) -> [f64; 2] {
        [self.channels[0].values()[i], self.channels[1].values()[i]]
    }
}
