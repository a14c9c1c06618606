//! The arguments of `tracker model`.

use super::values::{range_within, span_within, within};
use clap::{Parser, Subcommand};
use std::path::PathBuf;
use tracker::model::fit::FreeSpec;
use tracker::model::{Assignment, ModelParams, Preset};
use tracker::params::RunParams;

#[derive(Parser)]
#[command(args_conflicts_with_subcommands = true)]
pub(crate) struct ModelArgs {
    #[command(subcommand)]
    pub(crate) action: Option<ModelAction>,
    /// The design, e.g. a15c18t135.
    #[arg(long)]
    pub(crate) params: Option<RunParams>,
    #[command(flatten)]
    pub(crate) setup: ModelSetup,
}

/// The model's parameters: preset, file, overrides.
#[derive(Parser, Clone)]
pub(crate) struct ModelCommon {
    /// Model parameter preset: calibrated (kappa 1.1615) or literal (kappa 1).
    #[arg(long = "preset", default_value = "calibrated")]
    pub(crate) preset: Preset,
    /// Override a model parameter: NAME=VALUE (SI units), repeatable.
    #[arg(long = "set")]
    pub(crate) sets: Vec<Assignment>,
    /// TOML file of NAME = VALUE model parameter overrides.
    #[arg(long)]
    pub(crate) model_file: Option<PathBuf>,
}

impl ModelCommon {
    /// The model's parameters: the preset, then the file, then `--set`.
    pub(crate) fn params(&self) -> tracker::Result<tracker::io::Loaded<ModelParams>> {
        ModelParams::compose(self.preset, self.model_file.as_deref(), &self.sets)
    }
}

/// The model's parameters and where its outputs go.
#[derive(Parser, Clone)]
pub(crate) struct ModelSetup {
    #[command(flatten)]
    pub(crate) common: ModelCommon,
    /// Output folder for tables and figures.
    #[arg(long, default_value = "results/model")]
    pub(crate) out: PathBuf,
}

#[derive(Subcommand)]
pub(crate) enum ModelAction {
    /// Predict a grid of designs (default: the campaign's 32 plus c = 27).
    Grid {
        #[command(flatten)]
        setup: ModelSetup,
        /// Top attachment distances c to predict (mm, comma-separated).
        #[arg(long, value_delimiter = ',', default_value = "18,21,24,27,30", value_parser = within(1.0, 1000.0, " mm"))]
        c: Vec<f64>,
        /// Base attachment distances a (mm, comma-separated).
        #[arg(long, value_delimiter = ',', default_value = "15,18", value_parser = within(1.0, 1000.0, " mm"))]
        a: Vec<f64>,
        /// Beam thicknesses t_B (mm, comma-separated).
        #[arg(long, value_delimiter = ',', default_value = "1.35,1.40,1.45,1.50", value_parser = within(0.05, 20.0, " mm"))]
        t: Vec<f64>,
    },
    /// Fit model parameters to a campaign's measured plateaus and held
    /// angles (weighted least squares), with standard errors and
    /// correlations; writes fitted.toml for --model-file.
    Fit {
        /// The campaign table, campaign.parquet or campaign.csv as batch
        /// writes it.
        campaign: PathBuf,
        /// Parameters to fit, comma-separated: NAME, or NAME=LO:HI (SI
        /// units; default bounds a quarter to four times the start), e.g.
        /// kappa,E_B=1e9:3e9,l_cr.
        #[arg(long, value_delimiter = ',', required = true)]
        free: Vec<FreeSpec>,
        /// The starting model.
        #[command(flatten)]
        common: ModelCommon,
        /// Output folder (default: fit/ beside the campaign table).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// The moment that holds each angle at 0 V (tip angle held, beam
    /// shape free: what a displacement-controlled rope traces), with its
    /// stiffness regions.
    Moment {
        #[command(flatten)]
        setup: ModelSetup,
        /// The design, e.g. a18c24t140.
        #[arg(long)]
        params: RunParams,
        /// Angle range (degrees): FROM,TO.
        #[arg(long, allow_hyphen_values = true, default_value = "-25,25", value_parser = span_within(-90.0, 90.0, " deg"))]
        range: (f64, f64),
        /// Angle step (degrees).
        #[arg(long, default_value_t = 0.25, value_parser = within(0.001, 10.0, " deg"))]
        step: f64,
    },
    /// Search for the largest reversible peak within limits.
    Optimise {
        #[command(flatten)]
        setup: ModelSetup,
        #[command(flatten)]
        search: SearchArgs,
    },
}

/// The search of `model optimise`.
#[derive(Parser, Clone)]
pub(crate) struct SearchArgs {
    /// Range of a searched (mm): MIN,MAX.
    #[arg(long, default_value = "12,20", value_parser = range_within(1.0, 1000.0, " mm"))]
    a_range: (f64, f64),
    /// Range of c searched (mm): MIN,MAX.
    #[arg(long, default_value = "15,32", value_parser = range_within(1.0, 1000.0, " mm"))]
    c_range: (f64, f64),
    /// Range of t_B searched (mm): MIN,MAX.
    #[arg(long, default_value = "1.25,1.60", value_parser = range_within(0.05, 20.0, " mm"))]
    t_range: (f64, f64),
    /// Grid step of a and c (mm).
    #[arg(long, default_value_t = 1.0, value_parser = within(0.01, 100.0, " mm"))]
    step: f64,
    /// Grid step of t_B (mm).
    #[arg(long, default_value_t = 0.05, value_parser = within(0.001, 10.0, " mm"))]
    t_step: f64,
    /// Largest roll strain allowed (stretch - 1).
    #[arg(long, default_value_t = 0.5, value_parser = within(0.001, 10.0, ""))]
    max_strain: f64,
    /// Largest electric field allowed (V/um).
    #[arg(long, default_value_t = 80.0, value_parser = within(0.1, 1000.0, " V/um"))]
    max_field: f64,
    /// Only designs that hold their angle without power.
    #[arg(long)]
    require_bistable: bool,
}

impl SearchArgs {
    /// The search; the library checks its ranges and size.
    pub(crate) fn search(&self) -> tracker::model::Search {
        tracker::model::Search {
            a_mm: self.a_range,
            c_mm: self.c_range,
            t_mm: self.t_range,
            step_mm: self.step,
            t_step_mm: self.t_step,
            max_strain: self.max_strain,
            max_field_v_per_um: self.max_field,
            require_bistable: self.require_bistable,
        }
    }
}
