//! `NavCore`: the Rust side of `templar.NavigationEnv` (one world, stepped from Python).

use numpy::{PyArray1, PyArray2, PyArray3, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use serde::{Deserialize, Serialize};
use templar_nav::actions::Action;

use super::spec::Spec;
use super::{driver_from, error, from_json, world_error, world_source};
use crate::driver::{self, Driver, StepError, discrete_action};
use crate::episode::{Episode, Reward};
use crate::render::{Scene, frame};
use crate::worlds::WorldSource;

/// The world seed of the `k`-th episode after `reset(seed=base)`.
#[pyfunction]
pub fn episode_world_seed(base: u64, k: u64) -> u64 {
    driver::episode_world_seed(base, k)
}

/// A step error as the Python exception gymnasium users expect.
pub fn step_error(py: Python<'_>, e: &StepError) -> PyErr {
    match e {
        StepError::NeedsReset => {
            let class = py
                .import("gymnasium.error")
                .and_then(|m| m.getattr("ResetNeeded"));
            match class.and_then(|c| c.call1((e.to_string(),))) {
                Ok(instance) => PyErr::from_value(instance),
                Err(err) => err,
            }
        }
        StepError::Action(_) => error(py, "ActionError", &e.to_string(), "action"),
    }
}

/// The info dict of the episode now (fresh objects every call).
pub fn info<'py>(py: Python<'py>, e: &Episode, privileged: bool) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let w = &e.world().world;
    let (collisions, blocked, struck) = e.collisions();
    d.set_item("step", e.steps())?;
    // A numpy uint64: seeds use all 64 bits, and gymnasium's vector envs gather info values
    // into arrays of the value's type (a Python int above 2^63 overflows their int64).
    let seed = numpy::PyArray1::from_slice(py, &[w.seed]).get_item(0)?;
    d.set_item("world_seed", seed)?;
    d.set_item("path_length", e.path_length())?;
    d.set_item("optimal_length", e.optimal_length().unwrap_or(f32::NAN))?;
    d.set_item("collisions", collisions)?;
    d.set_item("blocked_steps", blocked)?;
    d.set_item("struck_steps", struck)?;
    d.set_item("step_cap", e.step_cap())?;
    d.set_item("success", e.reached())?;
    d.set_item(
        "position",
        PyArray1::from_slice(py, &e.position().to_array()),
    )?;
    d.set_item("goal", PyArray1::from_slice(py, &w.goal.to_array()))?;
    d.set_item(
        "guidance",
        PyArray1::from_slice(py, &e.guidance().to_array()),
    )?;
    d.set_item("static_distance", e.static_distance())?;
    if privileged {
        let discs: Vec<[f32; 3]> = e
            .obstacles()
            .iter()
            .map(|o| [o.center.x, o.center.y, o.radius])
            .collect();
        let velocities: Vec<[f32; 2]> = e.velocities().iter().map(|v| v.to_array()).collect();
        d.set_item(
            "obstacles",
            numpy::PyArray2::from_vec2(py, &to_rows(&discs))?,
        )?;
        d.set_item(
            "velocities",
            PyArray2::from_vec2(py, &to_rows(&velocities))?,
        )?;
    }
    Ok(d)
}

fn to_rows<const N: usize>(rows: &[[f32; N]]) -> Vec<Vec<f32>> {
    rows.iter().map(|r| r.to_vec()).collect()
}

/// What a step returns: observation, reward, terminated, truncated, info.
type StepOut<'py> = (
    Bound<'py, PyArray1<f32>>,
    f32,
    bool,
    bool,
    Bound<'py, PyDict>,
);

/// What a pickled environment holds: its settings and the history of its episode.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct State {
    spec: String,
    reward: Reward,
    step_cap: Option<usize>,
    privileged: bool,
    world_seed: Option<u64>,
    geojson: Option<(String, u64)>,
    actions: Vec<Action>,
}

/// One navigation episode at a time, stepped by the caller.
#[pyclass(module = "templar._core")]
pub struct NavCore {
    spec: Spec,
    driver: Driver,
    privileged: bool,
    ranges: Vec<f32>,
}

impl NavCore {
    fn episode(&self, py: Python<'_>) -> PyResult<&Episode> {
        self.driver
            .episode()
            .ok_or_else(|| step_error(py, &StepError::NeedsReset))
    }

    fn observe<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f32>>> {
        let rays = self.driver.nav().sensors.rays;
        self.ranges.resize(rays, 0.0);
        let mut ranges = std::mem::take(&mut self.ranges);
        self.episode(py)?.observe(&mut ranges);
        let array = PyArray1::from_slice(py, &ranges);
        self.ranges = ranges;
        Ok(array)
    }

    fn step_with<'py>(&mut self, py: Python<'py>, action: Action) -> PyResult<StepOut<'py>> {
        let t = self.driver.step(action).map_err(|e| step_error(py, &e))?;
        let obs = self.observe(py)?;
        let info = info(py, self.episode(py)?, self.privileged)?;
        Ok((obs, t.reward, t.terminated, t.truncated, info))
    }
}

#[pymethods]
impl NavCore {
    /// `spec`: a dict/Spec (domain part used); `reward`: a dict of `Reward` fields;
    /// `max_steps`: replaces the spec's step cap; `privileged`: obstacles in `info`.
    #[new]
    #[pyo3(signature = (spec = None, reward = None, max_steps = None, privileged = false))]
    fn new(
        py: Python<'_>,
        spec: Option<&Bound<'_, PyAny>>,
        reward: Option<&Bound<'_, PyAny>>,
        max_steps: Option<usize>,
        privileged: bool,
    ) -> PyResult<Self> {
        let (inner, driver) = driver_from(py, spec, reward, max_steps)?;
        Ok(Self {
            driver,
            spec: Spec { inner },
            privileged,
            ranges: Vec::new(),
        })
    }

    /// The spec.
    #[getter]
    fn spec(&self) -> Spec {
        self.spec.clone()
    }

    /// Number of range sensors.
    #[getter]
    fn rays(&self) -> usize {
        self.driver.nav().sensors.rays
    }

    /// Starts an episode in `world` (a seed, a `World`, or a GeoJSON dict whose missing seed is
    /// `default_seed`); returns `(observation, info)` with `info["world"]` the `World`.
    #[pyo3(signature = (world, default_seed = 0))]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        world: &Bound<'py, PyAny>,
        default_seed: u64,
    ) -> PyResult<(Bound<'py, PyArray1<f32>>, Bound<'py, PyDict>)> {
        let source = world_source(world, default_seed)?;
        self.driver.reset(source).map_err(|e| world_error(py, &e))?;
        let obs = self.observe(py)?;
        let episode = self.episode(py)?;
        let info = info(py, episode, self.privileged)?;
        let world = super::world::World {
            inner: std::sync::Arc::clone(&episode.world().world),
        };
        info.set_item("world", world)?;
        Ok((obs, info))
    }

    /// One step of discrete action `a` (`0..16`: heading `2 pi a / 16` at full speed; `16`:
    /// wait): `(observation, reward, terminated, truncated, info)`.
    fn step_discrete<'py>(&mut self, py: Python<'py>, a: i64) -> PyResult<StepOut<'py>> {
        let action = discrete_action(a).map_err(|e| step_error(py, &e))?;
        self.step_with(py, action)
    }

    /// One step toward `heading` (radians, counter-clockwise from East) at `speed` (a fraction
    /// of the full step, clamped to [0, 1]).
    fn step_continuous<'py>(
        &mut self,
        py: Python<'py>,
        heading: f32,
        speed: f32,
    ) -> PyResult<StepOut<'py>> {
        self.step_with(py, Action { heading, speed })
    }

    /// The current world as GeoJSON (a dict), as `templar world --geojson` writes it.
    fn world_geojson<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let world = &self.episode(py)?.world().world;
        let value = templar_nav::geojson::world_to_geojson(world, self.driver.nav());
        from_json(py, &value.to_string())
    }

    /// A `size` x `size` x 3 RGB frame of the episode now.
    #[pyo3(signature = (size = 400))]
    fn render<'py>(&self, py: Python<'py>, size: u32) -> PyResult<Bound<'py, PyArray3<u8>>> {
        let e = self.episode(py)?;
        let scene = Scene {
            world: &e.world().world,
            obstacles: e.obstacles(),
            trajectory: e.trajectory(),
            agent_radius: self.driver.nav().agent.radius,
        };
        let size = size.clamp(16, 4096);
        let pixels = frame(&scene, size);
        let side = size as usize;
        PyArray1::from_vec(py, pixels).reshape([side, side, 3])
    }

    /// The settings and the current episode's history, as JSON (for pickling).
    fn state(&self) -> PyResult<String> {
        let (world_seed, geojson, actions) = match self.driver.history() {
            Some((WorldSource::Seed(s), actions)) => (Some(*s), None, actions.to_vec()),
            Some((WorldSource::GeoJson { text, default_seed }, actions)) => {
                (None, Some((text.clone(), *default_seed)), actions.to_vec())
            }
            None => (None, None, Vec::new()),
        };
        let state = State {
            spec: serde_json::to_string(&self.spec.inner).unwrap_or_default(),
            reward: self.driver.reward(),
            step_cap: self.driver.step_cap(),
            privileged: self.privileged,
            world_seed,
            geojson,
            actions,
        };
        serde_json::to_string(&state)
            .map_err(|e| pyo3::exceptions::PyValueError::new_err(e.to_string()))
    }

    /// The environment a [`NavCore::state`] describes, its episode replayed to the same step.
    #[staticmethod]
    fn from_state(py: Python<'_>, state: &str) -> PyResult<Self> {
        let s: State = serde_json::from_str(state).map_err(|e| {
            error(
                py,
                "SpecError",
                &format!("invalid environment state: {e}"),
                "",
            )
        })?;
        let spec = crate::spec::parse_spec(&s.spec).map_err(|e| super::spec::spec_error(py, &e))?;
        let mut core = Self {
            driver: Driver::new(spec.nav(), s.reward, s.step_cap),
            spec: Spec { inner: spec },
            privileged: s.privileged,
            ranges: Vec::new(),
        };
        let source = match (s.world_seed, s.geojson) {
            (Some(seed), _) => Some(WorldSource::Seed(seed)),
            (None, Some((text, default_seed))) => Some(WorldSource::GeoJson { text, default_seed }),
            (None, None) => None,
        };
        if let Some(source) = source {
            core.driver
                .replay(source, &s.actions)
                .map_err(|e| world_error(py, &e))?;
        }
        Ok(core)
    }

    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, (String,))> {
        let from_state = slf.get_type().getattr("from_state")?;
        Ok((from_state, (slf.borrow().state()?,)))
    }
}
