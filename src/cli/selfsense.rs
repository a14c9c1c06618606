//! `tracker selfsense fit|predict`: the arguments, and the results printed.

use super::model_args::ModelCommon;
use super::progress::{log, Bar};
use anyhow::Result;
use clap::{Args, Subcommand};
use std::path::PathBuf;
use tracker::params::RunId;
use tracker::selfsense::RollGeometry;
use tracker::signal::Columns;

#[derive(Args)]
pub(super) struct SelfsenseArgs {
    #[command(subcommand)]
    action: Action,
}

/// The capacitance log's columns.
#[derive(Args, Clone)]
struct LogColumns {
    /// Column names of the capacitance log: time (s), left roll, right roll (pF).
    #[arg(long, default_value = "t_s,c_left_pF,c_right_pF")]
    capacitance_columns: Columns,
}

#[derive(Subcommand)]
enum Action {
    /// Fit the map from the rolls' capacitances to the angle on a
    /// campaign's results (`tracker batch`): <out>/selfsense/.
    Fit {
        /// The campaign's results folder.
        out: PathBuf,
        /// Folder of the runs' capacitance logs (<run>.csv). Default: each
        /// run's capacitance/ folder beside its video's folder.
        #[arg(long)]
        capacitance: Option<PathBuf>,
        #[command(flatten)]
        columns: LogColumns,
        /// The rig's sizes (pivot heights, passive length, roll and beam
        /// lengths) from the model's parameters.
        #[command(flatten)]
        model: ModelCommon,
    },
    /// The angle from a capacitance log alone, with its uncertainty:
    /// <out>/<log's stem>/angles.{parquet,csv}.
    Predict {
        /// The capacitance log (CSV).
        log: PathBuf,
        /// The map (`tracker selfsense fit` writes <out>/selfsense/map.json).
        #[arg(long)]
        map: PathBuf,
        /// The run's design such as a15c18t135 (default: from the log's name).
        #[arg(long)]
        params: Option<RunId>,
        /// Results folder.
        #[arg(long, default_value = "results/selfsense")]
        out: PathBuf,
        #[command(flatten)]
        columns: LogColumns,
    },
}

pub(super) fn selfsense_cmd(a: &SelfsenseArgs, quiet: bool) -> Result<()> {
    match &a.action {
        Action::Fit {
            out,
            capacitance,
            columns,
            model,
        } => {
            let req = tracker::batch::SelfsenseRequest {
                out: out.clone(),
                logs: capacitance.clone(),
                columns: columns.capacitance_columns.clone(),
                geometry: RollGeometry::of(&model.params()?),
            };
            let bar = Bar::new(0, quiet, "selfsense");
            let done = tracker::batch::selfsense_fit(&req, &|i, n| bar.at(i, n))?;
            bar.finish();
            for why in &done.skipped {
                eprintln!("warning: left out {why}");
            }
            out!("{}", done.calibration.text());
            log(quiet, &format!("wrote {}", done.dir.display()));
        }
        Action::Predict {
            log: path,
            map,
            params,
            out,
            columns,
        } => {
            let req = tracker::pipeline::PredictRequest {
                log: path.clone(),
                columns: columns.capacitance_columns.clone(),
                map: map.clone(),
                design: params.map(|id| id.params),
                out: out.clone(),
            };
            let done = tracker::pipeline::selfsense_predict(&req)?;
            for w in &done.warnings {
                eprintln!("warning: {w}");
            }
            let d = &done.prediction.drift;
            let se = done.map_errors.drift_total_se(d);
            outln!(
                "{}: {} samples; drift {:+.3} ± {:.3} % a minute",
                done.design.name(),
                done.prediction.samples.len(),
                100.0 * d.per_min,
                100.0 * se
            );
            log(quiet, &format!("wrote {}", done.dir.display()));
        }
    }
    Ok(())
}
