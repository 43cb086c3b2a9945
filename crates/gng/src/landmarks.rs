//! Landmarks: the few modes of the win-count density on the skeleton, found by topological
//! mode analysis (ToMATo, Chazal, Guibas, Oudot & Skraba 2013).
//!
//! Each unit's density is the number of samples it wins, optionally averaged with its skeleton
//! neighbours (which damps the sampling noise of single units). Units are processed from the
//! highest density down; a unit with no denser neighbour starts a new mode, otherwise it joins
//! the basin of its densest neighbour (a discrete hill climb). When a unit touches two basins
//! it is their saddle: the basin whose peak is lower merges into the other if its
//! **prominence** (peak density - saddle density) is below the threshold
//! `tau = persistence_fraction * max density`. The modes left are the landmarks, so their
//! number comes out of the data and one stated threshold; [`persistence_diagram`] lists every
//! mode's prominence so the choice can be inspected.

use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::metrics::win_counts;
use crate::model::{GngModel, squared_distance};
use crate::samples::Samples;
use crate::skeleton::Skeleton;

/// Default persistence threshold as a fraction of the maximum density.
///
/// 0.2: a mode must rise above its saddle by a fifth of the highest peak. Smoothed win counts
/// of a unit with `k` wins fluctuate by about `sqrt(k / (1 + degree))` samples, a few percent of
/// the peak for the paper's 30 000 observations over ~600 units, so 0.2 is several noise levels
/// above chance bumps, while clusters separated by a real density valley (a change of
/// structure in the sensed scene) keep prominences close to their peak.
pub const DEFAULT_PERSISTENCE_FRACTION: f32 = 0.2;

/// Parameters of the mode analysis.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LandmarkParams {
    /// Prominence threshold as a fraction of the maximum density, in [0, 1].
    pub persistence_fraction: f32,
    /// Average each unit's density with its skeleton neighbours before the analysis.
    pub smooth: bool,
    /// Which density the modes are taken of.
    pub density: Density,
}

/// The density estimate at each unit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Density {
    /// Samples won by the unit. Cheap, but a GNG spreads its units so as to equalise
    /// accumulated error, which flattens win counts: only well-separated clusters show.
    WinCounts,
    /// Gaussian kernel density of the samples evaluated at each unit's weights, bandwidth = the
    /// median skeleton edge length (the network's own resolution). Costs one pass of
    /// `samples x units` distances. Not yet shown to separate touching clusters in 8-D: with
    /// this bandwidth the estimate is nearly flat there too (see the crate's report).
    Kernel,
}

impl Default for LandmarkParams {
    fn default() -> Self {
        Self {
            persistence_fraction: DEFAULT_PERSISTENCE_FRACTION,
            smooth: true,
            density: Density::WinCounts,
        }
    }
}

/// Invalid input to the landmark extraction.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
pub enum LandmarkError {
    /// `persistence_fraction` is not in [0, 1].
    #[error("persistence_fraction must lie in [0, 1]")]
    PersistenceFraction,
    /// The data dimension differs from the model's.
    #[error("data has dimension {data}, the model {model}")]
    DimensionMismatch {
        /// Model dimension.
        model: usize,
        /// Data dimension.
        data: usize,
    },
    /// The skeleton and the model have different numbers of units.
    #[error("the skeleton has {skeleton} units, the model {model}")]
    SkeletonMismatch {
        /// Skeleton units.
        skeleton: usize,
        /// Model units.
        model: usize,
    },
    /// The win counts given are not one per unit of the model.
    #[error("{wins} win counts given for a model of {model} units")]
    WinsMismatch {
        /// Win counts given.
        wins: usize,
        /// Model units.
        model: usize,
    },
}

/// One mode of the density with its prominence.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PersistencePair {
    /// Unit at the mode's peak.
    pub mode: usize,
    /// Density at the peak.
    pub peak: f32,
    /// Density at the saddle where it merges into a higher mode; `None` for the highest mode of
    /// a connected component (it never merges).
    pub saddle: Option<f32>,
}

impl PersistencePair {
    /// `peak - saddle`, infinite when the mode never merges.
    pub fn prominence(&self) -> f32 {
        self.saddle.map_or(f32::INFINITY, |s| self.peak - s)
    }
}

/// The landmarks of a skeleton.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Landmarks {
    /// Landmark of each unit (landmark 0 has the highest peak).
    pub assignment: Vec<usize>,
    /// Unit at the peak of each landmark.
    pub modes: Vec<usize>,
    /// Prototype of each landmark: the mean of its basin's unit weights, each weighted by the
    /// unit's (unsmoothed) win count; the mode's own weights when the basin won no samples.
    pub prototypes: Vec<Vec<f32>>,
    /// Units in each landmark's basin.
    pub units_per_landmark: Vec<usize>,
    /// Samples won by each landmark's basin.
    pub samples_per_landmark: Vec<usize>,
    /// Prominence of each landmark's mode (infinite for the top mode of a component).
    pub prominence: Vec<f32>,
}

impl Landmarks {
    /// Number of landmarks.
    pub fn len(&self) -> usize {
        self.modes.len()
    }

    /// Whether there are no landmarks (never for a non-empty skeleton).
    pub fn is_empty(&self) -> bool {
        self.modes.is_empty()
    }

    /// Finds the landmarks of `skeleton` (built from `model`) on the data it was trained on.
    pub fn find(
        model: &GngModel,
        skeleton: &Skeleton,
        data: &Samples,
        params: &LandmarkParams,
    ) -> Result<Self, LandmarkError> {
        if !(0.0..=1.0).contains(&params.persistence_fraction) {
            return Err(LandmarkError::PersistenceFraction);
        }
        check_inputs(model, skeleton, data)?;
        Self::find_with_wins(model, skeleton, data, &win_counts(model, data), params)
    }

    /// [`Landmarks::find`] with the model's [`win_counts`] on `data` already counted (a search
    /// of every sample, which the caller may have done for the metrics).
    pub fn find_with_wins(
        model: &GngModel,
        skeleton: &Skeleton,
        data: &Samples,
        win_counts: &[usize],
        params: &LandmarkParams,
    ) -> Result<Self, LandmarkError> {
        if !(0.0..=1.0).contains(&params.persistence_fraction) {
            return Err(LandmarkError::PersistenceFraction);
        }
        check_inputs(model, skeleton, data)?;
        check_wins(model, win_counts)?;
        let density = densities(model, skeleton, data, win_counts, params);
        let max = density.iter().copied().fold(0.0f32, f32::max);
        let tau = params.persistence_fraction * max;
        let analysis = tomato(skeleton, &density, tau);

        let mut roots: Vec<usize> = analysis.survivors.clone();
        roots.sort_by_key(|&r| analysis.rank[r]);
        let mut landmark_of_root = vec![usize::MAX; model.len()];
        for (k, &r) in roots.iter().enumerate() {
            landmark_of_root[r] = k;
        }
        let assignment: Vec<usize> = analysis.root.iter().map(|&r| landmark_of_root[r]).collect();
        let n = roots.len();
        let dim = model.dim();
        let mut units_per_landmark = vec![0; n];
        let mut samples_per_landmark = vec![0; n];
        let mut sums = vec![vec![0.0f64; dim]; n];
        for (unit, &l) in assignment.iter().enumerate() {
            units_per_landmark[l] += 1;
            samples_per_landmark[l] += win_counts[unit];
            let w = win_counts[unit] as f64;
            for (s, &x) in sums[l].iter_mut().zip(model.weights(unit)) {
                *s += w * f64::from(x);
            }
        }
        let prototypes = (0..n)
            .map(|l| {
                if samples_per_landmark[l] == 0 {
                    model.weights(roots[l]).to_vec()
                } else {
                    let total = samples_per_landmark[l] as f64;
                    sums[l].iter().map(|s| (s / total) as f32).collect()
                }
            })
            .collect();
        // Prominence is a property of the unthresholded diagram (at `tau` survivors never merge).
        let full = tomato(skeleton, &density, f32::INFINITY).diagram;
        let prominence = roots
            .iter()
            .map(|&r| {
                full.iter()
                    .find(|p| p.mode == r)
                    .map_or(f32::INFINITY, PersistencePair::prominence)
            })
            .collect();
        Ok(Self {
            assignment,
            modes: roots,
            prototypes,
            units_per_landmark,
            samples_per_landmark,
            prominence,
        })
    }
}

/// Every mode of the density chosen by `params` with its prominence, most prominent first
/// (ties: higher peak, then lower unit index), computed with no threshold
/// (`params.persistence_fraction` is ignored). The landmarks for a threshold `tau` are exactly
/// the modes with prominence `>= tau`.
pub fn persistence_diagram(
    model: &GngModel,
    skeleton: &Skeleton,
    data: &Samples,
    params: &LandmarkParams,
) -> Result<Vec<PersistencePair>, LandmarkError> {
    check_inputs(model, skeleton, data)?;
    persistence_diagram_with_wins(model, skeleton, data, &win_counts(model, data), params)
}

/// [`persistence_diagram`] with the model's [`win_counts`] on `data` already counted.
pub fn persistence_diagram_with_wins(
    model: &GngModel,
    skeleton: &Skeleton,
    data: &Samples,
    win_counts: &[usize],
    params: &LandmarkParams,
) -> Result<Vec<PersistencePair>, LandmarkError> {
    check_inputs(model, skeleton, data)?;
    check_wins(model, win_counts)?;
    let density = densities(model, skeleton, data, win_counts, params);
    let mut diagram = tomato(skeleton, &density, f32::INFINITY).diagram;
    diagram.sort_by(|a, b| {
        b.prominence()
            .total_cmp(&a.prominence())
            .then(b.peak.total_cmp(&a.peak))
            .then(a.mode.cmp(&b.mode))
    });
    Ok(diagram)
}

fn check_inputs(
    model: &GngModel,
    skeleton: &Skeleton,
    data: &Samples,
) -> Result<(), LandmarkError> {
    if skeleton.len() != model.len() {
        return Err(LandmarkError::SkeletonMismatch {
            skeleton: skeleton.len(),
            model: model.len(),
        });
    }
    if data.dim() != model.dim() {
        return Err(LandmarkError::DimensionMismatch {
            model: model.dim(),
            data: data.dim(),
        });
    }
    Ok(())
}

fn check_wins(model: &GngModel, win_counts: &[usize]) -> Result<(), LandmarkError> {
    if win_counts.len() != model.len() {
        return Err(LandmarkError::WinsMismatch {
            wins: win_counts.len(),
            model: model.len(),
        });
    }
    Ok(())
}

fn kernel_density(model: &GngModel, skeleton: &Skeleton, data: &Samples) -> Vec<f64> {
    let mut lengths: Vec<f32> = skeleton.graph().edge_weights().copied().collect();
    lengths.sort_by(f32::total_cmp);
    let h = lengths
        .get(lengths.len() / 2)
        .copied()
        .filter(|&h| h > 0.0)
        .unwrap_or(1.0);
    let scale = -1.0 / (2.0 * f64::from(h) * f64::from(h));
    let mut density = vec![0.0f64; model.len()];
    for x in data.rows() {
        for (i, d) in density.iter_mut().enumerate() {
            let d2 = f64::from(squared_distance(model.weights(i), x));
            *d += (d2 * scale).exp();
        }
    }
    density
}

fn densities(
    model: &GngModel,
    skeleton: &Skeleton,
    data: &Samples,
    win_counts: &[usize],
    params: &LandmarkParams,
) -> Vec<f32> {
    let raw: Vec<f64> = match params.density {
        Density::WinCounts => win_counts.iter().map(|&c| c as f64).collect(),
        Density::Kernel => kernel_density(model, skeleton, data),
    };
    (0..skeleton.len())
        .map(|i| {
            if params.smooth {
                let (mut sum, mut k) = (raw[i], 1.0);
                for j in skeleton.neighbours(i) {
                    sum += raw[j];
                    k += 1.0;
                }
                (sum / k) as f32
            } else {
                raw[i] as f32
            }
        })
        .collect()
}

struct Analysis {
    /// Root (mode) of each unit's final basin.
    root: Vec<usize>,
    /// Position of each unit in the processing order (0 = densest).
    rank: Vec<usize>,
    /// Modes that did not merge.
    survivors: Vec<usize>,
    /// Every mode: merged ones with their saddle, survivors without.
    diagram: Vec<PersistencePair>,
}

fn tomato(skeleton: &Skeleton, density: &[f32], tau: f32) -> Analysis {
    let n = density.len();
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| density[b].total_cmp(&density[a]).then(a.cmp(&b)));
    let mut rank = vec![0; n];
    for (k, &u) in order.iter().enumerate() {
        rank[u] = k;
    }
    // Union-find whose representative is always the basin's peak (the lowest rank).
    let mut parent: Vec<usize> = (0..n).collect();
    fn find(parent: &mut [usize], mut i: usize) -> usize {
        while parent[i] != i {
            parent[i] = parent[parent[i]];
            i = parent[i];
        }
        i
    }
    let mut diagram = Vec::new();
    let mut done = vec![false; n];
    let mut higher = Vec::new();
    for &u in &order {
        higher.clear();
        higher.extend(skeleton.neighbours(u).filter(|&v| done[v]));
        done[u] = true;
        let Some(&steepest) = higher.iter().min_by_key(|&&v| rank[v]) else {
            continue; // a new mode
        };
        parent[u] = find(&mut parent, steepest);
        for &v in &higher {
            let (ru, rv) = (find(&mut parent, u), find(&mut parent, v));
            if ru == rv {
                continue;
            }
            let (high, low) = if rank[ru] < rank[rv] {
                (ru, rv)
            } else {
                (rv, ru)
            };
            if density[low] - density[u] < tau {
                parent[low] = high;
                diagram.push(PersistencePair {
                    mode: low,
                    peak: density[low],
                    saddle: Some(density[u]),
                });
            }
        }
    }
    let root: Vec<usize> = (0..n).map(|i| find(&mut parent, i)).collect();
    let mut survivors: Vec<usize> = (0..n).filter(|&i| root[i] == i).collect();
    survivors.sort_by_key(|&r| rank[r]);
    for &r in &survivors {
        diagram.push(PersistencePair {
            mode: r,
            peak: density[r],
            saddle: None,
        });
    }
    Analysis {
        root,
        rank,
        survivors,
        diagram,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A path of 7 units on a line with a density profile given by `counts`.
    fn path(counts: &[usize]) -> (GngModel, Skeleton) {
        let n = counts.len();
        let weights = (0..n).map(|i| i as f32).collect();
        let edges = (1..n).map(|i| (i - 1, i, 0)).collect();
        let model = GngModel::from_parts(1, weights, edges).unwrap();
        let skeleton = Skeleton::from_model(&model);
        (model, skeleton)
    }

    #[test]
    fn two_peaks_split_or_merge_by_prominence() {
        // Peaks 10 (unit 1) and 6 (unit 5), saddle 2 (unit 3): prominence of the lower is 4.
        let counts = [5, 10, 5, 2, 4, 6, 1];
        let (m, s) = path(&counts);
        let raw = |f| LandmarkParams {
            persistence_fraction: f,
            smooth: false,
            density: Density::WinCounts,
        };
        let data: Vec<f32> = counts
            .iter()
            .enumerate()
            .flat_map(|(i, &c)| vec![i as f32; c])
            .collect();
        let data = Samples::new(&data, 1).unwrap();
        let split = Landmarks::find(&m, &s, &data, &raw(0.3)).unwrap();
        assert_eq!(split.modes, vec![1, 5]);
        assert_eq!(split.assignment, vec![0, 0, 0, 0, 1, 1, 1]);
        assert_eq!(split.samples_per_landmark, vec![22, 11]);
        assert_eq!(split.prominence[1], 4.0);
        // Weighted mean of units 0..=3 with weights 5, 10, 5, 2: (0 + 10 + 10 + 6) / 22.
        assert!((split.prototypes[0][0] - 26.0 / 22.0).abs() < 1e-6);
        let merged = Landmarks::find(&m, &s, &data, &raw(0.5)).unwrap();
        assert_eq!(merged.modes, vec![1]);
        assert_eq!(merged.units_per_landmark, vec![7]);

        let diagram = persistence_diagram(&m, &s, &data, &raw(0.0)).unwrap();
        assert_eq!(diagram.len(), 2);
        assert_eq!((diagram[0].mode, diagram[0].saddle), (1, None));
        assert_eq!((diagram[1].mode, diagram[1].saddle), (5, Some(2.0)));

        // Win counts counted once by the caller give the same answers.
        let wins = win_counts(&m, &data);
        assert_eq!(
            Landmarks::find_with_wins(&m, &s, &data, &wins, &raw(0.3)).unwrap(),
            split
        );
        assert_eq!(
            persistence_diagram_with_wins(&m, &s, &data, &wins, &raw(0.0)).unwrap(),
            diagram
        );
    }

    #[test]
    fn bad_inputs_have_their_variant() {
        let (m, s) = path(&[1, 2, 3]);
        let data = Samples::new(&[0.0, 1.0], 1).unwrap();
        let bad = LandmarkParams {
            persistence_fraction: 1.5,
            ..LandmarkParams::default()
        };
        assert_eq!(
            Landmarks::find(&m, &s, &data, &bad),
            Err(LandmarkError::PersistenceFraction)
        );
        let wide = Samples::new(&[0.0, 1.0], 2).unwrap();
        assert_eq!(
            Landmarks::find(&m, &s, &wide, &LandmarkParams::default()),
            Err(LandmarkError::DimensionMismatch { model: 1, data: 2 })
        );
        let params = LandmarkParams::default();
        assert_eq!(
            Landmarks::find_with_wins(&m, &s, &data, &[1, 1], &params),
            Err(LandmarkError::WinsMismatch { wins: 2, model: 3 })
        );
        assert_eq!(
            persistence_diagram_with_wins(&m, &s, &data, &[0; 4], &params),
            Err(LandmarkError::WinsMismatch { wins: 4, model: 3 })
        );
    }
}
