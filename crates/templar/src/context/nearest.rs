//! The nearest of many stored vectors to an observation, by squared Euclidean distance: the
//! inner loop of [`super::ContextSet::identify`] and [`super::ContextSet::fine_state`].
//!
//! A row's squared distance is summed in [`LANES`] lanes of partial sums over the
//! coordinates (lane `k` sums coordinates `k`, `k + 8`, ... in order), folded
//! `((l0 + l1) + l2) + ...`, plus the sequential sum of the coordinates past the last whole
//! chunk. [`Rows`] computes the same sums, operation for operation, for [`BLOCK`] rows at once:
//! the rows are stored transposed so that one vector register holds one coordinate of a block's
//! rows, and the horizontal sum of each row becomes vertical adds across the block.

/// Lanes of independent partial sums: a sequential f32 sum cannot be reordered by the
/// compiler, so without them the per-row loop does not vectorise. They fix each row's order
/// of additions, which [`Rows`] keeps.
const LANES: usize = 8;

/// Rows computed at once by [`Rows::nearest`].
const BLOCK: usize = 16;

/// The lane after which a block is dropped if none of its rows can beat the best.
const EXIT_LANE: usize = LANES / 2 - 1;

/// Equal-length vectors stored for [`Rows::nearest`], block-transposed: block `b` holds rows
/// `BLOCK b ..`, coordinate-major (`columns[b dim + i][r]` is coordinate `i` of row
/// `BLOCK b + r`), so one vector register holds one coordinate of a block's rows. The last
/// block is padded with infinite rows, which no search returns.
#[derive(Debug, Clone, PartialEq, Default)]
pub(super) struct Rows {
    columns: Vec<[f32; BLOCK]>,
    rows: usize,
    dim: usize,
}

impl Rows {
    /// Stores `rows`, each `dim` long.
    pub(super) fn new<'a>(dim: usize, rows: impl ExactSizeIterator<Item = &'a [f32]>) -> Self {
        let count = rows.len();
        let mut columns = vec![[f32::INFINITY; BLOCK]; count.div_ceil(BLOCK) * dim];
        for (row, values) in rows.enumerate() {
            let (block, r) = (row / BLOCK, row % BLOCK);
            for (i, &x) in values.iter().take(dim).enumerate() {
                columns[block * dim + i][r] = x;
            }
        }
        Self {
            columns,
            rows: count,
            dim,
        }
    }

    /// The row of least the squared distance to `o` (`dim` long) and that distance, the lowest
    /// row on ties, as the plain loop `if d < best.1 { best = (row, d) }` from `(0, inf)` finds
    /// it (so `(0, inf)` when no row's distance is below infinity: a NaN one never wins).
    pub(super) fn nearest(&self, o: &[f32]) -> (usize, f32) {
        let mut best = (0, f32::INFINITY);
        if self.dim == 0 || o.len() != self.dim {
            return best;
        }
        for (b, block) in self.columns.chunks_exact(self.dim).enumerate() {
            let Some(distances) = block_distances(block, o, best.1) else {
                continue;
            };
            let first = b * BLOCK;
            let rows = self.rows.saturating_sub(first).min(BLOCK);
            for (r, &d) in distances.iter().enumerate().take(rows) {
                if d < best.1 {
                    best = (first + r, d);
                }
            }
        }
        best
    }
}

/// One block's the squared distances to `o`, or `None` once no row of it can be below `bound`.
///
/// Each row's sum is formed as the squared distance forms it: lane `k` accumulates its
/// coordinates in order from 0, the lanes fold into the total in order, then the tail. Lanes
/// are independent, so a lane can be completed before the next starts: the total after lane
/// `k` is `((l0 + l1) + ...) + lk`, the same prefix of the same fold.
///
/// The exit is exact: every term is a square, so non-negative (or NaN), and rounded addition
/// is monotone (`a <= b` implies `a + x <= b + x`, and `a <= a + x` for `x >= 0`). A prefix of
/// the fold is therefore at most the finished sum, and a row whose prefix is already `>= bound`
/// cannot pass the strict `d < bound` that would make it the nearest. A NaN prefix compares
/// false and keeps the block, whose NaN sum then never wins either.
fn block_distances(columns: &[[f32; BLOCK]], o: &[f32], bound: f32) -> Option<[f32; BLOCK]> {
    let (chunks, tail_columns) = columns.as_chunks::<LANES>();
    let (o_chunks, o_tail) = o.as_chunks::<LANES>();
    let mut total = [0.0f32; BLOCK];
    if !chunks.is_empty() {
        for k in 0..LANES {
            let mut lane = [0.0f32; BLOCK];
            for (x, y) in chunks.iter().zip(o_chunks) {
                let (x, y) = (&x[k], y[k]);
                for r in 0..BLOCK {
                    let d = x[r] - y;
                    lane[r] += d * d;
                }
            }
            for r in 0..BLOCK {
                total[r] += lane[r];
            }
            if k == EXIT_LANE && total.iter().fold(true, |all, &t| all & (t >= bound)) {
                return None;
            }
        }
    }
    let mut tail = [0.0f32; BLOCK];
    for (x, &y) in tail_columns.iter().zip(o_tail) {
        for r in 0..BLOCK {
            let d = x[r] - y;
            tail[r] += d * d;
        }
    }
    for r in 0..BLOCK {
        total[r] += tail[r];
    }
    Some(total)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// `|a - b|^2` one row at a time, as identification computed it before the blocks.
    fn squared_distance(a: &[f32], b: &[f32]) -> f32 {
        let mut lanes = [0.0f32; LANES];
        let (a_chunks, b_chunks) = (a.chunks_exact(LANES), b.chunks_exact(LANES));
        let tail: f32 = a_chunks
            .remainder()
            .iter()
            .zip(b_chunks.remainder())
            .map(|(x, y)| (x - y) * (x - y))
            .sum();
        for (x, y) in a_chunks.zip(b_chunks) {
            let (x, y): (&[f32; LANES], &[f32; LANES]) = match (x.try_into(), y.try_into()) {
                (Ok(x), Ok(y)) => (x, y),
                _ => continue,
            };
            for k in 0..LANES {
                let d = x[k] - y[k];
                lanes[k] += d * d;
            }
        }
        lanes.iter().sum::<f32>() + tail
    }

    /// The plain search the blocks replace.
    fn plain(rows: &[Vec<f32>], o: &[f32]) -> (usize, f32) {
        let mut best = (0, f32::INFINITY);
        for (k, row) in rows.iter().enumerate() {
            let d = squared_distance(row, o);
            if d < best.1 {
                best = (k, d);
            }
        }
        best
    }

    fn search(rows: &[Vec<f32>], dim: usize, o: &[f32]) -> (usize, f32) {
        Rows::new(dim, rows.iter().map(Vec::as_slice)).nearest(o)
    }

    #[test]
    fn the_blocked_search_is_the_plain_one_bit_for_bit() {
        let mut rng = ChaCha8Rng::seed_from_u64(12);
        for case in 0..3000 {
            let dim = [1, 2, 7, 8, 9, 16, 31, 32, 33, 40][case % 10];
            let count = rng.random_range(1..100);
            // Values on a coarse grid make equal distances (ties) and equal rows common; a
            // wide scale makes the rounding of every addition matter.
            let scale = [1.0f32, 1e-3, 1e4][case % 3];
            let value = |rng: &mut ChaCha8Rng| -> f32 {
                if case % 2 == 0 {
                    rng.random_range(0..4) as f32 * 0.25 * scale
                } else {
                    rng.random::<f32>() * scale
                }
            };
            let mut rows: Vec<Vec<f32>> = (0..count)
                .map(|_| (0..dim).map(|_| value(&mut rng)).collect())
                .collect();
            if case % 5 == 0 {
                let copy = rows[rng.random_range(0..count)].clone();
                rows.push(copy);
            }
            let o: Vec<f32> = (0..dim).map(|_| value(&mut rng)).collect();
            let (row, d) = search(&rows, dim, &o);
            let (plain_row, plain_d) = plain(&rows, &o);
            assert_eq!(row, plain_row, "case {case}");
            assert_eq!(d.to_bits(), plain_d.to_bits(), "case {case}");
        }
    }

    #[test]
    fn ties_go_to_the_lowest_row_and_overflow_or_nan_never_wins() {
        let dim = 32;
        let o = vec![1.0f32; dim];
        // Rows 3, 19 and 35 (three blocks) differ from `o` in coordinate 0 only, so their
        // partial sum at the early exit is already their whole distance: the later two tie
        // the first exactly at the bound, and the lowest is returned.
        let mut near = o.clone();
        near[0] = 1.5;
        let far = vec![5.0f32; dim];
        let rows: Vec<Vec<f32>> = (0..20)
            .map(|k| {
                if k % 8 == 3 {
                    near.clone()
                } else {
                    far.clone()
                }
            })
            .collect();
        assert_eq!(search(&rows, dim, &o), (3, 0.25));
        assert_eq!(search(&rows, dim, &o), plain(&rows, &o));
        // Every distance overflows: no row beats infinity, as in the plain loop.
        let huge = vec![f32::MAX; dim];
        assert_eq!(search(&rows, dim, &huge), (0, f32::INFINITY));
        assert_eq!(plain(&rows, &huge), (0, f32::INFINITY));
        // A NaN observation: every distance is NaN and nothing wins.
        let mut nan = o.clone();
        nan[5] = f32::NAN;
        assert_eq!(search(&rows, dim, &nan), (0, f32::INFINITY));
        assert_eq!(plain(&rows, &nan), (0, f32::INFINITY));
    }
}
