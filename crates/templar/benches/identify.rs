//! Context identification (eq. 2) and fine-state lookup: 9 landmarks x 8 symmetries x 32-D.

// criterion_group! generates an undocumented public function.
#![allow(missing_docs)]

use criterion::{BenchmarkId, Criterion, black_box, criterion_group, criterion_main};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use templar::context::{ContextSet, RawLandmark};
use templar::symmetry::{GroupElement, Permutation, SymmetryGroup};

const DIM: usize = 32;

fn square() -> SymmetryGroup {
    let turn = |m: usize| Permutation::new((0..m).map(|i| (i + m / 4) % m).collect()).unwrap();
    let flip = |m: usize| Permutation::new((0..m).map(|i| (m - i) % m).collect()).unwrap();
    SymmetryGroup::from_generators(
        vec![
            GroupElement::new("rot90", turn(DIM), turn(4), turn(4)),
            GroupElement::new("mirror", flip(DIM), flip(4), flip(4)),
        ],
        16,
    )
    .unwrap()
}

fn contexts(landmarks: usize, fine_units: usize, rng: &mut ChaCha8Rng) -> ContextSet {
    let raw = (0..landmarks)
        .map(|i| {
            let prototype: Vec<f32> = (0..DIM).map(|_| rng.random::<f32>()).collect();
            let fine = (0..fine_units)
                .map(|_| {
                    prototype
                        .iter()
                        .map(|x| x + 0.05 * rng.random::<f32>())
                        .collect()
                })
                .collect();
            RawLandmark {
                prototype,
                fine,
                units: vec![i],
                samples: 100 + i,
            }
        })
        .collect();
    ContextSet::build(raw, square(), 1e-3).unwrap()
}

fn bench(c: &mut Criterion) {
    let mut rng = ChaCha8Rng::seed_from_u64(2012);
    let observations: Vec<Vec<f32>> = (0..256)
        .map(|_| (0..DIM).map(|_| rng.random::<f32>()).collect())
        .collect();
    let mut group = c.benchmark_group("identify");
    for landmarks in [9usize, 64] {
        let set = contexts(landmarks, 60, &mut rng);
        group.bench_with_input(
            BenchmarkId::new("landmarks_x8_32d", landmarks),
            &set,
            |b, set| {
                let mut i = 0;
                b.iter(|| {
                    i = (i + 1) % observations.len();
                    black_box(set.identify(black_box(&observations[i])).unwrap())
                })
            },
        );
    }
    group.finish();

    let mut group = c.benchmark_group("fine_state");
    for fine_units in [16usize, 64] {
        let set = contexts(9, fine_units, &mut rng);
        let ids: Vec<_> = observations
            .iter()
            .map(|o| set.identify(o).unwrap())
            .collect();
        group.bench_with_input(BenchmarkId::new("units_32d", fine_units), &set, |b, set| {
            let mut i = 0;
            b.iter(|| {
                i = (i + 1) % observations.len();
                black_box(
                    set.fine_state(&ids[i], black_box(&observations[i]))
                        .unwrap(),
                )
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
