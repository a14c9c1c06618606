//! Tables: written as Parquet and CSV twins (NaN as null, each column's
//! description from docs/outputs.md in the Parquet schema), read back, and
//! their columns taken as numbers or text with errors naming the file.

use super::files::write_atomic;
use crate::error::{Error, Result};
use polars::prelude::*;
use std::collections::BTreeMap;
use std::path::Path;

/// The table with every NaN of its float columns made null: a value that
/// is missing (a flagged frame, an activation without a held angle) is
/// null in Parquet, which every reader's "drop missing" and "mean" skip,
/// and an empty field in CSV.
fn nan_to_null(df: &DataFrame) -> DataFrame {
    let cols: Vec<Column> = df
        .columns()
        .iter()
        .map(|c| match c.f64() {
            Ok(ca) => {
                let out: Float64Chunked = ca.iter().map(|v| v.filter(|x| !x.is_nan())).collect();
                out.with_name(c.name().clone()).into_column()
            }
            // Counts and indices as signed 64-bit integers, as a CSV reader
            // infers them: `frames_flagged - 1` never wraps in pandas.
            Err(_) if c.dtype().is_unsigned_integer() => {
                c.cast(&DataType::Int64).unwrap_or_else(|_| c.clone())
            }
            Err(_) => c.clone(),
        })
        .collect();
    DataFrame::new(df.height(), cols).expect("the same columns")
}

/// The one documented schema of every table (docs/outputs.md), embedded so
/// that each Parquet file carries its columns' descriptions.
const OUTPUTS_DOC: &str = include_str!("../../docs/outputs.md");

/// What docs/outputs.md says of one column of one table.
#[derive(Debug, Clone, PartialEq)]
pub struct ColumnDoc {
    pub unit: String,
    pub meaning: String,
}

/// The names a documentation row gives: every backticked name, with a
/// `{left,right}` group expanded (`plateau_{left,right}_deg` names
/// `plateau_left_deg` and `plateau_right_deg`).
fn row_names(cell: &str) -> Vec<String> {
    let mut names = Vec::new();
    for name in cell.split('`').skip(1).step_by(2) {
        match (name.find('{'), name.find('}')) {
            (Some(a), Some(b)) if a < b => {
                for part in name[a + 1..b].split(',') {
                    names.push(format!("{}{}{}", &name[..a], part, &name[b + 1..]));
                }
            }
            _ => names.push(name.to_string()),
        }
    }
    names
}

/// docs/outputs.md's description of column `column` of the table written
/// as `<stem>.parquet`: its section's row that names it, else the
/// section's "(every other column)" row. None if the table or the column
/// is not documented (a test keeps that from happening).
pub fn column_doc(stem: &str, column: &str) -> Option<ColumnDoc> {
    let heading = format!("/{stem}.{{parquet,csv}}`");
    let mut lines = OUTPUTS_DOC.lines();
    lines.find(|l| l.starts_with("## ") && l.contains(&heading))?;
    let mut fallback = None;
    for line in lines.take_while(|l| !l.starts_with("## ")) {
        let cells: Vec<&str> = line.split('|').map(str::trim).collect();
        let [_, names, unit, meaning, ..] = cells[..] else {
            continue;
        };
        let doc = |unit: &str| ColumnDoc {
            unit: unit.to_string(),
            meaning: meaning.to_string(),
        };
        if names == "(every other column)" {
            fallback = Some(doc(unit));
            continue;
        }
        // A row of several names may give a unit for each ("deg, s").
        let names = row_names(names);
        let units: Vec<&str> = unit.split(", ").collect();
        if let Some(i) = names.iter().position(|n| n == column) {
            return Some(doc(if units.len() == names.len() {
                units[i]
            } else {
                unit
            }));
        }
    }
    fallback
}

/// The Arrow schema of `df` in the oldest types, each field carrying its
/// `description` and `unit` from docs/outputs.md as field metadata.
fn documented_schema(df: &DataFrame, stem: &str) -> ArrowSchema {
    let mut schema = df.schema().to_arrow(CompatLevel::oldest());
    for field in schema.iter_values_mut() {
        if let Some(doc) = column_doc(stem, field.name.as_str()) {
            let mut meta = BTreeMap::new();
            meta.insert("description".into(), doc.meaning.as_str().into());
            if !doc.unit.is_empty() {
                meta.insert("unit".into(), doc.unit.as_str().into());
            }
            field.metadata = Some(std::sync::Arc::new(meta));
        }
    }
    schema
}

/// Writes `df` as `<stem>.parquet` and `<stem>.csv` in `dir`, each
/// atomically, missing values (NaN) as nulls, counts as signed 64-bit, each Parquet column
/// described (`documented_schema`).
pub fn write_table(df: &mut DataFrame, dir: &Path, stem: &str) -> Result<()> {
    write_table_as(df, dir, stem, stem)
}

/// `write_table` for a file whose name varies (`a18c24t140_moment`):
/// `doc_stem` names its docs/outputs.md section (`<run>_moment`).
pub fn write_table_as(df: &mut DataFrame, dir: &Path, stem: &str, doc_stem: &str) -> Result<()> {
    let df = &mut nan_to_null(df);
    let parquet = dir.join(format!("{stem}.parquet"));
    write_atomic(&parquet, |tmp| {
        let file = std::fs::File::create(tmp).map_err(|e| Error::io(tmp, e))?;
        // polars embeds the newest Arrow types (string_view), which
        // pyarrow before 15 refuses ("Unrecognized type: 24"); giving it
        // the schema key in the oldest types (large_utf8) keeps ours, and
        // carries the descriptions.
        let schema = documented_schema(df, doc_stem);
        let key = polars_parquet::write::schema_to_metadata_key(&schema);
        ParquetWriter::new(file)
            .with_key_value_metadata(Some(KeyValueMetadata::Static(vec![key])))
            .finish(df)
            .map(|_| ())
            .map_err(|source| table_error(&parquet, source))
    })?;
    write_csv(df, &dir.join(format!("{stem}.csv")))
}

/// Writes `df` as one CSV file, atomically. A text cell that a
/// spreadsheet would run as a formula (starting with `=`, `+`, `-`, `@`, a
/// tab or a carriage return: a name taken from a file) is written with a
/// leading `'`, as spreadsheets mark text; the Parquet twin keeps it as is.
pub fn write_csv(df: &mut DataFrame, path: &Path) -> Result<()> {
    let mut df = formulas_guarded(df);
    write_atomic(path, |tmp| {
        let mut file = std::fs::File::create(tmp).map_err(|e| Error::io(tmp, e))?;
        CsvWriter::new(&mut file)
            .finish(&mut df)
            .map_err(|source| table_error(path, source))
    })
}

/// A table's write error: the operating system's own when one is inside
/// it (a full disk reads "No space left on device", not the Parquet
/// writer's wrapping of it), else the table library's.
fn table_error(path: &Path, source: polars::error::PolarsError) -> Error {
    let text = source.to_string();
    let code = text
        .rsplit_once("(os error ")
        .and_then(|(_, rest)| rest.split_once(')'))
        .and_then(|(n, _)| n.parse::<i32>().ok());
    match code {
        Some(n) => Error::io(path, std::io::Error::from_raw_os_error(n)),
        None => Error::Table {
            path: path.to_path_buf(),
            source,
        },
    }
}

/// `df` with every text cell a spreadsheet would read as a formula
/// prefixed with `'`.
fn formulas_guarded(df: &DataFrame) -> DataFrame {
    let risky = |v: &str| v.starts_with(['=', '+', '-', '@', '\t', '\r']);
    let columns = df
        .columns()
        .iter()
        .map(|c| match c.str() {
            Ok(s) if s.iter().any(|v| v.is_some_and(risky)) => {
                let guarded: StringChunked = s
                    .iter()
                    .map(|v| {
                        v.map(|x| {
                            if risky(x) {
                                format!("'{x}")
                            } else {
                                x.to_string()
                            }
                        })
                    })
                    .collect();
                guarded.with_name(c.name().clone()).into_column()
            }
            _ => c.clone(),
        })
        .collect();
    DataFrame::new(df.height(), columns).unwrap_or_else(|_| df.clone())
}

/// Reads a CSV file with a header into a table (the file read once, its
/// hash taken from the same bytes).
pub fn read_csv(path: &Path) -> Result<super::Loaded<DataFrame>> {
    if let Some(why) = super::not_a_file(path) {
        return Err(Error::bad_file(path, why.why()));
    }
    // Types from every row: a log that starts with whole numbers ("0")
    // and turns to decimals later is still numbers.
    let bytes = super::loaded::read_input(path)?;
    let text = std::str::from_utf8(&bytes).map_err(|e| {
        let line = 1 + bytes[..e.valid_up_to()]
            .iter()
            .filter(|&&b| b == b'\n')
            .count();
        Error::bad_file(path, format!("line {line}: not UTF-8 text"))
    })?;
    // Blank lines at the end (an editor's, a logger's) are no rows.
    let text = format!("{}\n", text.trim_end());
    let table = CsvReadOptions::default()
        .with_has_header(true)
        .with_infer_schema_length(None)
        .into_reader_with_file_handle(std::io::Cursor::new(text.as_bytes()))
        .finish()
        .map_err(|source| match csv_advice(&text) {
            Some(advice) => Error::bad_file(path, advice),
            None => Error::Table {
                path: path.to_path_buf(),
                source,
            },
        })?;
    Ok(bytes.map(|_| table))
}

/// What is wrong with a CSV text whose rows do not have the header's
/// fields: a spreadsheet's semicolons and decimal commas, or a comma too
/// many; none when every row has the header's count.
fn csv_advice(text: &str) -> Option<String> {
    let mut lines = text.lines();
    let header = lines.next()?;
    // Commas inside double quotes are text, not separators.
    let fields = |l: &str| {
        let mut quoted = false;
        1 + l
            .chars()
            .filter(|&c| {
                if c == '"' {
                    quoted = !quoted;
                }
                c == ',' && !quoted
            })
            .count()
    };
    let want = fields(header);
    let (n, line) = lines
        .enumerate()
        .find(|(_, l)| !l.trim().is_empty() && fields(l) != want)?;
    let line_no = n + 2;
    if header.contains(';') || line.contains(';') {
        return Some(format!(
            "line {line_no}: fields separated by ';' (a spreadsheet's CSV with decimal commas?): save it with ',' between fields and '.' in numbers"
        ));
    }
    Some(format!(
        "line {line_no} has {} fields where the header has {want}: decimal commas ('0,5' for 0.5) or a stray ','? Numbers take a '.'",
        fields(line)
    ))
}

/// Reads a table written by `write_table`: Parquet by its extension,
/// else CSV (the file read once, its hash taken from the same bytes).
pub fn read_table(path: &Path) -> Result<super::Loaded<DataFrame>> {
    if path.extension().is_some_and(|e| e == "parquet") {
        return super::loaded::read_input(path)?.try_map(|bytes| {
            ParquetReader::new(std::io::Cursor::new(bytes))
                .finish()
                .map_err(|source| Error::Table {
                    path: path.to_path_buf(),
                    source,
                })
        });
    }
    read_csv(path)
}

/// A column cast to `dtype`, or an error naming the file and the column
/// (missing, or not `what`).
fn cast_column(
    df: &DataFrame,
    name: &str,
    path: &Path,
    dtype: DataType,
    what: &str,
) -> Result<Column> {
    df.column(name)
        .map_err(|_| {
            let have: Vec<&str> = df.get_column_names().iter().map(|c| c.as_str()).collect();
            Error::bad_file(
                path,
                format!("missing column '{name}' (its columns: {})", have.join(", ")),
            )
        })?
        .strict_cast(&dtype)
        .map_err(|_| Error::bad_file(path, format!("column '{name}' is not {what}")))
}

/// A column's values as floats (None where missing), or an error naming
/// the file and the column.
fn float_values(df: &DataFrame, name: &str, path: &Path) -> Result<Vec<Option<f64>>> {
    let col = cast_column(df, name, path, DataType::Float64, "numeric")?;
    let ca = col
        .f64()
        .map_err(|_| Error::bad_file(path, format!("column '{name}' is not numeric")))?;
    Ok(ca.iter().collect())
}

/// A column of one of our own tables where a missing value (null, an empty
/// CSV field) means "flagged": NaN there.
pub fn f64_column_or_nan(df: &DataFrame, name: &str, path: &Path) -> Result<Vec<f64>> {
    Ok(float_values(df, name, path)?
        .into_iter()
        .map(|v| v.unwrap_or(f64::NAN))
        .collect())
}

/// A float column of a table, or an error naming the file and the column
/// (and the first row with no number).
pub fn f64_column(df: &DataFrame, name: &str, path: &Path) -> Result<Vec<f64>> {
    float_values(df, name, path)?
        .into_iter()
        .enumerate()
        .map(|(i, v)| {
            v.ok_or_else(|| {
                Error::bad_file(
                    path,
                    format!("column '{name}', row {}: not a number", i + 1),
                )
            })
        })
        .collect()
}

/// A string column of a table, or an error naming the file and the column.
pub fn str_column(df: &DataFrame, name: &str, path: &Path) -> Result<Vec<String>> {
    let col = cast_column(df, name, path, DataType::String, "text")?;
    let ca = col
        .str()
        .map_err(|_| Error::bad_file(path, format!("column '{name}' is not text")))?;
    Ok(ca
        .iter()
        .map(|v| v.unwrap_or_default().to_string())
        .collect())
}
