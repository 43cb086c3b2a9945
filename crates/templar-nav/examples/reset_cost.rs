//! What a fresh world costs an environment's reset (`reset(seed=k)`): the world and its plan
//! (`L*` and the guidance) over seeds `0..N`, one thread, two ways: `World::generate` then
//! `WorldPlan::new` (which plans `L*` again after the generator's connectivity check did), and
//! `World::generate_planned` then `WorldPlan::with_optimal` (`L*` planned once). Checks the
//! two give the same worlds and plans.
//!
//!     cargo run --release -p templar-nav --example reset_cost -- 200

use std::time::Instant;

use templar_nav::episode::WorldPlan;
use templar_nav::scene::World;
use templar_nav::spec::NavSpec;

fn main() {
    let n: u64 = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(200);
    let spec = NavSpec::default();
    let (mut twice, mut once) = (0.0, 0.0);
    for seed in 0..n {
        let clock = Instant::now();
        let old = World::generate(&spec, seed).map(|w| {
            let plan = WorldPlan::new(&spec, &w).map(|p| p.optimal);
            (w, plan)
        });
        twice += clock.elapsed().as_secs_f64();
        let clock = Instant::now();
        let new = World::generate_planned(&spec, seed).map(|(w, optimal)| {
            let plan = WorldPlan::with_optimal(&spec, &w, Some(optimal)).map(|p| p.optimal);
            (w, plan)
        });
        once += clock.elapsed().as_secs_f64();
        match (old, new) {
            (Ok((w0, Ok(p0))), Ok((w1, Ok(p1)))) if w0 == w1 && p0 == p1 => {}
            (Err(_), Err(_)) => {}
            _ => panic!("world {seed}: the two ways differ"),
        }
    }
    let ms = |s: f64| 1e3 * s / n as f64;
    println!(
        "{n} worlds, per world and plan: generate + WorldPlan::new {:.3} ms, generate_planned + with_optimal {:.3} ms ({:.2}x); identical",
        ms(twice),
        ms(once),
        twice / once
    );
}
