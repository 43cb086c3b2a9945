//! The online costs of the capability model: picking the highest simplex among applicable
//! capabilities, and backward planning over an abstract graph.

// criterion_group! generates undocumented public functions.
#![allow(missing_docs)]

use criterion::{BenchmarkId, Criterion, black_box, criterion_group, criterion_main};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use templar::complex::SimplicialComplex;
use templar::complex::planner::{AbstractGraph, Edge, plan};

/// 9 contexts x 4 predicates; within each context, adjacent predicates form edges.
fn navigation_like_complex() -> SimplicialComplex {
    let mut c = SimplicialComplex::default();
    for context in 0..9 {
        let base = context * 4;
        for p in 0..4 {
            c.insert(&[base + p, base + (p + 1) % 4]).unwrap();
        }
    }
    c
}

fn bench_highest_in(c: &mut Criterion) {
    let complex = navigation_like_complex();
    let applicable = [20, 21, 22, 23];
    c.bench_function("highest_in/36_capabilities", |b| {
        b.iter(|| {
            complex
                .highest_in(black_box(&applicable))
                .map(<[usize]>::len)
        })
    });
}

fn bench_plan(c: &mut Criterion) {
    let mut group = c.benchmark_group("plan");
    for nodes in [50usize, 500] {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let edges: Vec<Edge> = (0..nodes * 6)
            .map(|i| Edge {
                from: rng.random_range(0..nodes),
                to: rng.random_range(0..nodes),
                length: rng.random_range(0.5..2.0),
                success: rng.random_range(0.5..1.0),
                label: i,
            })
            .collect();
        let graph = AbstractGraph::new(nodes, edges).unwrap();
        group.bench_with_input(BenchmarkId::from_parameter(nodes), &graph, |b, g| {
            b.iter(|| plan(g, 1.0, black_box(&[0])).unwrap().cost_to_go[nodes - 1])
        });
    }
    group.finish();
}

criterion_group!(benches, bench_highest_in, bench_plan);
criterion_main!(benches);
