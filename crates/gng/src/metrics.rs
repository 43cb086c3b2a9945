//! Quality of a fitted network on a data set.
//!
//! All distances are Euclidean; [`quantisation_error`] averages the plain distance to the
//! nearest unit, [`mean_squared_error`] its square.

use crate::model::GngModel;
use crate::samples::Samples;

/// Mean **Euclidean** (not squared) distance from each sample to its nearest unit.
/// Panics when the data and model dimensions differ.
pub fn quantisation_error(model: &GngModel, data: &Samples) -> f32 {
    let sum: f64 = data
        .rows()
        .map(|x| f64::from(model.nearest(x).1.sqrt()))
        .sum();
    (sum / data.len() as f64) as f32
}

/// Mean **squared** Euclidean distance from each sample to its nearest unit.
/// Panics when the data and model dimensions differ.
pub fn mean_squared_error(model: &GngModel, data: &Samples) -> f32 {
    let sum: f64 = data.rows().map(|x| f64::from(model.nearest(x).1)).sum();
    (sum / data.len() as f64) as f32
}

/// Fraction of samples whose two nearest units share no edge (Kiviluoto's topographic error).
/// Panics when the data and model dimensions differ.
pub fn topographic_error(model: &GngModel, data: &Samples) -> f32 {
    let bad = data
        .rows()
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
    let mut counts = vec![0; model.len()];
    for x in data.rows() {
        counts[model.nearest(x).0] += 1;
    }
    counts
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line_model() -> GngModel {
        // Units at 0, 1, 3 on a line; edges 0-1 only.
        GngModel::from_parts(1, vec![0.0, 1.0, 3.0], vec![(0, 1, 0)]).unwrap()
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
    }
}
