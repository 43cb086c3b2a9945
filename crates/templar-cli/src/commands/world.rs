//! `templar world`: generate one world, export it, draw it.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;
use glam::Vec2;
use serde::Serialize;
use templar_nav::obstacles::ObstacleSim;
use templar_nav::spec::NavSpec;
use templar_nav::world::World;

use super::{Env, obtain_world, write_figure};
use crate::figures::world::{WorldLayers, draw_world};
use crate::output::{Overwrite, write_atomic};

/// Options of `templar world`.
#[derive(Debug, Clone, Args)]
pub struct WorldArgs {
    /// Load the world from a GeoJSON file (as `templar world --geojson` writes it) instead of
    /// generating it from `--seed`; it is validated against the spec first.
    #[arg(long, value_name = "FILE")]
    pub world: Option<PathBuf>,
    /// Write the world as GeoJSON (boundary polygon, obstacles, start, goal).
    #[arg(long, value_name = "FILE")]
    pub geojson: Option<PathBuf>,
    /// Draw the world as SVG.
    #[arg(long, value_name = "FILE")]
    pub svg: Option<PathBuf>,
    /// Draw the world as PNG.
    #[arg(long, value_name = "FILE")]
    pub png: Option<PathBuf>,
    /// Steps of obstacle motion drawn as traces (0..=100000).
    #[arg(
        long,
        default_value_t = 200,
        value_name = "STEPS",
        value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(0..=100_000)
    )]
    pub trace_steps: usize,
}

/// The one-line summary, also the `--json` output.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct WorldSummary {
    /// The world's seed.
    pub seed: u64,
    /// Sides of the boundary polygon.
    pub sides: usize,
    /// Whether the boundary is convex.
    pub convex: bool,
    /// Number of dynamic obstacles.
    pub obstacles: usize,
    /// Straight-line distance from start to goal.
    pub straight_distance: f32,
    /// `L*`: the shortest path in the stationary snapshot (`None`: not connected).
    pub optimal_length: Option<f32>,
}

/// Whether a simple polygon is convex: every turn has the same sign.
pub fn is_convex(polygon: &[Vec2]) -> bool {
    let n = polygon.len();
    if n < 3 {
        return false;
    }
    let mut sign = 0.0f32;
    for i in 0..n {
        let a = polygon[i];
        let b = polygon[(i + 1) % n];
        let c = polygon[(i + 2) % n];
        let turn = (b - a).perp_dot(c - b);
        if turn.abs() <= f32::EPSILON {
            continue;
        }
        if sign == 0.0 {
            sign = turn.signum();
        } else if turn.signum() != sign {
            return false;
        }
    }
    true
}

/// Generates the world with `seed` under `spec`.
pub fn generate(spec: &NavSpec, seed: u64) -> Result<World> {
    World::generate(spec, seed).with_context(|| format!("cannot generate world {seed}"))
}

/// `L*` of `world`, `None` when start and goal are not connected.
pub fn optimal_length(spec: &NavSpec, world: &World) -> Result<Option<f32>> {
    let path = templar_nav::planning::optimal_path(world, spec.agent.radius)
        .with_context(|| format!("cannot compute L* in world {}", world.seed))?;
    Ok(path.map(|p| p.length))
}

/// The obstacles' positions over `steps` steps from t = 0 (one sequence per obstacle).
pub fn obstacle_traces(spec: &NavSpec, world: &World, steps: usize) -> Vec<Vec<Vec2>> {
    // The same stream as in every episode of this world: the traces show what any agent meets.
    let mut sim = ObstacleSim::new(world, spec);
    let mut traces: Vec<Vec<Vec2>> = world
        .obstacles
        .iter()
        .map(|d| {
            let mut trace = Vec::with_capacity(steps + 1);
            trace.push(d.center);
            trace
        })
        .collect();
    for _ in 0..steps {
        sim.step();
        for (trace, disc) in traces.iter_mut().zip(sim.discs()) {
            trace.push(disc.center);
        }
    }
    traces
}

/// Summarises `world`.
pub fn summarise(spec: &NavSpec, world: &World) -> Result<WorldSummary> {
    Ok(WorldSummary {
        seed: world.seed,
        sides: world.boundary.len(),
        convex: is_convex(&world.boundary),
        obstacles: world.obstacles.len(),
        straight_distance: world.start.distance(world.goal),
        optimal_length: optimal_length(spec, world)?,
    })
}

fn summary_line(s: &WorldSummary) -> String {
    format!(
        "world {}: {} sides ({}), {} obstacles, straight distance {:.2} m, L* {}",
        s.seed,
        s.sides,
        if s.convex { "convex" } else { "non-convex" },
        s.obstacles,
        s.straight_distance,
        s.optimal_length.map_or_else(
            || "none (not connected)".to_owned(),
            |l| format!("{l:.2} m")
        )
    )
}

/// Runs `templar world`.
pub fn run(env: &Env, args: &WorldArgs) -> Result<()> {
    let spec = env.spec.spec();
    let world = obtain_world(env, args.world.as_deref())?;
    let summary = summarise(spec, &world)?;
    if let Some(path) = &args.geojson {
        let text = geojson_text(spec, &world)?;
        write_atomic(path, text.as_bytes(), Overwrite::Allow)?;
    }
    if args.svg.is_some() || args.png.is_some() {
        let traces = obstacle_traces(spec, &world, args.trace_steps);
        let layers = WorldLayers {
            obstacle_traces: &traces,
            title: format!("templar world, seed {}", world.seed),
            subtitle: summary_line(&summary),
            ..WorldLayers::default()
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

/// The world as GeoJSON text (with the spec in the collection's properties).
fn geojson_text(spec: &NavSpec, world: &World) -> Result<String> {
    let mut text =
        serde_json::to_string_pretty(&templar_nav::geojson::world_to_geojson(world, spec))?;
    text.push('\n');
    Ok(text)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn square_is_convex_and_arrow_is_not() {
        let square = [
            Vec2::new(0.0, 0.0),
            Vec2::new(1.0, 0.0),
            Vec2::new(1.0, 1.0),
            Vec2::new(0.0, 1.0),
        ];
        assert!(is_convex(&square));
        let arrow = [
            Vec2::new(0.0, 0.0),
            Vec2::new(2.0, 1.0),
            Vec2::new(0.0, 2.0),
            Vec2::new(0.5, 1.0),
        ];
        assert!(!is_convex(&arrow));
    }

    #[test]
    fn summary_line_says_when_not_connected() {
        let s = WorldSummary {
            seed: 3,
            sides: 5,
            convex: false,
            obstacles: 12,
            straight_distance: 4.0,
            optimal_length: None,
        };
        let line = summary_line(&s);
        assert!(line.contains("5 sides (non-convex)"), "{line}");
        assert!(line.contains("not connected"), "{line}");
    }
}
