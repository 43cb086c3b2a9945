//! `templar episode`: one episode of one agent in one world.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;
use serde::Serialize;
use templar_nav::episode::Controller;

use super::Env;
use crate::cli::UsageError;

/// The agents `templar episode --agent` knows.
pub const AGENTS: &[&str] = &["replan"];

/// Options of `templar episode`.
#[derive(Debug, Clone, Args)]
pub struct EpisodeArgs {
    /// Which agent drives.
    #[arg(long, value_name = "NAME")]
    pub agent: String,
    /// Draw the episode (trajectory, obstacle traces, goal) as SVG.
    #[arg(long, value_name = "FILE")]
    pub svg: Option<PathBuf>,
    /// Draw the episode as PNG.
    #[arg(long, value_name = "FILE")]
    pub png: Option<PathBuf>,
}

/// The episode's metrics, also the `--json` output.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EpisodeSummary {
    /// The agent's name.
    pub agent: String,
    /// The world's seed.
    pub seed: u64,
    /// Whether the goal was reached.
    pub success: bool,
    /// `L`: the length the agent travelled.
    pub length: f32,
    /// `L*`: the shortest path in the stationary snapshot.
    pub optimal_length: Option<f32>,
    /// `(L - L*) / L*`, for successful episodes.
    pub path_error: Option<f32>,
    /// Steps in which the agent's motion was blocked by a collision.
    pub collisions: usize,
    /// Steps taken.
    pub steps: usize,
}

/// The controller named `name`, or a usage error listing the known ones.
pub fn controller(name: &str) -> Result<Box<dyn Controller>> {
    match name {
        "replan" => Err(anyhow::anyhow!("the replan agent is not available yet")),
        _ => Err(UsageError(format!(
            "unknown agent `{name}`; known agents: {}",
            AGENTS.join(", ")
        ))
        .into()),
    }
}

/// Runs `templar episode`.
pub fn run(env: &Env, args: &EpisodeArgs) -> Result<()> {
    let _controller = controller(&args.agent)?;
    let _ = env;
    anyhow::bail!("episodes are not available yet")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unknown_agent_lists_the_known_ones() {
        let err = controller("teleport").err().unwrap();
        assert!(err.is::<UsageError>());
        let msg = err.to_string();
        assert!(msg.contains("teleport") && msg.contains("replan"), "{msg}");
    }
}
