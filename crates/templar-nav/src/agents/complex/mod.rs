//! The complex agent (section 6): the capability simplicial complex, a plan grounded in the
//! static map and found backwards from the goal, and blended execution of simplices.
//!
//! # The abstract model (built at `reset`, walls only)
//!
//! *Places* are the cells of a square grid of side `cell` (default two steps) over the world's
//! bounding box whose centres hold the agent's disc clear of the walls. For each place the
//! context is predicted from a static scan (the ranges at the centre against the walls alone)
//! and identified (eq. 2), giving `(L, g)` and the capabilities serving each world predicate.
//!
//! *Edges* (8-neighbours; the disc swept between the centres must clear the walls):
//!
//! - to the 4-neighbour in direction of world predicate `p`, when `(L, g)` serves `p` with
//!   capability `c`: success `1 - delta_c`; when no capability serves `p` the move is still
//!   possible but gets success `unserved_success`, so the graph stays connected where the static
//!   scan is misidentified;
//! - to the diagonal neighbour between adjacent predicates `p`, `p + 1` (E+N = NE, ...), only
//!   when both are served, by `c1`, `c2`, and `{c1, c2}` is a 1-simplex of the complex: success
//!   = the joint evidence's success rate of the simplex (if none is recorded,
//!   `(1 - delta_1)(1 - delta_2)`).
//!
//! Edge cost (the generic planner's `l - w ln p`): `length * (1 - simplex_bonus * k) -
//! failure_weight * ln(success)` with `k` the simplex dimension (0 for a single capability): the
//! small bonus prefers the highest-dimensional simplex on ties ("keep options open").
//!
//! *Transition likelihoods* (section 6; [`TransitionWeighting`], default `Available`): each
//! success above is multiplied by the transition factor of the option `O` (capability `c`, or
//! simplex `{c1, c2}`) from landmark `L_u` of the place left ([`templar::complex::OptionModel`],
//! Laplace pseudo-count 1 per outcome):
//!
//! - `Available`: `success = (1 - delta_O) * sum_{L' with a capability} P(L' | L_u, O)`: the
//!   probability that after `O` the agent is in a context where some capability applies (not
//!   unfamiliar, not a landmark without capabilities), so the plan can be continued;
//! - `Predicted`: `success = (1 - delta_O) * P(L_v | L_u, O)`, `L_v` the context predicted at the
//!   place entered.
//!
//! (Measurements of the weightings: BENCHMARKS.md.) Backward Dijkstra from the goal's place
//! ([`templar::complex::planner`]) gives a universal plan: a direction at every place.
//!
//! # Execution (each step)
//!
//! 1. The final capability when the goal is in sight (as in the capability agent), unless the
//!    motion class reports a near danger (`learned_in_danger`).
//! 2. Identify the context; look up the planned direction at the current place. The desired
//!    direction is `percept.guidance` (the exact any-angle direction to the next waypoint) when
//!    it lies within 45 degrees of the planned direction, else the planned direction: the plan
//!    says *which way* is reliable, the guidance refines *the angle*. With no plan at the place
//!    the guidance is used.
//! 3. Among the capabilities applicable now, those whose world predicate has a positive
//!    component `w_i` along the desired direction; the highest-dimensional simplex among them
//!    ([`templar::complex::SimplicialComplex::highest_in`]) is executed as the blend
//!    `argmax_a~ sum_i w_i (1 - delta_i) Q~_i(fine state, a~)` (normalised action values), so a
//!    1-simplex {E, N} moves at any angle between East and North. With no simplex the best single
//!    capability by `w (1 - delta)`; with none, straight along the desired direction. The argmax
//!    runs over the *admissible* canonical actions only: world heading within `cone_degrees` of
//!    the desired direction, and, from the rays, nothing within `clearance` ahead nor within the
//!    radius beside the move (dropping the cone first, then the clearance, if nothing is left).
//!    Both the blend and the learned move below take only moves whose disc, swept over
//!    `wall_reach` of a step, clears the static map's walls (unless none does); with
//!    `wall_risk` (`complex+contact`) also only moves whose probability of a wall this step,
//!    under the heading and step noise, is at most it ([`crate::wall_risk`]; the least risky
//!    ones where none is), and the final capability and the fallback heed it too.
//!    At a near danger (the fine state is a danger state of [`crate::motion`]) the learned
//!    values decide instead (`danger_progress_weight`, `danger.rs`): the move maximising the
//!    applicable capabilities' weighted action values plus a weight times its progress along
//!    the desired direction.
//! 4. Replanning: the universal plan gives a direction everywhere, so an unexpected context (the
//!    identified landmark differs from the place's predicted one; counted) simply re-derives the
//!    choice from the current context. When the agent stays blocked (moves less than a quarter
//!    step for `blocked_steps` steps), the success of the planned edge out of its place is
//!    multiplied by `blocked_success_factor`, Dijkstra is re-run, and the plan's direction
//!    (not the guidance) is followed for the next `2 * blocked_steps` steps.
//!
//! # Registered variants ([`crate::agents::registry`])
//!
//! `complex` ([`ComplexParams::from_spec`]); `complex+shield` ([`ComplexParams::shielded`]
//! behind the rule-based shield, [`crate::agents::shield`]); `complex+contact`
//! ([`ComplexParams::contact`] with the library's learned contact predicate,
//! [`crate::contact::ContactPredictor`]: its moving and waiting tables rate the learned move
//! at a danger).

mod danger;
mod places;
mod safety;

use std::cell::RefCell;
use std::sync::Arc;

use glam::Vec2;
use serde::{Deserialize, Serialize};
use templar::complex::choose_simplex;
use templar::context::Identification;
use templar::library::CapabilityLibrary;
use templar::policy::TabularPolicy;

use places::BuildInputs;
pub use places::{MAX_CELLS_PER_SIDE, Place, PlaceModel, direction_predicates, direction_vector};
pub use safety::{CLOSING_BRIDGE_STEPS, CLOSING_NOISE, SAFETY_LEVELS, SIDE_MARGIN};
pub use templar::complex::{TRANSITION_LAPLACE, TransitionWeighting};

use crate::actions::{ACTIONS, HEADINGS, WAIT, heading_vector};
use crate::agents::capability::{
    AgentCounters, AgentError, blend_among, check_library, command, final_capability,
    heading_action,
};
use crate::contact::{ContactModel, ContactTracker};
use crate::episode::{Action, Controller, ControllerStats, Percept, Privileged};
use crate::experiment::ExperimentSpec;
use crate::motion::{self, MotionTracker};
use crate::ring::{PREDICATES, predicate_vector};
use crate::sensors::RangeSensor;
use crate::trace::{Decision, DecisionMemo};
use crate::wall_risk::WallRisk;
use crate::world::World;
use templar::capability::world_action;

thread_local! {
    /// The last place model built on this thread, with its inputs: the complex rows of one world
    /// (complex, complex+contact, complex+shield) run one after another on one thread and plan on
    /// the same static map, so the later ones take a copy instead of building it again.
    static LAST_MODEL: RefCell<Option<(BuildInputs, PlaceModel)>> = const { RefCell::new(None) };
}

/// The agent's name in result files.
pub const NAME: &str = "complex";

/// Largest angle (radians) between the plan's string-pulled direction and the guidance for the
/// route to count as the static shortest path's, whose exact direction is then followed.
pub const GUIDANCE_AGREEMENT: f32 = std::f32::consts::FRAC_PI_4;

/// The learned move's progress weight in [`ComplexParams::contact`], where no move is rated
/// safe: below the plain agent's 0.85, so that the values learned at the danger state lead
/// out (tuned on validation worlds: BENCHMARKS.md, "complex+contact cornered").
pub const CORNERED_PROGRESS_WEIGHT: f32 = 0.3;

/// The margin (metres) on the agent's radius with which [`ComplexParams::contact`]'s safe
/// moves at a danger are first sought clear of the walls: the heading noise takes a move
/// that just clears them into them (tuned on validation worlds: BENCHMARKS.md, "complex+contact
/// with room from the walls").
pub const DANGER_WALL_MARGIN: f32 = 0.02;

/// The largest probability of a wall contact this step, under the heading and step noise, the
/// wall filter of [`ComplexParams::contact`] and
/// [`crate::agents::capability::CapabilityParams::with_contact`] passes
/// ([`crate::wall_risk`]; tuned on validation worlds: BENCHMARKS.md, "The walls the noise
/// reaches").
pub const WALL_RISK: f32 = 0.05;

/// Options of the complex agent.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ComplexParams {
    /// How the learned transition likelihoods weight edge success.
    pub transitions: TransitionWeighting,
    /// Side of a place, in steps of the agent.
    pub cell_steps: f32,
    /// Weight of `-ln(success)` against travel length in edge costs (metres).
    pub failure_weight: f32,
    /// Fraction of an edge's length removed per simplex dimension ("keep options open").
    pub simplex_bonus: f32,
    /// Success of a 4-neighbour move no capability of the predicted context serves.
    pub unserved_success: f32,
    /// Steps with almost no motion that count as blocked.
    pub blocked_steps: usize,
    /// Factor applied to the success of the planned edge of a place where the agent is blocked.
    pub blocked_success_factor: f32,
    /// Widest half-angle (degrees) around the desired direction the blend's headings widen to
    /// while the nearest ones are blocked, before every safe heading is admitted; the blend
    /// starts from the two neighbours of the desired angle. `None`: widen up to every heading.
    pub cone_degrees: Option<f32>,
    /// Clearance (metres, beyond the agent's radius) the rays along a heading must read for the
    /// blend to choose it; `None`: no clearance filter.
    pub clearance: Option<f32>,
    /// Steps of its estimated closing speed added to the clearance kept from a seen point that
    /// approaches (a moving obstacle), and to the reading needed ahead.
    pub closing_margin_steps: f32,
    /// Whether the final capability (straight at the goal, blind to obstacles) yields to the
    /// capabilities at a near danger ([`MotionTracker::near_danger`]), so that their policies
    /// at the danger state act (as the capability agent's option of the same name).
    pub learned_in_danger: bool,
    /// At a near danger, the learned values decide instead of the rule filters (cone, clearance)
    /// and the fallback: the move maximising the applicable capabilities' weighted action
    /// value at the danger state plus this weight times its progress (the cosine to the desired
    /// direction) is taken (see `danger.rs`); `None`: the rules act in danger too. 0.85 on the
    /// 24 danger states (octant x range bin; 1000 validation worlds, paper libraries of seeds
    /// 2012 / 2013, wall filter on; collision-free %, median path error %): 0.6: 49.2, 6.5 /
    /// 52.8, 6.5; 0.7: 48.0, 5.5 / 50.2, 5.7; 0.8: 46.5, 4.9 / 47.4, 4.4; 0.85: 45.5, 4.6 /
    /// 46.6, 4.1; 0.9: 45.1, 4.4 / 45.0, 3.8: the highest collision-free with the median error
    /// clear of the 5% bound on both (0.8 is at it on seed 2012). On the 16 octant states 0.6
    /// was (43.2, 4.6; `None`: 31.6, 3.2; no progress term: 65.0, 26.9).
    pub danger_progress_weight: Option<f32>,
    /// Fraction of a step over which the disc swept by a move must clear the walls of the
    /// static map for the learned move at a danger and the blend to choose it (map knowledge,
    /// as the plan's edges: the danger states do not see walls, and the rays' clearance filter
    /// misses walls between rays), unless no move is left; `None`: no such filter. 1.5 (1000
    /// validation worlds, paper library, seeds 2012 / 2013; collision-free %, median path error
    /// %, wall contact steps per episode): `None` 43.5, 4.3, 1.14 / 40.5, 4.1, 2.52; 1.0 44.5,
    /// 4.3, 0.25 / 42.1, 4.0, 1.04; 1.5 44.6, 4.2, 0.29 / 42.7, 4.0, 0.79 (BENCHMARKS.md, "The
    /// agents at a danger").
    pub wall_reach: Option<f32>,
    /// With [`Self::wall_reach`], the largest probability that a move meets a wall this step
    /// under the agent's heading and step noise ([`crate::wall_risk`]) for the wall filter to
    /// pass it; where no move passes, the least risky ones do, not every move. `None`: the
    /// nominal sweep alone.
    pub wall_risk: Option<f32>,
    /// With [`Self::wall_risk`], the final approach and the fallback along the desired
    /// direction heed it too: the final capability yields to the capabilities, the fallback
    /// takes the heading nearest its direction among those the filter passes.
    pub wall_risk_everywhere: bool,
    /// With [`Self::wall_risk`], the steps without a new least static-map distance to the goal
    /// after which the filter passes moves of risk up to [`Self::wall_risk_relaxed`] until the
    /// next one: where the shortest path grazes a wall's corner, the pass the noise makes risky
    /// is still taken.
    pub wall_risk_patience: usize,
    /// See [`Self::wall_risk_patience`].
    pub wall_risk_relaxed: f32,
    /// With a contact predictor ([`ComplexAgent::with_contact_model`]), the learned move at a
    /// danger takes only moves whose learned contact probability is at most this (unless none
    /// is left); `None`: no such filter.
    pub contact_threshold: Option<f32>,
    /// With a contact predictor, the learned move's score loses this times each move's
    /// learned contact probability.
    pub contact_weight: f32,
    /// With a contact predictor, the blend away from a near danger takes only moves whose
    /// learned contact probability is at most this (unless only waiting is left).
    pub contact_blend_threshold: Option<f32>,
    /// With a contact predictor, the learned move acts at a near danger only when a heading
    /// next to the desired direction has a learned contact probability above this.
    pub contact_gate: Option<f32>,
    /// With a contact predictor and [`Self::contact_threshold`], the learned move at a danger
    /// deviates only as much as the predicate requires: among the moves rated at most the
    /// threshold that clear the walls (waiting included with a waiting table, as progress 0),
    /// the one nearest the desired direction; the learned values decide only where none is.
    pub contact_nearest: bool,
    /// The progress [`Self::contact_nearest`] credits waiting with (a move whose cosine to the
    /// desired direction is below it yields to waiting when both are rated safe): waiting
    /// adds no length, a move aside does.
    pub contact_wait_progress: f32,
    /// With [`Self::contact_nearest`] and [`Self::wall_reach`], the safe moves whose disc,
    /// this much (metres) wider, clears the walls over the same reach are sought first;
    /// `None`: every safe move that clears them with the bare radius alike.
    pub contact_wall_margin: Option<f32>,
    /// Whether, with a moving obstacle in view and the agent not yet blocked, the admissible
    /// headings stay at the strictest safety level (so that only waiting may be left, letting
    /// the obstacle pass); otherwise they relax as they do beside walls. Off by default since
    /// the learned values act at a near danger (1000 validation worlds, danger-state paper
    /// library, progress weight 0.6; collision-free %, median path error %): off 43.1, 4.35;
    /// on 43.2, 4.6. Before (rules in danger too), on: 31.6, 3.2, 9.9 struck steps per episode;
    /// off: 35.1, 5.4, 2.65, over the path-error bound.
    pub wait_for_obstacles: bool,

    /// Whether, when the admissible headings leave only waiting, the blend
    /// chooses among every action instead: the learned policy decides, not the rule. Off: on
    /// the training worlds it raises collision-free episodes (28.5% -> 43.5%, with waiting
    /// kept) but the median path error to 15%.
    pub unfiltered_when_cornered: bool,
}

impl ComplexParams {
    /// The defaults with the spec's failure weight.
    pub fn from_spec(spec: &ExperimentSpec) -> Self {
        Self {
            failure_weight: spec.complex.failure_weight,
            ..Self::default()
        }
    }

    /// The agent with the learned contact predicate (`complex+contact`;
    /// [`ComplexAgent::with_contact_model`] and [`ComplexAgent::with_wait_contact_model`]): at a
    /// danger, among the moves rated at most [`crate::training::CONTACT_THRESHOLD`] (0.1,
    /// waiting included), the one nearest the desired direction, waiting preferred to a
    /// move of cosine below 0.7, those with room from the walls ([`DANGER_WALL_MARGIN`])
    /// first; the learned values (weight 1 on the probability, 0.3 on the progress,
    /// [`CORNERED_PROGRESS_WEIGHT`]) only where none is rated safe. The wall filter heeds the
    /// noise too ([`Self::wall_risk`] [`WALL_RISK`], everywhere). Tuned on validation worlds
    /// (BENCHMARKS.md, "The contact predicate's detours", "complex+contact cornered",
    /// "complex+contact with room from the walls" and "The walls the noise reaches").
    pub fn contact(spec: &ExperimentSpec) -> Self {
        Self {
            wall_risk: Some(WALL_RISK),
            wall_risk_everywhere: true,
            contact_threshold: Some(crate::training::CONTACT_THRESHOLD),
            contact_weight: 1.0,
            contact_nearest: true,
            contact_wait_progress: 0.7,
            contact_wall_margin: Some(DANGER_WALL_MARGIN),
            danger_progress_weight: Some(CORNERED_PROGRESS_WEIGHT),
            ..Self::from_spec(spec)
        }
    }

    /// The agent behind the shield (`complex+shield`): [`Self::from_spec`] without its own
    /// clearance filter and waiting for obstacles, which fight the shield's velocity
    /// obstacle (it waits or turns away where the shield would pass), and without the learned
    /// danger response (1000 validation worlds, its first version, the move of most progress
    /// among those rated within 0.22 of the best: 84.7% collision-free, median error 13.7%, vs
    /// 84.3%, 8.6% without). On 200 training worlds (paper-default library)
    /// they cost median path error 23.9% vs 13.2% at the same 86.0% collision-free
    /// (BENCHMARKS.md).
    pub fn shielded(spec: &ExperimentSpec) -> Self {
        Self {
            clearance: None,
            wait_for_obstacles: false,
            learned_in_danger: false,
            danger_progress_weight: None,
            ..Self::from_spec(spec)
        }
    }
}

impl Default for ComplexParams {
    fn default() -> Self {
        Self {
            transitions: TransitionWeighting::Available,
            cell_steps: 2.0,
            failure_weight: 1.0,
            simplex_bonus: 0.02,
            unserved_success: 0.1,
            blocked_steps: 6,
            blocked_success_factor: 0.3,
            cone_degrees: Some(90.0),
            clearance: Some(0.3),
            closing_margin_steps: 2.5,
            learned_in_danger: true,
            danger_progress_weight: Some(0.85),
            wall_reach: Some(1.5),
            wall_risk: None,
            wall_risk_everywhere: false,
            wall_risk_patience: 10,
            wall_risk_relaxed: 1.0,
            contact_threshold: None,
            contact_weight: 0.0,
            contact_blend_threshold: None,
            contact_gate: None,
            contact_nearest: false,
            contact_wait_progress: 0.0,
            contact_wall_margin: None,
            wait_for_obstacles: false,
            unfiltered_when_cornered: false,
        }
    }
}

/// What the last step of the complex agent did beyond the mode of its [`Decision`] (for the
/// collision diagnosis in `examples/agents_measure.rs`).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Execution {
    /// The agent followed the plan's direction after a blocked replan.
    pub detour: bool,
    /// The admissible headings left only waiting.
    pub waiting_only: bool,
    /// At a near danger, the learned values chose the move (see
    /// [`ComplexParams::danger_progress_weight`]).
    pub learned_move: bool,
    /// With a contact predictor, the learned contact probability of the learned move's choice
    /// and the least of any move's.
    pub contact_risk: Option<(f32, f32)>,
    /// With a contact predictor at a learned move, the least learned contact probability of
    /// the headings making progress (within 90 degrees of the desired direction) that clear
    /// the walls, infinite if no such heading clears them.
    pub forward_risk: Option<f32>,
    /// The same within about 105 degrees (sidesteps included).
    pub side_risk: Option<f32>,
    /// With a contact predictor at a learned move, waiting's learned contact probability.
    pub wait_risk: Option<f32>,
    /// The desired direction of the step (zero when the final capability acted).
    pub desired: Vec2,
    /// The desired direction was the plan's, not the guidance (they disagreed).
    pub planned: bool,
}

/// The complex agent (see the module docs).
pub struct ComplexAgent {
    library: Arc<CapabilityLibrary>,
    spec: ExperimentSpec,
    params: ComplexParams,
    model: Option<PlaceModel>,
    last_position: Option<Vec2>,
    previous_scan: Vec<Option<Vec2>>,
    closing: Vec<f32>,
    map_sensor: Option<RangeSensor>,
    map_ranges: Vec<f32>,
    motion: MotionTracker,
    contact: Option<Arc<ContactModel>>,
    wait_contact: Option<Arc<ContactModel>>,
    contact_tracker: ContactTracker,
    wall_model: WallRisk,
    /// The headings the wall filter passes at this step's position (with `wall_risk`).
    wall_filter: Option<(Vec2, [bool; HEADINGS])>,
    /// The least static-map distance to the goal so far, and the steps since it was reached.
    best_distance: (f32, usize),
    still: usize,
    detour: usize,
    execution: Execution,
    stats: ControllerStats,
    counters: AgentCounters,
    memo: DecisionMemo,
}

impl ComplexAgent {
    /// The agent acting from `library` in the domain of `spec`.
    pub fn new(
        library: Arc<CapabilityLibrary>,
        spec: &ExperimentSpec,
        params: ComplexParams,
    ) -> Result<Self, AgentError> {
        check_library(&library, spec)?;
        Ok(Self {
            library,
            spec: spec.clone(),
            params,
            model: None,
            last_position: None,
            previous_scan: Vec::new(),
            closing: Vec::new(),
            map_sensor: None,
            map_ranges: Vec::new(),
            motion: MotionTracker::default(),
            contact: None,
            wait_contact: None,
            contact_tracker: ContactTracker::default(),
            wall_model: WallRisk::new(&spec.agent),
            wall_filter: None,
            best_distance: (f32::INFINITY, 0),
            still: 0,
            detour: 0,
            execution: Execution::default(),
            stats: ControllerStats::default(),
            counters: AgentCounters::default(),
            memo: DecisionMemo::default(),
        })
    }

    /// The agent rating moves at a danger by `model`'s learned contact probability too
    /// ([`ComplexParams::contact_threshold`], [`ComplexParams::contact_weight`]).
    pub fn with_contact_model(mut self, model: Arc<ContactModel>) -> Self {
        self.contact = Some(model);
        self
    }

    /// Waiting rated by `model` (a [`ContactModel::wait`] table) becomes a candidate of the
    /// learned move at a danger, subject to the same threshold and weight as the moves.
    pub fn with_wait_contact_model(mut self, model: Arc<ContactModel>) -> Self {
        self.wait_contact = Some(model);
        self
    }

    /// The learned probability that world action `a` meets an obstacle soon (0 without a
    /// predictor; for waiting the waiting table's, 1 without one).
    fn contact_risk(&self, a: Option<usize>) -> f32 {
        match (self.contact.as_deref(), a) {
            (Some(model), Some(a)) if a < HEADINGS => {
                let agent = &self.spec.agent;
                let f = self
                    .contact_tracker
                    .features(a, agent.radius, agent.step_length);
                model.probability(&f)
            }
            (Some(_), Some(a)) => self.wait_contact.as_deref().map_or(1.0, |model| {
                let agent = &self.spec.agent;
                let f = self
                    .contact_tracker
                    .features(a, agent.radius, agent.step_length);
                model.probability(&f)
            }),
            _ => 0.0,
        }
    }

    /// Whether a move along world action `world` keeps the disc swept over `wall_reach` of a
    /// step clear of the walls with [`ComplexParams::contact_wall_margin`] on the radius
    /// (always without a margin, a reach, or before `reset`).
    fn roomy(&self, position: Vec2, world: Option<usize>) -> bool {
        let agent = &self.spec.agent;
        match (
            self.params.contact_wall_margin,
            self.params.wall_reach,
            self.model.as_ref(),
        ) {
            (Some(margin), Some(reach), Some(model)) => crate::agents::capability::clear_of_walls(
                position,
                world.unwrap_or(WAIT),
                reach * agent.step_length,
                agent.radius + margin,
                &model.boundary,
            ),
            _ => true,
        }
    }

    /// The place model of the current episode (after `reset`).
    pub fn model(&self) -> Option<&PlaceModel> {
        self.model.as_ref()
    }

    /// The counters of the current episode.
    pub fn counters(&self) -> AgentCounters {
        self.counters
    }

    /// What the last step did (see [`Execution`]).
    pub fn execution(&self) -> Execution {
        self.execution
    }

    /// At a near danger, the learned move (`danger.rs`) rated by every capability applicable in
    /// context `id`, each weighted by `1 - delta`: whatever its predicate, each policy learned at
    /// this danger state which moves collide (pooled, 43.2% collision-free / 4.6% median error
    /// on 1000 validation worlds at weight 0.6, vs the simplex along `desired` alone: 41.2% /
    /// 4.6% at its best weight, 0.45). `None` when no capability applies.
    fn learned_danger_move(
        &mut self,
        library: &CapabilityLibrary,
        id: &Identification,
        ranges: &[f32],
        position: Vec2,
        desired: Vec2,
        weight: f32,
    ) -> Option<Action> {
        let group = library.contexts.group();
        let mut applicable: Vec<usize> = (0..PREDICATES)
            .filter_map(|p| library.capabilities.serving(id, p, group))
            .collect();
        applicable.sort_unstable();
        applicable.dedup();
        let members: Vec<(&TabularPolicy, f32)> = applicable
            .iter()
            .filter_map(|&c| library.capabilities.get(c))
            .map(|c| (&c.policy, (1.0 - c.delta()) as f32))
            .collect();
        // The members share the landmark, so their policies have the same states.
        let states = members.first()?.0.states();
        let class = self.motion.class(group, id.element);
        let state = motion::fine_state(&library.contexts, id, ranges, class, states).ok()?;
        let world = |a: usize| world_action(group, id.element, a);
        let risk: [f32; ACTIONS] = std::array::from_fn(|a| self.contact_risk(world(a)));
        let (lambda, threshold) = (self.params.contact_weight, self.params.contact_threshold);
        let bonus = |a: usize| {
            weight * heading_vector(world(a).unwrap_or(WAIT)).dot(desired) - lambda * risk[a]
        };
        let walls = |a: usize| self.clear_of_walls(position, world(a));
        let safe = |a: usize| threshold.is_none_or(|t| risk[a] <= t) && walls(a);
        let may_wait = self.wait_contact.is_some();
        let nearest =
            (self.params.contact_nearest && self.contact.is_some() && threshold.is_some())
                .then(|| {
                    let progress = |a: usize| {
                        world(a).map_or(0.0, |h| {
                            if h < HEADINGS {
                                heading_vector(h).dot(desired)
                            } else {
                                self.params.contact_wait_progress
                            }
                        })
                    };
                    let candidate =
                        |a: usize| safe(a) && (may_wait || world(a).is_none_or(|h| h < HEADINGS));
                    let roomy = |a: usize| self.roomy(position, world(a));
                    danger::nearest_roomy(ACTIONS, progress, &risk, &candidate, &roomy)
                })
                .flatten();
        let a = match nearest {
            Some(a) => a,
            None => danger::learned_move(&members, state, bonus, &[&safe, &walls], may_wait)?,
        };
        if self.contact.is_some() {
            let least = (0..HEADINGS).map(|a| risk[a]).fold(f32::INFINITY, f32::min);
            self.execution.contact_risk = Some((risk[a], least));
            let least_within = |cos: f32| {
                (0..HEADINGS)
                    .filter(|&h| heading_vector(h).dot(desired) > cos)
                    .filter(|&h| self.clear_of_walls(position, Some(h)))
                    .map(|h| self.contact_risk(Some(h)))
                    .fold(f32::INFINITY, f32::min)
            };
            let (forward, side) = (least_within(1e-3), least_within(-0.25));
            self.execution.forward_risk = Some(forward);
            self.execution.side_risk = Some(side);
            self.execution.wait_risk = Some(self.contact_risk(Some(WAIT)));
        }
        self.memo.chosen.extend(applicable);
        self.execution.learned_move = true;
        Some(command(library, id, a))
    }

    fn track_blocking(&mut self, position: Vec2) {
        let moved = self
            .last_position
            .map_or(f32::INFINITY, |p| p.distance(position));
        self.last_position = Some(position);
        if moved < 0.25 * self.spec.agent.step_length {
            self.still += 1;
        } else {
            self.still = 0;
        }
        if self.still >= self.params.blocked_steps.max(1) {
            self.still = 0;
            let factor = self.params.blocked_success_factor;
            if let Some(model) = self.model.as_mut()
                && let Some(node) = model.node_at(position)
                && model.penalise(node, factor)
            {
                self.counters.replans += 1;
                self.stats.decisions += 1;
                self.detour = 2 * self.params.blocked_steps;
            }
        }
    }

    fn desired(&mut self, percept: &Percept<'_>, id: &Identification) -> Vec2 {
        let guidance = if percept.guidance.length_squared() > 0.0 {
            percept.guidance
        } else {
            (percept.goal - percept.position).normalize_or_zero()
        };
        let Some(model) = self.model.as_ref() else {
            return guidance;
        };
        let Some(node) = model.node_at(percept.position) else {
            return guidance;
        };
        if model.places[node].identification.landmark != id.landmark {
            self.counters.unexpected_contexts += 1;
        }
        let reach = self.spec.sensors.max_range;
        let Some(planned) = model.pulled_direction(node, percept.position, reach) else {
            return guidance;
        };
        if self.detour > 0 {
            self.detour -= 1;
            self.execution.detour = true;
            return planned;
        }
        // The route agrees with the static shortest path: its exact first leg.
        if guidance.dot(planned) >= GUIDANCE_AGREEMENT.cos() {
            guidance
        } else {
            self.execution.planned = true;
            planned
        }
    }
}

impl Controller for ComplexAgent {
    fn name(&self) -> &str {
        NAME
    }

    fn reset(&mut self, world: &World, _seed: u64) {
        let inputs = BuildInputs::new(&self.library, &self.spec, world, &self.params);
        let model = LAST_MODEL.with_borrow_mut(|last| match last {
            Some((built, model)) if *built == inputs => model.clone(),
            _ => {
                let model = PlaceModel::build(&self.library, &self.spec, world, &self.params);
                *last = Some((inputs, model.clone()));
                model
            }
        });
        self.model = Some(model);
        self.last_position = None;
        self.previous_scan.clear();
        self.closing.clear();
        self.map_sensor = Some(RangeSensor::with_rays(
            &world.boundary,
            self.spec.sensors.rays,
            self.spec.sensors.max_range,
        ));
        self.map_ranges.clear();
        self.motion.reset();
        self.contact_tracker.reset();
        self.wall_filter = None;
        self.best_distance = (f32::INFINITY, 0);
        self.still = 0;
        self.detour = 0;
        self.stats = ControllerStats::default();
        self.counters = AgentCounters::default();
    }

    fn act(&mut self, percept: &Percept<'_>, _privileged: Option<&Privileged<'_>>) -> Action {
        self.memo.start(self.counters);
        self.execution = Execution::default();
        self.estimate_closing(percept);
        self.track_blocking(percept.position);
        if let Some(sensor) = self.map_sensor.as_ref() {
            self.map_ranges.resize(sensor.rays(), 1.0);
            sensor.scan(percept.position, &[], &mut self.map_ranges);
            let max_range = self.spec.sensors.max_range;
            (self.motion).observe(
                percept.ranges,
                &self.map_ranges,
                percept.position,
                max_range,
            );
            if self.contact.is_some() {
                (self.contact_tracker).observe(
                    percept.ranges,
                    &self.map_ranges,
                    percept.position,
                    max_range,
                );
            }
        }
        let in_force = self.wall_risk_in_force(percept.static_distance);
        self.wall_filter = self.open_headings(percept.position, in_force);
        let spec = &self.spec;
        let near_danger = self.motion.near_danger();
        if !(self.params.learned_in_danger && near_danger)
            && let Some(action) =
                final_capability(percept, spec.sensors.max_range, spec.agent.step_length)
            && self.wall_risk_heeded(percept.position, action)
        {
            self.counters.final_steps += 1;
            return action;
        }
        let library = Arc::clone(&self.library);
        let Ok(id) = library.contexts.identify(percept.ranges) else {
            self.counters.fallback_steps += 1;
            return heading_action(percept.guidance);
        };
        self.memo.identification = Some(id);
        if !id.familiar {
            self.stats.unfamiliar_steps += 1;
        }
        let desired = self.desired(percept, &id);
        self.execution.desired = desired;
        // The danger does not bar the way: the headings next to the desired one are rated safe.
        let way_clear = self.contact.is_some()
            && self.params.contact_gate.is_some_and(|t| {
                let angle = desired.y.atan2(desired.x).rem_euclid(std::f32::consts::TAU);
                let k = angle / std::f32::consts::TAU * HEADINGS as f32;
                let (lo, hi) = (k.floor() as usize % HEADINGS, k.ceil() as usize % HEADINGS);
                self.contact_risk(Some(lo)).max(self.contact_risk(Some(hi))) <= t
            });
        if near_danger
            && !way_clear
            && let Some(weight) = self.params.danger_progress_weight
            && let Some(action) = self.learned_danger_move(
                &library,
                &id,
                percept.ranges,
                percept.position,
                desired,
                weight,
            )
        {
            return action;
        }
        let group = library.contexts.group();
        // (capability, weight w_i (1 - delta_i)) of the applicable capabilities along `desired`.
        let mut candidates: Vec<(usize, f32)> = Vec::with_capacity(2);
        for p in 0..PREDICATES {
            let w = predicate_vector(p).dot(desired);
            if w <= 1e-3 {
                continue;
            }
            if let Some(c) = library.capabilities.serving(&id, p, group) {
                let delta = library.capabilities.get(c).map_or(1.0, |c| c.delta());
                candidates.push((c, w * (1.0 - delta) as f32));
            }
        }
        let chosen = choose_simplex(&library.complex, &candidates);
        if chosen.is_empty() {
            self.counters.fallback_steps += 1;
            return self.walled_heading(percept.position, desired);
        }
        self.memo.chosen.extend(chosen.iter().map(|&(c, _)| c));
        if chosen.len() >= 2 {
            self.counters.simplex_steps += 1;
        }
        // The identification is the library's, so its fine state exists; the members share
        // the landmark, so their policies have the same states.
        let states = chosen
            .first()
            .and_then(|&(c, _)| library.capabilities.get(c))
            .map_or(0, |c| c.policy.states());
        let class = self.motion.class(group, id.element);
        let Ok(state) = motion::fine_state(&library.contexts, &id, percept.ranges, class, states)
        else {
            debug_assert!(false, "fine state of the library's own identification");
            self.counters.fallback_steps += 1;
            return heading_action(desired);
        };
        let members: Vec<_> = chosen
            .iter()
            .filter_map(|&(c, w)| library.capabilities.get(c).map(|c| (&c.policy, w)))
            .collect();
        let mut allowed =
            self.admissible(percept.ranges, &self.closing, group, id.element, desired);
        // The walls of the static map, which the rays' clearance may miss between rays.
        let open: [bool; ACTIONS] = std::array::from_fn(|a| {
            allowed[a] && self.clear_of_walls(percept.position, world_action(group, id.element, a))
        });
        if open.iter().any(|&ok| ok) {
            allowed = open;
        } else if self.wall_filter.is_some() {
            // None admissible passes the noise-aware filter: the moves it passes (the least
            // risky ones, if it must), not an admissible move into the wall.
            allowed = std::array::from_fn(|a| {
                let world = world_action(group, id.element, a);
                world.is_some_and(|h| h < HEADINGS) && self.clear_of_walls(percept.position, world)
            });
        }
        // Moves the contact predictor rates likely to meet an obstacle, unless none is left.
        if let Some(t) = self.params.contact_blend_threshold {
            let group_world = |a: usize| world_action(group, id.element, a);
            let safe: [bool; ACTIONS] = std::array::from_fn(|a| {
                allowed[a] && (a == WAIT || self.contact_risk(group_world(a)) <= t)
            });
            if safe.iter().enumerate().any(|(a, &ok)| ok && a != WAIT) {
                allowed = safe;
            }
        }
        self.execution.waiting_only = allowed.iter().enumerate().all(|(a, &ok)| ok == (a == WAIT));
        if self.execution.waiting_only && self.params.unfiltered_when_cornered {
            // Cornered: the rules leave only waiting; the policies' danger state decides.
            allowed = [true; ACTIONS];
        }
        // `allowed` has an entry per action, so the blend has a best one.
        let canonical = blend_among(&members, state, &allowed).unwrap_or(WAIT);
        command(&library, &id, canonical)
    }

    fn stats(&self) -> ControllerStats {
        self.stats
    }

    fn explain(&self) -> Option<Decision> {
        Some(self.memo.decision(&self.library, self.counters))
    }
}

/// A library of one open-space landmark and no capabilities, for tests: in any context the
/// agent identifies that landmark, nothing serves a predicate, and it heads along the guidance.
#[cfg(test)]
pub(crate) fn open_space_library(spec: &ExperimentSpec) -> CapabilityLibrary {
    use templar::context::{ContextSet, RawLandmark};

    let rays = spec.sensors.rays;
    let raw = RawLandmark {
        prototype: vec![1.0; rays],
        fine: vec![vec![1.0; rays]],
        units: vec![0],
        samples: 1,
    };
    let ring = crate::ring::square_ring(rays).expect("a ring of the default rays");
    let contexts = ContextSet::build(vec![raw], ring, 0.0).expect("one landmark");
    let names = ["East", "North", "West", "South"]
        .map(String::from)
        .to_vec();
    CapabilityLibrary::new(serde_json::Value::Null, contexts, names)
}
