//! `tracker`: from videos of a soft-robot T-platform to calibrated bending
//! angles, actuation cycles, stability classes and the physics model beside
//! them.
//!
//! The modules by layer, lowest first: each uses only the layers above it
//! in this list (`tests/it/layers.rs` checks it; docs/development.md,
//! draws them). A blank line ends a layer.

/// The library's error type.
pub mod error;

/// Atomic output files, Parquet and CSV tables, content hashes, small
/// numeric helpers.
pub mod io;

/// Camera intrinsics, poses and projection.
pub mod camera;
/// A run's parameters (a, c, t_B) and its name.
pub mod params;
/// The folders read and written, and the names of the files in them.
pub mod places;
/// Sides, stability classes, the protocol's timing and schedules.
pub mod protocol;
/// The rig file: boards and plate markers.
pub mod rig;
/// Loggers' sampled signals and their clocks' offsets.
pub mod signal;

/// The quasi-static physics model of the T-platform.
pub mod model;
/// Frames in: videos (decoded sequentially) and folders of images.
pub mod source;

/// Chessboards found, the camera calibrated, the motion plane fixed.
pub mod calibration;
/// The plate markers found in a frame.
pub mod detection;
/// Rigid fits of marker layouts in the motion plane.
pub mod kinematics;

/// Actuation cycles segmented, checked, measured and classified.
pub mod cycles;
/// Markers tracked through a video into the top plate's pose per frame.
pub mod tracking;

/// The compliance experiment: rope force to moment, stiffness regions.
pub mod compliance;
/// Self-sensing: the rolls' capacitances mapped to the angle, taught by
/// the tracked camera.
pub mod selfsense;
/// A run's summary and the campaign table's columns.
pub mod summary;

/// Figures and the HTML report, drawn from what they are given.
pub mod report;

/// The tracker as a real-time angle sensor, frame by frame.
pub mod live;
/// One run, a calibration, a compliance run, the model's outputs: each
/// job end to end with its outputs.
pub mod pipeline;

/// A campaign: runs scheduled, resumed, merged.
pub mod batch;

/// Test and demo tooling: the synthetic rig with exact ground truth. No
/// module above uses it.
pub mod synth;

/// Tooling: throughput against the decoder, the live path's latency.
pub mod bench;

pub use error::{Error, Result};
