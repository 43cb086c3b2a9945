//! The perception pipeline on patches and its match with the ground truth, on a small spec.

use templar_grid::explore::collect_observations;
use templar_grid::patch::DIM;
use templar_grid::perception::{learn_contexts, match_truth};
use templar_grid::spec::GridSpec;
use templar_grid::streams::Population;
use templar_grid::truth::{self, Class};

#[test]
fn landmarks_beat_chance_on_held_out_worlds_and_the_table_counts_every_patch() {
    let mut spec = GridSpec {
        seed: 2,
        ..GridSpec::default()
    };
    spec.explore.steps = 200;
    let training = collect_observations(&spec, Population::Training, 15).unwrap();
    let perception = learn_contexts(&spec, &training).unwrap();
    assert!(perception.stats.landmarks >= 2, "{:?}", perception.stats);
    assert!(perception.stats.landmarks <= perception.stats.raw_landmarks);
    let held_out = collect_observations(&spec, Population::Test, 5).unwrap();
    let matched = match_truth(&perception, &held_out).unwrap();
    assert_eq!(matched.observations, held_out.len() / DIM);
    // Row sums are the class frequencies, counted here independently of the table.
    let mut frequencies = [0usize; 7];
    for o in held_out.chunks_exact(DIM) {
        frequencies[Class::of(truth::code(o)).index()] += 1;
    }
    assert_eq!(matched.classes.row_sums(), frequencies);
    // Landmarks carry information about the classes: well above chance (ARI ~ 0).
    assert!(matched.ari_classes > 0.1, "{}", matched.ari_classes);
    assert!(matched.ari_orbits > 0.1, "{}", matched.ari_orbits);
    assert!(matched.table().contains("| corridor |"));
}
