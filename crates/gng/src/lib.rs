//! # gng: a Growing Neural Gas
//!
//! A Growing Neural Gas (Fritzke 1995, "A growing neural gas network learns topologies") is a
//! self-organising network of units in data space. For each sample the nearest unit (the
//! winner) and its topological neighbours move toward it, the winner and the second-nearest
//! unit are joined by an edge (competitive Hebbian learning), edges that are not refreshed age
//! out, and every `lambda` samples a unit is inserted where the accumulated quantisation error
//! is largest. The network grows to `max_nodes` units whose edges follow the topology of the
//! data: separate clusters become separate components, a ring a cycle.
//!
//! The pipeline used for landmark contexts (Rosman & Ramamoorthy 2012, section 3):
//!
//! 1. [`GngParams`] -> [`GngParams::check`] -> [`GngValidParams::fit`] -> [`GngModel`]
//!    ([`GngModel::partial_fit`] continues training, for lifelong learning);
//! 2. [`skeleton::Skeleton::from_model`] removes spurious edges (the longest side of a
//!    triangle) without changing connected components;
//! 3. [`landmarks::Landmarks::find`] keeps the modes of the density on the skeleton whose
//!    prominence exceeds a threshold (ToMATo), so the number of landmarks comes from the data.
//!
//! [`metrics`] measures quantisation and topographic error and win counts.
//!
//! ```
//! use gng::landmarks::{LandmarkParams, Landmarks};
//! use gng::skeleton::Skeleton;
//! use gng::{GngParams, Samples, metrics};
//! use rand::{Rng, SeedableRng};
//!
//! // Two separate rings of radius 1, centred at (0, 0) and (4, 0).
//! let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
//! let mut data = Vec::new();
//! for k in 0..4000 {
//!     let t = rng.random_range(0.0..std::f32::consts::TAU);
//!     let cx = if k % 2 == 0 { 0.0 } else { 4.0 };
//!     data.extend([cx + t.cos(), t.sin()]);
//! }
//! let samples = Samples::new(&data, 2)?;
//!
//! let params = GngParams::new().max_nodes(40).eps_b(0.2).eps_n(0.006).max_epochs(5).check()?;
//! let model = params.fit(&samples, &mut rng)?;
//! assert_eq!(model.len(), 40);
//! assert_eq!(model.component_count(), 2);
//! assert!(metrics::topographic_error(&model, &samples) < 0.05);
//!
//! let skeleton = Skeleton::from_model(&model);
//! assert_eq!(skeleton.component_count(), 2);
//! let landmarks = Landmarks::find(&model, &skeleton, &samples, &LandmarkParams::default())?;
//! assert!(landmarks.len() >= 2); // at least one per ring
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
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
pub use landmarks::{LandmarkParams, Landmarks};
pub use model::{Edge, GngModel};
pub use samples::Samples;
pub use skeleton::Skeleton;
