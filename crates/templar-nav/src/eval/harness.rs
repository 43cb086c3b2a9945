//! Every agent on every test world: the same worlds, the same obstacle trajectories.

use std::collections::BTreeMap;
use std::sync::{Arc, OnceLock};
use std::time::Instant;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use templar::library::CapabilityLibrary;
use thiserror::Error;

use crate::agents::registry::{self, RegistryError};
use crate::episode::{
    Action, Controller, ControllerStats, EpisodeOptions, EpisodeRecord, Percept, Privileged,
    WorldPlan, run_episode_with,
};
use crate::experiment::ExperimentSpec;
use crate::lifelong::{LifelongReport, LifelongTrainer};
use crate::planning::{Path, PlanError};
use crate::streams::{self, WorldKind};
use crate::world::{World, WorldError};

/// The reference row: `L = L*` by definition, not a controller.
pub const OPTIMAL: &str = "optimal";

/// One row of the evaluation: which controller, under which name, from which library.
#[derive(Debug, Clone)]
pub struct AgentEntry {
    /// The name in result files (`capability-no-symmetry` for an ablation library).
    pub display_name: String,
    /// The registry name of the controller (`capability`, `dwa`, ..., or `optimal`).
    pub agent: String,
    /// The library the capability agents act from.
    pub library: Option<Arc<CapabilityLibrary>>,
    /// Lifelong learning of new contexts (`--lifelong`; capability agents only).
    pub lifelong: Option<Arc<LifelongTrainer>>,
}

impl AgentEntry {
    /// The agent `name` under its own name, with `library` if it uses one.
    pub fn new(name: &str, library: Option<Arc<CapabilityLibrary>>) -> Self {
        Self {
            display_name: name.to_owned(),
            agent: name.to_owned(),
            library,
            lifelong: None,
        }
    }

    /// An agent shown under another name (an ablation with its own library).
    pub fn renamed(
        display_name: &str,
        agent: &str,
        library: Option<Arc<CapabilityLibrary>>,
    ) -> Self {
        Self {
            display_name: display_name.to_owned(),
            agent: agent.to_owned(),
            library,
            lifelong: None,
        }
    }

    /// The row learning new contexts with `trainer` (its episodes each get a fresh learner).
    pub fn with_lifelong(mut self, trainer: Arc<LifelongTrainer>) -> Self {
        self.lifelong = Some(trainer);
        self
    }

    /// Whether this row is the `optimal` reference.
    pub fn is_optimal(&self) -> bool {
        self.agent == OPTIMAL
    }

    /// A fresh controller for one episode (`None` for the reference row).
    pub fn controller(
        &self,
        spec: &ExperimentSpec,
    ) -> Result<Option<Box<dyn Controller + Send>>, RegistryError> {
        if self.is_optimal() {
            return Ok(None);
        }
        registry::build_with_lifelong(
            &self.agent,
            spec,
            self.library.as_ref(),
            self.lifelong.as_ref(),
        )
        .map(Some)
    }
}

/// One line of `episodes.jsonl`: nothing machine-dependent, so the file is bit-identical for
/// a seed whatever the machine and thread count.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpisodeResult {
    /// The world's seed.
    pub world_seed: u64,
    /// The world's index among the test worlds.
    pub world_index: usize,
    /// The row's display name.
    pub agent: String,
    /// Whether the controller saw the true obstacle states.
    pub privileged: bool,
    /// Whether the goal was reached before the cap.
    pub success: bool,
    /// `L`: the distance travelled.
    pub path_length: f32,
    /// `L*`: the shortest path in the stationary snapshot.
    pub optimal_length: Option<f32>,
    /// `(L - L*) / L*` for successes.
    pub path_error: Option<f32>,
    /// Steps that counted as a collision.
    pub collisions: u64,
    /// Whether there was none.
    pub collision_free: bool,
    /// Steps whose move was blocked by a wall or an obstacle (part of `collisions`).
    #[serde(default)]
    pub blocked_steps: u64,
    /// Collision steps whose move was not blocked: an obstacle moved into the agent
    /// (`blocked_steps + struck_steps == collisions`).
    #[serde(default)]
    pub struck_steps: u64,
    /// The blocked steps where a wall was in the way.
    #[serde(default)]
    pub wall_steps: u64,
    /// The blocked steps where the agent's own move ran into an obstacle
    /// (`wall_steps + obstacle_steps == blocked_steps`).
    #[serde(default)]
    pub obstacle_steps: u64,
    /// The smallest gap between the agent's disc and any wall or obstacle over the episode
    /// (negative while overlapping an obstacle); `None` for the reference row.
    #[serde(default)]
    pub min_clearance: Option<f32>,
    /// Steps to reach the goal, for a success.
    #[serde(default)]
    pub time_to_goal: Option<usize>,
    /// Whether a collision-free plan existed from the start (reported by the `oracle*`; see
    /// `agents::oracle`); absent for the other rows.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub avoidable: Option<bool>,
    /// Steps taken.
    pub steps: usize,
    /// The step cap.
    pub step_cap: usize,
    /// Steps whose observation matched no context.
    pub unfamiliar_steps: u64,
    /// Decisions the controller counted.
    pub decisions: u64,
}

impl EpisodeResult {
    fn from_record(record: &EpisodeRecord, world_index: usize, agent: &str) -> Self {
        Self {
            world_seed: record.world_seed,
            world_index,
            agent: agent.to_owned(),
            privileged: record.privileged,
            success: record.success,
            path_length: record.path_length,
            optimal_length: record.optimal_length,
            path_error: record.path_error,
            collisions: record.collisions,
            collision_free: record.collision_free,
            blocked_steps: record.blocked_steps,
            struck_steps: record.struck_steps,
            wall_steps: record.wall_steps,
            obstacle_steps: record.obstacle_steps,
            min_clearance: Some(record.min_clearance),
            time_to_goal: record.time_to_goal,
            avoidable: record.stats.avoidable,
            steps: record.steps,
            step_cap: record.step_cap,
            unfamiliar_steps: record.stats.unfamiliar_steps,
            decisions: record.stats.decisions,
        }
    }

    /// The reference row: the optimal path travelled exactly, in `ceil(L* / step)` steps.
    fn optimal(spec: &ExperimentSpec, world: &World, plan: &WorldPlan, world_index: usize) -> Self {
        let nav = spec.nav();
        let length = plan.optimal.as_ref().map(|p| p.length);
        let steps = length.map_or(0, |l| (l / nav.agent.step_length).ceil().max(0.0) as usize);
        Self {
            world_seed: world.seed,
            world_index,
            agent: OPTIMAL.to_owned(),
            privileged: true,
            success: length.is_some(),
            path_length: length.unwrap_or(0.0),
            optimal_length: length,
            path_error: length.filter(|&l| l > 0.0).map(|_| 0.0),
            collisions: 0,
            collision_free: true,
            blocked_steps: 0,
            struck_steps: 0,
            wall_steps: 0,
            obstacle_steps: 0,
            min_clearance: None,
            time_to_goal: length.map(|_| steps),
            avoidable: None,
            steps,
            step_cap: plan.step_cap(&nav, world),
            unfamiliar_steps: 0,
            decisions: 0,
        }
    }
}

/// Wall time of the controllers' `act()` calls (machine-dependent: kept out of the episodes).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct DecisionTiming {
    /// `act()` calls timed.
    pub calls: u64,
    /// Their total wall time, microseconds.
    pub total_us: f64,
    /// The slowest call, microseconds.
    pub max_us: f64,
}

impl DecisionTiming {
    /// Mean microseconds per call; `None` before any call.
    pub fn mean_us(&self) -> Option<f64> {
        (self.calls > 0).then(|| self.total_us / self.calls as f64)
    }

    fn merge(&mut self, other: &Self) {
        self.calls += other.calls;
        self.total_us += other.total_us;
        self.max_us = self.max_us.max(other.max_us);
    }
}

/// A controller whose every decision is timed.
struct Timed<'a> {
    inner: &'a mut (dyn Controller + Send),
    timing: DecisionTiming,
}

impl Controller for Timed<'_> {
    fn name(&self) -> &str {
        self.inner.name()
    }
    fn privileged(&self) -> bool {
        self.inner.privileged()
    }
    fn reset(&mut self, world: &World, seed: u64) {
        self.inner.reset(world, seed);
    }
    fn act(&mut self, percept: &Percept<'_>, privileged: Option<&Privileged<'_>>) -> Action {
        let clock = Instant::now();
        let action = self.inner.act(percept, privileged);
        let us = clock.elapsed().as_secs_f64() * 1e6;
        self.timing.calls += 1;
        self.timing.total_us += us;
        self.timing.max_us = self.timing.max_us.max(us);
        action
    }
    fn stats(&self) -> ControllerStats {
        self.inner.stats()
    }
}

/// A test world left out of the evaluation, and why.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SkippedWorld {
    /// Index among the test worlds.
    pub index: usize,
    /// Its seed.
    pub seed: u64,
    /// The error.
    pub reason: String,
}

enum WorldOutcome {
    Done(Vec<EpisodeResult>, Vec<DecisionTiming>),
    Skipped(SkippedWorld),
}

/// Why an evaluation could not run.
#[derive(Debug, Error)]
pub enum EvalError {
    /// The spec is out of range.
    #[error(transparent)]
    Spec(#[from] crate::experiment::ExperimentError),
    /// An agent could not be built.
    #[error("agent `{name}`: {source}")]
    Agent {
        /// The row's display name.
        name: String,
        /// Why.
        source: RegistryError,
    },
    /// Two rows share a display name.
    #[error("agent `{0}` appears twice")]
    Duplicate(String),
    /// No agent to evaluate.
    #[error("no agents to evaluate")]
    NoAgents,
    /// A test world could not be generated.
    #[error("test world {index} (seed {seed}): {source}")]
    World {
        /// Index among the test worlds.
        index: usize,
        /// Its seed.
        seed: u64,
        /// Why.
        source: WorldError,
    },
    /// A test world could not be planned.
    #[error("test world {index} (seed {seed}): planning: {source}")]
    Plan {
        /// Index among the test worlds.
        index: usize,
        /// Its seed.
        seed: u64,
        /// Why.
        source: PlanError,
    },
}

/// The outcome of an evaluation.
#[derive(Debug, Clone, PartialEq)]
pub struct Evaluation {
    /// Row display names, in the order given.
    pub agents: Vec<String>,
    /// Every episode, world by world, agents in the order given within a world.
    pub episodes: Vec<EpisodeResult>,
    /// Test worlds that could not be generated or planned (not counted in any row).
    pub skipped: Vec<SkippedWorld>,
    /// Decision timings per row (display name).
    pub timings: BTreeMap<String, DecisionTiming>,
    /// Wall seconds of the whole evaluation.
    pub seconds: f64,
    /// What lifelong learning added during this evaluation, per row that learns (display name),
    /// summed over its episodes (each episode's learner starts from the row's library).
    pub lifelong: BTreeMap<String, LifelongReport>,
}

impl Evaluation {
    /// The episodes file: one JSON object per line.
    pub fn episodes_jsonl(&self) -> String {
        let mut out = String::new();
        for e in &self.episodes {
            // Serialising plain numbers and strings cannot fail.
            out.push_str(&serde_json::to_string(e).unwrap_or_default());
            out.push('\n');
        }
        out
    }

    /// The timings file.
    pub fn timings_json(&self) -> String {
        let rows: BTreeMap<&str, serde_json::Value> = self
            .timings
            .iter()
            .map(|(name, t)| {
                (
                    name.as_str(),
                    serde_json::json!({
                        "calls": t.calls,
                        "total_us": t.total_us,
                        "max_us": t.max_us,
                        "mean_us": t.mean_us(),
                    }),
                )
            })
            .collect();
        let value = serde_json::json!({
            "unit": "microseconds of wall time per act() call",
            "threads": rayon::current_num_threads(),
            "evaluation_seconds": self.seconds,
            "agents": rows,
        });
        serde_json::to_string_pretty(&value).unwrap_or_default()
    }

    /// The episodes of one row.
    pub fn of<'a>(&'a self, agent: &'a str) -> impl Iterator<Item = &'a EpisodeResult> + 'a {
        self.episodes.iter().filter(move |e| e.agent == agent)
    }
}

/// The test worlds of shard `k` of `n` (1-based) among `worlds`: contiguous, so the shards in
/// order hold the worlds in order, and disjoint, covering `0..worlds` exactly. Each world keeps
/// its index, hence its seed and streams.
pub fn shard_worlds(worlds: usize, k: usize, n: usize) -> std::ops::Range<usize> {
    let bound = |i: usize| (worlds * i).checked_div(n).unwrap_or(0);
    bound(k.saturating_sub(1).min(n))..bound(k.min(n))
}

impl Evaluation {
    /// The evaluations of consecutive shards as one: episodes and skipped worlds in shard
    /// order, timings and lifelong tallies summed, seconds summed (CPU time of the shards).
    pub fn concat(agents: Vec<String>, shards: Vec<Evaluation>) -> Evaluation {
        let mut out = Evaluation {
            timings: agents
                .iter()
                .map(|a| (a.clone(), DecisionTiming::default()))
                .collect(),
            agents,
            episodes: Vec::new(),
            skipped: Vec::new(),
            seconds: 0.0,
            lifelong: BTreeMap::new(),
        };
        for shard in shards {
            out.episodes.extend(shard.episodes);
            out.skipped.extend(shard.skipped);
            out.seconds += shard.seconds;
            for (name, t) in &shard.timings {
                out.timings.entry(name.clone()).or_default().merge(t);
            }
            for (name, r) in shard.lifelong {
                let total = out.lifelong.entry(name).or_default();
                total.new_contexts += r.new_contexts;
                total.capabilities_added += r.capabilities_added;
                total.failures += r.failures;
            }
        }
        out
    }
}

impl Evaluation {
    /// Evaluations of disjoint rows on the same test worlds as one evaluation of the rows
    /// `agents`: each world's episodes in the order of `agents`, as one evaluation of them all
    /// lists them (so the episodes file is the same bytes); skipped worlds once, timings and
    /// lifelong tallies joined, seconds summed (the parts may have run beside other work).
    pub fn interleave(agents: Vec<String>, parts: Vec<Evaluation>) -> Evaluation {
        let rank = |name: &str| {
            agents
                .iter()
                .position(|a| a == name)
                .unwrap_or(agents.len())
        };
        let mut out = Evaluation {
            agents: Vec::new(),
            episodes: Vec::new(),
            skipped: Vec::new(),
            timings: BTreeMap::new(),
            seconds: 0.0,
            lifelong: BTreeMap::new(),
        };
        let mut skipped = BTreeMap::new();
        for part in parts {
            out.episodes.extend(part.episodes);
            skipped.extend(part.skipped.into_iter().map(|s| (s.index, s)));
            out.timings.extend(part.timings);
            out.lifelong.extend(part.lifelong);
            out.seconds += part.seconds;
        }
        // Stable: a row's episodes stay in world order.
        out.episodes
            .sort_by_cached_key(|e| (e.world_index, rank(&e.agent)));
        out.skipped = skipped.into_values().collect();
        out.agents = agents;
        out
    }
}

/// The seed of test world `index`.
pub fn test_world_seed(spec: &ExperimentSpec, index: usize) -> u64 {
    streams::world_seed(spec.seed, WorldKind::Test, index as u64)
}

/// Test world `index` and its plan.
pub fn test_world(spec: &ExperimentSpec, index: usize) -> Result<(World, WorldPlan), EvalError> {
    let nav = spec.nav();
    let seed = test_world_seed(spec, index);
    // L* once: the generator's connectivity check already planned it.
    let (world, optimal) =
        World::generate_planned(&nav, seed).map_err(|source| EvalError::World {
            index,
            seed,
            source,
        })?;
    let plan =
        WorldPlan::with_optimal(&nav, &world, Some(optimal)).map_err(|source| EvalError::Plan {
            index,
            seed,
            source,
        })?;
    Ok((world, plan))
}

fn check_entries(spec: &ExperimentSpec, agents: &[AgentEntry]) -> Result<(), EvalError> {
    if agents.is_empty() {
        return Err(EvalError::NoAgents);
    }
    for (i, entry) in agents.iter().enumerate() {
        if agents[..i]
            .iter()
            .any(|a| a.display_name == entry.display_name)
        {
            return Err(EvalError::Duplicate(entry.display_name.clone()));
        }
        entry.controller(spec).map_err(|source| EvalError::Agent {
            name: entry.display_name.clone(),
            source,
        })?;
    }
    Ok(())
}

/// Test worlds shared by evaluations of different rows ([`evaluate_in`]): `reproduce` runs the
/// rows that need no library while the libraries train, and each library's rows as soon as it
/// is trained, on the same worlds. Each world is generated and planned by the first evaluation
/// that needs it and kept, with its geometry and `L*` path (the generator's planning is most of
/// a world's cost), for the others, which plan only the guidance again. An evaluation needing a
/// world another is generating waits for it: generation runs no parallel work, so the wait
/// cannot hold up the one generating it.
#[derive(Debug, Clone, Default)]
pub struct TestWorlds {
    first: usize,
    worlds: Vec<OnceLock<KeptWorld>>,
}

impl TestWorlds {
    /// The test worlds `indices`, none generated yet.
    pub fn new(indices: std::ops::Range<usize>) -> Self {
        Self {
            first: indices.start,
            worlds: indices.map(|_| OnceLock::new()).collect(),
        }
    }

    /// How many test worlds (skipped ones included).
    pub fn len(&self) -> usize {
        self.worlds.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.worlds.is_empty()
    }

    /// Test world `index` (one of these), generated now if no evaluation has yet; with the
    /// plan when it was generated by this call.
    fn obtain(&self, spec: &ExperimentSpec, index: usize) -> (&KeptWorld, Option<WorldPlan>) {
        let mut fresh = None;
        let kept = self.worlds[index - self.first].get_or_init(|| match test_world(spec, index) {
            Ok((world, plan)) => {
                let optimal = plan.optimal.clone();
                fresh = Some(plan);
                KeptWorld::Planned { world, optimal }
            }
            Err(e) => KeptWorld::Skipped(SkippedWorld {
                index,
                seed: test_world_seed(spec, index),
                reason: e.to_string(),
            }),
        });
        (kept, fresh)
    }

    /// Test world `index` and its plan, as [`test_world`] returns them: from the kept world (its
    /// guidance planned again) when it is one of these, otherwise generated.
    pub fn planned(
        &self,
        spec: &ExperimentSpec,
        index: usize,
    ) -> Result<(World, WorldPlan), EvalError> {
        let ours = (self.first..self.first + self.len()).contains(&index);
        let kept = ours.then(|| self.obtain(spec, index));
        let Some((KeptWorld::Planned { world, optimal }, fresh)) = kept else {
            return test_world(spec, index);
        };
        let plan = fresh.map_or_else(|| replan(spec, index, world, optimal), Ok)?;
        Ok((world.clone(), plan))
    }
}

#[derive(Debug, Clone)]
enum KeptWorld {
    Planned { world: World, optimal: Option<Path> },
    Skipped(SkippedWorld),
}

/// Runs every agent on one world, generated and planned.
fn run_world(
    spec: &ExperimentSpec,
    agents: &[AgentEntry],
    index: usize,
    world: &World,
    plan: &WorldPlan,
) -> Result<WorldOutcome, EvalError> {
    let nav = spec.nav();
    let mut results = Vec::with_capacity(agents.len());
    let mut timings = Vec::with_capacity(agents.len());
    for entry in agents {
        let controller = entry.controller(spec).map_err(|source| EvalError::Agent {
            name: entry.display_name.clone(),
            source,
        })?;
        let Some(mut controller) = controller else {
            results.push(EpisodeResult::optimal(spec, world, plan, index));
            timings.push(DecisionTiming::default());
            continue;
        };
        let mut timed = Timed {
            inner: controller.as_mut(),
            timing: DecisionTiming::default(),
        };
        let record = run_episode_with(plan, &nav, world, &mut timed, &EpisodeOptions::default());
        results.push(EpisodeResult::from_record(
            &record,
            index,
            &entry.display_name,
        ));
        timings.push(timed.timing);
    }
    Ok(WorldOutcome::Done(results, timings))
}

/// Generates test world `index` and runs every agent on it.
fn evaluate_world(
    spec: &ExperimentSpec,
    agents: &[AgentEntry],
    index: usize,
) -> Result<WorldOutcome, EvalError> {
    match test_world(spec, index) {
        Ok((world, plan)) => run_world(spec, agents, index, &world, &plan),
        Err(e) => Ok(WorldOutcome::Skipped(SkippedWorld {
            index,
            seed: test_world_seed(spec, index),
            reason: e.to_string(),
        })),
    }
}

/// Runs every agent on shared test world `index`, planning its guidance again if another
/// evaluation generated it.
fn evaluate_kept(
    spec: &ExperimentSpec,
    agents: &[AgentEntry],
    worlds: &TestWorlds,
    index: usize,
) -> Result<WorldOutcome, EvalError> {
    let (world, optimal, fresh) = match worlds.obtain(spec, index) {
        (KeptWorld::Skipped(skipped), _) => return Ok(WorldOutcome::Skipped(skipped.clone())),
        (KeptWorld::Planned { world, optimal }, fresh) => (world, optimal, fresh),
    };
    match fresh.map_or_else(|| replan(spec, index, world, optimal), Ok) {
        Ok(plan) => run_world(spec, agents, index, world, &plan),
        // Unreachable for a world planned once already (planning is deterministic); skipped
        // as `test_world`'s failure would be.
        Err(e) => Ok(WorldOutcome::Skipped(SkippedWorld {
            index,
            seed: world.seed,
            reason: e.to_string(),
        })),
    }
}

/// The plan of a kept world: its `L*` path and the guidance planned again.
fn replan(
    spec: &ExperimentSpec,
    index: usize,
    world: &World,
    optimal: &Option<Path>,
) -> Result<WorldPlan, EvalError> {
    WorldPlan::with_optimal(&spec.nav(), world, optimal.clone()).map_err(|source| EvalError::Plan {
        index,
        seed: world.seed,
        source,
    })
}

/// Runs every agent of `agents` on each of the spec's `eval.worlds` test worlds
/// (`streams::world_seed(seed, Test, i)`), worlds in parallel on the current rayon pool, results
/// in world order; `on_world_done` is called once per finished world (from any thread).
pub fn evaluate(
    spec: &ExperimentSpec,
    agents: &[AgentEntry],
    on_world_done: &(dyn Fn() + Sync),
) -> Result<Evaluation, EvalError> {
    evaluate_worlds(spec, agents, 0..spec.eval.worlds, on_world_done)
}

/// [`evaluate`] on the test worlds with the given indices.
pub fn evaluate_worlds(
    spec: &ExperimentSpec,
    agents: &[AgentEntry],
    indices: std::ops::Range<usize>,
    on_world_done: &(dyn Fn() + Sync),
) -> Result<Evaluation, EvalError> {
    spec.validate()?;
    check_entries(spec, agents)?;
    let clock = Instant::now();
    let before = lifelong_tallies(agents);
    let per_world: Vec<WorldOutcome> = indices
        .into_par_iter()
        .map(|index| {
            let out = evaluate_world(spec, agents, index);
            on_world_done();
            out
        })
        .collect::<Result<_, _>>()?;
    Ok(collect(agents, per_world, before, clock))
}

/// [`evaluate_worlds`], keeping the test worlds for [`evaluate_in`].
pub fn evaluate_keeping_worlds(
    spec: &ExperimentSpec,
    agents: &[AgentEntry],
    indices: std::ops::Range<usize>,
    on_world_done: &(dyn Fn() + Sync),
) -> Result<(Evaluation, TestWorlds), EvalError> {
    let worlds = TestWorlds::new(indices);
    let evaluation = evaluate_in(spec, agents, &worlds, on_world_done)?;
    Ok((evaluation, worlds))
}

/// Runs every agent of `agents` on the shared test `worlds` (of evaluations under the same
/// spec, possibly running at the same time), as [`evaluate_worlds`] on their indices would.
pub fn evaluate_in(
    spec: &ExperimentSpec,
    agents: &[AgentEntry],
    worlds: &TestWorlds,
    on_world_done: &(dyn Fn() + Sync),
) -> Result<Evaluation, EvalError> {
    spec.validate()?;
    check_entries(spec, agents)?;
    let clock = Instant::now();
    let before = lifelong_tallies(agents);
    let first = worlds.first;
    let per_world: Vec<WorldOutcome> = (first..first + worlds.len())
        .into_par_iter()
        .map(|index| {
            let out = evaluate_kept(spec, agents, worlds, index);
            on_world_done();
            out
        })
        .collect::<Result<_, _>>()?;
    Ok(collect(agents, per_world, before, clock))
}

/// Each lifelong row's tally now (`None` for the others).
fn lifelong_tallies(agents: &[AgentEntry]) -> Vec<Option<LifelongReport>> {
    agents
        .iter()
        .map(|a| a.lifelong.as_ref().map(|t| t.tally()))
        .collect()
}

/// The evaluation of `agents` from its worlds' outcomes, in world order.
fn collect(
    agents: &[AgentEntry],
    per_world: Vec<WorldOutcome>,
    lifelong_before: Vec<Option<LifelongReport>>,
    clock: Instant,
) -> Evaluation {
    let mut timings: BTreeMap<String, DecisionTiming> = agents
        .iter()
        .map(|a| (a.display_name.clone(), DecisionTiming::default()))
        .collect();
    let mut episodes = Vec::with_capacity(per_world.len() * agents.len());
    let mut skipped = Vec::new();
    for outcome in per_world {
        let (results, times) = match outcome {
            WorldOutcome::Done(results, times) => (results, times),
            WorldOutcome::Skipped(s) => {
                skipped.push(s);
                continue;
            }
        };
        for (entry, t) in agents.iter().zip(&times) {
            if let Some(total) = timings.get_mut(&entry.display_name) {
                total.merge(t);
            }
        }
        episodes.extend(results);
    }
    let lifelong = agents
        .iter()
        .zip(lifelong_before)
        .filter_map(|(a, before)| {
            let (trainer, before) = (a.lifelong.as_ref()?, before?);
            let now = trainer.tally();
            Some((
                a.display_name.clone(),
                LifelongReport {
                    new_contexts: now.new_contexts - before.new_contexts,
                    capabilities_added: now.capabilities_added - before.capabilities_added,
                    failures: now.failures - before.failures,
                },
            ))
        })
        .collect();
    Evaluation {
        lifelong,
        agents: agents.iter().map(|a| a.display_name.clone()).collect(),
        episodes,
        skipped,
        timings,
        seconds: clock.elapsed().as_secs_f64(),
    }
}

/// One episode of `entry` in test world `index` with the trajectory and obstacle traces kept
/// (for figures); the numbers equal the evaluation's for that world.
pub fn sample_episode(
    spec: &ExperimentSpec,
    entry: &AgentEntry,
    index: usize,
) -> Result<(World, Option<EpisodeRecord>), EvalError> {
    let options = EpisodeOptions {
        record_trajectory: true,
        record_obstacles: true,
        ..EpisodeOptions::default()
    };
    sample_episode_with(spec, entry, index, &options)
}

/// [`sample_episode`] with what to record chosen by `options` (a trace for the viewer).
pub fn sample_episode_with(
    spec: &ExperimentSpec,
    entry: &AgentEntry,
    index: usize,
    options: &EpisodeOptions,
) -> Result<(World, Option<EpisodeRecord>), EvalError> {
    let (world, plan) = test_world(spec, index)?;
    let record = episode_in(spec, entry, &world, &plan, options)?;
    Ok((world, record))
}

/// One episode of `entry` in a test world already generated and planned ([`test_world`]):
/// several episodes of one world (the viewer's pages) share one generation. `None` for the
/// reference row.
pub fn episode_in(
    spec: &ExperimentSpec,
    entry: &AgentEntry,
    world: &World,
    plan: &WorldPlan,
    options: &EpisodeOptions,
) -> Result<Option<EpisodeRecord>, EvalError> {
    let controller = entry.controller(spec).map_err(|source| EvalError::Agent {
        name: entry.display_name.clone(),
        source,
    })?;
    Ok(controller.map(|mut controller| {
        run_episode_with(plan, &spec.nav(), world, controller.as_mut(), options)
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_are_contiguous_disjoint_and_cover_the_worlds() {
        let thirds: Vec<_> = (1..=3).map(|k| shard_worlds(10, k, 3)).collect();
        assert_eq!(thirds, [0..3, 3..6, 6..10]);
        for (worlds, n) in [(1, 1), (7, 7), (1549, 16), (40, 3)] {
            let mut next = 0;
            for k in 1..=n {
                let range = shard_worlds(worlds, k, n);
                assert_eq!(range.start, next, "{worlds} worlds, shard {k}/{n}");
                assert!(!range.is_empty(), "{worlds} worlds, shard {k}/{n}");
                next = range.end;
            }
            assert_eq!(next, worlds);
        }
    }
}
