//! The integration tests, one binary (one link of polars and OpenCV): a
//! module per area, and `support` for what they share.

mod support;

mod bad_input;
mod batch_truth;
mod boards;
mod calibration_truth;
mod camera_check;
mod compliance_truth;
mod confident;
mod cycles_truth;
mod data_safety;
mod decode;
mod docs_links;
mod faults;
mod fuzz_cli;
mod fuzz_lab;
mod inspect;
mod lab_day;
mod layers;
mod live;
mod locks;
mod model_checkpoints;
mod model_cli;
mod outputs_doc;
mod overlay;
mod print;
mod selfsense_truth;
mod synth_truth;
mod tracking_truth;
mod uncertainty_truth;
