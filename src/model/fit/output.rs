//! A finished fit in words and files: the RMS before and after, the
//! terminal's text, `fit.json`, `fit_runs.*` and `fitted.toml`.

use super::super::{ModelParams, Prediction};
use super::free::get;
use super::Fit;
use crate::error::Result;
use std::path::Path;

impl Fit {
    /// RMS of measured minus predicted plateau (degrees), before and after.
    pub fn rms_plateau(&self) -> (f64, f64) {
        let rms = |p: &[Prediction]| {
            let s: f64 = self
                .runs
                .iter()
                .zip(p)
                .map(|(o, q)| (o.plateau_deg - q.peak_magnitude()).powi(2))
                .sum();
            (s / self.runs.len() as f64).sqrt()
        };
        (rms(&self.before), rms(&self.after))
    }

    /// RMS of measured minus predicted held angle (degrees), before and
    /// after.
    pub fn rms_held(&self) -> (f64, f64) {
        let rms = |p: &[Prediction]| {
            let d: Vec<f64> = self
                .runs
                .iter()
                .zip(p)
                .filter(|(o, _)| o.held_deg.is_finite())
                .map(|(o, q)| (o.held_deg - q.held_magnitude()).powi(2))
                .collect();
            (d.iter().sum::<f64>() / d.len().max(1) as f64).sqrt()
        };
        (rms(&self.before), rms(&self.after))
    }

    /// Runs whose class the model predicts right, before and after.
    pub fn classes_right(&self) -> (usize, usize) {
        let right = |p: &[Prediction]| {
            self.runs
                .iter()
                .zip(p)
                .filter(|(o, q)| o.class == q.class)
                .count()
        };
        (right(&self.before), right(&self.after))
    }

    /// One row per run used: measured, predicted before and after, and
    /// the residuals.
    pub fn runs_table(&self) -> polars::prelude::DataFrame {
        use polars::prelude::*;
        let f = |g: &dyn Fn(usize) -> f64| (0..self.runs.len()).map(g).collect::<Vec<f64>>();
        let s = |g: &dyn Fn(usize) -> String| (0..self.runs.len()).map(g).collect::<Vec<String>>();
        let (o, b, a) = (&self.runs, &self.before, &self.after);
        df!(
            "run" => s(&|i| o[i].run.clone()),
            "a_mm" => f(&|i| o[i].params.a_mm),
            "c_mm" => f(&|i| o[i].params.c_mm),
            "t_mm" => f(&|i| o[i].params.t_mm),
            "class" => s(&|i| o[i].class.as_str().into()),
            "plateau_deg" => f(&|i| o[i].plateau_deg),
            "held_deg" => f(&|i| o[i].held_deg),
            "sd_deg" => f(&|i| o[i].sd_deg),
            "before_plateau_deg" => f(&|i| b[i].peak_magnitude()),
            "before_held_deg" => f(&|i| b[i].held_magnitude()),
            "before_class" => s(&|i| b[i].class.as_str().into()),
            "after_plateau_deg" => f(&|i| a[i].peak_magnitude()),
            "after_held_deg" => f(&|i| a[i].held_magnitude()),
            "after_class" => s(&|i| a[i].class.as_str().into()),
            "before_plateau_diff_deg" => f(&|i| o[i].plateau_deg - b[i].peak_magnitude()),
            "after_plateau_diff_deg" => f(&|i| o[i].plateau_deg - a[i].peak_magnitude()),
            "before_held_diff_deg" => f(&|i| o[i].held_deg - b[i].held_magnitude()),
            "after_held_diff_deg" => f(&|i| o[i].held_deg - a[i].held_magnitude()),
        )
        .expect("columns of equal length")
    }

    /// The fit as text: parameters with standard errors, correlations,
    /// RMS and classes before and after, warnings.
    pub fn describe(&self) -> String {
        let mut s = format!(
            "model fit to {} runs ({} measurements; {}), {} iterations, {} campaign evaluations\n",
            self.runs.len(),
            self.runs.len() + self.runs.iter().filter(|r| r.held_deg.is_finite()).count(),
            if self.weighted {
                "weighted by each run's plateau sd"
            } else {
                "equal weights"
            },
            self.iterations,
            self.evaluations
        );
        let start = get(&self.start, &self.free);
        s += "parameter          start          fitted      std error\n";
        for (k, f) in self.free.iter().enumerate() {
            s += &format!(
                "{:<10} {:>14.6e} {:>14.6e} {:>14.3e}\n",
                f.param.name(),
                start[k],
                self.values[k],
                self.std_errors[k]
            );
        }
        if self.free.len() > 1 {
            s += "correlation\n";
            for (k, f) in self.free.iter().enumerate() {
                s += &format!("{:<10}", f.param.name());
                for c in &self.correlation[k] {
                    s += &format!(" {c:+8.4}");
                }
                s += "\n";
            }
        }
        let (pb, pa) = self.rms_plateau();
        let (hb, ha) = self.rms_held();
        let (cb, ca) = self.classes_right();
        s += &format!(
            "RMS plateau residual {pb:.3} -> {pa:.3} deg; held {hb:.3} -> {ha:.3} deg; classes right {cb} -> {ca} of {}; reduced chi-square {:.3}\n",
            self.runs.len(),
            self.reduced_chi2
        );
        for (run, why) in &self.excluded {
            s += &format!("left out: {run} ({why})\n");
        }
        for w in &self.warnings {
            s += &format!("warning: {w}\n");
        }
        s
    }
}

/// What `fit.json` holds.
#[derive(serde::Serialize)]
struct FitJson<'a> {
    free: Vec<FreeJson<'a>>,
    correlation: &'a [Vec<f64>],
    runs: usize,
    excluded: Vec<ExcludedJson<'a>>,
    weighted: bool,
    rms_plateau_before_deg: f64,
    rms_plateau_after_deg: f64,
    rms_held_before_deg: f64,
    rms_held_after_deg: f64,
    classes_right_before: usize,
    classes_right_after: usize,
    reduced_chi2: f64,
    iterations: usize,
    evaluations: usize,
    seconds: f64,
    warnings: &'a [String],
    start: &'a ModelParams,
    fitted: &'a ModelParams,
    provenance: &'a crate::io::Provenance,
}

#[derive(serde::Serialize)]
struct FreeJson<'a> {
    name: &'a str,
    start: f64,
    fitted: f64,
    std_error: f64,
    lo: f64,
    hi: f64,
}

#[derive(serde::Serialize)]
struct ExcludedJson<'a> {
    run: &'a str,
    reason: &'a str,
}

impl Fit {
    /// Writes `fit.json`, `fit_runs.{parquet,csv}` and `fitted.toml` (every
    /// parameter, for `--model-file`) in `dir`.
    pub fn write(
        &self,
        dir: &Path,
        seconds: f64,
        provenance: &crate::io::Provenance,
    ) -> Result<()> {
        let start = get(&self.start, &self.free);
        let (pb, pa) = self.rms_plateau();
        let (hb, ha) = self.rms_held();
        let (cb, ca) = self.classes_right();
        let json = FitJson {
            free: self
                .free
                .iter()
                .enumerate()
                .map(|(k, f)| FreeJson {
                    name: f.param.name(),
                    start: start[k],
                    fitted: self.values[k],
                    std_error: self.std_errors[k],
                    lo: f.lo,
                    hi: f.hi,
                })
                .collect(),
            correlation: &self.correlation,
            runs: self.runs.len(),
            excluded: self
                .excluded
                .iter()
                .map(|(run, reason)| ExcludedJson { run, reason })
                .collect(),
            weighted: self.weighted,
            rms_plateau_before_deg: pb,
            rms_plateau_after_deg: pa,
            rms_held_before_deg: hb,
            rms_held_after_deg: ha,
            classes_right_before: cb,
            classes_right_after: ca,
            reduced_chi2: self.reduced_chi2,
            iterations: self.iterations,
            evaluations: self.evaluations,
            seconds,
            warnings: &self.warnings,
            start: &self.start,
            fitted: &self.fitted,
            provenance,
        };
        crate::io::write_json(&dir.join("fit.json"), &json)?;
        crate::io::write_table(&mut self.runs_table(), dir, "fit_runs")?;
        let mut header = format!(
            "Model parameters fitted by: {}\n",
            provenance.command.join(" ")
        );
        for (k, f) in self.free.iter().enumerate() {
            header += &format!(
                "{} = {:e} +- {:e} (from {:e})\n",
                f.param.name(),
                self.values[k],
                self.std_errors[k],
                start[k]
            );
        }
        header +=
            "Every parameter follows, so that --model-file gives this model whatever the preset.";
        crate::io::write_bytes(
            &dir.join("fitted.toml"),
            self.fitted.to_toml(&header).as_bytes(),
        )
    }
}
