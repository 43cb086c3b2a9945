//! Training throughput at 600 units on 32-D data (the paper's observation size).
//!
//! `adapt_600` times one epoch of `partial_fit` on a network already grown to 600 units (the
//! steady state of a long fit); `grow_to_600` times a whole fit from two units.
#![allow(missing_docs)] // criterion_group! generates an undocumented public function

use criterion::{BatchSize, BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use gng::{GngParams, Samples};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const DIM: usize = 32;

/// A mixture of 12 Gaussian blobs in [0, 1]^32, clipped, like normalised range scans.
fn mixture(n: usize, seed: u64) -> Vec<f32> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let centres: Vec<f32> = (0..12 * DIM)
        .map(|_| rng.random_range(0.1..0.9f32))
        .collect();
    let mut out = Vec::with_capacity(n * DIM);
    for _ in 0..n {
        let c = rng.random_range(0..12);
        for k in 0..DIM {
            let noise: f32 = (0..4).map(|_| rng.random_range(-0.1..0.1f32)).sum();
            out.push((centres[c * DIM + k] + noise).clamp(0.0, 1.0));
        }
    }
    out
}

fn bench_fit(c: &mut Criterion) {
    let n = 30_000;
    let data = mixture(n, 1);
    let samples = Samples::new(&data, DIM).unwrap();
    let grow = GngParams::new()
        .max_nodes(600)
        .max_epochs(3)
        .check()
        .unwrap();
    let grown = grow
        .fit(&samples, &mut ChaCha8Rng::seed_from_u64(2))
        .unwrap();
    assert_eq!(grown.len(), 600);
    let adapt = GngParams::new()
        .max_nodes(600)
        .max_epochs(1)
        .check()
        .unwrap();

    let mut group = c.benchmark_group("gng");
    group.sample_size(10);
    group.throughput(Throughput::Elements(n as u64));
    group.bench_function(BenchmarkId::new("adapt_600", format!("{n}x{DIM}")), |b| {
        b.iter_batched(
            || (grown.clone(), ChaCha8Rng::seed_from_u64(3)),
            |(mut model, mut rng)| {
                model.partial_fit(&adapt, &samples, &mut rng).unwrap();
                model
            },
            BatchSize::LargeInput,
        )
    });
    group.throughput(Throughput::Elements(3 * n as u64));
    group.bench_function(
        BenchmarkId::new("grow_to_600", format!("3x{n}x{DIM}")),
        |b| {
            b.iter(|| {
                grow.fit(&samples, &mut ChaCha8Rng::seed_from_u64(2))
                    .unwrap()
            })
        },
    );
    group.finish();
}

criterion_group!(benches, bench_fit);
criterion_main!(benches);
