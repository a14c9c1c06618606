//! Where an output came from: the tool, the command line, when, the input
//! files with their content hashes, and the calibration.

use super::numbers::{nan, nan_if_null};

/// The tool, its version and the commit it was built from, as every
/// output's provenance records it (`tracker 0.2.0 (1c95792a0b3d)`).
pub const VERSION: &str = concat!(
    "tracker ",
    env!("CARGO_PKG_VERSION"),
    " (",
    env!("TRACKER_COMMIT"),
    ")"
);

/// Where an output came from: the tool, the command line, when, the input
/// files (with content hashes) and the calibration with its stated
/// uncertainty. Every summary, track and campaign file carries one.
#[derive(Debug, Clone, Default, serde::Serialize, serde::Deserialize)]
pub struct Provenance {
    /// `tracker`, its version and the commit it was built from.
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
    /// What the calibration warned of (a reduced lens model, poor
    /// coverage of the image), as its camera file records it.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub warnings: Vec<String>,
}

impl Provenance {
    /// This process's provenance for outputs made from `inputs`
    /// (`Loaded::input`).
    pub fn new(inputs: Vec<Input>, calibration: Option<CalibrationRef>) -> Provenance {
        Provenance {
            tool: VERSION.to_string(),
            command: std::env::args().collect(),
            created: utc_now(),
            inputs,
            calibration,
        }
    }
}

/// The current time in UTC, ISO 8601 to the second.
pub fn utc_now() -> String {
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
