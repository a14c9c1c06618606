//! `tracker`: from videos of a soft-robot T-platform to calibrated bending
//! angles, actuation cycles, stability classes and the physics model beside
//! them.
//!
//! The modules in pipeline order, each using only those listed before it
//! (README, "Development", draws the layers):

/// A campaign: runs scheduled, resumed, merged.
pub mod batch;
/// Tooling: throughput against the decoder, the model grid's time.
pub mod bench;
/// Chessboards found, the camera calibrated, the motion plane fixed.
pub mod calibration;
/// Camera intrinsics, poses and projection.
pub mod camera;
/// The compliance experiment: rope force to moment, stiffness regions.
pub mod compliance;
/// Actuation cycles segmented, checked, measured and classified.
pub mod cycles;
/// The plate markers found in a frame.
pub mod detection;
/// The library's error type.
pub mod error;
/// Atomic output files, Parquet and CSV tables, small numeric helpers.
pub mod io;
/// Rigid fits of marker layouts in the motion plane.
pub mod kinematics;
/// The quasi-static physics model of MODEL.md.
pub mod model;
/// A run's parameters (a, c, t_B) and its name.
pub mod params;
/// One run: track, cycles, model join, outputs.
pub mod pipeline;
/// Sides, stability classes, the protocol's timing and schedules.
pub mod protocol;
/// Figures and the HTML report, drawn from what they are given.
pub mod report;
/// The rig file: boards and plate markers.
pub mod rig;
/// Frames in: videos (decoded sequentially) and folders of images.
pub mod source;
/// A run's summary and the campaign table's columns.
pub mod summary;
/// Test and demo tooling: the synthetic rig with exact ground truth. No
/// module above uses it (tests/layers.rs).
pub mod synth;
/// Markers tracked through a video into the top plate's pose per frame.
pub mod tracking;

pub use error::{Error, Result};
