//! Tabular policies over the fine states of one context, and the learners that produce them from
//! experience (section 4: "value function learning over the reduced state space defined by chi").
//!
//! The domain supplies a [`LocalTask`]: an environment that starts rollouts inside a context and
//! says when the capability's predicate became true. A [`PolicyLearner`] turns it into a
//! [`TabularPolicy`]; nothing here knows what the states or actions mean.
//!
//! ```
//! use rand::RngCore;
//! use rand_chacha::ChaCha8Rng;
//! use rand::SeedableRng;
//! use templar::policy::{LocalTask, PolicyLearner, QLearning, Step};
//!
//! /// A corridor of 5 cells, start at 0, goal at 4; action 1 moves right, 0 moves left.
//! struct Corridor(usize);
//! impl LocalTask for Corridor {
//!     fn states(&self) -> usize { 5 }
//!     fn actions(&self) -> usize { 2 }
//!     fn reset(&mut self, _rng: &mut dyn RngCore) -> Option<usize> { self.0 = 0; Some(0) }
//!     fn step(&mut self, action: usize, _rng: &mut dyn RngCore) -> Step {
//!         self.0 = if action == 1 { self.0 + 1 } else { self.0.saturating_sub(1) };
//!         let success = self.0 == 4;
//!         Step { state: self.0, reward: if success { 1.0 } else { -0.01 }, done: success, success }
//!     }
//! }
//! let mut rng = ChaCha8Rng::seed_from_u64(1);
//! let learned = QLearning::default().learn(&mut Corridor(0), &mut rng).unwrap();
//! assert!((0..4).all(|s| learned.policy.greedy(s) == 1));
//! ```

use rand::{Rng, RngCore};
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::robustness::Robustness;

/// A state-action value table; the policy is greedy in it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "RawPolicy", into = "RawPolicy")]
pub struct TabularPolicy {
    states: usize,
    actions: usize,
    q: Vec<f32>,
}

/// The serialised form, checked on the way in so that a loaded policy always has a full table.
#[derive(Serialize, Deserialize)]
struct RawPolicy {
    states: usize,
    actions: usize,
    q: Vec<f32>,
}

impl TryFrom<RawPolicy> for TabularPolicy {
    type Error = PolicyError;
    fn try_from(raw: RawPolicy) -> Result<Self, PolicyError> {
        TabularPolicy::from_table(raw.states, raw.actions, raw.q)
    }
}

impl From<TabularPolicy> for RawPolicy {
    fn from(p: TabularPolicy) -> Self {
        RawPolicy {
            states: p.states,
            actions: p.actions,
            q: p.q,
        }
    }
}

/// Invalid tables and learner parameters.
#[derive(Debug, Error, PartialEq)]
pub enum PolicyError {
    /// A policy needs at least one state.
    #[error("a policy needs at least one state (got 0)")]
    NoStates,
    /// A policy needs at least one action.
    #[error("a policy needs at least one action (got 0)")]
    NoActions,
    /// `q` must hold `states * actions` values.
    #[error("q table has {found} values, expected states x actions = {expected}")]
    TableSize {
        /// Values given.
        found: usize,
        /// `states * actions`.
        expected: usize,
    },
    /// A value in the table is NaN or infinite.
    #[error("q table value at index {0} is not finite")]
    NotFinite(usize),
}

impl TabularPolicy {
    /// A table of `states x actions` values all equal to `initial` (optimistic if high).
    pub fn new(states: usize, actions: usize, initial: f32) -> Result<Self, PolicyError> {
        Self::from_table(
            states,
            actions,
            vec![initial; states.saturating_mul(actions)],
        )
    }

    /// A policy from a row-major table (`q[s * actions + a]`).
    pub fn from_table(states: usize, actions: usize, q: Vec<f32>) -> Result<Self, PolicyError> {
        if states == 0 {
            return Err(PolicyError::NoStates);
        }
        if actions == 0 {
            return Err(PolicyError::NoActions);
        }
        let expected = states.checked_mul(actions).ok_or(PolicyError::TableSize {
            found: q.len(),
            expected: usize::MAX,
        })?;
        if q.len() != expected {
            return Err(PolicyError::TableSize {
                found: q.len(),
                expected,
            });
        }
        if let Some(i) = q.iter().position(|v| !v.is_finite()) {
            return Err(PolicyError::NotFinite(i));
        }
        Ok(Self { states, actions, q })
    }

    /// Number of fine states.
    pub fn states(&self) -> usize {
        self.states
    }

    /// Number of actions.
    pub fn actions(&self) -> usize {
        self.actions
    }

    /// The whole row-major table.
    pub fn table(&self) -> &[f32] {
        &self.q
    }

    /// The value of action `a` in state `s`. Panics if out of range (a caller bug: the domain
    /// owns both index spaces).
    pub fn q(&self, s: usize, a: usize) -> f32 {
        assert!(a < self.actions, "action {a} >= {}", self.actions);
        self.values(s)[a]
    }

    /// The action values of state `s`. Panics if `s >= states`.
    pub fn values(&self, s: usize) -> &[f32] {
        assert!(s < self.states, "state {s} >= {}", self.states);
        &self.q[s * self.actions..(s + 1) * self.actions]
    }

    /// The action values of state `s`, or `None` if out of range.
    pub fn get(&self, s: usize) -> Option<&[f32]> {
        (s < self.states).then(|| &self.q[s * self.actions..(s + 1) * self.actions])
    }

    /// The best action in `s`; ties go to the lowest index so that execution is deterministic.
    /// Panics if `s >= states`.
    pub fn greedy(&self, s: usize) -> usize {
        argmax_lowest(self.values(s))
    }

    fn values_mut(&mut self, s: usize) -> &mut [f32] {
        &mut self.q[s * self.actions..(s + 1) * self.actions]
    }
}

fn argmax_lowest(values: &[f32]) -> usize {
    let mut best = 0;
    for (i, &v) in values.iter().enumerate().skip(1) {
        if v > values[best] {
            best = i;
        }
    }
    best
}

/// An argmax with random tie-breaking: during learning, always taking the lowest of equal
/// (e.g. still optimistic) actions would bias exploration toward low indices.
fn argmax_random(values: &[f32], rng: &mut dyn RngCore) -> usize {
    let best = values.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    let ties = values.iter().filter(|&&v| v == best).count();
    let mut pick = if ties > 1 {
        rng.random_range(0..ties)
    } else {
        0
    };
    for (i, &v) in values.iter().enumerate() {
        if v == best {
            if pick == 0 {
                return i;
            }
            pick -= 1;
        }
    }
    0
}

/// The outcome of one action in a [`LocalTask`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Step {
    /// The fine state reached.
    pub state: usize,
    /// The reward of the transition.
    pub reward: f32,
    /// The rollout is over (the predicate became true, or it can no longer become true).
    pub done: bool,
    /// The capability's predicate became true.
    pub success: bool,
}

/// An environment for learning one capability, supplied by the domain: rollouts start inside
/// one context and are judged by one predicate.
pub trait LocalTask {
    /// Number of fine states (indices `0..states()`).
    fn states(&self) -> usize;
    /// Number of actions (indices `0..actions()`).
    fn actions(&self) -> usize;
    /// Starts a rollout inside the context; `None` if no start could be found.
    fn reset(&mut self, rng: &mut dyn RngCore) -> Option<usize>;
    /// Executes `action` from the current state.
    fn step(&mut self, action: usize, rng: &mut dyn RngCore) -> Step;
}

/// What learning produced, and how it went.
#[derive(Clone, Debug, PartialEq)]
pub struct Learned {
    /// The learned greedy policy.
    pub policy: TabularPolicy,
    /// Statistics of the training rollouts.
    pub stats: TrainingStats,
}

/// Statistics of the training rollouts of one capability, kept in the library for the report.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct TrainingStats {
    /// Rollouts run.
    pub episodes: u64,
    /// Rollouts in which the predicate became true.
    pub successes: u64,
    /// Actions taken in all rollouts.
    pub steps: u64,
    /// Resets that found no start (those rollouts were skipped).
    pub failed_resets: u64,
    /// Success counts over the last quarter of the rollouts, where exploration is lowest: a
    /// rough view of the learned policy's quality before a proper evaluation.
    pub late: Robustness,
}

/// Errors of learning: bad parameters, or a task that breaks its own contract.
#[derive(Debug, Error, PartialEq)]
pub enum LearnError {
    /// `episodes` must be at least 1.
    #[error("episodes must be >= 1 (got 0)")]
    Episodes,
    /// `max_steps` must be at least 1.
    #[error("max_steps must be >= 1 (got 0)")]
    MaxSteps,
    /// `alpha` must lie in (0, 1].
    #[error("alpha must lie in (0, 1] (got {0})")]
    Alpha(f32),
    /// `gamma` must lie in [0, 1].
    #[error("gamma must lie in [0, 1] (got {0})")]
    Gamma(f32),
    /// `epsilon_start` must lie in [0, 1].
    #[error("epsilon_start must lie in [0, 1] (got {0})")]
    EpsilonStart(f32),
    /// `epsilon_end` must lie in [0, 1].
    #[error("epsilon_end must lie in [0, 1] (got {0})")]
    EpsilonEnd(f32),
    /// `initial_q` must be finite.
    #[error("initial_q must be finite (got {0})")]
    InitialQ(f32),
    /// The task reported no states or no actions.
    #[error(transparent)]
    Table(#[from] PolicyError),
    /// The task returned a state outside `0..states()`.
    #[error("the task returned state {state}, but has only {states} states")]
    StateOutOfRange {
        /// The state returned.
        state: usize,
        /// `task.states()`.
        states: usize,
    },
    /// The task returned a NaN or infinite reward.
    #[error("the task returned a non-finite reward {0}")]
    Reward(f32),
    /// No reset found a start: nothing could be learned.
    #[error("no rollout could be started in {0} attempts")]
    NoStart(u64),
    /// `sweeps` must be at least 1.
    #[error("sweeps must be >= 1 (got 0)")]
    Sweeps,
    /// `replan_every` must be at least 1.
    #[error("replan_every must be >= 1 (got 0)")]
    ReplanEvery,
    /// `settled_sweeps` must be at least 1.
    #[error("settled_sweeps must be >= 1 (got 0)")]
    SettledSweeps,
    /// `tolerance` must be finite and >= 0.
    #[error("tolerance must be finite and >= 0 (got {0})")]
    Tolerance(f32),
}

/// Learns a policy for a [`LocalTask`]. Object-safe, so a domain can hold a `Box<dyn
/// PolicyLearner>` chosen from its configuration.
pub trait PolicyLearner {
    /// Learns from rollouts of `task`, drawing every random choice from `rng`.
    fn learn(&self, task: &mut dyn LocalTask, rng: &mut dyn RngCore)
    -> Result<Learned, LearnError>;
}

/// Tabular epsilon-greedy Q-learning (Sutton & Barto 2018, section 6.5) with a linearly decaying
/// exploration rate and optimistic initial values.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct QLearning {
    /// Training rollouts.
    pub episodes: u64,
    /// Step cap of one rollout (a truncated rollout bootstraps: it is not a terminal state).
    pub max_steps: u64,
    /// Learning rate in (0, 1].
    pub alpha: f32,
    /// Discount in [0, 1].
    pub gamma: f32,
    /// Exploration rate of the first rollout.
    pub epsilon_start: f32,
    /// Exploration rate of the last rollout (linear decay in between).
    pub epsilon_end: f32,
    /// Initial value of every entry; above the best achievable return it drives systematic
    /// exploration of untried actions.
    pub initial_q: f32,
}

impl Default for QLearning {
    fn default() -> Self {
        Self {
            episodes: 500,
            max_steps: 100,
            alpha: 0.2,
            gamma: 0.95,
            epsilon_start: 0.5,
            epsilon_end: 0.02,
            initial_q: 1.0,
        }
    }
}

impl QLearning {
    /// Sets `episodes`.
    pub fn episodes(mut self, episodes: u64) -> Self {
        self.episodes = episodes;
        self
    }
    /// Sets `max_steps`.
    pub fn max_steps(mut self, max_steps: u64) -> Self {
        self.max_steps = max_steps;
        self
    }
    /// Sets `alpha`.
    pub fn alpha(mut self, alpha: f32) -> Self {
        self.alpha = alpha;
        self
    }
    /// Sets `gamma`.
    pub fn gamma(mut self, gamma: f32) -> Self {
        self.gamma = gamma;
        self
    }
    /// Sets the exploration schedule.
    pub fn epsilon(mut self, start: f32, end: f32) -> Self {
        self.epsilon_start = start;
        self.epsilon_end = end;
        self
    }
    /// Sets `initial_q`.
    pub fn initial_q(mut self, initial_q: f32) -> Self {
        self.initial_q = initial_q;
        self
    }

    /// Checks every parameter, one error variant per field.
    pub fn check(&self) -> Result<(), LearnError> {
        if self.episodes == 0 {
            return Err(LearnError::Episodes);
        }
        if self.max_steps == 0 {
            return Err(LearnError::MaxSteps);
        }
        if !(self.alpha > 0.0 && self.alpha <= 1.0) {
            return Err(LearnError::Alpha(self.alpha));
        }
        if !(0.0..=1.0).contains(&self.gamma) {
            return Err(LearnError::Gamma(self.gamma));
        }
        if !(0.0..=1.0).contains(&self.epsilon_start) {
            return Err(LearnError::EpsilonStart(self.epsilon_start));
        }
        if !(0.0..=1.0).contains(&self.epsilon_end) {
            return Err(LearnError::EpsilonEnd(self.epsilon_end));
        }
        if !self.initial_q.is_finite() {
            return Err(LearnError::InitialQ(self.initial_q));
        }
        Ok(())
    }

    fn epsilon_at(&self, episode: u64) -> f32 {
        if self.episodes <= 1 {
            return self.epsilon_end;
        }
        let t = episode as f32 / (self.episodes - 1) as f32;
        self.epsilon_start + (self.epsilon_end - self.epsilon_start) * t
    }
}

fn checked_state(state: usize, states: usize) -> Result<usize, LearnError> {
    if state < states {
        Ok(state)
    } else {
        Err(LearnError::StateOutOfRange { state, states })
    }
}

impl PolicyLearner for QLearning {
    fn learn(
        &self,
        task: &mut dyn LocalTask,
        rng: &mut dyn RngCore,
    ) -> Result<Learned, LearnError> {
        self.check()?;
        let mut policy = TabularPolicy::new(task.states(), task.actions(), self.initial_q)?;
        let mut update = QUpdate {
            alpha: self.alpha,
            gamma: self.gamma,
        };
        let stats = experience(self, task, rng, &mut policy, &mut update)?;
        Ok(Learned { policy, stats })
    }
}

/// What a learner does with the experience [`experience`] gathers.
trait Experience {
    /// One transition `state --action--> step.state`.
    fn transition(&mut self, policy: &mut TabularPolicy, state: usize, action: usize, step: &Step);
    /// After rollout `episode` (0-based) ended.
    fn episode_end(&mut self, _policy: &mut TabularPolicy, _episode: u64) {}
}

/// The one-step Q-learning update (Sutton & Barto 2018, eq. 6.8).
struct QUpdate {
    alpha: f32,
    gamma: f32,
}

impl Experience for QUpdate {
    fn transition(&mut self, policy: &mut TabularPolicy, state: usize, action: usize, step: &Step) {
        let target = if step.done {
            step.reward
        } else {
            let best = policy
                .values(step.state)
                .iter()
                .copied()
                .fold(f32::NEG_INFINITY, f32::max);
            step.reward + self.gamma * best
        };
        let entry = &mut policy.values_mut(state)[action];
        *entry += self.alpha * (target - *entry);
    }
}

/// The epsilon-greedy rollouts both learners learn from: `schedule.episodes` rollouts of at most
/// `schedule.max_steps` steps, a uniformly random action with the decaying probability
/// `epsilon_at(episode)` and otherwise the greedy one of `policy` (ties at random), every
/// transition handed to `learner`.
fn experience(
    schedule: &QLearning,
    task: &mut dyn LocalTask,
    rng: &mut dyn RngCore,
    policy: &mut TabularPolicy,
    learner: &mut dyn Experience,
) -> Result<TrainingStats, LearnError> {
    let (states, actions) = (task.states(), task.actions());
    let mut stats = TrainingStats::default();
    let late_from = schedule.episodes - schedule.episodes.div_ceil(4);
    for episode in 0..schedule.episodes {
        let Some(start) = task.reset(rng) else {
            stats.failed_resets += 1;
            continue;
        };
        let mut state = checked_state(start, states)?;
        let epsilon = schedule.epsilon_at(episode);
        let mut success = false;
        for _ in 0..schedule.max_steps {
            let action = if rng.random::<f32>() < epsilon {
                rng.random_range(0..actions)
            } else {
                argmax_random(policy.values(state), rng)
            };
            let step = task.step(action, rng);
            if !step.reward.is_finite() {
                return Err(LearnError::Reward(step.reward));
            }
            let next = checked_state(step.state, states)?;
            stats.steps += 1;
            learner.transition(policy, state, action, &step);
            state = next;
            if step.done {
                success = step.success;
                break;
            }
        }
        stats.episodes += 1;
        if success {
            stats.successes += 1;
        }
        if episode >= late_from {
            stats.late.record(success);
        }
        learner.episode_end(policy, episode);
    }
    if stats.episodes == 0 {
        return Err(LearnError::NoStart(stats.failed_resets));
    }
    Ok(stats)
}

/// Runs up to `trials` rollouts of `choose` (state, rng -> action) in `task` and counts how
/// often the predicate became true within `max_steps`. Rollouts whose reset finds no start are
/// not counted as trials. Used for robustness (eq. 4) and for comparing a learned policy with
/// baselines in the same starts (same `rng` seed).
pub fn evaluate(
    task: &mut dyn LocalTask,
    choose: &mut dyn FnMut(usize, &mut dyn RngCore) -> usize,
    trials: u64,
    max_steps: u64,
    rng: &mut dyn RngCore,
) -> Result<Robustness, LearnError> {
    let states = task.states();
    let mut robustness = Robustness::default();
    for _ in 0..trials {
        let Some(start) = task.reset(rng) else {
            continue;
        };
        let mut state = checked_state(start, states)?;
        let mut success = false;
        for _ in 0..max_steps {
            let step = task.step(choose(state, rng), rng);
            state = checked_state(step.state, states)?;
            if step.done {
                success = step.success;
                break;
            }
        }
        robustness.record(success);
    }
    Ok(robustness)
}

/// [`evaluate`] with the greedy action of `policy`.
pub fn evaluate_greedy(
    policy: &TabularPolicy,
    task: &mut dyn LocalTask,
    trials: u64,
    max_steps: u64,
    rng: &mut dyn RngCore,
) -> Result<Robustness, LearnError> {
    evaluate(task, &mut |s, _| policy.greedy(s), trials, max_steps, rng)
}

/// Model-based learning: epsilon-greedy rollouts estimate an empirical model (counts of
/// `(s, a) -> s'`, mean rewards, how often the transition ended the rollout), and value
/// iteration on that model gives the Q table ("value function learning", section 4). Untried
/// pairs are valued `initial_q` (R-max style optimism), which drives exploration. Far fewer
/// rollouts than [`QLearning`] for the same policy quality, at the cost of `states x actions`
/// transition lists in memory.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ModelBased {
    /// Step cap of one rollout.
    pub max_steps: u64,
    /// Everything else.
    pub params: ModelBasedParams,
}

impl Default for ModelBased {
    fn default() -> Self {
        Self {
            max_steps: 100,
            params: ModelBasedParams::default(),
        }
    }
}

impl ModelBased {
    /// Checks every parameter, one error variant per field.
    pub fn check(&self) -> Result<(), LearnError> {
        self.schedule().check()?;
        if self.params.sweeps == 0 {
            return Err(LearnError::Sweeps);
        }
        if self.params.replan_every == 0 {
            return Err(LearnError::ReplanEvery);
        }
        if self.params.settled_sweeps == 0 {
            return Err(LearnError::SettledSweeps);
        }
        let tolerance = self.params.tolerance;
        if !(tolerance.is_finite() && tolerance >= 0.0) {
            return Err(LearnError::Tolerance(tolerance));
        }
        Ok(())
    }

    /// The epsilon-greedy schedule of the experience rollouts (no learning rate: the model is
    /// solved, not updated).
    fn schedule(&self) -> QLearning {
        let p = &self.params;
        QLearning {
            episodes: p.episodes,
            max_steps: self.max_steps,
            alpha: 1.0,
            gamma: p.gamma,
            epsilon_start: p.epsilon_start,
            epsilon_end: p.epsilon_end,
            initial_q: p.initial_q,
        }
    }
}

/// The configuration of a [`ModelBased`] learner whose step cap is the domain's step budget
/// (set where the budget is known: [`ModelBasedParams::check`]). Config files write it as
/// `training.model_based`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ModelBasedParams {
    /// Experience rollouts per capability.
    pub episodes: u64,
    /// Discount in [0, 1].
    pub gamma: f32,
    /// Exploration rate of the first rollout (linear decay to `epsilon_end`).
    pub epsilon_start: f32,
    /// Exploration rate of the last rollout.
    pub epsilon_end: f32,
    /// Value of untried state-action pairs (optimism that drives exploration).
    pub initial_q: f32,
    /// Value-iteration sweeps per replanning (>= 1). A replanning starts from the previous
    /// one's values, so it only has to carry the last rollouts' news.
    pub sweeps: u32,
    /// Replan after this many rollouts (>= 1).
    pub replan_every: u64,
    /// Solve the model once more after the last rollout with the untried pairs settled (worth
    /// the worst tried pair of their state) instead of optimistic, so that the optimism that
    /// drove exploration does not leak into the executed values. Written only when off, so
    /// that files written before the field existed re-serialise (and checksum) unchanged.
    #[serde(skip_serializing_if = "is_on")]
    pub settled_solve: bool,
    /// Sweeps of the settled solve (>= 1), which starts from scratch. Written only when not
    /// [`SETTLED_SWEEPS`], the value before the field existed.
    #[serde(skip_serializing_if = "is_settled_sweeps")]
    pub settled_sweeps: u32,
    /// A solve stops after the first sweep that moves no state's value by this much or more
    /// (finite, >= 0). Written only when not [`TOLERANCE`], the value before the field existed.
    #[serde(skip_serializing_if = "is_tolerance")]
    pub tolerance: f32,
}

/// The default [`ModelBasedParams::settled_sweeps`].
pub const SETTLED_SWEEPS: u32 = 200;

/// The default [`ModelBasedParams::tolerance`].
pub const TOLERANCE: f32 = 1e-5;

fn is_on(flag: &bool) -> bool {
    *flag
}

fn is_settled_sweeps(sweeps: &u32) -> bool {
    *sweeps == SETTLED_SWEEPS
}

fn is_tolerance(tolerance: &f32) -> bool {
    tolerance.to_bits() == TOLERANCE.to_bits()
}

impl Default for ModelBasedParams {
    fn default() -> Self {
        Self {
            episodes: 200,
            gamma: 0.95,
            epsilon_start: 0.3,
            epsilon_end: 0.0,
            initial_q: 1.0,
            sweeps: 50,
            replan_every: 5,
            settled_solve: true,
            settled_sweeps: SETTLED_SWEEPS,
            tolerance: TOLERANCE,
        }
    }
}

impl ModelBasedParams {
    /// Sets `episodes`.
    pub fn episodes(mut self, episodes: u64) -> Self {
        self.episodes = episodes;
        self
    }

    /// Sets the exploration schedule.
    pub fn epsilon(mut self, start: f32, end: f32) -> Self {
        self.epsilon_start = start;
        self.epsilon_end = end;
        self
    }

    /// Sets `sweeps`, the sweeps per replanning.
    pub fn sweeps(mut self, sweeps: u32) -> Self {
        self.sweeps = sweeps;
        self
    }

    /// The learner with rollouts capped at `max_steps`, every parameter checked.
    pub fn check(&self, max_steps: u64) -> Result<ModelBased, LearnError> {
        let learner = ModelBased {
            max_steps,
            params: *self,
        };
        learner.check()?;
        Ok(learner)
    }
}

/// The empirical model of [`ModelBased`].
struct EmpiricalModel {
    actions: usize,
    /// Per (s, a): visits, reward sum, terminal transitions, and counts per next state.
    visits: Vec<u32>,
    reward_sum: Vec<f32>,
    terminal: Vec<u32>,
    next: Vec<Vec<(usize, u32)>>,
    /// The states with at least one recorded transition, ascending. Only these are swept: an
    /// unvisited state's row is `initial` throughout, so its value never changes.
    visited: Vec<usize>,
}

impl EmpiricalModel {
    fn new(states: usize, actions: usize) -> Self {
        let n = states * actions;
        Self {
            actions,
            visits: vec![0; n],
            reward_sum: vec![0.0; n],
            terminal: vec![0; n],
            next: vec![Vec::new(); n],
            visited: Vec::new(),
        }
    }

    fn record(&mut self, s: usize, a: usize, step: &Step) {
        if let Err(at) = self.visited.binary_search(&s) {
            self.visited.insert(at, s);
        }
        let i = s * self.actions + a;
        self.visits[i] += 1;
        self.reward_sum[i] += step.reward;
        if step.done {
            self.terminal[i] += 1;
        } else if let Some(slot) = self.next[i].iter_mut().find(|(t, _)| *t == step.state) {
            slot.1 += 1;
        } else {
            self.next[i].push((step.state, 1));
        }
    }

    /// Gauss-Seidel value iteration in place on `q`, over the visited states in ascending
    /// order (the rows of the others stay as `q` has them). `untried` says what the pairs
    /// without experience are worth.
    fn solve(&self, q: &mut TabularPolicy, gamma: f32, untried: Untried, stop: Stop) {
        let model = CompiledModel::new(self, gamma, untried);
        // One value per visited state in sweep order, then the value of every state never
        // acted in, which no sweep changes.
        let visited = self.visited.len();
        let mut value = Vec::with_capacity(visited + 1);
        match untried {
            Untried::Optimistic(_) => value.extend(self.visited.iter().map(|&s| {
                q.values(s)
                    .iter()
                    .copied()
                    .fold(f32::NEG_INFINITY, f32::max)
            })),
            Untried::Settled => value.resize(visited, SETTLED_UNKNOWN),
        }
        value.push(untried.unknown());
        if stop.sweeps > 0 {
            // The values no sweep changes, written once.
            for &(i, v) in &model.fixed {
                q.q[i] = v;
            }
            if let Untried::Optimistic(initial) = untried {
                for &i in &model.untried {
                    q.q[i] = initial;
                }
            }
        }
        let table = &mut q.q[..];
        for _ in 0..stop.sweeps {
            let mut change = 0.0f32;
            for (k, state) in model.states.iter().enumerate() {
                // The values are finite, so these comparisons are `f32::max` and `f32::min`,
                // and taking the fixed values first can only change the sign of a zero `best`,
                // which no value computed from it depends on.
                let (mut best, mut worst) = (state.best, state.worst);
                for pair in &model.pairs[state.pairs.clone()] {
                    let expected: f32 = model.next[pair.next.clone()]
                        .iter()
                        .map(|&(t, c)| c * value[t as usize])
                        .sum();
                    let v = (pair.reward_sum + gamma * expected) / pair.visits;
                    table[pair.index] = v;
                    if v > best {
                        best = v;
                    }
                    if v < worst {
                        worst = v;
                    }
                }
                if let Untried::Settled = untried {
                    for &i in &model.untried[state.untried.clone()] {
                        table[i] = worst;
                    }
                }
                change = change.max((best - value[k]).abs());
                value[k] = best;
            }
            if change < stop.tolerance {
                break;
            }
        }
    }
}

/// The model compiled once per solve: every sweep reads the counts, already as f32, from one
/// array in sweep order instead of a vector per pair, and the next states as positions in the
/// sweep (the same products and sums in the same order, so the same bits). The pairs whose
/// value no sweep changes are set aside: those without experience and those whose every
/// transition ended the rollout or led to a state never acted in.
struct CompiledModel {
    /// Per visited state, in sweep order.
    states: Vec<CompiledState>,
    /// The tried pairs whose value the sweeps change.
    pairs: Vec<SweptPair>,
    /// (position of the next state among the visited ones, or the number of visited states
    /// for a state never acted in; count).
    next: Vec<(u32, f32)>,
    /// The table index and value of every tried pair no sweep changes.
    fixed: Vec<(usize, f32)>,
    /// The table indices of the pairs without experience.
    untried: Vec<usize>,
}

/// A visited state of a solve: its slices of the swept pairs and the untried ones, and the
/// largest and smallest value among its pairs no sweep changes (the untried ones only while
/// optimistic; infinite if none).
struct CompiledState {
    pairs: std::ops::Range<usize>,
    untried: std::ops::Range<usize>,
    best: f32,
    worst: f32,
}

/// A tried (state, action) pair whose value the sweeps change: where its value goes, its slice
/// of the compiled next states, its reward sum and its visits.
struct SweptPair {
    index: usize,
    next: std::ops::Range<usize>,
    reward_sum: f32,
    visits: f32,
}

impl CompiledModel {
    fn new(model: &EmpiricalModel, gamma: f32, untried: Untried) -> Self {
        let visited = model.visited.len();
        // Positions fit in u32: every visited state holds one of the recorded transitions,
        // far fewer than 2^32 (each costs a `next` entry in memory).
        let unknown = visited as u32;
        let mut position = vec![unknown; model.visits.len() / model.actions.max(1)];
        for (k, &s) in model.visited.iter().enumerate() {
            position[s] = k as u32;
        }
        let mut compiled = Self {
            states: Vec::with_capacity(visited),
            pairs: Vec::new(),
            next: Vec::new(),
            fixed: Vec::new(),
            untried: Vec::new(),
        };
        for &s in &model.visited {
            let (pairs, untried_start) = (compiled.pairs.len(), compiled.untried.len());
            let (mut best, mut worst) = (f32::NEG_INFINITY, f32::INFINITY);
            for a in 0..model.actions {
                let i = s * model.actions + a;
                let n = model.visits[i];
                if n == 0 {
                    compiled.untried.push(i);
                    continue;
                }
                let next = &model.next[i];
                if next.iter().all(|&(t, _)| position[t] == unknown) {
                    // What every sweep would compute, the same operations in the same order.
                    let expected: f32 = next
                        .iter()
                        .map(|&(_, c)| c as f32 * untried.unknown())
                        .sum();
                    let v = (model.reward_sum[i] + gamma * expected) / n as f32;
                    compiled.fixed.push((i, v));
                    best = best.max(v);
                    worst = worst.min(v);
                    continue;
                }
                let start = compiled.next.len();
                compiled
                    .next
                    .extend(next.iter().map(|&(t, c)| (position[t], c as f32)));
                compiled.pairs.push(SweptPair {
                    index: i,
                    next: start..compiled.next.len(),
                    reward_sum: model.reward_sum[i],
                    visits: n as f32,
                });
            }
            let untried_pairs = untried_start..compiled.untried.len();
            if let Untried::Optimistic(initial) = untried
                && !untried_pairs.is_empty()
            {
                best = best.max(initial);
            }
            compiled.states.push(CompiledState {
                pairs: pairs..compiled.pairs.len(),
                untried: untried_pairs,
                best,
                worst,
            });
        }
        compiled
    }
}

/// When a solve stops: after `sweeps` sweeps, or after the first sweep whose largest change of
/// a state's value is below `tolerance`.
#[derive(Clone, Copy, Debug)]
struct Stop {
    sweeps: u32,
    tolerance: f32,
}

/// What value iteration makes of the pairs without experience.
#[derive(Clone, Copy, Debug)]
enum Untried {
    /// Worth the given value, like every state never acted in (R-max style optimism, which
    /// drives exploration).
    Optimistic(f32),
    /// Worth the worst tried pair of their state, so they never raise its value; a state never
    /// acted in is worth [`SETTLED_UNKNOWN`]. The executed policy's values: no optimism leaks
    /// from rarely visited states into the values of the states that lead to them.
    Settled,
}

/// The value of a state never acted in, once learning is over: a rollout that stops there
/// without reward or penalty.
const SETTLED_UNKNOWN: f32 = 0.0;

impl Untried {
    fn unknown(self) -> f32 {
        match self {
            Untried::Optimistic(initial) => initial,
            Untried::Settled => SETTLED_UNKNOWN,
        }
    }
}

impl PolicyLearner for ModelBased {
    fn learn(
        &self,
        task: &mut dyn LocalTask,
        rng: &mut dyn RngCore,
    ) -> Result<Learned, LearnError> {
        self.check()?;
        let schedule = self.schedule();
        let (states, actions) = (task.states(), task.actions());
        let mut policy = TabularPolicy::new(states, actions, self.params.initial_q)?;
        let mut planner = ModelPlanner {
            model: EmpiricalModel::new(states, actions),
            learner: self,
        };
        let stats = experience(&schedule, task, rng, &mut policy, &mut planner)?;
        if self.params.settled_solve {
            planner.solve_settled(&mut policy);
        } else {
            planner.solve(&mut policy);
        }
        Ok(Learned { policy, stats })
    }
}

/// Model-based learning from the shared rollouts: record every transition, and re-solve the
/// empirical model every `replan_every` rollouts so exploitation follows the current model.
struct ModelPlanner<'a> {
    model: EmpiricalModel,
    learner: &'a ModelBased,
}

impl ModelPlanner<'_> {
    fn solve(&self, policy: &mut TabularPolicy) {
        let l = &self.learner.params;
        let stop = Stop {
            sweeps: l.sweeps,
            tolerance: l.tolerance,
        };
        self.model
            .solve(policy, l.gamma, Untried::Optimistic(l.initial_q), stop);
    }

    /// The final solve without optimism ([`Untried::Settled`]), from scratch and with its own
    /// sweeps: values start at [`SETTLED_UNKNOWN`], not at the optimistic ones.
    fn solve_settled(&self, policy: &mut TabularPolicy) {
        let l = &self.learner.params;
        let stop = Stop {
            sweeps: l.settled_sweeps,
            tolerance: l.tolerance,
        };
        self.model.solve(policy, l.gamma, Untried::Settled, stop);
    }
}

impl Experience for ModelPlanner<'_> {
    fn transition(
        &mut self,
        _policy: &mut TabularPolicy,
        state: usize,
        action: usize,
        step: &Step,
    ) {
        self.model.record(state, action, step);
    }

    fn episode_end(&mut self, policy: &mut TabularPolicy, episode: u64) {
        if (episode + 1).is_multiple_of(self.learner.params.replan_every) {
            self.solve(policy);
        }
    }
}

/// The action among those with `allowed[a]` (all of them if none is) maximising
/// `sum_i weight_i * Q~_i(state, a)`, where `Q~_i` is member `i`'s action values at `state`
/// normalised to [0, 1] (a constant row counts 0.5), so that no member dominates by scale; ties
/// to the lowest action. This is how the members of a simplex are executed jointly, in training
/// and by the agents. `allowed.len()` is the number of actions; `None` when it is 0.
pub fn blend_among(
    members: &[(&TabularPolicy, f32)],
    state: usize,
    allowed: &[bool],
) -> Option<usize> {
    let mut total = vec![0.0f32; allowed.len()];
    for &(policy, weight) in members {
        let Some(values) = policy.get(state) else {
            continue;
        };
        debug_assert_eq!(values.len(), allowed.len(), "a member over other actions");
        let lo = values.iter().copied().fold(f32::INFINITY, f32::min);
        let hi = values.iter().copied().fold(f32::NEG_INFINITY, f32::max);
        let span = hi - lo;
        for (t, &v) in total.iter_mut().zip(values) {
            *t += weight * if span > 0.0 { (v - lo) / span } else { 0.5 };
        }
    }
    let any = allowed.iter().any(|&a| a);
    let mut best: Option<usize> = None;
    for (a, &ok) in allowed.iter().enumerate() {
        if any && !ok {
            continue;
        }
        if best.is_none_or(|b| total[a] > total[b]) {
            best = Some(a);
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn greedy_breaks_ties_toward_the_lowest_index() {
        let p = TabularPolicy::from_table(2, 3, vec![1.0, 2.0, 2.0, 0.5, 0.5, 0.5]).unwrap();
        assert_eq!(p.greedy(0), 1);
        assert_eq!(p.greedy(1), 0);
        assert_eq!(p.q(0, 2), 2.0);
        assert_eq!(p.values(1), &[0.5, 0.5, 0.5]);
        assert_eq!(p.get(2), None);
    }

    #[test]
    fn invalid_tables_are_rejected_by_variant() {
        assert_eq!(
            TabularPolicy::from_table(0, 2, vec![]),
            Err(PolicyError::NoStates)
        );
        assert_eq!(
            TabularPolicy::from_table(2, 0, vec![]),
            Err(PolicyError::NoActions)
        );
        assert_eq!(
            TabularPolicy::from_table(2, 2, vec![0.0; 3]),
            Err(PolicyError::TableSize {
                found: 3,
                expected: 4
            })
        );
        assert_eq!(
            TabularPolicy::from_table(1, 2, vec![0.0, f32::NAN]),
            Err(PolicyError::NotFinite(1))
        );
    }

    #[test]
    fn serde_round_trip_and_rejects_short_table() {
        let p = TabularPolicy::from_table(1, 2, vec![0.25, -1.5]).unwrap();
        let json = serde_json::to_string(&p).unwrap();
        assert_eq!(json, r#"{"states":1,"actions":2,"q":[0.25,-1.5]}"#);
        assert_eq!(serde_json::from_str::<TabularPolicy>(&json).unwrap(), p);
        let bad = r#"{"states":2,"actions":2,"q":[0.0]}"#;
        assert!(serde_json::from_str::<TabularPolicy>(bad).is_err());
    }

    #[test]
    fn learner_parameters_are_checked_by_variant() {
        let q = QLearning::default();
        assert_eq!(q.episodes(0).check(), Err(LearnError::Episodes));
        assert_eq!(q.max_steps(0).check(), Err(LearnError::MaxSteps));
        assert_eq!(q.alpha(0.0).check(), Err(LearnError::Alpha(0.0)));
        assert_eq!(q.gamma(1.5).check(), Err(LearnError::Gamma(1.5)));
        assert_eq!(
            q.epsilon(-0.1, 0.0).check(),
            Err(LearnError::EpsilonStart(-0.1))
        );
        assert_eq!(
            q.epsilon(0.1, 2.0).check(),
            Err(LearnError::EpsilonEnd(2.0))
        );
        assert!(matches!(
            q.initial_q(f32::INFINITY).check(),
            Err(LearnError::InitialQ(_))
        ));
        assert_eq!(q.check(), Ok(()));
    }

    #[test]
    fn epsilon_decays_linearly_from_start_to_end() {
        let q = QLearning::default().episodes(11).epsilon(0.5, 0.0);
        assert!((q.epsilon_at(0) - 0.5).abs() < 1e-6);
        assert!((q.epsilon_at(5) - 0.25).abs() < 1e-6);
        assert!(q.epsilon_at(10).abs() < 1e-6);
    }

    #[test]
    fn the_blend_normalises_members_masks_actions_and_breaks_ties_low() {
        // Member a prefers action 2 by a little on a large scale, member b action 1 strongly.
        let a = TabularPolicy::from_table(1, 3, vec![0.0, 90.0, 100.0]).unwrap();
        let b = TabularPolicy::from_table(1, 3, vec![0.0, 1.0, 0.0]).unwrap();
        let all = [true; 3];
        // Normalised: a = [0, 0.9, 1], b = [0, 1, 0]: action 1 (1.9) beats action 2 (1.0).
        assert_eq!(blend_among(&[(&a, 1.0), (&b, 1.0)], 0, &all), Some(1));
        // Weights count: b at 0.05 no longer outweighs a.
        assert_eq!(blend_among(&[(&a, 1.0), (&b, 0.05)], 0, &all), Some(2));
        // Masked to actions 0 and 2.
        assert_eq!(
            blend_among(&[(&a, 1.0), (&b, 1.0)], 0, &[true, false, true]),
            Some(2)
        );
        // Nothing allowed means everything allowed; a constant row ties to the lowest action.
        let flat = TabularPolicy::from_table(1, 3, vec![0.5; 3]).unwrap();
        assert_eq!(blend_among(&[(&flat, 1.0)], 0, &[false; 3]), Some(0));
        assert_eq!(blend_among(&[(&flat, 1.0)], 0, &[]), None);
    }

    #[test]
    fn the_settled_solve_keeps_untried_optimism_out_of_the_values() {
        // State 0, action 0 leads to state 1 (reward 0); in state 1 only action 0 was tried and
        // it collided (reward -1, terminal); state 2 was reached but never acted in.
        let mut model = EmpiricalModel::new(3, 2);
        let step = |state, reward, done| Step {
            state,
            reward,
            done,
            success: false,
        };
        model.record(0, 0, &step(1, 0.0, false));
        model.record(1, 0, &step(1, -1.0, true));
        model.record(0, 1, &step(2, 0.0, false));
        let mut q = TabularPolicy::new(3, 2, 1.0).unwrap();
        model.solve(&mut q, 0.5, Untried::Optimistic(1.0), stop(50));
        // Optimism: state 1's untried action is worth 1, so reaching it looks good.
        assert_eq!(q.values(1), &[-1.0, 1.0]);
        assert_eq!(q.values(0), &[0.5, 0.5]);
        let mut q = TabularPolicy::new(3, 2, 1.0).unwrap();
        model.solve(&mut q, 0.5, Untried::Settled, stop(200));
        // Settled: state 1 is worth its only tried action, the unknown state 2 is worth 0.
        assert_eq!(q.values(1), &[-1.0, -1.0]);
        assert_eq!(q.values(0), &[-0.5, 0.0]);
        assert_eq!(q.greedy(0), 1);
        // The never-acted-in row is left for the caller's prior.
        assert_eq!(q.values(2), &[1.0, 1.0]);
    }

    /// The sweep before the model was compiled per solve: a vector of counts per pair, every
    /// pair recomputed in every sweep.
    fn per_pair_solve(
        model: &EmpiricalModel,
        q: &mut TabularPolicy,
        gamma: f32,
        untried: Untried,
        stop: Stop,
    ) {
        let mut value = vec![untried.unknown(); q.states];
        if let Untried::Optimistic(_) = untried {
            for &s in &model.visited {
                value[s] = q
                    .values(s)
                    .iter()
                    .copied()
                    .fold(f32::NEG_INFINITY, f32::max);
            }
        }
        for _ in 0..stop.sweeps {
            let mut change = 0.0f32;
            for &s in &model.visited {
                let (mut best, mut worst) = (f32::NEG_INFINITY, f32::INFINITY);
                for a in 0..model.actions {
                    let i = s * model.actions + a;
                    let n = model.visits[i];
                    q.q[i] = if n == 0 {
                        match untried {
                            Untried::Optimistic(initial) => initial,
                            Untried::Settled => continue,
                        }
                    } else {
                        let expected: f32 = model.next[i]
                            .iter()
                            .map(|&(t, c)| c as f32 * value[t])
                            .sum();
                        (model.reward_sum[i] + gamma * expected) / n as f32
                    };
                    best = best.max(q.q[i]);
                    worst = worst.min(q.q[i]);
                }
                if let Untried::Settled = untried {
                    for a in 0..model.actions {
                        if model.visits[s * model.actions + a] == 0 {
                            q.q[s * model.actions + a] = worst;
                        }
                    }
                }
                change = change.max((best - value[s]).abs());
                value[s] = best;
            }
            if change < stop.tolerance {
                break;
            }
        }
    }

    fn stop(sweeps: u32) -> Stop {
        Stop {
            sweeps,
            tolerance: TOLERANCE,
        }
    }

    #[test]
    fn the_compiled_solve_equals_the_per_pair_sweep_bit_for_bit() {
        use rand::SeedableRng;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(12);
        let (states, actions) = (60, 17);
        let bits = |p: &TabularPolicy| p.q.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
        let mut fixed_pairs = 0;
        for _ in 0..40 {
            let mut model = EmpiricalModel::new(states, actions);
            // Some next states are never acted in, so that some pairs' values are fixed.
            let visited: Vec<usize> = (0..12).map(|_| rng.random_range(0..states)).collect();
            for _ in 0..rng.random_range(1..400) {
                let s = visited[rng.random_range(0..visited.len() - 2)];
                let step = Step {
                    state: visited[rng.random_range(0..visited.len())],
                    reward: rng.random_range(-1.0..0.5),
                    done: rng.random_range(0..10) == 0,
                    success: false,
                };
                model.record(s, rng.random_range(0..actions), &step);
            }
            for untried in [Untried::Optimistic(1.0), Untried::Settled] {
                fixed_pairs += CompiledModel::new(&model, 0.95, untried).fixed.len();
            }
            // From the initial table, then again from the first solve's values (the next
            // replanning's start); the tolerance 0 runs every sweep to the cap.
            for (untried, stop) in [
                (Untried::Optimistic(1.0), stop(50)),
                (
                    Untried::Optimistic(1.0),
                    Stop {
                        sweeps: 300,
                        tolerance: 0.0,
                    },
                ),
                (Untried::Settled, stop(200)),
            ] {
                let mut compiled = TabularPolicy::new(states, actions, 1.0).unwrap();
                let mut reference = compiled.clone();
                for _ in 0..2 {
                    model.solve(&mut compiled, 0.95, untried, stop);
                    per_pair_solve(&model, &mut reference, 0.95, untried, stop);
                    assert_eq!(bits(&compiled), bits(&reference));
                }
            }
        }
        assert!(fixed_pairs > 0, "no pair's value was fixed");
    }

    #[test]
    fn the_settled_solve_is_written_only_when_off() {
        let on = ModelBasedParams::default();
        let json = serde_json::to_string(&on).unwrap();
        assert!(!json.contains("settled_solve"), "{json}");
        assert_eq!(serde_json::from_str::<ModelBasedParams>(&json).unwrap(), on);
        let off = ModelBasedParams {
            settled_solve: false,
            ..on
        };
        let json = serde_json::to_string(&off).unwrap();
        assert!(json.contains(r#""settled_solve":false"#), "{json}");
        assert_eq!(
            serde_json::from_str::<ModelBasedParams>(&json).unwrap(),
            off
        );
    }

    #[test]
    fn the_stop_parameters_are_written_only_when_not_the_defaults() {
        let default = ModelBasedParams::default();
        let json = serde_json::to_string(&default).unwrap();
        assert!(
            !json.contains("settled_sweeps") && !json.contains("tolerance"),
            "{json}"
        );
        let set = ModelBasedParams {
            settled_sweeps: 40,
            tolerance: 1e-3,
            ..default
        };
        let json = serde_json::to_string(&set).unwrap();
        assert!(json.contains(r#""settled_sweeps":40"#), "{json}");
        assert_eq!(
            serde_json::from_str::<ModelBasedParams>(&json).unwrap(),
            set
        );
    }

    #[test]
    fn a_solve_stopped_at_a_tolerance_is_within_its_bound_of_the_fixed_point() {
        use rand::SeedableRng;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let (states, actions, gamma) = (40, 5, 0.95f32);
        let mut stopped_early = 0;
        for _ in 0..20 {
            let mut model = EmpiricalModel::new(states, actions);
            for _ in 0..300 {
                let step = Step {
                    state: rng.random_range(0..states),
                    reward: rng.random_range(-1.0..0.5),
                    done: rng.random_range(0..8) == 0,
                    success: false,
                };
                model.record(
                    rng.random_range(0..states),
                    rng.random_range(0..actions),
                    &step,
                );
            }
            for untried in [Untried::Optimistic(1.0), Untried::Settled] {
                let mut exact = TabularPolicy::new(states, actions, 1.0).unwrap();
                let mut loose = exact.clone();
                let tight = Stop {
                    sweeps: 2000,
                    tolerance: 0.0,
                };
                model.solve(&mut exact, gamma, untried, tight);
                let tolerance = 1e-2;
                // A sweep is a max-norm contraction by gamma: once it moves no value by
                // `tolerance`, every value is within gamma / (1 - gamma) * tolerance of the
                // fixed point (and a little float slack).
                let bound = gamma / (1.0 - gamma) * tolerance + 1e-4;
                model.solve(
                    &mut loose,
                    gamma,
                    untried,
                    Stop {
                        sweeps: 2000,
                        tolerance,
                    },
                );
                let gap = exact
                    .q
                    .iter()
                    .zip(&loose.q)
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0f32, f32::max);
                assert!(gap <= bound, "gap {gap} > bound {bound}");
                if gap > 0.0 {
                    stopped_early += 1;
                }
            }
        }
        assert!(
            stopped_early > 0,
            "the tolerance never stopped a solve early"
        );
    }

    #[test]
    fn model_based_parameters_are_checked_by_variant() {
        let params = ModelBasedParams::default();
        assert_eq!(params.check(20).unwrap().max_steps, 20);
        assert_eq!(params.check(0), Err(LearnError::MaxSteps));
        let bad = ModelBasedParams {
            sweeps: 0,
            ..params
        };
        assert_eq!(bad.check(20), Err(LearnError::Sweeps));
        let bad = ModelBasedParams {
            replan_every: 0,
            ..params
        };
        assert_eq!(bad.check(20), Err(LearnError::ReplanEvery));
        let bad = ModelBasedParams {
            settled_sweeps: 0,
            ..params
        };
        assert_eq!(bad.check(20), Err(LearnError::SettledSweeps));
        for tolerance in [-1e-3, f32::NAN, f32::INFINITY] {
            let bad = ModelBasedParams {
                tolerance,
                ..params
            };
            assert!(matches!(bad.check(20), Err(LearnError::Tolerance(_))));
        }
        let bad = ModelBasedParams {
            gamma: 2.0,
            ..params
        };
        assert_eq!(bad.check(20), Err(LearnError::Gamma(2.0)));
    }
}
