//! Robustness of a capability (eq. 4): the empirical failure probability of running its policy in
//! its context, with a confidence interval.
//!
//! `delta = 1 - successes / trials`. The counts are kept (not just the ratio) so that later
//! experience can be merged in and so that a Wilson score interval can say how much the estimate
//! is worth: 3 successes out of 3 trials and 300 out of 300 have the same `delta` but not the same
//! guarantee.
//!
//! ```
//! use templar::robustness::Robustness;
//! let mut r = Robustness::default();
//! for k in 0..10 {
//!     r.record(k != 0);
//! }
//! assert_eq!(r.successes, 9);
//! assert!((r.delta() - 0.1).abs() < 1e-12);
//! let (lo, hi) = r.wilson(1.96);
//! assert!(lo < 0.9 && 0.9 < hi);
//! ```

use serde::{Deserialize, Serialize};

/// The `z` of a two-sided 95% normal interval.
pub const Z_95: f64 = 1.959_963_984_540_054;

/// Success counts of repeated executions of one policy in one context.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Robustness {
    /// Executions that made the predicate true.
    pub successes: u64,
    /// All executions.
    pub trials: u64,
}

impl Robustness {
    /// Counts from `successes` out of `trials`; `successes` is clamped to `trials` so the
    /// invariant `successes <= trials` holds whatever the caller passes.
    pub fn new(successes: u64, trials: u64) -> Self {
        Self {
            successes: successes.min(trials),
            trials,
        }
    }

    /// Records one execution.
    pub fn record(&mut self, success: bool) {
        self.trials += 1;
        if success {
            self.successes += 1;
        }
    }

    /// Adds the evidence of `other` (e.g. more rollouts of the same capability).
    pub fn merge(&mut self, other: &Robustness) {
        self.successes += other.successes;
        self.trials += other.trials;
    }

    /// The empirical success probability; 0 without trials (no evidence, no guarantee).
    pub fn success_rate(&self) -> f64 {
        if self.trials == 0 {
            0.0
        } else {
            self.successes as f64 / self.trials as f64
        }
    }

    /// `delta` of eq. 4: the empirical failure probability; 1 without trials, because an
    /// untested policy guarantees nothing.
    pub fn delta(&self) -> f64 {
        1.0 - self.success_rate()
    }

    /// The Wilson score interval `(lo, hi)` on the success probability at normal quantile `z`
    /// (e.g. [`Z_95`]). Unlike the normal (Wald) interval it stays inside `[0, 1]` and does not
    /// collapse to a point at 0 or `n` successes. Without trials it is `(0, 1)`.
    pub fn wilson(&self, z: f64) -> (f64, f64) {
        if self.trials == 0 {
            return (0.0, 1.0);
        }
        let n = self.trials as f64;
        let p = self.success_rate();
        let z2 = z * z;
        let denominator = 1.0 + z2 / n;
        let center = (p + z2 / (2.0 * n)) / denominator;
        let half = z / denominator * (p * (1.0 - p) / n + z2 / (4.0 * n * n)).sqrt();
        ((center - half).max(0.0), (center + half).min(1.0))
    }

    /// The interval on `delta` derived from [`Robustness::wilson`]: `(1 - hi, 1 - lo)`.
    pub fn delta_interval(&self, z: f64) -> (f64, f64) {
        let (lo, hi) = self.wilson(z);
        (1.0 - hi, 1.0 - lo)
    }

    /// The Wilson lower bound on the success probability: a conservative guarantee.
    pub fn lower_bound(&self, z: f64) -> f64 {
        self.wilson(z).0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn wilson_95_covers_the_true_probability_about_95_percent_of_the_time() {
        let mut rng = ChaCha8Rng::seed_from_u64(42);
        let p = 0.3;
        let repetitions = 2000;
        let mut covered = 0;
        for _ in 0..repetitions {
            let mut r = Robustness::default();
            for _ in 0..100 {
                r.record(rng.random::<f64>() < p);
            }
            let (lo, hi) = r.wilson(Z_95);
            if lo <= p && p <= hi {
                covered += 1;
            }
        }
        let coverage = covered as f64 / repetitions as f64;
        assert!((0.93..=0.97).contains(&coverage), "coverage {coverage}");
    }

    #[test]
    fn wilson_matches_hand_computed_values() {
        // k = 8, n = 10, z = 1.96: p = 0.8, z^2 = 3.8416, 1 + z^2/n = 1.38416,
        // center = (0.8 + 0.19208) / 1.38416 = 0.716738,
        // half = 1.96 / 1.38416 * sqrt(0.016 + 0.009604) = 1.416021 * 0.160012 = 0.226581,
        // interval = (0.490157, 0.943319).
        let (lo, hi) = Robustness::new(8, 10).wilson(1.96);
        assert!((lo - 0.490157).abs() < 1e-5, "lo {lo}");
        assert!((hi - 0.943319).abs() < 1e-5, "hi {hi}");
        // k = 0, n = 20, z = 1.96: center = 0.09604 / 1.19208 = 0.080565 = half, so
        // interval = (0, 0.161130).
        let (lo, hi) = Robustness::new(0, 20).wilson(1.96);
        assert!(lo.abs() < 1e-9, "lo {lo}");
        assert!((hi - 0.161130).abs() < 1e-5, "hi {hi}");
        let (dlo, dhi) = Robustness::new(0, 20).delta_interval(1.96);
        assert!((dlo - 0.838870).abs() < 1e-5 && (dhi - 1.0).abs() < 1e-9);
    }

    #[test]
    fn delta_follows_eq_4_and_merge_adds_counts() {
        let mut r = Robustness::new(3, 4);
        assert!((r.delta() - 0.25).abs() < 1e-12);
        r.merge(&Robustness::new(1, 4));
        assert_eq!(r, Robustness::new(4, 8));
        assert!((r.success_rate() - 0.5).abs() < 1e-12);
        assert_eq!(Robustness::default().delta(), 1.0);
        assert_eq!(Robustness::default().wilson(Z_95), (0.0, 1.0));
        assert_eq!(Robustness::new(5, 2), Robustness::new(2, 2));
    }
}
