//! The evaluation harness (paper section 5, Fig. 5): every agent side by side on fresh test
//! worlds, per-episode records, and the summary with bootstrap intervals.
//!
//! Each test world (`streams::world_seed(seed, Test, i)`) is generated and planned once
//! (`L*` in the stationary snapshot and the static-map guidance), then every agent runs in it;
//! the obstacles draw from the world's own stream, so every agent meets the same obstacle
//! trajectories. Worlds run in parallel and are collected in world order, so the episodes file
//! is bit-identical for a seed whatever the thread count. Decision timings are
//! machine-dependent and kept apart.

pub mod harness;
pub mod metrics;
pub mod summary;

pub use harness::{
    AgentEntry, DecisionTiming, EpisodeResult, EvalError, Evaluation, OPTIMAL, SkippedWorld,
    TestWorlds, episode_in, evaluate, evaluate_in, evaluate_keeping_worlds, evaluate_worlds,
    sample_episode, sample_episode_with, shard_worlds, test_world, test_world_seed,
};
pub use summary::{AgentSummary, PaperReference, PipelineSummary, Summary, summarise};
