//! The capability agent's decision (paper section 7), for any domain: identify the context,
//! take the applicable capabilities, score each by `(1 - delta) x` its world predicate's
//! agreement with the guidance, and execute `g^-1` of the chosen policy's action.
//!
//! A domain's agent supplies the guidance (a direction from its global planner, BFS in the
//! grid) as an agreement per world predicate, starts an [`Execution`] of the chosen capability
//! and runs it until its domain judges the predicate's episode over, following the guidance
//! when no capability applies; navigation's agent adds its own commitments and masks around
//! the same two steps ([`choose`], [`act`]).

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

/// The world action of `capability`'s policy in fine state `state` of `id`'s landmark (the
/// domain's [`crate::train::Rollout::fine_state`] of the observation, as in training): the
/// greedy canonical action (or the best one among the canonical actions with `allowed[a]`,
/// when some are not), mapped back by `g^-1`.
pub fn act(
    library: &CapabilityLibrary,
    id: &Identification,
    capability: usize,
    state: usize,
    allowed: Option<&[bool]>,
) -> Result<usize, AgentError> {
    let policy = &library
        .capabilities
        .get(capability)
        .ok_or(AgentError::NoCapability(capability))?
        .policy;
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

/// An option in execution, as in training: one capability, or the members of a simplex of the
/// complex executed jointly, chosen where the agent stood (landmark and element fixed from
/// there), its policies read in that frame at every step until the domain judges the episode
/// of its world predicates over (predicates held, collision, step budget), then a new choice.
///
/// Training rolls a policy out from starts of its landmark and reads every later state in the
/// start's frame; an agent that re-identified and re-chose every step would read the policy
/// only in start states, where its greedy action may be a detour the rest of the rollout
/// would complete (BENCHMARKS.md, "Grid domain: the capability agent").
#[derive(Debug, Clone, PartialEq)]
pub struct Execution {
    /// The members (one for a capability), each with its world predicate and its weight in
    /// the blend.
    pub members: Vec<Choice>,
    /// The landmark it was chosen in.
    pub landmark: usize,
    /// The group element of that identification (world -> canonical frame).
    pub element: usize,
    /// Steps executed so far.
    pub steps: usize,
}

impl Execution {
    /// Identifies `observation` and [`choose`]s a capability; `Ok(None)` when the observation
    /// is unfamiliar (no context matches: eq. 3) or no capability applies (the caller follows
    /// its guidance).
    pub fn start(
        library: &CapabilityLibrary,
        observation: &[f32],
        agreement: &dyn Fn(usize) -> f32,
        use_delta: bool,
    ) -> Result<Option<Self>, AgentError> {
        let id = library.contexts.identify(observation)?;
        if !id.familiar {
            return Ok(None);
        }
        Ok(choose(library, &id, agreement, use_delta).map(|choice| Self::new(&id, vec![choice])))
    }

    /// The option of `members` (capabilities serving world predicates in `id`'s landmark).
    pub fn new(id: &Identification, members: Vec<Choice>) -> Self {
        Self {
            members,
            landmark: id.landmark,
            element: id.element,
            steps: 0,
        }
    }

    /// The world predicates the option holds together.
    pub fn predicates(&self) -> Vec<usize> {
        self.members.iter().map(|m| m.predicate).collect()
    }

    /// The world action of the next step in fine state `state` (the domain's fine state of
    /// the current observation in [`Execution::landmark`] through [`Execution::element`], as
    /// its rollouts compute it), counted as a step: one capability's greedy action, or the
    /// blend of the members weighted by their scores among the canonical actions `allowed`
    /// (the domain's conjunction actions, as in joint training rollouts).
    pub fn act(
        &mut self,
        library: &CapabilityLibrary,
        state: usize,
        allowed: Option<&[bool]>,
    ) -> Result<usize, AgentError> {
        let id = Identification {
            landmark: self.landmark,
            element: self.element,
            distance: 0.0,
            familiar: true,
        };
        let action = match self.members.as_slice() {
            [only] => act(library, &id, only.capability, state, allowed)?,
            members => {
                let mut policies = Vec::with_capacity(members.len());
                for m in members {
                    let c = library
                        .capabilities
                        .get(m.capability)
                        .ok_or(AgentError::NoCapability(m.capability))?;
                    if state >= c.policy.states() {
                        return Err(AgentError::State {
                            state,
                            states: c.policy.states(),
                        });
                    }
                    policies.push((&c.policy, m.score));
                }
                let all = vec![true; library.actions];
                let canonical = blend_among(&policies, state, allowed.unwrap_or(&all))
                    .ok_or(AgentError::Action(usize::MAX))?;
                world_action(library.contexts.group(), self.element, canonical)
                    .ok_or(AgentError::Action(canonical))?
            }
        };
        self.steps += 1;
        Ok(action)
    }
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
        assert_eq!(act(&library, &id, 0, 1, None).unwrap(), 4);
        let no_wait = [true, true, true, true, false];
        assert_eq!(act(&library, &id, 0, 1, Some(&no_wait)).unwrap(), 3);
        assert_eq!(
            act(&library, &id, 7, 1, None),
            Err(AgentError::NoCapability(7))
        );
        assert_eq!(
            act(&library, &id, 0, 2, None),
            Err(AgentError::State {
                state: 2,
                states: 2
            })
        );
        let mut run = Execution::start(&library, &[1.0, 0.0], &|_| 1.0, true)
            .unwrap()
            .unwrap();
        assert_eq!((run.predicates(), run.landmark, run.steps), (vec![0], 0, 0));
        assert_eq!(run.act(&library, 0, None).unwrap(), 4);
        assert_eq!(run.act(&library, 1, None).unwrap(), 4);
        assert_eq!(run.steps, 2);
    }

    #[test]
    fn a_simplex_executes_the_blend_of_its_members_among_the_allowed_actions() {
        let mut library = library();
        // West's policy values only move 2 (West); East's rise with the action index.
        let mut west = vec![0.0; 10];
        west[2] = 1.0;
        west[7] = 1.0;
        let id = library.contexts.identify(&[1.0, 0.0]).unwrap();
        let c = library.capabilities.find(0, 2).unwrap();
        library.capabilities.get_mut(c).unwrap().policy =
            TabularPolicy::from_table(2, 5, west).unwrap();
        let member = |predicate, capability, score| Choice {
            predicate,
            capability,
            score,
        };
        let mut both = Execution::new(&id, vec![member(0, 0, 1.0), member(2, c, 1.0)]);
        assert_eq!(both.predicates(), vec![0, 2]);
        // Normalised sums: East [0, .25, .5, .75, 1] + West [0, 0, 1, 0, 0]: West (1.5).
        assert_eq!(both.act(&library, 0, None).unwrap(), 2);
        // Without West among the allowed actions, the best of the rest: wait (1.0).
        let no_west = [true, true, false, true, true];
        assert_eq!(both.act(&library, 0, Some(&no_west)).unwrap(), 4);
        assert_eq!(both.steps, 2);
        let mut missing = Execution::new(&id, vec![member(0, 0, 1.0), member(1, 9, 1.0)]);
        assert_eq!(
            missing.act(&library, 0, None),
            Err(AgentError::NoCapability(9))
        );
    }

    #[test]
    fn an_unfamiliar_observation_has_no_capability() {
        let mut library = library();
        library.contexts.set_tau(Some(0.5)).unwrap();
        // Distance 0.3 from the prototype: familiar; 1.0 away: unfamiliar.
        let start = |o: &[f32]| Execution::start(&library, o, &|_| 1.0, true).unwrap();
        assert!(start(&[1.0, 0.3]).is_some());
        assert_eq!(start(&[1.0, 1.0]), None);
    }
}
