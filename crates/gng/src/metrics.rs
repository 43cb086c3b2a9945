//! Quality of a fitted network on a data set.
//!
//! All distances are Euclidean; [`quantisation_error`] averages the plain distance to the
//! nearest unit, [`mean_squared_error`] its square.

use rayon::prelude::*;

use crate::model::GngModel;
use crate::samples::Samples;

// Every metric is a pass over all samples, each sample's search independent: the searches run
// in parallel (on the current rayon pool), and sums are taken afterwards in sample order, so
// the results are the sequential ones bit for bit whatever the thread count.

/// The rows of `data`, in parallel.
fn par_rows<'a>(data: &Samples<'a>) -> rayon::slice::ChunksExact<'a, f32> {
    data.as_flat().par_chunks_exact(data.dim())
}

/// Sum of `f` over the rows, in row order.
fn sum_in_order(data: &Samples, f: impl Fn(&[f32]) -> f64 + Sync + Send) -> f64 {
    let terms: Vec<f64> = par_rows(data).map(f).collect();
    terms.iter().sum()
}

/// Mean **Euclidean** (not squared) distance from each sample to its nearest unit.
/// Panics when the data and model dimensions differ.
pub fn quantisation_error(model: &GngModel, data: &Samples) -> f32 {
    let sum = sum_in_order(data, |x| f64::from(model.nearest(x).1.sqrt()));
    (sum / data.len() as f64) as f32
}

/// Mean **squared** Euclidean distance from each sample to its nearest unit.
/// Panics when the data and model dimensions differ.
pub fn mean_squared_error(model: &GngModel, data: &Samples) -> f32 {
    let sum = sum_in_order(data, |x| f64::from(model.nearest(x).1));
    (sum / data.len() as f64) as f32
}

/// Fraction of samples whose two nearest units share no edge (Kiviluoto's topographic error).
/// Panics when the data and model dimensions differ.
pub fn topographic_error(model: &GngModel, data: &Samples) -> f32 {
    let bad = par_rows(data)
        .filter(|x| {
            let (s1, _, s2, _) = model.two_nearest(x);
            !model.has_edge(s1, s2)
        })
        .count();
    bad as f32 / data.len() as f32
}

/// Number of samples each unit wins (is nearest to): a density estimate over the units.
/// Panics when the data and model dimensions differ.
pub fn win_counts(model: &GngModel, data: &Samples) -> Vec<usize> {
    let winners: Vec<usize> = par_rows(data).map(|x| model.nearest(x).0).collect();
    let mut counts = vec![0; model.len()];
    for winner in winners {
        counts[winner] += 1;
    }
    counts
}

/// [`quantisation_error`], [`mean_squared_error`], [`topographic_error`] and [`win_counts`] of
/// one network on one data set.
#[derive(Debug, Clone, PartialEq)]
pub struct Quality {
    /// Mean Euclidean distance to the nearest unit.
    pub quantisation_error: f32,
    /// Mean squared distance to the nearest unit.
    pub mean_squared_error: f32,
    /// Fraction of samples whose two nearest units share no edge.
    pub topographic_error: f32,
    /// Samples won per unit.
    pub wins: Vec<usize>,
}

/// Every metric of [`Quality`] from one search per sample (each metric alone searches the
/// data again), the same bits as the metrics one by one.
/// Panics when the data and model dimensions differ.
pub fn quality(model: &GngModel, data: &Samples) -> Quality {
    let nearest: Vec<(usize, f32, bool)> = par_rows(data)
        .map(|x| {
            let (s1, d1, s2, _) = model.two_nearest(x);
            (s1, d1, model.has_edge(s1, s2))
        })
        .collect();
    let (mut distance, mut squared, mut bad) = (0.0f64, 0.0f64, 0usize);
    let mut wins = vec![0; model.len()];
    for &(s1, d1, linked) in &nearest {
        distance += f64::from(d1.sqrt());
        squared += f64::from(d1);
        bad += usize::from(!linked);
        wins[s1] += 1;
    }
    let n = data.len() as f64;
    Quality {
        quantisation_error: (distance / n) as f32,
        mean_squared_error: (squared / n) as f32,
        topographic_error: bad as f32 / data.len() as f32,
        wins,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line_model() -> GngModel {
        // Units at 0, 1, 3 on a line; edges 0-1 only.
        GngModel::from_parts(1, vec![0.0, 1.0, 3.0], vec![(0, 1, 0)]).unwrap()
    }

    #[test]
    fn parallel_passes_equal_the_sequential_ones_bit_for_bit() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let dim = 5;
        let weights: Vec<f32> = (0..40 * dim).map(|_| rng.random_range(-1.0..1.0)).collect();
        let edges: Vec<(usize, usize, u32)> = (0..39).map(|i| (i, i + 1, 0)).collect();
        let model = GngModel::from_parts(dim, weights, edges).unwrap();
        let data: Vec<f32> = (0..3001 * dim)
            .map(|_| rng.random_range(-1.5..1.5))
            .collect();
        let s = Samples::new(&data, dim).unwrap();
        let rows = || data.chunks_exact(dim);
        let qe: f64 = rows().map(|x| f64::from(model.nearest(x).1.sqrt())).sum();
        let mse: f64 = rows().map(|x| f64::from(model.nearest(x).1)).sum();
        let n = s.len() as f64;
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(4)
            .build()
            .unwrap();
        pool.install(|| {
            assert_eq!(
                quantisation_error(&model, &s).to_bits(),
                ((qe / n) as f32).to_bits()
            );
            assert_eq!(
                mean_squared_error(&model, &s).to_bits(),
                ((mse / n) as f32).to_bits()
            );
            let mut wins = vec![0; model.len()];
            let mut bad = 0;
            for x in rows() {
                let (s1, _, s2, _) = model.two_nearest(x);
                wins[s1] += 1;
                bad += usize::from(!model.has_edge(s1, s2));
            }
            assert_eq!(win_counts(&model, &s), wins);
            assert_eq!(topographic_error(&model, &s), bad as f32 / s.len() as f32);
            let all = quality(&model, &s);
            assert_eq!(
                all.quantisation_error.to_bits(),
                quantisation_error(&model, &s).to_bits()
            );
            assert_eq!(
                all.mean_squared_error.to_bits(),
                mean_squared_error(&model, &s).to_bits()
            );
            assert_eq!(
                all.topographic_error.to_bits(),
                topographic_error(&model, &s).to_bits()
            );
            assert_eq!(all.wins, wins);
        });
    }

    #[test]
    fn errors_by_hand() {
        let m = line_model();
        let data = [0.5f32, 2.5, 3.0, -1.0];
        let s = Samples::new(&data, 1).unwrap();
        // nearest distances: 0.5, 0.5, 0, 1
        assert_eq!(quantisation_error(&m, &s), 0.5);
        assert_eq!(mean_squared_error(&m, &s), (0.25 + 0.25 + 0.0 + 1.0) / 4.0);
        // two nearest: (0,1) edge; (2,1) no; (2,1) no; (0,1) edge
        assert_eq!(topographic_error(&m, &s), 0.5);
        assert_eq!(win_counts(&m, &s), vec![2, 0, 2]);
        let all = quality(&m, &s);
        assert_eq!(
            (all.quantisation_error, all.topographic_error, all.wins),
            (0.5, 0.5, vec![2, 0, 2])
        );
    }
}
