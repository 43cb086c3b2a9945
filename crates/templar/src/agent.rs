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
