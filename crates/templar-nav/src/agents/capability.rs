//! The paper's myopic capability agent (section 5).
//!
//! Each step it observes the 32 ranges, identifies the context (eq. 2: landmark `L`, element `g`,
//! distance `d`), takes the applicable capabilities (eq. 3) and scores each world predicate `p`
//! served in that context (by `L`'s canonical capability for `g.p`) with the guiding heuristic
//! `(1 - delta) * cos(p, guidance)`, keeping only positive scores. The best capability's greedy
//! canonical action at the fine state is executed in the world as `g^-1.a~`.
//!
//! # Commitment (option semantics)
//!
//! With `commit` on a chosen world predicate is kept, re-served each step by the
//! capability of the current context, until one of: its predicate holds (displacement `D` along
//! it since the choice), its step budget runs out, the current context does not serve it, or its
//! heuristic score is no longer positive. Committing to the *world* predicate rather than to one
//! capability is what makes it an option: the context changes almost every step as the agent
//! moves, so a commitment that ended with the context would end at once. It is off by default:
//! it did not help (measurements: BENCHMARKS.md, "Agent design measurements").
//!
//! # Staying out of loops
//!
//! Three guards keep the scheme from looping where the learned policies are weak (what they
//! changed: BENCHMARKS.md, "Agent design measurements"):
//!
//! - *Stuck memory* (`escape_stuck`): a world action after which the agent did not move a
//!   quarter step (a move blocked by a wall, or a wait after [`WAIT_PATIENCE`] waits) is masked
//!   until it moves again; the capability then executes its best unmasked action. A static
//!   scene otherwise repeats the same observation, state and action forever.
//! - *Forward only* (`forward_only`): the capability for world predicate `p` executes its best
//!   action whose heading has no component against `p`, which breaks the two-step oscillations
//!   between capabilities whose policies step back and forth.
//! - *Watchdog* (`watchdog_steps`, 40): when the static-map distance to the goal has not reached
//!   a new minimum for that many steps, the agent follows the guidance directly for as many
//!   steps (counted as fallback steps), then returns to its capabilities.
//!
//! # Final capability
//!
//! When the goal is closer than the sensor range, the static-map path to it is the straight line
//! (the guidance distance equals the Euclidean one) and the rays toward it read beyond the goal's
//! distance (line of sight in the observation), the agent heads straight at it with speed
//! `min(1, distance / step)`: "g must appear as the output of a capability" (section 6).
//!
//! # Danger hands over to the capabilities
//!
//! The final capability walks a straight line blind to obstacles. With `learned_in_danger` on
//! (the default), it does not apply while the motion class reports a near danger (an obstacle
//! within [`crate::motion::NEAR_RANGE`]): the capabilities act, their policies at the danger
//! state deciding how to get out of the way. Nothing here says how to avoid, only which policy
//! acts. (Handing over at every danger, or also instead of the guidance fallback, or lifting
//! `forward_only` in danger, gained less and cost more path length: BENCHMARKS.md.)
//!
//! `learned_fallback_in_danger` (off): at a near danger where no capability serves the
//! guidance, the landmark's capability whose policy values the danger state highest acts
//! instead of the blind guidance walk. On the paper library it changed nothing measurable
//! (400 validation worlds, 3 seeds); on libraries learned with a collision penalty of -3 or -4
//! it bought about 8 points of collision-free episodes for about 16 of median path error
//! (issue 11 note).
//!
//! # Walls of the static map
//!
//! The guidance plans on the static map, so the agent knows its walls: with `wall_reach` (1.5
//! steps by default) the executed capability's actions whose swept disc would reach a wall are
//! masked like stuck ones (unless every action would be). The fine states blur a wall between
//! rays; obstacles are left to the policies. A move the sweep passes may still graze a wall
//! once the heading noise acts: with `wall_risk` ([`crate::wall_risk`], on in
//! [`CapabilityParams::with_contact`]) the mask passes only moves whose probability of a wall
//! this step is at most it (the least risky ones where none is), and the fallback and the final
//! approach heed it too.
//!
//! # The learned contact predicate
//!
//! With a contact predictor attached ([`CapabilityAgent::with_contact_model`], a
//! [`ContactModel`]: `P(contact within 2 steps | moving along heading a)`, learned from rollouts
//! among moving obstacles) the agent can rate each world action by it, in the three places
//! where it acts: the executed capability (a threshold on its actions, a weight against its
//! values, its backward moves where no forward one is safe), the fallback along the guidance
//! and the final approach (the heading nearest the direction among those rated at most a
//! threshold). Waiting is rated by the waiting table ([`CapabilityAgent::with_wait_contact_model`]).
//! All of it is off by default; [`CapabilityParams::with_contact`] is the setting that paid
//! (BENCHMARKS.md, "The capability agent and the learned contact predicate" and "The capability
//! agent's detours").
//!
//! # Progress among the policy's moves
//!
//! The guiding heuristic chooses the predicate; the policy then executes its greedy action, and
//! at a danger state (shared by every place of the landmark, blind to the goal) that is often a
//! move across or away from the guidance where the values of many moves are alike: most of the
//! path beyond `L*` is such moves. With `progress_weight` (off by default, on in
//! [`CapabilityParams::with_contact`]) the executed capability's values, scaled to their
//! state's span, gain that weight times each heading's cosine with the guidance, so the
//! learned values still bar what they rate poorly and the heuristic picks among the rest.
//! Alone it trades collisions for path length; with the contact predicate's threshold it does
//! not.
//!
//! Unfamiliar observations (`d >= tau`) still use the closest context and are counted in
//! [`ControllerStats::unfamiliar_steps`]. Nothing is learned on test worlds unless a
//! [`LifelongLearner`] is attached.

use std::sync::Arc;

use glam::Vec2;
use serde::{Deserialize, Serialize};
use templar::capability::world_action;
use templar::context::{DomainMismatch, Identification};
use templar::library::CapabilityLibrary;
use templar::policy::TabularPolicy;
use thiserror::Error;

use crate::actions::command as action_command;
use crate::contact::{ContactModel, ContactTracker};
use crate::episode::{Action, Controller, ControllerStats, Percept, Privileged};
use crate::experiment::ExperimentSpec;
use crate::lifelong::{LifelongLearner, LifelongReport};
use crate::motion::{self, MotionTracker};
use crate::ring::{ACTIONS, HEADINGS, PREDICATES, WAIT, heading_vector, predicate_vector};
use crate::sensors::RangeSensor;
use crate::trace::{Decision, DecisionMemo};
use crate::wall_risk::WallRisk;
use crate::world::World;

/// The agent's name in result files.
pub const NAME: &str = "capability";
/// The ablation without the `(1 - delta)` weight.
pub const NAME_NO_DELTA: &str = "capability-no-delta";

/// Why a library cannot drive an agent of this domain.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum AgentError {
    /// The library was learned for other actions or predicates than the navigation
    /// domain's, or for another ray count than the spec's.
    #[error("library: {0}")]
    Fit(#[from] DomainMismatch),
}

/// Checks that `library` was learned for this domain and `spec`'s sensor ring.
pub fn check_library(library: &CapabilityLibrary, spec: &ExperimentSpec) -> Result<(), AgentError> {
    Ok(library
        .contexts
        .check_fit(ACTIONS, PREDICATES, spec.sensors.rays)?)
}

/// Options of the capability agent.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct CapabilityParams {
    /// Score without the `(1 - delta)` weight (the `capability-no-delta` ablation).
    pub without_delta: bool,
    /// Keep a chosen predicate as an option (see the module docs) instead of re-choosing every
    /// step; off by default (it did not measurably help).
    pub commit: bool,
    /// Mask the world actions that left the agent where it was (blocked moves, and waits after
    /// [`WAIT_PATIENCE`] steps) until it moves again (see the module docs).
    pub escape_stuck: bool,
    /// Execute only the capability's actions that do not move against its world predicate.
    pub forward_only: bool,
    /// Steps without a new best static-map distance to the goal after which the agent follows
    /// the guidance directly for as many steps (see the module docs); `None`: never.
    pub watchdog_steps: Option<usize>,
    /// With a near danger perceived, let the capabilities act instead of the final capability (see
    /// the module docs).
    pub learned_in_danger: bool,
    /// With a near danger perceived and no capability serving the guidance, execute the
    /// landmark's capability whose policy values the danger state highest, among those whose
    /// world predicate makes at least this cosine with the guidance, instead of walking the
    /// guidance blind (see the module docs); `None`: walk it.
    pub learned_fallback_in_danger: Option<f32>,
    /// Fraction of a step over which the disc swept by the executed capability's action must
    /// clear the static map's walls (the map the guidance plans on; the policies' fine states
    /// blur walls between rays), unless that masks every action; `None`: no such mask. 1.5
    /// (1000 validation worlds, paper library, seeds 2012 / 2013; collision-free %, median
    /// path error %): `None` 58.1, 33.3 / 52.3, 44.4; 1.0 61.6, 33.3 / 57.2, 44.6; 1.5 62.0,
    /// 33.4 / 57.9, 44.9; 2.0 61.5, 33.7 / 57.8, 45.6 (BENCHMARKS.md, "The agents at a danger").
    pub wall_reach: Option<f32>,
    /// With [`CapabilityParams::wall_reach`], the largest probability that a move meets a wall
    /// this step under the agent's heading and step noise ([`crate::wall_risk`]) for the wall
    /// mask to pass it; where no move passes, the least risky ones do, not every move. `None`:
    /// the nominal sweep alone.
    pub wall_risk: Option<f32>,
    /// With [`CapabilityParams::wall_risk`], the final approach and the fallback along the
    /// guidance heed it too: the final capability yields to the capabilities, the fallback
    /// takes the heading nearest the guidance among those the mask passes.
    pub wall_risk_everywhere: bool,
    /// With [`CapabilityParams::wall_risk`], the steps without a new least static-map distance
    /// to the goal after which the mask passes moves of risk up to
    /// [`CapabilityParams::wall_risk_relaxed`] until the next one: where the shortest path
    /// grazes a wall's corner, the pass the noise makes risky is still taken.
    pub wall_risk_patience: usize,
    /// See [`CapabilityParams::wall_risk_patience`].
    pub wall_risk_relaxed: f32,
    /// With a contact predictor ([`CapabilityAgent::with_contact_model`]), the executed
    /// capability takes only actions whose learned contact probability is at most this, unless
    /// no move is left (waiting is rated by the waiting table, or kept without one); `None`:
    /// not filtered.
    pub contact_threshold: Option<f32>,
    /// With a contact predictor, the fallback along the guidance (and the watchdog's walk)
    /// heads along the heading nearest the guidance whose learned contact probability is at
    /// most this, or waits where the waiting table rates waiting so, or else walks the guidance
    /// as without it; `None`: walks the guidance.
    pub contact_fallback_threshold: Option<f32>,
    /// The same for the final capability's straight approach to the goal in sight.
    pub contact_final_threshold: Option<f32>,
    /// Where [`CapabilityParams::contact_threshold`] leaves no action of the executed
    /// capability, its actions against its predicate (barred by `forward_only`) rated at most
    /// the threshold are taken instead.
    pub contact_backward: bool,
    /// Where a threshold above rates the action the agent would take a contact, it waits if
    /// the waiting table rates waiting at most the threshold (waiting adds no path length),
    /// before it looks for another move.
    pub contact_wait_first: bool,
    /// With a contact predictor, each choice above loses this times its learned contact
    /// probability: the executed capability's action values (scaled to their state's span), the
    /// fallback's and the final approach's cosine with their direction.
    pub contact_weight: f32,
    /// The executed capability's action values (scaled to their state's span) gain this times
    /// each world heading's cosine with the guidance (waiting: 0), the guiding heuristic that
    /// chose the predicate now also weighing the policy's moves: among moves its values rate
    /// alike, the one toward the goal (see the module docs).
    pub progress_weight: f32,
}

impl Default for CapabilityParams {
    fn default() -> Self {
        Self {
            without_delta: false,
            commit: false,
            escape_stuck: true,
            forward_only: true,
            watchdog_steps: Some(40),
            learned_in_danger: true,
            learned_fallback_in_danger: None,
            wall_reach: Some(1.5),
            wall_risk: None,
            wall_risk_everywhere: false,
            wall_risk_patience: 10,
            wall_risk_relaxed: 1.0,
            contact_threshold: None,
            contact_fallback_threshold: None,
            contact_final_threshold: None,
            contact_backward: false,
            contact_wait_first: false,
            contact_weight: 0.0,
            progress_weight: 0.0,
        }
    }
}

impl CapabilityParams {
    /// The defaults with the learned contact predicate consulted where it paid on validation
    /// worlds: the executed capability takes only actions rated at most 0.1 (its backward ones
    /// where no forward one is left), its values lose 0.7 times each action's contact
    /// probability and gain 0.4 times its cosine with the guidance; the fallback along the
    /// guidance takes the heading nearest it rated at most 0.1; the wall mask, the fallback
    /// and the final approach heed the probability of a wall under the noise
    /// ([`CapabilityParams::wall_risk`], [`crate::agents::complex::WALL_RISK`]). The agent needs both tables
    /// ([`CapabilityAgent::with_contact_model`], [`CapabilityAgent::with_wait_contact_model`]):
    /// without the waiting table waiting is not penalised, and it is taken where an obstacle
    /// approaches.
    pub fn with_contact() -> Self {
        Self {
            contact_threshold: Some(0.1),
            contact_backward: true,
            contact_fallback_threshold: Some(0.1),
            contact_weight: 0.7,
            progress_weight: 0.4,
            wall_risk: Some(crate::agents::complex::WALL_RISK),
            wall_risk_everywhere: true,
            ..Self::default()
        }
    }

    fn consults_contact(&self) -> bool {
        self.contact_threshold.is_some()
            || self.contact_fallback_threshold.is_some()
            || self.contact_final_threshold.is_some()
            || self.contact_weight != 0.0
    }
}

/// Consecutive steps a capability may wait in place before waiting is masked too.
pub const WAIT_PATIENCE: usize = 3;

/// Counters beyond [`ControllerStats`], for diagnostics and reports.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct AgentCounters {
    /// Steps decided by the final capability (goal in sight).
    pub final_steps: u64,
    /// Steps on which no applicable capability scored positive, so the agent headed along the
    /// guidance directly.
    pub fallback_steps: u64,
    /// Steps at a near danger where no capability served the guidance, so the best-valued
    /// capability of the landmark acted (`learned_fallback_in_danger`).
    #[serde(default)]
    pub danger_fallback_steps: u64,
    /// Steps driven by a blend of two or more capabilities (complex agent only).
    pub simplex_steps: u64,
    /// Replans after being blocked (complex agent only).
    pub replans: u64,
    /// Steps whose identified context differed from the one the plan predicted for the place
    /// (complex agent only).
    pub unexpected_contexts: u64,
}

/// The heading and speed that drive straight at the goal, or `None` unless it is in sight
/// (see the module docs for the rule).
pub fn final_capability(percept: &Percept<'_>, max_range: f32, step_length: f32) -> Option<Action> {
    let to_goal = percept.goal - percept.position;
    let distance = to_goal.length();
    let n = percept.ranges.len();
    if n == 0 || !distance.is_finite() || distance >= max_range {
        return None;
    }
    // The walls-only path must be the straight line, or a corner is in the way.
    if percept.static_distance.is_nan() || percept.static_distance > distance * 1.001 + 1e-4 {
        return None;
    }
    if distance > 1e-6 {
        let angle = to_goal.y.atan2(to_goal.x).rem_euclid(std::f32::consts::TAU);
        let step = std::f32::consts::TAU / n as f32;
        let below = (angle / step).floor() as usize % n;
        // The two rays bracketing the goal direction must both see past the goal.
        for i in [below, (below + 1) % n] {
            if percept.ranges[i] * max_range < distance {
                return None;
            }
        }
    }
    Some(Action {
        heading: to_goal.y.atan2(to_goal.x),
        speed: if step_length > 0.0 {
            (distance / step_length).min(1.0)
        } else {
            1.0
        },
    })
}

/// The world action nearest `action`: [`WAIT`] at zero speed, else the nearest of the headings.
pub fn world_index(action: &Action) -> usize {
    if action.speed <= 0.0 || !action.heading.is_finite() {
        return WAIT;
    }
    let per = std::f32::consts::TAU / HEADINGS as f32;
    (action.heading.rem_euclid(std::f32::consts::TAU) / per).round() as usize % HEADINGS
}

/// Full speed along `direction` (the fallback when no capability applies).
pub fn heading_action(direction: Vec2) -> Action {
    if direction.length_squared() <= 0.0 {
        return action_command(WAIT);
    }
    Action {
        heading: direction.y.atan2(direction.x),
        speed: 1.0,
    }
}

/// Whether a move along world action `world` from `position` keeps a disc of `radius`, swept
/// over `reach` (metres), clear of the static map's walls `boundary` (always for waiting).
pub fn clear_of_walls(
    position: Vec2,
    world: usize,
    reach: f32,
    radius: f32,
    boundary: &[Vec2],
) -> bool {
    world >= HEADINGS || {
        let end = position + heading_vector(world) * reach;
        crate::geometry::swept_disc_clear_of_walls(position, end, radius, boundary)
    }
}

/// The blend of a simplex's members restricted to the canonical actions with `allowed[a]`:
/// the one the training's joint rollouts execute.
pub use templar::policy::blend_among;

/// The world action of canonical action `canonical` under identification `id`, as a command.
pub fn command(library: &CapabilityLibrary, id: &Identification, canonical: usize) -> Action {
    let world = world_action(library.contexts.group(), id.element, canonical).unwrap_or(WAIT);
    action_command(world)
}

/// The action among `allowed` (every one if none is) of highest value in `values`, scaled to
/// their span as [`blend_among`] does, less `penalty(a)`; ties to the lowest action.
fn penalised_greedy(values: &[f32], allowed: &[bool], penalty: impl Fn(usize) -> f32) -> usize {
    let lo = values.iter().copied().fold(f32::INFINITY, f32::min);
    let hi = values.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    let span = hi - lo;
    let any = allowed.iter().any(|&a| a);
    let mut best: Option<(usize, f32)> = None;
    for (a, &v) in values.iter().enumerate() {
        if any && !allowed.get(a).copied().unwrap_or(false) {
            continue;
        }
        let scaled = if span > 0.0 { (v - lo) / span } else { 0.5 };
        let s = scaled - penalty(a);
        if best.is_none_or(|(_, b)| s > b) {
            best = Some((a, s));
        }
    }
    best.map_or(WAIT, |(a, _)| a)
}

/// World actions that left the agent where it was, since it last moved.
#[derive(Debug, Clone, Copy, Default)]
struct StuckMemory {
    last_position: Option<Vec2>,
    last_action: Option<usize>,
    waits: usize,
    masked: [bool; ACTIONS],
}

impl StuckMemory {
    /// Records where the previous action led: masks it when the agent stayed (a wait only after
    /// [`WAIT_PATIENCE`] of them), clears the mask when it moved a quarter step or more.
    fn observe(&mut self, position: Vec2, step_length: f32) {
        let moved = self
            .last_position
            .is_none_or(|p| p.distance(position) >= 0.25 * step_length);
        self.last_position = Some(position);
        if moved {
            self.masked = [false; ACTIONS];
            self.waits = 0;
            return;
        }
        match self.last_action {
            Some(WAIT) => {
                self.waits += 1;
                if self.waits >= WAIT_PATIENCE {
                    self.masked[WAIT] = true;
                }
            }
            Some(a) if a < ACTIONS => self.masked[a] = true,
            _ => {}
        }
        if self.masked.iter().all(|&m| m) {
            self.masked = [false; ACTIONS];
        }
    }
}

struct Commitment {
    predicate: usize,
    origin: Vec2,
    steps: usize,
}

/// The myopic capability agent (see the module docs).
pub struct CapabilityAgent {
    library: Arc<CapabilityLibrary>,
    params: CapabilityParams,
    max_range: f32,
    step_length: f32,
    radius: f32,
    boundary: Vec<Vec2>,
    displacement: f32,
    budget: usize,
    commitment: Option<Commitment>,
    stuck: StuckMemory,
    best_distance: f32,
    since_best: usize,
    watchdog_left: usize,
    stats: ControllerStats,
    counters: AgentCounters,
    lifelong: Option<LifelongLearner>,
    walls_sensor: Option<RangeSensor>,
    walls: Vec<f32>,
    motion: MotionTracker,
    contact: Option<Arc<ContactModel>>,
    wait_contact: Option<Arc<ContactModel>>,
    contact_tracker: ContactTracker,
    wall_model: WallRisk,
    /// The headings the wall mask passes at this step's position (with `wall_risk`).
    wall_filter: Option<(Vec2, [bool; HEADINGS])>,
    /// The least static-map distance to the goal so far, and the steps since it was reached
    /// (for [`CapabilityParams::wall_risk_patience`]).
    wall_best: (f32, usize),
    memo: DecisionMemo,
}

impl CapabilityAgent {
    /// The agent acting from `library` in the domain of `spec`.
    pub fn new(
        library: Arc<CapabilityLibrary>,
        spec: &ExperimentSpec,
        params: CapabilityParams,
    ) -> Result<Self, AgentError> {
        check_library(&library, spec)?;
        Ok(Self {
            library,
            params,
            max_range: spec.sensors.max_range,
            step_length: spec.agent.step_length,
            radius: spec.agent.radius,
            boundary: Vec::new(),
            displacement: spec.goals.displacement,
            budget: spec.training.step_budget,
            commitment: None,
            stuck: StuckMemory::default(),
            best_distance: f32::INFINITY,
            since_best: 0,
            watchdog_left: 0,
            stats: ControllerStats::default(),
            counters: AgentCounters::default(),
            lifelong: None,
            walls_sensor: None,
            walls: Vec::new(),
            motion: MotionTracker::default(),
            contact: None,
            wait_contact: None,
            contact_tracker: ContactTracker::default(),
            wall_model: WallRisk::new(&spec.agent),
            wall_filter: None,
            wall_best: (f32::INFINITY, 0),
            memo: DecisionMemo::default(),
        })
    }

    /// The agent rating its moves by `model`'s learned contact probability too, where its
    /// params say ([`CapabilityParams::contact_threshold`] and the fields after it).
    pub fn with_contact_model(mut self, model: Arc<ContactModel>) -> Self {
        self.contact = Some(model);
        self
    }

    /// Waiting rated by `model` (a [`ContactModel::wait`] table), subject to the same
    /// thresholds and weight as the moves.
    pub fn with_wait_contact_model(mut self, model: Arc<ContactModel>) -> Self {
        self.wait_contact = Some(model);
        self
    }

    /// The learned probability that world action `a` meets an obstacle soon; `None` without a
    /// predictor, and for waiting without a waiting table.
    fn contact_risk(&self, a: usize) -> Option<f32> {
        let model = if a < HEADINGS {
            self.contact.as_deref()?
        } else {
            self.contact.as_ref().and(self.wait_contact.as_deref())?
        };
        let f = self
            .contact_tracker
            .features(a, self.radius, self.step_length);
        Some(model.probability(&f))
    }

    /// Whether world action `world` from `position` passes the wall mask: its disc swept over
    /// [`CapabilityParams::wall_reach`] clears the walls, or, with
    /// [`CapabilityParams::wall_risk`], the noise-aware filter passes it (always for waiting,
    /// with no reach set, or before `reset`).
    fn walls_open(&self, position: Vec2, world: usize) -> bool {
        if let Some((at, open)) = self.wall_filter.as_ref()
            && *at == position
            && world < HEADINGS
        {
            return open[world];
        }
        self.params.wall_reach.is_none_or(|r| {
            self.boundary.is_empty()
                || clear_of_walls(
                    position,
                    world,
                    r * self.step_length,
                    self.radius,
                    &self.boundary,
                )
        })
    }

    /// With [`CapabilityParams::wall_risk`], the world headings the noise-aware wall mask
    /// passes at `position` ([`WallRisk::open_headings`]).
    /// `in_force` false: the relaxed threshold ([`CapabilityParams::wall_risk_patience`]).
    fn open_headings(&self, position: Vec2, in_force: bool) -> Option<(Vec2, [bool; HEADINGS])> {
        let (threshold, reach) = (self.params.wall_risk?, self.params.wall_reach?);
        let threshold = if in_force {
            threshold
        } else {
            threshold.max(self.params.wall_risk_relaxed)
        };
        if self.boundary.is_empty() {
            return None;
        }
        let reach = reach * self.step_length;
        let open = (self.wall_model).open_headings(position, reach, threshold, &self.boundary);
        Some((position, open))
    }

    /// Whether `action` from `position` keeps to [`CapabilityParams::wall_risk`] where
    /// [`CapabilityParams::wall_risk_everywhere`] asks it to (always otherwise).
    fn wall_risk_heeded(&self, position: Vec2, action: Action) -> bool {
        match self.params.wall_risk {
            Some(t) if self.params.wall_risk_everywhere && self.wall_filter.is_some() => {
                let p = (self.wall_model).probability_along(
                    position,
                    action.heading,
                    action.speed,
                    &self.boundary,
                );
                p <= t
            }
            _ => true,
        }
    }

    /// `action` (along `direction`) if its heading's learned contact probability is at most
    /// `threshold`; else the heading that best keeps to `direction` among those that are
    /// (unmasked, clear of the walls), or waiting if it is; else `action`. Every candidate loses
    /// [`CapabilityParams::contact_weight`] times its probability.
    fn contact_safe(
        &self,
        action: Action,
        direction: Vec2,
        threshold: Option<f32>,
        position: Vec2,
    ) -> Action {
        let (Some(t), Some(_)) = (threshold, self.contact.as_ref()) else {
            return action;
        };
        let w = self.params.contact_weight;
        let risk = |a: usize| self.contact_risk(a).unwrap_or(0.0);
        let index = world_index(&action);
        if index >= HEADINGS || (risk(index) <= t && w == 0.0) {
            return action;
        }
        if self.params.contact_wait_first && risk(index) > t && self.may_wait(t) {
            return action_command(WAIT);
        }
        let open = |h: usize| !self.stuck.masked[h] && self.walls_open(position, h);
        let score = |h: usize| heading_vector(h).dot(direction) - w * risk(h);
        // The action itself, at its own heading's score, unless it is rated too risky.
        let own = (risk(index) <= t).then(|| (None, score(index)));
        let others = (0..HEADINGS)
            .filter(|&h| h != index && open(h) && risk(h) <= t)
            .map(|h| (Some(h), score(h)));
        // Ties keep the action itself, then the lowest heading.
        let best = own
            .into_iter()
            .chain(others)
            .fold(None::<(Option<usize>, f32)>, |best, c| match best {
                Some(b) if b.1 >= c.1 => Some(b),
                _ => Some(c),
            });
        match best {
            Some((None, _)) => action,
            Some((Some(h), _)) => action_command(h),
            None if self.may_wait(t) => action_command(WAIT),
            None => action,
        }
    }

    /// Whether waiting is unmasked and the waiting table rates it at most `threshold`.
    fn may_wait(&self, threshold: f32) -> bool {
        !self.stuck.masked[WAIT] && self.contact_risk(WAIT).is_some_and(|r| r <= threshold)
    }

    /// Learns new contexts from observations that stay unfamiliar (`--lifelong`).
    pub fn with_lifelong(mut self, learner: LifelongLearner) -> Self {
        self.lifelong = Some(learner);
        self
    }

    /// The counters of the current episode.
    pub fn counters(&self) -> AgentCounters {
        self.counters
    }

    /// What lifelong learning added so far (`None` when it is off).
    pub fn lifelong_report(&self) -> Option<LifelongReport> {
        self.lifelong.as_ref().map(LifelongLearner::report)
    }

    /// The library the agent acts from (grown by lifelong learning, if on).
    pub fn library(&self) -> &CapabilityLibrary {
        &self.library
    }

    fn score(&self, capability: usize, predicate: usize, guidance: Vec2) -> f32 {
        let cosine = predicate_vector(predicate).dot(guidance);
        let weight = if self.params.without_delta {
            1.0
        } else {
            self.library
                .capabilities
                .get(capability)
                .map_or(0.0, |c| (1.0 - c.delta()) as f32)
        };
        weight * cosine
    }

    /// The best world predicate served in context `id`, with its capability, if any scores
    /// positive.
    fn choose(&self, id: &Identification, guidance: Vec2) -> Option<(usize, usize)> {
        self.best_served(id, |p, c| {
            let s = self.score(c, p, guidance);
            (s > 0.0).then_some(s)
        })
    }

    /// The world predicate served in context `id`, with its capability, of highest
    /// `rate(predicate, capability)` among those rated (`Some`); ties to the lowest predicate.
    fn best_served(
        &self,
        id: &Identification,
        rate: impl Fn(usize, usize) -> Option<f32>,
    ) -> Option<(usize, usize)> {
        let group = self.library.contexts.group();
        let mut best: Option<(usize, usize, f32)> = None;
        for p in 0..PREDICATES {
            let Some(c) = self.library.capabilities.serving(id, p, group) else {
                continue;
            };
            let Some(r) = rate(p, c) else {
                continue;
            };
            if best.is_none_or(|(_, _, b)| r > b) {
                best = Some((p, c, r));
            }
        }
        best.map(|(p, c, _)| (p, c))
    }

    /// The capability that continues the commitment, if it still holds in context `id`.
    fn continue_commitment(
        &mut self,
        id: &Identification,
        position: Vec2,
        guidance: Vec2,
    ) -> Option<usize> {
        let commitment = self.commitment.as_ref()?;
        let p = commitment.predicate;
        let done = (position - commitment.origin).dot(predicate_vector(p)) >= self.displacement
            || commitment.steps >= self.budget;
        let c = self
            .library
            .capabilities
            .serving(id, p, self.library.contexts.group());
        match c {
            Some(c) if !done && self.score(c, p, guidance) > 0.0 => Some(c),
            _ => {
                self.commitment = None;
                None
            }
        }
    }

    /// Whether the static-map distance to the goal stopped improving for `watchdog_steps`;
    /// then (and for as many steps after) the agent follows the guidance directly.
    fn watchdog(&mut self, static_distance: f32) -> bool {
        let Some(limit) = self.params.watchdog_steps.filter(|&l| l > 0) else {
            return false;
        };
        if self.watchdog_left > 0 {
            self.watchdog_left -= 1;
            return true;
        }
        if static_distance.is_finite() && static_distance < self.best_distance - 1e-3 {
            self.best_distance = static_distance;
            self.since_best = 0;
            return false;
        }
        self.since_best += 1;
        if self.since_best >= limit {
            self.since_best = 0;
            // The guidance leg counts as the new reference, so the watchdog can fire again.
            self.best_distance = f32::INFINITY;
            self.watchdog_left = limit;
            return true;
        }
        false
    }

    /// Full speed along `direction`, or along the unmasked world heading nearest it; with a
    /// contact predictor, see [`CapabilityParams::contact_fallback_threshold`].
    fn guided(&self, direction: Vec2, position: Vec2) -> Action {
        let mut action = self.unmasked_heading(direction);
        if !self.wall_risk_heeded(position, action) {
            action = (0..HEADINGS)
                .filter(|&h| !self.stuck.masked[h] && self.walls_open(position, h))
                .max_by(|&a, &b| {
                    heading_vector(a)
                        .dot(direction)
                        .total_cmp(&heading_vector(b).dot(direction))
                })
                .map_or(action, action_command);
        }
        self.contact_safe(
            action,
            direction,
            self.params.contact_fallback_threshold,
            position,
        )
    }

    /// Full speed along `direction`, or along the unmasked world heading nearest it.
    fn unmasked_heading(&self, direction: Vec2) -> Action {
        let action = heading_action(direction);
        let index = world_index(&action);
        if !self.stuck.masked[index] {
            return action;
        }
        (0..HEADINGS)
            .filter(|&h| !self.stuck.masked[h])
            .max_by(|&a, &b| {
                heading_vector(a)
                    .dot(direction)
                    .total_cmp(&heading_vector(b).dot(direction))
            })
            .map_or(action, action_command)
    }

    fn decide(&mut self, percept: &Percept<'_>) -> Action {
        let in_danger = self.params.learned_in_danger && self.motion.near_danger();
        let (best, since) = &mut self.wall_best;
        if percept.static_distance < *best - 1e-3 {
            *best = percept.static_distance;
            *since = 0;
        } else {
            *since += 1;
        }
        let in_force = *since < self.params.wall_risk_patience;
        self.wall_filter = self.open_headings(percept.position, in_force);
        if let Some(action) = final_capability(percept, self.max_range, self.step_length)
            && !self.stuck.masked[world_index(&action)]
            && !in_danger
            && self.wall_risk_heeded(percept.position, action)
        {
            self.counters.final_steps += 1;
            self.commitment = None;
            let to_goal = (percept.goal - percept.position).normalize_or_zero();
            let threshold = self.params.contact_final_threshold;
            return self.contact_safe(action, to_goal, threshold, percept.position);
        }
        let guidance = if percept.guidance.length_squared() > 0.0 {
            percept.guidance
        } else {
            (percept.goal - percept.position).normalize_or_zero()
        };
        if self.watchdog(percept.static_distance) {
            self.counters.fallback_steps += 1;
            self.commitment = None;
            return self.guided(guidance, percept.position);
        }
        let Ok(id) = self.library.contexts.identify(percept.ranges) else {
            self.counters.fallback_steps += 1;
            return self.guided(guidance, percept.position);
        };
        self.memo.identification = Some(id);
        if !id.familiar {
            self.stats.unfamiliar_steps += 1;
        }
        self.observe_lifelong(percept.ranges, &id);
        let continued = if self.params.commit {
            self.continue_commitment(&id, percept.position, guidance)
                .zip(self.commitment.as_ref().map(|c| c.predicate))
        } else {
            None
        };
        let (capability, predicate) = match continued {
            Some(chosen) => chosen,
            None => {
                let Some((p, c)) = self.choose(&id, guidance) else {
                    if let Some(min_cos) = self.params.learned_fallback_in_danger
                        && in_danger
                        && let Some((p, c)) =
                            self.best_valued(&id, percept.ranges, guidance, min_cos)
                    {
                        self.counters.danger_fallback_steps += 1;
                        self.commitment = None;
                        return self.execute(&id, c, p, percept.ranges, percept.position, guidance);
                    }
                    self.counters.fallback_steps += 1;
                    return self.guided(guidance, percept.position);
                };
                self.stats.decisions += 1;
                self.commitment = Some(Commitment {
                    predicate: p,
                    origin: percept.position,
                    steps: 0,
                });
                (c, p)
            }
        };
        if let Some(commitment) = self.commitment.as_mut() {
            commitment.steps += 1;
        }
        self.execute(
            &id,
            capability,
            predicate,
            percept.ranges,
            percept.position,
            guidance,
        )
    }

    /// The fine state of `policy` at this observation; `None` (a library inconsistency) if
    /// it falls outside the policy.
    fn fine_state(
        &self,
        id: &Identification,
        ranges: &[f32],
        policy: &TabularPolicy,
    ) -> Option<usize> {
        let class = self.motion.class(self.library.contexts.group(), id.element);
        motion::fine_state(&self.library.contexts, id, ranges, class, policy.states())
            .ok()
            .filter(|&s| s < policy.states())
    }

    /// The capability of the landmark whose policy values the current (danger) state highest,
    /// with its world predicate, among those whose predicate makes at least `min_cos` with the
    /// guidance: at a near danger the learned values say which policy gets out of it best.
    fn best_valued(
        &self,
        id: &Identification,
        ranges: &[f32],
        guidance: Vec2,
        min_cos: f32,
    ) -> Option<(usize, usize)> {
        self.best_served(id, |p, c| {
            if predicate_vector(p).dot(guidance) < min_cos {
                return None;
            }
            let policy = &self.library.capabilities.get(c)?.policy;
            let state = self.fine_state(id, ranges, policy)?;
            Some(
                policy
                    .values(state)
                    .iter()
                    .copied()
                    .fold(f32::NEG_INFINITY, f32::max),
            )
        })
    }

    /// Executes `capability` (serving world predicate `predicate`) at this observation: its
    /// best action among those neither masked as stuck nor (with `forward_only`) against the
    /// predicate.
    fn execute(
        &mut self,
        id: &Identification,
        capability: usize,
        predicate: usize,
        ranges: &[f32],
        position: Vec2,
        guidance: Vec2,
    ) -> Action {
        self.memo.chosen.push(capability);
        let Some(policy) = self.library.capabilities.get(capability).map(|c| &c.policy) else {
            self.counters.fallback_steps += 1;
            return self.guided(guidance, position);
        };
        // The identification is the library's and the policy its landmark's, so the state is in
        // range; were it not, the guidance is followed (counted) rather than a made-up state.
        let Some(state) = self.fine_state(id, ranges, policy) else {
            debug_assert!(false, "fine state outside the capability's policy");
            self.counters.fallback_steps += 1;
            return self.guided(guidance, position);
        };
        let group = self.library.contexts.group();
        let forward = predicate_vector(predicate);
        let mut allowed = [true; ACTIONS];
        for (a, slot) in allowed.iter_mut().enumerate() {
            let world = world_action(group, id.element, a).unwrap_or(WAIT);
            let backwards = self.params.forward_only
                && world < HEADINGS
                && heading_vector(world).dot(forward) < -1e-3;
            *slot = !self.stuck.masked[world] && !backwards;
        }
        if self.params.wall_reach.is_some() && !self.boundary.is_empty() {
            let open: [bool; ACTIONS] = std::array::from_fn(|a| {
                let world = world_action(group, id.element, a).unwrap_or(WAIT);
                allowed[a] && self.walls_open(position, world)
            });
            if open.iter().any(|&ok| ok) {
                allowed = open;
            } else if self.wall_filter.is_some() {
                // None passes the noise-aware filter: the moves it passes (the least risky
                // ones, if it must), against the predicate too, not a move into the wall.
                allowed = std::array::from_fn(|a| {
                    let world = world_action(group, id.element, a).unwrap_or(WAIT);
                    world < HEADINGS
                        && !self.stuck.masked[world]
                        && self.walls_open(position, world)
                });
            }
        }
        let world = |a: usize| world_action(group, id.element, a).unwrap_or(WAIT);
        if let Some(t) = self.params.contact_threshold
            && self.contact.is_some()
        {
            if self.params.contact_wait_first && self.may_wait(t) {
                // `allowed` has an entry per action, so the blend has a best one.
                let preferred = blend_among(&[(policy, 1.0)], state, &allowed).unwrap_or(WAIT);
                if self.contact_risk(world(preferred)).is_some_and(|r| r > t) {
                    return action_command(WAIT);
                }
            }
            let rated = |a: usize| self.contact_risk(world(a)).is_none_or(|r| r <= t);
            // A move, or waiting rated by the waiting table.
            let any_rated = |set: &[bool; ACTIONS]| {
                (0..ACTIONS).any(|a| set[a] && self.contact_risk(world(a)).is_some())
            };
            let safe: [bool; ACTIONS] = std::array::from_fn(|a| allowed[a] && rated(a));
            if any_rated(&safe) {
                allowed = safe;
            } else if self.params.contact_backward {
                let wider: [bool; ACTIONS] = std::array::from_fn(|a| {
                    let world = world(a);
                    !self.stuck.masked[world] && rated(a) && self.walls_open(position, world)
                });
                if any_rated(&wider) {
                    allowed = wider;
                }
            }
        }
        let w = if self.contact.is_some() {
            self.params.contact_weight
        } else {
            0.0
        };
        let b = self.params.progress_weight;
        let canonical = if w != 0.0 || b != 0.0 {
            let risk: [f32; ACTIONS] = std::array::from_fn(|a| {
                (w != 0.0)
                    .then(|| self.contact_risk(world(a)))
                    .flatten()
                    .unwrap_or(0.0)
            });
            let direction = guidance.normalize_or_zero();
            let progress: [f32; ACTIONS] = std::array::from_fn(|a| {
                let world = world(a);
                if world < HEADINGS {
                    heading_vector(world).dot(direction)
                } else {
                    0.0
                }
            });
            penalised_greedy(policy.values(state), &allowed, |a| {
                w * risk[a] - b * progress[a]
            })
        } else if allowed.iter().all(|&a| a) {
            policy.greedy(state)
        } else {
            // `allowed` has an entry per action, so the blend has a best one.
            blend_among(&[(policy, 1.0)], state, &allowed).unwrap_or(WAIT)
        };
        command(&self.library, id, canonical)
    }

    fn observe_lifelong(&mut self, ranges: &[f32], id: &Identification) {
        let Some(learner) = self.lifelong.as_mut() else {
            return;
        };
        if learner.wants_to_learn(ranges, id) {
            let library = Arc::make_mut(&mut self.library);
            learner.learn(library);
        }
    }
}

impl Controller for CapabilityAgent {
    fn name(&self) -> &str {
        if self.params.without_delta {
            NAME_NO_DELTA
        } else {
            NAME
        }
    }

    fn reset(&mut self, world: &World, _seed: u64) {
        self.boundary.clone_from(&world.boundary);
        self.walls_sensor = Some(RangeSensor::with_rays(
            &world.boundary,
            self.library.contexts.group().observation_dim(),
            self.max_range,
        ));
        self.motion.reset();
        self.contact_tracker.reset();
        self.wall_filter = None;
        self.wall_best = (f32::INFINITY, 0);
        self.commitment = None;
        self.stuck = StuckMemory::default();
        self.best_distance = f32::INFINITY;
        self.since_best = 0;
        self.watchdog_left = 0;
        self.stats = ControllerStats::default();
        self.counters = AgentCounters::default();
    }

    fn act(&mut self, percept: &Percept<'_>, _privileged: Option<&Privileged<'_>>) -> Action {
        if self.params.escape_stuck {
            self.stuck.observe(percept.position, self.step_length);
        }
        if let Some(sensor) = self.walls_sensor.as_ref() {
            self.walls.resize(sensor.rays(), 1.0);
            sensor.scan(percept.position, &[], &mut self.walls);
            (self.motion).observe(
                percept.ranges,
                &self.walls,
                percept.position,
                self.max_range,
            );
            if self.contact.is_some() && self.params.consults_contact() {
                (self.contact_tracker).observe(
                    percept.ranges,
                    &self.walls,
                    percept.position,
                    self.max_range,
                );
            }
        }
        self.memo.start(self.counters);
        let action = self.decide(percept);
        self.stuck.last_action = Some(world_index(&action));
        action
    }

    fn stats(&self) -> ControllerStats {
        self.stats
    }

    fn explain(&self) -> Option<Decision> {
        Some(self.memo.decision(&self.library, self.counters))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blocked_move_is_masked_until_the_agent_moves_again() {
        let mut memory = StuckMemory::default();
        memory.observe(Vec2::ZERO, 0.15);
        memory.last_action = Some(4);
        // Blocked: still at the same place.
        memory.observe(Vec2::ZERO, 0.15);
        assert!(memory.masked[4]);
        assert!(!memory.masked[5] && !memory.masked[WAIT]);
        memory.last_action = Some(5);
        memory.observe(Vec2::new(0.01, 0.0), 0.15);
        assert!(memory.masked[4] && memory.masked[5]);
        // A real step clears every mask.
        memory.last_action = Some(0);
        memory.observe(Vec2::new(0.15, 0.0), 0.15);
        assert_eq!(memory.masked, [false; ACTIONS]);
    }

    #[test]
    fn waiting_in_a_static_scene_is_masked_after_the_patience() {
        let mut memory = StuckMemory::default();
        memory.observe(Vec2::ONE, 0.15);
        for k in 1..=WAIT_PATIENCE {
            memory.last_action = Some(WAIT);
            memory.observe(Vec2::ONE, 0.15);
            assert_eq!(memory.masked[WAIT], k >= WAIT_PATIENCE, "after {k} waits");
        }
    }

    #[test]
    fn world_index_rounds_to_the_nearest_heading() {
        let per = std::f32::consts::TAU / HEADINGS as f32;
        let at = |heading: f32, speed: f32| world_index(&Action { heading, speed });
        assert_eq!(at(0.0, 0.0), WAIT);
        assert_eq!(at(3.0 * per + 0.4 * per, 1.0), 3);
        assert_eq!(at(-0.4 * per, 1.0), 0);
        assert_eq!(at(-per, 1.0), HEADINGS - 1);
    }

    #[test]
    fn a_contact_penalty_outweighs_a_smaller_lead_in_value_only() {
        let values = [1.0, 0.9, 0.0, 0.5];
        let all = [true; 4];
        // Scaled: 1.0, 0.9, 0.0, 0.5; action 0 loses 0.2, more than its lead of 0.1.
        assert_eq!(
            penalised_greedy(&values, &all, |a| [0.2, 0.0, 0.0, 0.0][a]),
            1
        );
        assert_eq!(
            penalised_greedy(&values, &all, |a| [0.05, 0.0, 0.0, 0.0][a]),
            0
        );
        // Only the allowed ones compete; none allowed means all do.
        let some = [false, false, true, true];
        assert_eq!(penalised_greedy(&values, &some, |_| 0.0), 3);
        assert_eq!(penalised_greedy(&values, &[false; 4], |_| 0.0), 0);
        // Equal values tie to the lowest action.
        assert_eq!(penalised_greedy(&[0.3; 4], &all, |_| 0.0), 0);
    }

    /// A contact table that rates a move risky (p ~ 0.99) when its corridor's free travel is
    /// below two steps, and safe (p ~ 0.01) otherwise.
    fn corridor_model(step: f32) -> ContactModel {
        let mut model = ContactModel::empty(crate::contact::ContactParams::default(), step);
        let per_gap = model.cells() / (model.gap_edges.len() + 1);
        let risky_bins = model.gap_edges.iter().filter(|&&e| e <= 2.0 * step).count();
        for cell in 0..model.cells() {
            model.trials[cell] = 100;
            model.contacts[cell] = if cell / per_gap < risky_bins { 100 } else { 0 };
        }
        model
    }

    use crate::geometry::square_room as room;

    /// The open-space library with one capability (context 0, predicate 0, robustness 95 of
    /// 100) whose action values are `q`.
    fn one_capability_library(spec: &ExperimentSpec, q: Vec<f32>) -> Arc<CapabilityLibrary> {
        use templar::capability::Capability;
        use templar::robustness::Robustness;
        let mut library = crate::agents::complex::open_space_library(spec);
        let policy = TabularPolicy::from_table(1, ACTIONS, q).unwrap();
        let capability = Capability::new(0, 0, policy, Robustness::new(95, 100));
        library.capabilities.insert(capability).unwrap();
        Arc::new(library)
    }

    /// The first actions of an agent with `params` (and `corridor_model` if `with_model`) in an
    /// open room where nothing serves a predicate (the fallback along the guidance acts), with
    /// the goal due East behind an obstacle 0.5 m ahead.
    fn fallback_actions(params: CapabilityParams, with_model: bool) -> Vec<Action> {
        use crate::scene::Disc;
        let spec = ExperimentSpec::default();
        let library = Arc::new(crate::agents::complex::open_space_library(&spec));
        let mut agent = CapabilityAgent::new(library, &spec, params).unwrap();
        if with_model {
            let model = corridor_model(spec.agent.step_length);
            agent = agent.with_contact_model(Arc::new(model));
        }
        let boundary = room(8.0);
        let world = World {
            seed: 3,
            boundary: boundary.clone(),
            obstacles: Vec::new(),
            start: Vec2::new(2.0, 4.0),
            goal: Vec2::new(7.0, 4.0),
        };
        agent.reset(&world, 1);
        let max_range = spec.sensors.max_range;
        // Its readings are normalised by the range, as the agent's are.
        let sensor = RangeSensor::with_rays(&boundary, spec.sensors.rays, max_range);
        let obstacle = [Disc {
            center: Vec2::new(2.5, 4.0),
            radius: 0.2,
        }];
        (0..2)
            .map(|step| {
                let ranges = sensor.scan_vec(world.start, &obstacle);
                let percept = Percept {
                    step,
                    ranges: &ranges,
                    position: world.start,
                    goal: world.goal,
                    guidance: Vec2::X,
                    static_distance: 5.0,
                };
                agent.act(&percept, None)
            })
            .collect()
    }

    #[test]
    fn the_fallback_turns_off_the_guidance_from_a_move_rated_as_a_contact() {
        // The agent stays where it is between the two scans: not counted as stuck.
        let blind = CapabilityParams {
            escape_stuck: false,
            ..CapabilityParams::default()
        };
        let walked = fallback_actions(blind, true);
        let east = |a: &Action| a.speed > 0.0 && a.heading.abs() < 1e-3;
        assert!(walked.iter().all(east), "{walked:?}");
        let params = CapabilityParams {
            contact_fallback_threshold: Some(0.1),
            ..blind
        };
        let rated = fallback_actions(params, true);
        for a in &rated {
            let h = world_index(a);
            assert!(h < HEADINGS && h != 0, "{a:?}");
            // It turns off the guidance, not back: a heading 22.5 degrees off clears the disc.
            let cos = heading_vector(h).x;
            assert!((0.5..0.95).contains(&cos), "heading {h}, cos {cos}");
        }
        // Without a model the threshold changes nothing.
        assert_eq!(fallback_actions(params, false), walked);
    }

    #[test]
    fn the_executed_capability_yields_a_move_rated_as_a_contact_to_a_nearby_safe_one() {
        use crate::scene::Disc;
        let spec = ExperimentSpec::default();
        // One capability, East, whose values are the cosine of each heading with East.
        let q = (0..ACTIONS)
            .map(|a| heading_vector(a).dot(Vec2::X))
            .collect();
        let library = one_capability_library(&spec, q);
        let boundary = room(8.0);
        let world = World {
            seed: 3,
            boundary: boundary.clone(),
            obstacles: Vec::new(),
            start: Vec2::new(2.0, 4.0),
            goal: Vec2::new(7.0, 4.0),
        };
        let sensor = RangeSensor::with_rays(&boundary, spec.sensors.rays, spec.sensors.max_range);
        let obstacle = [Disc {
            center: Vec2::new(2.5, 4.0),
            radius: 0.2,
        }];
        let ranges = sensor.scan_vec(world.start, &obstacle);
        let model = Arc::new(corridor_model(spec.agent.step_length));
        let act = |params: CapabilityParams| {
            let agent = CapabilityAgent::new(library.clone(), &spec, params).unwrap();
            let mut agent = agent.with_contact_model(model.clone());
            agent.reset(&world, 1);
            let percept = Percept {
                step: 0,
                ranges: &ranges,
                position: world.start,
                goal: world.goal,
                guidance: Vec2::X,
                static_distance: 5.0,
            };
            let first = agent.act(&percept, None);
            // Rated from the scan the agent observed (it observes only when it consults).
            let risky = |a: usize| agent.contact_risk(a).unwrap_or(0.0) > 0.5;
            (first, risky(world_index(&first)), risky(0))
        };
        let (blind, _, _) = act(CapabilityParams::default());
        assert_eq!(world_index(&blind), 0, "{blind:?}");
        let (rated, rated_risky, east_risky) = act(CapabilityParams::with_contact());
        assert!(east_risky, "East is rated a contact");
        let h = world_index(&rated);
        assert!(h < HEADINGS && h != 0 && !rated_risky, "{rated:?}");
        assert!(heading_vector(h).x > 0.5, "heading {h} keeps to East");
    }

    #[test]
    fn progress_turns_the_executed_capability_toward_the_guidance_among_moves_valued_alike() {
        let spec = ExperimentSpec::default();
        // One capability, East: every forward heading is worth 1 except heading 2 (45 degrees,
        // along the guidance below), worth 0; the rest 0 too.
        let q = (0..ACTIONS)
            .map(|a| {
                let forward = a < HEADINGS && heading_vector(a).x > 1e-3;
                if forward && a != 2 { 1.0 } else { 0.0 }
            })
            .collect();
        let library = one_capability_library(&spec, q);
        let boundary = room(30.0);
        // The goal far beyond the sensor range, so the capability acts, not the final one.
        let world = World {
            seed: 3,
            boundary: boundary.clone(),
            obstacles: Vec::new(),
            start: Vec2::new(5.0, 5.0),
            goal: Vec2::new(28.0, 28.0),
        };
        let sensor = RangeSensor::with_rays(&boundary, spec.sensors.rays, spec.sensors.max_range);
        let ranges = sensor.scan_vec(world.start, &[]);
        let guidance = heading_vector(2);
        let act = |progress_weight: f32| {
            let params = CapabilityParams {
                progress_weight,
                ..CapabilityParams::default()
            };
            let mut agent = CapabilityAgent::new(library.clone(), &spec, params).unwrap();
            agent.reset(&world, 1);
            let percept = Percept {
                step: 0,
                ranges: &ranges,
                position: world.start,
                goal: world.goal,
                guidance,
                static_distance: world.start.distance(world.goal),
            };
            let action = agent.act(&percept, None);
            assert_eq!(
                agent.counters().final_steps + agent.counters().fallback_steps,
                0
            );
            world_index(&action)
        };
        // Without progress the policy's greedy move: the lowest of the tied headings, East.
        assert_eq!(act(0.0), 0);
        // With it, the tied heading nearest the guidance (22.5 degrees off); the one along
        // the guidance stays barred by its learned value.
        assert_eq!(act(0.4), 1);
        // Weighed far above the values (1 against 20 x (1 - cos 22.5 deg) = 1.5), progress
        // overrides them.
        assert_eq!(act(20.0), 2);
    }

    #[test]
    fn a_contact_model_changes_nothing_unless_the_params_consult_it() {
        use crate::episode::{EpisodeOptions, run_episode};
        let spec = ExperimentSpec::default();
        let nav = spec.nav();
        let library = Arc::new(crate::agents::complex::open_space_library(&spec));
        let model = Arc::new(corridor_model(spec.agent.step_length));
        for seed in 0..3 {
            let world = World::generate(&nav, seed).unwrap();
            let run = |agent: &mut CapabilityAgent| {
                run_episode(&nav, &world, agent, &EpisodeOptions::default()).unwrap()
            };
            let new = || CapabilityAgent::new(library.clone(), &spec, CapabilityParams::default());
            let plain = run(&mut new().unwrap());
            let attached = run(&mut new().unwrap().with_contact_model(model.clone()));
            assert_eq!(plain, attached, "world {seed}");
        }
    }

    #[test]
    fn a_move_whose_swept_disc_reaches_a_wall_is_not_clear() {
        let square = [
            Vec2::ZERO,
            Vec2::new(4.0, 0.0),
            Vec2::new(4.0, 4.0),
            Vec2::new(0.0, 4.0),
        ];
        // 0.1 m from the West wall, a radius of 0.15 m and a reach of 0.2 m.
        let position = Vec2::new(0.25, 2.0);
        let clear = |world: usize| clear_of_walls(position, world, 0.2, 0.15, &square);
        assert!(!clear(HEADINGS / 2), "West into the wall");
        assert!(clear(0), "East away from it");
        assert!(clear(HEADINGS / 4), "North along it");
        assert!(clear(WAIT));
    }
}
