//! `templar episode`: one episode of one agent in one world.

use std::path::PathBuf;
use std::sync::Arc;

use anyhow::{Context, Result};
use clap::Args;
use glam::Vec2;
use serde::Serialize;
use templar::library::CapabilityLibrary;
use templar_nav::agents::registry::{self, RegistryError};
use templar_nav::episode::{Controller, EpisodeOptions, EpisodeRecord, run_episode};
use templar_nav::experiment::ExperimentSpec;

use super::{Env, obtain_world, write_figure};
use crate::cli::UsageError;
use crate::figures::world::{WorldLayers, draw_world};

/// The agents `templar episode --agent` knows: every agent of the registry.
pub const AGENTS: &[&str] = registry::KNOWN;

/// Options of `templar episode`.
#[derive(Debug, Clone, Args)]
pub struct EpisodeArgs {
    /// Load the world from a GeoJSON file (as `templar world --geojson` writes it) instead of
    /// generating it from `--seed`; it is validated against the spec first.
    #[arg(long, value_name = "FILE")]
    pub world: Option<PathBuf>,
    /// Which agent drives (see the list in the error for an unknown name).
    #[arg(long, value_name = "NAME")]
    pub agent: String,
    /// The capability library the `capability`, `capability-no-delta` and `complex` agents act
    /// from (as `templar train` or `templar reproduce` writes it).
    #[arg(long, value_name = "FILE")]
    pub library: Option<PathBuf>,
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
    /// Steps that counted as a collision.
    pub collisions: u64,
    /// Steps taken.
    pub steps: usize,
    /// The step cap of the episode.
    pub step_cap: usize,
}

impl From<&EpisodeRecord> for EpisodeSummary {
    fn from(r: &EpisodeRecord) -> Self {
        Self {
            agent: r.agent.clone(),
            seed: r.world_seed,
            success: r.success,
            length: r.path_length,
            optimal_length: r.optimal_length,
            path_error: r.path_error,
            collisions: r.collisions,
            steps: r.steps,
            step_cap: r.step_cap,
        }
    }
}

/// The controller named `name`, or a usage error listing the known ones.
pub fn controller(
    name: &str,
    spec: &ExperimentSpec,
    library: Option<&Arc<CapabilityLibrary>>,
) -> Result<Box<dyn Controller>> {
    match registry::build(name, spec, library) {
        Ok(agent) => Ok(agent),
        Err(e @ (RegistryError::Unknown { .. } | RegistryError::NeedsLibrary { .. })) => {
            Err(UsageError(e.to_string()).into())
        }
        Err(e) => Err(e.into()),
    }
}

fn optional(x: Option<f32>, unit: &str) -> String {
    x.map_or_else(|| "n/a".to_owned(), |v| format!("{v:.2}{unit}"))
}

/// The one-line text summary.
pub fn summary_line(s: &EpisodeSummary) -> String {
    format!(
        "episode {} in world {}: success {}, L {:.2} m, L* {}, path error {}, collisions {}, steps {}/{}",
        s.agent,
        s.seed,
        s.success,
        s.length,
        optional(s.optimal_length, " m"),
        s.path_error
            .map_or_else(|| "n/a".to_owned(), |e| format!("{:.1}%", 100.0 * e)),
        s.collisions,
        s.steps,
        s.step_cap,
    )
}

/// Runs `templar episode`.
pub fn run(env: &Env, args: &EpisodeArgs) -> Result<()> {
    let spec = env.spec.spec();
    let library = match &args.library {
        Some(path) => Some(Arc::new(CapabilityLibrary::load(path)?)),
        None => None,
    };
    // Check the agent before the (slower) world generation: a typo fails at once.
    let mut agent = controller(&args.agent, env.spec.experiment(), library.as_ref())?;
    let world = obtain_world(env, args.world.as_deref())?;
    let drawing = args.svg.is_some() || args.png.is_some();
    let options = EpisodeOptions {
        record_trajectory: drawing,
        record_obstacles: drawing,
        ..EpisodeOptions::default()
    };
    let record = run_episode(spec, &world, agent.as_mut(), &options)
        .with_context(|| format!("cannot run an episode in world {}", world.seed))?;
    let summary = EpisodeSummary::from(&record);
    if drawing {
        let traces = record.obstacle_traces.clone().unwrap_or_default();
        let now: Vec<Vec2> = traces.iter().filter_map(|t| t.last().copied()).collect();
        let layers = WorldLayers {
            obstacle_traces: &traces,
            obstacles_now: (now.len() == world.obstacles.len()).then_some(now.as_slice()),
            trajectory: record.trajectory.as_deref(),
            title: format!(
                "templar episode: {} in world {} (obstacles where the episode ended)",
                summary.agent, summary.seed
            ),
            subtitle: summary_line(&summary),
        };
        write_figure(
            &draw_world(&world, &layers),
            args.svg.as_deref(),
            args.png.as_deref(),
        )?;
    }
    if env.global.json {
        println!("{}", serde_json::to_string(&summary)?);
    } else if !env.global.quiet {
        println!("{}", summary_line(&summary));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unknown_agent_lists_the_known_ones() {
        let err = controller("teleport", &ExperimentSpec::default(), None)
            .err()
            .unwrap();
        assert!(err.is::<UsageError>());
        let msg = err.to_string();
        assert!(msg.contains("teleport") && msg.contains("replan"), "{msg}");
    }

    #[test]
    fn known_agents_are_constructible_and_named_as_listed() {
        for name in AGENTS {
            match controller(name, &ExperimentSpec::default(), None) {
                Ok(agent) => assert_eq!(agent.name(), *name),
                // The capability agents need a library; without one it is a usage error.
                Err(e) => {
                    assert!(registry::NEEDS_LIBRARY.contains(name), "{name}: {e}");
                    assert!(e.is::<UsageError>());
                }
            }
        }
    }

    #[test]
    fn summary_line_shows_percent_error_and_cap() {
        let s = EpisodeSummary {
            agent: "replan".into(),
            seed: 3,
            success: true,
            length: 7.0,
            optimal_length: Some(6.5),
            path_error: Some(0.0769),
            collisions: 0,
            steps: 60,
            step_cap: 400,
        };
        let line = summary_line(&s);
        assert!(line.contains("success true"), "{line}");
        assert!(line.contains("path error 7.7%"), "{line}");
        assert!(line.contains("steps 60/400"), "{line}");
    }
}
