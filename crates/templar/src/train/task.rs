//! The local task of one landmark: rollouts from its start pool in the canonical frame.

use rand::{Rng, RngCore};
use rand_chacha::ChaCha8Rng;

use super::{Domain, Outcome, Rollout, StartPools};
use crate::context::ContextSet;
use crate::policy::{LocalTask, Step, TabularPolicy, blend_among};
use crate::robustness::Robustness;

/// A rollout of one landmark's policies toward a set of canonical predicates (one for a
/// capability, two or more for a candidate simplex), starting from the landmark's pool.
///
/// A start identified as landmark `L` under group element `g` is read in `L`'s canonical frame
/// for the whole rollout: the state is the domain's fine state of `L` through `g`, a canonical
/// action `a~` is executed as the world action `g^-1.a~`, and the predicates judged are the
/// world predicates `g^-1.p~`.
///
/// The task draws its starts and the noise seeds from its own stream, not from the learner's,
/// so two tasks built with the same seed present exactly the same starts and noise to whatever
/// policies run in them (the baselines are measured on the learned policy's starts).
pub struct RolloutTask<'a, D: Domain> {
    domain: &'a D,
    contexts: &'a ContextSet,
    pools: &'a StartPools<D::Instance, D::Start>,
    landmark: usize,
    canonical: Vec<usize>,
    own: ChaCha8Rng,
    rollout: Option<Running<'a, D>>,
    observation: Vec<f32>,
}

struct Running<'a, D: Domain + 'a> {
    rollout: D::Rollout<'a>,
    element: usize,
    inverse: usize,
    world_predicates: Vec<usize>,
    steps: usize,
}

impl<'a, D: Domain> RolloutTask<'a, D> {
    /// A task for `landmark` and the canonical predicates `canonical`, starts from `pools`
    /// (sampled with `contexts`), drawn from the stream `own`.
    pub fn new(
        domain: &'a D,
        contexts: &'a ContextSet,
        pools: &'a StartPools<D::Instance, D::Start>,
        landmark: usize,
        canonical: Vec<usize>,
        own: ChaCha8Rng,
    ) -> Self {
        Self {
            domain,
            contexts,
            pools,
            landmark,
            canonical,
            own,
            rollout: None,
            observation: vec![0.0; contexts.group().observation_dim()],
        }
    }

    /// The canonical predicates of the task.
    pub fn canonical(&self) -> &[usize] {
        &self.canonical
    }

    /// The world predicates of the current rollout (`g^-1.p~`), empty before the first reset.
    pub fn world_predicates(&self) -> &[usize] {
        self.rollout
            .as_ref()
            .map_or(&[], |r| r.world_predicates.as_slice())
    }

    /// The element `g` of the current rollout's start.
    pub fn element(&self) -> Option<usize> {
        self.rollout.as_ref().map(|r| r.element)
    }

    /// The world action executed for canonical action `a` in the current rollout.
    pub fn world_action(&self, a: usize) -> Option<usize> {
        let r = self.rollout.as_ref()?;
        self.contexts.group().act_action(r.inverse, a)
    }

    /// The displacement of the current rollout from its start (world frame).
    pub fn displacement(&self) -> Option<D::Displacement> {
        self.rollout.as_ref().map(|r| r.rollout.displacement())
    }

    /// The context identified where the agent is now (for the transition model): the landmark,
    /// or `contexts.len()` when the observation is unfamiliar.
    pub fn current_context(&mut self) -> Option<usize> {
        let r = self.rollout.as_mut()?;
        r.rollout.observe(&mut self.observation);
        let id = self.contexts.identify(&self.observation).ok()?;
        Some(if id.familiar {
            id.landmark
        } else {
            self.contexts.len()
        })
    }

    fn fine_state(&mut self) -> Option<usize> {
        let r = self.rollout.as_mut()?;
        let state = r
            .rollout
            .fine_state(self.contexts, self.landmark, r.element);
        debug_assert!(state.is_ok(), "fine state of a checked start: {state:?}");
        state.ok()
    }
}

impl<D: Domain> LocalTask for RolloutTask<'_, D> {
    fn states(&self) -> usize {
        self.domain.fine_states(self.contexts, self.landmark)
    }

    fn actions(&self) -> usize {
        D::ACTIONS
    }

    fn reset(&mut self, _rng: &mut dyn RngCore) -> Option<usize> {
        self.rollout = None;
        let pool = self.pools.pool(self.landmark);
        if pool.is_empty() {
            return None;
        }
        let start = pool[self.own.random_range(0..pool.len())];
        let noise_seed = self.own.random::<u64>();
        let instance = self.pools.instances.get(start.instance)?;
        let group = self.contexts.group();
        let inverse = group.inverse(start.element)?;
        let world_predicates = self
            .canonical
            .iter()
            .map(|&p| group.act_predicate(inverse, p))
            .collect::<Option<Vec<_>>>()?;
        self.rollout = Some(Running {
            rollout: self.domain.begin(instance, &start.at, noise_seed),
            element: start.element,
            inverse,
            world_predicates,
            steps: 0,
        });
        self.fine_state()
    }

    fn step(&mut self, action: usize, _rng: &mut dyn RngCore) -> Step {
        let ended = Step {
            state: 0,
            reward: 0.0,
            done: true,
            success: false,
        };
        let group = self.contexts.group();
        let Some(r) = self.rollout.as_mut() else {
            debug_assert!(false, "step before reset");
            return ended;
        };
        let Some(world_action) = group.act_action(r.inverse, action) else {
            debug_assert!(false, "canonical action {action} out of range");
            return ended;
        };
        let before = r.rollout.displacement();
        let moved = r.rollout.step(world_action);
        r.steps += 1;
        let outcome = self.domain.judge(
            &r.world_predicates,
            moved.displacement,
            moved.collided,
            r.steps,
        );
        let progress = self
            .domain
            .progress(&r.world_predicates, before, moved.displacement);
        let reward = self.domain.reward().pay(progress, outcome);
        let Some(state) = self.fine_state() else {
            return ended;
        };
        Step {
            state,
            reward,
            done: outcome.is_done(),
            success: outcome == Outcome::Success,
        }
    }
}

/// Runs `trials` rollouts of the blended `policies` (one policy: its greedy action; several:
/// their blend among the domain's [`Domain::conjunction_actions`] of the task's predicates) and
/// returns the success counts and the context identified at the end of each rollout.
pub fn run_rollouts<D: Domain>(
    task: &mut RolloutTask<'_, D>,
    policies: &[&TabularPolicy],
    trials: u64,
    budget: u64,
    rng: &mut dyn RngCore,
) -> (Robustness, Vec<usize>) {
    let mut counts = Robustness::default();
    let mut ends = Vec::new();
    // A conjunction is executed as the complex agent executes a simplex: the blend restricted
    // to the actions the domain allows for the conjunction.
    let allowed = if task.canonical.len() > 1 {
        task.domain.conjunction_actions(&task.canonical)
    } else {
        vec![true; D::ACTIONS]
    };
    let members: Vec<(&TabularPolicy, f32)> = policies.iter().map(|&p| (p, 1.0)).collect();
    for _ in 0..trials {
        let Some(mut state) = task.reset(rng) else {
            break;
        };
        let mut success = false;
        for _ in 0..budget {
            let Some(action) = blend_among(&members, state, &allowed) else {
                break;
            };
            let step = task.step(action, rng);
            state = step.state;
            if step.done {
                success = step.success;
                break;
            }
        }
        counts.record(success);
        if let Some(end) = task.current_context() {
            ends.push(end);
        }
    }
    (counts, ends)
}
