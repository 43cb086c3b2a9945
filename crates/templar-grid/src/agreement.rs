//! How two labellings of the same items agree: their contingency table and the adjusted Rand
//! index (Hubert & Arabie 1985).
//!
//! ARI = (sum_ij C(n_ij, 2) - E) / (max - E), with `E = sum_i C(a_i, 2) sum_j C(b_j, 2) /
//! C(n, 2)` the value expected by chance and `max = (sum_i C(a_i, 2) + sum_j C(b_j, 2)) / 2`:
//! 1 for identical partitions, about 0 for independent ones, negative when they disagree more
//! than chance.

use serde::Serialize;

/// Counts `n_ij` of items with row label `i` and column label `j`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Contingency {
    /// `counts[i][j]`; every row has the same length.
    pub counts: Vec<Vec<usize>>,
}

impl Contingency {
    /// The table of `pairs` (row label, column label), `rows x columns` in size; pairs with a
    /// label out of range are not counted.
    pub fn from_pairs(
        rows: usize,
        columns: usize,
        pairs: impl IntoIterator<Item = (usize, usize)>,
    ) -> Self {
        let mut counts = vec![vec![0; columns]; rows];
        for (i, j) in pairs {
            if let Some(n) = counts.get_mut(i).and_then(|r| r.get_mut(j)) {
                *n += 1;
            }
        }
        Self { counts }
    }

    /// Items counted.
    pub fn total(&self) -> usize {
        self.counts.iter().flatten().sum()
    }

    /// Row sums `a_i`.
    pub fn row_sums(&self) -> Vec<usize> {
        self.counts.iter().map(|r| r.iter().sum()).collect()
    }

    /// Column sums `b_j`.
    pub fn column_sums(&self) -> Vec<usize> {
        let columns = self.counts.first().map_or(0, Vec::len);
        (0..columns)
            .map(|j| self.counts.iter().map(|r| r[j]).sum())
            .collect()
    }

    /// Purity of the columns: the share of items whose column's most common row is their row
    /// (1 when every column lies inside one row, whatever the number of columns; 0 when empty).
    pub fn purity(&self) -> f64 {
        let total = self.total();
        if total == 0 {
            return 0.0;
        }
        let columns = self.counts.first().map_or(0, Vec::len);
        let majority: usize = (0..columns)
            .map(|j| self.counts.iter().map(|r| r[j]).max().unwrap_or(0))
            .sum();
        majority as f64 / total as f64
    }

    /// The adjusted Rand index of the two labellings. When both are trivial in the same way
    /// (`max == E`: one cluster each, or all singletons) the partitions are identical and the
    /// index is 1; an empty table is 1 as well (nothing disagrees).
    pub fn adjusted_rand_index(&self) -> f64 {
        let pairs = |n: usize| (n * n.saturating_sub(1) / 2) as f64;
        let index: f64 = self.counts.iter().flatten().map(|&n| pairs(n)).sum();
        let rows: f64 = self.row_sums().into_iter().map(pairs).sum();
        let columns: f64 = self.column_sums().into_iter().map(pairs).sum();
        let all = pairs(self.total());
        if all == 0.0 {
            return 1.0;
        }
        let expected = rows * columns / all;
        let max = (rows + columns) / 2.0;
        if max == expected {
            return 1.0;
        }
        (index - expected) / (max - expected)
    }
}

/// The adjusted Rand index of two labellings of the same items (labels `< rows`, `< columns`).
pub fn adjusted_rand_index(truth: &[usize], found: &[usize]) -> f64 {
    let rows = truth.iter().max().map_or(0, |m| m + 1);
    let columns = found.iter().max().map_or(0, |m| m + 1);
    Contingency::from_pairs(
        rows,
        columns,
        truth.iter().copied().zip(found.iter().copied()),
    )
    .adjusted_rand_index()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-12
    }

    #[test]
    fn identical_partitions_score_one_whatever_the_labels() {
        assert!(close(
            adjusted_rand_index(&[0, 0, 1, 1], &[1, 1, 0, 0]),
            1.0
        ));
        assert!(close(adjusted_rand_index(&[0, 1, 2], &[2, 0, 1]), 1.0));
    }

    #[test]
    fn splitting_one_cluster_scores_four_sevenths() {
        // n_ij: 2, 1, 1 -> index 1; rows (2, 2) -> 2; columns (2, 1, 1) -> 1; C(4, 2) = 6.
        // E = 2 * 1 / 6 = 1/3, max = 3/2: ARI = (1 - 1/3) / (3/2 - 1/3) = 4/7.
        assert!(close(
            adjusted_rand_index(&[0, 0, 1, 1], &[0, 0, 1, 2]),
            4.0 / 7.0
        ));
    }

    #[test]
    fn crossed_partitions_score_minus_one_half() {
        // Every n_ij = 1 -> index 0; rows and columns (2, 2) -> 2 each; E = 4/6, max = 2:
        // ARI = (0 - 2/3) / (2 - 2/3) = -1/2.
        assert!(close(
            adjusted_rand_index(&[0, 0, 1, 1], &[0, 1, 0, 1]),
            -0.5
        ));
    }

    #[test]
    fn one_cluster_against_singletons_scores_zero() {
        // index 0, rows C(4, 2) = 6, columns 0: E = 0, max = 3 -> 0.
        assert!(close(
            adjusted_rand_index(&[0, 0, 0, 0], &[0, 1, 2, 3]),
            0.0
        ));
    }

    #[test]
    fn a_larger_hand_case() {
        // truth (0,0,0,1,1,1), found (0,0,1,1,2,2): n_ij = [[2,1,0],[0,1,2]] -> index 2;
        // rows (3,3) -> 6; columns (2,2,2) -> 3; C(6,2) = 15: E = 18/15 = 6/5, max = 9/2:
        // ARI = (2 - 6/5) / (9/2 - 6/5) = (4/5) / (33/10) = 8/33.
        let ari = adjusted_rand_index(&[0, 0, 0, 1, 1, 1], &[0, 0, 1, 1, 2, 2]);
        assert!(close(ari, 8.0 / 33.0), "{ari}");
    }

    #[test]
    fn the_table_counts_pairs_and_drops_out_of_range_labels() {
        let t = Contingency::from_pairs(2, 2, [(0, 0), (0, 1), (1, 1), (1, 1), (5, 0)]);
        assert_eq!(t.counts, vec![vec![1, 1], vec![0, 2]]);
        assert_eq!(t.row_sums(), vec![2, 2]);
        assert_eq!(t.column_sums(), vec![1, 3]);
        assert_eq!(t.total(), 4);
        // Column 0 holds one row-0 item, column 1 two of its three in row 1: (1 + 2) / 4.
        assert!(close(t.purity(), 0.75));
        assert!(close(Contingency::from_pairs(1, 1, []).purity(), 0.0));
    }
}
