//! `templar.agents`: any controller of the registry (the capability agents too), acting inside
//! a Python loop from the observation and the info of `templar.NavigationEnv`.

use std::sync::{Arc, Mutex, MutexGuard};

use glam::Vec2;
use numpy::{PyArray1, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use templar_nav::agents::capability::world_index;
use templar_nav::agents::registry;
use templar_nav::episode::{Controller, Percept, Privileged, controller_seed};
use templar_nav::world::Disc;

use super::error;
use super::pipeline::{Library, agent_error, spec_or_library};
use super::world::World;

/// The agent names `make` knows.
#[pyfunction]
pub fn agent_names() -> Vec<&'static str> {
    registry::KNOWN.to_vec()
}

/// A navigation controller: `act(obs, info)` returns the next action.
#[pyclass(module = "templar._core")]
pub struct Agent {
    name: String,
    /// Behind a lock only because Python classes must be shareable between threads.
    controller: Mutex<Box<dyn Controller + Send>>,
    discrete: bool,
    ready: bool,
}

fn item<'py>(py: Python<'py>, info: &Bound<'py, PyDict>, key: &str) -> PyResult<Bound<'py, PyAny>> {
    info.get_item(key)?.ok_or_else(|| {
        error(
            py,
            "AgentError",
            &format!("info has no `{key}`: pass the info of templar.NavigationEnv"),
            key,
        )
    })
}

fn vec2(value: &Bound<'_, PyAny>) -> PyResult<Vec2> {
    let v: Vec<f32> = value.extract()?;
    Ok(Vec2::new(
        v.first().copied().unwrap_or(f32::NAN),
        v.get(1).copied().unwrap_or(f32::NAN),
    ))
}

impl Agent {
    fn controller(&self) -> MutexGuard<'_, Box<dyn Controller + Send>> {
        // A panic while the lock was held cannot leave a controller half-updated in a way
        // that matters more than the panic itself: take it back.
        self.controller.lock().unwrap_or_else(|p| p.into_inner())
    }
}

#[pymethods]
impl Agent {
    /// The agent `name` of the registry for `spec` (default: the library's training spec),
    /// acting from `library` when it needs one; `discrete` makes `act` return action indices.
    #[new]
    #[pyo3(signature = (name, library = None, spec = None, discrete = false))]
    fn new(
        py: Python<'_>,
        name: &str,
        library: Option<&Library>,
        spec: Option<&Bound<'_, PyAny>>,
        discrete: bool,
    ) -> PyResult<Self> {
        let spec = spec_or_library(spec, library)?;
        let shared = library.map(|l| Arc::clone(&l.inner));
        let controller =
            registry::build(name, &spec, shared.as_ref()).map_err(|e| agent_error(py, &e))?;
        Ok(Self {
            name: name.to_owned(),
            controller: Mutex::new(controller),
            discrete,
            ready: false,
        })
    }

    /// The agent's name.
    #[getter]
    fn name(&self) -> &str {
        &self.name
    }

    /// Whether the agent needs the true obstacle states (`NavigationEnv(privileged=True)`).
    #[getter]
    fn privileged(&self) -> bool {
        self.controller().privileged()
    }

    /// Prepares the agent for an episode in `world` (`info["world"]`, or a GeoJSON dict).
    fn reset(&mut self, world: &Bound<'_, PyAny>) -> PyResult<()> {
        let world = World::from_value(world)?;
        let world = world.inner.as_ref();
        self.controller().reset(world, controller_seed(world));
        self.ready = true;
        Ok(())
    }

    /// The action for `obs` (the ranges, or the Dict observation) and the env's `info`; an
    /// `info` holding `world` (as `reset` returns it) starts a new episode first. Returns
    /// `[heading, speed]` (float32), or an index in `0..17` for a discrete agent.
    fn act<'py>(
        &mut self,
        py: Python<'py>,
        obs: &Bound<'py, PyAny>,
        info: &Bound<'py, PyDict>,
    ) -> PyResult<Bound<'py, PyAny>> {
        if let Some(world) = info.get_item("world")? {
            self.reset(&world)?;
        }
        if !self.ready {
            return Err(error(
                py,
                "AgentError",
                "the agent has not seen a world: pass the info of env.reset() first",
                "world",
            ));
        }
        let ranges = match obs.cast::<PyDict>() {
            Ok(d) => item(py, d, "ranges")?,
            Err(_) => obs.clone(),
        };
        let ranges: PyReadonlyArray1<'_, f32> = ranges.extract()?;
        let percept = Percept {
            step: item(py, info, "step")?.extract()?,
            ranges: ranges.as_slice()?,
            position: vec2(&item(py, info, "position")?)?,
            goal: vec2(&item(py, info, "goal")?)?,
            guidance: vec2(&item(py, info, "guidance")?)?,
            static_distance: item(py, info, "static_distance")?.extract()?,
        };
        let action = if self.controller().privileged() {
            let discs: PyReadonlyArray2<'_, f32> = item(py, info, "obstacles")?.extract()?;
            let velocities: PyReadonlyArray2<'_, f32> = item(py, info, "velocities")?.extract()?;
            let obstacles: Vec<Disc> = discs
                .as_array()
                .rows()
                .into_iter()
                .map(|r| Disc {
                    center: Vec2::new(r[0], r[1]),
                    radius: r[2],
                })
                .collect();
            let velocities: Vec<Vec2> = velocities
                .as_array()
                .rows()
                .into_iter()
                .map(|r| Vec2::new(r[0], r[1]))
                .collect();
            let state = Privileged {
                obstacles: &obstacles,
                velocities: &velocities,
            };
            self.controller().act(&percept, Some(&state))
        } else {
            self.controller().act(&percept, None)
        };
        if self.discrete {
            Ok(world_index(&action).into_pyobject(py)?.into_any())
        } else {
            Ok(PyArray1::from_slice(py, &[action.heading, action.speed]).into_any())
        }
    }

    fn __repr__(&self) -> String {
        format!("Agent({:?})", self.name)
    }
}
