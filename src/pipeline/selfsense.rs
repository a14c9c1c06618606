//! `tracker selfsense predict`: a capacitance log and a map into the angle
//! at every sample, with its standard error (`<out>/<log's stem>/`:
//! `angles.{parquet,csv}` and `prediction.json`, written whole).

use crate::error::{Error, Result};
use crate::io::Loaded;
use crate::params::RunParams;
use crate::selfsense::{predict, propagate, AnglePrediction, CapacitanceLog, Map, MapUncertainty};
use crate::signal::Columns;
use serde::Serialize;
use std::path::{Path, PathBuf};

/// What to predict.
#[derive(Debug, Clone)]
pub struct PredictRequest {
    pub log: PathBuf,
    pub columns: Columns,
    /// The log's capacitance unit (pF unless stated).
    pub unit: crate::selfsense::CapacitanceUnit,
    pub map: PathBuf,
    /// The design; default: from the log's file name.
    pub design: Option<RunParams>,
    /// Results folder; the outputs go into `<out>/<log's stem>/`.
    pub out: PathBuf,
    /// Whether a prediction made from another log of the same stem may be
    /// replaced (`--force`).
    pub force: bool,
}

/// The prediction, its warnings and where it was written.
pub struct Predicted {
    pub prediction: AnglePrediction,
    /// What the map's own errors move it by.
    pub map_errors: MapUncertainty,
    pub design: RunParams,
    pub warnings: Vec<String>,
    pub dir: PathBuf,
}

/// `prediction.json`: what the angles came from.
#[derive(Serialize)]
struct Record<'a> {
    log: String,
    map: String,
    run: String,
    samples: usize,
    drift_per_min: f64,
    drift_se_per_min: f64,
    drift_noise_se_per_min: f64,
    drift_map_se_per_min: f64,
    warnings: &'a [String],
    provenance: crate::io::Provenance,
}

/// Predicts the angle of every sample of the log and writes it, under the
/// results folder's lock; a prediction made from another log of the same
/// stem is replaced only with `force`. A log the map cannot read (its
/// columns swapped, another unit, other rolls: `selfsense::implausible`)
/// is refused, naming the likely cause.
pub fn selfsense_predict(req: &PredictRequest) -> Result<Predicted> {
    let map = Map::load(&req.map)?;
    let design = match req.design {
        Some(d) => d,
        None => crate::params::RunId::from_file_name(&req.log)
            .map(|id| id.params)
            .ok_or_else(|| {
                Error::log(
                    &req.log,
                    "its name gives no design (a15c18t135...): give the run's parameters",
                )
            })?,
    };
    let log = CapacitanceLog::load(&req.log, &req.columns)?.map(|l| l.in_unit(req.unit));
    let warnings: Vec<String> = map.range_warning(&design).into_iter().collect();
    let rolls = map.rolls(&design);
    let prediction = predict(&map, &rolls, &log);
    if let Some(why) = crate::selfsense::implausible(&map, &rolls, &log, &prediction, req.unit.name)
    {
        return Err(Error::log(log.path(), why));
    }
    let map_errors = propagate(&map, &rolls, &log);
    let stem = req
        .log
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| design.name());
    let held = crate::io::FolderLock::shared(&req.out)?;
    let run = held.run(&stem)?;
    let record = super::replace::Record {
        file: "prediction.json",
        key: "log",
    };
    super::replace::check(&run, record, log.input(), req.force)?;
    let dir = run.dir().to_path_buf();
    let staged = crate::io::StagedDir::new(&dir)?;
    write(
        staged.path(),
        (&log, &map),
        &design,
        (&prediction, &map_errors),
        &warnings,
    )?;
    staged.commit()?;
    Ok(Predicted {
        prediction,
        map_errors,
        design,
        warnings,
        dir,
    })
}

fn write(
    dir: &Path,
    (log, map): (&Loaded<CapacitanceLog>, &Loaded<Map>),
    design: &RunParams,
    (p, m): (&AnglePrediction, &MapUncertainty),
    warnings: &[String],
) -> Result<()> {
    use polars::prelude::*;
    let s = &p.samples;
    let mut df = df!(
        "t_s" => s.iter().map(|e| e.t_s).collect::<Vec<_>>(),
        "alpha_deg" => s.iter().map(|e| e.alpha_deg).collect::<Vec<_>>(),
        "alpha_se_deg" => s.iter().map(|e| e.se_deg).collect::<Vec<_>>(),
        "alpha_map_se_deg" => &m.alpha_se_deg,
    )
    .expect("columns of equal length");
    crate::io::write_table_as(&mut df, dir, "angles", "<log>/angles")?;
    let record = Record {
        log: log.origin().stored(),
        map: map.origin().stored(),
        run: design.name(),
        samples: s.len(),
        drift_per_min: p.drift.per_min,
        drift_se_per_min: m.drift_total_se(&p.drift),
        drift_noise_se_per_min: p.drift.se_per_min,
        drift_map_se_per_min: m.drift_se_per_min,
        warnings,
        provenance: crate::io::Provenance::new(vec![log.input(), map.input()], None),
    };
    crate::io::write_json(&dir.join("prediction.json"), &record)
}
