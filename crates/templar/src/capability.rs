//! Capabilities `C = <chi, mu, p, delta>` (eq. 1) and the table of them the library holds.
//!
//! A capability is built on a *canonical* landmark context `chi` and achieves a predicate `p`
//! expressed in that landmark's canonical frame. An observation identified with landmark `chi`
//! under symmetry element `g` (which maps the world frame into the canonical frame) is served,
//! for a world predicate `p`, by the canonical capability for `g.p`: the "rotated-landmark rule"
//! of [`CapabilitySet::serving`]. Its canonical actions are executed in the world as `g^-1.a`
//! ([`world_action`]).
//!
//! ```
//! use templar::capability::{Capability, CapabilitySet};
//! use templar::policy::TabularPolicy;
//! use templar::robustness::Robustness;
//! let mut set = CapabilitySet::default();
//! let policy = TabularPolicy::new(4, 2, 0.0).unwrap();
//! let id = set
//!     .insert(Capability::new(1, 0, policy, Robustness::new(9, 10)))
//!     .unwrap();
//! assert_eq!(set.applicable(1), &[id]);
//! assert!(set.applicable(0).is_empty());
//! ```

use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::context::Identification;
use crate::policy::{TabularPolicy, TrainingStats};
use crate::robustness::Robustness;
use crate::symmetry::SymmetryGroup;

/// A predicate is an index into the domain's bag of goals; the names are kept by the domain (and
/// in the library file).
pub type Predicate = usize;

/// Success counts of the learned policy and of two reference policies run from the same starts,
/// so the report can show what learning bought.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct CapabilityEvaluation {
    /// The learned greedy policy.
    pub learned: Robustness,
    /// Uniformly random actions.
    pub random: Robustness,
    /// A straight-line policy (always the action pointing along the predicate's direction, as the
    /// domain defines it).
    pub straight: Robustness,
}

/// `<chi, mu, p, delta>` (eq. 1).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Capability {
    /// `chi`: the canonical landmark the capability is built on.
    pub context: usize,
    /// `p`: the predicate achieved, in the landmark's canonical frame.
    pub predicate: Predicate,
    /// `mu`: the policy over the landmark's fine states, in canonical actions.
    pub policy: TabularPolicy,
    /// `delta` (eq. 4), estimated from rollouts in fresh worlds.
    pub robustness: Robustness,
    /// Comparison with reference policies in the same starts.
    pub evaluation: CapabilityEvaluation,
    /// How training went.
    pub training: TrainingStats,
}

impl Capability {
    /// A capability with empty evaluation and training statistics.
    pub fn new(
        context: usize,
        predicate: Predicate,
        policy: TabularPolicy,
        robustness: Robustness,
    ) -> Self {
        Self {
            context,
            predicate,
            policy,
            robustness,
            evaluation: CapabilityEvaluation::default(),
            training: TrainingStats::default(),
        }
    }

    /// `delta`, the estimated failure probability (eq. 4).
    pub fn delta(&self) -> f64 {
        self.robustness.delta()
    }
}

/// A (context, predicate) pair found infeasible: learning did not reach the stated success
/// bound. Kept so the report can say which goals each landmark does not afford.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Infeasible {
    /// The canonical landmark.
    pub context: usize,
    /// The canonical predicate.
    pub predicate: Predicate,
    /// The success counts that fell below the bound.
    pub success: Robustness,
}

/// When a predicate counts as feasible in a context: its measured success rate reaches
/// `min_success`. The default, 0.25, keeps capabilities a planner can still use at a cost
/// (`-ln 0.25 = 1.4` in the planner's edge cost) and drops goals a context physically does not
/// afford (a wall in that direction gives success near 0).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Feasibility {
    /// Minimum empirical success rate.
    pub min_success: f64,
}

impl Default for Feasibility {
    fn default() -> Self {
        Self { min_success: 0.25 }
    }
}

impl Feasibility {
    /// Whether `success` reaches the bound (no trials: not feasible).
    pub fn is_feasible(&self, success: &Robustness) -> bool {
        success.trials > 0 && success.success_rate() >= self.min_success
    }
}

/// Errors of the capability table.
#[derive(Debug, Error, PartialEq, Eq)]
pub enum CapabilityError {
    /// There is already a capability for this (context, predicate).
    #[error("a capability for context {context} and predicate {predicate} already exists")]
    Duplicate {
        /// The canonical landmark.
        context: usize,
        /// The canonical predicate.
        predicate: Predicate,
    },
}

/// The library's capability table, with the per-context index eq. 3 needs.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(from = "RawSet", into = "RawSet")]
pub struct CapabilitySet {
    entries: Vec<Capability>,
    infeasible: Vec<Infeasible>,
    /// `by_context[chi]` = indices of the capabilities built on `chi`, ascending; derived, so
    /// not stored in the file.
    by_context: Vec<Vec<usize>>,
}

#[derive(Serialize, Deserialize)]
struct RawSet {
    entries: Vec<Capability>,
    infeasible: Vec<Infeasible>,
}

impl From<RawSet> for CapabilitySet {
    fn from(raw: RawSet) -> Self {
        let mut set = CapabilitySet {
            entries: Vec::with_capacity(raw.entries.len()),
            infeasible: raw.infeasible,
            by_context: Vec::new(),
        };
        // Duplicates are not rejected here (serde `from` cannot fail); the library's validation
        // reports them as an inconsistency.
        for capability in raw.entries {
            set.push_indexed(capability);
        }
        set
    }
}

impl From<CapabilitySet> for RawSet {
    fn from(set: CapabilitySet) -> Self {
        RawSet {
            entries: set.entries,
            infeasible: set.infeasible,
        }
    }
}

impl CapabilitySet {
    fn push_indexed(&mut self, capability: Capability) -> usize {
        let id = self.entries.len();
        if self.by_context.len() <= capability.context {
            self.by_context.resize(capability.context + 1, Vec::new());
        }
        self.by_context[capability.context].push(id);
        self.entries.push(capability);
        id
    }

    /// Adds a capability; its index is its vertex id in the complex.
    pub fn insert(&mut self, capability: Capability) -> Result<usize, CapabilityError> {
        if self
            .find(capability.context, capability.predicate)
            .is_some()
        {
            return Err(CapabilityError::Duplicate {
                context: capability.context,
                predicate: capability.predicate,
            });
        }
        Ok(self.push_indexed(capability))
    }

    /// Records an infeasible (context, predicate) pair.
    pub fn mark_infeasible(&mut self, infeasible: Infeasible) {
        self.infeasible.push(infeasible);
    }

    /// All capabilities, indexed by id.
    pub fn capabilities(&self) -> &[Capability] {
        &self.entries
    }

    /// Mutable access, e.g. to merge more robustness evidence. The context and predicate of an
    /// entry must not be changed through it (the index would go stale): use only the counts.
    pub fn get_mut(&mut self, id: usize) -> Option<&mut Capability> {
        self.entries.get_mut(id)
    }

    /// Capability `id`.
    pub fn get(&self, id: usize) -> Option<&Capability> {
        self.entries.get(id)
    }

    /// The infeasible pairs.
    pub fn infeasible(&self) -> &[Infeasible] {
        &self.infeasible
    }

    /// Number of capabilities.
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    /// Whether there are no capabilities.
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// Eq. 3: the capabilities whose context is `landmark`, ascending ids.
    pub fn applicable(&self, landmark: usize) -> &[usize] {
        self.by_context.get(landmark).map_or(&[], Vec::as_slice)
    }

    /// The capability for canonical `(context, predicate)`.
    pub fn find(&self, context: usize, predicate: Predicate) -> Option<usize> {
        self.applicable(context)
            .iter()
            .copied()
            .find(|&id| self.entries[id].predicate == predicate)
    }

    /// The rotated-landmark rule: an observation identified with `landmark` under element `g`
    /// is served, for world predicate `world_predicate`, by the canonical capability for `g.p`.
    /// `None` if `g` or `p` is out of the group's range or the landmark does not afford `g.p`.
    pub fn serving_in(
        &self,
        landmark: usize,
        element: usize,
        world_predicate: Predicate,
        group: &SymmetryGroup,
    ) -> Option<usize> {
        let canonical = group.act_predicate(element, world_predicate)?;
        self.find(landmark, canonical)
    }

    /// [`CapabilitySet::serving_in`] for an identified observation: the capability that
    /// achieves world predicate `world_predicate` from the context `id` names.
    pub fn serving(
        &self,
        id: &Identification,
        world_predicate: Predicate,
        group: &SymmetryGroup,
    ) -> Option<usize> {
        self.serving_in(id.landmark, id.element, world_predicate, group)
    }

    /// Ids of capabilities whose `delta` exceeds `threshold`: the paper's sign of a latent
    /// factor the context does not capture, i.e. a context that needs refining.
    pub fn needs_finer_context(&self, threshold: f64) -> Vec<usize> {
        (0..self.entries.len())
            .filter(|&id| self.entries[id].delta() > threshold)
            .collect()
    }
}

/// The world action for canonical action `canonical_action` of a capability used under element
/// `g`: `g^-1.a`, because `g` maps the world frame into the canonical one.
pub fn world_action(
    group: &SymmetryGroup,
    element: usize,
    canonical_action: usize,
) -> Option<usize> {
    group.act_action(group.inverse(element)?, canonical_action)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn capability(context: usize, predicate: usize, successes: u64) -> Capability {
        Capability::new(
            context,
            predicate,
            TabularPolicy::new(2, 2, 0.0).unwrap(),
            Robustness::new(successes, 10),
        )
    }

    #[test]
    fn applicable_lists_capabilities_of_the_context_only() {
        let mut set = CapabilitySet::default();
        let a = set.insert(capability(2, 0, 9)).unwrap();
        let b = set.insert(capability(0, 1, 9)).unwrap();
        let c = set.insert(capability(2, 3, 9)).unwrap();
        assert_eq!(set.applicable(2), &[a, c]);
        assert_eq!(set.applicable(0), &[b]);
        assert!(set.applicable(1).is_empty());
        assert!(set.applicable(99).is_empty());
        assert_eq!(set.find(2, 3), Some(c));
        assert_eq!(
            set.insert(capability(2, 3, 1)),
            Err(CapabilityError::Duplicate {
                context: 2,
                predicate: 3
            })
        );
    }

    #[test]
    fn feasibility_is_the_learned_success_against_the_bound() {
        let rule = Feasibility { min_success: 0.5 };
        assert!(rule.is_feasible(&Robustness::new(6, 10)));
        assert!(rule.is_feasible(&Robustness::new(5, 10)));
        assert!(!rule.is_feasible(&Robustness::new(4, 10)));
        assert!(!rule.is_feasible(&Robustness::default()));
    }

    #[test]
    fn needs_finer_context_flags_low_robustness() {
        let mut set = CapabilitySet::default();
        set.insert(capability(0, 0, 9)).unwrap();
        set.insert(capability(0, 1, 3)).unwrap();
        set.insert(capability(1, 0, 5)).unwrap();
        assert_eq!(set.needs_finer_context(0.4), vec![1, 2]);
        assert_eq!(set.needs_finer_context(0.6), vec![1]);
    }

    #[test]
    fn serde_rebuilds_the_context_index() {
        let mut set = CapabilitySet::default();
        set.insert(capability(1, 0, 9)).unwrap();
        set.insert(capability(0, 2, 9)).unwrap();
        let json = serde_json::to_string(&set).unwrap();
        let back: CapabilitySet = serde_json::from_str(&json).unwrap();
        assert_eq!(back, set);
        assert_eq!(back.applicable(0), &[1]);
        assert!(!json.contains("by_context"));
    }
}
