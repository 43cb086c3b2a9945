//! Planner costs on generated worlds (paper defaults): one `L*` query (mesh build + query, and
//! query only), guidance (precomputation and one call), one `replan` step, one `replan` episode.
#![allow(missing_docs)] // criterion_group! generates undocumented public functions

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use glam::Vec2;
use std::hint::black_box;
use templar_nav::agents::replan::Replan;
use templar_nav::episode::{Controller, EpisodeOptions, Percept, Privileged, WorldPlan};
use templar_nav::planning::{Guidance, optimal_path, snapshot_mesh};
use templar_nav::spec::NavSpec;
use templar_nav::world::World;

const SEEDS: [u64; 3] = [1, 2, 3];

fn worlds(spec: &NavSpec) -> Vec<World> {
    SEEDS
        .iter()
        .map(|s| World::generate(spec, *s).expect("world generates"))
        .collect()
}

fn bench_planning(c: &mut Criterion) {
    let spec = NavSpec::default();
    let radius = spec.agent.radius;
    let worlds = worlds(&spec);
    let mut group = c.benchmark_group("planning");
    for world in &worlds {
        let id = |name: &str| BenchmarkId::new(name, world.seed);
        group.bench_function(id("optimal_path build+query"), |b| {
            b.iter(|| optimal_path(black_box(world), radius).unwrap())
        });
        // Query only: the same mesh optimal_path builds, built once outside the loop.
        let mesh = snapshot_mesh(world, radius).unwrap();
        group.bench_function(id("optimal_path query only"), |b| {
            b.iter(|| mesh.path(black_box(world.start), world.goal).unwrap())
        });
        group.bench_function(id("guidance new"), |b| {
            b.iter(|| Guidance::new(black_box(world), radius).unwrap())
        });
        let guidance = Guidance::new(world, radius).unwrap();
        // Query points: the start and points along L*, the positions an agent actually visits.
        let path = optimal_path(world, radius).unwrap().unwrap();
        let points: Vec<Vec2> = path
            .points
            .windows(2)
            .flat_map(|w| (0..8).map(move |k| w[0].lerp(w[1], k as f32 / 8.0)))
            .collect();
        group.bench_function(id("guidance at (per call)"), |b| {
            let mut i = 0;
            b.iter(|| {
                i = (i + 1) % points.len();
                guidance.at(black_box(points[i]))
            })
        });
        let mut replan = Replan::new(&spec.agent);
        replan.reset(world, 0);
        let velocities = vec![Vec2::ZERO; world.obstacles.len()];
        let privileged = Privileged {
            obstacles: &world.obstacles,
            velocities: &velocities,
        };
        let percept = Percept {
            step: 0,
            ranges: &[],
            position: world.start,
            goal: world.goal,
            guidance: Vec2::ZERO,
            static_distance: 0.0,
        };
        group.bench_function(id("replan step"), |b| {
            b.iter(|| replan.act(black_box(&percept), Some(&privileged)))
        });
    }
    group.finish();
    let mut group = c.benchmark_group("planning episode");
    group.sample_size(10);
    for world in &worlds {
        let plan = WorldPlan::new(&spec, world).unwrap();
        group.bench_function(BenchmarkId::new("replan episode", world.seed), |b| {
            b.iter(|| {
                let mut replan = Replan::new(&spec.agent);
                templar_nav::episode::run_episode_with(
                    &plan,
                    &spec,
                    world,
                    &mut replan,
                    &EpisodeOptions::default(),
                )
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench_planning);
criterion_main!(benches);
