//! `summary.json`: every row side by side, with 95% bootstrap intervals, the pipeline's counts,
//! the stage times, the full spec and the paper's reference numbers.

use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Write as _;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::harness::{Evaluation, OPTIMAL};
use super::metrics::{self, Statistic};
use crate::experiment::ExperimentSpec;

/// Purpose of the bootstrap streams (defined in [`crate::streams`]).
pub use crate::streams::BOOTSTRAP;

/// One row of the summary.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AgentSummary {
    /// Episodes run.
    pub episodes: usize,
    /// Whether the agent saw the true obstacle states.
    pub privileged: bool,
    /// Share of episodes that reached the goal.
    pub success_rate: Option<f64>,
    /// Its 95% bootstrap interval.
    pub success_rate_ci: Option<[f64; 2]>,
    /// Share of episodes without a collision.
    pub collision_free_rate: Option<f64>,
    /// Its 95% bootstrap interval.
    pub collision_free_rate_ci: Option<[f64; 2]>,
    /// Share of episodes without a blocked move (no collision of the agent's own doing).
    #[serde(default)]
    pub no_blocked_move_rate: Option<f64>,
    /// Its 95% bootstrap interval.
    #[serde(default)]
    pub no_blocked_move_rate_ci: Option<[f64; 2]>,
    /// Mean per episode of the collision steps where an obstacle moved into the agent.
    #[serde(default)]
    pub mean_struck_steps: Option<f64>,
    /// Mean per episode of the blocked steps where a wall was in the way.
    #[serde(default)]
    pub mean_wall_steps: Option<f64>,
    /// Mean per episode of the blocked steps where the agent's own move ran into an obstacle.
    #[serde(default)]
    pub mean_obstacle_steps: Option<f64>,
    /// Episodes in worlds the `oracle*` showed avoidable (a collision-free plan existed).
    #[serde(default)]
    pub avoidable_episodes: usize,
    /// Share of those episodes without a collision.
    #[serde(default)]
    pub collision_free_rate_avoidable: Option<f64>,
    /// Its 95% bootstrap interval.
    #[serde(default)]
    pub collision_free_rate_avoidable_ci: Option<[f64; 2]>,
    /// Mean collision steps ("contacts") per episode.
    #[serde(default)]
    pub mean_contacts: Option<f64>,
    /// Its 95% bootstrap interval.
    #[serde(default)]
    pub mean_contacts_ci: Option<[f64; 2]>,
    /// Mean over episodes of the smallest gap to any wall or obstacle (metres).
    #[serde(default)]
    pub mean_min_clearance: Option<f64>,
    /// Its 95% bootstrap interval.
    #[serde(default)]
    pub mean_min_clearance_ci: Option<[f64; 2]>,
    /// Mean steps to the goal over successes.
    #[serde(default)]
    pub mean_time_to_goal: Option<f64>,
    /// Its 95% bootstrap interval.
    #[serde(default)]
    pub mean_time_to_goal_ci: Option<[f64; 2]>,
    /// Successful episodes (the path-error statistics are over these).
    pub successes: usize,
    /// Median of `(L - L*) / L*` over successes.
    pub median_path_error: Option<f64>,
    /// Its 95% bootstrap interval.
    pub median_path_error_ci: Option<[f64; 2]>,
    /// Mean path error over successes.
    pub mean_path_error: Option<f64>,
    /// Its 95% bootstrap interval.
    pub mean_path_error_ci: Option<[f64; 2]>,
    /// 0.9 quantile (type 7) of the path error over successes.
    pub p90_path_error: Option<f64>,
    /// Its 95% bootstrap interval.
    pub p90_path_error_ci: Option<[f64; 2]>,
    /// Mean steps per episode.
    pub mean_steps: Option<f64>,
    /// Its 95% bootstrap interval.
    pub mean_steps_ci: Option<[f64; 2]>,
    /// Mean wall time of one decision (`act()`), microseconds; `None` for the reference row.
    pub mean_decision_us: Option<f64>,
    /// Unfamiliar steps over all steps.
    pub unfamiliar_rate: Option<f64>,
    /// What lifelong learning added over the row's episodes (`--lifelong`; absent when off).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lifelong: Option<crate::lifelong::LifelongReport>,
}

/// The GNG's size and fit.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GngSummary {
    /// Units.
    pub nodes: usize,
    /// Edges.
    pub edges: usize,
    /// Mean distance from an observation to its nearest unit.
    pub quantisation_error: f64,
}

/// What the pipeline produced (`None` where the run did not learn it, e.g. `templar eval`).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct PipelineSummary {
    /// The GNG.
    pub gng: Option<GngSummary>,
    /// Landmark contexts after symmetry reduction.
    pub landmarks: Option<usize>,
    /// Capabilities in the library.
    pub capabilities: Option<usize>,
}

/// The paper's numbers for the same experiment (section 5).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PaperReference {
    /// GNG units.
    pub gng_nodes: usize,
    /// Landmark contexts.
    pub landmarks: usize,
    /// What it says of the path error.
    pub path_error: String,
    /// Test worlds.
    pub test_worlds: usize,
}

impl Default for PaperReference {
    fn default() -> Self {
        Self {
            gng_nodes: 593,
            landmarks: 9,
            path_error: "most episodes < 50% longer than optimal".into(),
            test_worlds: 1549,
        }
    }
}

/// The whole `summary.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// The crate version that produced it.
    pub version: String,
    /// The master seed.
    pub seed: u64,
    /// Test worlds evaluated.
    pub test_worlds: usize,
    /// Test worlds the `oracle*` showed avoidable; `None` when it did not run.
    #[serde(default)]
    pub avoidable_worlds: Option<usize>,
    /// Test worlds left out (generation or planning failed), with why.
    pub skipped_worlds: Vec<super::harness::SkippedWorld>,
    /// Rows in the order they were given.
    pub agent_order: Vec<String>,
    /// Each row by display name.
    pub agents: BTreeMap<String, AgentSummary>,
    /// The GNG.
    pub gng: Option<GngSummary>,
    /// Landmark contexts.
    pub landmarks: Option<usize>,
    /// Capabilities.
    pub capabilities: Option<usize>,
    /// Wall seconds per stage.
    pub stage_seconds: BTreeMap<String, f64>,
    /// The full spec of the run.
    pub spec: ExperimentSpec,
    /// The paper's reference numbers.
    pub paper: PaperReference,
}

impl Evaluation {
    /// The evaluation a summary was written from, rebuilt with its episodes and timings: the
    /// rows, skipped worlds and lifelong tallies from the summary. What merging shards needs,
    /// since every figure is recomputed from the episodes.
    pub fn from_parts(
        summary: &Summary,
        episodes: Vec<super::harness::EpisodeResult>,
        timings: BTreeMap<String, super::harness::DecisionTiming>,
        seconds: f64,
    ) -> Evaluation {
        Evaluation {
            agents: summary.agent_order.clone(),
            episodes,
            skipped: summary.skipped_worlds.clone(),
            timings,
            seconds,
            lifelong: summary
                .agents
                .iter()
                .filter_map(|(name, row)| Some((name.clone(), row.lifelong?)))
                .collect(),
        }
    }
}

fn name_index(name: &str) -> u64 {
    // FNV-1a: a row's bootstrap stream depends on its name only, not on the other rows.
    name.bytes().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    })
}

/// The test worlds some row (the `oracle*`) showed avoidable; `None` when no row tells.
fn avoidable_worlds(evaluation: &Evaluation) -> Option<BTreeSet<usize>> {
    let told = evaluation.episodes.iter().any(|e| e.avoidable.is_some());
    told.then(|| {
        evaluation
            .episodes
            .iter()
            .filter(|e| e.avoidable == Some(true))
            .map(|e| e.world_index)
            .collect()
    })
}

fn row(
    spec: &ExperimentSpec,
    evaluation: &Evaluation,
    name: &str,
    avoidable: Option<&BTreeSet<usize>>,
) -> AgentSummary {
    let episodes: Vec<_> = evaluation.of(name).collect();
    let resamples = spec.eval.bootstrap;
    let mut rng = templar::seed::stream(spec.seed, name_index(name), BOOTSTRAP);
    let success: Vec<bool> = episodes.iter().map(|e| e.success).collect();
    let free: Vec<bool> = episodes.iter().map(|e| e.collision_free).collect();
    let errors: Vec<f64> = episodes
        .iter()
        .filter_map(|e| e.path_error.map(f64::from))
        .collect();
    let steps: Vec<f64> = episodes.iter().map(|e| e.steps as f64).collect();
    let no_block: Vec<bool> = episodes.iter().map(|e| e.blocked_steps == 0).collect();
    let struck: Vec<f64> = episodes.iter().map(|e| e.struck_steps as f64).collect();
    let mean_only: [Statistic; 1] = [metrics::mean];
    let [success_ci] = take1(metrics::bootstrap_many(
        &metrics::indicator(&success),
        &mean_only,
        resamples,
        &mut rng,
    ));
    let [free_ci] = take1(metrics::bootstrap_many(
        &metrics::indicator(&free),
        &mean_only,
        resamples,
        &mut rng,
    ));
    let error_statistics: [Statistic; 3] = [metrics::median, metrics::mean, metrics::p90];
    let error_cis = metrics::bootstrap_many(&errors, &error_statistics, resamples, &mut rng);
    let [steps_ci] = take1(metrics::bootstrap_many(
        &steps, &mean_only, resamples, &mut rng,
    ));
    // Drawn last so every interval that existed before keeps its resamples.
    let [no_block_ci] = take1(metrics::bootstrap_many(
        &metrics::indicator(&no_block),
        &mean_only,
        resamples,
        &mut rng,
    ));
    let free_avoidable: Vec<bool> = avoidable.map_or_else(Vec::new, |worlds| {
        episodes
            .iter()
            .filter(|e| worlds.contains(&e.world_index))
            .map(|e| e.collision_free)
            .collect()
    });
    let contacts: Vec<f64> = episodes.iter().map(|e| e.collisions as f64).collect();
    let clearances: Vec<f64> = episodes
        .iter()
        .filter_map(|e| e.min_clearance.map(f64::from))
        .collect();
    let to_goal: Vec<f64> = episodes
        .iter()
        .filter_map(|e| e.time_to_goal.map(|t| t as f64))
        .collect();
    let [free_avoidable_ci] = take1(metrics::bootstrap_many(
        &metrics::indicator(&free_avoidable),
        &mean_only,
        resamples,
        &mut rng,
    ));
    let [contacts_ci] = take1(metrics::bootstrap_many(
        &contacts, &mean_only, resamples, &mut rng,
    ));
    let [clearance_ci] = take1(metrics::bootstrap_many(
        &clearances,
        &mean_only,
        resamples,
        &mut rng,
    ));
    let [to_goal_ci] = take1(metrics::bootstrap_many(
        &to_goal, &mean_only, resamples, &mut rng,
    ));
    let count_mean = |f: fn(&super::harness::EpisodeResult) -> u64| {
        let values: Vec<f64> = episodes.iter().map(|e| f(e) as f64).collect();
        metrics::mean(&values)
    };
    let total_steps: usize = episodes.iter().map(|e| e.steps).sum();
    let unfamiliar: u64 = episodes.iter().map(|e| e.unfamiliar_steps).sum();
    AgentSummary {
        episodes: episodes.len(),
        privileged: episodes.first().is_some_and(|e| e.privileged),
        success_rate: metrics::rate(&success),
        success_rate_ci: success_ci,
        collision_free_rate: metrics::rate(&free),
        collision_free_rate_ci: free_ci,
        no_blocked_move_rate: metrics::rate(&no_block),
        no_blocked_move_rate_ci: no_block_ci,
        mean_struck_steps: metrics::mean(&struck),
        mean_wall_steps: count_mean(|e| e.wall_steps),
        mean_obstacle_steps: count_mean(|e| e.obstacle_steps),
        avoidable_episodes: free_avoidable.len(),
        collision_free_rate_avoidable: metrics::rate(&free_avoidable),
        collision_free_rate_avoidable_ci: free_avoidable_ci,
        mean_contacts: metrics::mean(&contacts),
        mean_contacts_ci: contacts_ci,
        mean_min_clearance: metrics::mean(&clearances),
        mean_min_clearance_ci: clearance_ci,
        mean_time_to_goal: metrics::mean(&to_goal),
        mean_time_to_goal_ci: to_goal_ci,
        successes: errors.len(),
        median_path_error: metrics::median(&errors),
        median_path_error_ci: error_cis[0],
        mean_path_error: metrics::mean(&errors),
        mean_path_error_ci: error_cis[1],
        p90_path_error: metrics::p90(&errors),
        p90_path_error_ci: error_cis[2],
        mean_steps: metrics::mean(&steps),
        mean_steps_ci: steps_ci,
        mean_decision_us: if name == OPTIMAL {
            None
        } else {
            evaluation.timings.get(name).and_then(|t| t.mean_us())
        },
        unfamiliar_rate: (total_steps > 0).then(|| unfamiliar as f64 / total_steps as f64),
        lifelong: evaluation.lifelong.get(name).copied(),
    }
}

fn take1(v: Vec<Option<[f64; 2]>>) -> [Option<[f64; 2]>; 1] {
    [v.into_iter().next().flatten()]
}

/// The summary of `evaluation` under `spec`, with what the pipeline produced and the stage
/// times; intervals from `spec.eval.bootstrap` resamples of a stream per row.
pub fn summarise(
    spec: &ExperimentSpec,
    evaluation: &Evaluation,
    pipeline: PipelineSummary,
    stage_seconds: BTreeMap<String, f64>,
) -> Summary {
    let avoidable = avoidable_worlds(evaluation);
    // Each row draws from its own stream: the rows are independent, summarised in parallel.
    let rows: Vec<(String, AgentSummary)> = evaluation
        .agents
        .par_iter()
        .map(|name| {
            (
                name.clone(),
                row(spec, evaluation, name, avoidable.as_ref()),
            )
        })
        .collect();
    let agents = rows.into_iter().collect();
    let worlds: BTreeSet<usize> = evaluation.episodes.iter().map(|e| e.world_index).collect();
    Summary {
        version: env!("CARGO_PKG_VERSION").to_owned(),
        seed: spec.seed,
        test_worlds: worlds.len(),
        avoidable_worlds: avoidable.map(|w| w.len()),
        skipped_worlds: evaluation.skipped.clone(),
        agent_order: evaluation.agents.clone(),
        agents,
        gng: pipeline.gng,
        landmarks: pipeline.landmarks,
        capabilities: pipeline.capabilities,
        stage_seconds,
        spec: spec.clone(),
        paper: PaperReference::default(),
    }
}

fn percent(x: Option<f64>) -> String {
    x.map_or_else(|| "-".to_owned(), |v| format!("{:.1}", 100.0 * v))
}

fn number_ci(x: Option<f64>, ci: Option<[f64; 2]>, digits: usize) -> String {
    match (x, ci) {
        (Some(v), Some([lo, hi])) => format!("{v:.digits$} [{lo:.digits$}, {hi:.digits$}]"),
        (Some(v), None) => format!("{v:.digits$}"),
        _ => "-".to_owned(),
    }
}

fn number(x: Option<f64>, digits: usize) -> String {
    number_ci(x, None, digits)
}

fn percent_ci(x: Option<f64>, ci: Option<[f64; 2]>) -> String {
    match (x, ci) {
        (Some(v), Some([lo, hi])) => {
            format!("{:.1} [{:.1}, {:.1}]", 100.0 * v, 100.0 * lo, 100.0 * hi)
        }
        (v, _) => percent(v),
    }
}

impl Summary {
    /// The collision table: collision-free overall and over the worlds the `oracle*` showed
    /// avoidable, contacts per episode, the minimum clearance, time to goal, and the collision
    /// steps by cause (wall / own move into an obstacle / struck by an obstacle).
    pub fn collision_table(&self) -> String {
        let mut out = String::new();
        let avoidable = self
            .avoidable_worlds
            .map_or_else(|| "-".to_owned(), |n| n.to_string());
        let _ = writeln!(
            out,
            "collisions ({avoidable} of {} worlds avoidable per oracle*):",
            self.test_worlds
        );
        let _ = writeln!(
            out,
            "{:<24} {:>20} {:>20} {:>20} {:>22} {:>20} {:>6} {:>6} {:>6}",
            "agent",
            "collision-free %",
            "cf % avoidable",
            "contacts / ep",
            "min clearance m",
            "time to goal",
            "wall",
            "own",
            "struck"
        );
        for name in &self.agent_order {
            let Some(a) = self.agents.get(name) else {
                continue;
            };
            if name == OPTIMAL {
                continue;
            }
            let label = if a.privileged {
                format!("{name} *")
            } else {
                name.clone()
            };
            let _ = writeln!(
                out,
                "{:<24} {:>20} {:>20} {:>20} {:>22} {:>20} {:>6} {:>6} {:>6}",
                label,
                percent_ci(a.collision_free_rate, a.collision_free_rate_ci),
                percent_ci(
                    a.collision_free_rate_avoidable,
                    a.collision_free_rate_avoidable_ci
                ),
                number_ci(a.mean_contacts, a.mean_contacts_ci, 2),
                number_ci(a.mean_min_clearance, a.mean_min_clearance_ci, 3),
                number_ci(a.mean_time_to_goal, a.mean_time_to_goal_ci, 1),
                number(a.mean_wall_steps, 2),
                number(a.mean_obstacle_steps, 2),
                number(a.mean_struck_steps, 2),
            );
        }
        out
    }

    /// The side-by-side table (percentages; intervals in brackets), privileged rows marked
    /// `*`, and the paper's row.
    pub fn table(&self) -> String {
        let mut out = String::new();
        let _ = writeln!(
            out,
            "{:<24} {:>6} {:>20} {:>20} {:>20} {:>20} {:>8} {:>8} {:>9} {:>7}",
            "agent",
            "eps",
            "success %",
            "median error %",
            "collision-free %",
            "no-block %",
            "p90 err%",
            "steps",
            "us/decide",
            "unfam%"
        );
        for name in &self.agent_order {
            let Some(a) = self.agents.get(name) else {
                continue;
            };
            let label = if a.privileged && name != OPTIMAL {
                format!("{name} *")
            } else {
                name.clone()
            };
            let _ = writeln!(
                out,
                "{:<24} {:>6} {:>20} {:>20} {:>20} {:>20} {:>8} {:>8} {:>9} {:>7}",
                label,
                a.episodes,
                percent_ci(a.success_rate, a.success_rate_ci),
                percent_ci(a.median_path_error, a.median_path_error_ci),
                percent_ci(a.collision_free_rate, a.collision_free_rate_ci),
                percent_ci(a.no_blocked_move_rate, a.no_blocked_move_rate_ci),
                percent(a.p90_path_error),
                a.mean_steps.map_or("-".into(), |s| format!("{s:.1}")),
                a.mean_decision_us.map_or("-".into(), |s| format!("{s:.1}")),
                percent(a.unfamiliar_rate),
            );
        }
        let _ = writeln!(
            out,
            "{:<24} {:>6} {:>20} {:>20}",
            "paper (myopic)", self.paper.test_worlds, "-", "most < 50",
        );
        let _ = writeln!(
            out,
            "* privileged: sees the true obstacle states. optimal = L* (stationary snapshot)."
        );
        out.push_str(&self.collision_table());
        for name in &self.agent_order {
            if let Some(l) = self.agents.get(name).and_then(|a| a.lifelong) {
                let _ = writeln!(
                    out,
                    "lifelong {name}: {} new contexts, {} capabilities added ({} failed attempts)",
                    l.new_contexts, l.capabilities_added, l.failures
                );
            }
        }
        out
    }
}
