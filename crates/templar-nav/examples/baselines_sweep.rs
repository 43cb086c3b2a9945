//! The parameter sweep of the baselines (`orca*`, `dwa`) and the oracle's cost, on TRAINING
//! worlds only (`WorldKind::Robustness` seeds: never a test world), paper defaults otherwise.
//!
//! `nice -n 19 cargo run --release -p templar-nav --example baselines_sweep -- [WHAT] [WORLDS]`
//! with WHAT one of `oracle`, `orca`, `dwa`, `all` (default `all`) and WORLDS the number of
//! training worlds (default 200). Prints one markdown row per configuration: episodes,
//! success %, collision-free %, mean contacts, mean min clearance, median path error %, and
//! the mean wall milliseconds per episode on one thread.

use std::time::Instant;

use rayon::prelude::*;
use templar_nav::agents::dwa::{Dwa, DwaParams};
use templar_nav::agents::oracle::{Oracle, OracleParams};
use templar_nav::agents::orca::{Orca, OrcaParams};
use templar_nav::episode::{
    Controller, EpisodeOptions, EpisodeRecord, WorldPlan, run_episode_with,
};
use templar_nav::experiment::ExperimentSpec;
use templar_nav::spec::NavSpec;
use templar_nav::streams::{self, WorldKind};
use templar_nav::world::World;

/// One configuration: a label and a controller factory.
type Config = (
    String,
    Box<dyn Fn(&NavSpec) -> Box<dyn Controller + Send> + Sync>,
);

fn orca_configs() -> Vec<Config> {
    let mut out: Vec<Config> = Vec::new();
    for horizon in [1.0f32, 2.0, 3.0, 5.0, 8.0] {
        for margin in [0.25f32, 0.5, 1.0, 1.5] {
            let params = OrcaParams {
                time_horizon: horizon,
                obstacle_time_horizon: horizon,
                safety_margin: margin,
                ..OrcaParams::default()
            };
            out.push((
                format!("orca horizon {horizon} margin {margin}"),
                Box::new(move |spec| Box::new(Orca::new(spec, params.clone()).unwrap())),
            ));
        }
    }
    for (horizon, spread, margin) in [
        (3.0f32, 0.5f32, 0.5f32),
        (3.0, 1.0, 0.5),
        (3.0, 2.0, 0.5),
        (3.0, 0.5, 1.0),
        (3.0, 1.0, 1.0),
        (2.0, 0.5, 0.5),
        (2.0, 1.0, 0.5),
        (2.0, 1.0, 0.25),
        (3.0, 0.5, 0.25),
        (3.0, 0.75, 0.25),
        (3.0, 0.75, 0.5),
        (5.0, 0.25, 0.5),
        (5.0, 0.5, 0.25),
    ] {
        {
            let params = OrcaParams {
                time_horizon: horizon,
                obstacle_time_horizon: horizon,
                safety_margin: margin,
                spread,
                ..OrcaParams::default()
            };
            out.push((
                format!("orca horizon {horizon} margin {margin} spread {spread}"),
                Box::new(move |spec| Box::new(Orca::new(spec, params.clone()).unwrap())),
            ));
        }
    }
    out
}

fn dwa_configs() -> Vec<Config> {
    let mut out: Vec<Config> = Vec::new();
    let mut push = |label: String, params: DwaParams| {
        out.push((
            label,
            Box::new(move |spec: &NavSpec| -> Box<dyn Controller + Send> {
                Box::new(Dwa::new(spec, params.clone()).unwrap())
            }),
        ));
    };
    push(
        "dwa default (cost radius / distance)".into(),
        DwaParams::default(),
    );
    for margin in [0.2f32, 0.5, 1.0] {
        for gain in [0.3f32, 1.0, 3.0] {
            let params = DwaParams {
                safety_margin: margin,
                obstacle_cost_gain: gain,
                margin_in_cost: true,
                ..DwaParams::default()
            };
            push(
                format!("dwa margin {margin} gain {gain}, cost radius / gap beyond margin"),
                params,
            );
        }
    }
    out
}

fn oracle_configs() -> Vec<Config> {
    let mut out: Vec<Config> = Vec::new();
    for (margin, margin_cost, expansions) in [
        (0.03f32, 3.0f32, 20_000usize),
        (0.03, 1.0, 20_000),
        (0.0, 0.0, 20_000),
        (0.05, 1.0, 20_000),
        (0.03, 3.0, 5_000),
    ] {
        let params = OracleParams {
            margin,
            margin_cost,
            expansions,
            ..OracleParams::default()
        };
        out.push((
            format!("oracle margin {margin} cost {margin_cost} expansions {expansions}"),
            Box::new(move |spec| Box::new(Oracle::new(spec, params.clone()).unwrap())),
        ));
    }
    out
}

struct Row {
    record: EpisodeRecord,
    seconds: f64,
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let what = args.first().map_or("all", String::as_str);
    let worlds: u64 = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(200);
    let experiment = ExperimentSpec::default();
    let spec = experiment.nav();
    let mut configs = Vec::new();
    if matches!(what, "oracle" | "all") {
        configs.extend(oracle_configs());
    }
    if matches!(what, "orca" | "all") {
        configs.extend(orca_configs());
    }
    if what == "orca-spread" {
        configs.extend(
            orca_configs()
                .into_iter()
                .filter(|(l, _)| l.contains("spread")),
        );
    }
    if matches!(what, "dwa" | "all") {
        configs.extend(dwa_configs());
    }
    let planned: Vec<(World, WorldPlan)> = (0..worlds)
        .into_par_iter()
        .filter_map(|i| {
            let seed = streams::world_seed(experiment.seed, WorldKind::Robustness, i);
            let world = World::generate(&spec, seed).ok()?;
            let plan = WorldPlan::new(&spec, &world).ok()?;
            Some((world, plan))
        })
        .collect();
    println!(
        "{} training worlds (Robustness seeds 0..{worlds}, seed {})\n",
        planned.len(),
        experiment.seed
    );
    if what == "effort" {
        effort(&planned, &spec);
        return;
    }
    println!(
        "| configuration | episodes | success % | collision-free % | contacts / ep | min clearance m | median error % | ms / episode |"
    );
    println!("| --- | --- | --- | --- | --- | --- | --- | --- |");
    for (label, make) in &configs {
        let rows: Vec<Row> = planned
            .par_iter()
            .map(|(world, plan)| {
                let mut controller = make(&spec);
                let clock = Instant::now();
                let record = run_episode_with(
                    plan,
                    &spec,
                    world,
                    controller.as_mut(),
                    &EpisodeOptions::default(),
                );
                Row {
                    record,
                    seconds: clock.elapsed().as_secs_f64(),
                }
            })
            .collect();
        let n = rows.len().max(1) as f64;
        let success = rows.iter().filter(|r| r.record.success).count() as f64 / n;
        let free = rows.iter().filter(|r| r.record.collision_free).count() as f64 / n;
        let contacts = rows.iter().map(|r| r.record.collisions as f64).sum::<f64>() / n;
        let clearance = rows
            .iter()
            .map(|r| f64::from(r.record.min_clearance))
            .sum::<f64>()
            / n;
        let mut errors: Vec<f64> = rows
            .iter()
            .filter_map(|r| r.record.path_error.map(f64::from))
            .collect();
        errors.sort_by(f64::total_cmp);
        let median = errors.get(errors.len() / 2).copied().unwrap_or(f64::NAN);
        let ms = rows.iter().map(|r| r.seconds).sum::<f64>() / n * 1e3;
        let avoidable: Vec<Option<bool>> = rows.iter().map(|r| r.record.stats.avoidable).collect();
        let extra = if avoidable.iter().any(Option::is_some) {
            let yes = avoidable.iter().filter(|a| **a == Some(true)).count();
            let no = avoidable.iter().filter(|a| **a == Some(false)).count();
            let free_avoidable = rows
                .iter()
                .filter(|r| r.record.stats.avoidable == Some(true) && r.record.collision_free)
                .count();
            format!(
                " (avoidable {yes}, proved unavoidable {no}, unknown {}; collision-free in avoidable {:.1}%; searches/ep {:.1})",
                avoidable.len() - yes - no,
                100.0 * free_avoidable as f64 / yes.max(1) as f64,
                rows.iter()
                    .map(|r| r.record.stats.decisions as f64)
                    .sum::<f64>()
                    / n
            )
        } else {
            String::new()
        };
        println!(
            "| {label}{extra} | {} | {:.1} | {:.1} | {contacts:.2} | {clearance:.3} | {:.1} | {ms:.1} |",
            rows.len(),
            100.0 * success,
            100.0 * free,
            100.0 * median
        );
    }
}

/// The oracle's search effort per episode on the first `worlds` training worlds:
/// `cargo run --release -p templar-nav --example baselines_sweep -- effort 100`.
#[allow(dead_code)]
fn effort(planned: &[(World, WorldPlan)], spec: &NavSpec) {
    let rows: Vec<(u64, u64, f64)> = planned
        .par_iter()
        .map(|(world, plan)| {
            let mut oracle = Oracle::new(spec, OracleParams::default()).unwrap();
            let clock = Instant::now();
            run_episode_with(plan, spec, world, &mut oracle, &EpisodeOptions::default());
            let (searches, expansions) = oracle.search_effort();
            (searches, expansions, clock.elapsed().as_secs_f64())
        })
        .collect();
    let mut by_cost = rows.clone();
    by_cost.sort_by_key(|r| std::cmp::Reverse(r.1));
    let total: u64 = rows.iter().map(|r| r.1).sum();
    println!(
        "expansions per episode: mean {:.0}, top 10 {:?}",
        total as f64 / rows.len().max(1) as f64,
        &by_cost[..by_cost.len().min(10)]
    );
}
