//! `tracker model fit`: chosen model parameters fitted to a measured
//! campaign's plateaus and held angles by weighted least squares
//! (Levenberg–Marquardt within bounds), with standard errors and
//! correlations from the Jacobian at the optimum.
//!
//! The class enters as a penalty through the held angle, not as a
//! constraint: the held angle is the class's continuous measure (zero for
//! a mono-stable design, the second state's angle for a bi-stable one), so
//! a parameter set that puts a run in the wrong class pays in proportion
//! to how far its held angle is off. A hard constraint would cut the
//! parameter space into pieces with edges where the Jacobian is undefined,
//! and a single misjudged run would leave no feasible set at all.

use super::{predict_all, Assignment, ModelParams, Param, Prediction};
use crate::error::{Error, Result};
use crate::params::RunParams;
use crate::protocol::Stability;
use nalgebra::{DMatrix, DVector};
use std::path::Path;

/// One run's measurement, as the campaign table gives it.
#[derive(Debug, Clone, PartialEq)]
pub struct Observed {
    pub run: String,
    pub params: RunParams,
    pub class: Stability,
    /// Mean plateau magnitude of the sides measured (degrees).
    pub plateau_deg: f64,
    /// Mean held angle on the pushed side (degrees).
    pub held_deg: f64,
    /// Standard deviation of one run's plateau (activation spread and
    /// measurement combined), NaN when the table has none.
    pub sd_deg: f64,
}

/// A free parameter and its bounds (SI units).
#[derive(Debug, Clone, PartialEq)]
pub struct Free {
    pub param: Param,
    pub lo: f64,
    pub hi: f64,
}

/// A parameter to fit as asked for: `NAME`, or `NAME=LO:HI`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FreeSpec {
    pub param: Param,
    pub bounds: Option<(f64, f64)>,
}

impl std::str::FromStr for FreeSpec {
    type Err = Error;

    fn from_str(item: &str) -> Result<FreeSpec> {
        let (name, bounds) = match item.split_once('=') {
            Some((n, b)) => (n, Some(b)),
            None => (item, None),
        };
        let param: Param = name.parse()?;
        if param.is_count().is_some() {
            return Err(Error::invalid(param.name(), "a whole number, not fitted"));
        }
        let bounds = match bounds {
            None => None,
            Some(b) => {
                let parse = |s: &str| s.trim().parse::<f64>().ok().filter(|x| x.is_finite());
                match b.split_once(':').map(|(l, h)| (parse(l), parse(h))) {
                    Some((Some(l), Some(h))) if l < h => Some((l, h)),
                    _ => {
                        return Err(Error::invalid(
                            format!("{}={b}", param.name()),
                            "expected LO:HI with LO < HI",
                        ))
                    }
                }
            }
        };
        Ok(FreeSpec { param, bounds })
    }
}

/// The smallest standard deviation a run is weighted by (degrees): below
/// it a run's weight would rest on noise the tracker does not resolve.
pub const SD_FLOOR_DEG: f64 = 0.02;

/// Correlation above which two free parameters are reported as not
/// separately identified.
pub const CORRELATION_WARN: f64 = 0.95;

/// The fit's result.
#[derive(Debug, Clone)]
pub struct Fit {
    pub start: ModelParams,
    pub fitted: ModelParams,
    pub free: Vec<Free>,
    /// Fitted values and standard errors of the free parameters.
    pub values: Vec<f64>,
    pub std_errors: Vec<f64>,
    /// Correlation matrix of the free parameters (row-major).
    pub correlation: Vec<Vec<f64>>,
    /// Runs used (the unclear ones are not).
    pub runs: Vec<Observed>,
    /// Runs left out, with why.
    pub excluded: Vec<(String, String)>,
    pub before: Vec<Prediction>,
    pub after: Vec<Prediction>,
    /// Whether each run's weights came from its own sd (else equal).
    pub weighted: bool,
    /// Weighted sum of squares divided by its degrees of freedom, at the
    /// optimum.
    pub reduced_chi2: f64,
    pub iterations: usize,
    /// Model evaluations of the whole campaign.
    pub evaluations: usize,
    pub warnings: Vec<String>,
}

/// The free parameters with their bounds: those given, else a quarter to
/// four times the start. A parameter named twice, one that starts at zero
/// without bounds, or a start outside its bounds is refused.
pub fn free_parameters(specs: &[FreeSpec], start: &ModelParams) -> Result<Vec<Free>> {
    let mut free: Vec<Free> = Vec::new();
    for spec in specs {
        let (param, name) = (spec.param, spec.param.name());
        let v = start.get(param);
        if free.iter().any(|f| f.param == param) {
            return Err(Error::invalid(name, "given twice"));
        }
        if let Some(why) = not_fitted(param) {
            return Err(Error::invalid(format!("--free {name}"), why));
        }
        let (lo, hi) = match spec.bounds {
            Some(b) => b,
            None if v > 0.0 => (v / 4.0, v * 4.0),
            None => {
                return Err(Error::invalid(
                    name,
                    format!("it starts at {v}, so it needs bounds: {name}=LO:HI"),
                ))
            }
        };
        if !(lo..=hi).contains(&v) {
            return Err(Error::invalid(
                name,
                format!("its start {v} is outside its bounds {lo}:{hi}"),
            ));
        }
        // Both bounds must be a model: a negative kappa or a zero length
        // is no parameter set to search.
        for bound in [lo, hi] {
            let mut q = *start;
            q.set(Assignment {
                param,
                value: bound,
            })
            .map_err(|e| Error::invalid(format!("--free {name}={lo}:{hi}"), e.to_string()))?;
        }
        free.push(Free { param, lo, hi });
    }
    if free.is_empty() {
        return Err(Error::invalid(
            "the free parameters",
            "name at least one model parameter to fit, e.g. kappa,E_B",
        ));
    }
    Ok(free)
}

/// Why a parameter is not one to fit, if it is not: the sweep's step
/// (`v_step`), or the experiment's own setting (`v_max`). (The counts,
/// `n` and `segments`, are refused where `--free` is parsed.)
fn not_fitted(param: Param) -> Option<&'static str> {
    match param {
        Param::VStep => {
            Some("a setting of the model's numerics, not a physical parameter: it is not fitted")
        }
        Param::VMax => Some("the experiment's actuation voltage, known: it is not fitted"),
        _ => None,
    }
}

/// A campaign table's rows as a fit can use them: each run once, its
/// design in range, its angles finite and within a half turn, and a
/// classified run with a plateau.
pub fn check_observations(rows: &[Observed], path: &Path) -> Result<()> {
    let bad = |i: usize, o: &Observed, why: String| {
        Error::campaign(path, format!("row {} (run {}): {why}", i + 1, o.run))
    };
    for (i, o) in rows.iter().enumerate() {
        if let Some(j) = rows[..i].iter().position(|p| p.run == o.run) {
            return Err(bad(i, o, format!("the run of row {} again", j + 1)));
        }
        let p = &o.params;
        let unknown = [p.a_mm, p.c_mm, p.t_mm].iter().all(|v| v.is_nan());
        let design = unknown
            || [p.a_mm, p.c_mm].iter().all(|v| (1.0..=1000.0).contains(v))
                && (0.05..=20.0).contains(&p.t_mm);
        if !design {
            return Err(bad(
                i,
                o,
                format!(
                    "a = {} mm, c = {} mm, t = {} mm: expected a and c from 1 to 1000 mm, t from 0.05 to 20 mm",
                    p.a_mm, p.c_mm, p.t_mm
                ),
            ));
        }
        for (name, v) in [
            ("plateau", o.plateau_deg),
            ("held angle", o.held_deg),
            ("plateau sd", o.sd_deg),
        ] {
            if v.is_infinite() || v.abs() > 180.0 {
                return Err(bad(i, o, format!("{name} {v} deg: expected at most 180")));
            }
        }
        if o.class != Stability::Unclear && o.plateau_deg.is_nan() {
            return Err(bad(
                i,
                o,
                format!(
                    "class {} but no plateau angle on either side",
                    o.class.as_str()
                ),
            ));
        }
    }
    Ok(())
}

/// The free parameters' values in `p`.
fn get(p: &ModelParams, free: &[Free]) -> Vec<f64> {
    free.iter().map(|f| p.get(f.param)).collect()
}

/// `p` with the free parameters set to `x`.
fn with(p: &ModelParams, free: &[Free], x: &[f64]) -> Option<ModelParams> {
    let mut q = *p;
    for (f, &value) in free.iter().zip(x) {
        q.set(Assignment {
            param: f.param,
            value,
        })
        .ok()?;
    }
    Some(q)
}

/// The campaign's weighted residuals under parameters `p`: each run's
/// plateau, then each run's held angle, divided by its sd; None when a
/// design has no prediction there.
fn residuals(
    p: &ModelParams,
    runs: &[Observed],
    sd: &[f64],
) -> Option<(DVector<f64>, Vec<Prediction>)> {
    let designs: Vec<RunParams> = runs.iter().map(|r| r.params).collect();
    let preds: Vec<Prediction> = predict_all(p, &designs)
        .into_iter()
        .collect::<std::result::Result<_, _>>()
        .ok()?;
    let n = runs.len();
    let mut r = DVector::zeros(2 * n);
    for (i, (o, q)) in runs.iter().zip(&preds).enumerate() {
        r[i] = (o.plateau_deg - q.peak_magnitude()) / sd[i];
        r[n + i] = if o.held_deg.is_finite() {
            (o.held_deg - q.held_magnitude()) / sd[i]
        } else {
            0.0
        };
    }
    Some((r, preds))
}

/// The runs a fit can use, and those left out with why (unclear, no
/// plateau measured, or the design not known).
fn usable(observed: &[Observed]) -> (Vec<Observed>, Vec<(String, String)>) {
    let mut runs = Vec::new();
    let mut excluded = Vec::new();
    for o in observed {
        if o.params.a_mm.is_nan() {
            excluded.push((o.run.clone(), "design not known".to_string()));
        } else if o.class == Stability::Unclear {
            excluded.push((o.run.clone(), "class unclear".to_string()));
        } else if !o.plateau_deg.is_finite() {
            excluded.push((o.run.clone(), "no plateau measured".to_string()));
        } else {
            runs.push(o.clone());
        }
    }
    (runs, excluded)
}

/// The least-squares problem: free parameters scaled so that each is 1 at
/// its start, within their scaled bounds.
struct Problem<'a> {
    start: &'a ModelParams,
    free: &'a [Free],
    runs: &'a [Observed],
    sd: Vec<f64>,
    x0: Vec<f64>,
    lo: Vec<f64>,
    hi: Vec<f64>,
}

/// Where Levenberg–Marquardt stopped: the scaled point, its residuals
/// and Jacobian, the predictions at the start, and the work done.
struct Minimum {
    u: DVector<f64>,
    r: DVector<f64>,
    jac: DMatrix<f64>,
    before: Vec<Prediction>,
    iterations: usize,
    evaluations: usize,
}

impl Problem<'_> {
    fn unscale(&self, u: &DVector<f64>) -> Vec<f64> {
        u.iter().zip(&self.x0).map(|(a, s)| a * s).collect()
    }

    /// The weighted residuals at scaled point `u`, counted in `evals`.
    fn eval(&self, u: &DVector<f64>, evals: &mut usize) -> Option<(DVector<f64>, Vec<Prediction>)> {
        *evals += 1;
        with(self.start, self.free, &self.unscale(u))
            .and_then(|p| residuals(&p, self.runs, &self.sd))
    }

    /// Central differences, one-sided at a bound.
    fn jacobian(&self, u: &DVector<f64>, rows: usize, evals: &mut usize) -> Option<DMatrix<f64>> {
        let m = u.len();
        let mut j = DMatrix::zeros(rows, m);
        for k in 0..m {
            let h = 1e-4;
            let (mut up, mut dn) = (u.clone(), u.clone());
            up[k] = (u[k] + h).min(self.hi[k]);
            dn[k] = (u[k] - h).max(self.lo[k]);
            let (ru, _) = self.eval(&up, evals)?;
            let (rd, _) = self.eval(&dn, evals)?;
            j.set_column(k, &((ru - rd) / (up[k] - dn[k])));
        }
        Some(j)
    }

    /// Levenberg–Marquardt within the bounds, from every parameter at its
    /// start.
    fn minimise(&self) -> Result<Minimum> {
        let m = self.free.len();
        let mut evals = 0;
        let mut u = DVector::from_element(m, 1.0);
        let (mut r, before) = self.eval(&u, &mut evals).ok_or_else(|| {
            Error::Fit(
                "the starting parameters give no prediction for some run (see tracker model grid)"
                    .into(),
            )
        })?;
        let rows = r.len();
        let mut lambda = 1e-3;
        let mut iterations = 0;
        let mut cost = r.norm_squared();
        let mut jac = self
            .jacobian(&u, rows, &mut evals)
            .ok_or_else(|| Error::Fit("no prediction next to the starting parameters".into()))?;
        for _ in 0..100 {
            iterations += 1;
            let Some((trial, rt)) = self.step(&u, &r, &jac, cost, &mut lambda, &mut evals) else {
                break;
            };
            let moved = (&trial - &u).amax();
            let new_cost = rt.norm_squared();
            let gain = cost - new_cost;
            (u, r, cost) = (trial, rt, new_cost);
            if !(gain > 1e-12 * cost.max(1e-30) && moved > 1e-9) {
                break;
            }
            jac = self
                .jacobian(&u, rows, &mut evals)
                .ok_or_else(|| Error::Fit("no prediction next to the fitted parameters".into()))?;
        }
        Ok(Minimum {
            u,
            r,
            jac,
            before,
            iterations,
            evaluations: evals,
        })
    }

    /// One damped step from `u` that lowers the cost, raising the damping
    /// until one does (None after 30 tries); lowers the damping after it.
    fn step(
        &self,
        u: &DVector<f64>,
        r: &DVector<f64>,
        jac: &DMatrix<f64>,
        cost: f64,
        lambda: &mut f64,
        evals: &mut usize,
    ) -> Option<(DVector<f64>, DVector<f64>)> {
        let m = u.len();
        let jtj = jac.transpose() * jac;
        let g = jac.transpose() * r;
        for _ in 0..30 {
            let mut a = jtj.clone();
            for k in 0..m {
                a[(k, k)] += *lambda * jtj[(k, k)].max(1e-12);
            }
            let Some(step) = a.cholesky().map(|c| -c.solve(&g)) else {
                *lambda *= 10.0;
                continue;
            };
            let trial = DVector::from_fn(m, |k, _| (u[k] + step[k]).clamp(self.lo[k], self.hi[k]));
            match self.eval(&trial, evals) {
                Some((rt, _)) if rt.norm_squared() < cost => {
                    *lambda = (*lambda / 3.0).max(1e-9);
                    return Some((trial, rt));
                }
                _ => *lambda *= 4.0,
            }
        }
        None
    }

    /// The warnings of a fit: free parameters the campaign does not tell
    /// apart, and parameters at a bound.
    fn warnings(&self, u: &DVector<f64>, values: &[f64], correlation: &[Vec<f64>]) -> Vec<String> {
        let (free, m) = (self.free, self.free.len());
        let mut warnings = Vec::new();
        for i in 0..m {
            for j in i + 1..m {
                let c = correlation[i][j];
                if c.is_nan() || c.abs() > CORRELATION_WARN {
                    warnings.push(format!(
                        "{} and {} are correlated {c:+.3}: the campaign does not tell them apart; fix one (or add designs that move them differently)",
                        free[i].param.name(), free[j].param.name()
                    ));
                }
            }
            let at = |b: f64| (u[i] - b).abs() <= 1e-6 * b.abs().max(1e-12);
            if at(self.lo[i]) || at(self.hi[i]) {
                warnings.push(format!(
                    "{} = {:e} is at its bound {}:{}: the optimum may lie beyond it, and its standard error does not hold there",
                    free[i].param.name(), values[i], free[i].lo, free[i].hi
                ));
            }
        }
        warnings
    }
}

/// The covariance of the scaled parameters from the Jacobian at the
/// optimum, scaled by the reduced chi-square: standard errors (unscaled)
/// and the correlation matrix.
fn uncertainty(jac: &DMatrix<f64>, reduced_chi2: f64, x0: &[f64]) -> (Vec<f64>, Vec<Vec<f64>>) {
    let m = x0.len();
    let jtj = jac.transpose() * jac;
    let cov = jtj
        .try_inverse()
        .unwrap_or_else(|| DMatrix::from_element(m, m, f64::NAN))
        * reduced_chi2;
    let std_errors: Vec<f64> = (0..m).map(|k| cov[(k, k)].sqrt() * x0[k]).collect();
    let correlation: Vec<Vec<f64>> = (0..m)
        .map(|i| {
            (0..m)
                .map(|j| cov[(i, j)] / (cov[(i, i)] * cov[(j, j)]).sqrt())
                .collect()
        })
        .collect();
    (std_errors, correlation)
}

/// Fits the free parameters of `start` to the runs. Scaled so that each
/// free parameter is 1 at its start value; central differences for the
/// Jacobian.
pub fn fit(start: &ModelParams, free: &[Free], observed: &[Observed]) -> Result<Fit> {
    let (runs, excluded) = usable(observed);
    let m = free.len();
    let n_res = runs.len() + runs.iter().filter(|r| r.held_deg.is_finite()).count();
    if n_res <= m {
        return Err(Error::Fit(format!(
            "{} usable runs give {n_res} measurements for {m} free parameters; need more measurements than parameters",
            runs.len()
        )));
    }
    let weighted = runs.iter().all(|r| r.sd_deg.is_finite());
    let sd = runs
        .iter()
        .map(|r| {
            if weighted {
                r.sd_deg.max(SD_FLOOR_DEG)
            } else {
                1.0
            }
        })
        .collect();
    let x0 = get(start, free);
    let problem = Problem {
        start,
        free,
        runs: &runs,
        sd,
        lo: free.iter().zip(&x0).map(|(f, s)| f.lo / s).collect(),
        hi: free.iter().zip(&x0).map(|(f, s)| f.hi / s).collect(),
        x0,
    };
    let min = problem.minimise()?;
    let mut evaluations = min.evaluations;
    let (_, after) = problem
        .eval(&min.u, &mut evaluations)
        .expect("the accepted point evaluates");
    let reduced_chi2 = min.r.norm_squared() / (min.r.len() - m) as f64;
    let (std_errors, correlation) = uncertainty(&min.jac, reduced_chi2, &problem.x0);
    let values = problem.unscale(&min.u);
    let mut warnings = problem.warnings(&min.u, &values, &correlation);
    if !weighted {
        warnings.push(
            "the campaign table has no plateau standard deviations: every run weighted equally"
                .into(),
        );
    }
    let fitted = with(start, free, &values).expect("evaluated");
    Ok(Fit {
        start: *start,
        fitted,
        free: free.to_vec(),
        values,
        std_errors,
        correlation,
        excluded,
        before: min.before,
        after,
        weighted,
        reduced_chi2,
        iterations: min.iterations,
        evaluations,
        warnings,
        runs,
    })
}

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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{predict, Preset};

    /// A campaign table made from the model itself, one run unclear and
    /// no standard deviations: the unclear run is left out, the weights
    /// are equal (and said so), and the start is already the optimum.
    #[test]
    fn unclear_runs_are_left_out_and_missing_sds_weigh_equally() {
        let p = ModelParams::preset(Preset::Calibrated);
        let obs: Vec<Observed> = [18.0, 21.0, 24.0, 30.0]
            .iter()
            .enumerate()
            .map(|(k, c)| {
                let d = RunParams {
                    a_mm: 15.0,
                    c_mm: *c,
                    t_mm: 1.35,
                };
                let q = predict(&p, &d).unwrap();
                Observed {
                    run: d.name(),
                    params: d,
                    class: if k == 3 { Stability::Unclear } else { q.class },
                    plateau_deg: q.peak_magnitude(),
                    held_deg: q.held_magnitude(),
                    sd_deg: f64::NAN,
                }
            })
            .collect();
        check_observations(&obs, Path::new("campaign.csv")).unwrap();
        assert_eq!(obs.len(), 4);
        let free = free_parameters(&["kappa".parse().unwrap()], &p).unwrap();
        let f = fit(&p, &free, &obs).unwrap();
        assert_eq!(f.runs.len(), 3);
        assert_eq!(
            f.excluded,
            vec![("a15c30t135".to_string(), "class unclear".to_string())]
        );
        assert!(!f.weighted && f.warnings.iter().any(|w| w.contains("equally")));
        assert!((f.values[0] - p.kappa).abs() < 1e-6, "{}", f.values[0]);
    }
}
