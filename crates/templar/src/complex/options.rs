//! Options of the complex (section 6): a capability, or a simplex of capabilities executed
//! jointly, taken from a context. Their success probability weights the planner's edges, and
//! the choice among the applicable ones is the highest-dimensional simplex ("keep options
//! open").
//!
//! The success of option `O` from landmark `L` is `(1 - delta_O) x T`:
//!
//! - `1 - delta_O` is the capability's robustness, or for a simplex its joint evidence's
//!   success rate (the product of its members' when no joint rollout was recorded);
//! - `T` is the transition factor ([`TransitionWeighting`]): what the transition model learned
//!   of `O` from `L`, with Laplace pseudo-count [`TRANSITION_LAPLACE`] per outcome
//!   (`P(L' | L, O) = (n(L') + 1) / (N + outcomes)`; factor 1 when `O` was never tried there).
//!
//! ```
//! use templar::complex::{choose_simplex, SimplicialComplex};
//! let mut complex = SimplicialComplex::default();
//! complex.insert(&[0, 1]).unwrap();
//! // Capabilities 0, 1 and 2 apply with weights; {0, 1} is a simplex, so both are executed.
//! assert_eq!(choose_simplex(&complex, &[(0, 0.2), (1, 0.5), (2, 0.9)]), vec![(0, 0.2), (1, 0.5)]);
//! ```

use serde::{Deserialize, Serialize};

use super::{JointEvidence, SimplicialComplex, TransitionModel};
use crate::capability::CapabilitySet;

/// How the learned transition likelihoods `P(next context | context, option)` weight an
/// option's success.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum TransitionWeighting {
    /// Success from robustness and joint evidence only.
    Off,
    /// Times the probability that the option ends in a context where some capability applies
    /// (not unfamiliar, not a landmark without capabilities), so that a plan can continue.
    Available,
    /// Times the probability that the option ends in the context predicted for where it leads.
    Predicted,
}

/// Laplace pseudo-count per outcome used when reading the transition model for option
/// success, so that an outcome never observed is not impossible.
pub const TRANSITION_LAPLACE: f64 = 1.0;

/// What the library learned about options: the capabilities, the complex, the joint evidence
/// and the transitions, read with one weighting.
#[derive(Debug, Clone, Copy)]
pub struct OptionModel<'a> {
    /// The capabilities (their robustness).
    pub capabilities: &'a CapabilitySet,
    /// Which simplices may be executed.
    pub complex: &'a SimplicialComplex,
    /// The joint success of simplices.
    pub joint: &'a JointEvidence,
    /// `(context, option) -> next context` counts.
    pub transitions: &'a TransitionModel,
    /// Number of landmark contexts (next context `contexts` is "unfamiliar").
    pub contexts: usize,
    /// How transitions weight success.
    pub weighting: TransitionWeighting,
}

impl OptionModel<'_> {
    /// The transition factor of option `option` (sorted capability ids) taken from landmark
    /// `from` towards a place predicted as landmark `to`; 1 without evidence or with the
    /// weighting off.
    pub fn transition_factor(&self, from: usize, option: &[usize], to: usize) -> f64 {
        let model = self.transitions;
        let next = model.next(from, option);
        let total = next.map_or(0, |next| next.values().sum::<u64>()) as f64;
        if self.weighting == TransitionWeighting::Off || total <= 0.0 {
            return 1.0;
        }
        let count = |l: usize| next.and_then(|next| next.get(&l)).copied().unwrap_or(0);
        let outcomes = model.outcomes.max(self.contexts + 1) as f64;
        let smoothed =
            |n: u64| (n as f64 + TRANSITION_LAPLACE) / (total + TRANSITION_LAPLACE * outcomes);
        match self.weighting {
            TransitionWeighting::Off => 1.0,
            TransitionWeighting::Predicted => smoothed(count(to)),
            TransitionWeighting::Available => (0..self.contexts)
                .filter(|&l| !self.capabilities.applicable(l).is_empty())
                .map(|l| smoothed(count(l)))
                .sum::<f64>()
                .min(1.0),
        }
    }

    /// Whether an option's success depends on the landmark it leads to (only under
    /// [`TransitionWeighting::Predicted`]); otherwise it is a function of the option and the
    /// landmark it is taken from alone.
    pub fn depends_on_destination(&self) -> bool {
        self.weighting == TransitionWeighting::Predicted
    }

    /// `1 - delta` of capability `c` (0 for an unknown capability).
    pub fn robustness(&self, c: usize) -> f64 {
        1.0 - self.capabilities.get(c).map_or(1.0, |c| c.delta())
    }

    /// The success `(1 - delta_O) x T` of capability `c` taken from landmark `from` towards
    /// landmark `to`.
    pub fn capability_success(&self, c: usize, from: usize, to: usize) -> f64 {
        self.robustness(c) * self.transition_factor(from, &[c], to)
    }

    /// The success of the 1-simplex of capabilities `a` and `b` taken from `from` towards
    /// `to`: its joint success rate (the product of the members' `1 - delta` without joint
    /// rollouts) times the transition factor; `None` unless `{a, b}` is a simplex of the
    /// complex.
    pub fn simplex_success(&self, a: usize, b: usize, from: usize, to: usize) -> Option<f64> {
        let simplex = [a.min(b), a.max(b)];
        if a == b || !self.complex.contains(&simplex) {
            return None;
        }
        let joint = self
            .joint
            .get(&simplex)
            .filter(|r| r.trials > 0)
            .map_or(self.robustness(a) * self.robustness(b), |r| {
                r.success_rate()
            });
        Some(joint * self.transition_factor(from, &simplex, to))
    }
}

/// The option executed among the applicable `candidates` (capability, weight): the members of
/// the highest-dimensional simplex of the complex among them when it has two or more vertices,
/// else the single candidate of highest weight (the last of equal ones); empty without
/// candidates. Members keep their weights for the blend.
pub fn choose_simplex(
    complex: &SimplicialComplex,
    candidates: &[(usize, f32)],
) -> Vec<(usize, f32)> {
    let vertices: Vec<usize> = candidates.iter().map(|&(c, _)| c).collect();
    match complex.highest_in(&vertices) {
        Some(simplex) if simplex.len() >= 2 => candidates
            .iter()
            .copied()
            .filter(|(c, _)| simplex.contains(c))
            .collect(),
        _ => candidates
            .iter()
            .copied()
            .max_by(|a, b| a.1.total_cmp(&b.1))
            .into_iter()
            .collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::capability::Capability;
    use crate::policy::TabularPolicy;
    use crate::robustness::Robustness;

    /// Capabilities 0 (landmark 0) and 1 (landmark 1, delta 0.25), a simplex {0, 1}.
    fn parts() -> (CapabilitySet, SimplicialComplex, TransitionModel) {
        let mut set = CapabilitySet::default();
        let policy = TabularPolicy::new(1, 2, 0.0).unwrap();
        let counts = |s, t| Robustness {
            successes: s,
            trials: t,
        };
        set.insert(Capability::new(0, 0, policy.clone(), counts(1, 2)))
            .unwrap();
        set.insert(Capability::new(1, 0, policy, counts(3, 4)))
            .unwrap();
        let mut complex = SimplicialComplex::default();
        complex.insert(&[0, 1]).unwrap();
        // 3 landmarks + unfamiliar; from landmark 0 under capability 0: 2 to landmark 1, 1 to
        // landmark 2 (no capability), 1 unfamiliar.
        let mut transitions = TransitionModel::new(4, 0.0);
        for to in [1, 1, 2, 3] {
            transitions.record(0, &[0], to);
        }
        (set, complex, transitions)
    }

    fn model<'a>(
        (set, complex, transitions): &'a (CapabilitySet, SimplicialComplex, TransitionModel),
        joint: &'a JointEvidence,
        weighting: TransitionWeighting,
    ) -> OptionModel<'a> {
        OptionModel {
            capabilities: set,
            complex,
            joint,
            transitions,
            contexts: 3,
            weighting,
        }
    }

    #[test]
    fn the_transition_factor_is_laplace_smoothed_and_one_without_evidence() {
        let parts = parts();
        let joint = JointEvidence::default();
        let predicted = model(&parts, &joint, TransitionWeighting::Predicted);
        // (2 + 1) / (4 + 4 outcomes).
        assert!((predicted.transition_factor(0, &[0], 1) - 3.0 / 8.0).abs() < 1e-12);
        assert!((predicted.transition_factor(0, &[0], 0) - 1.0 / 8.0).abs() < 1e-12);
        // Never tried from landmark 1: no evidence, factor 1.
        assert_eq!(predicted.transition_factor(1, &[0], 0), 1.0);
        // Available: landmarks 0 and 1 have capabilities, 2 has none: (1 + 3) / 8.
        let available = model(&parts, &joint, TransitionWeighting::Available);
        assert!((available.transition_factor(0, &[0], 2) - 4.0 / 8.0).abs() < 1e-12);
        let off = model(&parts, &joint, TransitionWeighting::Off);
        assert_eq!(off.transition_factor(0, &[0], 1), 1.0);
    }

    #[test]
    fn option_success_is_robustness_times_the_transition_factor() {
        let parts = parts();
        let mut joint = JointEvidence::default();
        let available = model(&parts, &joint, TransitionWeighting::Available);
        // Capability 0: 1 - delta = 0.5 (1 of 2), times 4/8.
        assert!((available.capability_success(0, 0, 1) - 0.25).abs() < 1e-12);
        // The simplex without joint rollouts: product 0.5 x 0.75, no transitions recorded.
        assert!((available.simplex_success(0, 1, 0, 1).unwrap() - 0.375).abs() < 1e-12);
        assert_eq!(available.simplex_success(1, 1, 0, 1), None);
        assert_eq!(available.simplex_success(0, 2, 0, 1), None);
        // With joint evidence its success rate replaces the product.
        joint.merge(
            &[0, 1],
            &Robustness {
                successes: 9,
                trials: 10,
            },
        );
        let available = model(&parts, &joint, TransitionWeighting::Available);
        assert!((available.simplex_success(1, 0, 0, 1).unwrap() - 0.9).abs() < 1e-12);
    }

    #[test]
    fn the_choice_is_the_highest_simplex_else_the_heaviest_single_capability() {
        let (_, complex, _) = parts();
        assert_eq!(
            choose_simplex(&complex, &[(1, 0.1), (0, 0.3)]),
            vec![(1, 0.1), (0, 0.3)]
        );
        // No simplex among 0 and 2: the heavier, the last of equal weights.
        assert_eq!(
            choose_simplex(&complex, &[(0, 0.3), (2, 0.6)]),
            vec![(2, 0.6)]
        );
        assert_eq!(
            choose_simplex(&complex, &[(2, 0.5), (5, 0.5)]),
            vec![(5, 0.5)]
        );
        assert!(choose_simplex(&complex, &[]).is_empty());
    }
}
