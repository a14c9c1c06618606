//! The parameters a fit frees: `--free NAME[=LO:HI]` as given, checked
//! into bounds, and a parameter set read and written as the fit's vector.

use super::super::{Assignment, ModelParams, Param};
use crate::error::{Error, Result};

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

/// The free parameters' values in `p`.
pub(super) fn get(p: &ModelParams, free: &[Free]) -> Vec<f64> {
    free.iter().map(|f| p.get(f.param)).collect()
}

/// `p` with the free parameters set to `x`.
pub(super) fn with(p: &ModelParams, free: &[Free], x: &[f64]) -> Option<ModelParams> {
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
