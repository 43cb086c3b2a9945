//! `oracle*`: the clairvoyant reference, **privileged**. Its collision-free rate is the ceiling
//! every other agent is measured against.
//!
//! The obstacles' random walk draws from the world's own stream and never reads the agent
//! (see [`crate::obstacles`]), so their whole future is a function of the world alone. In
//! `reset` the oracle builds its *own copy* of the obstacle simulation from the world and the
//! spec, exactly as the episode does, and steps that copy forward as far as it needs: the real
//! simulation is never touched, and every step it checks that its copy agrees with the true
//! obstacle states it is given ([`Oracle::desynchronised_steps`] counts disagreements; a test
//! asserts there are none).
//!
//! # The plan
//!
//! A best-first search in space-time `(x, y, t)` over the agent's 17 actions (16 headings at
//! the lattice step, and waiting), each move judged by the episode's own collision rule
//! ([`crate::dynamics::resolve`]) against the obstacles where they will be after that step.
//! Moves the rule would block are dropped (a blocked move is a wait that also counts a
//! collision, so waiting dominates it). The order is lexicographic: **fewest collision steps
//! first**, then path length plus a small cost per step of time (so that among equally short
//! plans the one that waits less wins, and waiting is not free to explore), with the static
//! walls-only distance to the goal ([`Guidance`]) as the heuristic, weighted by
//! `heuristic_weight`. States are merged on a `cell` grid per time step. A search ends at the
//! goal, when the open list is empty, or after `expansions` expansions; then it returns the
//! partial plan that got closest to the goal with the fewest collisions.
//!
//! In the search, a step that passes within `margin` of an obstacle or a wall counts as a
//! collision too: the executed motion is noisy, so a plan that grazes an obstacle touches it on
//! some steps. When no plan keeps the margin, the search is repeated without it.
//!
//! # Execution
//!
//! The oracle acts under the same noisy dynamics as every agent. Each step it commands the
//! displacement to the plan's next waypoint (clamped to one full step), which corrects the
//! heading noise every step. The lattice moves at `lattice_speed` (0.9) of the full step, so
//! the tracking has headroom to catch up the step-length noise (10% per step) instead of
//! falling behind a full-speed plan. It **replans from the true state when the executed state
//! deviates** from the plan by more than `tolerance` (or the plan runs out), not every step:
//! one search costs about a millisecond, a few hundred per episode would cost more than every
//! other agent together; between replans the deviation stays inside the margin the plan keeps.
//!
//! # Avoidable
//!
//! `avoidable` (reported in the episode's stats) is decided at t = 0 from the start state, with
//! the noise-free lattice: `Some(true)` if a search found a plan to the goal with no collision
//! step under the episode's rule (with or without the margin); `Some(false)` if the search
//! without the margin ran out of collision-free states (every plan on this lattice, within
//! the episode's step cap, collides); `None` if it hit the expansion budget first (unknown). It
//! is a statement about this lattice, its cell merging and the budget: a world marked
//! unavoidable might be avoidable with finer moves.

use std::collections::hash_map::Entry;
use std::collections::{BinaryHeap, HashMap};
use std::hash::{BuildHasherDefault, Hasher};

use glam::Vec2;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::episode::{Action, Controller, ControllerStats, Percept, Privileged};
use crate::geometry::{self, WallFrom};
use crate::obstacles::ObstacleSim;
use crate::planning::Guidance;
use crate::ring;
use crate::spec::NavSpec;
use crate::world::{Disc, World};

/// The oracle's tunables (lengths in metres).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct OracleParams {
    /// Extra clearance the plan keeps from obstacles and walls.
    pub margin: f32,
    /// Cost of a step that comes within `margin` of an obstacle or a wall, in lattice moves.
    pub margin_cost: f32,
    /// One lattice move as a fraction of the full step (headroom for the step noise).
    pub lattice_speed: f32,
    /// Distance from the planned position that triggers a replan.
    pub tolerance: f32,
    /// Expansions per search.
    pub expansions: usize,
    /// Weight of the heuristic (1 = A*, optimal on the lattice; more = faster, longer).
    pub heuristic_weight: f32,
    /// Side of the grid cells states are merged on.
    pub cell: f32,
    /// Cost of one step of time, in lattice moves (a wait costs this, a move 1 + this).
    pub time_cost: f32,
}

impl Default for OracleParams {
    fn default() -> Self {
        Self {
            margin: 0.03,
            margin_cost: 3.0,
            lattice_speed: 0.9,
            tolerance: 0.03,
            expansions: 20_000,
            heuristic_weight: 1.5,
            cell: 0.05,
            time_cost: 0.05,
        }
    }
}

/// An invalid oracle parameter: one variant per field.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum OracleParamsError {
    /// `margin` must be in [0, 1].
    #[error("oracle.margin must be in [0, 1], got {0}")]
    Margin(f32),
    /// `margin_cost` must be in [0, 1000].
    #[error("oracle.margin_cost must be in [0, 1000], got {0}")]
    MarginCost(f32),
    /// `lattice_speed` must be in (0, 1].
    #[error("oracle.lattice_speed must be in (0, 1], got {0}")]
    LatticeSpeed(f32),
    /// `tolerance` must be in (0, 1].
    #[error("oracle.tolerance must be in (0, 1], got {0}")]
    Tolerance(f32),
    /// `expansions` must be in [1, 10^7].
    #[error("oracle.expansions must be in [1, 10000000], got {0}")]
    Expansions(usize),
    /// `heuristic_weight` must be in [1, 10].
    #[error("oracle.heuristic_weight must be in [1, 10], got {0}")]
    HeuristicWeight(f32),
    /// `cell` must be in (0, 1].
    #[error("oracle.cell must be in (0, 1], got {0}")]
    Cell(f32),
    /// `time_cost` must be in (0, 10].
    #[error("oracle.time_cost must be in (0, 10], got {0}")]
    TimeCost(f32),
}

impl OracleParams {
    /// Checks every field; the first invalid one is reported.
    pub fn check(&self) -> Result<(), OracleParamsError> {
        use OracleParamsError as E;
        let in_range = |x: f32, lo: f32, hi: f32| x >= lo && x <= hi;
        let p = self;
        if !in_range(p.margin, 0.0, 1.0) {
            return Err(E::Margin(p.margin));
        }
        if !in_range(p.margin_cost, 0.0, 1000.0) {
            return Err(E::MarginCost(p.margin_cost));
        }
        if !(p.lattice_speed > 0.0 && p.lattice_speed <= 1.0) {
            return Err(E::LatticeSpeed(p.lattice_speed));
        }
        if !(p.tolerance > 0.0 && p.tolerance <= 1.0) {
            return Err(E::Tolerance(p.tolerance));
        }
        if !(1..=10_000_000).contains(&p.expansions) {
            return Err(E::Expansions(p.expansions));
        }
        if !in_range(p.heuristic_weight, 1.0, 10.0) {
            return Err(E::HeuristicWeight(p.heuristic_weight));
        }
        if !(p.cell > 0.0 && p.cell <= 1.0) {
            return Err(E::Cell(p.cell));
        }
        if !(p.time_cost > 0.0 && p.time_cost <= 10.0) {
            return Err(E::TimeCost(p.time_cost));
        }
        Ok(())
    }
}

/// FxHash (rustc's hasher) for the small integer keys of the search: the standard SipHash
/// costs more than a whole successor check.
#[derive(Default, Clone, Copy)]
struct CellHasher(u64);

impl Hasher for CellHasher {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.write_u64(u64::from(b));
        }
    }
    fn write_u32(&mut self, x: u32) {
        self.write_u64(u64::from(x));
    }
    fn write_i32(&mut self, x: i32) {
        self.write_u64(u64::from(x as u32));
    }
    fn write_u64(&mut self, x: u64) {
        self.0 = (self.0.rotate_left(5) ^ x).wrapping_mul(0x517c_c1b7_2722_0a95);
    }
}

type CellMap<K, V> = HashMap<K, V, BuildHasherDefault<CellHasher>>;

/// A state reached by the search.
#[derive(Debug, Clone, Copy)]
struct Node {
    position: Vec2,
    /// Absolute time step.
    t: usize,
    /// Collision steps on the way (margin violations included in a margin search).
    collisions: u32,
    /// Cost so far, in lattice moves.
    g: f32,
    /// Heuristic cost to go, in lattice moves.
    h: f32,
    parent: u32,
    /// Whether a later node reached its cell and time with fewer (collisions, cost): then it
    /// is skipped when popped.
    superseded: bool,
}

/// An obstacle near the expanded state, with its distance from the state (shared by every
/// move from there).
#[derive(Debug, Clone, Copy)]
struct NearObstacle {
    disc: Disc,
    now: f32,
}

/// What the episode's rule ([`crate::dynamics::resolve_among`], walls included) says of the step
/// `from -> to` of a disc of `radius` among the `walls` and `obstacles` near `from`: `None`
/// if it is blocked, else whether it collides and whether it comes within `margin` of a wall
/// or an obstacle without colliding (a graze). One distance per wall and obstacle answers
/// both the move's test and the margin's; a wall the bound of [`WallFrom`] puts beyond the
/// margin needs none.
fn judge(
    from: Vec2,
    to: Vec2,
    radius: f32,
    margin: f32,
    walls: &[WallFrom],
    obstacles: &[NearObstacle],
) -> Option<(bool, bool)> {
    let mut keeps = true;
    if to == from {
        // Waiting: nothing can block it, and it keeps its margin from the walls.
        let collision = obstacles.iter().any(|o| o.now < o.disc.radius + radius);
        keeps = obstacles.iter().all(|o| {
            geometry::distance_to_segment(o.disc.center, from, to)
                >= o.disc.radius + radius + margin
        });
        return Some((collision, margin > 0.0 && !collision && !keeps));
    }
    for wall in walls {
        if wall.certainly_beyond(to) {
            continue;
        }
        let d = geometry::segment_segment_distance(from, to, wall.a, wall.b);
        let clear = d >= radius;
        if !clear {
            return None;
        }
        keeps &= d >= radius + margin;
    }
    for o in obstacles {
        let reach = o.disc.radius + radius;
        // Inside the obstacle's reach already, a move may only leave it.
        let d = geometry::distance_to_segment(o.disc.center, from, to);
        let passes = if o.now < reach {
            to.distance(o.disc.center) > o.now
        } else {
            d >= reach
        };
        if !passes {
            return None;
        }
        keeps &= d >= reach + margin;
    }
    let collision = obstacles
        .iter()
        .any(|o| to.distance(o.disc.center) < o.disc.radius + radius);
    Some((collision, margin > 0.0 && !collision && !keeps))
}

/// `x.floor() as i32`, inlined: without SSE4.1 `floor` is a library call, and the search asks
/// for two cells per successor. Exact (truncation, then one less where it rounded up),
/// saturating like the cast.
fn floor_to_i32(x: f32) -> i32 {
    let t = x as i32;
    if (t as f32) > x {
        t.saturating_sub(1)
    } else {
        t
    }
}

/// The monotone map of `f32::total_cmp`'s order onto `u32`'s.
fn ordered_bits(x: f32) -> u32 {
    let b = x.to_bits();
    if b >> 31 == 1 { !b } else { b | 0x8000_0000 }
}

/// An entry of the open list: smallest (collisions, f) first, then the deepest (largest g),
/// then the earliest; packed into one integer whose order is that one, so that the heap
/// compares one number (the keys are distinct, so the pops are the same in any heap).
fn open_key(collisions: u32, f: f32, g: f32, index: u32) -> u128 {
    (u128::from(!collisions) << 96)
        | (u128::from(!ordered_bits(f)) << 64)
        | (u128::from(ordered_bits(g)) << 32)
        | u128::from(!index)
}

/// The node index of an open-list key.
fn open_index(key: u128) -> u32 {
    !(key as u32)
}

/// The bits of an unset [`HeuristicGrid`] value: a NaN no arithmetic produces (and a NaN
/// heuristic reads as "no path" whether cached or not).
const UNKNOWN: u32 = 0x7fc0_dead;

/// Most cells a [`HeuristicGrid`] covers (4 MB); a larger box keeps every cell in the map.
const GRID_CELLS: usize = 1 << 20;

/// The heuristic's cache as a dense grid over the cells of the world's bounding box (one
/// border cell around it): an index instead of a hash lookup for every successor.
#[derive(Debug, Clone, Default)]
struct HeuristicGrid {
    /// The first cell's coordinates.
    x0: i32,
    y0: i32,
    width: usize,
    height: usize,
    values: Vec<f32>,
}

impl HeuristicGrid {
    /// Covers the cells of `boundary`'s bounding box, every value unset.
    fn cover(&mut self, boundary: &[Vec2], cell: f32) {
        let (lo, hi) = boundary.iter().fold(
            (Vec2::splat(f32::INFINITY), Vec2::splat(f32::NEG_INFINITY)),
            |(lo, hi), &q| (lo.min(q), hi.max(q)),
        );
        let first = |v: f32| floor_to_i32(v / cell).saturating_sub(1);
        let last = |v: f32| floor_to_i32(v / cell).saturating_add(1);
        let span = |a: i32, b: i32| usize::try_from(i64::from(b) - i64::from(a) + 1).unwrap_or(0);
        let (width, height) = if lo.is_finite() && hi.is_finite() {
            (span(first(lo.x), last(hi.x)), span(first(lo.y), last(hi.y)))
        } else {
            (0, 0)
        };
        self.values.clear();
        if width.checked_mul(height).is_none_or(|n| n > GRID_CELLS) {
            (self.width, self.height) = (0, 0);
            return;
        }
        (self.x0, self.y0, self.width, self.height) = (first(lo.x), first(lo.y), width, height);
        self.values.resize(width * height, f32::from_bits(UNKNOWN));
    }

    /// The index of `cell`'s value, if the grid covers it.
    #[inline(always)]
    fn slot(&self, (x, y): (i32, i32)) -> Option<usize> {
        // The differences modulo 2^32: a cell left of or below the grid wraps past its size.
        let dx = x.wrapping_sub(self.x0) as u32 as usize;
        let dy = y.wrapping_sub(self.y0) as u32 as usize;
        (dx < self.width && dy < self.height).then(|| dy * self.width + dx)
    }
}

/// What one search found.
#[derive(Debug, Clone, PartialEq)]
struct SearchResult {
    /// Positions at times `t0, t0 + 1, ...`.
    path: Vec<Vec2>,
    /// Collision steps on it (margin violations included in a margin search).
    collisions: u32,
    /// Whether it ends at the goal.
    reaches_goal: bool,
    /// Whether every collision-free state was expanded without reaching the goal.
    proved_colliding: bool,
    /// Expansions used.
    expansions: usize,
}

/// The clairvoyant space-time planner (`oracle`), **privileged**.
#[derive(Debug, Clone)]
pub struct Oracle {
    params: OracleParams,
    spec: NavSpec,
    boundary: Vec<Vec2>,
    goal: Vec2,
    guidance: Option<Guidance>,
    /// The copy of the obstacle simulation, and the obstacles at every time it reached.
    future_sim: Option<ObstacleSim>,
    future: Vec<Vec<Disc>>,
    horizon: usize,
    plan: Vec<Vec2>,
    plan_start: usize,
    plan_reaches_goal: bool,
    avoidable: Option<bool>,
    searches: u64,
    expansions: u64,
    desynchronised: u64,
    // Reused search buffers.
    nodes: Vec<Node>,
    open: BinaryHeap<u128>,
    /// Per (cell, time), the best (collisions, cost) and the node that holds it.
    best: CellMap<(i32, i32, u32), (u32, f32, u32)>,
    /// The heuristic per cell of the world's bounding box ([`HeuristicGrid`]); the cells
    /// outside it in `heuristic`.
    heuristic_grid: HeuristicGrid,
    heuristic: CellMap<(i32, i32), f32>,
    near_walls: Vec<WallFrom>,
    near_obstacles: Vec<NearObstacle>,
    /// The 17 displacements of the lattice (index = action, `ring::WAIT` = zero).
    moves: [Vec2; ring::ACTIONS],
}

impl Oracle {
    /// An oracle for the agent, obstacles and episodes of `spec`.
    pub fn new(spec: &NavSpec, params: OracleParams) -> Result<Self, OracleParamsError> {
        params.check()?;
        let params_step = params.lattice_speed * spec.agent.step_length;
        Ok(Self {
            params,
            spec: spec.clone(),
            boundary: Vec::new(),
            goal: Vec2::ZERO,
            guidance: None,
            future_sim: None,
            future: Vec::new(),
            horizon: 0,
            plan: Vec::new(),
            plan_start: 0,
            plan_reaches_goal: false,
            avoidable: None,
            searches: 0,
            expansions: 0,
            desynchronised: 0,
            nodes: Vec::new(),
            open: BinaryHeap::new(),
            best: CellMap::default(),
            heuristic_grid: HeuristicGrid::default(),
            heuristic: CellMap::default(),
            near_walls: Vec::new(),
            near_obstacles: Vec::new(),
            moves: std::array::from_fn(|k| {
                if k == ring::WAIT {
                    Vec2::ZERO
                } else {
                    ring::heading_vector(k) * params_step
                }
            }),
        })
    }

    /// The parameters in use.
    pub fn params(&self) -> &OracleParams {
        &self.params
    }

    /// Steps whose true obstacle states differed from the oracle's own copy (0 unless the
    /// episode's obstacles are not the world's).
    pub fn desynchronised_steps(&self) -> u64 {
        self.desynchronised
    }

    /// Searches run this episode and their expansions in total.
    pub fn search_effort(&self) -> (u64, u64) {
        (self.searches, self.expansions)
    }

    /// The current plan: positions from `plan_start` on.
    pub fn plan(&self) -> (usize, &[Vec2]) {
        (self.plan_start, &self.plan)
    }

    /// Whether a collision-free plan existed from the start (see the module doc).
    pub fn avoidable(&self) -> Option<bool> {
        self.avoidable
    }

    /// The obstacles at time `t` (after `t` steps), stepping the copy forward as needed.
    fn obstacles_at(&mut self, t: usize) -> &[Disc] {
        if let Some(sim) = self.future_sim.as_mut() {
            while self.future.len() <= t {
                sim.step();
                self.future.push(sim.discs().to_vec());
            }
        }
        self.future.get(t).map_or(&[][..], Vec::as_slice)
    }

    fn lattice_step(&self) -> f32 {
        self.params.lattice_speed * self.spec.agent.step_length
    }

    /// The merging cell of `p`.
    fn cell_of(&self, p: Vec2) -> (i32, i32) {
        let cell = self.params.cell;
        (floor_to_i32(p.x / cell), floor_to_i32(p.y / cell))
    }

    /// Cost to go from `p` (in cell `key`), in lattice moves; `None` where the static map has
    /// no path. The first point asked about in a cell sets the cell's value for the episode.
    #[inline(always)]
    fn heuristic_at(&mut self, p: Vec2, key: (i32, i32)) -> Option<f32> {
        let h = match self.heuristic_grid.slot(key) {
            Some(i) if self.heuristic_grid.values[i].to_bits() != UNKNOWN => {
                self.heuristic_grid.values[i]
            }
            Some(i) => {
                let h = self.static_heuristic(p);
                self.heuristic_grid.values[i] = h;
                h
            }
            None => match self.heuristic.get(&key) {
                Some(&h) => h,
                None => {
                    let h = self.static_heuristic(p);
                    self.heuristic.insert(key, h);
                    h
                }
            },
        };
        h.is_finite().then_some(h)
    }

    /// The static walls-only distance from `p` to the goal in lattice moves (infinite where
    /// there is no path).
    #[inline(never)]
    fn static_heuristic(&self, p: Vec2) -> f32 {
        let scale = (1.0 + self.params.time_cost) / self.lattice_step();
        self.guidance
            .as_ref()
            .and_then(|g| g.at(p))
            .map_or(f32::INFINITY, |(_, d)| d * scale)
    }

    /// A search from `from` at time `t0` (see the module doc).
    fn search(&mut self, from: Vec2, t0: usize, margin: f32) -> SearchResult {
        self.searches += 1;
        self.nodes.clear();
        self.open.clear();
        self.best.clear();
        let p = self.params.clone();
        let key = |(x, y): (i32, i32), t: usize| (x, y, t as u32);
        let goal_radius = (self.spec.episode.goal_radius - p.tolerance).max(0.0);
        let step = self.lattice_step();
        let radius = self.spec.agent.radius;
        self.obstacles_at(t0);
        let from_cell = self.cell_of(from);
        let h0 = self.heuristic_at(from, from_cell).unwrap_or(0.0);
        self.nodes.push(Node {
            position: from,
            t: t0,
            collisions: 0,
            g: 0.0,
            h: h0,
            parent: u32::MAX,
            superseded: false,
        });
        self.open.push(open_key(0, p.heuristic_weight * h0, 0.0, 0));
        self.best.insert(key(from_cell, t0), (0, 0.0, 0));
        let world_magnitude = self
            .boundary
            .iter()
            .map(|q| q.abs().max_element())
            .fold(0.0, f32::max);
        let mut closest = 0u32;
        let mut goal = None;
        let mut proved_colliding = false;
        let mut expansions = 0usize;
        while let Some(entry) = self.open.pop() {
            let entry_index = open_index(entry);
            let node = self.nodes[entry_index as usize];
            if node.superseded {
                continue;
            }
            if node.collisions > 0 && goal.is_none() && !proved_colliding {
                proved_colliding = true;
            }
            let best = self.nodes[closest as usize];
            if (node.collisions, node.h) < (best.collisions, best.h) {
                closest = entry_index;
            }
            if node.position.distance(self.goal) <= goal_radius {
                goal = Some(entry_index);
                break;
            }
            if expansions >= p.expansions || node.t >= self.horizon {
                if expansions >= p.expansions {
                    break;
                }
                continue;
            }
            expansions += 1;
            let next = node.t + 1;
            self.obstacles_at(next);
            // Only walls and obstacles within one step (plus reach) can touch a move from here.
            let near = radius + margin + step;
            let from = node.position;
            // Every coordinate the moves' wall tests meet: the walls', the state's plus a step.
            let magnitude = world_magnitude.max(from.abs().max_element()) + step;
            self.near_walls.clear();
            self.near_walls.extend(
                geometry::edges(&self.boundary)
                    .filter(|&(a, b)| geometry::distance_to_segment(from, a, b) <= near)
                    .map(|(a, b)| WallFrom::new(from, a, b, radius + margin, magnitude)),
            );
            self.near_obstacles.clear();
            self.near_obstacles
                .extend(self.future[next].iter().filter_map(|&disc| {
                    let now = disc.center.distance(from);
                    (now <= near + disc.radius).then_some(NearObstacle { disc, now })
                }));
            // Taken out and put back, so the heuristic cache can be updated in the loop.
            let obstacles = std::mem::take(&mut self.near_obstacles);
            let walls = std::mem::take(&mut self.near_walls);
            for action in 0..ring::ACTIONS {
                let target = from + self.moves[action];
                // The search stays inside the world, so a move that touches no wall stays in it.
                let Some((collision, grazes)) =
                    judge(from, target, radius, margin, &walls, &obstacles)
                else {
                    continue;
                };
                let target_cell = self.cell_of(target);
                let Some(h) = self.heuristic_at(target, target_cell) else {
                    continue;
                };
                let collisions = node.collisions + u32::from(collision);
                let moved = if action == ring::WAIT { 0.0 } else { 1.0 };
                let graze = if grazes { p.margin_cost } else { 0.0 };
                let g = node.g + moved + p.time_cost + graze;
                let index = self.nodes.len() as u32;
                match self.best.entry(key(target_cell, next)) {
                    Entry::Occupied(e) if (e.get().0, e.get().1) <= (collisions, g) => continue,
                    Entry::Occupied(mut e) => {
                        let (_, _, held) = e.insert((collisions, g, index));
                        self.nodes[held as usize].superseded = true;
                    }
                    Entry::Vacant(e) => {
                        e.insert((collisions, g, index));
                    }
                }
                self.nodes.push(Node {
                    position: target,
                    t: next,
                    collisions,
                    g,
                    h,
                    parent: entry_index,
                    superseded: false,
                });
                self.open
                    .push(open_key(collisions, g + p.heuristic_weight * h, g, index));
            }
            self.near_obstacles = obstacles;
            self.near_walls = walls;
        }
        if self.open.is_empty() && goal.is_none() {
            // Nothing left: no collision-free state was cut off by the budget.
            proved_colliding = true;
        }
        self.expansions += expansions as u64;
        let end = goal.unwrap_or(closest);
        let mut path = Vec::new();
        let mut i = end;
        while i != u32::MAX {
            let n = self.nodes[i as usize];
            path.push(n.position);
            i = n.parent;
        }
        path.reverse();
        SearchResult {
            path,
            collisions: self.nodes[end as usize].collisions,
            reaches_goal: goal.is_some(),
            proved_colliding: proved_colliding
                && goal.is_none_or(|g| self.nodes[g as usize].collisions > 0),
            expansions,
        }
    }

    /// Plans from `from` at `t` and keeps the plan. Returns whether a collision-free plan was
    /// found, as [`Oracle::avoidable`] defines it.
    fn replan(&mut self, from: Vec2, t: usize) -> Option<bool> {
        let mut result = self.search(from, t, self.params.margin);
        if !(result.reaches_goal || result.proved_colliding) && self.params.margin > 0.0 {
            // The margin's cost widened the search past the budget (a long narrow passage):
            // without it the search is about collisions and length alone.
            let exact = self.search(from, t, 0.0);
            if exact.reaches_goal || exact.proved_colliding {
                result = exact;
            }
        }
        let found = if result.reaches_goal && result.collisions == 0 {
            Some(true)
        } else if result.proved_colliding {
            Some(false)
        } else {
            None
        };
        self.plan = result.path;
        self.plan_start = t;
        self.plan_reaches_goal = result.reaches_goal;
        found
    }
}

impl Controller for Oracle {
    fn name(&self) -> &str {
        "oracle"
    }

    fn privileged(&self) -> bool {
        true
    }

    fn reset(&mut self, world: &World, _seed: u64) {
        self.boundary = world.boundary.clone();
        self.goal = world.goal;
        self.guidance = Guidance::new(world, self.spec.agent.radius).ok();
        let sim = ObstacleSim::new(world, &self.spec);
        self.future = vec![sim.discs().to_vec()];
        self.future_sim = Some(sim);
        // The episode's step cap, with the static distance standing in for L* (never longer).
        let distance = self
            .guidance
            .as_ref()
            .and_then(|g| g.at(world.start))
            .map_or(0.0, |(_, d)| d);
        let episode = &self.spec.episode;
        let scaled = (episode.cap_factor * distance / self.spec.agent.step_length).ceil();
        self.horizon = scaled.clamp(0.0, 1e6) as usize + episode.cap_extra;
        self.plan.clear();
        self.plan_start = 0;
        self.plan_reaches_goal = false;
        self.avoidable = None;
        self.searches = 0;
        self.expansions = 0;
        self.desynchronised = 0;
        self.heuristic_grid.cover(&world.boundary, self.params.cell);
        self.heuristic.clear();
    }

    fn act(&mut self, percept: &Percept<'_>, privileged: Option<&Privileged<'_>>) -> Action {
        let t = percept.step;
        let position = percept.position;
        if let Some(state) = privileged
            && state.obstacles != self.obstacles_at(t)
        {
            self.desynchronised += 1;
        }
        let planned = t
            .checked_sub(self.plan_start)
            .and_then(|k| self.plan.get(k).copied());
        let on_plan = planned.is_some_and(|p| p.distance(position) <= self.params.tolerance);
        let has_next = t + 1 - self.plan_start < self.plan.len();
        if t == 0 && self.searches == 0 {
            self.avoidable = self.replan(position, t);
        } else if !(on_plan && has_next) {
            self.replan(position, t);
        }
        let k = t - self.plan_start;
        let Some(&target) = self.plan.get(k + 1) else {
            return Action {
                heading: 0.0,
                speed: 0.0,
            };
        };
        let leg = target - position;
        let length = leg.length();
        if length < 1e-6 {
            return Action {
                heading: 0.0,
                speed: 0.0,
            };
        }
        Action {
            heading: leg.y.atan2(leg.x),
            speed: (length / self.spec.agent.step_length).min(1.0),
        }
    }

    fn stats(&self) -> ControllerStats {
        ControllerStats {
            unfamiliar_steps: 0,
            decisions: self.searches,
            avoidable: self.avoidable,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::episode::{EpisodeOptions, StraightWalk, WorldPlan, run_episode, run_episode_with};

    fn room(obstacles: Vec<Disc>, start: Vec2, goal: Vec2) -> World {
        World::test_room(21, obstacles, start, goal)
    }

    /// Noise-free agent, obstacles walking straight lines: every trajectory is known.
    fn known_spec() -> NavSpec {
        let mut spec = NavSpec::default();
        spec.world.obstacle_turn_sigma = 0.0;
        spec.agent.heading_noise = 0.0;
        spec.agent.step_noise = 0.0;
        spec
    }

    /// A room where a straight walk East from (1, 5) meets a disc crossing (5, 5) at step 27.
    fn crossing_world(spec: &NavSpec) -> World {
        let (start, goal) = (Vec2::new(1.0, 5.0), Vec2::new(9.0, 5.0));
        let probe = room(
            vec![Disc {
                center: Vec2::new(5.0, 5.0),
                radius: 0.3,
            }],
            start,
            goal,
        );
        // The heading is the world stream's first draw, whatever the disc's position.
        let velocity = ObstacleSim::new(&probe, spec).velocities()[0];
        room(
            vec![Disc {
                center: Vec2::new(5.0, 5.0) - velocity * 27.0,
                radius: 0.3,
            }],
            start,
            goal,
        )
    }

    #[test]
    fn plans_around_an_obstacle_whose_trajectory_it_knows() {
        let spec = known_spec();
        let world = crossing_world(&spec);
        let options = EpisodeOptions {
            record_obstacles: true,
            ..EpisodeOptions::default()
        };
        let straight = run_episode(&spec, &world, &mut StraightWalk::east(), &options).unwrap();
        assert!(
            straight.collisions > 0,
            "the straight walk must meet the disc"
        );
        let mut oracle = Oracle::new(&spec, OracleParams::default()).unwrap();
        let record = run_episode(&spec, &world, &mut oracle, &options).unwrap();
        assert!(record.success);
        assert_eq!(record.collisions, 0);
        assert!(record.min_clearance >= 0.0);
        assert_eq!(oracle.avoidable(), Some(true));
        assert_eq!(record.stats.avoidable, Some(true));
        assert_eq!(oracle.desynchronised_steps(), 0);
        // Reading the future did not move the real obstacles: the same traces as without it.
        let (ours, theirs) = (
            &record.obstacle_traces.unwrap()[0],
            &straight.obstacle_traces.unwrap()[0],
        );
        let common = ours.len().min(theirs.len());
        assert!(common > 20);
        assert_eq!(ours[..common], theirs[..common]);
    }

    #[test]
    fn a_disc_on_the_start_is_proved_unavoidable() {
        let spec = known_spec();
        let (start, goal) = (Vec2::new(5.0, 5.0), Vec2::new(9.0, 5.0));
        // Centred on the agent: one step apart they still overlap (0.09 + 0.135 < 0.45).
        let world = room(
            vec![Disc {
                center: start,
                radius: 0.3,
            }],
            start,
            goal,
        );
        let mut oracle = Oracle::new(&spec, OracleParams::default()).unwrap();
        // The snapshot has no L* (the start is inside the disc): plan the walls only.
        let plan = WorldPlan {
            optimal: None,
            guidance: Guidance::new(&world, spec.agent.radius).unwrap(),
        };
        let options = EpisodeOptions::default();
        let record = run_episode_with(&plan, &spec, &world, &mut oracle, &options);
        assert_eq!(oracle.avoidable(), Some(false));
        assert!(record.collisions > 0 && record.success);
    }

    /// The successor test as it was: the walls' test, then [`dynamics::resolve_among`], then
    /// the margin's test against every wall and obstacle.
    fn reference_judge(
        from: Vec2,
        to: Vec2,
        radius: f32,
        margin: f32,
        walls: &[(Vec2, Vec2)],
        obstacles: &[Disc],
    ) -> Option<(bool, bool)> {
        let (mut clear, mut keeps) = (true, true);
        if to != from {
            for &(a, b) in walls {
                let d = geometry::segment_segment_distance(from, to, a, b);
                clear &= d >= radius;
                keeps &= d >= radius + margin;
            }
        }
        let outcome = crate::dynamics::resolve_among(from, to, radius, clear, obstacles);
        if outcome.blocked {
            return None;
        }
        let keeps_obstacles = obstacles.iter().all(|o| {
            geometry::distance_to_segment(o.center, from, to) >= o.radius + radius + margin
        });
        let grazes = margin > 0.0 && !outcome.collision && !(keeps && keeps_obstacles);
        Some((outcome.collision, grazes))
    }

    /// Random states among walls and obstacles placed around the margin's and the move's
    /// reach: every move's verdict (blocked, collision, graze) is the reference's.
    #[test]
    fn the_shared_successor_test_judges_every_move_as_the_episode_rule() {
        use rand::{Rng, SeedableRng};
        let spec = NavSpec::default();
        let oracle = Oracle::new(&spec, OracleParams::default()).unwrap();
        let radius = spec.agent.radius;
        let step = oracle.lattice_step();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let mut verdicts = [0usize; 4];
        for case in 0..3000 {
            let margin = if case % 4 == 0 { 0.0 } else { 0.03 };
            let from = Vec2::new(rng.random_range(-20.0..20.0), rng.random_range(-20.0..20.0));
            let around = |rng: &mut rand_chacha::ChaCha8Rng, spread: f32| {
                from + Vec2::from_angle(rng.random_range(0.0..6.3)) * rng.random_range(0.0..spread)
            };
            let walls: Vec<(Vec2, Vec2)> = (0..rng.random_range(0..4))
                .map(|_| {
                    let a = around(&mut rng, radius + margin + step);
                    (
                        a,
                        a + Vec2::from_angle(rng.random_range(0.0..6.3))
                            * rng.random_range(0.0..3.0),
                    )
                })
                .collect();
            let discs: Vec<Disc> = (0..rng.random_range(0..3))
                .map(|_| Disc {
                    center: around(&mut rng, 0.8),
                    radius: rng.random_range(0.1..0.4),
                })
                .collect();
            let magnitude = walls
                .iter()
                .flat_map(|&(a, b)| [a, b])
                .chain([from])
                .map(|q| q.abs().max_element())
                .fold(0.0, f32::max)
                + step;
            let near: Vec<WallFrom> = walls
                .iter()
                .map(|&(a, b)| WallFrom::new(from, a, b, radius + margin, magnitude))
                .collect();
            let obstacles: Vec<NearObstacle> = discs
                .iter()
                .map(|&disc| NearObstacle {
                    disc,
                    now: disc.center.distance(from),
                })
                .collect();
            for action in 0..ring::ACTIONS {
                let to = from + oracle.moves[action];
                let ours = judge(from, to, radius, margin, &near, &obstacles);
                let theirs = reference_judge(from, to, radius, margin, &walls, &discs);
                assert_eq!(ours, theirs, "case {case} action {action}");
                verdicts[match ours {
                    None => 0,
                    Some((true, _)) => 1,
                    Some((false, true)) => 2,
                    Some((false, false)) => 3,
                }] += 1;
            }
        }
        // Blocked, colliding, grazing and clean moves all occur.
        assert!(verdicts.iter().all(|&n| n > 1000), "{verdicts:?}");
    }

    /// The grid caches as the map did: the same heuristic for every point, asked in the same
    /// order, inside the world, on its border and outside the grid (the map's cells).
    #[test]
    fn the_heuristic_grid_caches_as_the_map() {
        use rand::{Rng, SeedableRng};
        let spec = known_spec();
        let world = crossing_world(&spec);
        let mut gridded = Oracle::new(&spec, OracleParams::default()).unwrap();
        gridded.reset(&world, 0);
        let mut mapped = gridded.clone();
        mapped.heuristic_grid = HeuristicGrid::default();
        assert!(gridded.heuristic_grid.width > 200 && gridded.heuristic_grid.height > 200);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(8);
        let (mut inside, mut outside, mut no_path) = (0, 0, 0);
        for _ in 0..20_000 {
            // Clustered, so that most cells are asked about more than once.
            let p = Vec2::new(rng.random_range(-2.0..12.0), rng.random_range(-2.0..12.0));
            let p = (p * 4.0).round() / 4.0 + Vec2::splat(rng.random_range(-0.03..0.03));
            let cell = gridded.cell_of(p);
            match gridded.heuristic_grid.slot(cell) {
                Some(_) => inside += 1,
                None => outside += 1,
            }
            let (a, b) = (gridded.heuristic_at(p, cell), mapped.heuristic_at(p, cell));
            assert_eq!(a.map(f32::to_bits), b.map(f32::to_bits), "{p}");
            no_path += usize::from(a.is_none());
        }
        assert!(inside > 1000 && outside > 1000 && no_path > 1000);
        // Distinct cells, distinct slots.
        let grid = &gridded.heuristic_grid;
        let corner = (grid.x0, grid.y0);
        assert_eq!(grid.slot(corner), Some(0));
        assert_eq!(grid.slot((corner.0 + 1, corner.1)), Some(1));
        assert_eq!(grid.slot((corner.0, corner.1 + 1)), Some(grid.width));
        assert_eq!(grid.slot((corner.0 - 1, corner.1)), None);
        assert_eq!(grid.slot((corner.0 + grid.width as i32, corner.1)), None);
    }

    #[test]
    fn the_inlined_floor_is_the_floor() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let special = [
            0.0,
            -0.0,
            0.5,
            -0.5,
            1.0,
            -1.0,
            -1e-30,
            2147483520.0,
            -2147483648.0,
            -2147483904.0,
            3e9,
            -3e9,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::NAN,
        ];
        let random = (0..10_000).map(|_| rng.random_range(-1e4f32..1e4));
        for x in special.into_iter().chain(random) {
            assert_eq!(floor_to_i32(x), x.floor() as i32, "{x}");
        }
    }

    /// The open list's packed key orders as the entries did: (collisions, f) ascending, then
    /// g descending, then index ascending, `f32::total_cmp` for the costs.
    #[test]
    fn the_packed_open_key_orders_as_the_entries() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
        let costs = [0.0, -0.0, 1.5, 1.5, 2.25, 1e-40, 1e30, f32::INFINITY];
        let entry = |rng: &mut rand_chacha::ChaCha8Rng| {
            (
                rng.random_range(0..3u32),
                if rng.random_bool(0.5) {
                    costs[rng.random_range(0..costs.len())]
                } else {
                    rng.random_range(0.0..100.0f32)
                },
                costs[rng.random_range(0..costs.len())],
                rng.random_range(0..5u32),
            )
        };
        for _ in 0..20_000 {
            let (a, b) = (entry(&mut rng), entry(&mut rng));
            // A max-heap pops the greatest: the fewest collisions, lowest f, deepest, earliest.
            let expected =
                b.0.cmp(&a.0)
                    .then(b.1.total_cmp(&a.1))
                    .then(a.2.total_cmp(&b.2))
                    .then(b.3.cmp(&a.3));
            let ours = open_key(a.0, a.1, a.2, a.3).cmp(&open_key(b.0, b.1, b.2, b.3));
            assert_eq!(ours, expected, "{a:?} {b:?}");
            assert_eq!(open_index(open_key(a.0, a.1, a.2, a.3)), a.3);
        }
    }

    #[test]
    fn is_privileged_named_and_checks_its_parameters() {
        let spec = NavSpec::default();
        let oracle = Oracle::new(&spec, OracleParams::default()).unwrap();
        assert!(oracle.privileged());
        assert_eq!(oracle.name(), "oracle");
        let bad = OracleParams {
            lattice_speed: 1.5,
            ..OracleParams::default()
        };
        assert!(matches!(
            Oracle::new(&spec, bad),
            Err(OracleParamsError::LatticeSpeed(_))
        ));
    }
}
