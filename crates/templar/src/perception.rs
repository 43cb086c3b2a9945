//! The perception pipeline (paper section 3), for any domain: observations -> Growing Neural
//! Gas -> skeleton -> landmarks by persistence -> symmetry reduction -> identification threshold.
//!
//! 1. A GNG (Fritzke 1995) is fitted to every observation, from the caller's stream.
//! 2. Its skeleton keeps the topology without the spurious edges of high-dimensional triangles.
//! 3. The landmarks are the modes of the win-count density on the skeleton whose prominence
//!    exceeds `landmarks.persistence_fraction` of the highest peak (ToMATo): their number comes
//!    from the data and that one stated threshold.
//! 4. Every landmark becomes a [`RawLandmark`] (prototype = its basin's win-weighted mean, fine
//!    units = the weights of its basin's units, samples = observations they won), and
//!    [`ContextSet::build`] merges raw landmarks that are images of one another under the
//!    domain's [`SymmetryGroup`] (closer than `merge_distance`). With `raw_units` every unit is
//!    a context.
//! 5. `tau` is the `tau_percentile` quantile of the training observations' identification
//!    distances.
//!
//! A domain supplies the observations, the group and the parameters; nothing here knows what an
//! observation measures.

use std::time::Instant;

use gng::landmarks::{
    LandmarkError, LandmarkParams, Landmarks, PersistencePair, persistence_diagram_with_wins,
};
use gng::skeleton::Skeleton;
use gng::{GngError, GngModel, GngValidParams, Samples, SamplesError, metrics};
use rand::Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::context::{ContextError, ContextSet, RawLandmark};
use crate::progress::{Progress, Stage};
use crate::symmetry::SymmetryGroup;

/// Entries of the persistence diagram kept in the stats (the most prominent ones).
pub const DIAGRAM_ENTRIES: usize = 24;

/// Why the contexts could not be learned.
#[derive(Debug, Error)]
pub enum PerceptionError {
    /// The observations' or the model's dimension differs from the group's.
    #[error("{what} has dimension {found}, the symmetry group acts on {expected}")]
    Dimension {
        /// What had the wrong dimension ("observations", "model").
        what: &'static str,
        /// The group's observation dimension.
        expected: usize,
        /// The dimension found.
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
    /// Building or calibrating the context set failed.
    #[error("contexts: {0}")]
    Contexts(#[from] ContextError),
}

/// How GNG units become contexts (the domain picks the values; see each domain's spec).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContextParams {
    /// The mode analysis that turns the skeleton into landmarks.
    pub landmarks: LandmarkParams,
    /// Two landmarks are one up to symmetry when some group element brings their prototypes
    /// closer than this (Euclidean, in observation units).
    pub merge_distance: f32,
    /// `tau` is this percentile (in (0, 1]) of the training observations' identification
    /// distances: beyond it an observation is unfamiliar.
    pub tau_percentile: f32,
    /// Use every GNG unit as its own context (the raw-nodes ablation).
    pub raw_units: bool,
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

/// Runs the whole pipeline on `observations` (rows of `group.observation_dim()` entries), the
/// GNG drawing from `rng`; `progress` gets each stage as it starts.
pub fn learn_contexts_with(
    observations: &[f32],
    gng: &GngValidParams,
    params: &ContextParams,
    group: SymmetryGroup,
    rng: &mut impl Rng,
    progress: &dyn Progress,
) -> Result<Perception, PerceptionError> {
    let dim = group.observation_dim();
    let samples = Samples::new(observations, dim)?;
    progress.stage(Stage::Gng, 0);
    let clock = Instant::now();
    let model = gng.fit(&samples, rng)?;
    let gng_seconds = clock.elapsed().as_secs_f64();
    let mut perception = contexts_from_model(observations, model, params, group, progress)?;
    perception.times.gng = gng_seconds;
    Ok(perception)
}

/// The pipeline after the GNG fit, on a `model` already fitted to `observations` (a run that
/// differs from another only in the context parameters reuses its network).
pub fn contexts_from_model(
    observations: &[f32],
    model: GngModel,
    params: &ContextParams,
    group: SymmetryGroup,
    progress: &dyn Progress,
) -> Result<Perception, PerceptionError> {
    let dim = group.observation_dim();
    if model.dim() != dim {
        return Err(PerceptionError::Dimension {
            what: "model",
            expected: dim,
            found: model.dim(),
        });
    }
    let samples = Samples::new(observations, dim)?;
    let mut times = StageTimes::default();

    progress.stage(Stage::Metrics, 0);
    let clock = Instant::now();
    let quality = metrics::quality(&model, &samples);
    let (quantisation_error, topographic_error) =
        (quality.quantisation_error, quality.topographic_error);
    times.metrics = clock.elapsed().as_secs_f64();

    progress.stage(Stage::Skeleton, 0);
    let clock = Instant::now();
    let skeleton = Skeleton::from_model(&model);
    times.skeleton = clock.elapsed().as_secs_f64();

    progress.stage(Stage::Landmarks, 0);
    let clock = Instant::now();
    let landmark_params = &params.landmarks;
    let wins = &quality.wins;
    let found = Landmarks::find_with_wins(&model, &skeleton, &samples, wins, landmark_params)?;
    let diagram =
        persistence_diagram_with_wins(&model, &skeleton, &samples, wins, landmark_params)?;
    let max_peak = diagram.iter().map(|p| p.peak).fold(0.0f32, f32::max);
    times.landmarks = clock.elapsed().as_secs_f64();

    progress.stage(Stage::Contexts, 0);
    let clock = Instant::now();
    let merge_distance = params.merge_distance;
    let (mut contexts, raw_count, spacing) = if params.raw_units {
        let units: Vec<Vec<f32>> = (0..model.len())
            .map(|u| model.weights(u).to_vec())
            .collect();
        let spacing = nearest_spacing(&units);
        let set = ContextSet::raw_units(&units, &quality.wins, group, merge_distance)?;
        (set, units.len(), spacing)
    } else {
        let raw = raw_landmarks(&model, &found);
        let prototypes: Vec<Vec<f32>> = raw.iter().map(|r| r.prototype.clone()).collect();
        let count = raw.len();
        let set = ContextSet::build(raw, group, merge_distance)?;
        (set, count, nearest_spacing(&prototypes))
    };
    let tau = contexts.calibrate_tau(observations, 100.0 * params.tau_percentile)?;
    let familiar = observations
        .par_chunks_exact(dim)
        .map(|o| contexts.identify(o).map(|id| usize::from(id.familiar)))
        .try_reduce(|| 0, |a, b| Ok(a + b))?;
    times.contexts = clock.elapsed().as_secs_f64();

    let stats = PerceptionStats {
        observations: samples.len(),
        nodes: model.len(),
        edges: model.edge_count(),
        quantisation_error,
        topographic_error,
        skeleton_edges: skeleton.edge_count(),
        components: skeleton.component_count(),
        raw_landmarks: raw_count,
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
    use rand::SeedableRng;

    #[test]
    fn spacing_is_the_median_nearest_distance() {
        let points = vec![vec![0.0, 0.0], vec![1.0, 0.0], vec![5.0, 0.0]];
        // Nearest distances 1, 1, 4 -> median 1.
        assert_eq!(nearest_spacing(&points), Some(1.0));
        assert_eq!(nearest_spacing(&points[..1]), None);
    }

    /// The stages a run reported, in order.
    #[derive(Default)]
    struct Stages(std::sync::Mutex<Vec<Stage>>);

    impl Progress for Stages {
        fn stage(&self, stage: Stage, _: u64) {
            self.0.lock().unwrap().push(stage);
        }
        fn tick(&self) {}
    }

    fn params() -> ContextParams {
        ContextParams {
            landmarks: LandmarkParams::default(),
            merge_distance: 0.1,
            tau_percentile: 0.99,
            raw_units: false,
        }
    }

    #[test]
    fn ragged_observations_are_an_error() {
        let group = SymmetryGroup::trivial(3, 1, 1);
        let gng = gng::GngParams::new().check().unwrap();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let err = learn_contexts_with(&[0.0; 7], &gng, &params(), group, &mut rng, &());
        assert!(matches!(err, Err(PerceptionError::Samples(_))));
    }

    #[test]
    fn two_far_clusters_give_two_landmarks() {
        // 2-D points around (0, 0) and (10, 10): two modes with a density valley between.
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let mut data = Vec::new();
        for i in 0..2000 {
            let c = if i % 2 == 0 { 0.0 } else { 10.0 };
            data.push(c + rng.random_range(-0.5f32..0.5));
            data.push(c + rng.random_range(-0.5f32..0.5));
        }
        let group = SymmetryGroup::trivial(2, 1, 1);
        let gng = gng::GngParams::new().max_nodes(40).check().unwrap();
        let stages = Stages::default();
        let p = learn_contexts_with(&data, &gng, &params(), group, &mut rng, &stages).unwrap();
        let seen = stages.0.into_inner().unwrap();
        use Stage::*;
        assert_eq!(seen, [Gng, Metrics, Skeleton, Landmarks, Contexts]);
        // The two most-sampled landmarks are the clusters (a unit stranded without wins may add
        // an empty component of its own).
        let landmarks = p.contexts.landmarks();
        assert!(landmarks.len() >= 2, "{:?}", p.stats);
        let mut centres: Vec<f32> = landmarks[..2].iter().map(|l| l.prototype[0]).collect();
        centres.sort_by(f32::total_cmp);
        assert!(
            centres[0].abs() < 0.5 && (centres[1] - 10.0).abs() < 0.5,
            "{centres:?}"
        );
        assert_eq!(p.stats.observations, 2000);
        assert!(p.stats.familiar_fraction >= 0.98);
    }
}
