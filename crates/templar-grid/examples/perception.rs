//! Learns the grid's contexts on the default spec and prints how they match the ground-truth
//! classes: `cargo run --release -p templar-grid --example perception [seed]`.

use std::process::ExitCode;

use templar_grid::perception::measure;
use templar_grid::spec::GridSpec;

fn main() -> ExitCode {
    let mut spec = GridSpec::default();
    if let Some(seed) = std::env::args().nth(1) {
        match seed.parse() {
            Ok(seed) => spec.seed = seed,
            Err(e) => {
                eprintln!("seed {seed:?}: {e}");
                return ExitCode::FAILURE;
            }
        }
    }
    match measure(&spec) {
        Ok((perception, matched)) => {
            let s = &perception.stats;
            println!(
                "seed {}: {} observations, {} GNG units, {} raw landmarks, {} landmarks after D4, tau {:.3}",
                spec.seed, s.observations, s.nodes, s.raw_landmarks, s.landmarks, s.tau
            );
            println!(
                "held-out patches {} ({} unfamiliar)\n",
                matched.observations, matched.unfamiliar
            );
            print!("{}", matched.table());
            println!(
                "\nARI vs 7 classes: {:.3}   ARI vs 51 orbits: {:.3}",
                matched.ari_classes, matched.ari_orbits
            );
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
