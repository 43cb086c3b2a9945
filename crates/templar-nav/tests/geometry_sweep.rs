//! The CI slice of the geometry property sweep: the first 2,000 worlds of the full sweep
//! (`bench/geometry_sweep.sh`, 100,000 worlds). Every world's raw geometry (obstacles
//! overlapping each other and the walls) is planned; generation, guidance and the grid A*
//! cross-check, which cost tens of milliseconds a world at 30 sides, run on every 10th world
//! (200), to keep the test to seconds. Zero failures (a panic fails the test by itself:
//! nothing catches it), and `L*` within the grid A* bound on every checked world.

mod sweep_support;

use sweep_support::{Checks, Totals, run};

/// Same seed as the full sweep.
const SWEEP_SEED: u64 = 2012;
const WORLDS: u64 = 2_000;
/// Generation and the grid A* check on every 10th world.
const FULL_EVERY: u64 = 10;

#[test]
fn two_thousand_wide_range_worlds_plan_without_failure_and_within_the_grid_bound() {
    let mut totals = Totals::default();
    for index in 0..WORLDS {
        let checks = if index % FULL_EVERY == 0 {
            Checks::Grid
        } else {
            Checks::Raw
        };
        let outcome = run(SWEEP_SEED, index, checks);
        totals.add(index, &outcome, f64::INFINITY);
    }
    assert!(totals.failures.is_empty(), "{:#?}", totals.failures);
    // The sweep exercises what it claims: many generated worlds, many raw ones planned, and
    // grid checks that agree on length (not only on "disconnected").
    let full = (WORLDS / FULL_EVERY) as usize;
    assert!(totals.generated >= full * 3 / 4, "{totals:?}");
    assert!(totals.raw_planned >= WORLDS as usize / 10, "{totals:?}");
    assert!(totals.grid_within >= full / 4, "{totals:?}");
    eprintln!("{totals:?}");
}
