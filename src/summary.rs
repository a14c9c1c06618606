//! A run's summary (`summary.json`), which is also its row of the campaign
//! table: one serde type that reads back what it wrote (NaN is written as
//! null and read back as NaN), and the one column list from which the
//! campaign table, the HTML report and the terminal are made.

use crate::cycles::Segmentation;
use crate::io::{nan, nan_if_null};

fn first_trial() -> u32 {
    1
}
use crate::model::ModelParams;
use crate::protocol::Stability;
use serde::{Deserialize, Serialize};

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
    /// deviation of the plateaus (the settled on-level), the mean held
    /// angle (degrees).
    #[serde(deserialize_with = "nan_if_null", default = "nan")]
    pub peak_left_deg: f64,
    #[serde(deserialize_with = "nan_if_null", default = "nan")]
    pub plateau_left_deg: f64,
    #[serde(deserialize_with = "nan_if_null", default = "nan")]
    pub plateau_left_sd_deg: f64,
    /// The plateaus' measurement sd (from the frames' own sd).
    #[serde(deserialize_with = "nan_if_null", default = "nan")]
    pub plateau_left_meas_sd_deg: f64,
    #[serde(deserialize_with = "nan_if_null", default = "nan")]
    pub held_left_deg: f64,
    #[serde(deserialize_with = "nan_if_null", default = "nan")]
    pub peak_right_deg: f64,
    #[serde(deserialize_with = "nan_if_null", default = "nan")]
    pub plateau_right_deg: f64,
    #[serde(deserialize_with = "nan_if_null", default = "nan")]
    pub plateau_right_sd_deg: f64,
    #[serde(deserialize_with = "nan_if_null", default = "nan")]
    pub plateau_right_meas_sd_deg: f64,
    #[serde(deserialize_with = "nan_if_null", default = "nan")]
    pub held_right_deg: f64,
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
        crate::io::read_input_text(path)?.try_map(|text, _| {
            serde_json::from_str(&text)
                .map_err(|e| Error::bad_file(path, format!("not a run summary: {e}")))
        })
    }

    /// The run's settled angle: the mean of both sides' plateau
    /// magnitudes (what the quasi-static model predicts).
    pub fn plateau(&self) -> f64 {
        0.5 * (self.plateau_left_deg.abs() + self.plateau_right_deg.abs())
    }

    /// The uncertainty of one activation's plateau about the run's: the
    /// two sides' activation-to-activation spread and measurement sd, each
    /// pooled over the sides and combined (NaN when neither is known).
    pub fn plateau_sd(&self) -> f64 {
        // Per side: the spread and the measurement sd combined, or
        // whichever is known.
        let side = |spread: f64, meas: f64| match (spread.is_finite(), meas.is_finite()) {
            (true, true) => spread.hypot(meas),
            (true, false) => spread,
            (false, _) => meas,
        };
        let sds: Vec<f64> = [
            side(self.plateau_left_sd_deg, self.plateau_left_meas_sd_deg),
            side(self.plateau_right_sd_deg, self.plateau_right_meas_sd_deg),
        ]
        .into_iter()
        .filter(|x| x.is_finite())
        .collect();
        if sds.is_empty() {
            return f64::NAN;
        }
        (sds.iter().map(|x| x * x).sum::<f64>() / sds.len() as f64).sqrt()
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
        for (side, p, m, sd, h) in [
            (
                "left",
                self.peak_left_deg,
                self.plateau_left_deg,
                self.plateau_left_sd_deg,
                self.held_left_deg,
            ),
            (
                "right",
                self.peak_right_deg,
                self.plateau_right_deg,
                self.plateau_right_sd_deg,
                self.held_right_deg,
            ),
        ] {
            let sd = if sd.is_finite() {
                format!("+- {sd:<4.2}")
            } else {
                "       ".to_string()
            };
            let (p, m, h) = (dash(p, 9), dash(m, 10), dash(h, 9));
            s += &format!("  {side:<6} {p} {m} {sd} {h}   (degrees)\n");
        }
        if [self.plateau_left_sd_deg, self.plateau_right_sd_deg]
            .iter()
            .any(|v| !v.is_finite())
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

/// One cell of the campaign table.
#[derive(Debug, Clone, PartialEq)]
pub enum Cell {
    Text(String),
    Count(u64),
    Number(f64),
    /// A standard deviation: shown to two significant digits when two
    /// decimals would round it to 0.00.
    Sd(f64),
}

impl Cell {
    /// As the terminal and the HTML report show it: a missing number as
    /// "-" (null in the tables), a number to two decimals, and a standard
    /// deviation too small for them (0.004 deg) to two significant digits,
    /// never as "0.00".
    pub fn show(&self) -> String {
        match self {
            Cell::Text(t) => t.clone(),
            Cell::Count(n) => n.to_string(),
            Cell::Number(x) | Cell::Sd(x) if x.is_nan() => "-".to_string(),
            Cell::Sd(x) if *x != 0.0 && x.abs() < 0.005 => {
                let decimals = 1 - x.abs().log10().floor() as i32;
                format!("{x:.*}", decimals.clamp(2, 12) as usize)
            }
            Cell::Number(x) | Cell::Sd(x) => format!("{x:.2}"),
        }
    }

    /// The number, NaN for a text or a count.
    fn number(&self) -> f64 {
        match self {
            Cell::Number(v) | Cell::Sd(v) => *v,
            _ => f64::NAN,
        }
    }
}

/// A column of the campaign table: its name (with its unit), what the
/// terminal calls it (None: not on the terminal), and its value.
pub struct CampaignColumn {
    pub name: &'static str,
    pub short: Option<&'static str>,
    pub value: fn(&RunSummary) -> Cell,
}

/// A run's free metadata: each key's value as the campaign file typed it.
pub type Metadata = std::collections::BTreeMap<String, serde_json::Value>;

/// A metadata value as text (a string without its quotes).
pub fn meta_text(v: &serde_json::Value) -> String {
    match v {
        serde_json::Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

/// A metadata key's column over the runs, typed as its values are: true/
/// false, whole numbers, numbers (whole ones among them widened), else
/// text; null where a run has none.
fn meta_column(rows: &[RunSummary], key: &str) -> polars::prelude::Series {
    use polars::prelude::*;
    use serde_json::Value;
    let values: Vec<Option<&Value>> = rows.iter().map(|r| r.meta.get(key)).collect();
    let present = || values.iter().flatten();
    let name: PlSmallStr = key.into();
    if present().all(|v| v.is_boolean()) {
        Series::new(
            name,
            values
                .iter()
                .map(|v| v.and_then(Value::as_bool))
                .collect::<Vec<_>>(),
        )
    } else if present().all(|v| v.is_i64()) {
        Series::new(
            name,
            values
                .iter()
                .map(|v| v.and_then(Value::as_i64))
                .collect::<Vec<_>>(),
        )
    } else if present().all(|v| v.is_number()) {
        Series::new(
            name,
            values
                .iter()
                .map(|v| v.and_then(Value::as_f64))
                .collect::<Vec<_>>(),
        )
    } else {
        Series::new(
            name,
            values.iter().map(|v| v.map(meta_text)).collect::<Vec<_>>(),
        )
    }
}

/// The campaign table's columns, in order; the table, the HTML report and
/// the terminal all take theirs from here.
pub const COLUMNS: &[CampaignColumn] = &[
    CampaignColumn {
        name: "run",
        short: Some("run"),
        value: |r| Cell::Text(r.run.clone()),
    },
    CampaignColumn {
        name: "design",
        short: None,
        value: |r| Cell::Text(r.params().map(|p| p.name()).unwrap_or_default()),
    },
    CampaignColumn {
        name: "trial",
        short: None,
        value: |r| Cell::Count(r.trial as u64),
    },
    CampaignColumn {
        name: "a_mm",
        short: None,
        value: |r| Cell::Number(r.a_mm),
    },
    CampaignColumn {
        name: "c_mm",
        short: None,
        value: |r| Cell::Number(r.c_mm),
    },
    CampaignColumn {
        name: "t_mm",
        short: None,
        value: |r| Cell::Number(r.t_mm),
    },
    CampaignColumn {
        name: "class",
        short: Some("class"),
        value: |r| Cell::Text(r.class.as_str().into()),
    },
    CampaignColumn {
        name: "margin",
        short: Some("margin"),
        value: |r| Cell::Number(r.margin),
    },
    CampaignColumn {
        name: "peak_left_deg",
        short: None,
        value: |r| Cell::Number(r.peak_left_deg),
    },
    CampaignColumn {
        name: "peak_right_deg",
        short: None,
        value: |r| Cell::Number(r.peak_right_deg),
    },
    CampaignColumn {
        name: "plateau_left_deg",
        short: Some("plat_L"),
        value: |r| Cell::Number(r.plateau_left_deg),
    },
    CampaignColumn {
        name: "plateau_right_deg",
        short: Some("plat_R"),
        value: |r| Cell::Number(r.plateau_right_deg),
    },
    CampaignColumn {
        name: "plateau_left_sd_deg",
        short: None,
        value: |r| Cell::Sd(r.plateau_left_sd_deg),
    },
    CampaignColumn {
        name: "plateau_right_sd_deg",
        short: None,
        value: |r| Cell::Sd(r.plateau_right_sd_deg),
    },
    CampaignColumn {
        name: "plateau_left_meas_sd_deg",
        short: None,
        value: |r| Cell::Sd(r.plateau_left_meas_sd_deg),
    },
    CampaignColumn {
        name: "plateau_right_meas_sd_deg",
        short: None,
        value: |r| Cell::Sd(r.plateau_right_meas_sd_deg),
    },
    CampaignColumn {
        name: "held_left_deg",
        short: Some("held_L"),
        value: |r| Cell::Number(r.held_left_deg),
    },
    CampaignColumn {
        name: "held_right_deg",
        short: Some("held_R"),
        value: |r| Cell::Number(r.held_right_deg),
    },
    CampaignColumn {
        name: "cycles",
        short: None,
        value: |r| Cell::Count(r.cycles as u64),
    },
    CampaignColumn {
        name: "frames_flagged",
        short: None,
        value: |r| Cell::Count(r.frames_flagged as u64),
    },
    CampaignColumn {
        name: "model_plateau_deg",
        short: Some("model"),
        value: |r| Cell::Number(r.model_value(|m| m.predicted_plateau_deg)),
    },
    CampaignColumn {
        name: "model_held_deg",
        short: None,
        value: |r| Cell::Number(r.model_value(|m| m.predicted_held_deg)),
    },
    CampaignColumn {
        name: "model_class",
        short: Some("model_class"),
        value: |r| {
            Cell::Text(
                r.model
                    .as_ref()
                    .map(|m| m.class_name().to_string())
                    .unwrap_or_default(),
            )
        },
    },
    CampaignColumn {
        name: "plateau_diff_deg",
        short: None,
        value: |r| Cell::Number(r.model_value(|m| m.plateau_diff_deg)),
    },
    CampaignColumn {
        name: "held_diff_deg",
        short: None,
        value: |r| Cell::Number(r.model_value(|m| m.held_diff_deg)),
    },
    CampaignColumn {
        name: "phases_from",
        short: None,
        value: |r| Cell::Text(r.phases_from.clone()),
    },
    CampaignColumn {
        name: "reason",
        short: None,
        value: |r| Cell::Text(r.reason.clone()),
    },
];

/// The campaign table of `rows`, one column per entry of `COLUMNS`.
pub fn campaign_table(rows: &[RunSummary]) -> polars::prelude::DataFrame {
    use polars::prelude::*;
    let columns: Vec<Column> = COLUMNS
        .iter()
        .map(|c| {
            let cells: Vec<Cell> = rows.iter().map(c.value).collect();
            let name = c.name.into();
            let series = match cells.first() {
                Some(Cell::Text(_)) => {
                    Series::new(name, cells.iter().map(Cell::show).collect::<Vec<String>>())
                }
                Some(Cell::Count(_)) => Series::new(
                    name,
                    cells
                        .iter()
                        .map(|x| match x {
                            Cell::Count(n) => *n,
                            _ => 0,
                        })
                        .collect::<Vec<u64>>(),
                ),
                _ => Series::new(name, cells.iter().map(Cell::number).collect::<Vec<f64>>()),
            };
            series.into()
        })
        .chain(meta_keys(rows).iter().map(|k| meta_column(rows, k).into()))
        .collect();
    DataFrame::new(rows.len(), columns).expect("columns of equal length")
}

/// The metadata keys of the runs (the campaign file's), sorted: each a
/// text column after `COLUMNS` in the campaign table and the report.
pub fn meta_keys(rows: &[RunSummary]) -> Vec<String> {
    let keys: std::collections::BTreeSet<&String> =
        rows.iter().flat_map(|r| r.meta.keys()).collect();
    keys.into_iter().cloned().collect()
}

/// The campaign as the terminal shows it: the columns with a short name.
pub fn campaign_text(rows: &[RunSummary]) -> String {
    let cols: Vec<&CampaignColumn> = COLUMNS.iter().filter(|c| c.short.is_some()).collect();
    // The run's name left-aligned, the rest right-aligned.
    let cell = |c: &CampaignColumn, text: &str| {
        if c.name == "run" {
            format!("{text:<12}")
        } else {
            format!(" {text:>11}")
        }
    };
    let mut s = String::new();
    for c in &cols {
        s += &cell(c, c.short.unwrap_or_default());
    }
    s.push('\n');
    for r in rows {
        for c in &cols {
            s += &cell(c, &(c.value)(r).show());
        }
        s.push('\n');
    }
    s
}

/// The runs grouped by design (their trials), in the order first seen;
/// runs of unknown design are in no group.
fn by_design(rows: &[RunSummary]) -> Vec<(String, Vec<&RunSummary>)> {
    let mut designs: Vec<(String, Vec<&RunSummary>)> = Vec::new();
    for r in rows {
        let Some(design) = r.params() else { continue };
        let name = design.name();
        match designs.iter_mut().find(|d| d.0 == name) {
            Some(d) => d.1.push(r),
            None => designs.push((name, vec![r])),
        }
    }
    designs
}

/// The mean (or, with `sd`, the standard deviation) of a field over a
/// design's trials, its NaNs left out: none without a value, and no sd
/// under two.
fn mean_or_sd(rs: &[&RunSummary], f: fn(&RunSummary) -> f64, sd: bool) -> Option<f64> {
    let v: Vec<f64> = rs.iter().map(|r| f(r)).filter(|x| x.is_finite()).collect();
    let n = v.len() as f64;
    let mean = v.iter().sum::<f64>() / n;
    match (sd, v.len()) {
        (_, 0) | (true, 1) => None,
        (false, _) => Some(mean),
        (true, _) => Some((v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()),
    }
}

/// Per design, over its trials: how many, their classes, and the mean and
/// standard deviation (null under two trials) of the plateaus and held
/// angles per side (`campaign_designs.*`).
pub fn designs_table(rows: &[RunSummary]) -> polars::prelude::DataFrame {
    use polars::prelude::*;
    let designs = by_design(rows);
    let stat = |f: fn(&RunSummary) -> f64, sd: bool| -> Vec<Option<f64>> {
        designs
            .iter()
            .map(|(_, rs)| mean_or_sd(rs, f, sd))
            .collect()
    };
    let mut cols: Vec<Column> = vec![
        Column::new(
            "design".into(),
            designs.iter().map(|d| d.0.clone()).collect::<Vec<_>>(),
        ),
        Column::new(
            "a_mm".into(),
            designs.iter().map(|d| d.1[0].a_mm).collect::<Vec<_>>(),
        ),
        Column::new(
            "c_mm".into(),
            designs.iter().map(|d| d.1[0].c_mm).collect::<Vec<_>>(),
        ),
        Column::new(
            "t_mm".into(),
            designs.iter().map(|d| d.1[0].t_mm).collect::<Vec<_>>(),
        ),
        Column::new(
            "trials".into(),
            designs.iter().map(|d| d.1.len() as u32).collect::<Vec<_>>(),
        ),
        Column::new(
            "classes".into(),
            designs
                .iter()
                .map(|d| {
                    let mut c: Vec<&str> = d.1.iter().map(|r| r.class.as_str()).collect();
                    c.sort();
                    c.dedup();
                    c.join("/")
                })
                .collect::<Vec<_>>(),
        ),
    ];
    type Field = fn(&RunSummary) -> f64;
    let fields: [(&str, Field); 4] = [
        ("plateau_left", |r| r.plateau_left_deg),
        ("plateau_right", |r| r.plateau_right_deg),
        ("held_left", |r| r.held_left_deg),
        ("held_right", |r| r.held_right_deg),
    ];
    for (name, f) in fields {
        cols.push(Column::new(
            format!("{name}_mean_deg").into(),
            stat(f, false),
        ));
        cols.push(Column::new(format!("{name}_sd_deg").into(), stat(f, true)));
    }
    cols.push(Column::new(
        "model_plateau_deg".into(),
        stat(|r| r.model_plateau(), false),
    ));
    DataFrame::new(designs.len(), cols).expect("columns of equal length")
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
