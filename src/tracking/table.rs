//! A track's tables, the per-frame angles and the raw marker points, and
//! the one reader that makes a track of a run's folder again.

use super::points::{MarkerRow, MARKER_NAMES};
use super::{Row, Track};
use crate::error::{Error, Result};
use crate::io::{f64_column_or_nan, read_csv, str_column};
use std::path::Path;

impl Track {
    /// The per-frame table.
    pub fn table(&self) -> polars::prelude::DataFrame {
        use polars::prelude::*;
        let r = &self.rows;
        df!(
            "frame" => r.iter().map(|r| r.frame as u32).collect::<Vec<_>>(),
            "t_s" => r.iter().map(|r| r.t_s).collect::<Vec<_>>(),
            "alpha_deg" => r.iter().map(|r| r.alpha_deg).collect::<Vec<_>>(),
            "x_mm" => r.iter().map(|r| r.x_mm).collect::<Vec<_>>(),
            "y_mm" => r.iter().map(|r| r.y_mm).collect::<Vec<_>>(),
            "alpha_sd_deg" => r.iter().map(|r| r.alpha_sd_deg).collect::<Vec<_>>(),
            "x_sd_mm" => r.iter().map(|r| r.x_sd_mm).collect::<Vec<_>>(),
            "y_sd_mm" => r.iter().map(|r| r.y_sd_mm).collect::<Vec<_>>(),
            "residual_mm" => r.iter().map(|r| r.residual_mm).collect::<Vec<_>>(),
            "markers_found" => r.iter().map(|r| r.markers_found).collect::<Vec<_>>(),
            "ok" => r.iter().map(|r| r.ok).collect::<Vec<_>>(),
        )
        .expect("columns of equal length")
    }

    /// The raw marker points: eight rows per frame.
    pub fn markers_table(&self) -> polars::prelude::DataFrame {
        use polars::prelude::*;
        let m = &self.markers;
        df!(
            "frame" => m.iter().map(|r| r.frame as u32).collect::<Vec<_>>(),
            "marker" => m.iter().map(|r| MARKER_NAMES[r.marker]).collect::<Vec<_>>(),
            "u_px" => m.iter().map(|r| r.u_px).collect::<Vec<_>>(),
            "v_px" => m.iter().map(|r| r.v_px).collect::<Vec<_>>(),
            "x_mm" => m.iter().map(|r| r.x_mm).collect::<Vec<_>>(),
            "y_mm" => m.iter().map(|r| r.y_mm).collect::<Vec<_>>(),
            "found" => m.iter().map(|r| r.found).collect::<Vec<_>>(),
        )
        .expect("columns of equal length")
    }

    /// Writes `angles.*`, `markers.*` and `track.json` into `dir`.
    pub fn write(&self, dir: &Path) -> Result<()> {
        crate::io::write_table(&mut self.table(), dir, "angles")?;
        crate::io::write_table(&mut self.markers_table(), dir, "markers")?;
        crate::io::write_json(&crate::places::RunDir::new(dir).track(), self)
    }
}

impl Track {
    /// The track a run's folder holds: `track.json`, every frame from
    /// `angles.csv` and its marker points from `markers.csv` (eight rows a
    /// frame).
    pub fn load(dir: &Path) -> Result<Track> {
        let path = crate::places::RunDir::new(dir).track();
        if !path.is_file() {
            return Err(Error::bad_file(
                dir,
                "no track.json (is this a results folder of `tracker analyse`?)",
            ));
        }
        let text = crate::io::read_input_text(&path)?;
        let mut track: Track = serde_json::from_str(&text).map_err(|e| {
            Error::bad_file(
                &path,
                format!("not a track file of this tracker (run `tracker analyse` again): {e}"),
            )
        })?;
        let angles = dir.join("angles.csv");
        track.rows = rows(&angles)?;
        if track.rows.len() != track.frames {
            return Err(Error::bad_file(
                &angles,
                format!(
                    "{} rows for the {} frames of {}: the file is cut short or another run's (run `tracker analyse` again)",
                    track.rows.len(),
                    track.frames,
                    path.display()
                ),
            ));
        }
        track.markers = markers(&dir.join("markers.csv"), track.rows.len())?;
        Ok(track)
    }
}

/// The frames of `angles.csv`.
fn rows(path: &Path) -> Result<Vec<Row>> {
    let df = read_csv(path)?.into_inner();
    let col = |n: &str| f64_column_or_nan(&df, n, path);
    let [frame, t, a, x, y, asd, xsd, ysd, res, found, ok] = [
        "frame",
        "t_s",
        "alpha_deg",
        "x_mm",
        "y_mm",
        "alpha_sd_deg",
        "x_sd_mm",
        "y_sd_mm",
        "residual_mm",
        "markers_found",
        "ok",
    ]
    .map(col);
    let [frame, t, a, x, y, asd, xsd, ysd, res, found, ok] =
        [frame?, t?, a?, x?, y?, asd?, xsd?, ysd?, res?, found?, ok?];
    Ok((0..t.len())
        .map(|i| Row {
            frame: frame[i] as usize,
            t_s: t[i],
            alpha_deg: a[i],
            x_mm: x[i],
            y_mm: y[i],
            alpha_sd_deg: asd[i],
            x_sd_mm: xsd[i],
            y_sd_mm: ysd[i],
            residual_mm: res[i],
            markers_found: found[i] as u32,
            ok: ok[i] > 0.5,
        })
        .collect())
}

/// The marker points of `markers.csv`: eight rows for each of `frames`.
fn markers(path: &Path, frames: usize) -> Result<Vec<MarkerRow>> {
    let df = read_csv(path)?.into_inner();
    let col = |n: &str| f64_column_or_nan(&df, n, path);
    let names = str_column(&df, "marker", path)?;
    let [frame, u, v, x, y, found] = ["frame", "u_px", "v_px", "x_mm", "y_mm", "found"].map(col);
    let [frame, u, v, x, y, found] = [frame?, u?, v?, x?, y?, found?];
    if frame.len() != 8 * frames {
        return Err(Error::bad_file(
            path,
            format!(
                "{} rows for {frames} frames (eight per frame expected)",
                frame.len()
            ),
        ));
    }
    (0..frame.len())
        .map(|i| {
            let marker = MARKER_NAMES
                .iter()
                .position(|n| *n == names[i])
                .ok_or_else(|| {
                    Error::bad_file(path, format!("row {}: no marker '{}'", i + 1, names[i]))
                })?;
            Ok(MarkerRow {
                frame: frame[i] as usize,
                marker,
                u_px: u[i],
                v_px: v[i],
                x_mm: x[i],
                y_mm: y[i],
                found: found[i] > 0.5,
            })
        })
        .collect()
}
