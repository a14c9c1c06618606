//! The campaign table: its columns (the run's, each side's figures from
//! `SIDE_FIELDS`, the model's), one list from which the table is written
//! and read back (`read_campaign`), and the terminal and the report show
//! it.

use super::{RunSummary, SideStats, Sides};
use crate::error::{Error, Result};
use crate::params::RunParams;
use crate::protocol::Side;
use crate::protocol::Stability;
use std::path::Path;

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
#[derive(Clone)]
pub struct CampaignColumn {
    pub name: &'static str,
    pub short: Option<&'static str>,
    pub value: Value,
}

/// Where a campaign column's value comes from: the run's summary, or one
/// side's figures (`SIDE_FIELDS`).
#[derive(Clone)]
pub enum Value {
    Run(fn(&RunSummary) -> Cell),
    Side(Side, &'static SideField),
}

impl CampaignColumn {
    /// The column's cell for one run.
    pub fn cell(&self, r: &RunSummary) -> Cell {
        match &self.value {
            Value::Run(f) => f(r),
            Value::Side(side, f) => {
                let v = (f.get)(r.sides.side(*side));
                if f.sd {
                    Cell::Sd(v)
                } else {
                    Cell::Number(v)
                }
            }
        }
    }
}

/// One of a side's figures: its name in the files for each side, its
/// short name on the terminal, how it is read from and set in
/// `SideStats`, and whether it is a standard deviation.
pub struct SideField {
    pub names: [&'static str; 2],
    pub short: [Option<&'static str>; 2],
    pub get: fn(&SideStats) -> f64,
    pub set: fn(&mut SideStats, f64),
    pub sd: bool,
    /// Whether a campaign table must have it (`read_campaign`).
    pub required: bool,
}

impl SideField {
    /// The figure's name for `side` (`plateau_left_deg`).
    pub fn name(&self, side: Side) -> &'static str {
        self.names[side_index(side)]
    }
}

fn side_index(side: Side) -> usize {
    match side {
        Side::Left => 0,
        Side::Right => 1,
    }
}

/// A side's figures, in the order the campaign table has them (each for
/// the left side, then the right).
pub const SIDE_FIELDS: [SideField; 5] = [
    SideField {
        names: ["peak_left_deg", "peak_right_deg"],
        short: [None, None],
        get: |s| s.peak_deg,
        set: |s, v| s.peak_deg = v,
        sd: false,
        required: false,
    },
    SideField {
        names: ["plateau_left_deg", "plateau_right_deg"],
        short: [Some("plat_L"), Some("plat_R")],
        get: |s| s.plateau_deg,
        set: |s, v| s.plateau_deg = v,
        sd: false,
        required: true,
    },
    SideField {
        names: ["plateau_left_sd_deg", "plateau_right_sd_deg"],
        short: [None, None],
        get: |s| s.plateau_sd_deg,
        set: |s, v| s.plateau_sd_deg = v,
        sd: true,
        required: false,
    },
    SideField {
        names: ["plateau_left_meas_sd_deg", "plateau_right_meas_sd_deg"],
        short: [None, None],
        get: |s| s.plateau_meas_sd_deg,
        set: |s, v| s.plateau_meas_sd_deg = v,
        sd: true,
        required: false,
    },
    SideField {
        names: ["held_left_deg", "held_right_deg"],
        short: [Some("held_L"), Some("held_R")],
        get: |s| s.held_deg,
        set: |s, v| s.held_deg = v,
        sd: false,
        required: true,
    },
];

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

/// The campaign table's columns, in order (the run's, each side's figures,
/// the model's); the table, the HTML report and the terminal all take
/// theirs from here.
pub fn columns() -> &'static [CampaignColumn] {
    &COLUMNS
}

static COLUMNS: std::sync::LazyLock<Vec<CampaignColumn>> = std::sync::LazyLock::new(|| {
    let mut c = RUN_COLUMNS.to_vec();
    for f in &SIDE_FIELDS {
        for side in [Side::Left, Side::Right] {
            c.push(CampaignColumn {
                name: f.name(side),
                short: f.short[side_index(side)],
                value: Value::Side(side, f),
            });
        }
    }
    c.extend(MODEL_COLUMNS.iter().cloned());
    c
});

/// The run's own columns, before the sides'.
const RUN_COLUMNS: &[CampaignColumn] = &[
    CampaignColumn {
        name: "run",
        short: Some("run"),
        value: Value::Run(|r| Cell::Text(r.run.clone())),
    },
    CampaignColumn {
        name: "design",
        short: None,
        value: Value::Run(|r| Cell::Text(r.params().map(|p| p.name()).unwrap_or_default())),
    },
    CampaignColumn {
        name: "trial",
        short: None,
        value: Value::Run(|r| Cell::Count(r.trial as u64)),
    },
    CampaignColumn {
        name: "a_mm",
        short: None,
        value: Value::Run(|r| Cell::Number(r.a_mm)),
    },
    CampaignColumn {
        name: "c_mm",
        short: None,
        value: Value::Run(|r| Cell::Number(r.c_mm)),
    },
    CampaignColumn {
        name: "t_mm",
        short: None,
        value: Value::Run(|r| Cell::Number(r.t_mm)),
    },
    CampaignColumn {
        name: "class",
        short: Some("class"),
        value: Value::Run(|r| Cell::Text(r.class.as_str().into())),
    },
    CampaignColumn {
        name: "margin",
        short: Some("margin"),
        value: Value::Run(|r| Cell::Number(r.margin)),
    },
];

/// The model's columns and the run's notes, after the sides'.
const MODEL_COLUMNS: &[CampaignColumn] = &[
    CampaignColumn {
        name: "cycles",
        short: None,
        value: Value::Run(|r| Cell::Count(r.cycles as u64)),
    },
    CampaignColumn {
        name: "frames_flagged",
        short: None,
        value: Value::Run(|r| Cell::Count(r.frames_flagged as u64)),
    },
    CampaignColumn {
        name: "model_plateau_deg",
        short: Some("model"),
        value: Value::Run(|r| Cell::Number(r.model_value(|m| m.predicted_plateau_deg))),
    },
    CampaignColumn {
        name: "model_held_deg",
        short: None,
        value: Value::Run(|r| Cell::Number(r.model_value(|m| m.predicted_held_deg))),
    },
    CampaignColumn {
        name: "model_class",
        short: Some("model_class"),
        value: Value::Run(|r| {
            Cell::Text(
                r.model
                    .as_ref()
                    .map(|m| m.class_name().to_string())
                    .unwrap_or_default(),
            )
        }),
    },
    CampaignColumn {
        name: "plateau_diff_deg",
        short: None,
        value: Value::Run(|r| Cell::Number(r.model_value(|m| m.plateau_diff_deg))),
    },
    CampaignColumn {
        name: "held_diff_deg",
        short: None,
        value: Value::Run(|r| Cell::Number(r.model_value(|m| m.held_diff_deg))),
    },
    CampaignColumn {
        name: "phases_from",
        short: None,
        value: Value::Run(|r| Cell::Text(r.phases_from.clone())),
    },
    CampaignColumn {
        name: "reason",
        short: None,
        value: Value::Run(|r| Cell::Text(r.reason.clone())),
    },
];

/// The campaign table of `rows`, one column per entry of `COLUMNS`.
pub fn campaign_table(rows: &[RunSummary]) -> polars::prelude::DataFrame {
    use polars::prelude::*;
    let columns: Vec<Column> = columns()
        .iter()
        .map(|c| {
            let cells: Vec<Cell> = rows.iter().map(|r| c.cell(r)).collect();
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
    let cols: Vec<&CampaignColumn> = columns().iter().filter(|c| c.short.is_some()).collect();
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
            s += &cell(c, &c.cell(r).show());
        }
        s.push('\n');
    }
    s
}

/// A run as the campaign table has it: what `model fit` reads.
#[derive(Debug, Clone)]
pub struct CampaignRow {
    pub run: String,
    /// The design; NaN for a run of unknown design.
    pub params: RunParams,
    pub class: Stability,
    pub sides: Sides,
}

/// The runs of a campaign table (`campaign.parquet` or `.csv` as batch
/// writes it, or one made by hand with `run`, `a_mm`, `c_mm`, `t_mm`,
/// `class` and each side's plateau and held angle; the other figures of
/// `SIDE_FIELDS` are read when there): each figure a number or missing,
/// never infinite; a standard deviation never negative.
pub fn read_campaign(path: &Path) -> Result<crate::io::Loaded<Vec<CampaignRow>>> {
    use crate::io::{f64_column_or_nan, read_table, str_column};
    let loaded = read_table(path)?;
    let df = &*loaded;
    let runs = str_column(df, "run", path)?;
    // A run of unknown design has no a, c, t_B (null): NaN.
    let a = f64_column_or_nan(df, "a_mm", path)?;
    let c = f64_column_or_nan(df, "c_mm", path)?;
    let t = f64_column_or_nan(df, "t_mm", path)?;
    let class = str_column(df, "class", path)?;
    let mut sides = vec![
        Sides {
            left: SideStats::unmeasured(),
            right: SideStats::unmeasured(),
        };
        df.height()
    ];
    for f in &SIDE_FIELDS {
        for side in [Side::Left, Side::Right] {
            let name = f.name(side);
            if !f.required && df.column(name).is_err() {
                continue;
            }
            let v = f64_column_or_nan(df, name, path)?;
            if let Some(i) = v.iter().position(|x| x.is_infinite() || (f.sd && *x < 0.0)) {
                let want = if f.sd {
                    "a standard deviation: at least 0, or empty"
                } else {
                    "a finite angle, or empty"
                };
                return Err(Error::campaign(
                    path,
                    format!(
                        "row {} (run {}), column {name}: {}: expected {want}",
                        i + 1,
                        runs[i],
                        v[i]
                    ),
                ));
            }
            for (s, x) in sides.iter_mut().zip(v) {
                (f.set)(s.side_mut(side), x);
            }
        }
    }
    let rows = (0..df.height())
        .map(|i| {
            // A measured run may be unclear (the model never is).
            let class: Stability = class[i].parse().map_err(|_| {
                Error::campaign(path, format!("row {}: unknown class '{}'", i + 1, class[i]))
            })?;
            Ok(CampaignRow {
                run: runs[i].clone(),
                params: RunParams {
                    a_mm: a[i],
                    c_mm: c[i],
                    t_mm: t[i],
                },
                class,
                sides: sides[i],
            })
        })
        .collect::<Result<Vec<_>>>()?;
    Ok(loaded.same_origin(rows))
}
