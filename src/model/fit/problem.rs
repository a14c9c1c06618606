//! The least-squares problem: each run's weighted residuals, the
//! Levenberg–Marquardt iteration within the bounds, and the standard
//! errors and correlations from the Jacobian at the optimum.

use super::super::{predict_all, ModelParams, Prediction};
use super::free::with;
use super::{Free, Observed, CORRELATION_WARN};
use crate::error::{Error, Result};
use crate::params::RunParams;
use nalgebra::{DMatrix, DVector};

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

/// The least-squares problem: free parameters scaled so that each is 1 at
/// its start, within their scaled bounds.
pub(super) struct Problem<'a> {
    pub(super) start: &'a ModelParams,
    pub(super) free: &'a [Free],
    pub(super) runs: &'a [Observed],
    pub(super) sd: Vec<f64>,
    pub(super) x0: Vec<f64>,
    pub(super) lo: Vec<f64>,
    pub(super) hi: Vec<f64>,
}

/// Where Levenberg–Marquardt stopped: the scaled point, its residuals
/// and Jacobian, the predictions at the start, and the work done.
pub(super) struct Minimum {
    pub(super) u: DVector<f64>,
    pub(super) r: DVector<f64>,
    pub(super) jac: DMatrix<f64>,
    pub(super) before: Vec<Prediction>,
    pub(super) iterations: usize,
    pub(super) evaluations: usize,
}

impl Problem<'_> {
    pub(super) fn unscale(&self, u: &DVector<f64>) -> Vec<f64> {
        u.iter().zip(&self.x0).map(|(a, s)| a * s).collect()
    }

    /// The weighted residuals at scaled point `u`, counted in `evals`.
    pub(super) fn eval(
        &self,
        u: &DVector<f64>,
        evals: &mut usize,
    ) -> Option<(DVector<f64>, Vec<Prediction>)> {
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
    pub(super) fn minimise(&self) -> Result<Minimum> {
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
    pub(super) fn warnings(
        &self,
        u: &DVector<f64>,
        values: &[f64],
        correlation: &[Vec<f64>],
    ) -> Vec<String> {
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
pub(super) fn uncertainty(
    jac: &DMatrix<f64>,
    reduced_chi2: f64,
    x0: &[f64],
) -> (Vec<f64>, Vec<Vec<f64>>) {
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
