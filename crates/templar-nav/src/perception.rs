//! The perception pipeline (paper section 3): exploration observations -> Growing Neural Gas ->
//! skeleton -> landmarks by persistence -> symmetry reduction -> identification threshold.
//!
//! 1. A GNG (Fritzke 1995) is fitted to every observation (stream [`GNG_STREAM`] of the master
//!    seed).
//! 2. Its skeleton keeps the topology without the spurious edges of high-dimensional triangles.
//! 3. The landmarks are the modes of the win-count density on the skeleton whose prominence
//!    exceeds `contexts.landmarks.persistence_fraction` of the highest peak (ToMATo): their
//!    number comes from the data and that one stated threshold.
//! 4. Every landmark becomes a [`RawLandmark`] (prototype = its basin's win-weighted mean, fine
//!    units = the weights of its basin's units, samples = observations they won), and
//!    [`ContextSet::build`] merges raw landmarks that are 90-degree rotations or mirror images of
//!    one another under the square's group (`contexts.merge_distance`), or under the trivial
//!    group when `contexts.symmetry` is off. With `contexts.raw_units` every unit is a context.
//! 5. `tau` is the `contexts.tau_percentile` quantile of the training observations'
//!    identification distances.

use std::time::Instant;

use gng::landmarks::{LandmarkError, Landmarks, PersistencePair, persistence_diagram};
use gng::skeleton::Skeleton;
use gng::{GngError, GngModel, Samples, SamplesError, metrics};
use serde::{Deserialize, Serialize};
use templar::context::{ContextError, ContextSet, RawLandmark};
use templar::symmetry::SymmetryGroup;
use thiserror::Error;

use crate::experiment::{ExperimentError, ExperimentSpec};
use crate::explore::Observations;
use crate::ring::{self, ACTIONS, PREDICATES, RingError};

/// Purpose of the GNG's stream: `templar::seed::stream(spec.seed, 0, GNG_STREAM)`. Far from the
/// per-world purposes of `streams`, which are used with world seeds, not the master seed.
pub const GNG_STREAM: u64 = 101;

/// Entries of the persistence diagram kept in the stats (the most prominent ones).
pub const DIAGRAM_ENTRIES: usize = 24;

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
    /// The observations are empty, ragged or not finite.
    #[error("observations: {0}")]
    Samples(#[from] SamplesError),
    /// The GNG fit failed.
    #[error("gng: {0}")]
    Gng(#[from] GngError),
    /// The mode analysis failed.
    #[error("landmarks: {0}")]
    Landmarks(#[from] LandmarkError),
    /// The symmetry group of the ring could not be built.
    #[error("symmetry: {0}")]
    Ring(#[from] RingError),
    /// Building or calibrating the context set failed.
    #[error("contexts: {0}")]
    Contexts(#[from] ContextError),
}

/// What the pipeline measured at each stage (written into the contexts file).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PerceptionStats {
    /// Observations the GNG was trained on.
    pub observations: usize,
    /// GNG units.
    pub nodes: usize,
    /// GNG edges.
    pub edges: usize,
    /// Mean Euclidean distance from an observation to its nearest unit.
    pub quantisation_error: f32,
    /// Fraction of observations whose two nearest units share no edge.
    pub topographic_error: f32,
    /// Edges left in the skeleton.
    pub skeleton_edges: usize,
    /// Connected components of the skeleton.
    pub components: usize,
    /// Landmarks before symmetry reduction.
    pub raw_landmarks: usize,
    /// Landmarks (contexts) after symmetry reduction.
    pub landmarks: usize,
    /// The persistence threshold in density units (fraction x highest peak).
    pub persistence_threshold: f32,
    /// Median over raw landmarks of the distance to the nearest other raw prototype, without
    /// symmetry: the scale the merge distance should be compared with.
    pub prototype_spacing: Option<f32>,
    /// The identification threshold.
    pub tau: f32,
    /// Share of training observations identified as familiar (`d < tau`).
    pub familiar_fraction: f32,
    /// The most prominent modes of the density (at most [`DIAGRAM_ENTRIES`]).
    pub persistence: Vec<PersistencePair>,
}

/// Seconds spent in each stage (not part of the file: it differs between runs).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct StageTimes {
    /// GNG fit.
    pub gng: f64,
    /// Quantisation and topographic error.
    pub metrics: f64,
    /// Skeleton.
    pub skeleton: f64,
    /// Landmarks and persistence diagram.
    pub landmarks: f64,
    /// Symmetry reduction and tau.
    pub contexts: f64,
}

/// The learned perception: the network, the contexts and how they came out.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Perception {
    /// The fitted network.
    pub model: GngModel,
    /// The landmark contexts with tau set.
    pub contexts: ContextSet,
    /// Measurements.
    pub stats: PerceptionStats,
    /// Seconds per stage of this run.
    #[serde(skip)]
    pub times: StageTimes,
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

/// Runs the whole pipeline on `observations`; `on_stage` is called with each stage's name as
/// it starts (for progress reporting).
pub fn learn_contexts_with(
    spec: &ExperimentSpec,
    observations: &Observations,
    on_stage: &dyn Fn(&str),
) -> Result<Perception, PerceptionError> {
    spec.validate()?;
    let rays = spec.sensors.rays;
    if observations.dim != rays {
        return Err(PerceptionError::Dimension {
            expected: rays,
            found: observations.dim,
        });
    }
    let samples = Samples::new(&observations.data, observations.dim)?;

    on_stage("gng");
    let clock = Instant::now();
    let params = spec.gng.clone().check().map_err(ExperimentError::from)?;
    let mut rng = templar::seed::stream(spec.seed, 0, GNG_STREAM);
    let model = params.fit(&samples, &mut rng)?;
    let gng = clock.elapsed().as_secs_f64();
    let mut perception = contexts_from_model(spec, observations, model, on_stage)?;
    perception.times.gng = gng;
    Ok(perception)
}

/// The pipeline after the GNG fit, on a `model` already fitted to `observations` (a run that
/// differs from another only in `contexts.*` reuses its network: the fit depends on the
/// observations, `gng.*` and the seed alone).
pub fn contexts_from_model(
    spec: &ExperimentSpec,
    observations: &Observations,
    model: GngModel,
    on_stage: &dyn Fn(&str),
) -> Result<Perception, PerceptionError> {
    spec.validate()?;
    let rays = spec.sensors.rays;
    if observations.dim != rays {
        return Err(PerceptionError::Dimension {
            expected: rays,
            found: observations.dim,
        });
    }
    if model.dim() != rays {
        return Err(PerceptionError::Dimension {
            expected: rays,
            found: model.dim(),
        });
    }
    let samples = Samples::new(&observations.data, observations.dim)?;
    let mut times = StageTimes::default();

    on_stage("metrics");
    let clock = Instant::now();
    let quantisation_error = metrics::quantisation_error(&model, &samples);
    let topographic_error = metrics::topographic_error(&model, &samples);
    times.metrics = clock.elapsed().as_secs_f64();

    on_stage("skeleton");
    let clock = Instant::now();
    let skeleton = Skeleton::from_model(&model);
    times.skeleton = clock.elapsed().as_secs_f64();

    on_stage("landmarks");
    let clock = Instant::now();
    let landmark_params = &spec.contexts.landmarks;
    let found = Landmarks::find(&model, &skeleton, &samples, landmark_params)?;
    let diagram = persistence_diagram(&model, &skeleton, &samples, landmark_params)?;
    let max_peak = diagram.iter().map(|p| p.peak).fold(0.0f32, f32::max);
    times.landmarks = clock.elapsed().as_secs_f64();

    on_stage("contexts");
    let clock = Instant::now();
    let group = context_group(spec)?;
    let merge_distance = spec.contexts.merge_distance;
    let (mut contexts, raw_landmarks, spacing) = if spec.contexts.raw_units {
        let units: Vec<Vec<f32>> = (0..model.len())
            .map(|u| model.weights(u).to_vec())
            .collect();
        let wins = metrics::win_counts(&model, &samples);
        let spacing = nearest_spacing(&units);
        let set = ContextSet::raw_units(&units, &wins, group, merge_distance)?;
        (set, units.len(), spacing)
    } else {
        let raw = raw_landmarks(&model, &found);
        let prototypes: Vec<Vec<f32>> = raw.iter().map(|r| r.prototype.clone()).collect();
        let count = raw.len();
        let set = ContextSet::build(raw, group, merge_distance)?;
        (set, count, nearest_spacing(&prototypes))
    };
    let tau = contexts.calibrate_tau(&observations.data, 100.0 * spec.contexts.tau_percentile)?;
    let mut familiar = 0usize;
    for o in observations.data.chunks_exact(rays) {
        familiar += usize::from(contexts.identify(o)?.familiar);
    }
    times.contexts = clock.elapsed().as_secs_f64();

    let stats = PerceptionStats {
        observations: samples.len(),
        nodes: model.len(),
        edges: model.edge_count(),
        quantisation_error,
        topographic_error,
        skeleton_edges: skeleton.edge_count(),
        components: skeleton.component_count(),
        raw_landmarks,
        landmarks: contexts.len(),
        persistence_threshold: landmark_params.persistence_fraction * max_peak,
        prototype_spacing: spacing,
        tau,
        familiar_fraction: familiar as f32 / samples.len() as f32,
        persistence: diagram.into_iter().take(DIAGRAM_ENTRIES).collect(),
    };
    Ok(Perception {
        model,
        contexts,
        stats,
        times,
    })
}

/// [`learn_contexts_with`] without stage reporting.
pub fn learn_contexts(
    spec: &ExperimentSpec,
    observations: &Observations,
) -> Result<Perception, PerceptionError> {
    learn_contexts_with(spec, observations, &|_| {})
}

/// One raw landmark per mode: its basin's units are its fine state space.
pub fn raw_landmarks(model: &GngModel, landmarks: &Landmarks) -> Vec<RawLandmark> {
    let mut raw: Vec<RawLandmark> = landmarks
        .prototypes
        .iter()
        .zip(&landmarks.samples_per_landmark)
        .map(|(prototype, &samples)| RawLandmark {
            prototype: prototype.clone(),
            fine: Vec::new(),
            units: Vec::new(),
            samples,
        })
        .collect();
    for (unit, &l) in landmarks.assignment.iter().enumerate() {
        if let Some(r) = raw.get_mut(l) {
            r.fine.push(model.weights(unit).to_vec());
            r.units.push(unit);
        }
    }
    raw
}

/// Median over `points` of the Euclidean distance to the nearest other point; `None` for
/// fewer than two points.
pub fn nearest_spacing(points: &[Vec<f32>]) -> Option<f32> {
    if points.len() < 2 {
        return None;
    }
    let mut nearest: Vec<f32> = points
        .iter()
        .enumerate()
        .map(|(i, a)| {
            points
                .iter()
                .enumerate()
                .filter(|&(j, _)| j != i)
                .map(|(_, b)| {
                    a.iter()
                        .zip(b)
                        .map(|(x, y)| (x - y) * (x - y))
                        .sum::<f32>()
                        .sqrt()
                })
                .fold(f32::INFINITY, f32::min)
        })
        .collect();
    nearest.sort_by(f32::total_cmp);
    Some(nearest[nearest.len() / 2])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spacing_is_the_median_nearest_distance() {
        let points = vec![vec![0.0, 0.0], vec![1.0, 0.0], vec![5.0, 0.0]];
        // Nearest distances 1, 1, 4 -> median 1.
        assert_eq!(nearest_spacing(&points), Some(1.0));
        assert_eq!(nearest_spacing(&points[..1]), None);
    }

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
