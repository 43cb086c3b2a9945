//! Transition likelihoods between contexts, learned from experience (section 6: "transitions
//! are labelled by their likelihood, which is learnt from experience").

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use super::sorted_key;

/// Counts of `(context, option) -> next context`, where an option is a capability or a simplex
/// of capabilities executed jointly (sorted capability ids; a single capability is `[id]`).
///
/// `outcomes` is the number of possible next contexts (e.g. landmarks + 1 for "unfamiliar"),
/// needed by Laplace smoothing: `P(to) = (n(to) + laplace) / (N + laplace * outcomes)`. With
/// `laplace = 0` it is the maximum-likelihood estimate, and 0 for an option never tried.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(from = "RawTransitions", into = "RawTransitions")]
pub struct TransitionModel {
    /// Number of possible next contexts.
    pub outcomes: usize,
    /// Laplace pseudo-count per outcome (0 = none).
    pub laplace: f64,
    /// `from -> option -> to -> count`, nested rather than keyed by `(from, option)` so that a
    /// lookup borrows the option instead of allocating a key.
    counts: BTreeMap<usize, BTreeMap<Vec<usize>, BTreeMap<usize, u64>>>,
}

#[derive(Serialize, Deserialize)]
struct RawTransitions {
    outcomes: usize,
    laplace: f64,
    entries: Vec<TransitionEntry>,
}

#[derive(Serialize, Deserialize)]
struct TransitionEntry {
    from: usize,
    option: Vec<usize>,
    to: usize,
    count: u64,
}

impl From<RawTransitions> for TransitionModel {
    fn from(raw: RawTransitions) -> Self {
        let mut model = TransitionModel::new(raw.outcomes, raw.laplace);
        for e in raw.entries {
            model.add(e.from, &e.option, e.to, e.count);
        }
        model
    }
}

impl From<TransitionModel> for RawTransitions {
    fn from(model: TransitionModel) -> Self {
        let mut entries = Vec::new();
        for (from, options) in model.counts {
            for (option, next) in options {
                for (to, count) in next {
                    entries.push(TransitionEntry {
                        from,
                        option: option.clone(),
                        to,
                        count,
                    });
                }
            }
        }
        RawTransitions {
            outcomes: model.outcomes,
            laplace: model.laplace,
            entries,
        }
    }
}

impl TransitionModel {
    /// An empty model over `outcomes` next contexts with Laplace pseudo-count `laplace`
    /// (negative or non-finite values are treated as 0).
    pub fn new(outcomes: usize, laplace: f64) -> Self {
        Self {
            outcomes,
            laplace: if laplace.is_finite() && laplace > 0.0 {
                laplace
            } else {
                0.0
            },
            counts: BTreeMap::new(),
        }
    }

    /// Records one transition from context `from` under `option` to context `to`.
    pub fn record(&mut self, from: usize, option: &[usize], to: usize) {
        self.add(from, option, to, 1);
    }

    /// Adds `count` transitions.
    pub fn add(&mut self, from: usize, option: &[usize], to: usize, count: u64) {
        if count == 0 {
            return;
        }
        *self
            .counts
            .entry(from)
            .or_default()
            .entry(sorted_key(option).into_owned())
            .or_default()
            .entry(to)
            .or_default() += count;
    }

    /// The observed next contexts from `from` under `option` with their counts, if any.
    pub(super) fn next(&self, from: usize, option: &[usize]) -> Option<&BTreeMap<usize, u64>> {
        self.counts.get(&from)?.get(&*sorted_key(option))
    }

    /// Observed transitions `from -> to` under `option`.
    pub fn count(&self, from: usize, option: &[usize], to: usize) -> u64 {
        self.next(from, option)
            .and_then(|next| next.get(&to))
            .copied()
            .unwrap_or(0)
    }

    /// All observed transitions from `from` under `option`.
    pub fn total(&self, from: usize, option: &[usize]) -> u64 {
        self.next(from, option)
            .map_or(0, |next| next.values().sum())
    }

    /// The (smoothed) probability of reaching `to` from `from` under `option`.
    pub fn probability(&self, from: usize, option: &[usize], to: usize) -> f64 {
        let n = self.count(from, option, to) as f64;
        let total = self.total(from, option) as f64;
        let denominator = total + self.laplace * self.outcomes as f64;
        if denominator <= 0.0 {
            0.0
        } else {
            (n + self.laplace) / denominator
        }
    }

    /// The observed next contexts from `from` under `option`, with counts, ascending.
    pub fn successors(&self, from: usize, option: &[usize]) -> Vec<(usize, u64)> {
        self.next(from, option)
            .map(|next| next.iter().map(|(&to, &c)| (to, c)).collect())
            .unwrap_or_default()
    }

    /// Every `(from, option)` with observations, in order.
    pub fn keys(&self) -> impl Iterator<Item = (usize, &[usize])> {
        self.counts.iter().flat_map(|(&from, options)| {
            options.keys().map(move |option| (from, option.as_slice()))
        })
    }

    /// The largest context id mentioned (as source or target) and the largest capability id
    /// mentioned, for validation.
    pub fn max_ids(&self) -> (Option<usize>, Option<usize>) {
        let mut context = None;
        let mut capability = None;
        for (from, options) in &self.counts {
            for (option, next) in options {
                let to = next.keys().next_back().copied();
                context = context.max(Some(*from)).max(to);
                capability = capability.max(option.last().copied());
            }
        }
        (context, capability)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn probabilities_are_frequencies_with_optional_laplace_smoothing() {
        let mut m = TransitionModel::new(4, 0.0);
        for _ in 0..3 {
            m.record(0, &[2], 1);
        }
        m.record(0, &[2], 3);
        assert_eq!(m.total(0, &[2]), 4);
        assert!((m.probability(0, &[2], 1) - 0.75).abs() < 1e-12);
        assert_eq!(m.probability(0, &[2], 2), 0.0);
        assert_eq!(m.probability(5, &[2], 1), 0.0);
        // Laplace 1 over 4 outcomes: (3 + 1) / (4 + 4) and (0 + 1) / 8; untried: 1/4 each.
        m.laplace = 1.0;
        assert!((m.probability(0, &[2], 1) - 0.5).abs() < 1e-12);
        assert!((m.probability(0, &[2], 2) - 0.125).abs() < 1e-12);
        assert!((m.probability(5, &[2], 1) - 0.25).abs() < 1e-12);
        assert_eq!(m.successors(0, &[2]), vec![(1, 3), (3, 1)]);
        assert_eq!(m.max_ids(), (Some(3), Some(2)));
    }

    #[test]
    fn options_are_unordered_and_serde_round_trips() {
        let mut m = TransitionModel::new(3, 0.5);
        m.record(1, &[4, 2], 0);
        m.record(1, &[2, 4], 2);
        assert_eq!(m.total(1, &[2, 4]), 2);
        let json = serde_json::to_string(&m).unwrap();
        let back: TransitionModel = serde_json::from_str(&json).unwrap();
        assert_eq!(back, m);
        assert_eq!(TransitionModel::new(3, f64::NAN).laplace, 0.0);
    }
}
