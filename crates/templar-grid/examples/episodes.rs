//! Per-episode view of the grid evaluation: the episodes any agent failed, and where the
//! capability and complex agents' extra steps over the guidance go (waits, collided steps,
//! the rest: detours).
//!
//! `cargo run --release -p templar-grid --example episodes -- LIBRARY [test|validation] [N]`:
//! the library of `templar reproduce --domain grid`, in the spec's test worlds (the default,
//! the evaluation's 200) or in `N` validation worlds (the training population from index
//! 2^20, which neither exploration nor training reaches).

use std::collections::HashMap;

use templar::library::CapabilityLibrary;
use templar_grid::evaluate::{AgentKind, Episode, run_episode, run_episode_traced};
use templar_grid::map::Cell;
use templar_grid::plan::Snapshot;
use templar_grid::spec::GridSpec;
use templar_grid::streams::{Population, world_seed};
use templar_grid::world::World;

/// Where the validation worlds begin in the training population.
const VALIDATION_INDEX: u64 = 1 << 20;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let path = args
        .get(1)
        .expect("usage: episodes LIBRARY [test|validation] [N]");
    let kind = args.get(2).map_or("test", String::as_str);
    let spec = GridSpec::default();
    let n = args
        .get(3)
        .map_or(spec.eval.worlds, |s| s.parse().expect("N"));
    let library = CapabilityLibrary::load(path.as_ref()).expect("library");
    let (population, first) = match kind {
        "test" => (Population::Test, 0),
        "validation" => (Population::Training, VALIDATION_INDEX),
        other => panic!("unknown kind {other}"),
    };
    let mut rows: Vec<[Episode; 3]> = Vec::with_capacity(n);
    // [capability, guided] x [guidance step, option step]: steps away from the goal.
    let mut away = [[0usize; 2]; 2];
    for index in 0..n {
        let world = World::generate(
            &spec.map,
            world_seed(spec.seed, population, first + index as u64),
        )
        .expect("world");
        let cap = spec.eval.step_factor * world.optimal_length().unwrap_or(0).max(1);
        let run = |agent| run_episode(&spec, &library, &world, index, agent, cap).expect("run");
        let row = AgentKind::ALL.map(run);
        // Steps that moved away from the goal on the static map, by who chose them.
        let none = Default::default();
        let snapshot = Snapshot {
            map: &world.map,
            occupied: &none,
        };
        let distance: HashMap<Cell, usize> =
            snapshot.distances_from(world.goal).into_iter().collect();
        for (k, agent) in [AgentKind::Capability, AgentKind::Guided]
            .into_iter()
            .enumerate()
        {
            let mut steps = Vec::new();
            run_episode_traced(&spec, &library, &world, index, agent, cap, &mut |s| {
                steps.push(s)
            })
            .expect("run");
            for pair in steps.windows(2) {
                let (from, to) = (distance.get(&pair[0].cell), distance.get(&pair[1].cell));
                if let (Some(a), Some(b)) = (from, to)
                    && b > a
                {
                    away[k][usize::from(!pair[0].option.is_empty())] += 1;
                }
            }
        }
        if std::env::var("TRACE").is_ok() && !row[0].success {
            let cap = row[0].steps;
            let mut steps = Vec::new();
            run_episode_traced(
                &spec,
                &library,
                &world,
                index,
                AgentKind::Capability,
                cap,
                &mut |s| steps.push(s),
            )
            .expect("run");
            println!(
                "world {index}: start {:?} goal {:?}",
                world.start, world.goal
            );
            // The static map around the goal, North up ('#' wall, 'G' goal).
            for y in (0..world.map.height() as i32).rev() {
                let row: String = (0..world.map.width() as i32)
                    .map(|x| match (x, y) {
                        c if c == world.goal => 'G',
                        c if world.map.is_wall(c) => '#',
                        _ => '.',
                    })
                    .collect();
                println!("  {y:>3} {row}");
            }
            for s in steps {
                println!(
                    "  {:?} action {} option {:?} collided {}",
                    s.cell, s.action, s.option, s.collided
                );
            }
        }
        rows.push(row);
    }
    println!("{kind}: {n} worlds");
    for row in &rows {
        if row.iter().any(|e| !e.success) {
            for e in row {
                println!(
                    "  world {} {:>10}: success {} steps {} (L* {}, cap {}) collisions {} waits {} capability steps {}",
                    e.world,
                    e.agent.name(),
                    e.success,
                    e.steps,
                    e.optimal,
                    spec.eval.step_factor * e.optimal.max(1),
                    e.collisions,
                    e.waits,
                    e.capability_steps
                );
            }
        }
    }
    // Extra steps over the guided agent, in the worlds where both succeeded.
    let guided = AgentKind::ALL.len() - 1;
    for (i, agent) in AgentKind::ALL[..guided].iter().enumerate() {
        let both: Vec<&[Episode; 3]> = rows
            .iter()
            .filter(|r| r[i].success && r[guided].success)
            .collect();
        let sum = |f: &dyn Fn(&Episode) -> usize, k: usize| -> f64 {
            both.iter().map(|r| f(&r[k]) as f64).sum::<f64>() / both.len().max(1) as f64
        };
        let (steps, waits, collisions) = (
            sum(&|e| e.steps, i) - sum(&|e| e.steps, guided),
            sum(&|e| e.waits, i) - sum(&|e| e.waits, guided),
            sum(&|e| e.collisions, i) - sum(&|e| e.collisions, guided),
        );
        let longer = both.iter().filter(|r| r[i].steps > r[guided].steps).count();
        let shorter = both.iter().filter(|r| r[i].steps < r[guided].steps).count();
        println!(
            "{:>10} vs guided, {} worlds both reached: {:+.2} steps/episode (guided {:.2}, L* {:.2}): waits {:+.2}, collided steps {:+.2}, the rest {:+.2}; longer in {longer}, shorter in {shorter}",
            agent.name(),
            both.len(),
            steps,
            sum(&|e| e.steps, guided),
            sum(&|e| e.optimal, guided),
            waits,
            collisions,
            steps - waits - collisions
        );
    }
    println!(
        "steps away from the goal (static BFS distance up), per episode: capability {:.2} in options + {:.2} guided; guided agent {:.2}",
        away[0][1] as f64 / n as f64,
        away[0][0] as f64 / n as f64,
        away[1][0] as f64 / n as f64
    );
}
