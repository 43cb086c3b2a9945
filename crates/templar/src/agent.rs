//! The capability agent's decision (paper section 7), for any domain: identify the context,
//! take the applicable capabilities, score each by `(1 - delta) x` its world predicate's
//! agreement with the guidance, and execute `g^-1` of the chosen policy's action.
//!
//! A domain's agent supplies the guidance (a direction from its global planner, BFS in the
//! grid) as an agreement per world predicate and wraps [`decide`] with what it does when no
//! capability applies (follow the guidance); navigation's agent adds its own commitments and
//! masks around the same two steps ([`choose`], [`act`]).

use thiserror::Error;

use crate::capability::world_action;
use crate::context::{ContextError, Identification};
use crate::library::CapabilityLibrary;
use crate::policy::blend_among;

/// Why a chosen capability could not act.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum AgentError {
    /// No capability has this id.
    #[error("no capability {0}")]
    NoCapability(usize),
    /// The fine state is outside the capability's policy (library and contexts disagree).
    #[error("fine state {state} outside the policy's {states} states")]
    State {
        /// The state computed.
        state: usize,
        /// States of the policy.
        states: usize,
    },
    /// The identification's element or the action is outside the group.
    #[error("action {0} outside the group")]
    Action(usize),
    /// Identifying or placing the observation failed.
    #[error(transparent)]
    Context(#[from] ContextError),
}

/// A capability chosen for a world predicate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Choice {
    /// The world predicate it achieves.
    pub predicate: usize,
    /// Its id in the library.
    pub capability: usize,
    /// Its score: `(1 - delta) x agreement` (or the agreement alone).
    pub score: f32,
}

/// The best capability serving context `id` for the world predicates `0..predicates`, scored
/// by `agreement(p)` (how well predicate `p` follows the guidance), weighted by its robustness
/// `1 - delta` when `use_delta`; `None` if none scores positive. Ties go to the lowest
/// predicate.
pub fn choose(
    library: &CapabilityLibrary,
    id: &Identification,
    agreement: &dyn Fn(usize) -> f32,
    use_delta: bool,
) -> Option<Choice> {
    let group = library.contexts.group();
    let mut best: Option<Choice> = None;
    for predicate in 0..library.predicates.len() {
        let Some(capability) = library.capabilities.serving(id, predicate, group) else {
            continue;
        };
        let weight = if use_delta {
            library
                .capabilities
                .get(capability)
                .map_or(0.0, |c| (1.0 - c.delta()) as f32)
        } else {
            1.0
        };
        let score = weight * agreement(predicate);
        if score > 0.0 && best.is_none_or(|b| score > b.score) {
            best = Some(Choice {
                predicate,
                capability,
                score,
            });
        }
    }
    best
}

/// The world action of `capability`'s policy for `observation` identified as `id`: the greedy
/// canonical action of its fine state (or the best one among the canonical actions with
/// `allowed[a]`, when some are not), mapped back by `g^-1`.
pub fn act(
    library: &CapabilityLibrary,
    id: &Identification,
    capability: usize,
    observation: &[f32],
    allowed: Option<&[bool]>,
) -> Result<usize, AgentError> {
    let policy = &library
        .capabilities
        .get(capability)
        .ok_or(AgentError::NoCapability(capability))?
        .policy;
    let state = library.contexts.fine_state(id, observation)?;
    if state >= policy.states() {
        return Err(AgentError::State {
            state,
            states: policy.states(),
        });
    }
    let canonical = match allowed {
        Some(allowed) if !allowed.iter().all(|&a| a) => {
            blend_among(&[(policy, 1.0)], state, allowed).ok_or(AgentError::Action(usize::MAX))?
        }
        _ => policy.greedy(state),
    };
    world_action(library.contexts.group(), id.element, canonical)
        .ok_or(AgentError::Action(canonical))
}

/// One decision: identify `observation`, [`choose`], [`act`]. `Ok(None)` when no capability
/// applies (the caller follows its guidance).
pub fn decide(
    library: &CapabilityLibrary,
    observation: &[f32],
    agreement: &dyn Fn(usize) -> f32,
    use_delta: bool,
) -> Result<Option<(Choice, usize)>, AgentError> {
    let id = library.contexts.identify(observation)?;
    let Some(choice) = choose(library, &id, agreement, use_delta) else {
        return Ok(None);
    };
    let action = act(library, &id, choice.capability, observation, None)?;
    Ok(Some((choice, action)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::capability::Capability;
    use crate::context::{ContextSet, RawLandmark};
    use crate::policy::TabularPolicy;
    use crate::robustness::Robustness;
    use crate::symmetry::SymmetryGroup;

    /// One landmark (two fine states), East with delta 0.1 and West with delta 0.5; q rises
    /// with the action index, so the greedy action is wait (4).
    fn library() -> CapabilityLibrary {
        let raw = vec![RawLandmark {
            prototype: vec![1.0, 0.0],
            fine: vec![vec![1.0, 0.0], vec![0.0, 1.0]],
            units: vec![0, 1],
            samples: 10,
        }];
        let contexts = ContextSet::build(raw, SymmetryGroup::trivial(2, 5, 4), 0.05).unwrap();
        let names = ["E", "N", "W", "S"].map(String::from).to_vec();
        let mut library = CapabilityLibrary::new(serde_json::json!({}), contexts, names);
        let policy = || {
            let q = (0..10).map(|i| (i % 5) as f32).collect();
            TabularPolicy::from_table(2, 5, q).unwrap()
        };
        for (predicate, successes) in [(0, 90), (2, 50)] {
            let c = Capability::new(0, predicate, policy(), Robustness::new(successes, 100));
            library.capabilities.insert(c).unwrap();
        }
        library
    }

    #[test]
    fn the_choice_weighs_agreement_by_robustness() {
        let library = library();
        let id = library.contexts.identify(&[1.0, 0.0]).unwrap();
        let all = |_: usize| 1.0;
        assert_eq!(choose(&library, &id, &all, true).unwrap().predicate, 0);
        // West agrees more; weighted, 0.5 x 1 beats 0.9 x 0.3; unweighted too.
        let west = |p: usize| if p == 2 { 1.0 } else { 0.3 };
        let chosen = choose(&library, &id, &west, true).unwrap();
        assert_eq!((chosen.predicate, chosen.capability), (2, 1));
        assert!((chosen.score - 0.5).abs() < 1e-6);
        // West agrees more (0.85 against 0.5) but is less robust: East wins weighted
        // (0.45 against 0.425), West unweighted.
        let east = |p: usize| if p == 0 { 0.5 } else { 0.85 };
        assert_eq!(choose(&library, &id, &east, true).unwrap().predicate, 0);
        assert_eq!(choose(&library, &id, &east, false).unwrap().predicate, 2);
        // Nothing agrees: no choice (the caller follows its guidance).
        assert!(choose(&library, &id, &|_| -1.0, true).is_none());
    }

    #[test]
    fn the_action_is_the_policy_greedy_or_best_allowed() {
        let library = library();
        let id = library.contexts.identify(&[0.0, 1.0]).unwrap();
        assert_eq!(act(&library, &id, 0, &[0.0, 1.0], None).unwrap(), 4);
        let no_wait = [true, true, true, true, false];
        assert_eq!(
            act(&library, &id, 0, &[0.0, 1.0], Some(&no_wait)).unwrap(),
            3
        );
        assert_eq!(
            act(&library, &id, 7, &[0.0, 1.0], None),
            Err(AgentError::NoCapability(7))
        );
        let (choice, action) = decide(&library, &[1.0, 0.0], &|_| 1.0, true)
            .unwrap()
            .unwrap();
        assert_eq!((choice.predicate, action), (0, 4));
    }
}
