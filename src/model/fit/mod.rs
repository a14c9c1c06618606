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

mod free;
mod output;
mod problem;

pub use free::{free_parameters, Free, FreeSpec};

use super::{ModelParams, Prediction};
use crate::error::{Error, Result};
use crate::params::RunParams;
use crate::protocol::Stability;
use free::{get, with};
use problem::{uncertainty, Problem};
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
