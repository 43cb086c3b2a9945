//! The geometry property sweep, shared by the CI slice (`tests/geometry_sweep.rs`) and the full
//! run (`examples/geometry_sweep.rs`, `bench/geometry_sweep.sh`).
//!
//! Sweep world `i` draws a spec far wider than the paper's (agent radius 0.05-0.4, 0-40
//! obstacles of radius 0.05-1.0, scale 1-50 m, 3-30 sides) and runs two checks:
//! - *generated*: `World::generate_unchecked` (bounded draws), then `L*` and `Guidance` on the
//!   world it returns; on a subsample `L*` is checked against the grid A* reference within
//!   `grid::bound`;
//! - *raw*: the same boundary generator, then obstacles, start and goal thrown anywhere in the
//!   bounding box (overlapping each other and the walls, the degenerate inputs the old
//!   triangulation failed on), and `L*` on that.
//!
//! A panic anywhere is a failure of the sweep (nothing catches it); an error other than the
//! expected ones (a blocked start or goal, a refused world) is counted as a failure too.

#![allow(dead_code)] // each user takes the parts it needs

use std::time::Instant;

use glam::Vec2;
use rand::Rng;
use templar_nav::planning::{Guidance, PlanError, grid, optimal_path};
use templar_nav::spec::WorldSpec;
use templar_nav::streams;
use templar_nav::world::{self, Disc, World, WorldError};

/// Grid checks are skipped above this many cells (cost); the count checked is reported.
pub const GRID_CELL_LIMIT: usize = 400_000;

/// How far `L*` may be from the visibility graph's length (both exact on the same shapes;
/// measured differences up to 3e-4, from the mesh's snapping and the graph's tangency margin).
pub const VISIBILITY_AGREEMENT: f32 = 1e-3;

/// What one sweep world gave.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Outcome {
    /// The world seed.
    pub seed: u64,
    /// `Some(L*)` if the generator returned a world.
    pub generated: Option<f32>,
    /// Generation refused with the bounded-draws error.
    pub refused: bool,
    /// Why, then.
    pub rejections: Option<world::Rejections>,
    /// The raw world was planned: `Some(connected)`; `None` if the planner refused its start
    /// or goal (an expected error).
    pub raw_connected: Option<bool>,
    /// Unexpected errors (a triangulation conflict, a generated world `L*` rejects...).
    pub failures: Vec<String>,
    /// The grid check ran: `Some(Ok(_))` within bound or the grid disconnected, `Some(Err)` a
    /// length outside the bound, `None` not run.
    pub grid: Option<Result<GridAgreement, String>>,
    /// Wall time for the whole world, seconds.
    pub seconds: f64,
    /// Of which: generation, guidance, grid check, raw world (seconds).
    pub stages: [f64; 4],
}

/// A grid check that passed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum GridAgreement {
    /// Both found a path: the grid not shorter than `grid::bound` allows, the grid of a
    /// `grid::thinner` disc not longer.
    Within,
    /// The grid found no path (a gap within a cell of the disc's diameter).
    GridDisconnected,
}

/// The wide spec of sweep world `index` and its agent radius.
pub fn draw_spec(sweep_seed: u64, index: u64) -> (WorldSpec, f32, u64) {
    let mut rng = templar::seed::stream(sweep_seed, index, streams::SWEEP);
    let sides = rng.random_range(3..=30);
    let scale = rng.random_range(1.0..=50.0f32);
    let count = rng.random_range(0..=40);
    let radius_max = rng.random_range(0.05..=1.0f32);
    let spec = WorldSpec {
        sides_min: sides,
        sides_max: sides,
        scale_min: scale,
        scale_max: scale,
        obstacles_min: count,
        obstacles_max: count,
        obstacle_radius_min: 0.05,
        obstacle_radius_max: radius_max,
        start_goal_min_distance: (0.5 * scale).min(3.0),
        ..WorldSpec::default()
    };
    let agent_radius = rng.random_range(0.05..=0.4f32);
    (spec, agent_radius, templar::seed::mix(sweep_seed, index))
}

/// What to run on a sweep world.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Checks {
    /// The raw world only (about a millisecond).
    Raw,
    /// Generation, `L*` and guidance too (tens of milliseconds at 30 sides).
    Generated,
    /// And the grid A* comparison (where the grid is small enough).
    Grid,
}

/// Runs sweep world `index`.
pub fn run(sweep_seed: u64, index: u64, checks: Checks) -> Outcome {
    let clock = Instant::now();
    let (spec, agent_radius, seed) = draw_spec(sweep_seed, index);
    let mut outcome = Outcome {
        seed,
        ..Outcome::default()
    };
    let generated = match checks {
        Checks::Raw => None,
        Checks::Generated | Checks::Grid => {
            Some(World::generate_unchecked(&spec, agent_radius, seed))
        }
    };
    match generated {
        None => {}
        Some(Ok(world)) => {
            outcome.stages[0] = clock.elapsed().as_secs_f64();
            check_generated(&world, agent_radius, checks == Checks::Grid, &mut outcome)
        }
        Some(Err(WorldError::GenerationFailed { rejections, .. })) => {
            outcome.refused = true;
            outcome.rejections = Some(rejections);
        }
        Some(Err(e)) => outcome.failures.push(format!("generation: {e}")),
    }
    let raw_clock = Instant::now();
    let mut rng = templar::seed::stream(seed, 1, streams::SWEEP);
    let raw = raw_world(&spec, seed, &mut rng);
    match raw.as_ref().map(|w| optimal_path(w, agent_radius)) {
        None => {}
        Some(Ok(path)) => outcome.raw_connected = Some(path.is_some()),
        Some(Err(PlanError::StartBlocked(_) | PlanError::GoalBlocked(_))) => {}
        Some(Err(e)) => outcome.failures.push(format!("raw world: {e}")),
    }
    outcome.stages[3] = raw_clock.elapsed().as_secs_f64();
    outcome.seconds = clock.elapsed().as_secs_f64();
    outcome
}

fn check_generated(world: &World, agent_radius: f32, grid_check: bool, outcome: &mut Outcome) {
    let path = match optimal_path(world, agent_radius) {
        Ok(Some(path)) => path,
        other => {
            outcome
                .failures
                .push(format!("generated world has no L*: {other:?}"));
            return;
        }
    };
    outcome.generated = Some(path.length);
    let clock = Instant::now();
    if let Err(e) = Guidance::new(world, agent_radius) {
        outcome.failures.push(format!("guidance: {e}"));
    }
    outcome.stages[1] = clock.elapsed().as_secs_f64();
    let clock = Instant::now();
    let cell = agent_radius / 4.0;
    if grid_check && grid::cell_count(world, cell) <= GRID_CELL_LIMIT {
        let (lower, upper) = grid::bound(path.length, cell);
        let exact = grid::grid_length(world, agent_radius, cell);
        let thinner = grid::grid_length(world, grid::thinner(agent_radius, cell), cell);
        outcome.grid = Some(match (exact, thinner) {
            (_, Some(t)) if t > upper => {
                Err(format!("thinner grid {t} > {upper} of L* {}", path.length))
            }
            (Some(g), _) if g < lower => Err(format!("grid {g} < {lower} of L* {}", path.length)),
            (None, _) => Ok(GridAgreement::GridDisconnected),
            (Some(_), None) => Err(format!("thinner grid disconnected, L* {}", path.length)),
            _ => Ok(GridAgreement::Within),
        });
        // The exact visibility graph on the same shapes, independent of navmesh and polyanya.
        match Guidance::snapshot(world, agent_radius).map(|g| g.path(world.start)) {
            Ok(Some(v)) if (v.length - path.length).abs() <= VISIBILITY_AGREEMENT * v.length => {}
            other => outcome.failures.push(format!(
                "L* {} but the visibility graph gives {:?}",
                path.length,
                other.map(|p| p.map(|p| p.length))
            )),
        }
    }
    outcome.stages[2] = clock.elapsed().as_secs_f64();
}

/// The generator's boundary with obstacles, start and goal anywhere in its bounding box.
fn raw_world(spec: &WorldSpec, seed: u64, rng: &mut impl Rng) -> Option<World> {
    let boundary = world::random_boundary(spec, 0.0, rng)?;
    let (low, high) = boundary
        .iter()
        .fold((Vec2::INFINITY, Vec2::NEG_INFINITY), |(l, h), v| {
            (l.min(*v), h.max(*v))
        });
    let point = |rng: &mut dyn rand::RngCore| {
        Vec2::new(
            rng.random_range(low.x..=high.x),
            rng.random_range(low.y..=high.y),
        )
    };
    let obstacles = (0..spec.obstacles_max)
        .map(|_| Disc {
            center: point(rng),
            radius: rng.random_range(spec.obstacle_radius_min..=spec.obstacle_radius_max),
        })
        .collect();
    Some(World {
        seed,
        boundary,
        obstacles,
        start: point(rng),
        goal: point(rng),
    })
}

/// Totals over a range of sweep worlds.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Totals {
    /// Worlds run.
    pub worlds: usize,
    /// Generated worlds (with an `L*`).
    pub generated: usize,
    /// Generation refused (bounded draws ran out).
    pub refused: usize,
    /// Raw worlds planned (connected or not).
    pub raw_planned: usize,
    /// Raw worlds connected.
    pub raw_connected: usize,
    /// Grid checks run / within bound / grid disconnected / out of bound.
    pub grid_checked: usize,
    /// Grid length within the bound.
    pub grid_within: usize,
    /// Grid found no path where `L*` did.
    pub grid_disconnected: usize,
    /// Failures, with the world: every one is a bug.
    pub failures: Vec<(u64, u64, String)>,
    /// Worlds slower than the time bound: (index, seed, seconds).
    pub slow: Vec<(u64, u64, f64)>,
    /// The slowest world, seconds.
    pub max_seconds: f64,
    /// Summed stage times (generation, guidance, grid, raw), seconds.
    pub stage_seconds: [f64; 4],
}

impl Totals {
    /// Adds world `index`'s outcome; `bound_seconds` is the per-world time bound.
    pub fn add(&mut self, index: u64, outcome: &Outcome, bound_seconds: f64) {
        self.worlds += 1;
        self.generated += usize::from(outcome.generated.is_some());
        self.refused += usize::from(outcome.refused);
        self.raw_planned += usize::from(outcome.raw_connected.is_some());
        self.raw_connected += usize::from(outcome.raw_connected == Some(true));
        match &outcome.grid {
            None => {}
            Some(result) => {
                self.grid_checked += 1;
                match result {
                    Ok(GridAgreement::Within) => self.grid_within += 1,
                    Ok(GridAgreement::GridDisconnected) => self.grid_disconnected += 1,
                    Err(e) => self.failures.push((index, outcome.seed, e.clone())),
                }
            }
        }
        for f in &outcome.failures {
            self.failures.push((index, outcome.seed, f.clone()));
        }
        if outcome.seconds > bound_seconds {
            self.slow.push((index, outcome.seed, outcome.seconds));
        }
        self.max_seconds = self.max_seconds.max(outcome.seconds);
        for (total, stage) in self.stage_seconds.iter_mut().zip(outcome.stages) {
            *total += stage;
        }
    }
}
