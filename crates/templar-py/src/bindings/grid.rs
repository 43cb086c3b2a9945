//! `GridCore`: the Rust side of `templar/Grid-v0` (`templar.grid.GridEnv`): one agent in one
//! world of the grid domain (crates/templar-grid), stepped by templar-grid's own `Sim`.

use std::collections::HashMap;

use numpy::{PyArray1, PyArray3, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use templar_grid::agent::{ACTIONS, Sim};
use templar_grid::map::Cell;
use templar_grid::patch::DIM;
use templar_grid::plan::Snapshot;
use templar_grid::spec::{GridSpec, SpecError};
use templar_grid::world::World;

use super::{error, parse_as, reward_from, step_cap};
use crate::episode::Reward;

/// One episode: the sim (owning its world), the static distances, the counters.
struct Running {
    sim: Sim<'static>,
    distance: HashMap<Cell, usize>,
    optimal: Option<usize>,
    cap: usize,
    collisions: usize,
    /// The agent's cells so far, the start first.
    trajectory: Vec<Cell>,
}

impl Running {
    fn distance(&self) -> f32 {
        self.distance
            .get(&self.sim.agent())
            .map_or(f32::INFINITY, |&d| d as f32)
    }

    fn reached(&self) -> bool {
        self.sim.agent() == self.sim.world().goal
    }
}

/// One grid environment.
#[pyclass(module = "templar._core")]
pub struct GridCore {
    spec: GridSpec,
    /// As the navigation env's, progress counted in cells of BFS distance.
    reward: Reward,
    max_steps: Option<usize>,
    run: Option<Running>,
}

fn spec_field(e: &SpecError) -> String {
    match e {
        SpecError::Field { field, .. } => (*field).to_owned(),
        #[allow(unreachable_patterns)]
        _ => String::new(),
    }
}

#[pymethods]
impl GridCore {
    /// A grid environment under `spec` (a dict of `GridSpec`'s schema: `map`, `agent`, ...),
    /// with `reward` (a dict of `Reward`'s fields) and `max_steps` replacing the step cap
    /// (`eval.step_factor * L*`).
    #[new]
    #[pyo3(signature = (spec = None, reward = None, max_steps = None))]
    fn new(
        py: Python<'_>,
        spec: Option<&Bound<'_, PyAny>>,
        reward: Option<&Bound<'_, PyAny>>,
        max_steps: Option<usize>,
    ) -> PyResult<Self> {
        let spec: GridSpec = parse_as(py, spec, "spec", "")?;
        spec.validate()
            .map_err(|e| error(py, "SpecError", &e.to_string(), &spec_field(&e)))?;
        let reward = reward_from(py, reward)?;
        let max_steps = step_cap(py, max_steps)?;
        Ok(Self {
            spec,
            reward,
            max_steps,
            run: None,
        })
    }

    /// The spec as a dict.
    fn spec<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        super::from_json(py, &serde_json::to_string(&self.spec).unwrap_or_default())
    }

    /// Starts an episode in the world of seed `world_seed` (`World::generate`); returns the
    /// 5x5 patch and the info dict.
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        world_seed: u64,
    ) -> PyResult<(Bound<'py, PyArray1<f32>>, Bound<'py, PyDict>)> {
        let world = World::generate(&self.spec.map, world_seed)
            .map_err(|e| error(py, "WorldError", &e.to_string(), "world"))?;
        let none = Default::default();
        let distance = Snapshot {
            map: &world.map,
            occupied: &none,
        }
        .distances_from(world.goal)
        .into_iter()
        .collect();
        let optimal = world.optimal_length();
        let cap = self
            .max_steps
            .unwrap_or(self.spec.eval.step_factor * optimal.unwrap_or(0).max(1));
        let (start, seed) = (world.start, world.seed);
        let run = Running {
            sim: Sim::owning(world, &self.spec.agent, start, seed),
            distance,
            optimal,
            cap,
            collisions: 0,
            trajectory: vec![start],
        };
        let out = (observe(py, &run), info(py, &run)?);
        self.run = Some(run);
        Ok(out)
    }

    /// One step of action `a` (`0..4`: East, North, West, South; `4`: wait).
    #[allow(clippy::type_complexity)]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        a: i64,
    ) -> PyResult<(
        Bound<'py, PyArray1<f32>>,
        f32,
        bool,
        bool,
        Bound<'py, PyDict>,
    )> {
        let action = usize::try_from(a)
            .ok()
            .filter(|&a| a < ACTIONS)
            .ok_or_else(|| {
                error(
                    py,
                    "ActionError",
                    &format!("action {a} is out of range: accepted 0..=4 (E, N, W, S, wait)"),
                    "action",
                )
            })?;
        let reward = self.reward;
        let run = self
            .run
            .as_mut()
            .filter(|r| !r.reached() && r.sim.steps() < r.cap)
            .ok_or_else(|| {
                error(
                    py,
                    "ActionError",
                    "the episode is over or was never started: call reset()",
                    "action",
                )
            })?;
        let before = run.distance();
        let collided = run.sim.step(action).collided();
        run.collisions += usize::from(collided);
        run.trajectory.push(run.sim.agent());
        let after = run.distance();
        let progress = if before.is_finite() && after.is_finite() {
            before - after
        } else {
            0.0
        };
        let terminated = run.reached();
        let truncated = !terminated && run.sim.steps() >= run.cap;
        let r = reward.of(progress, collided, terminated);
        Ok((observe(py, run), r, terminated, truncated, info(py, run)?))
    }

    /// The frame of the episode (`render_mode="rgb_array"`): `cell` pixels per cell,
    /// `(height * cell, width * cell, 3)` uint8, North up; None before the first reset.
    fn render<'py>(
        &self,
        py: Python<'py>,
        cell: usize,
    ) -> PyResult<Option<Bound<'py, PyArray3<u8>>>> {
        let Some(run) = &self.run else {
            return Ok(None);
        };
        let cell = cell.clamp(1, 64);
        let map = &run.sim.world().map;
        let (w, h) = (map.width(), map.height());
        let pixels = grid_frame(run, cell);
        Ok(Some(PyArray1::from_vec(py, pixels).reshape([
            h * cell,
            w * cell,
            3,
        ])?))
    }
}

/// Colours of a grid frame (the navigation frame's for obstacles, agent and trajectory).
const FREE: [u8; 3] = [245, 245, 245];
const WALL: [u8; 3] = [60, 60, 60];
const TRAJECTORY: [u8; 3] = [40, 90, 200];
const GOAL: [u8; 3] = [40, 160, 70];
const OBSTACLE: [u8; 3] = [200, 60, 50];
const AGENT: [u8; 3] = [30, 60, 160];

/// The RGB pixels of `run`'s world: walls, the cells visited, the goal, the obstacles now and
/// the agent (later layers over earlier ones), `cell` pixels a side, top row the highest y.
fn grid_frame(run: &Running, cell: usize) -> Vec<u8> {
    let world = run.sim.world();
    let (w, h) = (world.map.width(), world.map.height());
    let mut colour: Vec<[u8; 3]> = (0..w * h)
        .map(|i| {
            let c = ((i % w) as i32, (i / w) as i32);
            if world.map.is_wall(c) { WALL } else { FREE }
        })
        .collect();
    let mut set = |c: Cell, rgb: [u8; 3]| {
        if let (Ok(x), Ok(y)) = (usize::try_from(c.0), usize::try_from(c.1))
            && x < w
            && y < h
        {
            colour[y * w + x] = rgb;
        }
    };
    for &c in &run.trajectory {
        set(c, TRAJECTORY);
    }
    set(world.goal, GOAL);
    for &c in run.sim.obstacles().cells() {
        set(c, OBSTACLE);
    }
    set(run.sim.agent(), AGENT);
    let mut pixels = Vec::with_capacity(w * h * cell * cell * 3);
    for row in (0..h).rev() {
        for _ in 0..cell {
            for x in 0..w {
                for _ in 0..cell {
                    pixels.extend_from_slice(&colour[row * w + x]);
                }
            }
        }
    }
    pixels
}

fn observe<'py>(py: Python<'py>, run: &Running) -> Bound<'py, PyArray1<f32>> {
    let mut patch = vec![0.0; DIM];
    run.sim.observe(&mut patch);
    PyArray1::from_vec(py, patch)
}

fn info<'py>(py: Python<'py>, run: &Running) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let world = run.sim.world();
    let seed = PyArray1::from_slice(py, &[world.seed]).get_item(0)?;
    d.set_item("world_seed", seed)?;
    d.set_item("step", run.sim.steps())?;
    d.set_item("step_cap", run.cap)?;
    d.set_item("optimal_length", run.optimal.map_or(f64::NAN, |l| l as f64))?;
    d.set_item("collisions", run.collisions)?;
    d.set_item("success", run.reached())?;
    d.set_item("position", [run.sim.agent().0, run.sim.agent().1])?;
    d.set_item("goal", [world.goal.0, world.goal.1])?;
    d.set_item("static_distance", run.distance())?;
    Ok(d)
}
