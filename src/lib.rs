//! `tracker`: from videos of a soft-robot T-platform to calibrated bending
//! angles, actuation cycles, stability classes and the physics model beside
//! them.
//!
//! Data flows one way: [`synth`] makes frames with exact truth;
//! [`rig`] and [`camera`] describe what is filmed and through what;
//! [`protocol`] says which roll is on when.

pub mod batch;
pub mod calibration;
pub mod camera;
pub mod cycles;
pub mod detection;
pub mod error;
pub mod io;
pub mod kinematics;
pub mod model;
pub mod params;
pub mod protocol;
pub mod report;
pub mod rig;
pub mod synth;
pub mod tracking;

pub use error::{Error, Result};
