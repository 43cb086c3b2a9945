//! Learns the grid's contexts on the default spec and prints how they match the ground-truth
//! classes: `cargo run --release -p templar-grid --example perception [seed [persistence
//! [merge]]]` (the optional values replace `seed`, `contexts.landmarks.persistence_fraction`,
//! `contexts.merge_distance`).

use std::process::ExitCode;

use templar_grid::perception::measure;
use templar_grid::spec::GridSpec;

fn main() -> ExitCode {
    let mut spec = GridSpec::default();
    let args: Vec<String> = std::env::args().skip(1).collect();
    let parsed = (|| -> Result<(), String> {
        let number = |i: usize| {
            args.get(i)
                .map(|a| a.parse::<f64>().map_err(|e| format!("{a:?}: {e}")))
        };
        if let Some(seed) = args.first() {
            spec.seed = seed.parse().map_err(|e| format!("seed {seed:?}: {e}"))?;
        }
        if let Some(p) = number(1) {
            spec.contexts.landmarks.persistence_fraction = p? as f32;
        }
        if let Some(m) = number(2) {
            spec.contexts.merge_distance = m? as f32;
        }
        Ok(())
    })();
    if let Err(e) = parsed {
        eprintln!("{e}");
        return ExitCode::FAILURE;
    }
    match measure(&spec) {
        Ok((perception, matched)) => {
            let s = &perception.stats;
            println!(
                "seed {}: {} observations, {} GNG units, {} raw landmarks (median spacing {:.2}), {} landmarks after D4, tau {:.3}",
                spec.seed,
                s.observations,
                s.nodes,
                s.raw_landmarks,
                s.prototype_spacing.unwrap_or(f32::NAN),
                s.landmarks,
                s.tau
            );
            println!(
                "held-out patches {} ({} unfamiliar)\n",
                matched.observations, matched.unfamiliar
            );
            print!("{}", matched.table());
            println!(
                "\nARI vs 7 classes: {:.3}   ARI vs 51 orbits: {:.3}   purity (classes): {:.3}",
                matched.ari_classes, matched.ari_orbits, matched.purity_classes
            );
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
