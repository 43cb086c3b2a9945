//! `VectorCore`: the Rust side of `templar.vector.NavigationVectorEnv`: N worlds stepped in
//! parallel with rayon, the GIL released, observations written into one array.
//!
//! Autoreset is gymnasium's NEXT_STEP: the step after a world's episode ended resets that world
//! (its action is ignored) and returns its first observation with reward 0 and both flags false.

use numpy::{PyArray1, PyArray2, PyArray4, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rayon::prelude::*;
use templar_nav::actions::Action;

use super::env::step_error;
use super::spec::Spec;
use super::{driver_from, error, world_error, world_source};
use crate::driver::{Driver, StepError, discrete_action, episode_world_seed};
use crate::episode::Transition;
use crate::render::{Scene, frame};
use crate::worlds::{WorldSource, WorldSourceError};

/// One sub-environment: its driver and where its next world comes from.
#[derive(Debug, Clone)]
struct Slot {
    driver: Driver,
    /// The reset seed, and the index of the next episode drawn from it.
    base: u64,
    k: u64,
    /// A fixed world given at reset, used again at every autoreset.
    fixed: Option<WorldSource>,
    needs_reset: bool,
}

impl Slot {
    fn next_source(&self) -> WorldSource {
        self.fixed
            .clone()
            .unwrap_or(WorldSource::Seed(episode_world_seed(self.base, self.k)))
    }

    /// An autoreset (NEXT_STEP) or a step; writes the observation into `out`.
    fn advance(&mut self, action: Action, out: &mut [f32]) -> Result<Transition, SlotError> {
        let t = if self.needs_reset {
            let source = self.next_source();
            self.driver.reset(source).map_err(SlotError::World)?;
            self.k += 1;
            self.needs_reset = false;
            Transition {
                reward: 0.0,
                terminated: false,
                truncated: false,
                collided: false,
            }
        } else {
            let t = self.driver.step(action).map_err(SlotError::Step)?;
            self.needs_reset = t.terminated || t.truncated;
            t
        };
        if let Some(e) = self.driver.episode() {
            e.observe(out);
        }
        Ok(t)
    }
}

enum SlotError {
    World(WorldSourceError),
    Step(StepError),
}

/// N navigation environments stepped together.
#[pyclass(module = "templar._core")]
pub struct VectorCore {
    spec: Spec,
    slots: Vec<Slot>,
    rays: usize,
}

type StepOut<'py> = (
    Bound<'py, PyArray2<f32>>,
    Bound<'py, PyArray1<f32>>,
    Bound<'py, PyArray1<bool>>,
    Bound<'py, PyArray1<bool>>,
    Bound<'py, PyDict>,
);

impl VectorCore {
    fn run<'py>(&mut self, py: Python<'py>, actions: Vec<Action>) -> PyResult<StepOut<'py>> {
        let (n, rays) = (self.slots.len(), self.rays);
        let obs = PyArray2::<f32>::zeros(py, [n, rays], false);
        let results: Vec<Result<Transition, SlotError>> = {
            let mut view = obs.readwrite();
            let out = view.as_slice_mut()?;
            let slots = &mut self.slots;
            py.detach(move || {
                slots
                    .par_iter_mut()
                    .zip(out.par_chunks_mut(rays))
                    .zip(actions)
                    .map(|((slot, row), action)| slot.advance(action, row))
                    .collect()
            })
        };
        let mut rewards = Vec::with_capacity(n);
        let mut terminated = Vec::with_capacity(n);
        let mut truncated = Vec::with_capacity(n);
        for r in results {
            let t = r.map_err(|e| match e {
                SlotError::World(e) => world_error(py, &e),
                SlotError::Step(e) => step_error(py, &e),
            })?;
            rewards.push(t.reward);
            terminated.push(t.terminated);
            truncated.push(t.truncated);
        }
        Ok((
            obs,
            PyArray1::from_vec(py, rewards),
            PyArray1::from_vec(py, terminated),
            PyArray1::from_vec(py, truncated),
            self.infos(py)?,
        ))
    }

    /// Per-world numbers as arrays, gymnasium's vector info layout.
    fn infos<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        let column = |f: &dyn Fn(&crate::episode::Episode) -> f64| -> Vec<f64> {
            self.slots
                .iter()
                .map(|s| s.driver.episode().map_or(f64::NAN, f))
                .collect()
        };
        let seeds: Vec<u64> = self
            .slots
            .iter()
            .map(|s| s.driver.episode().map_or(0, |e| e.world().world.seed))
            .collect();
        let counts = |f: &dyn Fn(&crate::episode::Episode) -> u64| -> Vec<u64> {
            self.slots
                .iter()
                .map(|s| s.driver.episode().map_or(0, f))
                .collect()
        };
        d.set_item("world_seed", PyArray1::from_vec(py, seeds))?;
        d.set_item(
            "step",
            PyArray1::from_vec(py, counts(&|e| e.steps() as u64)),
        )?;
        d.set_item(
            "collisions",
            PyArray1::from_vec(py, counts(&|e| e.collisions().0)),
        )?;
        d.set_item(
            "path_length",
            PyArray1::from_vec(py, column(&|e| f64::from(e.path_length()))),
        )?;
        d.set_item(
            "optimal_length",
            PyArray1::from_vec(
                py,
                column(&|e| e.optimal_length().map_or(f64::NAN, f64::from)),
            ),
        )?;
        let points = |f: &dyn Fn(&crate::episode::Episode) -> glam::Vec2| -> PyResult<_> {
            let flat: Vec<f32> = self
                .slots
                .iter()
                .flat_map(|s| {
                    s.driver
                        .episode()
                        .map_or([f32::NAN; 2], |e| f(e).to_array())
                })
                .collect();
            PyArray1::from_vec(py, flat).reshape([self.slots.len(), 2])
        };
        d.set_item("position", points(&|e| e.position())?)?;
        d.set_item("goal", points(&|e| e.world().world.goal)?)?;
        d.set_item("guidance", points(&|e| e.guidance())?)?;
        d.set_item(
            "static_distance",
            PyArray1::from_vec(py, column(&|e| f64::from(e.static_distance()))),
        )?;
        d.set_item(
            "success",
            PyArray1::from_vec(
                py,
                self.slots
                    .iter()
                    .map(|s| s.driver.episode().is_some_and(|e| e.reached()))
                    .collect(),
            ),
        )?;
        Ok(d)
    }
}

#[pymethods]
impl VectorCore {
    /// `num_envs` worlds under `spec` with `reward` and `max_steps` as in `NavCore`.
    #[new]
    #[pyo3(signature = (num_envs, spec = None, reward = None, max_steps = None))]
    fn new(
        py: Python<'_>,
        num_envs: usize,
        spec: Option<&Bound<'_, PyAny>>,
        reward: Option<&Bound<'_, PyAny>>,
        max_steps: Option<usize>,
    ) -> PyResult<Self> {
        if num_envs == 0 {
            return Err(error(py, "SpecError", "num_envs must be >= 1", "num_envs"));
        }
        let (inner, driver) = driver_from(py, spec, reward, max_steps)?;
        let slot = Slot {
            driver,
            base: 0,
            k: 0,
            fixed: None,
            needs_reset: true,
        };
        Ok(Self {
            rays: inner.sensors.rays,
            spec: Spec { inner },
            slots: vec![slot; num_envs],
        })
    }

    /// Number of worlds.
    #[getter]
    fn num_envs(&self) -> usize {
        self.slots.len()
    }

    /// The spec.
    #[getter]
    fn spec(&self) -> Spec {
        self.spec.clone()
    }

    /// Resets every world: world `i` draws its episodes from seed `seeds[i]` (as a single
    /// environment reset with that seed does), or goes on to its next world when `seeds` is
    /// None; it plays `world` (a seed or GeoJSON) instead when given. Returns
    /// `(observations, infos)`.
    #[pyo3(signature = (seeds = None, world = None))]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        seeds: Option<Vec<u64>>,
        world: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<(Bound<'py, PyArray2<f32>>, Bound<'py, PyDict>)> {
        if seeds.as_ref().is_some_and(|s| s.len() != self.slots.len()) {
            return Err(error(
                py,
                "SpecError",
                "one seed per world is needed",
                "seed",
            ));
        }
        let world = world.filter(|w| !w.is_none());
        for (i, slot) in self.slots.iter_mut().enumerate() {
            if let Some(seeds) = &seeds {
                slot.base = seeds[i];
                slot.k = 0;
            }
            slot.fixed = world.map(|w| world_source(w, slot.base)).transpose()?;
            slot.needs_reset = true;
        }
        let wait = discrete_action(16).map_err(|e| step_error(py, &e))?;
        let (obs, _, _, _, infos) = self.run(py, vec![wait; self.slots.len()])?;
        Ok((obs, infos))
    }

    /// Every world's frame as in `NavCore.render`, one `(N, size, size, 3)` array (rendered in
    /// parallel, the GIL released).
    #[pyo3(signature = (size = 400))]
    fn render<'py>(&self, py: Python<'py>, size: u32) -> PyResult<Bound<'py, PyArray4<u8>>> {
        let size = size.clamp(16, 4096);
        let frames: Vec<Vec<u8>> = py.detach(|| {
            self.slots
                .par_iter()
                .map(|slot| match slot.driver.episode() {
                    Some(e) => frame(
                        &Scene {
                            world: &e.world().world,
                            obstacles: e.obstacles(),
                            trajectory: e.trajectory(),
                            agent_radius: slot.driver.nav().agent.radius,
                        },
                        size,
                    ),
                    None => vec![0; (size * size * 3) as usize],
                })
                .collect()
        });
        let side = size as usize;
        PyArray1::from_vec(py, frames.concat()).reshape([self.slots.len(), side, side, 3])
    }

    /// One step of discrete actions (`int` array of length N).
    fn step_discrete<'py>(
        &mut self,
        py: Python<'py>,
        actions: PyReadonlyArray1<'py, i64>,
    ) -> PyResult<StepOut<'py>> {
        let actions = actions.as_slice()?;
        if actions.len() != self.slots.len() {
            return Err(error(
                py,
                "ActionError",
                "one action per world is needed",
                "action",
            ));
        }
        let actions = actions
            .iter()
            .map(|&a| discrete_action(a))
            .collect::<Result<Vec<_>, _>>()
            .map_err(|e| step_error(py, &e))?;
        self.run(py, actions)
    }

    /// One step of continuous actions (`float32` array N x 2: heading, speed).
    fn step_continuous<'py>(
        &mut self,
        py: Python<'py>,
        actions: PyReadonlyArray2<'py, f32>,
    ) -> PyResult<StepOut<'py>> {
        let view = actions.as_array();
        if view.shape() != [self.slots.len(), 2] {
            return Err(error(
                py,
                "ActionError",
                "actions must have shape (num_envs, 2)",
                "action",
            ));
        }
        let actions = view
            .rows()
            .into_iter()
            .map(|r| Action {
                heading: r[0],
                speed: r[1],
            })
            .collect();
        self.run(py, actions)
    }
}
