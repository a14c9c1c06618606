//! A logger's CSV file (the amplifier's voltages, the load cell, the
//! capacitance meter), read once and checked: its columns as numbers, the
//! time column finite and increasing, enough rows; each fault named with
//! the file, the column and the row.

use crate::error::{Error, Result};
use crate::io::Loaded;
use polars::prelude::DataFrame;
use std::path::Path;

/// The columns of a logger that reads both rolls: time, then the left
/// and the right roll's values. Written `TIME,LEFT,RIGHT`.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Columns {
    pub time: String,
    pub left: String,
    pub right: String,
}

impl Columns {
    pub fn new(time: &str, left: &str, right: &str) -> Columns {
        Columns {
            time: time.into(),
            left: left.into(),
            right: right.into(),
        }
    }

    /// Reads these columns of the log at `path` (`what`: the logger, for
    /// the messages): the times as `LogFile::times` checks them, both
    /// rolls' values finite.
    pub fn read(&self, path: &Path, what: &str, min_rows: usize) -> Result<Loaded<[Vec<f64>; 3]>> {
        let file = LogFile::read(path, &[&self.time, &self.left, &self.right])?;
        let columns = [
            file.times(&self.time, what, min_rows)?,
            file.finite(&self.left)?,
            file.finite(&self.right)?,
        ];
        Ok(file.holding(columns))
    }
}

impl std::str::FromStr for Columns {
    type Err = Error;

    /// Parses `TIME,LEFT,RIGHT`: three names, none empty, no two alike
    /// (one column given for both rolls would read one roll twice).
    fn from_str(s: &str) -> Result<Columns> {
        let names: Vec<&str> = s.split(',').map(str::trim).collect();
        match names[..] {
            [t, l, r] if t == l || t == r || l == r => Err(Error::invalid(
                format!("columns '{s}'"),
                "a column is named twice: TIME, LEFT and RIGHT are three columns of the log",
            )),
            [t, l, r] if !t.is_empty() && !l.is_empty() && !r.is_empty() => {
                Ok(Columns::new(t, l, r))
            }
            _ => Err(Error::invalid(
                format!("columns '{s}'"),
                "expected three names, TIME,LEFT,RIGHT",
            )),
        }
    }
}

/// A logger's file, read.
pub struct LogFile {
    table: Loaded<DataFrame>,
}

impl LogFile {
    /// Reads the file; each of `required` must be one of its columns (a
    /// column missing is named before any other fault).
    pub fn read(path: &Path, required: &[&str]) -> Result<LogFile> {
        let file = LogFile {
            table: crate::io::read_csv(path).map_err(|e| e.into_kind(Error::log))?,
        };
        if let Some(missing) = required.iter().find(|name| !file.has(name)) {
            // The table reader's own message for a missing column.
            file.numbers(missing)?;
        }
        Ok(file)
    }

    /// Whether the file has this column.
    pub fn has(&self, name: &str) -> bool {
        self.table
            .get_column_names()
            .iter()
            .any(|c| c.as_str() == name)
    }

    /// A column of numbers (a cell that holds none is an error).
    pub fn numbers(&self, name: &str) -> Result<Vec<f64>> {
        crate::io::f64_column(&self.table, name, self.table.path())
            .map_err(|e| e.into_kind(Error::log))
    }

    /// A column of finite numbers.
    pub fn finite(&self, name: &str) -> Result<Vec<f64>> {
        let v = self.numbers(name)?;
        match v.iter().position(|x| !x.is_finite()) {
            Some(i) => Err(self.fault(format!(
                "column '{name}', row {}: {} is not a finite number",
                i + 1,
                v[i]
            ))),
            None => Ok(v),
        }
    }

    /// The time column: finite numbers that increase, at least `min_rows`
    /// of them (`what`: the logger, for the message).
    pub fn times(&self, name: &str, what: &str, min_rows: usize) -> Result<Vec<f64>> {
        let t = self.finite(name)?;
        if t.len() < min_rows {
            let rows = if t.len() == 1 { "row" } else { "rows" };
            return Err(self.fault(format!(
                "{} {rows}: a {what} needs at least {min_rows}",
                t.len()
            )));
        }
        match not_increasing_at(&t) {
            Some(row) => Err(self.fault(format!(
                "column '{name}' does not increase at row {row} ({} after {})",
                t[row - 1],
                t[row - 2]
            ))),
            None => Ok(t),
        }
    }

    /// An error about this file.
    pub fn fault(&self, msg: String) -> Error {
        Error::log(self.table.path(), msg)
    }

    /// What was read from this file, with the file's origin and hash.
    pub fn holding<T>(self, value: T) -> Loaded<T> {
        self.table.map(|_| value)
    }
}

/// The row (from 1) at which `t` first fails to increase, if it does.
fn not_increasing_at(t: &[f64]) -> Option<usize> {
    (1..t.len())
        .find(|&i| t[i].partial_cmp(&t[i - 1]) != Some(std::cmp::Ordering::Greater))
        .map(|i| i + 1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn columns_parse_and_a_time_that_goes_back_is_found() {
        let c: Columns = " t_s, a ,b".parse().unwrap();
        assert_eq!(c, Columns::new("t_s", "a", "b"));
        for bad in ["t_s,a", "t_s,,b", "t,a,b,c", ""] {
            assert!(bad.parse::<Columns>().is_err(), "{bad}");
        }
        assert_eq!(not_increasing_at(&[0.0, 1.0, 1.0]), Some(3));
        assert_eq!(not_increasing_at(&[0.0, 1.0, 2.0]), None);
    }
}
