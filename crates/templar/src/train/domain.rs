//! What a domain supplies to the generic training pipeline.
//!
//! The pipeline ([`crate::train`]) knows contexts, symmetry, capabilities, robustness and the
//! complex; a [`Domain`] knows its worlds, its agent and its bag of goals. The contract, in the
//! order the pipeline uses it:
//!
//! 1. **Instances and starts.** [`Domain::instance`] builds instance `index` of a
//!    [`Population`] (training or robustness worlds) from the domain's own streams;
//!    [`Domain::sample_starts`] draws the candidate starts of local rollouts in one instance,
//!    each with the observation at it. The core identifies every observation and pools the
//!    familiar starts by landmark.
//! 2. **Rollouts.** [`Domain::begin`] puts the agent at a start; the [`Rollout`] observes,
//!    executes *world* actions (the core maps canonical actions through the start's group
//!    element) and reports its displacement from the start and whether the step collided.
//! 3. **The fine state** of a rollout inside a landmark is computed by the rollout from its own
//!    observation history ([`Rollout::fine_state`]), and the size of that state space by
//!    [`Domain::fine_states`]: a domain can add motion (range rates: "an obstacle approaching
//!    from the East") to the state without any change here.
//! 4. **Predicates.** [`Domain::judge`] decides a world predicate set on a displacement;
//!    a transition pays [`Domain::progress`] through the one reward shape ([`Reward`]).
//! 5. **Priors and structure.** [`Domain::action_prior`] (what an unvisited state does:
//!    "head along the predicate"), [`Domain::predicate_pairs`] (which predicates may hold
//!    together: the candidate edges of the complex), and [`Domain::conjunction_actions`] (which
//!    actions a joint rollout of a conjunction may take).
//!
//! Numbers of actions and predicates come from the domain ([`Domain::ACTIONS`],
//! [`Domain::PREDICATE_NAMES`]) and are checked against the contexts' symmetry group, never taken
//! from constants.
//!
//! Randomness: a domain draws from its own streams (`crate::seed::stream` with its purposes);
//! the core hands it the seeds it must use ([`Domain::begin`]'s `noise_seed`), so one seed gives
//! the same bytes whatever the thread count.

use serde::{Deserialize, Serialize};

use super::{Reward, TrainParams};
use crate::context::ContextSet;

/// Which population an instance belongs to; a domain keeps their seeds disjoint, so that no
/// robustness or test instance is ever a training instance.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Population {
    /// Exploration and policy learning.
    Training,
    /// Fresh instances for the robustness estimates (eq. 4).
    Robustness,
    /// The evaluation.
    Test,
}

/// A candidate start of a local rollout, with the observation the agent makes there.
#[derive(Debug, Clone, PartialEq)]
pub struct Sampled<S> {
    /// Where (and when) the rollout would start, in the domain's terms.
    pub start: S,
    /// The observation at the start, of the contexts' observation dimension.
    pub observation: Vec<f32>,
}

/// How a rollout stands after a step, as far as its predicates are concerned.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Outcome {
    /// Still running: no collision, budget left, predicate not yet true.
    Running,
    /// The predicate (or conjunction) holds.
    Success,
    /// The agent collided.
    Collision,
    /// The step budget ran out.
    Timeout,
}

impl Population {
    /// Where the population's seed range begins: `2^40` indices apart, so the ranges are
    /// disjoint.
    fn base(self) -> u64 {
        match self {
            Population::Training => 0,
            Population::Robustness => 1 << 40,
            Population::Test => 2 << 40,
        }
    }
}

/// The seed of instance `index` of `population` under the run's master `seed`: one scheme for
/// every domain, so their populations are disjoint the same way.
pub fn world_seed(seed: u64, population: Population, index: u64) -> u64 {
    crate::seed::mix(seed, population.base() + index)
}

impl Outcome {
    /// Whether the rollout is over.
    pub fn is_done(self) -> bool {
        self != Outcome::Running
    }
}

/// What one executed action did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Moved<V> {
    /// Displacement of the agent from the rollout's start after the step (world frame).
    pub displacement: V,
    /// Whether the step collided (own move blocked, or struck).
    pub collided: bool,
}

/// One local rollout in progress, from a start to the end of its predicate's episode.
pub trait Rollout {
    /// A displacement from the start (a vector, a cell offset, ...).
    type Displacement: Copy;

    /// Writes the current observation into `out` (length: the observation dimension), for
    /// context identification (the transitions of the complex use the context at the end).
    fn observe(&mut self, out: &mut [f32]);

    /// Executes world action `action` (`0..Domain::ACTIONS`).
    fn step(&mut self, action: usize) -> Moved<Self::Displacement>;

    /// The displacement from the start so far (zero before the first step).
    fn displacement(&self) -> Self::Displacement;

    /// The fine state of the rollout inside `landmark` read through group element `element`
    /// (the start's identification, fixed for the rollout), in `0..Domain::fine_states()`.
    ///
    /// Computed from the rollout's observation history: a domain whose state is only the
    /// current observation's nearest fine unit uses [`ContextSet::fine_state`]; one that adds
    /// motion keeps the earlier observations it needs. Called once after [`Domain::begin`] and
    /// once after every [`Rollout::step`].
    fn fine_state(
        &mut self,
        contexts: &ContextSet,
        landmark: usize,
        element: usize,
    ) -> Result<usize, crate::context::ContextError>;
}

/// A domain the generic pipeline trains capabilities in: instances, rollouts, predicates and
/// the structure of its actions. See the [module docs](self) for the contract.
pub trait Domain: Sync {
    /// One world (map, obstacles, whatever a rollout runs in).
    type Instance: Send + Sync;
    /// A start of a local rollout inside an instance.
    type Start: Copy + Send + Sync;
    /// A displacement from a rollout's start.
    type Displacement: Copy;
    /// A rollout in progress; may borrow the domain and the instance.
    type Rollout<'a>: Rollout<Displacement = Self::Displacement>
    where
        Self: 'a;
    /// Why an instance or its starts could not be made.
    type Error: std::error::Error + Send + Sync + 'static;

    /// Number of actions (indices `0..ACTIONS`); the contexts' group must act on as many.
    const ACTIONS: usize;
    /// The bag of goals: its predicates' names by index (written into the library); the
    /// contexts' group must act on as many predicates.
    const PREDICATE_NAMES: &'static [&'static str];

    /// The budgets and rules of the pipeline (from the domain's spec).
    fn params(&self) -> TrainParams;

    /// The dimension of an observation (the contexts' must match).
    fn observation_dim(&self) -> usize;

    /// Instance `index` of `population`, from the domain's seed and streams.
    fn instance(&self, population: Population, index: usize)
    -> Result<Self::Instance, Self::Error>;

    /// About `count` candidate starts in `instance`, each with the observation there, from the
    /// instance's own stream (deterministic for the instance, whatever the thread count). Fewer
    /// when the instance is cramped.
    fn sample_starts(
        &self,
        instance: &Self::Instance,
        count: usize,
    ) -> Result<Vec<Sampled<Self::Start>>, Self::Error>;

    /// A rollout from `start` in `instance`, its hidden noise seeded by `noise_seed`.
    fn begin<'a>(
        &'a self,
        instance: &'a Self::Instance,
        start: &Self::Start,
        noise_seed: u64,
    ) -> Self::Rollout<'a>;

    /// Size of the fine state space of `landmark` ([`Rollout::fine_state`] answers in
    /// `0..fine_states`); by default its fine units.
    fn fine_states(&self, contexts: &ContextSet, landmark: usize) -> usize {
        contexts.fine_units(landmark)
    }

    /// The outcome for the world predicates `predicates` (all must hold: a conjunction) after
    /// `steps` steps with `displacement` so far, `collided` on the last step.
    fn judge(
        &self,
        predicates: &[usize],
        displacement: Self::Displacement,
        collided: bool,
        steps: usize,
    ) -> Outcome;

    /// The progress a step from displacement `before` to `after` made towards the world
    /// predicates `predicates` (e.g. along their direction, in units of the displacement they
    /// ask for); none by default. The pipeline pays it through [`Domain::reward`].
    fn progress(
        &self,
        predicates: &[usize],
        before: Self::Displacement,
        after: Self::Displacement,
    ) -> f32 {
        let _ = (predicates, before, after);
        0.0
    }

    /// The constants of the reward shape ([`Reward`]); the default ones unless overridden.
    fn reward(&self) -> Reward {
        Reward::default()
    }

    /// The prior value of canonical `action` for canonical `predicate` in a state no rollout
    /// visited (e.g. `cos(heading - direction)`, wait 0): learned values of untried actions
    /// are replaced by it there, so the greedy policy heads along the predicate.
    fn action_prior(&self, predicate: usize, action: usize) -> f32;

    /// The straight-line action of `predicate`: the baseline feasibility is measured against.
    /// By default the action of highest [`Domain::action_prior`] (ties to the lowest).
    fn straight_action(&self, predicate: usize) -> usize {
        (0..Self::ACTIONS).fold(0, |best, a| {
            if self.action_prior(predicate, a) > self.action_prior(predicate, best) {
                a
            } else {
                best
            }
        })
    }

    /// The predicate pairs that may hold together (candidate 1-simplices), in the order their
    /// joint rollouts are run, e.g. each direction with its counter-clockwise neighbour.
    fn predicate_pairs(&self) -> Vec<[usize; 2]>;

    /// The canonical actions a joint rollout of the canonical predicates `set` (two or more)
    /// may take, `allowed[a]` for `a in 0..ACTIONS` (as the complex agent restricts a simplex's
    /// blend); all of them by default.
    fn conjunction_actions(&self, set: &[usize]) -> Vec<bool> {
        let _ = set;
        vec![true; Self::ACTIONS]
    }

    /// What the library's provenance records about the domain (its spec); the pipeline adds
    /// the reward's constants and the counts of instances and starts.
    fn provenance(&self) -> serde_json::Value;
}
