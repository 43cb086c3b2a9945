//! Learning the capabilities offline from simulated experience (paper section 4, DESIGN step 4),
//! their robustness in fresh worlds (eq. 4), the joint evidence of the complex (section 6) and
//! the context transitions.
//!
//! The pipeline of [`train_library`]:
//!
//! 1. **Start pools.** In every training world, `starts_per_world` random free positions at a
//!    random obstacle time are scanned and identified; each landmark gets the pool of starts
//!    familiarly identified as it, with the group element `g` of the identification.
//! 2. **Local tasks.** For each landmark `L` and canonical predicate `p~`, a [`RolloutTask`]
//!    whose episodes start from `L`'s pool in the start's own world (moving obstacles, real
//!    dynamics noise). The state is `L`'s fine unit nearest to the canonical observation `g.o`
//!    (closed loop within `L`, `g` fixed for the rollout); a canonical action `a~` is executed
//!    as `g^-1.a~`; the predicate judged is the world predicate `g^-1.p~`.
//! 3. **Learning** model-based (`templar::policy::ModelBased` with the parameters of
//!    `training.learner`), every (landmark, predicate) in parallel from its own stream.
//! 4. **Feasibility** from greedy rollouts from fresh draws of the training pool, with a random
//!    and a straight-line policy measured from exactly the same starts and noise.
//! 5. **Robustness** from rollouts in fresh robustness worlds, recording the transitions.
//! 6. **Joint evidence** of pairs of capabilities with adjacent predicates, executed jointly by
//!    blending their normalised action values; the complex admits the pairs whose Wilson lower
//!    bound reaches `complex.admission_lower_bound`.
//!
//! # Reward
//!
//! Each step pays the progress it made along the world predicate's direction in units of `D`
//! (so a successful rollout collects about 1 in total, whatever path it takes), minus
//! [`STEP_COST`] per step so that shorter rollouts are preferred; reaching the predicate pays
//! [`SUCCESS_BONUS`] and ends the episode; a collision pays [`COLLISION_PENALTY`] and ends it;
//! the step budget ends it without bonus.

use std::time::Instant;

use glam::Vec2;
use rand::{Rng, RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use templar::capability::{Capability, CapabilityError, CapabilityEvaluation, Feasibility};
use templar::complex::{ComplexError, JointEvidence, JointRule, TransitionModel};
use templar::context::{ContextError, ContextSet, Identification};
use templar::library::CapabilityLibrary;
use templar::policy::{
    LearnError, LocalTask, PolicyLearner, Step, TabularPolicy, evaluate, evaluate_greedy,
};
use templar::robustness::{Robustness, Z_95};
use templar::seed::{mix, stream};
use thiserror::Error;

use crate::episode::Action;
use crate::experiment::{ExperimentError, ExperimentSpec};
use crate::geometry;
use crate::goals::Goals;
use crate::ring::{ACTIONS, HEADINGS, PREDICATE_NAMES, PREDICATES, WAIT, heading_vector};
use crate::sim::Simulation;
use crate::spec::NavSpec;
use crate::streams::{self, WorldKind};
use crate::world::{World, WorldError};

/// Cost of every step, in units of the predicate's displacement `D`.
pub const STEP_COST: f32 = 0.02;
/// Paid when the predicate becomes true.
pub const SUCCESS_BONUS: f32 = 1.0;
/// Paid (negative) on a collision.
pub const COLLISION_PENALTY: f32 = -1.0;
/// Obstacle time offsets of starts are drawn from `0..MAX_TIME_OFFSET` steps.
pub const MAX_TIME_OFFSET: usize = 100;
/// Position draws per start before a start is given up (cramped worlds).
const MAX_POSITION_TRIES: usize = 50;

/// Purposes of the training streams (`templar::seed::stream(spec.seed, index, purpose)`).
pub mod purpose {
    /// Q-learning of capability `index` (landmark x predicates + predicate).
    pub const LEARN: u64 = 201;
    /// Feasibility rollouts (learned, random and straight from the same starts).
    pub const FEASIBILITY: u64 = 202;
    /// Robustness rollouts in fresh worlds.
    pub const ROBUSTNESS: u64 = 203;
    /// Joint rollouts of a candidate simplex.
    pub const JOINT: u64 = 204;
    /// The random baseline's action choices.
    pub const RANDOM_POLICY: u64 = 205;
}

/// Anything that stops training.
#[derive(Debug, Error)]
pub enum TrainingError {
    /// The spec is out of range.
    #[error(transparent)]
    Spec(#[from] ExperimentError),
    /// A world could not be generated.
    #[error("world {index} ({kind:?}): {source}")]
    World {
        /// Index of the world in its population.
        index: usize,
        /// Which population.
        kind: WorldKind,
        /// Why.
        source: WorldError,
    },
    /// The contexts do not fit the spec (observation size, group).
    #[error("contexts: {0}")]
    Contexts(#[from] ContextError),
    /// The contexts' symmetry group does not act on the domain's actions and predicates.
    #[error(
        "the contexts' group acts on {actions} actions and {predicates} predicates, the domain has {ACTIONS} and {PREDICATES}"
    )]
    Group {
        /// Actions the group acts on.
        actions: usize,
        /// Predicates the group acts on.
        predicates: usize,
    },
    /// Policy learning failed.
    #[error("learning (landmark {landmark}, predicate {predicate}): {source}")]
    Learn {
        /// The landmark.
        landmark: usize,
        /// The canonical predicate.
        predicate: usize,
        /// Why.
        source: LearnError,
    },
    /// Two capabilities for one pair (a bug, reported rather than panicking).
    #[error(transparent)]
    Capability(#[from] CapabilityError),
    /// The complex could not be built.
    #[error(transparent)]
    Complex(#[from] ComplexError),
}

/// One start of a local rollout: where, when, and how it was identified.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Start {
    /// Index of the world in the pool's world list.
    pub world: usize,
    /// Agent position.
    pub position: Vec2,
    /// Obstacle time offset (steps of the obstacles' walk before the rollout starts).
    pub time: usize,
    /// The identified landmark.
    pub landmark: usize,
    /// The group element of the identification (world frame -> canonical frame).
    pub element: usize,
    /// Whether the identification was familiar (distance below tau).
    pub familiar: bool,
}

/// Worlds and, per landmark, the starts identified as it.
#[derive(Debug, Clone)]
pub struct StartPools {
    /// The worlds the starts live in.
    pub worlds: Vec<World>,
    /// `pools[l]` = the starts identified as landmark `l`.
    pub pools: Vec<Vec<Start>>,
}

impl StartPools {
    /// Samples `per_world` starts in each world (stream `ROLLOUTS` of the world) and sorts them
    /// by landmark, keeping only the familiarly identified ones (an unfamiliar start belongs to
    /// no landmark's local task). Deterministic whatever the thread count: each world has its
    /// own stream and the results are concatenated in world order.
    pub fn sample(
        nav: &NavSpec,
        contexts: &ContextSet,
        worlds: Vec<World>,
        per_world: usize,
    ) -> Result<Self, TrainingError> {
        Self::sample_with_progress(nav, contexts, worlds, per_world, &())
    }

    /// [`StartPools::sample`], ticking `progress` once per world.
    pub fn sample_with_progress(
        nav: &NavSpec,
        contexts: &ContextSet,
        worlds: Vec<World>,
        per_world: usize,
        progress: &dyn Progress,
    ) -> Result<Self, TrainingError> {
        let per: Vec<Vec<Start>> = worlds
            .par_iter()
            .enumerate()
            .map(|(index, world)| {
                let starts = sample_world(nav, contexts, world, index, per_world);
                progress.tick();
                starts
            })
            .collect::<Result<_, TrainingError>>()?;
        let mut pools = vec![Vec::new(); contexts.len()];
        for start in per.into_iter().flatten().filter(|s| s.familiar) {
            if let Some(pool) = pools.get_mut(start.landmark) {
                pool.push(start);
            }
        }
        Ok(Self { worlds, pools })
    }

    /// The starts of landmark `l` (empty beyond the landmarks).
    pub fn pool(&self, l: usize) -> &[Start] {
        self.pools.get(l).map_or(&[], Vec::as_slice)
    }

    /// Total number of starts.
    pub fn len(&self) -> usize {
        self.pools.iter().map(Vec::len).sum()
    }

    /// Whether there are no starts at all.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

fn sample_world(
    nav: &NavSpec,
    contexts: &ContextSet,
    world: &World,
    index: usize,
    per_world: usize,
) -> Result<Vec<Start>, TrainingError> {
    let mut rng = streams::world_stream(world.seed, streams::ROLLOUTS);
    let mut times: Vec<usize> = (0..per_world)
        .map(|_| rng.random_range(0..MAX_TIME_OFFSET))
        .collect();
    // Sorted so that one simulation walks the obstacles forward through all the times.
    times.sort_unstable();
    let (lo, hi) = bounds(&world.boundary);
    let radius = nav.agent.radius;
    let mut sim = Simulation::new(nav, world, world.start, world.seed);
    let mut now = 0;
    let mut ranges = vec![0.0; sim.rays()];
    let mut starts = Vec::with_capacity(per_world);
    for time in times {
        sim.advance_obstacles(time - now);
        now = time;
        for _ in 0..MAX_POSITION_TRIES {
            let p = Vec2::new(rng.random_range(lo.x..=hi.x), rng.random_range(lo.y..=hi.y));
            let free_of_walls = geometry::disc_inside_polygon(
                p,
                radius,
                &world.boundary,
                crate::world::FREE_MARGIN,
            );
            let free_of_obstacles = sim
                .obstacles()
                .iter()
                .all(|d| d.center.distance(p) > d.radius + radius + crate::world::FREE_MARGIN);
            if !(free_of_walls && free_of_obstacles) {
                continue;
            }
            sim.set_position(p);
            sim.observe(&mut ranges);
            let id = contexts.identify(&ranges)?;
            starts.push(Start {
                world: index,
                position: p,
                time,
                landmark: id.landmark,
                element: id.element,
                familiar: id.familiar,
            });
            break;
        }
    }
    Ok(starts)
}

fn bounds(polygon: &[Vec2]) -> (Vec2, Vec2) {
    polygon.iter().fold(
        (Vec2::splat(f32::INFINITY), Vec2::splat(f32::NEG_INFINITY)),
        |(lo, hi), &p| (lo.min(p), hi.max(p)),
    )
}

/// The world heading of action `a` (radians) and its speed (0 for wait).
pub fn action_command(a: usize) -> Action {
    if a >= HEADINGS {
        Action {
            heading: 0.0,
            speed: 0.0,
        }
    } else {
        Action {
            heading: std::f32::consts::TAU * a as f32 / HEADINGS as f32,
            speed: 1.0,
        }
    }
}

/// The canonical straight-line action of canonical predicate `p` (its heading).
pub fn straight_action(p: usize) -> usize {
    (p * HEADINGS / PREDICATES) % HEADINGS
}

/// A rollout of one landmark's policies toward a set of canonical predicates (one for a
/// capability, two for a candidate simplex), starting from the landmark's pool.
///
/// The task draws its starts and the dynamics-noise seeds from its own stream, not from the
/// learner's, so two tasks built with the same seed present exactly the same starts and noise
/// to whatever policies run in them (the baselines are measured on the learned policy's starts).
pub struct RolloutTask<'a> {
    nav: &'a NavSpec,
    contexts: &'a ContextSet,
    pools: &'a StartPools,
    landmark: usize,
    canonical: Vec<usize>,
    goals: Goals,
    own: ChaCha8Rng,
    rollout: Option<Rollout>,
    ranges: Vec<f32>,
}

struct Rollout {
    sim: Simulation,
    element: usize,
    inverse: usize,
    world_predicates: Vec<usize>,
    origin: Vec2,
    steps: usize,
    state: usize,
}

/// How a finished rollout ended, for the transition model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RolloutEnd {
    /// The context identified at the end (landmark, or `contexts.len()` if unfamiliar).
    pub context: usize,
}

impl<'a> RolloutTask<'a> {
    /// A task for `landmark` and the canonical predicates `canonical`, starts from `pools`,
    /// its own starts stream seeded by `seed`.
    pub fn new(
        nav: &'a NavSpec,
        contexts: &'a ContextSet,
        pools: &'a StartPools,
        landmark: usize,
        canonical: Vec<usize>,
        goals: Goals,
        seed: u64,
    ) -> Self {
        Self {
            nav,
            contexts,
            pools,
            landmark,
            canonical,
            goals,
            own: ChaCha8Rng::seed_from_u64(seed),
            rollout: None,
            ranges: vec![0.0; nav.sensors.rays],
        }
    }

    /// The world predicates of the current rollout (`g^-1.p~`), empty before the first reset.
    pub fn world_predicates(&self) -> &[usize] {
        self.rollout
            .as_ref()
            .map_or(&[], |r| r.world_predicates.as_slice())
    }

    /// The displacement of the current rollout from its start (world frame).
    pub fn displacement(&self) -> Option<Vec2> {
        self.rollout.as_ref().map(|r| r.sim.position() - r.origin)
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

    /// The context identified where the agent is now (for the transition model): the landmark,
    /// or `contexts.len()` when the observation is unfamiliar.
    pub fn current_context(&mut self) -> Option<usize> {
        let r = self.rollout.as_ref()?;
        r.sim.observe(&mut self.ranges);
        let id = self.contexts.identify(&self.ranges).ok()?;
        Some(if id.familiar {
            id.landmark
        } else {
            self.contexts.len()
        })
    }

    fn observe_state(&mut self) -> usize {
        let Some(r) = self.rollout.as_ref() else {
            return 0;
        };
        r.sim.observe(&mut self.ranges);
        let id = Identification {
            landmark: self.landmark,
            element: r.element,
            distance: 0.0,
            familiar: true,
        };
        // The landmark and element were checked at reset, so this cannot fail; state 0 is a
        // harmless answer if it ever did.
        self.contexts.fine_state(&id, &self.ranges).unwrap_or(0)
    }
}

impl LocalTask for RolloutTask<'_> {
    fn states(&self) -> usize {
        self.contexts
            .landmarks()
            .get(self.landmark)
            .map_or(1, |l| l.fine.len().max(1))
    }

    fn actions(&self) -> usize {
        ACTIONS
    }

    fn reset(&mut self, _rng: &mut dyn RngCore) -> Option<usize> {
        let pool = self.pools.pool(self.landmark);
        if pool.is_empty() {
            self.rollout = None;
            return None;
        }
        let start = pool[self.own.random_range(0..pool.len())];
        let noise_seed = self.own.random::<u64>();
        let world = self.pools.worlds.get(start.world)?;
        let group = self.contexts.group();
        let inverse = group.inverse(start.element)?;
        let world_predicates = self
            .canonical
            .iter()
            .map(|&p| group.act_predicate(inverse, p))
            .collect::<Option<Vec<_>>>()?;
        let mut sim = Simulation::new(self.nav, world, start.position, noise_seed);
        sim.advance_obstacles(start.time);
        self.rollout = Some(Rollout {
            sim,
            element: start.element,
            inverse,
            world_predicates,
            origin: start.position,
            steps: 0,
            state: 0,
        });
        let state = self.observe_state();
        if let Some(r) = self.rollout.as_mut() {
            r.state = state;
        }
        Some(state)
    }

    fn step(&mut self, action: usize, _rng: &mut dyn RngCore) -> Step {
        let group = self.contexts.group();
        let Some(r) = self.rollout.as_mut() else {
            return Step {
                state: 0,
                reward: 0.0,
                done: true,
                success: false,
            };
        };
        let world_action = group.act_action(r.inverse, action).unwrap_or(WAIT);
        let before = r.sim.position() - r.origin;
        let outcome = r.sim.step(action_command(world_action));
        r.steps += 1;
        let after = r.sim.position() - r.origin;
        let progress: f32 = r
            .world_predicates
            .iter()
            .map(|&p| self.goals.progress(p, after) - self.goals.progress(p, before))
            .sum::<f32>()
            / r.world_predicates.len().max(1) as f32;
        let judged = self
            .goals
            .judge(&r.world_predicates, after, outcome.collided, r.steps);
        let (reward, done, success) = match judged {
            crate::goals::Outcome::Running => (progress - STEP_COST, false, false),
            crate::goals::Outcome::Success => (progress - STEP_COST + SUCCESS_BONUS, true, true),
            crate::goals::Outcome::Collision => (COLLISION_PENALTY, true, false),
            crate::goals::Outcome::Timeout => (progress - STEP_COST, true, false),
        };
        let state = self.observe_state();
        if let Some(r) = self.rollout.as_mut() {
            r.state = state;
        }
        Step {
            state,
            reward,
            done,
            success,
        }
    }
}

/// Counts the (state, action) pairs a learner tried, so that the optimism it gave untried pairs
/// can be removed from the executed policy ([`settle_untried`]).
pub struct VisitCounting<'t, T: LocalTask> {
    task: &'t mut T,
    state: usize,
    /// `visits[s * actions + a]`: times action `a` was taken in state `s`.
    pub visits: Vec<u32>,
}

impl<'t, T: LocalTask> VisitCounting<'t, T> {
    /// Wraps `task` with zero counts.
    pub fn new(task: &'t mut T) -> Self {
        let n = task.states() * task.actions();
        Self {
            task,
            state: 0,
            visits: vec![0; n],
        }
    }
}

impl<T: LocalTask> LocalTask for VisitCounting<'_, T> {
    fn states(&self) -> usize {
        self.task.states()
    }

    fn actions(&self) -> usize {
        self.task.actions()
    }

    fn reset(&mut self, rng: &mut dyn RngCore) -> Option<usize> {
        let state = self.task.reset(rng)?;
        self.state = state;
        Some(state)
    }

    fn step(&mut self, action: usize, rng: &mut dyn RngCore) -> Step {
        let actions = self.task.actions();
        if let Some(v) = self.visits.get_mut(self.state * actions + action) {
            *v += 1;
        }
        let step = self.task.step(action, rng);
        self.state = step.state;
        step
    }
}

/// The executed policy of a learned table: the learner valued untried pairs optimistically (to
/// explore them), which would make the greedy policy try them in rarely visited states and
/// dominate the normalised blends of simplices. In a visited state an untried action is valued
/// as the worst tried one; an unvisited state gets the straight-line prior `cos(heading - p)`
/// (wait 0), so its greedy action heads along the canonical predicate `predicate`.
pub fn settle_untried(policy: &TabularPolicy, visits: &[u32], predicate: usize) -> TabularPolicy {
    let (states, actions) = (policy.states(), policy.actions());
    let direction = crate::ring::predicate_vector(predicate);
    let mut table = policy.table().to_vec();
    for (s, row) in table.chunks_mut(actions.max(1)).enumerate().take(states) {
        let tried = |a: usize| visits.get(s * actions + a).is_some_and(|&v| v > 0);
        let worst = (0..actions)
            .filter(|&a| tried(a))
            .map(|a| row[a])
            .fold(f32::INFINITY, f32::min);
        for (a, v) in row.iter_mut().enumerate() {
            if tried(a) {
                continue;
            }
            *v = if worst.is_finite() {
                worst
            } else {
                heading_vector(a).dot(direction)
            };
        }
    }
    // Same shape and finite values as the learned table, so this cannot fail.
    TabularPolicy::from_table(states, actions, table).unwrap_or_else(|_| policy.clone())
}

/// The canonical actions a joint rollout of the canonical predicates `set` may take: headings
/// within `cone_cos` of the conjunction's direction (the normalised sum of the predicates'
/// directions), as the complex agent restricts its simplex blends; every action if the set has
/// no direction.
pub fn conjunction_actions(set: &[usize], cone_cos: f32) -> [bool; ACTIONS] {
    let direction = set
        .iter()
        .map(|&p| crate::ring::predicate_vector(p))
        .sum::<Vec2>()
        .normalize_or_zero();
    let mut allowed = [true; ACTIONS];
    if direction == Vec2::ZERO {
        return allowed;
    }
    for (a, ok) in allowed.iter_mut().enumerate() {
        *ok = a < HEADINGS && heading_vector(a).dot(direction) >= cone_cos - 1e-4;
    }
    allowed
}

/// [`blended_action`] restricted to the actions with `allowed[a]` (all if none is).
pub fn blended_action_among(
    policies: &[&TabularPolicy],
    state: usize,
    allowed: &[bool; ACTIONS],
) -> usize {
    let members: Vec<(&TabularPolicy, f32)> = policies.iter().map(|&p| (p, 1.0)).collect();
    blend_among(&members, state, allowed)
}

/// The canonical action among those with `allowed[a]` (all of them if none is) maximising
/// `sum_i weight_i * Q~_i(state, a~)`, where `Q~_i` is member `i`'s action values at `state`
/// normalised to [0, 1], so no member dominates by scale; ties to the lowest action. This is how
/// the members of a simplex are executed jointly, in training and by the agents.
pub fn blend_among(
    members: &[(&TabularPolicy, f32)],
    state: usize,
    allowed: &[bool; ACTIONS],
) -> usize {
    let mut total = [0.0f32; ACTIONS];
    for &(policy, weight) in members {
        let Some(values) = policy.get(state) else {
            continue;
        };
        let lo = values.iter().copied().fold(f32::INFINITY, f32::min);
        let hi = values.iter().copied().fold(f32::NEG_INFINITY, f32::max);
        let span = hi - lo;
        for (t, &v) in total.iter_mut().zip(values) {
            *t += weight * if span > 0.0 { (v - lo) / span } else { 0.5 };
        }
    }
    let any = allowed.iter().any(|&a| a);
    let mut best: Option<usize> = None;
    for a in 0..ACTIONS {
        if any && !allowed[a] {
            continue;
        }
        if best.is_none_or(|b| total[a] > total[b]) {
            best = Some(a);
        }
    }
    best.unwrap_or(WAIT)
}

/// The blended action of several policies on one fine state: the argmax of the sum of their
/// action values, each normalised to [0, 1] over the state's actions (so no member dominates by
/// scale); ties to the lowest action.
pub fn blended_action(policies: &[&TabularPolicy], state: usize) -> usize {
    blended_action_among(policies, state, &[true; ACTIONS])
}

/// Training stages, for progress reports.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stage {
    /// Sampling and identifying start pools (one tick per world).
    Starts,
    /// Learning and feasibility (one tick per (landmark, predicate)).
    Learning,
    /// Robustness rollouts in fresh worlds (one tick per capability).
    Robustness,
    /// Joint rollouts of candidate simplices (one tick per candidate).
    Joint,
}

/// Receives progress; `()` ignores it.
pub trait Progress: Sync {
    /// A stage begins with `total` ticks.
    fn stage(&self, stage: Stage, total: u64);
    /// One unit of the current stage is done (from any thread).
    fn tick(&self);
}

impl Progress for () {
    fn stage(&self, _: Stage, _: u64) {}
    fn tick(&self) {}
}

/// Wall-clock seconds per stage.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct TrainingTimes {
    /// World generation and start pools (training and robustness worlds).
    pub starts: f64,
    /// Learning and feasibility.
    pub learning: f64,
    /// Robustness rollouts.
    pub robustness: f64,
    /// Joint rollouts and the complex.
    pub joint: f64,
}

/// A trained library with the time each stage took.
#[derive(Debug, Clone)]
pub struct Trained {
    /// The library.
    pub library: CapabilityLibrary,
    /// Seconds per stage (not in the library: it must be bit-identical across runs).
    pub times: TrainingTimes,
}

/// Generates `count` worlds of `kind`, in parallel, in index order.
pub fn generate_worlds(
    spec: &ExperimentSpec,
    kind: WorldKind,
    count: usize,
) -> Result<Vec<World>, TrainingError> {
    let nav = spec.nav();
    (0..count)
        .into_par_iter()
        .map(|index| {
            let seed = streams::world_seed(spec.seed, kind, index as u64);
            World::generate(&nav, seed).map_err(|source| TrainingError::World {
                index,
                kind,
                source,
            })
        })
        .collect()
}

/// Learns the library from the spec's training worlds (`explore.worlds` of
/// [`WorldKind::Training`]) and robustness worlds (`training.robustness_worlds` of
/// [`WorldKind::Robustness`]) for `contexts` (the perception stage's [`ContextSet`]).
pub fn train_library(
    spec: &ExperimentSpec,
    contexts: &ContextSet,
    progress: &dyn Progress,
) -> Result<Trained, TrainingError> {
    spec.validate()?;
    let clock = Instant::now();
    let training = generate_worlds(spec, WorldKind::Training, spec.explore.worlds)?;
    let robustness = generate_worlds(spec, WorldKind::Robustness, spec.training.robustness_worlds)?;
    let elapsed = clock.elapsed().as_secs_f64();
    let mut trained = train_in_worlds(spec, contexts, training, robustness, progress)?;
    trained.times.starts += elapsed;
    Ok(trained)
}

/// [`train_library`] in given worlds (hand-built ones in tests).
pub fn train_in_worlds(
    spec: &ExperimentSpec,
    contexts: &ContextSet,
    training_worlds: Vec<World>,
    robustness_worlds: Vec<World>,
    progress: &dyn Progress,
) -> Result<Trained, TrainingError> {
    spec.validate()?;
    let group = contexts.group();
    if group.actions() != ACTIONS || group.predicates() != PREDICATES {
        return Err(TrainingError::Group {
            actions: group.actions(),
            predicates: group.predicates(),
        });
    }
    if group.observation_dim() != spec.sensors.rays {
        return Err(ContextError::ObservationDimension {
            expected: group.observation_dim(),
            found: spec.sensors.rays,
        }
        .into());
    }
    let nav = spec.nav();
    let t = &spec.training;
    let goals = Goals::from_spec(t);
    let mut times = TrainingTimes::default();

    let clock = Instant::now();
    progress.stage(
        Stage::Starts,
        (training_worlds.len() + robustness_worlds.len()) as u64,
    );
    let train_pools = StartPools::sample_with_progress(
        &nav,
        contexts,
        training_worlds,
        t.starts_per_world,
        progress,
    )?;
    let fresh_pools = StartPools::sample_with_progress(
        &nav,
        contexts,
        robustness_worlds,
        t.starts_per_world,
        progress,
    )?;
    times.starts = clock.elapsed().as_secs_f64();

    // Learning and feasibility, every (landmark, predicate) from its own streams.
    let clock = Instant::now();
    let pairs: Vec<(usize, usize)> = (0..contexts.len())
        .flat_map(|l| (0..PREDICATES).map(move |p| (l, p)))
        .collect();
    progress.stage(Stage::Learning, pairs.len() as u64);
    let trials = t.robustness_rollouts as u64;
    let budget = t.step_budget as u64;
    let learned: Vec<Option<LearnedPair>> = pairs
        .par_iter()
        .enumerate()
        .map(|(index, &(landmark, predicate))| {
            let result = learn_pair(
                spec,
                &nav,
                contexts,
                &train_pools,
                goals,
                index as u64,
                landmark,
                predicate,
                trials,
                budget,
            );
            progress.tick();
            result
        })
        .collect::<Result<_, _>>()?;
    times.learning = clock.elapsed().as_secs_f64();

    let provenance = serde_json::json!({
        "producer": "templar-nav::training",
        "spec": spec,
        "seed": spec.seed,
        "counts": {
            "training_worlds": train_pools.worlds.len(),
            "robustness_worlds": fresh_pools.worlds.len(),
            "training_starts": train_pools.pools.iter().map(Vec::len).collect::<Vec<_>>(),
            "robustness_starts": fresh_pools.pools.iter().map(Vec::len).collect::<Vec<_>>(),
        },
        "reward": {
            "step_cost": STEP_COST,
            "success_bonus": SUCCESS_BONUS,
            "collision_penalty": COLLISION_PENALTY,
        },
    });
    let mut library = CapabilityLibrary::new(
        provenance,
        contexts.clone(),
        PREDICATE_NAMES.iter().map(|s| s.to_string()).collect(),
    );
    library.joint_rule = JointRule {
        z: Z_95,
        min_lower_bound: f64::from(spec.complex.admission_lower_bound),
    };
    let rule = Feasibility {
        min_success: f64::from(t.feasibility_min_success),
    };
    for (&(landmark, predicate), pair) in pairs.iter().zip(learned) {
        match pair {
            Some(pair) => {
                let mut capability =
                    Capability::new(landmark, predicate, pair.policy, Robustness::default());
                capability.evaluation = pair.evaluation;
                capability.training = pair.stats;
                library
                    .capabilities
                    .admit(capability, pair.evaluation.learned, &rule)?;
            }
            None => library
                .capabilities
                .mark_infeasible(templar::capability::Infeasible {
                    context: landmark,
                    predicate,
                    success: Robustness::default(),
                }),
        }
    }

    // Robustness in fresh worlds, with the transitions.
    let clock = Instant::now();
    let capabilities = library.capabilities.capabilities().to_vec();
    progress.stage(Stage::Robustness, capabilities.len() as u64);
    let outcomes = contexts.len() + 1;
    let robust: Vec<(Robustness, Vec<usize>)> = capabilities
        .par_iter()
        .enumerate()
        .map(|(id, c)| {
            let mut task = RolloutTask::new(
                &nav,
                contexts,
                &fresh_pools,
                c.context,
                vec![c.predicate],
                goals,
                mix(spec.seed, mix(purpose::ROBUSTNESS, id as u64)),
            );
            let mut rng = stream(spec.seed, id as u64, purpose::ROBUSTNESS);
            let result = run_rollouts(&mut task, &[&c.policy], trials, budget, &mut rng);
            progress.tick();
            result
        })
        .collect();
    let mut transitions = TransitionModel::new(outcomes, 0.0);
    for (id, (robustness, ends)) in robust.into_iter().enumerate() {
        let context = capabilities[id].context;
        for end in ends {
            transitions.record(context, &[id], end);
        }
        if let Some(c) = library.capabilities.get_mut(id) {
            c.robustness = robustness;
        }
    }
    times.robustness = clock.elapsed().as_secs_f64();

    // Joint evidence of adjacent-predicate pairs on each landmark.
    let clock = Instant::now();
    let mut candidates = Vec::new();
    for l in 0..contexts.len() {
        for p in 0..PREDICATES {
            let q = (p + 1) % PREDICATES;
            if let (Some(a), Some(b)) = (
                library.capabilities.find(l, p),
                library.capabilities.find(l, q),
            ) {
                candidates.push((l, a.min(b), a.max(b)));
            }
        }
    }
    progress.stage(Stage::Joint, candidates.len() as u64);
    let joint_trials = spec.complex.joint_rollouts as u64;
    let joint: Vec<(Robustness, Vec<usize>)> = candidates
        .par_iter()
        .enumerate()
        .map(|(index, &(l, a, b))| {
            let (ca, cb) = (&capabilities[a], &capabilities[b]);
            let mut task = RolloutTask::new(
                &nav,
                contexts,
                &train_pools,
                l,
                vec![ca.predicate, cb.predicate],
                goals,
                mix(spec.seed, mix(purpose::JOINT, index as u64)),
            );
            let mut rng = stream(spec.seed, index as u64, purpose::JOINT);
            let result = run_rollouts(
                &mut task,
                &[&ca.policy, &cb.policy],
                joint_trials,
                budget,
                &mut rng,
            );
            progress.tick();
            result
        })
        .collect();
    let mut evidence = JointEvidence::default();
    for (&(l, a, b), (counts, ends)) in candidates.iter().zip(joint) {
        evidence.merge(&[a, b], &counts);
        for end in ends {
            transitions.record(l, &[a, b], end);
        }
    }
    library.complex = evidence.complex(0..capabilities.len(), &library.joint_rule)?;
    library.joint = evidence;
    library.transitions = transitions;
    times.joint = clock.elapsed().as_secs_f64();
    Ok(Trained { library, times })
}

struct LearnedPair {
    policy: TabularPolicy,
    stats: templar::policy::TrainingStats,
    evaluation: CapabilityEvaluation,
}

#[allow(clippy::too_many_arguments)]
fn learn_pair(
    spec: &ExperimentSpec,
    nav: &NavSpec,
    contexts: &ContextSet,
    pools: &StartPools,
    goals: Goals,
    index: u64,
    landmark: usize,
    predicate: usize,
    trials: u64,
    budget: u64,
) -> Result<Option<LearnedPair>, TrainingError> {
    if pools.pool(landmark).is_empty() {
        return Ok(None);
    }
    let err = |source| TrainingError::Learn {
        landmark,
        predicate,
        source,
    };
    let task_seed = |purpose: u64| mix(spec.seed, mix(purpose, index));
    let mut task = RolloutTask::new(
        nav,
        contexts,
        pools,
        landmark,
        vec![predicate],
        goals,
        task_seed(purpose::LEARN),
    );
    let mut rng = stream(spec.seed, index, purpose::LEARN);
    let q = spec.training.learner;
    // Model-based learning (empirical model + value iteration) with the spec's learner
    // parameters: on the same experience it beat tabular Q-learning, which stayed below the
    // straight-line baseline (quick spec: 0.49 vs 0.66; model-based 0.60 vs 0.51).
    let learned = {
        let learner = templar::policy::ModelBased {
            episodes: q.episodes,
            max_steps: budget,
            gamma: q.gamma,
            epsilon_start: q.epsilon_start,
            epsilon_end: q.epsilon_end,
            initial_q: q.initial_q,
            ..templar::policy::ModelBased::default()
        };
        let mut counting = VisitCounting::new(&mut task);
        let mut learned = learner.learn(&mut counting, &mut rng).map_err(err)?;
        learned.policy = settle_untried(&learned.policy, &counting.visits, predicate);
        learned
    };

    // The three policies meet the same starts and noise: fresh tasks from one seed.
    let fresh = || {
        RolloutTask::new(
            nav,
            contexts,
            pools,
            landmark,
            vec![predicate],
            goals,
            task_seed(purpose::FEASIBILITY),
        )
    };
    let mut rng = stream(spec.seed, index, purpose::FEASIBILITY);
    let learned_success =
        evaluate_greedy(&learned.policy, &mut fresh(), trials, budget, &mut rng).map_err(err)?;
    let mut random_rng = stream(spec.seed, index, purpose::RANDOM_POLICY);
    let random_success = evaluate(
        &mut fresh(),
        &mut |_, _| random_rng.random_range(0..ACTIONS),
        trials,
        budget,
        &mut rng,
    )
    .map_err(err)?;
    let straight = straight_action(predicate);
    let straight_success =
        evaluate(&mut fresh(), &mut |_, _| straight, trials, budget, &mut rng).map_err(err)?;
    Ok(Some(LearnedPair {
        policy: learned.policy,
        stats: learned.stats,
        evaluation: CapabilityEvaluation {
            learned: learned_success,
            random: random_success,
            straight: straight_success,
        },
    }))
}

/// Runs `trials` rollouts of the blended `policies` (one policy: its greedy action; several:
/// their blend among [`conjunction_actions`] of the task's predicates) and returns
/// the success counts and the context identified at the end of each rollout.
pub fn run_rollouts(
    task: &mut RolloutTask<'_>,
    policies: &[&TabularPolicy],
    trials: u64,
    budget: u64,
    rng: &mut dyn RngCore,
) -> (Robustness, Vec<usize>) {
    let mut counts = Robustness::default();
    let mut ends = Vec::new();
    // A conjunction is executed as the complex agent executes a simplex: the blend restricted
    // to the headings in the cone of the conjunction's direction.
    let allowed = if task.canonical.len() > 1 {
        conjunction_actions(&task.canonical, task.goals.cone_cos)
    } else {
        [true; ACTIONS]
    };
    for _ in 0..trials {
        let Some(mut state) = task.reset(rng) else {
            break;
        };
        let mut success = false;
        for _ in 0..budget {
            let step = task.step(blended_action_among(policies, state, &allowed), rng);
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

/// The world heading (unit vector) executed for canonical action `a` under element `g`.
pub fn executed_heading(contexts: &ContextSet, element: usize, a: usize) -> Option<Vec2> {
    let group = contexts.group();
    let world = group.act_action(group.inverse(element)?, a)?;
    Some(heading_vector(world))
}

/// What [`train_landmarks`] learned for some landmarks.
#[derive(Debug, Clone, Default)]
pub struct LandmarkCapabilities {
    /// The feasible capabilities, with robustness from rollouts in `fresh_pools`' worlds.
    pub capabilities: Vec<Capability>,
    /// The infeasible (landmark, predicate) pairs (no starts, or below the feasibility bound).
    pub infeasible: Vec<templar::capability::Infeasible>,
}

/// Learns the capabilities of just the landmarks `landmarks` of `contexts` (an extended set, e.g.
/// with a context identified online: lifelong learning) as [`train_in_worlds`] learns every
/// landmark's: model-based policy learning and feasibility from starts of `train_pools`,
/// robustness from rollouts from `fresh_pools`. Both pools must be sampled with `contexts`.
/// The streams of pair `(l, p)` are those [`train_in_worlds`] gives it (index `l x 4 + p`), so
/// the result is deterministic for `spec.seed`. No joint evidence or transitions.
pub fn train_landmarks(
    spec: &ExperimentSpec,
    contexts: &ContextSet,
    landmarks: &[usize],
    train_pools: &StartPools,
    fresh_pools: &StartPools,
) -> Result<LandmarkCapabilities, TrainingError> {
    spec.validate()?;
    let nav = spec.nav();
    let t = &spec.training;
    let goals = Goals::from_spec(t);
    let trials = t.robustness_rollouts as u64;
    let budget = t.step_budget as u64;
    let rule = Feasibility {
        min_success: f64::from(t.feasibility_min_success),
    };
    let pairs: Vec<(usize, usize)> = landmarks
        .iter()
        .filter(|&&l| l < contexts.len())
        .flat_map(|&l| (0..PREDICATES).map(move |p| (l, p)))
        .collect();
    let learned: Vec<Option<LearnedPair>> = pairs
        .par_iter()
        .map(|&(landmark, predicate)| {
            let index = (landmark * PREDICATES + predicate) as u64;
            learn_pair(
                spec,
                &nav,
                contexts,
                train_pools,
                goals,
                index,
                landmark,
                predicate,
                trials,
                budget,
            )
        })
        .collect::<Result<_, _>>()?;
    let mut out = LandmarkCapabilities::default();
    for (&(landmark, predicate), pair) in pairs.iter().zip(learned) {
        match pair {
            Some(pair) if rule.is_feasible(&pair.evaluation.learned) => {
                let mut capability =
                    Capability::new(landmark, predicate, pair.policy, Robustness::default());
                capability.evaluation = pair.evaluation;
                capability.training = pair.stats;
                out.capabilities.push(capability);
            }
            pair => out.infeasible.push(templar::capability::Infeasible {
                context: landmark,
                predicate,
                success: pair.map_or_else(Robustness::default, |p| p.evaluation.learned),
            }),
        }
    }
    let robustness: Vec<Robustness> = out
        .capabilities
        .par_iter()
        .map(|c| {
            let index = (c.context * PREDICATES + c.predicate) as u64;
            let mut task = RolloutTask::new(
                &nav,
                contexts,
                fresh_pools,
                c.context,
                vec![c.predicate],
                goals,
                mix(spec.seed, mix(purpose::ROBUSTNESS, index)),
            );
            let mut rng = stream(spec.seed, index, purpose::ROBUSTNESS);
            run_rollouts(&mut task, &[&c.policy], trials, budget, &mut rng).0
        })
        .collect();
    for (c, r) in out.capabilities.iter_mut().zip(robustness) {
        c.robustness = r;
    }
    Ok(out)
}
