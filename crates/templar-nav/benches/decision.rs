//! Decision time with and without the viewer's trace (issue 15): one episode of the
//! capability and complex agents (a synthetic library, an open room), with `record_trace` off
//! (what `eval` runs) and on (what `templar view` runs), side by side in one run so that the
//! machine's load falls on both alike.
#![allow(missing_docs)] // criterion_group! generates undocumented public functions

#[allow(dead_code)] // the bench takes the library and the room
#[path = "../tests/agents_support/mod.rs"]
mod agents_support;

use std::hint::black_box;
use std::sync::Arc;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use glam::Vec2;
use templar_nav::agents::capability::{CapabilityAgent, CapabilityParams};
use templar_nav::agents::complex::{ComplexAgent, ComplexParams};
use templar_nav::episode::{Controller, EpisodeOptions, run_episode};
use templar_nav::experiment::ExperimentSpec;

fn bench_decision(c: &mut Criterion) {
    let spec = ExperimentSpec::default();
    let nav = spec.nav();
    let library = Arc::new(agents_support::library(spec.sensors.rays, true));
    let world = agents_support::open_room(8.0, Vec2::new(1.0, 1.0), Vec2::new(7.0, 7.0));
    let agents: Vec<(&str, Box<dyn Controller + Send>)> = vec![
        (
            "capability",
            Box::new(
                CapabilityAgent::new(library.clone(), &spec, CapabilityParams::default()).unwrap(),
            ),
        ),
        (
            "complex",
            Box::new(ComplexAgent::new(library, &spec, ComplexParams::from_spec(&spec)).unwrap()),
        ),
    ];
    let mut group = c.benchmark_group("decision");
    for (name, mut agent) in agents {
        for trace in [false, true] {
            let options = EpisodeOptions {
                record_trace: trace,
                ..EpisodeOptions::default()
            };
            let steps = run_episode(&nav, &world, agent.as_mut(), &options)
                .unwrap()
                .steps;
            let id = BenchmarkId::new(
                format!("{name} episode ({steps} steps)"),
                if trace { "trace on" } else { "trace off" },
            );
            group.bench_function(id, |b| {
                b.iter(|| run_episode(&nav, black_box(&world), agent.as_mut(), &options).unwrap())
            });
        }
    }
    group.finish();
}

criterion_group!(benches, bench_decision);
criterion_main!(benches);
