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
//! success above is multiplied by what the library's transition model learned of the option `O`
//! (capability `c`, or simplex `{c1, c2}`) from landmark `L_u` of the place left, with Laplace
//! pseudo-count 1 per outcome (`P(L' | L_u, O) = (n(L') + 1) / (N + outcomes)`; factor 1 when
//! `O` was never tried there):
//!
//! - `Available`: `success = (1 - delta_O) * sum_{L' with a capability} P(L' | L_u, O)`: the
//!   probability that after `O` the agent is in a context where some capability applies (not
//!   unfamiliar, not a landmark without capabilities), so the plan can be continued;
//! - `Predicted`: `success = (1 - delta_O) * P(L_v | L_u, O)`, `L_v` the context predicted at the
//!   place entered.
//!
//! Measured on 200 test worlds (default library): `Available` equals `Off` in success (1.000)
//! and median error (0.042), collision-free 0.330 vs 0.325; `Predicted` adds 9% collision steps
//! (the rollouts end a displacement of 1 m away, not one place on, so the predicted context is a
//! coarse target). On 1549 worlds `Available` and `Off`: success 1.000, median error 0.033,
//! collision-free 0.301. Backward Dijkstra from the goal's place
//! ([`templar::complex::planner`]) gives a universal plan: a direction at every place.
//!
//! # Execution (each step)
//!
//! 1. The final capability when the goal is in sight (as in the capability agent).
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
//! 4. Replanning: the universal plan gives a direction everywhere, so an unexpected context (the
//!    identified landmark differs from the place's predicted one; counted) simply re-derives the
//!    choice from the current context. When the agent stays blocked (moves less than a quarter
//!    step for `blocked_steps` steps), the success of the planned edge out of its place is
//!    multiplied by `blocked_success_factor`, Dijkstra is re-run, and the plan's direction
//!    (not the guidance) is followed for the next `2 * blocked_steps` steps.

use std::sync::Arc;

use glam::Vec2;
use serde::{Deserialize, Serialize};
use templar::capability::world_action;
use templar::complex::planner::{AbstractGraph, Edge, Planner};
use templar::context::Identification;
use templar::library::CapabilityLibrary;

use crate::agents::capability::{
    AgentCounters, AgentError, blend_among, check_library, command, final_capability,
    heading_action,
};
use crate::episode::{Action, Controller, ControllerStats, Percept, Privileged};
use crate::experiment::ExperimentSpec;
use crate::geometry;
use crate::ring::{ACTIONS, HEADINGS, PREDICATES, WAIT, heading_vector, predicate_vector};
use crate::sensors::RangeSensor;
use crate::world::World;

/// The agent's name in result files.
pub const NAME: &str = "complex";

/// Largest number of places along one side of the grid, so a huge world cannot exhaust memory.
pub const MAX_CELLS_PER_SIDE: usize = 400;

/// Clearance kept beside a move from the points the rays see (metres beyond the radius).
pub const SIDE_MARGIN: f32 = 0.03;

/// Largest angle (radians) between the plan's string-pulled direction and the guidance for the
/// route to count as the static shortest path's, whose exact direction is then followed.
pub const GUIDANCE_AGREEMENT: f32 = std::f32::consts::FRAC_PI_4;

/// Shrinkage of a reading (metres) below what a static scene explains that counts as noise.
pub const CLOSING_NOISE: f32 = 0.03;

/// Number of safety levels the admissible headings relax through (see
/// [`ComplexAgent`]'s `safe_headings`).
pub const SAFETY_LEVELS: usize = 3;

/// Longest gap (in steps) between the previous scan's neighbouring points that still counts as
/// one surface when predicting the static reading.
pub const CLOSING_BRIDGE_STEPS: f32 = 2.0;

/// How the learned transition likelihoods `P(next context | context, option)` weight an edge's
/// success (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum TransitionWeighting {
    /// Success from robustness and joint evidence only.
    Off,
    /// Times the probability that the option ends in a context where some capability applies.
    Available,
    /// Times the probability that the option ends in the context predicted at the next place.
    Predicted,
}

/// Laplace pseudo-count per outcome used when reading the transition model for edge weights, so
/// an outcome never observed is not impossible.
pub const TRANSITION_LAPLACE: f64 = 1.0;

/// The transition factor of an edge leaving a place of landmark `from` with the capabilities
/// `option` (a single one or a simplex) towards a place predicted as landmark `to` (see the
/// module docs); 1 without evidence or with weighting off.
pub fn transition_factor(
    library: &CapabilityLibrary,
    weighting: TransitionWeighting,
    from: usize,
    option: &[usize],
    to: usize,
) -> f64 {
    let model = &library.transitions;
    let total = model.total(from, option) as f64;
    if weighting == TransitionWeighting::Off || total <= 0.0 {
        return 1.0;
    }
    let outcomes = model.outcomes.max(library.contexts.len() + 1) as f64;
    let smoothed =
        |n: u64| (n as f64 + TRANSITION_LAPLACE) / (total + TRANSITION_LAPLACE * outcomes);
    match weighting {
        TransitionWeighting::Off => 1.0,
        TransitionWeighting::Predicted => smoothed(model.count(from, option, to)),
        TransitionWeighting::Available => (0..library.contexts.len())
            .filter(|&l| (0..PREDICATES).any(|p| library.capabilities.find(l, p).is_some()))
            .map(|l| smoothed(model.count(from, option, l)))
            .sum::<f64>()
            .min(1.0),
    }
}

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
    /// Margin (metres) beyond the radius plus two obstacle steps within which a reading puts the
    /// agent in danger: it then never waits, and moves along a heading that keeps clear of what
    /// it sees over the next steps (see [`ComplexAgent`]); `None`: no dodging.
    pub dodge_margin: Option<f32>,
    /// Whether only an approaching obstacle point (positive closing speed) puts the agent in
    /// danger; otherwise any obstacle point within the danger distance does.
    pub dodge_closing_only: bool,
    /// Whether, in danger with no safe heading of non-negative progress, the agent retreats
    /// along the safe heading of most progress (else of greatest clearance) instead of keeping
    /// the admissible headings: on 200 test worlds it doubles the collision-free episodes but
    /// makes the median path error ~0.25, so it is off by default.
    pub dodge_retreat: bool,
    /// Fraction of a full step a retreat moves (a shorter retreat adds less path length).
    pub retreat_speed: f32,
}

impl ComplexParams {
    /// The defaults with the spec's failure weight.
    pub fn from_spec(spec: &ExperimentSpec) -> Self {
        Self {
            failure_weight: spec.complex.failure_weight,
            ..Self::default()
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
            dodge_margin: Some(0.08),
            dodge_closing_only: true,
            dodge_retreat: false,
            retreat_speed: 1.0,
        }
    }
}

/// One place of the model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Place {
    /// The cell's centre.
    pub centre: Vec2,
    /// The context identified from the static scan there.
    pub identification: Identification,
}

/// The eight planned directions: `d` points at `d * 45` degrees (0 East, 1 North-East, ...).
pub fn direction_vector(d: usize) -> Vec2 {
    Vec2::from_angle(std::f32::consts::FRAC_PI_4 * (d % 8) as f32)
}

/// The world predicates a direction holds: one for an axis, two adjacent ones for a diagonal.
pub fn direction_predicates(d: usize) -> ([usize; 2], usize) {
    let d = d % 8;
    if d.is_multiple_of(2) {
        ([d / 2, d / 2], 1)
    } else {
        ([d / 2, (d / 2 + 1) % PREDICATES], 2)
    }
}

/// Places, edges and the backward plan of one world (see the module docs).
#[derive(Debug, Clone)]
pub struct PlaceModel {
    origin: Vec2,
    cell: f32,
    columns: usize,
    rows: usize,
    node_of_cell: Vec<Option<usize>>,
    places: Vec<Place>,
    planner: Option<Planner>,
    goal_node: Option<usize>,
    boundary: Vec<Vec2>,
    radius: f32,
}

impl PlaceModel {
    /// Builds the model of `world` (walls only) for `library` and plans backwards from the goal.
    pub fn build(
        library: &CapabilityLibrary,
        spec: &ExperimentSpec,
        world: &World,
        params: &ComplexParams,
    ) -> Self {
        let radius = spec.agent.radius;
        let cell = (params.cell_steps * spec.agent.step_length).max(1e-3);
        let (lo, hi) = world.boundary.iter().fold(
            (Vec2::splat(f32::INFINITY), Vec2::splat(f32::NEG_INFINITY)),
            |(lo, hi), &p| (lo.min(p), hi.max(p)),
        );
        let span = (hi - lo).max(Vec2::ZERO);
        let columns = ((span.x / cell).ceil() as usize).clamp(1, MAX_CELLS_PER_SIDE);
        let rows = ((span.y / cell).ceil() as usize).clamp(1, MAX_CELLS_PER_SIDE);
        let cell = cell.max(span.x / columns as f32).max(span.y / rows as f32);
        let sensor =
            RangeSensor::with_rays(&world.boundary, spec.sensors.rays, spec.sensors.max_range);
        let mut ranges = vec![0.0; sensor.rays()];
        let mut node_of_cell = vec![None; columns * rows];
        let mut places = Vec::new();
        for r in 0..rows {
            for c in 0..columns {
                let centre = lo + Vec2::new((c as f32 + 0.5) * cell, (r as f32 + 0.5) * cell);
                if !geometry::disc_inside_polygon(centre, radius, &world.boundary, 0.0) {
                    continue;
                }
                sensor.scan(centre, &[], &mut ranges);
                let Ok(identification) = library.contexts.identify(&ranges) else {
                    continue;
                };
                node_of_cell[r * columns + c] = Some(places.len());
                places.push(Place {
                    centre,
                    identification,
                });
            }
        }
        let mut model = Self {
            origin: lo,
            cell,
            columns,
            rows,
            node_of_cell,
            places,
            planner: None,
            goal_node: None,
            boundary: world.boundary.clone(),
            radius,
        };
        let edges = model.edges(library, world, radius, params);
        model.goal_node = model.node_at(world.goal).or_else(|| {
            // The goal's own cell may be too tight for the disc: take the nearest place.
            (0..model.places.len()).min_by(|&a, &b| {
                let da = model.places[a].centre.distance_squared(world.goal);
                let db = model.places[b].centre.distance_squared(world.goal);
                da.total_cmp(&db)
            })
        });
        if let (Some(goal), Ok(graph)) = (
            model.goal_node,
            AbstractGraph::new(model.places.len(), edges),
        ) {
            model.planner = Planner::new(graph, f64::from(params.failure_weight), &[goal]).ok();
        }
        model
    }

    fn edges(
        &self,
        library: &CapabilityLibrary,
        world: &World,
        radius: f32,
        params: &ComplexParams,
    ) -> Vec<Edge> {
        let group = library.contexts.group();
        let delta = |c: usize| library.capabilities.get(c).map_or(1.0, |c| c.delta());
        let mut edges = Vec::new();
        for r in 0..self.rows {
            for c in 0..self.columns {
                let Some(from) = self.node_of_cell[r * self.columns + c] else {
                    continue;
                };
                let place = &self.places[from];
                let served: Vec<Option<usize>> = (0..PREDICATES)
                    .map(|p| {
                        library
                            .capabilities
                            .serving(&place.identification, p, group)
                    })
                    .collect();
                for d in 0..8 {
                    let v = direction_vector(d);
                    let (dc, dr) = (v.x.round() as isize, v.y.round() as isize);
                    let (nc, nr) = (c as isize + dc, r as isize + dr);
                    if nc < 0 || nr < 0 || nc as usize >= self.columns || nr as usize >= self.rows {
                        continue;
                    }
                    let Some(to) = self.node_of_cell[nr as usize * self.columns + nc as usize]
                    else {
                        continue;
                    };
                    let ([p, q], members) = direction_predicates(d);
                    let (from_landmark, to_landmark) = (
                        place.identification.landmark,
                        self.places[to].identification.landmark,
                    );
                    let factor = |option: &[usize]| {
                        transition_factor(
                            library,
                            params.transitions,
                            from_landmark,
                            option,
                            to_landmark,
                        )
                    };
                    let success = if members == 1 {
                        served[p].map_or(f64::from(params.unserved_success), |c| {
                            (1.0 - delta(c)) * factor(&[c])
                        })
                    } else {
                        let (Some(a), Some(b)) = (served[p], served[q]) else {
                            continue;
                        };
                        let simplex = [a.min(b), a.max(b)];
                        if a == b || !library.complex.contains(&simplex) {
                            continue;
                        }
                        library
                            .joint
                            .get(&simplex)
                            .filter(|r| r.trials > 0)
                            .map_or((1.0 - delta(a)) * (1.0 - delta(b)), |r| r.success_rate())
                            * factor(&simplex)
                    };
                    if success <= 0.0 {
                        continue;
                    }
                    let target = self.places[to].centre;
                    if !geometry::swept_disc_clear_of_walls(
                        place.centre,
                        target,
                        radius,
                        &world.boundary,
                    ) {
                        continue;
                    }
                    let bonus = 1.0 - params.simplex_bonus * (members - 1) as f32;
                    edges.push(Edge {
                        from,
                        to,
                        length: f64::from(place.centre.distance(target) * bonus.max(0.0)),
                        success: success.clamp(0.0, 1.0),
                        label: d,
                    });
                }
            }
        }
        edges
    }

    /// The places, in node order.
    pub fn places(&self) -> &[Place] {
        &self.places
    }

    /// The side of a place.
    pub fn cell(&self) -> f32 {
        self.cell
    }

    /// The place whose cell contains `position`, if it is a place.
    pub fn node_at(&self, position: Vec2) -> Option<usize> {
        let local = (position - self.origin) / self.cell;
        if !(local.x >= 0.0 && local.y >= 0.0) {
            return None;
        }
        let (c, r) = (local.x as usize, local.y as usize);
        if c >= self.columns || r >= self.rows {
            return None;
        }
        self.node_of_cell[r * self.columns + c]
    }

    /// The goal's place.
    pub fn goal_node(&self) -> Option<usize> {
        self.goal_node
    }

    /// The planned direction index (see [`direction_vector`]) at `node`; `None` at the goal or
    /// where no plan reaches it.
    pub fn planned_direction(&self, node: usize) -> Option<usize> {
        let planner = self.planner.as_ref()?;
        let edge = planner.next_edge(node)?;
        planner.graph().edges().get(edge).map(|e| e.label)
    }

    /// The any-angle direction of the plan from `position` (string pulling): towards the
    /// farthest place of the planned chain from `node`, within `reach` metres, that the disc can
    /// reach straight from `position` on the static map; `None` where no plan leaves `node`.
    pub fn pulled_direction(&self, node: usize, position: Vec2, reach: f32) -> Option<Vec2> {
        let planner = self.planner.as_ref()?;
        let edges = planner.graph().edges();
        let mut current = node;
        let mut aim = None;
        // The chain is acyclic (a shortest-path tree), the bound only guards the cost.
        let limit = ((reach / self.cell).ceil() as usize + 2).min(self.places.len());
        for _ in 0..limit {
            let Some(edge) = planner.next_edge(current) else {
                break;
            };
            current = edges.get(edge)?.to;
            let centre = self.places[current].centre;
            if centre.distance(position) > reach {
                break;
            }
            if !geometry::swept_disc_clear_of_walls(position, centre, self.radius, &self.boundary) {
                break;
            }
            aim = Some(centre);
        }
        let aim = aim.or_else(|| {
            // Not even the next place is in line of sight: its direction.
            let edge = planner.next_edge(node)?;
            Some(self.places[edges.get(edge)?.to].centre)
        })?;
        let direction = (aim - position).normalize_or_zero();
        (direction.length_squared() > 0.0).then_some(direction)
    }

    /// The planned cost-to-go at `node` (infinite if unreachable).
    pub fn cost_to_go(&self, node: usize) -> f64 {
        self.planner
            .as_ref()
            .map_or(f64::INFINITY, |p| p.cost_to_go(node))
    }

    /// Multiplies the success of the planned edge out of `node` by `factor` and replans;
    /// returns whether there was an edge to penalise.
    pub fn penalise(&mut self, node: usize, factor: f32) -> bool {
        let Some(planner) = self.planner.as_mut() else {
            return false;
        };
        let Some(edge) = planner.next_edge(node) else {
            return false;
        };
        let success = planner.graph().edges()[edge].success * f64::from(factor.clamp(0.0, 1.0));
        planner.set_success(edge, success).is_ok()
    }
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
    still: usize,
    detour: usize,
    stats: ControllerStats,
    counters: AgentCounters,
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
            still: 0,
            detour: 0,
            stats: ControllerStats::default(),
            counters: AgentCounters::default(),
        })
    }

    /// The place model of the current episode (after `reset`).
    pub fn model(&self) -> Option<&PlaceModel> {
        self.model.as_ref()
    }

    /// The counters of the current episode.
    pub fn counters(&self) -> AgentCounters {
        self.counters
    }

    /// Estimates, per ray, how fast what it sees approaches (metres per step, 0 when nothing
    /// does), from this scan and the previous one: the previous scan's points (world frame)
    /// joined into a polyline are what a static scene would show; a ray reading shorter than
    /// that polyline along it, by more than noise, sees something that moved towards the agent.
    /// A reading where the previous scan saw nothing within range, nearer than the agent's own
    /// motion explains, is something that came into view.
    fn estimate_closing(&mut self, percept: &Percept<'_>) {
        let n = percept.ranges.len();
        let max_range = self.spec.sensors.max_range;
        let step = self.spec.agent.step_length;
        let cap = step;
        let bridge = CLOSING_BRIDGE_STEPS * step;
        let direction = |j: usize| Vec2::from_angle(std::f32::consts::TAU * j as f32 / n as f32);
        self.closing.clear();
        self.closing.resize(n, 0.0);
        if self.previous_scan.len() == n
            && let Some(origin) = self.last_position
        {
            let moved = origin.distance(percept.position);
            for j in 0..n {
                if percept.ranges[j] >= 1.0 {
                    continue;
                }
                let reading = percept.ranges[j] * max_range;
                let u = direction(j);
                let mut expected: Option<f32> = None;
                for k in 0..n {
                    let (Some(a), Some(b)) =
                        (self.previous_scan[k], self.previous_scan[(k + 1) % n])
                    else {
                        continue;
                    };
                    if a.distance(b) > bridge {
                        continue;
                    }
                    if let Some(t) = geometry::ray_segment(percept.position, u, a, b) {
                        expected = Some(expected.map_or(t, |e| e.min(t)));
                    }
                }
                let expected = match expected {
                    Some(e) => e,
                    // Unseen before: within range less what the agent's motion brought in.
                    None if self.previous_scan[j].is_none() => max_range - moved,
                    None => continue,
                };
                let excess = expected - reading - CLOSING_NOISE;
                if excess > 0.0 {
                    self.closing[j] = excess.min(cap);
                }
            }
        }
        self.previous_scan.clear();
        self.previous_scan.extend((0..n).map(|j| {
            (percept.ranges[j] < 1.0)
                .then(|| percept.position + direction(j) * percept.ranges[j] * max_range)
        }));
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

    /// The world headings safe at safety `level` (0: the clearance ahead and the margins
    /// beside; 1: no clearance beyond a full step ahead; 2: half a step ahead and the bare radius
    /// beside, seen points not moved on). At every level a seen point already nearer than the
    /// distance to keep only forbids moves that approach it: moving away from a wall the agent
    /// stands close to is always safe.
    fn safe_headings(
        &self,
        ranges: &[f32],
        closing: &[f32],
        level: usize,
    ) -> [bool; crate::ring::HEADINGS] {
        let n = ranges.len();
        let max_range = self.spec.sensors.max_range.max(1e-6);
        let step = self.spec.agent.step_length;
        let radius = self.spec.agent.radius;
        let need = self.params.clearance.map(|c| match level {
            0 => (radius + step + c) / max_range,
            1 => (radius + step) / max_range,
            _ => (radius + 0.5 * step) / max_range,
        });
        let margin_steps = if level >= 2 {
            0.0
        } else {
            self.params.closing_margin_steps
        };
        // The seen points (agent frame), moved on by one step of their closing speed, each with
        // the distance the move must keep from it.
        let points: Vec<(Vec2, f32)> = (0..n)
            .filter(|&j| ranges[j] < 1.0)
            .map(|j| {
                let u = Vec2::from_angle(std::f32::consts::TAU * j as f32 / n as f32);
                let speed = if level >= 2 {
                    0.0
                } else {
                    closing.get(j).copied().unwrap_or(0.0)
                };
                let point = u * (ranges[j] * max_range - speed).max(0.0);
                let keep = if level >= 2 {
                    radius
                } else {
                    radius + SIDE_MARGIN + margin_steps * speed
                };
                // A wall (the static map explains the reading) does not move: once nearer than
                // the distance to keep, only moves that approach it are unsafe.
                let wall = self
                    .map_ranges
                    .get(j)
                    .is_some_and(|&m| (m - ranges[j]) * max_range <= CLOSING_NOISE);
                let keep = if wall || level >= 2 {
                    keep.min(point.length() - 1e-4)
                } else {
                    keep
                };
                (point, keep)
            })
            .collect();
        let mut safe_world = [false; crate::ring::HEADINGS];
        for (world, safe) in safe_world.iter_mut().enumerate() {
            let heading = heading_vector(world);
            let ahead = need.is_none_or(|need| {
                n == 0 || {
                    // Ahead: the ray along the heading and its two neighbours (the disc's width).
                    let centre = world * n / crate::ring::HEADINGS;
                    [n - 1, 0, 1].iter().all(|&o| {
                        let j = (centre + o) % n;
                        let speed = closing.get(j).copied().unwrap_or(0.0);
                        ranges[j] * max_range - margin_steps * speed >= need * max_range
                    })
                }
            });
            let end = heading * step * 1.2;
            let beside = need.is_none()
                || points
                    .iter()
                    .all(|&(p, reach)| geometry::distance_to_segment(p, Vec2::ZERO, end) >= reach);
            *safe = ahead && beside;
        }
        safe_world
    }

    /// The canonical actions the blend may choose: the safe world headings nearest the desired
    /// direction (the two neighbours of its exact angle, widened by one heading each side while
    /// none of them is safe, up to `cone_degrees`, then every safe heading), or wait when none is.
    /// Safe: the rays along the heading read at least the clearance, and no seen point, moved
    /// on by its estimated closing speed, is within the radius (grown with that speed) of the
    /// move.
    fn admissible(
        &self,
        ranges: &[f32],
        closing: &[f32],
        group: &templar::symmetry::SymmetryGroup,
        element: usize,
        desired: Vec2,
    ) -> [bool; ACTIONS] {
        // Safety levels, strictest first; the first with any safe heading is used, so a narrow
        // passage or a wall already nearer than the margins never leaves only waiting.
        // Near a moving obstacle waiting is kept (it lets the obstacle pass, and costs no path
        // length) until the agent counts as blocked.
        let max_range = self.spec.sensors.max_range;
        let obstacle_seen = (0..ranges.len()).any(|j| {
            ranges[j] < 1.0
                && self
                    .map_ranges
                    .get(j)
                    .is_none_or(|&m| (m - ranges[j]) * max_range > CLOSING_NOISE)
        });
        let levels = if obstacle_seen && self.still < self.params.blocked_steps {
            1
        } else {
            SAFETY_LEVELS
        };
        // World headings by angular distance from the desired direction.
        let per = std::f32::consts::TAU / crate::ring::HEADINGS as f32;
        let angle = desired.y.atan2(desired.x).rem_euclid(std::f32::consts::TAU) / per;
        let below = (angle.floor() as usize) % crate::ring::HEADINGS;
        let widest = self
            .params
            .cone_degrees
            .map_or(crate::ring::HEADINGS / 2, |c| {
                ((c.to_radians() / per).ceil() as usize).clamp(1, crate::ring::HEADINGS / 2)
            });
        let within_cone = |safe_world: &[bool; crate::ring::HEADINGS]| {
            let mut chosen = [false; crate::ring::HEADINGS];
            for widen in 0..widest {
                let h = crate::ring::HEADINGS;
                let mut any = false;
                for world in [(below + h - widen) % h, (below + 1 + widen) % h] {
                    if safe_world[world] {
                        chosen[world] = true;
                        any = true;
                    }
                }
                if any {
                    return Some(chosen);
                }
            }
            None
        };
        // Within the cone at the strictest level that has a safe heading there (so a narrow
        // passage ahead is taken at a relaxed level rather than turned away from at a strict
        // one), else any safe heading at the strictest level that has one.
        let mut first_safe: Option<[bool; crate::ring::HEADINGS]> = None;
        let mut chosen = None;
        for level in 0..levels {
            let safe_world = self.safe_headings(ranges, closing, level);
            if let Some(c) = within_cone(&safe_world) {
                chosen = Some(c);
                break;
            }
            if first_safe.is_none() && safe_world.iter().any(|&b| b) {
                first_safe = Some(safe_world);
            }
        }
        let chosen = chosen
            .or(first_safe)
            .unwrap_or([false; crate::ring::HEADINGS]);
        let any = chosen.iter().any(|&b| b);
        let mut allowed = [false; ACTIONS];
        for (a, slot) in allowed.iter_mut().enumerate() {
            let world = world_action(group, element, a).unwrap_or(WAIT);
            *slot = if any {
                world < crate::ring::HEADINGS && chosen[world]
            } else {
                world == WAIT
            };
        }
        allowed
    }

    /// The clearance (metres between the disc's centre and the nearest seen point, less the
    /// radius) of a full step along each world heading: the seen points move on by their
    /// estimated closing speed (one step for the swept move, two for its end, where the agent
    /// waits for the next decision); `None` when nothing is within the danger distance (the
    /// radius, two obstacle steps and the dodge margin).
    fn dodge_clearances(&self, percept: &Percept<'_>) -> Option<[f32; HEADINGS]> {
        let margin = self.params.dodge_margin?;
        let ranges = percept.ranges;
        let n = ranges.len();
        let max_range = self.spec.sensors.max_range;
        let step = self.spec.agent.step_length;
        let radius = self.spec.agent.radius;
        let obstacle_step = self.spec.world.obstacle_speed_ratio * step;
        let danger = radius + 2.0 * obstacle_step + margin;
        if self.map_ranges.len() != n {
            return None;
        }
        // Obstacles: what reads nearer than the static map explains (walls are kept by the
        // admissible headings and by the swept test below).
        let obstacle: Vec<usize> = (0..n)
            .filter(|&j| {
                ranges[j] < 1.0 && (self.map_ranges[j] - ranges[j]) * max_range > CLOSING_NOISE
            })
            .collect();
        let closing_only = self.params.dodge_closing_only;
        if !obstacle.iter().any(|&j| {
            ranges[j] * max_range < danger
                && (!closing_only || self.closing.get(j).copied().unwrap_or(0.0) > 0.0)
        }) {
            return None;
        }
        let boundary = self.model.as_ref().map(|m| m.boundary.as_slice());
        let mut clearances = [f32::INFINITY; HEADINGS];
        for (world, clearance) in clearances.iter_mut().enumerate() {
            let end = heading_vector(world) * step;
            if let Some(boundary) = boundary
                && !geometry::swept_disc_clear_of_walls(
                    percept.position,
                    percept.position + end * 1.2,
                    radius,
                    boundary,
                )
            {
                *clearance = f32::NEG_INFINITY;
                continue;
            }
            for &j in &obstacle {
                let u = Vec2::from_angle(std::f32::consts::TAU * j as f32 / n as f32);
                let reading = ranges[j] * max_range;
                let speed = self.closing.get(j).copied().unwrap_or(0.0);
                let swept =
                    geometry::distance_to_segment(u * (reading - speed).max(0.0), Vec2::ZERO, end);
                let after = (u * (reading - 2.0 * speed).max(0.0)).distance(end);
                *clearance = clearance.min(swept.min(after) - radius);
            }
        }
        Some(clearances)
    }

    /// In danger (see [`Self::dodge_clearances`]), the headings the blend may take instead of
    /// `allowed`: those of `allowed` that stay an obstacle step clear; else the headings with
    /// non-negative progress along `desired` that do; else the one heading of greatest clearance
    /// (moving away beats waiting, which lets an obstacle walk into the agent). `None` outside
    /// danger, keeping `allowed`.
    fn dodge(
        &self,
        clearances: &[f32; HEADINGS],
        allowed: &[bool; ACTIONS],
        group: &templar::symmetry::SymmetryGroup,
        element: usize,
        desired: Vec2,
    ) -> ([bool; ACTIONS], bool) {
        let need = self.spec.world.obstacle_speed_ratio * self.spec.agent.step_length + SIDE_MARGIN;
        let world_of = |a: usize| world_action(group, element, a).unwrap_or(WAIT);
        let pick = |keep: &dyn Fn(usize) -> bool| {
            let mut out = [false; ACTIONS];
            let mut any = false;
            for (a, slot) in out.iter_mut().enumerate() {
                let world = world_of(a);
                if world < HEADINGS && clearances[world] >= need && keep(a) {
                    *slot = true;
                    any = true;
                }
            }
            any.then_some(out)
        };
        if let Some(out) = pick(&|a| allowed[a]) {
            return (out, false);
        }
        if let Some(out) = pick(&|a| heading_vector(world_of(a)).dot(desired) >= -1e-3) {
            return (out, false);
        }
        if !self.params.dodge_retreat {
            return (*allowed, false);
        }
        // Backwards: the safe heading of most progress (a sidestep rather than a retreat), else
        // the heading of greatest clearance.
        let progress = |w: usize| heading_vector(w).dot(desired);
        let best = (0..HEADINGS)
            .filter(|&w| clearances[w] >= need)
            .max_by(|&a, &b| progress(a).total_cmp(&progress(b)))
            .or_else(|| (0..HEADINGS).max_by(|&a, &b| clearances[a].total_cmp(&clearances[b])))
            .unwrap_or(0);
        let mut out = [false; ACTIONS];
        for (a, slot) in out.iter_mut().enumerate() {
            *slot = world_of(a) == best;
        }
        (out, true)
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
            return planned;
        }
        // The route agrees with the static shortest path: its exact first leg.
        if guidance.dot(planned) >= GUIDANCE_AGREEMENT.cos() {
            guidance
        } else {
            planned
        }
    }
}

impl Controller for ComplexAgent {
    fn name(&self) -> &str {
        NAME
    }

    fn reset(&mut self, world: &World, _seed: u64) {
        self.model = Some(PlaceModel::build(
            &self.library,
            &self.spec,
            world,
            &self.params,
        ));
        self.last_position = None;
        self.previous_scan.clear();
        self.closing.clear();
        self.map_sensor = Some(RangeSensor::with_rays(
            &world.boundary,
            self.spec.sensors.rays,
            self.spec.sensors.max_range,
        ));
        self.map_ranges.clear();
        self.still = 0;
        self.detour = 0;
        self.stats = ControllerStats::default();
        self.counters = AgentCounters::default();
    }

    fn act(&mut self, percept: &Percept<'_>, _privileged: Option<&Privileged<'_>>) -> Action {
        self.estimate_closing(percept);
        self.track_blocking(percept.position);
        if let Some(sensor) = self.map_sensor.as_ref() {
            self.map_ranges.resize(sensor.rays(), 1.0);
            sensor.scan(percept.position, &[], &mut self.map_ranges);
        }
        let spec = &self.spec;
        if let Some(action) =
            final_capability(percept, spec.sensors.max_range, spec.agent.step_length)
        {
            self.counters.final_steps += 1;
            return action;
        }
        let library = Arc::clone(&self.library);
        let Ok(id) = library.contexts.identify(percept.ranges) else {
            self.counters.fallback_steps += 1;
            return heading_action(percept.guidance);
        };
        if !id.familiar {
            self.stats.unfamiliar_steps += 1;
        }
        let desired = self.desired(percept, &id);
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
        let vertices: Vec<usize> = candidates.iter().map(|&(c, _)| c).collect();
        let chosen: Vec<(usize, f32)> = match library.complex.highest_in(&vertices) {
            Some(simplex) if simplex.len() >= 2 => candidates
                .iter()
                .copied()
                .filter(|(c, _)| simplex.contains(c))
                .collect(),
            _ => candidates
                .iter()
                .copied()
                .max_by(|a, b| a.1.total_cmp(&b.1))
                .into_iter()
                .collect(),
        };
        if chosen.is_empty() {
            self.counters.fallback_steps += 1;
            return heading_action(desired);
        }
        if chosen.len() >= 2 {
            self.counters.simplex_steps += 1;
        }
        let state = library
            .contexts
            .fine_state(&id, percept.ranges)
            .unwrap_or(0);
        let members: Vec<_> = chosen
            .iter()
            .filter_map(|&(c, w)| library.capabilities.get(c).map(|c| (&c.policy, w)))
            .collect();
        let mut allowed =
            self.admissible(percept.ranges, &self.closing, group, id.element, desired);
        let mut retreat = false;
        if let Some(clearances) = self.dodge_clearances(percept) {
            (allowed, retreat) = self.dodge(&clearances, &allowed, group, id.element, desired);
        }
        // `allowed` has an entry per action, so the blend has a best one.
        let canonical = blend_among(&members, state, &allowed).unwrap_or(WAIT);
        let mut action = command(&library, &id, canonical);
        if retreat {
            action.speed *= self.params.retreat_speed;
        }
        action
    }

    fn stats(&self) -> ControllerStats {
        self.stats
    }
}
