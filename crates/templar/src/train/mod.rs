//! The generic training pipeline (paper sections 4 and 6) behind a [`Domain`].
//!
//! A domain supplies instances, rollouts and predicates ([`domain`]); the core turns them into
//! a capability library: start pools per landmark, model-based learning of every (landmark,
//! predicate), feasibility against random and straight-line baselines, robustness in fresh
//! instances with the context transitions, and joint evidence for the complex.

pub mod domain;

pub use domain::{Domain, Moved, Outcome, Population, Rollout, Sampled};
