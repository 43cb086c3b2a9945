//! The one progress type of the pipeline: a domain's exploration, perception and training
//! report their stages through [`Progress`]; `()` ignores it.

/// Pipeline stages, in the order a run meets them.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stage {
    /// Exploring training instances for the observations the contexts are learned from (one
    /// tick per instance).
    Explore,
    /// Fitting the Growing Neural Gas to the observations.
    Gng,
    /// The network's quantisation and topographic errors.
    Metrics,
    /// The skeleton of the network.
    Skeleton,
    /// Landmarks and their persistence.
    Landmarks,
    /// Contexts reduced by the symmetry group, and their fine units.
    Contexts,
    /// Sampling and identifying start pools (one tick per instance).
    Starts,
    /// Learning and feasibility (one tick per (landmark, predicate)).
    Learning,
    /// Robustness rollouts in fresh instances (one tick per capability).
    Robustness,
    /// Joint rollouts of candidate simplices (one tick per candidate).
    Joint,
}

/// Receives the stages of a run and their ticks; `()` ignores them.
pub trait Progress: Sync {
    /// A stage begins with `total` ticks (0: a stage that does not count its work).
    fn stage(&self, stage: Stage, total: u64);
    /// One unit of the current stage is done (from any thread).
    fn tick(&self);
}

impl Progress for () {
    fn stage(&self, _: Stage, _: u64) {}
    fn tick(&self) {}
}
