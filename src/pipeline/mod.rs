//! The jobs the commands run, end to end with their outputs: the camera's
//! calibration (`calibrate`), one run (`run`: track, cycles, model join,
//! outputs), a compliance run (`compliance`), and the model's moment curve
//! and campaign fit (`model`). Each writes its run's folder staged beside
//! it (`staged`), all or nothing.

mod calibrate;
mod compliance;
mod model;
mod run;
mod staged;

pub use calibrate::{calibrate, Calibrated, CalibrationJob};
pub use compliance::{process_compliance, ComplianceInput};
pub use model::{fit_campaign, moment, FitOutput, Moment};
pub use run::{process_run, summary, RunInput, RunOptions, RunOutcome};
