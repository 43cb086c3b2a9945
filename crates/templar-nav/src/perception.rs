//! The perception pipeline of the navigation domain (paper section 3): the core pipeline
//! ([`templar::perception`]) on the ring of ranges, reduced under the square's group.
//!
//! The GNG draws from stream [`GNG_STREAM`] of the master seed; the parameters come from
//! `spec.gng` and `spec.contexts`, the group from [`context_group`] (the trivial group when
//! `contexts.symmetry` is off).

use gng::GngModel;
use templar::perception::{self as core, ContextParams};
use templar::progress::Progress;
use templar::symmetry::SymmetryGroup;
use thiserror::Error;

pub use templar::perception::{
    DIAGRAM_ENTRIES, Perception, PerceptionStats, StageTimes, nearest_spacing, raw_landmarks,
};

use crate::experiment::{ExperimentError, ExperimentSpec};
use crate::explore::Observations;
use crate::ring::{self, ACTIONS, PREDICATES, RingError};

/// Purpose of the GNG's stream (defined in [`crate::streams`]).
pub use crate::streams::GNG as GNG_STREAM;

/// Why the contexts could not be learned.
#[derive(Debug, Error)]
pub enum PerceptionError {
    /// The spec is invalid.
    #[error(transparent)]
    Spec(#[from] ExperimentError),
    /// The observations' dimension differs from the spec's number of rays.
    #[error("observations have {found} entries, the spec has {expected} rays")]
    Dimension {
        /// `sensors.rays`.
        expected: usize,
        /// The observations' dimension.
        found: usize,
    },
    /// The symmetry group of the ring could not be built.
    #[error("symmetry: {0}")]
    Ring(#[from] RingError),
    /// The core pipeline failed.
    #[error(transparent)]
    Pipeline(#[from] core::PerceptionError),
}

/// The group the contexts are reduced under: the square's on the ring, or the trivial one.
pub fn context_group(spec: &ExperimentSpec) -> Result<SymmetryGroup, PerceptionError> {
    let rays = spec.sensors.rays;
    Ok(if spec.contexts.symmetry {
        ring::square_ring(rays)?
    } else {
        SymmetryGroup::trivial(rays, ACTIONS, PREDICATES)
    })
}

/// The core's context parameters from `spec.contexts`.
fn context_params(spec: &ExperimentSpec) -> ContextParams {
    let c = &spec.contexts;
    ContextParams {
        landmarks: c.landmarks,
        merge_distance: c.merge_distance,
        tau_percentile: c.tau_percentile,
        raw_units: c.raw_units,
    }
}

/// Checks the spec and that `observations` are rings of `sensors.rays` ranges.
fn check(spec: &ExperimentSpec, observations: &Observations) -> Result<(), PerceptionError> {
    spec.validate()?;
    let rays = spec.sensors.rays;
    if observations.dim != rays {
        return Err(PerceptionError::Dimension {
            expected: rays,
            found: observations.dim,
        });
    }
    Ok(())
}

/// Runs the whole pipeline on `observations`; `progress` gets each stage as it starts.
pub fn learn_contexts_with(
    spec: &ExperimentSpec,
    observations: &Observations,
    progress: &dyn Progress,
) -> Result<Perception, PerceptionError> {
    check(spec, observations)?;
    let gng = spec.gng.clone().check().map_err(ExperimentError::from)?;
    let mut rng = templar::seed::stream(spec.seed, 0, GNG_STREAM);
    Ok(core::learn_contexts_with(
        &observations.data,
        &gng,
        &context_params(spec),
        context_group(spec)?,
        &mut rng,
        progress,
    )?)
}

/// The pipeline after the GNG fit, on a `model` already fitted to `observations` (a run that
/// differs from another only in `contexts.*` reuses its network: the fit depends on the
/// observations, `gng.*` and the seed alone).
pub fn contexts_from_model(
    spec: &ExperimentSpec,
    observations: &Observations,
    model: GngModel,
    progress: &dyn Progress,
) -> Result<Perception, PerceptionError> {
    check(spec, observations)?;
    Ok(core::contexts_from_model(
        &observations.data,
        model,
        &context_params(spec),
        context_group(spec)?,
        progress,
    )?)
}

/// [`learn_contexts_with`] without stage reporting.
pub fn learn_contexts(
    spec: &ExperimentSpec,
    observations: &Observations,
) -> Result<Perception, PerceptionError> {
    learn_contexts_with(spec, observations, &())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrong_dimension_is_an_error() {
        let spec = ExperimentSpec::default();
        let observations = Observations {
            data: vec![0.5; 16 * 10],
            dim: 16,
            worlds: 1,
        };
        let err = learn_contexts(&spec, &observations).unwrap_err();
        assert!(matches!(
            err,
            PerceptionError::Dimension {
                expected: 32,
                found: 16
            }
        ));
    }
}
