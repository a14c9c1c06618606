//! A run's summary (`summary.json`), which is also its row of the campaign
//! table: one serde type that reads back what it wrote (NaN is written as
//! null and read back as NaN), a `SideStats` per side, and the run's
//! plateau, held angle and their uncertainty defined once. `table`: the
//! one column list from which the campaign table (written and read back),
//! the HTML report and the terminal are made; `designs`: the trials of a
//! design together.

mod designs;
mod table;

pub use crate::cycles::SideStats;
pub use designs::designs_table;
pub use table::{
    campaign_table, campaign_text, columns, meta_keys, meta_text, read_campaign, CampaignColumn,
    CampaignRow, Cell, Metadata, SideField, Value, SIDE_FIELDS,
};

use crate::cycles::Segmentation;
use crate::io::{nan, nan_if_null};
use crate::model::ModelParams;
use crate::protocol::{Side, Stability};
use serde::{Deserialize, Serialize};

fn first_trial() -> u32 {
    1
}

/// What `summary.json` holds for one run.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct RunSummary {
    /// The run's name: the design's, with `-r<trial>` after the first.
    pub run: String,
    /// Which trial of the design (1 for the first).
    #[serde(default = "first_trial")]
    pub trial: u32,
    /// The design; null (NaN) when it is not known.
    #[serde(deserialize_with = "nan_if_null", default = "nan")]
    pub a_mm: f64,
    #[serde(deserialize_with = "nan_if_null", default = "nan")]
    pub c_mm: f64,
    #[serde(deserialize_with = "nan_if_null", default = "nan")]
    pub t_mm: f64,
    /// Free metadata from the campaign file (date, operator, ...), each
    /// value of its TOML type (text, whole number, number, true/false; a
    /// date as text).
    #[serde(default, skip_serializing_if = "std::collections::BTreeMap::is_empty")]
    pub meta: Metadata,
    pub class: Stability,
    #[serde(deserialize_with = "nan_if_null", default = "nan")]
    pub margin: f64,
    pub reason: String,
    pub cycles: usize,
    pub frames: usize,
    pub frames_flagged: usize,
    /// Per side (the rig's sign): the extreme angle on the pushed side
    /// while on (the maximum bending angle), the mean and standard
    /// deviation of the plateaus (the settled on-level), their
    /// measurement sd (from the frames' own sd), the mean held angle
    /// (degrees); in the file as `peak_left_deg`, `plateau_left_deg`, ...
    /// (`SIDE_FIELDS`), null when not measured.
    #[serde(flatten)]
    pub sides: Sides,
    pub segmentation: Segmentation,
    /// What set the run's on-phases: its voltage log (named), or the
    /// angle's motion fitted with the protocol (and where the protocol
    /// came from).
    #[serde(default)]
    pub phases_from: String,
    pub model: Option<ModelJoin>,
    /// The tool, command, inputs and calibration of this run's analysis.
    #[serde(default)]
    pub provenance: crate::io::Provenance,
}

/// The model's prediction for the run's parameters, and measured minus
/// predicted.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ModelJoin {
    pub preset: crate::model::Preset,
    /// The model's quasi-static angle at full voltage (its `peak_deg`),
    /// which is what the measured plateau settles to.
    #[serde(deserialize_with = "nan_if_null", default = "nan")]
    pub predicted_plateau_deg: f64,
    #[serde(deserialize_with = "nan_if_null", default = "nan")]
    pub predicted_held_deg: f64,
    /// None when the model has no prediction (written "none").
    #[serde(with = "class_or_none")]
    pub predicted_class: Option<Stability>,
    /// Mean over both sides of the plateau's magnitude, minus the
    /// predicted plateau.
    #[serde(deserialize_with = "nan_if_null", default = "nan")]
    pub plateau_diff_deg: f64,
    /// Mean held angle on the pushed side, minus the predicted held angle.
    #[serde(deserialize_with = "nan_if_null", default = "nan")]
    pub held_diff_deg: f64,
    pub error: Option<String>,
    pub parameters: ModelParams,
}

impl ModelJoin {
    /// The predicted class's name, "none" without a prediction.
    pub fn class_name(&self) -> &'static str {
        self.predicted_class.map_or("none", |c| c.as_str())
    }
}

/// A class, or "none", as `summary.json` writes the model's prediction.
mod class_or_none {
    use crate::protocol::Stability;
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(c: &Option<Stability>, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(c.map_or("none", |c| c.as_str()))
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Option<Stability>, D::Error> {
        let text = String::deserialize(d)?;
        match text.as_str() {
            "none" => Ok(None),
            other => other.parse().map(Some).map_err(serde::de::Error::custom),
        }
    }
}

impl RunSummary {
    /// The run's design, when it is known.
    pub fn params(&self) -> Option<crate::params::RunParams> {
        self.a_mm.is_finite().then_some(crate::params::RunParams {
            a_mm: self.a_mm,
            c_mm: self.c_mm,
            t_mm: self.t_mm,
        })
    }

    /// A run's summary, read back from its `summary.json`.
    pub fn load(path: &std::path::Path) -> crate::error::Result<crate::io::Loaded<RunSummary>> {
        use crate::error::Error;
        crate::io::read_input_text(path)?.try_map(|text| {
            serde_json::from_str(&text)
                .map_err(|e| Error::bad_file(path, format!("not a run summary: {e}")))
        })
    }

    /// The run's settled angle (`Sides::plateau`).
    pub fn plateau(&self) -> f64 {
        self.sides.plateau()
    }

    /// The uncertainty of one activation's plateau (`Sides::plateau_sd`).
    pub fn plateau_sd(&self) -> f64 {
        self.sides.plateau_sd()
    }

    /// The model's plateau (quasi-static angle), NaN without the model.
    pub fn model_plateau(&self) -> f64 {
        self.model_value(|m| m.predicted_plateau_deg)
    }

    /// A model figure, NaN without the model.
    fn model_value(&self, f: fn(&ModelJoin) -> f64) -> f64 {
        self.model.as_ref().map(f).unwrap_or(f64::NAN)
    }

    /// The short table printed on the terminal.
    /// No NaN is printed: a missing value is "-" (with the reason beside
    /// it where there is one).
    pub fn text(&self) -> String {
        let margin = if self.margin.is_finite() {
            format!("margin {:.2}; ", self.margin)
        } else {
            String::new()
        };
        let mut s = format!(
            "{}: {} ({margin}{}), {} cycles, {} of {} frames flagged\n",
            self.run,
            self.class.as_str(),
            self.reason,
            self.cycles,
            self.frames_flagged,
            self.frames
        );
        s += &format!(
            "  {:<6} {:>9} {:>17} {:>9}\n",
            "side", "peak", "plateau +- sd", "held"
        );
        for (name, side) in [("left", &self.sides.left), ("right", &self.sides.right)] {
            let sd = side.plateau_sd_deg;
            let sd = if sd.is_finite() {
                format!("+- {sd:<4.2}")
            } else {
                "       ".to_string()
            };
            let (p, m, h) = (
                dash(side.peak_deg, 9),
                dash(side.plateau_deg, 10),
                dash(side.held_deg, 9),
            );
            s += &format!("  {name:<6} {p} {m} {sd} {h}   (degrees)\n");
        }
        if [&self.sides.left, &self.sides.right]
            .iter()
            .any(|s| !s.plateau_sd_deg.is_finite())
        {
            s += "  (a plateau's +- sd needs two activations on its side)\n";
        }
        match &self.model {
            Some(m) if m.error.is_some() => {
                s += &format!(
                    "  model ({}): no prediction: {}\n",
                    m.preset.as_str(),
                    m.error.as_deref().unwrap_or_default()
                );
            }
            Some(m) => {
                let signed = |v: f64| {
                    if v.is_finite() {
                        format!("{v:+.2}")
                    } else {
                        "-".into()
                    }
                };
                s += &format!(
                    "  model ({}, quasi-static): plateau {:.2}, held {:.2}, {}; measured - predicted: plateau {}, held {}\n",
                    m.preset.as_str(), m.predicted_plateau_deg, m.predicted_held_deg, m.class_name(),
                    signed(m.plateau_diff_deg), signed(m.held_diff_deg)
                );
            }
            None => {}
        }
        for n in &self.segmentation.notes {
            s += &format!("  note: {n}\n");
        }
        s
    }
}

/// The mean of the finite values, NaN when there is none.
fn mean_of_finite(v: &[f64]) -> f64 {
    let f: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    if f.is_empty() {
        return f64::NAN;
    }
    f.iter().sum::<f64>() / f.len() as f64
}

/// Both sides' figures of a run, and what the run's plateau, held angle
/// and their uncertainty are made of them: defined here once.
#[derive(Debug, Clone, Copy)]
pub struct Sides {
    pub left: SideStats,
    pub right: SideStats,
}

impl Sides {
    /// One side's figures.
    pub fn side(&self, side: Side) -> &SideStats {
        match side {
            Side::Left => &self.left,
            Side::Right => &self.right,
        }
    }

    fn side_mut(&mut self, side: Side) -> &mut SideStats {
        match side {
            Side::Left => &mut self.left,
            Side::Right => &mut self.right,
        }
    }

    /// The run's settled angle: the mean plateau magnitude over the sides
    /// that have one (what the quasi-static model predicts); NaN when
    /// neither has.
    pub fn plateau(&self) -> f64 {
        mean_of_finite(&[self.left.plateau_deg.abs(), self.right.plateau_deg.abs()])
    }

    /// The run's held angle on the pushed side (each side's held angle in
    /// its own push direction), over the sides that have one.
    pub fn held(&self) -> f64 {
        mean_of_finite(&[-self.left.held_deg, self.right.held_deg])
    }

    /// The uncertainty of one activation's plateau about the run's: each
    /// side's `SideStats::plateau_uncertainty_deg`, pooled over the sides
    /// that have one (NaN when neither has).
    pub fn plateau_sd(&self) -> f64 {
        let u = |s: &SideStats| s.plateau_uncertainty_deg().powi(2);
        mean_of_finite(&[u(&self.left), u(&self.right)]).sqrt()
    }
}

/// In `summary.json` each figure under its name for the side
/// (`SIDE_FIELDS`), the left side's first: numbers, null when NaN.
impl Serialize for Sides {
    fn serialize<S: serde::Serializer>(&self, ser: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let mut map = ser.serialize_map(Some(2 * SIDE_FIELDS.len()))?;
        for side in [Side::Left, Side::Right] {
            for f in &SIDE_FIELDS {
                map.serialize_entry(f.name(side), &(f.get)(self.side(side)))?;
            }
        }
        map.end()
    }
}

/// Read back with a missing or null figure as NaN.
impl<'de> Deserialize<'de> for Sides {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Sides, D::Error> {
        let fields: std::collections::BTreeMap<String, serde_json::Value> =
            Deserialize::deserialize(d)?;
        let mut sides = Sides {
            left: SideStats::unmeasured(),
            right: SideStats::unmeasured(),
        };
        for (side, stats) in [
            (Side::Left, &mut sides.left),
            (Side::Right, &mut sides.right),
        ] {
            for f in &SIDE_FIELDS {
                let v = fields.get(f.name(side)).and_then(serde_json::Value::as_f64);
                (f.set)(stats, v.unwrap_or(f64::NAN));
            }
        }
        Ok(sides)
    }
}

/// A number right-aligned in `width` with two decimals, or "-" when it
/// is missing.
fn dash(v: f64, width: usize) -> String {
    if v.is_finite() {
        format!("{v:>width$.2}")
    } else {
        format!("{:>width$}", "-")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn side(plateau: f64, held: f64, sd: f64) -> SideStats {
        SideStats {
            plateau_deg: plateau,
            held_deg: held,
            plateau_sd_deg: sd,
            ..SideStats::unmeasured()
        }
    }

    /// The run's plateau, held angle and sd are over the sides that have
    /// one: a one-sided run's are its side's, a run with none has NaN.
    #[test]
    fn a_runs_figures_are_over_the_sides_measured() {
        let both = Sides {
            left: side(-20.0, -4.0, 0.3),
            right: side(22.0, 6.0, 0.4),
        };
        assert_eq!(both.plateau(), 21.0);
        assert_eq!(both.held(), 5.0);
        assert!((both.plateau_sd() - (0.125f64).sqrt()).abs() < 1e-12);
        let one = Sides {
            left: SideStats::unmeasured(),
            right: side(22.0, 6.0, f64::NAN),
        };
        assert_eq!((one.plateau(), one.held()), (22.0, 6.0));
        assert!(one.plateau_sd().is_nan());
        let none = Sides {
            left: SideStats::unmeasured(),
            right: SideStats::unmeasured(),
        };
        assert!(none.plateau().is_nan() && none.held().is_nan());
    }

    /// `summary.json` holds each side's figures under their names, NaN as
    /// null, the left side's first, and reads them back.
    #[test]
    fn sides_are_written_under_their_names_and_read_back() {
        let sides = Sides {
            left: side(-20.0, f64::NAN, 0.3),
            right: side(22.0, 6.0, 0.4),
        };
        let text = serde_json::to_string(&sides).unwrap();
        assert!(
            text.starts_with(r#"{"peak_left_deg":null,"plateau_left_deg":-20.0,"#),
            "{text}"
        );
        assert!(text.contains(r#""held_left_deg":null"#), "{text}");
        let back: Sides = serde_json::from_str(&text).unwrap();
        assert_eq!(serde_json::to_string(&back).unwrap(), text);
        assert_eq!(back.left.plateau_deg, -20.0);
        assert!(back.left.held_deg.is_nan());
    }
}
