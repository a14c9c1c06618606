//! The jobs the commands run, end to end with their outputs: the camera's
//! calibration (`calibrate`), one run (`run`: track, cycles, model join,
//! outputs), a compliance run (`compliance`), and the model's moment curve
//! and campaign fit (`model`), the angle from a capacitance log
//! (`selfsense`). Each writes its outputs staged
//! (`io::StagedDir`, `io::StagedFiles`), all or nothing, and a run replaces
//! only a results folder made from the same video (`replace`).

mod calibrate;
mod compliance;
mod manifest;
mod model;
mod replace;
mod run;
mod selfsense;

pub use calibrate::{calibrate, Calibrated, CalibrationJob};
pub use compliance::{process_compliance, ComplianceInput};
pub use manifest::RunManifest;
pub use model::{fit_campaign, moment, FitOutput, Moment};
pub use run::{process_run, summary, Fingerprint, RunInput, RunOptions, RunOutcome, RunSpec};
pub use selfsense::{selfsense_predict, PredictRequest, Predicted};
