//! The generic training pipeline (paper sections 4 and 6) behind a [`Domain`].
//!
//! A domain supplies instances, rollouts and predicates ([`domain`]); [`train_library`] turns
//! them into a capability library:
//!
//! 1. **Start pools** ([`StartPools`]): in every training instance, candidate starts are
//!    identified; each landmark gets the starts familiarly identified as it, with the group
//!    element `g` of the identification.
//! 2. **Local tasks** ([`RolloutTask`]): for a landmark `L` and canonical predicate `p~`,
//!    rollouts from `L`'s pool in the canonical frame of their start.
//! 3. **Learning and feasibility** ([`train_pairs`]): model-based learning of every (landmark,
//!    predicate) from its own stream, untried actions settled to the domain's prior
//!    ([`settle_untried`]); the learned policy, a random one and the straight-line one are
//!    measured from exactly the same starts and noise, and the pair is feasible when the
//!    learned success reaches the bound.
//! 4. **Robustness** (eq. 4) from rollouts in fresh instances, recording the context
//!    transitions.
//! 5. **Joint evidence** of capability pairs with predicates the domain says may hold together
//!    ([`Domain::predicate_pairs`]), executed by the blend ([`crate::policy::blend_among`]);
//!    the complex admits the pairs whose Wilson lower bound passes the joint rule.
//!
//! Lifelong learning of a new context calls the same [`train_pairs`] for the new landmark, so
//! its streams are those full training would give the pair, by construction.
//!
//! # Streams
//!
//! Pair `(l, p)` has index `l x predicates + p` (candidate pair `k` of the complex: index `k`).
//! Its learner draws from `seed::stream(seed, index, purpose)`, and its task (starts and
//! noise seeds) from [`task_stream`]`(seed, purpose, index)`, for the purposes of [`purpose`].

pub mod domain;
mod pipeline;
mod pools;
mod reward;
mod settle;
pub mod spec;
mod task;

use rand_chacha::ChaCha8Rng;
use thiserror::Error;

pub use crate::progress::{Progress, Stage};
pub use domain::{Domain, Moved, Outcome, Population, Rollout, Sampled, world_seed};
pub use pipeline::{
    LandmarkCapabilities, instances, train_in_instances, train_library, train_pairs,
};
pub use pools::{Start, StartPools};
pub use reward::Reward;
pub use settle::{VisitCounting, settle_untried};
pub use spec::{TrainingSpec, TrainingSpecError};
pub use task::{RolloutTask, run_rollouts};

use crate::capability::{CapabilityError, Feasibility};
use crate::complex::{ComplexError, JointRule};
use crate::context::{ContextError, DomainMismatch};
use crate::policy::{LearnError, ModelBasedParams};
use crate::seed::{mix, stream};

/// Purposes of the training streams (`seed::stream(seed, index, purpose)`).
pub mod purpose {
    /// Learning of pair `index`.
    pub const LEARN: u64 = 201;
    /// Feasibility rollouts (learned, random and straight from the same starts).
    pub const FEASIBILITY: u64 = 202;
    /// Robustness rollouts in fresh instances.
    pub const ROBUSTNESS: u64 = 203;
    /// Joint rollouts of a candidate simplex.
    pub const JOINT: u64 = 204;
    /// The random baseline's action choices.
    pub const RANDOM_POLICY: u64 = 205;
}

/// The stream a task of `purpose` and item `index` draws its starts and noise seeds from: apart
/// from the learner's `stream(seed, index, purpose)`, so the same starts meet every policy.
pub fn task_stream(seed: u64, purpose: u64, index: u64) -> ChaCha8Rng {
    stream(seed, mix(purpose, index), 0)
}

/// The budgets and rules of training, from a domain's [`TrainingSpec`] ([`TrainingSpec::params`]);
/// [`TrainParams::check`] validates them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrainParams {
    /// The master seed of every training stream.
    pub seed: u64,
    /// Training instances (start pools for learning, feasibility and joint rollouts).
    pub training_instances: usize,
    /// Fresh instances for robustness.
    pub robustness_instances: usize,
    /// Candidate starts sampled per instance.
    pub starts_per_instance: usize,
    /// Steps a rollout gets (the learner's step cap too).
    pub step_budget: u64,
    /// The model-based learner of every capability.
    pub learner: ModelBasedParams,
    /// Rollouts of the feasibility and robustness estimates per capability.
    pub rollouts: u64,
    /// The feasibility bound on the learned success.
    pub feasibility: Feasibility,
    /// Joint rollouts per candidate simplex.
    pub joint_rollouts: u64,
    /// When a simplex enters the complex.
    pub joint_rule: JointRule,
}

impl TrainParams {
    /// Checks the learner (with the step budget as its step cap).
    pub fn check(&self) -> Result<crate::policy::ModelBased, TrainError> {
        self.learner
            .check(self.step_budget)
            .map_err(TrainError::Learner)
    }
}

/// Anything that stops training.
#[derive(Debug, Error)]
pub enum TrainError {
    /// The learner's parameters are out of range.
    #[error("learner: {0}")]
    Learner(LearnError),
    /// An instance could not be made.
    #[error("{population:?} instance {index}: {source}")]
    Instance {
        /// Which population.
        population: Population,
        /// Index of the instance in its population.
        index: usize,
        /// Why (the domain's error).
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// The starts of an instance could not be sampled.
    #[error("starts of instance {index}: {source}")]
    Starts {
        /// Index of the instance in its pool.
        index: usize,
        /// Why (the domain's error).
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// The contexts do not fit the domain (observation size).
    #[error("contexts: {0}")]
    Contexts(#[from] ContextError),
    /// The contexts were learned for another domain.
    #[error(transparent)]
    Fit(#[from] DomainMismatch),
    /// Policy learning failed.
    #[error("learning (landmark {landmark}, predicate {predicate}): {source}")]
    Learn {
        /// The landmark.
        landmark: usize,
        /// The canonical predicate.
        predicate: usize,
        /// Why.
        source: LearnError,
    },
    /// Two capabilities for one pair (a bug, reported rather than panicking).
    #[error(transparent)]
    Capability(#[from] CapabilityError),
    /// The complex could not be built.
    #[error(transparent)]
    Complex(#[from] ComplexError),
}

/// Anything that stops a domain's training: its spec (`S`, the domain's own error), or the
/// pipeline.
#[derive(Debug, Error)]
pub enum TrainingError<S: std::error::Error + 'static> {
    /// The spec is out of range.
    #[error(transparent)]
    Spec(S),
    /// The pipeline failed.
    #[error(transparent)]
    Train(#[from] TrainError),
}

/// Wall-clock seconds per stage.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct TrainingTimes {
    /// Instances and start pools (training and robustness).
    pub starts: f64,
    /// Learning and feasibility.
    pub learning: f64,
    /// Robustness rollouts.
    pub robustness: f64,
    /// Joint rollouts and the complex.
    pub joint: f64,
}

/// A trained library with the time each stage took.
#[derive(Debug, Clone)]
pub struct Trained {
    /// The library.
    pub library: crate::library::CapabilityLibrary,
    /// Seconds per stage (not in the library: it must be bit-identical across runs).
    pub times: TrainingTimes,
}
