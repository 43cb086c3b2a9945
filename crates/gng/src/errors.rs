//! Error types: one variant per invalid hyperparameter or input condition.

use thiserror::Error;

/// An invalid GNG hyperparameter, one variant per field.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
pub enum GngParamsError {
    /// `max_nodes` must be at least 2 (the network starts with two units).
    #[error("max_nodes must be >= 2")]
    MaxNodes,
    /// `lambda` (samples between insertions) must be at least 1.
    #[error("lambda must be >= 1")]
    Lambda,
    /// `eps_b` (winner learning rate) must lie in (0, 1].
    #[error("eps_b must lie in (0, 1]")]
    EpsB,
    /// `eps_n` (neighbour learning rate) must lie in [0, eps_b].
    #[error("eps_n must lie in [0, eps_b]")]
    EpsN,
    /// `max_edge_age` must be at least 1.
    #[error("max_edge_age must be >= 1")]
    MaxEdgeAge,
    /// `alpha` (error reduction at insertion) must lie in (0, 1].
    #[error("alpha must lie in (0, 1]")]
    Alpha,
    /// `error_decay` (`d`, applied to every error after every sample) must lie in (0, 1].
    #[error("error_decay must lie in (0, 1]")]
    ErrorDecay,
    /// `max_epochs` must be at least 1.
    #[error("max_epochs must be >= 1")]
    MaxEpochs,
    /// `target_quantisation_error`, when set, must be finite and >= 0.
    #[error("target_quantisation_error must be finite and >= 0")]
    TargetQuantisationError,
}

/// Invalid training or query data.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
pub enum SamplesError {
    /// No samples at all.
    #[error("the data set is empty")]
    Empty,
    /// The dimension is zero.
    #[error("the sample dimension must be >= 1")]
    ZeroDimension,
    /// The number of values is not a multiple of the dimension.
    #[error("{len} values do not split into rows of dimension {dim}")]
    RaggedLength {
        /// Number of values supplied.
        len: usize,
        /// Requested dimension.
        dim: usize,
    },
    /// A value is NaN or infinite.
    #[error("value {index} (row {row}) is not finite")]
    NotFinite {
        /// Flat index of the first offending value.
        index: usize,
        /// Row of the first offending value.
        row: usize,
    },
}

/// An inconsistent model (from `GngModel::from_parts` or deserialisation).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
pub enum ModelError {
    /// The dimension is zero.
    #[error("model dimension must be >= 1")]
    ZeroDimension,
    /// The weight vector length is not a multiple of the dimension.
    #[error("{len} weights do not split into units of dimension {dim}")]
    RaggedWeights {
        /// Number of weights.
        len: usize,
        /// Model dimension.
        dim: usize,
    },
    /// A model needs at least two units (the two-nearest search needs them).
    #[error("a model needs >= 2 units, got {0}")]
    TooFewUnits(usize),
    /// A weight is NaN or infinite.
    #[error("weight {0} is not finite")]
    NotFinite(usize),
    /// The error vector does not have one entry per unit.
    #[error("{errors} errors for {units} units")]
    ErrorCount {
        /// Number of errors.
        errors: usize,
        /// Number of units.
        units: usize,
    },
    /// An edge names a unit that does not exist.
    #[error("edge {edge} names unit {unit}, but there are {units} units")]
    EdgeOutOfRange {
        /// Edge position in the list.
        edge: usize,
        /// Offending unit index.
        unit: usize,
        /// Number of units.
        units: usize,
    },
    /// An edge joins a unit to itself.
    #[error("edge {0} is a self-loop")]
    SelfLoop(usize),
    /// The same pair of units appears twice.
    #[error("edge {0} duplicates an earlier edge")]
    DuplicateEdge(usize),
}

/// Failure of `fit` / `partial_fit`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
pub enum GngError {
    /// Invalid hyperparameters.
    #[error(transparent)]
    Params(#[from] GngParamsError),
    /// Invalid data.
    #[error(transparent)]
    Samples(#[from] SamplesError),
    /// The data dimension differs from the model's.
    #[error("data has dimension {data}, the model {model}")]
    DimensionMismatch {
        /// Model dimension.
        model: usize,
        /// Data dimension.
        data: usize,
    },
}
