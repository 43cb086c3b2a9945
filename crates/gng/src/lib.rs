//! Growing Neural Gas (to be documented).
#![warn(missing_docs)]

mod algorithm;
pub mod errors;
pub mod hyperparams;
pub mod landmarks;
pub mod metrics;
pub mod model;
pub mod samples;
pub mod skeleton;

pub use errors::{GngError, GngParamsError, ModelError, SamplesError};
pub use hyperparams::{GngParams, GngValidParams};
pub use model::{Edge, GngModel};
pub use samples::Samples;
