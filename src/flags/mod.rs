//! The command line's flags, in ripgrep's shape: `lowargs` (with `synth`,
//! `model` and `selfsense`) declares the arguments as given, each value
//! typed by its parser in `values`; `hiargs` validates them into the
//! library's options. Nothing here runs a job or prints: `cli` does that.

mod hiargs;
mod lowargs;
mod model;
mod selfsense;
mod synth;
mod values;

pub(crate) use lowargs::*;
pub(crate) use model::{ModelAction, ModelArgs, ModelSetup};
pub(crate) use selfsense::{Action, SelfsenseArgs};
pub(crate) use synth::SynthArgs;
