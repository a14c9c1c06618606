//! The arguments of `tracker selfsense fit|predict`.

use super::model::ModelCommon;
use clap::{Args, Subcommand};
use std::path::PathBuf;
use tracker::params::RunId;
use tracker::signal::Columns;

#[derive(Args)]
pub(crate) struct SelfsenseArgs {
    #[command(subcommand)]
    pub(crate) action: Action,
}

/// The capacitance log's columns.
#[derive(Args, Clone)]
pub(crate) struct LogColumns {
    /// Column names of the capacitance log: time (s), left roll, right roll (pF).
    #[arg(long, default_value = "t_s,c_left_pF,c_right_pF")]
    pub(crate) capacitance_columns: Columns,
    /// The capacitance columns' unit: pF, nF, fF or uF. A log that fits
    /// the map only in another unit is refused, naming it.
    #[arg(long, default_value = "pF", value_parser = capacitance_unit)]
    pub(crate) capacitance_unit: tracker::selfsense::CapacitanceUnit,
}

fn capacitance_unit(s: &str) -> Result<tracker::selfsense::CapacitanceUnit, String> {
    tracker::selfsense::CapacitanceUnit::parse(s.trim()).ok_or_else(|| {
        format!(
            "'{s}': expected one of {}",
            tracker::selfsense::CapacitanceUnit::names()
        )
    })
}

#[derive(Subcommand)]
pub(crate) enum Action {
    /// Fit the map from the rolls' capacitances to the angle on a
    /// campaign's results (`tracker batch`): <out>/selfsense/.
    Fit {
        /// The campaign's results folder.
        out: PathBuf,
        /// Folder of the runs' capacitance logs (<run>.csv). Default:
        /// capacitance/ in each run's campaign folder (above runs/, or the
        /// video's own folder).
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
        /// Replace a prediction made from another log of the same name (by
        /// content).
        #[arg(long)]
        force: bool,
        #[command(flatten)]
        columns: LogColumns,
    },
}
