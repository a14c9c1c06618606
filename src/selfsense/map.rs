//! The self-sensing map as a file (`map.json`, what `tracker selfsense
//! predict` and `tracker live --map` read back): each roll's capacitance
//! as a parasitic offset plus a gain times its stretch, the rig's sizes
//! that give the stretches, the designs and angles it was fitted over,
//! and the data-driven polynomial beside it.

use super::poly::Polynomial;
use super::rolls::{RollGeometry, Rolls};
use crate::error::{Error, Result};
use crate::params::RunParams;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The map file's format name and version.
pub const FORMAT: &str = "tracker selfsense map 1";

/// One roll's channel: C = offset + gain x stretch, before the drift.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Channel {
    /// Parasitic capacitance (pF): cables, the meter's input.
    pub offset_pf: f64,
    pub offset_se_pf: f64,
    /// Capacitance per unit of stretch (pF).
    pub gain_pf: f64,
    pub gain_se_pf: f64,
    /// The correlation of the offset's and the gain's errors (-1 to 1;
    /// a line fitted to stretches far from 0 makes it close to -1).
    #[serde(default)]
    pub offset_gain_correlation: f64,
    /// The residuals' spread about the fit (pF, one sd): the meter's
    /// noise and whatever the model leaves out.
    pub noise_pf: f64,
}

impl Channel {
    /// The capacitance at `stretch` (pF), before the drift.
    pub fn at(&self, stretch: f64) -> f64 {
        self.offset_pf + self.gain_pf * stretch
    }

    /// The variance of a result that one sd of the offset moves by `a`
    /// and one sd of the gain by `b`, the two correlated as fitted.
    pub fn variance_of(&self, a: f64, b: f64) -> f64 {
        let rho = self.offset_gain_correlation;
        let rho = if rho.is_finite() {
            rho.clamp(-1.0, 1.0)
        } else {
            0.0
        };
        (a * a + b * b + 2.0 * rho * a * b).max(0.0)
    }
}

/// A closed range of values.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Span {
    pub from: f64,
    pub to: f64,
}

impl Span {
    pub fn of(values: impl IntoIterator<Item = f64>) -> Span {
        values.into_iter().fold(
            Span {
                from: f64::INFINITY,
                to: f64::NEG_INFINITY,
            },
            |s, v| Span {
                from: s.from.min(v),
                to: s.to.max(v),
            },
        )
    }

    pub fn holds(&self, v: f64) -> bool {
        v >= self.from - 1e-9 && v <= self.to + 1e-9
    }
}

/// What the map was fitted over.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Fitted {
    pub runs: usize,
    pub a_mm: Span,
    pub c_mm: Span,
    pub t_mm: Span,
    pub alpha_deg: Span,
}

/// The fitted map.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Map {
    pub format: String,
    pub left: Channel,
    pub right: Channel,
    pub geometry: RollGeometry,
    pub fitted: Fitted,
    /// The data-driven map, pooled over the designs.
    pub polynomial: Option<Polynomial>,
}

impl Map {
    pub fn channels(&self) -> [&Channel; 2] {
        [&self.left, &self.right]
    }

    /// Both capacitances at `alpha_deg` for these rolls, times `gain`
    /// (1 + the drift since the log's start).
    pub fn capacitance(&self, rolls: &Rolls, alpha_deg: f64, gain: f64) -> [f64; 2] {
        let s = rolls.stretch_at(alpha_deg);
        [gain * self.left.at(s[0]), gain * self.right.at(s[1])]
    }

    /// The rolls of `design` with the map's rig.
    pub fn rolls(&self, design: &RunParams) -> Rolls {
        Rolls::new(self.geometry, design)
    }

    /// Where `design` lies outside the designs the map was fitted on, a
    /// warning that gives the ranges.
    pub fn range_warning(&self, design: &RunParams) -> Option<String> {
        let f = &self.fitted;
        let out: Vec<String> = [
            ("a", design.a_mm, f.a_mm),
            ("c", design.c_mm, f.c_mm),
            ("t_B", design.t_mm, f.t_mm),
        ]
        .iter()
        .filter(|(_, v, s)| !s.holds(*v))
        .map(|(n, v, s)| format!("{n} = {v} mm is outside {} to {} mm", s.from, s.to))
        .collect();
        (!out.is_empty()).then(|| {
            format!(
                "{}: the map was fitted on other designs ({}); its angles there are an extrapolation",
                design.name(),
                out.join(", ")
            )
        })
    }

    pub fn save(&self, path: &Path) -> Result<()> {
        crate::io::write_json(path, self)
    }

    pub fn load(path: &Path) -> Result<crate::io::Loaded<Map>> {
        let text = crate::io::read_input_text(path).map_err(|e| e.into_kind(Error::model_file))?;
        let map: Map = serde_json::from_str(&text).map_err(|e| {
            Error::model_file(
                path,
                format!("not a self-sensing map (`tracker selfsense fit` writes one): {e}"),
            )
        })?;
        if map.format != FORMAT {
            return Err(Error::model_file(
                path,
                format!("format '{}', this tracker reads '{FORMAT}'", map.format),
            ));
        }
        for (name, ch) in [("left", &map.left), ("right", &map.right)] {
            let usable = ch.offset_pf.is_finite()
                && ch.gain_pf.is_finite()
                && ch.gain_pf != 0.0
                && ch.noise_pf.is_finite()
                && ch.noise_pf > 0.0;
            if !usable {
                return Err(Error::model_file(
                    path,
                    format!(
                        "'{name}': its gain must be finite and not 0, its noise finite and above 0"
                    ),
                ));
            }
        }
        Ok(text.map(|_| map))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn correlated_changes_combine_as_their_covariance_says() {
        let ch = |rho: f64| Channel {
            offset_pf: 50.0,
            offset_se_pf: 1.0,
            gain_pf: 4000.0,
            gain_se_pf: 1.0,
            offset_gain_correlation: rho,
            noise_pf: 1.0,
        };
        assert!((ch(0.0).variance_of(3.0, 4.0) - 25.0).abs() < 1e-12);
        assert!((ch(1.0).variance_of(3.0, 4.0) - 49.0).abs() < 1e-12);
        assert!((ch(-1.0).variance_of(3.0, 4.0) - 1.0).abs() < 1e-12);
        assert_eq!(ch(1.0).variance_of(1.0, -1.0), 0.0);
        // A map written without the correlation, or a wrong one, counts as
        // uncorrelated or at most fully correlated.
        assert!((ch(f64::NAN).variance_of(3.0, 4.0) - 25.0).abs() < 1e-12);
        assert!((ch(-3.0).variance_of(3.0, 4.0) - 1.0).abs() < 1e-12);
    }
}
