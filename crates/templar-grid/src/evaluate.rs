//! The evaluation (paper section 7, Fig. 5) in fresh test worlds: the capability agent
//! ([`templar::agent`]) and the complex agent ([`crate::complex`]) against the guidance they
//! refine, BFS on the static map, and the path-length error against the BFS optimum `L*` of
//! the snapshot.
//!
//! The capability agent executes a chosen capability as training rolled it out: in the frame
//! of the landmark it was chosen in, until [`rollout::judge`] ends its episode (predicate held,
//! collision, `training.step_budget` steps); after a failure it follows the guidance for
//! [`GUIDED_AFTER_FAILURE`] steps, then chooses again. The complex agent does the same with
//! its plan's options and its plan in place of the guidance.
//!
//! All agents run in the same worlds with the same obstacle walk and the same slip stream
//! (the world's seed), so their episodes differ only by their choices.

use std::collections::HashMap;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use templar::agent::{AgentError, Execution};
use templar::complex::planner::PlannerError;
use templar::context::ContextError;
use templar::library::CapabilityLibrary;
use templar::train::Outcome;
use thiserror::Error;

use crate::agent::{MOVES, PREDICATES, Sim, WAIT};
use crate::complex::{self, ComplexPlan};
use crate::map::{Cell, DIRECTIONS};
use crate::patch::DIM;
use crate::plan::Snapshot;
use crate::rollout;
use crate::spec::GridSpec;
use crate::state;
use crate::streams::Population;
use crate::world::{World, WorldError};

/// Why the evaluation failed.
#[derive(Debug, Error)]
pub enum EvalError {
    /// A test world could not be made.
    #[error("test world {index}: {source}")]
    World {
        /// Its index.
        index: usize,
        /// Why.
        source: WorldError,
    },
    /// The library does not fit the grid (a bug or a foreign library).
    #[error(transparent)]
    Agent(#[from] AgentError),
    /// The fine state of an observation could not be computed (library and contexts
    /// disagree).
    #[error(transparent)]
    Context(#[from] ContextError),
    /// The complex agent's plan could not be built (a bug: its edges are checked).
    #[error(transparent)]
    Plan(#[from] PlannerError),
}

/// The agents of the evaluation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AgentKind {
    /// Capabilities chosen by `(1 - delta) x` agreement with the guidance; the guidance where
    /// none applies.
    Capability,
    /// The section 6 planner: options of the complex along a backward plan on the static
    /// map ([`crate::complex`]).
    Complex,
    /// The guidance alone: the first move down the static map's BFS distance.
    Guided,
}

impl AgentKind {
    /// All, in report order.
    pub const ALL: [AgentKind; 3] = [AgentKind::Capability, AgentKind::Complex, AgentKind::Guided];

    /// Its name in tables.
    pub fn name(self) -> &'static str {
        match self {
            AgentKind::Capability => "capability",
            AgentKind::Complex => "complex",
            AgentKind::Guided => "guided",
        }
    }
}

/// One episode of one agent in one test world.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Episode {
    /// Test world index.
    pub world: usize,
    /// The agent.
    pub agent: AgentKind,
    /// Whether the goal was reached within the step cap.
    pub success: bool,
    /// Steps taken.
    pub steps: usize,
    /// Steps that collided (blocked or struck).
    pub collisions: usize,
    /// BFS distance from start to goal in the snapshot at t = 0.
    pub optimal: usize,
    /// Steps a capability or simplex chose the action (the rest followed the guidance or the
    /// plan).
    pub capability_steps: usize,
    /// Steps that waited.
    pub waits: usize,
}

impl Episode {
    /// `(steps - L*) / L*` of a successful episode.
    pub fn path_error(&self) -> Option<f64> {
        (self.success && self.optimal > 0)
            .then(|| (self.steps as f64 - self.optimal as f64) / self.optimal as f64)
    }
}

/// Steps the capability agent follows the guidance after a capability's episode ended without
/// its predicate (so that the same choice is not repeated where it just failed).
pub const GUIDED_AFTER_FAILURE: usize = 2;

/// BFS distances to the goal on the static map (walls only): the guidance.
struct Guidance(HashMap<Cell, usize>);

impl Guidance {
    fn new(world: &World) -> Self {
        let none = Default::default();
        let snapshot = Snapshot {
            map: &world.map,
            occupied: &none,
        };
        Self(snapshot.distances_from(world.goal).into_iter().collect())
    }

    /// How much predicate `p` (a move) brings `cell` closer: 1 down the distance, -1 up it or
    /// into a wall.
    fn agreement(&self, cell: Cell, p: usize) -> f32 {
        let (Some(here), Some(d)) = (self.0.get(&cell), DIRECTIONS.get(p)) else {
            return -1.0;
        };
        match self.0.get(&(cell.0 + d.0, cell.1 + d.1)) {
            Some(there) if there < here => 1.0,
            Some(there) if there == here => 0.0,
            _ => -1.0,
        }
    }

    /// The first move down the distance (wait at the goal or off the map).
    fn action(&self, cell: Cell) -> usize {
        (0..MOVES)
            .find(|&p| self.agreement(cell, p) > 0.0)
            .unwrap_or(WAIT)
    }
}

/// One step of an episode, for traces ([`run_episode_traced`]).
#[derive(Debug, Clone, PartialEq)]
pub struct TracedStep {
    /// The agent's cell before the step.
    pub cell: Cell,
    /// The action taken.
    pub action: usize,
    /// The world predicates of the option that chose it (empty: the guidance or the plan).
    pub option: Vec<usize>,
    /// Whether the step collided.
    pub collided: bool,
}

/// Runs `agent` from the world's start for at most `max_steps` steps.
pub fn run_episode(
    spec: &GridSpec,
    library: &CapabilityLibrary,
    world: &World,
    index: usize,
    agent: AgentKind,
    max_steps: usize,
) -> Result<Episode, EvalError> {
    run_episode_traced(spec, library, world, index, agent, max_steps, &mut |_| {})
}

/// [`run_episode`], handing every step to `trace`.
pub fn run_episode_traced(
    spec: &GridSpec,
    library: &CapabilityLibrary,
    world: &World,
    index: usize,
    agent: AgentKind,
    max_steps: usize,
    trace: &mut dyn FnMut(TracedStep),
) -> Result<Episode, EvalError> {
    let guidance = Guidance::new(world);
    let plan = match agent {
        AgentKind::Complex => Some(ComplexPlan::build(library, world)?),
        _ => None,
    };
    let mut sim = Sim::new(world, &spec.agent, world.start, world.seed);
    let mut patch = [0.0; DIM];
    let (mut collisions, mut capability_steps, mut waits) = (0, 0, 0);
    // The option in execution and the cell it started from.
    let mut running: Option<(Execution, Cell)> = None;
    let mut guided = 0usize;
    while sim.agent() != world.goal && sim.steps() < max_steps {
        let cell = sim.agent();
        sim.observe(&mut patch);
        if running.is_none() && guided == 0 {
            let agreement = |p| guidance.agreement(cell, p);
            let started = match (agent, &plan) {
                (AgentKind::Capability, _) => Execution::start(library, &patch, &agreement, true)?,
                (AgentKind::Complex, Some(plan)) => plan.start(library, cell, &patch)?,
                _ => None,
            };
            running = started.map(|run| (run, cell));
        }
        let action = match running.as_mut() {
            Some((run, _)) => {
                capability_steps += 1;
                let state =
                    state::fine_state(&library.contexts, run.landmark, run.element, &patch)?;
                let allowed = complex::allowed(library, run);
                run.act(library, state, allowed.as_deref())?
            }
            None => {
                guided = guided.saturating_sub(1);
                plan.as_ref()
                    .map_or_else(|| guidance.action(cell), |plan| plan.action(cell))
            }
        };
        waits += usize::from(action == WAIT);
        let collided = sim.step(action).collided();
        collisions += usize::from(collided);
        trace(TracedStep {
            cell,
            action,
            option: running
                .as_ref()
                .map(|(run, _)| run.predicates())
                .unwrap_or_default(),
            collided,
        });
        // The option's episode ends as in training (rollout::judge).
        if let Some((run, from)) = &running {
            let moved = (sim.agent().0 - from.0, sim.agent().1 - from.1);
            let budget = spec.training.step_budget;
            let outcome = rollout::judge(&run.predicates(), moved, collided, run.steps, budget);
            if outcome.is_done() {
                if outcome != Outcome::Success {
                    guided = GUIDED_AFTER_FAILURE;
                }
                running = None;
            }
        }
    }
    Ok(Episode {
        world: index,
        agent,
        success: sim.agent() == world.goal,
        steps: sim.steps(),
        collisions,
        optimal: world.optimal_length().unwrap_or(0),
        capability_steps,
        waits,
    })
}

/// Every agent in `spec.eval.worlds` test worlds, in (world, agent) order.
pub fn evaluate(spec: &GridSpec, library: &CapabilityLibrary) -> Result<Vec<Episode>, EvalError> {
    debug_assert_eq!(library.predicates.len(), PREDICATES);
    let episodes: Vec<Vec<Episode>> = (0..spec.eval.worlds)
        .into_par_iter()
        .map(|index| {
            let seed = crate::streams::world_seed(spec.seed, Population::Test, index as u64);
            let world = World::generate(&spec.map, seed)
                .map_err(|source| EvalError::World { index, source })?;
            let cap = spec.eval.step_factor * world.optimal_length().unwrap_or(0).max(1);
            AgentKind::ALL
                .iter()
                .map(|&agent| run_episode(spec, library, &world, index, agent, cap))
                .collect()
        })
        .collect::<Result<_, _>>()?;
    Ok(episodes.into_iter().flatten().collect())
}

/// One agent's row of the reproduce table.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Summary {
    /// The agent.
    pub agent: AgentKind,
    /// Episodes.
    pub episodes: usize,
    /// Share that reached the goal.
    pub success_rate: f64,
    /// Mean `(steps - L*) / L*` of the successes.
    pub mean_path_error: f64,
    /// Mean collisions per episode.
    pub mean_collisions: f64,
    /// Share of steps a capability chose.
    pub capability_share: f64,
    /// Share of steps that waited.
    pub wait_share: f64,
}

/// The table's rows, one per agent.
pub fn summarise(episodes: &[Episode]) -> Vec<Summary> {
    AgentKind::ALL
        .iter()
        .map(|&agent| {
            let mine: Vec<&Episode> = episodes.iter().filter(|e| e.agent == agent).collect();
            let n = mine.len().max(1) as f64;
            let errors: Vec<f64> = mine.iter().filter_map(|e| e.path_error()).collect();
            let steps: usize = mine.iter().map(|e| e.steps).sum();
            Summary {
                agent,
                episodes: mine.len(),
                success_rate: mine.iter().filter(|e| e.success).count() as f64 / n,
                mean_path_error: errors.iter().sum::<f64>() / errors.len().max(1) as f64,
                mean_collisions: mine.iter().map(|e| e.collisions as f64).sum::<f64>() / n,
                capability_share: mine.iter().map(|e| e.capability_steps).sum::<usize>() as f64
                    / steps.max(1) as f64,
                wait_share: mine.iter().map(|e| e.waits).sum::<usize>() as f64
                    / steps.max(1) as f64,
            }
        })
        .collect()
}

/// The table as Markdown.
pub fn table(rows: &[Summary]) -> String {
    let mut s = String::from(
        "| agent | episodes | success | path error (mean, successes) | collisions / episode | capability steps | waits |\n|---|---:|---:|---:|---:|---:|---:|\n",
    );
    for r in rows {
        s += &format!(
            "| {} | {} | {:.3} | {:.3} | {:.2} | {:.3} | {:.3} |\n",
            r.agent.name(),
            r.episodes,
            r.success_rate,
            r.mean_path_error,
            r.mean_collisions,
            r.capability_share,
            r.wait_share
        );
    }
    s
}
