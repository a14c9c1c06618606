//! Output files written atomically (temporary file, then rename) and tables
//! written as Parquet and CSV twins.

mod video;

pub use video::{Pixels, VideoFormat, VideoSink};

use crate::error::{Error, Result};
use polars::prelude::*;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// FNV-1a, 64 bits: a fast content hash for manifests and seeds (not for
/// anything adversarial).
pub fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, b| {
        (h ^ *b as u64).wrapping_mul(0x100_0000_01b3)
    })
}

/// Writes an 8-bit image of `w` x `h` pixels as PNG, atomically:
/// `channels` 1 (grey) or 3 (blue, green, red: OpenCV's order).
pub fn write_png(path: &Path, px: &[u8], (w, h): (usize, usize), channels: usize) -> Result<()> {
    use image::codecs::png::{CompressionType, FilterType, PngEncoder};
    use image::{ColorType, ImageEncoder};
    let rgb: Vec<u8>;
    let (px, colour) = match channels {
        1 => (px, ColorType::L8),
        3 => {
            rgb = px
                .chunks_exact(3)
                .flat_map(|p| [p[2], p[1], p[0]])
                .collect();
            (&rgb[..], ColorType::Rgb8)
        }
        n => {
            return Err(Error::bad_file(
                path,
                format!("a PNG of {n} channels: expected 1 or 3"),
            ))
        }
    };
    let mut png = Vec::new();
    PngEncoder::new_with_quality(&mut png, CompressionType::Fast, FilterType::Adaptive)
        .write_image(px, w as u32, h as u32, colour)
        .map_err(|e| Error::bad_file(path, format!("encoding PNG: {e}")))?;
    write_bytes(path, &png)
}

/// A temporary path beside `path`, unique to this process.
fn temp_path(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(format!(".{name}.{}.tmp", std::process::id()))
}

/// Writes a file by calling `write` on a temporary file beside it, then
/// renaming it into place: a reader never sees a half-written file.
pub fn write_atomic<F>(path: &Path, write: F) -> Result<()>
where
    F: FnOnce(&Path) -> Result<()>,
{
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    }
    let tmp = temp_path(path);
    let result =
        write(&tmp).and_then(|()| std::fs::rename(&tmp, path).map_err(|e| Error::io(path, e)));
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// Writes bytes atomically.
pub fn write_bytes(path: &Path, bytes: &[u8]) -> Result<()> {
    write_atomic(path, |tmp| {
        std::fs::write(tmp, bytes).map_err(|e| Error::io(path, e))
    })
}

/// Writes a value as pretty JSON, atomically.
pub fn write_json<T: serde::Serialize>(path: &Path, value: &T) -> Result<()> {
    let text = serde_json::to_string_pretty(value).expect("plain data serialises");
    write_bytes(path, format!("{text}\n").as_bytes())
}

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
            Err(_) => c.clone(),
        })
        .collect();
    DataFrame::new(df.height(), cols).expect("the same columns")
}

/// The one documented schema of every table (docs/outputs.md), embedded so
/// that each Parquet file carries its columns' descriptions.
const OUTPUTS_DOC: &str = include_str!("../docs/outputs.md");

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
/// atomically, missing values (NaN) as nulls, each Parquet column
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
            .map_err(|source| Error::Table {
                path: parquet.clone(),
                source,
            })
    })?;
    write_csv(df, &dir.join(format!("{stem}.csv")))
}

/// Writes `df` as one CSV file, atomically.
pub fn write_csv(df: &mut DataFrame, path: &Path) -> Result<()> {
    write_atomic(path, |tmp| {
        let mut file = std::fs::File::create(tmp).map_err(|e| Error::io(tmp, e))?;
        CsvWriter::new(&mut file)
            .finish(df)
            .map_err(|source| Error::Table {
                path: path.to_path_buf(),
                source,
            })
    })
}

/// Reads a CSV file with a header into a table.
pub fn read_csv(path: &Path) -> Result<DataFrame> {
    if !path.is_file() {
        return Err(Error::bad_file(path, "no such file"));
    }
    // Types from every row: a log that starts with whole numbers ("0")
    // and turns to decimals later is still numbers.
    CsvReadOptions::default()
        .with_has_header(true)
        .with_infer_schema_length(None)
        .try_into_reader_with_file_path(Some(path.to_path_buf()))
        .and_then(|r| r.finish())
        .map_err(|source| Error::Table {
            path: path.to_path_buf(),
            source,
        })
}

/// Reads a table written by `write_table`: Parquet by its extension,
/// else CSV.
pub fn read_table(path: &Path) -> Result<DataFrame> {
    if path.extension().is_some_and(|e| e == "parquet") {
        let file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
        return ParquetReader::new(file)
            .finish()
            .map_err(|source| Error::Table {
                path: path.to_path_buf(),
                source,
            });
    }
    read_csv(path)
}

/// A column's values as floats (None where missing), or an error naming
/// the file and the column.
fn float_values(df: &DataFrame, name: &str, path: &Path) -> Result<Vec<Option<f64>>> {
    let col = df
        .column(name)
        .map_err(|_| Error::bad_file(path, format!("missing column '{name}'")))?;
    let col = col
        .cast(&DataType::Float64)
        .map_err(|_| Error::bad_file(path, format!("column '{name}' is not numeric")))?;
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
    let col = df
        .column(name)
        .map_err(|_| Error::bad_file(path, format!("missing column '{name}'")))?;
    let col = col
        .cast(&DataType::String)
        .map_err(|_| Error::bad_file(path, format!("column '{name}' is not text")))?;
    let ca = col
        .str()
        .map_err(|_| Error::bad_file(path, format!("column '{name}' is not text")))?;
    Ok(ca
        .iter()
        .map(|v| v.unwrap_or_default().to_string())
        .collect())
}

/// Reads a number that serde_json wrote as null (it writes NaN and the
/// infinities so) back as NaN: `#[serde(deserialize_with = "nan_if_null")]`.
pub fn nan_if_null<'de, D: serde::Deserializer<'de>>(d: D) -> std::result::Result<f64, D::Error> {
    use serde::Deserialize;
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

/// NaN, for `#[serde(default = "nan")]`.
pub fn nan() -> f64 {
    f64::NAN
}

/// The distinct finite values, sorted (values within 1e-9 are one).
pub fn distinct(values: impl IntoIterator<Item = f64>) -> Vec<f64> {
    let mut v: Vec<f64> = values.into_iter().filter(|x| x.is_finite()).collect();
    v.sort_by(f64::total_cmp);
    v.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
    v
}

/// A file's content hash as manifests and provenance record it: XXH3-64
/// of its bytes (read in 1 MiB pieces) and its length.
pub fn hash_file(path: &Path) -> Result<String> {
    use std::io::Read;
    let mut f = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let mut h = xxhash_rust::xxh3::Xxh3::new();
    let mut buf = vec![0u8; 1 << 20];
    let mut len = 0u64;
    loop {
        let n = f.read(&mut buf).map_err(|e| Error::io(path, e))?;
        if n == 0 {
            break;
        }
        h.update(&buf[..n]);
        len += n as u64;
    }
    Ok(format!("{:016x}-{len}", h.digest()))
}

/// Where an output came from: the tool, the command line, when, the input
/// files (with content hashes) and the calibration with its stated
/// uncertainty. Every summary, track and campaign file carries one.
#[derive(Debug, Clone, Default, serde::Serialize, serde::Deserialize)]
pub struct Provenance {
    pub tool: String,
    pub command: Vec<String>,
    /// UTC, ISO 8601.
    pub created: String,
    pub inputs: Vec<Input>,
    pub calibration: Option<CalibrationRef>,
}

/// An input file: its path and content hash (None when it is not a file).
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct Input {
    pub path: String,
    pub hash: Option<String>,
}

/// The calibration an output was measured with, and what it states of
/// itself.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct CalibrationRef {
    pub path: String,
    pub hash: Option<String>,
    pub model: String,
    #[serde(deserialize_with = "nan_if_null", default = "nan")]
    pub rms_px: f64,
    #[serde(deserialize_with = "nan_if_null", default = "nan")]
    pub plane_uncertainty_mm: f64,
    #[serde(deserialize_with = "nan_if_null", default = "nan")]
    pub angle_uncertainty_deg: f64,
}

impl Input {
    pub fn of(path: &Path) -> Input {
        Input {
            path: path.to_string_lossy().into_owned(),
            hash: hash_file(path).ok(),
        }
    }
}

impl Provenance {
    /// This process's provenance for outputs made from `inputs`.
    pub fn new(inputs: &[&Path], calibration: Option<CalibrationRef>) -> Provenance {
        Provenance {
            tool: format!("tracker {}", env!("CARGO_PKG_VERSION")),
            command: std::env::args().collect(),
            created: utc_now(),
            inputs: inputs.iter().map(|p| Input::of(p)).collect(),
            calibration,
        }
    }
}

/// The current time in UTC, ISO 8601 to the second.
fn utc_now() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs() as i64)
        .unwrap_or(0);
    let (days, rem) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    // Civil date from days since 1970-01-01 (Howard Hinnant's algorithm).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + if m <= 2 { 1 } else { 0 };
    format!(
        "{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:02}Z",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    )
}
