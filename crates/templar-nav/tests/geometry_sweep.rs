//! The CI slice of the geometry property sweep: 2,000 seeded worlds across wide spec ranges
//! (the full 100,000 run is `bench/geometry_sweep.sh`). Zero failures (a panic fails the test
//! by itself: nothing catches it), and `L*` within the grid A* bound on every checked world.

mod sweep_support;

use sweep_support::{Totals, run};

/// Same seed as the full sweep: this slice is its first 2,000 worlds.
const SWEEP_SEED: u64 = 2012;
const WORLDS: u64 = 2_000;
/// Grid A* (the slow part) on every 20th world, where its grid is small enough.
const GRID_EVERY: u64 = 20;

#[test]
fn two_thousand_wide_range_worlds_plan_without_failure_and_within_the_grid_bound() {
    let mut totals = Totals::default();
    for index in 0..WORLDS {
        let outcome = run(SWEEP_SEED, index, index % GRID_EVERY == 0);
        totals.add(index, &outcome, f64::INFINITY);
    }
    assert!(totals.failures.is_empty(), "{:#?}", totals.failures);
    // The sweep exercises what it claims: many generated worlds, many raw ones planned, and
    // grid checks that agree on length (not only on "disconnected").
    assert!(totals.generated >= WORLDS as usize / 3, "{totals:?}");
    assert!(totals.raw_planned >= WORLDS as usize / 10, "{totals:?}");
    assert!(totals.grid_within >= 20, "{totals:?}");
    eprintln!("{totals:?}");
}
