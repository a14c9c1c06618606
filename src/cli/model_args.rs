//! The arguments of `tracker model`, and their validation.

use anyhow::{bail, Result};
use clap::{Parser, Subcommand};
use std::path::PathBuf;

#[derive(Parser)]
#[command(args_conflicts_with_subcommands = true)]
pub(super) struct ModelArgs {
    #[command(subcommand)]
    pub(super) action: Option<ModelAction>,
    /// The design, e.g. a15c18t135.
    #[arg(long)]
    pub(super) params: Option<String>,
    #[command(flatten)]
    pub(super) setup: ModelSetup,
}

/// The model's parameters: preset, file, overrides.
#[derive(Parser, Clone)]
pub(super) struct ModelCommon {
    /// Model parameter preset: calibrated (kappa 1.1615) or literal (kappa 1).
    #[arg(long = "preset", default_value = "calibrated")]
    pub(super) model_preset: String,
    /// Override a model parameter: NAME=VALUE (SI units), repeatable.
    #[arg(long = "set")]
    pub(super) sets: Vec<String>,
    /// TOML file of NAME = VALUE model parameter overrides.
    #[arg(long)]
    pub(super) model_file: Option<PathBuf>,
}

/// The model's parameters and where its outputs go.
#[derive(Parser, Clone)]
pub(super) struct ModelSetup {
    #[command(flatten)]
    pub(super) common: ModelCommon,
    /// Output folder for tables and figures.
    #[arg(long, default_value = "results/model")]
    pub(super) out: PathBuf,
}

#[derive(Subcommand)]
pub(super) enum ModelAction {
    /// Predict a grid of designs (default: the campaign's 32 plus c = 27).
    Grid {
        #[command(flatten)]
        setup: ModelSetup,
        /// Top attachment distances c to predict (mm, comma-separated).
        #[arg(long, value_delimiter = ',', default_value = "18,21,24,27,30")]
        c: Vec<f64>,
        /// Base attachment distances a (mm, comma-separated).
        #[arg(long, value_delimiter = ',', default_value = "15,18")]
        a: Vec<f64>,
        /// Beam thicknesses t_B (mm, comma-separated).
        #[arg(long, value_delimiter = ',', default_value = "1.35,1.40,1.45,1.50")]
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
        #[arg(long)]
        free: String,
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
        params: String,
        /// Angle range (degrees): FROM,TO.
        #[arg(
            long,
            value_delimiter = ',',
            num_args = 2,
            allow_negative_numbers = true,
            default_value = "-25,25"
        )]
        range: Vec<f64>,
        /// Angle step (degrees).
        #[arg(long, default_value_t = 0.25)]
        step: f64,
    },
    /// Search for the largest reversible peak within limits.
    Optimise {
        #[command(flatten)]
        setup: ModelSetup,
        /// Range of a searched (mm): MIN,MAX.
        #[arg(long, value_delimiter = ',', num_args = 1..=2, default_value = "12,20")]
        a_range: Vec<f64>,
        /// Range of c searched (mm): MIN,MAX.
        #[arg(long, value_delimiter = ',', num_args = 1..=2, default_value = "15,32")]
        c_range: Vec<f64>,
        /// Range of t_B searched (mm): MIN,MAX.
        #[arg(long, value_delimiter = ',', num_args = 1..=2, default_value = "1.25,1.60")]
        t_range: Vec<f64>,
        /// Grid step of a and c (mm).
        #[arg(long, default_value_t = 1.0)]
        step: f64,
        /// Grid step of t_B (mm).
        #[arg(long, default_value_t = 0.05)]
        t_step: f64,
        /// Largest roll strain allowed (stretch - 1).
        #[arg(long, default_value_t = 0.5)]
        max_strain: f64,
        /// Largest electric field allowed (V/um).
        #[arg(long, default_value_t = 80.0)]
        max_field: f64,
        /// Only designs that hold their angle without power.
        #[arg(long)]
        require_bistable: bool,
    },
}

impl ModelCommon {
    /// The model's parameters: the preset, then the file, then `--set`.
    pub(super) fn params(&self) -> Result<(tracker::model::ModelParams, tracker::model::Preset)> {
        Ok(tracker::model::ModelParams::compose(
            &self.model_preset,
            self.model_file.as_deref(),
            &self.sets,
        )?)
    }
}

/// Checks the values of a grid's axis: finite, positive millimetres.
pub(super) fn check_grid(name: &str, v: &[f64]) -> Result<()> {
    if let Some(x) = v.iter().find(|x| !(x.is_finite() && **x > 0.0)) {
        bail!("{name}: {x} is not a positive number of millimetres");
    }
    Ok(())
}

impl ModelAction {
    /// The search of `model optimise`, its ranges and steps checked.
    pub(super) fn search(&self) -> Result<tracker::model::Search> {
        let ModelAction::Optimise {
            a_range,
            c_range,
            t_range,
            step,
            t_step,
            max_strain,
            max_field,
            require_bistable,
            ..
        } = self
        else {
            bail!("not an optimise action");
        };
        for (name, v) in [("--step", *step), ("--t-step", *t_step)] {
            if !(v.is_finite() && v > 0.0) {
                bail!("{name} must be a positive number of millimetres, not {v}");
            }
        }
        for (name, v) in [("--max-strain", *max_strain), ("--max-field", *max_field)] {
            if !(v.is_finite() && v > 0.0) {
                bail!("{name} must be a positive number, not {v}");
            }
        }
        for (name, r) in [
            ("--a-range", a_range),
            ("--c-range", c_range),
            ("--t-range", t_range),
        ] {
            if r.len() != 2 || !(r[0].is_finite() && r[1].is_finite() && r[0] > 0.0 && r[0] <= r[1])
            {
                bail!("{name}: expected MIN,MAX with 0 < MIN <= MAX");
            }
        }
        let count = |(lo, hi): (f64, f64), st: f64| ((hi - lo) / st).round() + 1.0;
        let designs = count((a_range[0], a_range[1]), *step)
            * count((c_range[0], c_range[1]), *step)
            * count((t_range[0], t_range[1]), *t_step);
        // Each design is a full up/down sweep (a few ms): a million would
        // take hours.
        if designs > 100_000.0 {
            bail!("the search would solve {designs:.0} designs; at most 100000 (larger --step or --t-step, or narrower ranges)");
        }
        Ok(tracker::model::Search {
            a_mm: (a_range[0], a_range[1]),
            c_mm: (c_range[0], c_range[1]),
            t_mm: (t_range[0], t_range[1]),
            step_mm: *step,
            t_step_mm: *t_step,
            max_strain: *max_strain,
            max_field_v_per_um: *max_field,
            require_bistable: *require_bistable,
        })
    }
}
