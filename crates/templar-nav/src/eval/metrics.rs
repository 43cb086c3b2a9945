//! Summary statistics of an evaluation and their bootstrap intervals.
//!
//! Quantiles use linear interpolation between closest ranks (Hyndman & Fan type 7, NumPy's and
//! R's default): for sorted `x[0..n]` and `p` in [0, 1], `h = (n - 1) p`, and the quantile is
//! `x[floor h] + (h - floor h) (x[floor h + 1] - x[floor h])`. The median is the 0.5 quantile
//! (the mean of the two middle values for an even count), p90 the 0.9 quantile.

use rand::Rng;

/// The arithmetic mean; `None` for no values.
pub fn mean(values: &[f64]) -> Option<f64> {
    (!values.is_empty()).then(|| values.iter().sum::<f64>() / values.len() as f64)
}

/// The `p` quantile (type 7, see the module doc) of values already sorted ascending; `None` for
/// no values or `p` outside [0, 1].
pub fn quantile_sorted(sorted: &[f64], p: f64) -> Option<f64> {
    if sorted.is_empty() || !(0.0..=1.0).contains(&p) {
        return None;
    }
    let h = (sorted.len() - 1) as f64 * p;
    let lo = h.floor() as usize;
    let hi = (lo + 1).min(sorted.len() - 1);
    Some(sorted[lo] + (h - lo as f64) * (sorted[hi] - sorted[lo]))
}

/// The `p` quantile (type 7) of unsorted values; NaNs sort last.
pub fn quantile(values: &[f64], p: f64) -> Option<f64> {
    quantile_in_place(&mut values.to_vec(), p)
}

/// [`quantile`] of `values`, reordering them: by selection instead of a sort (the bootstrap
/// takes a median and a p90 of every resample). `select_nth_unstable_by` with `total_cmp` puts
/// at `floor h` the value a sort by `total_cmp` would, and the smallest of the values after it
/// is the sorted one at `floor h + 1`; `total_cmp` is a total order under which equal values
/// have equal bits, so the result is the same bits as [`quantile_sorted`] of the sorted values.
pub fn quantile_in_place(values: &mut [f64], p: f64) -> Option<f64> {
    if values.is_empty() || !(0.0..=1.0).contains(&p) {
        return None;
    }
    let h = (values.len() - 1) as f64 * p;
    let lo = h.floor() as usize;
    let (_, &mut at_lo, above) = values.select_nth_unstable_by(lo, f64::total_cmp);
    let at_hi = above
        .iter()
        .copied()
        .min_by(f64::total_cmp)
        .unwrap_or(at_lo);
    Some(at_lo + (h - lo as f64) * (at_hi - at_lo))
}

/// The median (0.5 quantile).
pub fn median(values: &[f64]) -> Option<f64> {
    quantile(values, 0.5)
}

/// The 90th percentile (0.9 quantile).
pub fn p90(values: &[f64]) -> Option<f64> {
    quantile(values, 0.9)
}

/// The share of `true`; `None` for no values.
pub fn rate(flags: &[bool]) -> Option<f64> {
    let hits = flags.iter().filter(|&&f| f).count();
    (!flags.is_empty()).then(|| hits as f64 / flags.len() as f64)
}

/// A statistic of a sample, for [`bootstrap`].
pub type Statistic = fn(&[f64]) -> Option<f64>;

/// The 95% bootstrap percentile interval of `statistic` over `values`: `resamples` samples of
/// the same size drawn with replacement, the statistic of each, and the 2.5% and 97.5%
/// quantiles (type 7) of those. `None` when there are no values, no resamples, or the
/// statistic is undefined on every resample.
pub fn bootstrap(
    values: &[f64],
    statistic: Statistic,
    resamples: usize,
    rng: &mut impl Rng,
) -> Option<[f64; 2]> {
    let mut out = bootstrap_many(values, &[statistic], resamples, rng);
    out.pop().flatten()
}

/// [`bootstrap`] of several statistics from the same resamples (one draw of indices per
/// resample serves every statistic).
pub fn bootstrap_many(
    values: &[f64],
    statistics: &[Statistic],
    resamples: usize,
    rng: &mut impl Rng,
) -> Vec<Option<[f64; 2]>> {
    if values.is_empty() || resamples == 0 {
        return vec![None; statistics.len()];
    }
    let mut draws: Vec<Vec<f64>> = vec![Vec::with_capacity(resamples); statistics.len()];
    let mut sample = vec![0.0; values.len()];
    for _ in 0..resamples {
        for s in sample.iter_mut() {
            *s = values[rng.random_range(0..values.len())];
        }
        for (statistic, out) in statistics.iter().zip(draws.iter_mut()) {
            if let Some(v) = statistic(&sample) {
                out.push(v);
            }
        }
    }
    draws
        .into_iter()
        .map(|mut d| {
            d.sort_by(f64::total_cmp);
            Some([quantile_sorted(&d, 0.025)?, quantile_sorted(&d, 0.975)?])
        })
        .collect()
}

/// Booleans as 0/1, so a rate is a mean and gets the same bootstrap.
pub fn indicator(flags: &[bool]) -> Vec<f64> {
    flags.iter().map(|&f| f64::from(u8::from(f))).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn median_of_odd_and_even_counts() {
        assert_eq!(median(&[3.0, 1.0, 2.0]), Some(2.0));
        assert_eq!(median(&[4.0, 1.0, 3.0, 2.0]), Some(2.5));
        assert_eq!(median(&[7.0]), Some(7.0));
        assert_eq!(median(&[]), None);
    }

    #[test]
    fn p90_of_a_known_list() {
        // 1..=10: h = 9 * 0.9 = 8.1, so x[8] + 0.1 (x[9] - x[8]) = 9 + 0.1 = 9.1.
        let values: Vec<f64> = (1..=10).rev().map(f64::from).collect();
        let p = p90(&values).unwrap();
        assert!((p - 9.1).abs() < 1e-12, "{p}");
        // 0, 10, 20, 30, 40: h = 3.6, 30 + 0.6 * 10 = 36.
        let p = p90(&[40.0, 0.0, 20.0, 10.0, 30.0]).unwrap();
        assert!((p - 36.0).abs() < 1e-12, "{p}");
    }

    #[test]
    fn quantile_rejects_p_outside_unit_interval() {
        assert_eq!(quantile(&[1.0, 2.0], 1.5), None);
        assert_eq!(quantile(&[1.0, 2.0], 0.0), Some(1.0));
        assert_eq!(quantile(&[1.0, 2.0], 1.0), Some(2.0));
    }

    #[test]
    fn mean_and_rate() {
        assert_eq!(mean(&[1.0, 2.0, 6.0]), Some(3.0));
        assert_eq!(rate(&[true, false, true, true]), Some(0.75));
        assert_eq!(rate(&[]), None);
        assert_eq!(indicator(&[true, false]), vec![1.0, 0.0]);
    }

    #[test]
    fn quantile_by_selection_is_the_sorted_quantile_bit_for_bit() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        for n in [1, 2, 3, 10, 101, 1549] {
            // Few distinct values (ties), signed zeros, infinities and NaNs among them.
            let pool = [
                -0.0,
                0.0,
                0.25,
                -1.5,
                3.0,
                f64::INFINITY,
                f64::NEG_INFINITY,
                f64::NAN,
                -f64::NAN,
            ];
            for spread in [pool.len(), 5, 2] {
                let values: Vec<f64> = (0..n)
                    .map(|_| {
                        if rng.random_bool(0.5) {
                            pool[rng.random_range(0..spread)]
                        } else {
                            rng.random_range(-2.0..2.0)
                        }
                    })
                    .collect();
                let mut sorted = values.clone();
                sorted.sort_by(f64::total_cmp);
                for p in [0.0, 0.025, 0.1, 0.5, 0.9, 0.95, 0.975, 1.0] {
                    let want = quantile_sorted(&sorted, p).map(f64::to_bits);
                    let got = quantile(&values, p).map(f64::to_bits);
                    assert_eq!(got, want, "n {n}, spread {spread}, p {p}");
                }
            }
        }
    }

    #[test]
    fn bootstrap_of_a_constant_is_that_constant() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let ci = bootstrap(&[0.25; 17], mean, 200, &mut rng).unwrap();
        assert_eq!(ci, [0.25, 0.25]);
    }

    #[test]
    fn bootstrap_interval_contains_the_estimate_and_shrinks_with_n() {
        // The same alternating 0/1 pattern at three sizes: the true mean is 0.5 throughout.
        let width = |n: usize| {
            let values: Vec<f64> = (0..n).map(|i| (i % 2) as f64).collect();
            let mut rng = ChaCha8Rng::seed_from_u64(7);
            let [lo, hi] = bootstrap(&values, mean, 500, &mut rng).unwrap();
            assert!(lo <= 0.5 && 0.5 <= hi, "n {n}: [{lo}, {hi}]");
            hi - lo
        };
        let (w20, w200, w2000) = (width(20), width(200), width(2000));
        assert!(w20 > w200 && w200 > w2000, "{w20} {w200} {w2000}");
        // The normal approximation gives 2 * 1.96 * 0.5 / sqrt(n): 0.044 at n = 2000.
        assert!((w2000 - 0.0438).abs() < 0.01, "{w2000}");
    }

    #[test]
    fn bootstrap_is_deterministic_for_a_seed() {
        let values: Vec<f64> = (0..50).map(|i| f64::from(i * i % 13)).collect();
        let a = bootstrap(&values, median, 100, &mut ChaCha8Rng::seed_from_u64(3));
        let b = bootstrap(&values, median, 100, &mut ChaCha8Rng::seed_from_u64(3));
        assert_eq!(a, b);
        assert_eq!(
            bootstrap(&[], median, 100, &mut ChaCha8Rng::seed_from_u64(3)),
            None
        );
    }
}
