//! One 32-ray scan in a 12-gon with 15 obstacle discs (target, issue 12: <= 1 us).
#![allow(missing_docs)] // criterion_group! generates undocumented public functions

use criterion::{BenchmarkId, Criterion, black_box, criterion_group, criterion_main};
use templar_nav::sensors::RangeSensor;
use templar_nav::spec::NavSpec;
use templar_nav::world::World;

fn bench_scan(c: &mut Criterion) {
    let mut spec = NavSpec::default();
    spec.world.sides_min = 12;
    spec.world.sides_max = 12;
    spec.world.obstacles_min = 15;
    spec.world.obstacles_max = 15;
    let world = World::generate(&spec, 2024).expect("a 12-gon world with 15 discs");
    let sensor = RangeSensor::new(&world, &spec);
    let mut out = vec![0.0; sensor.rays()];
    let mut group = c.benchmark_group("scan");
    group.bench_with_input(
        BenchmarkId::new("rays32_sides12_discs15", sensor.rays()),
        &world,
        |b, world| {
            b.iter(|| {
                sensor.scan(
                    black_box(world.start),
                    black_box(&world.obstacles),
                    &mut out,
                )
            })
        },
    );
    group.bench_with_input(
        BenchmarkId::new("parry_walls_rays32_sides12_discs15", sensor.rays()),
        &world,
        |b, world| {
            b.iter(|| {
                sensor.scan_parry(
                    black_box(world.start),
                    black_box(&world.obstacles),
                    &mut out,
                )
            })
        },
    );
    group.finish();
}

criterion_group!(benches, bench_scan);
criterion_main!(benches);
