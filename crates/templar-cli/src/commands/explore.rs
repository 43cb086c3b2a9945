//! `templar explore`: random exploration of the training worlds, observations to a file.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use clap::Args;
use templar_nav::explore::{Observations, collect_observations};

use super::Env;
use super::contexts::experiment_spec;
use crate::cli::UsageError;
use crate::output::{Overwrite, StageBars, write_atomic};

/// Options of `templar explore`.
#[derive(Debug, Clone, Args)]
pub struct ExploreArgs {
    /// Where to write the observations: `.npy` (NumPy float32, shape (N, rays)) or `.bin`
    /// (raw little-endian f32 after a small header).
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
    /// The small pipeline of `reproduce --quick`.
    #[arg(long)]
    pub quick: bool,
    /// Replace an existing output file.
    #[arg(long)]
    pub force: bool,
}

/// The file bytes in the format its extension names.
pub fn encode(observations: &Observations, path: &Path) -> Result<Vec<u8>> {
    match path.extension().and_then(|e| e.to_str()) {
        Some("npy") => Ok(observations.to_npy_bytes()),
        Some("bin") => Ok(observations.to_bin_bytes()),
        _ => Err(UsageError(format!(
            "--out {}: the file name must end in .npy or .bin",
            path.display()
        ))
        .into()),
    }
}

/// Runs `templar explore`.
pub fn run(env: &Env, args: &ExploreArgs) -> Result<()> {
    let spec = experiment_spec(env, args.quick);
    // Checked before the work, so a typo does not cost a whole exploration.
    encode(
        &Observations {
            data: Vec::new(),
            dim: 1,
            worlds: 0,
        },
        &args.out,
    )?;
    if args.out.exists() && !args.force {
        anyhow::bail!(
            "{} exists already; not overwriting it (pass --force to replace it)",
            args.out.display()
        );
    }
    crate::output::prepare_parent(&args.out)?;
    let quiet = env.global.quiet;
    let bars = StageBars::new(quiet, "");
    let observations = collect_observations(&spec, &bars).context("exploration failed")?;
    bars.finish();
    let overwrite = if args.force {
        Overwrite::Allow
    } else {
        Overwrite::Refuse
    };
    write_atomic(&args.out, &encode(&observations, &args.out)?, overwrite)?;
    if env.global.json {
        let line = serde_json::json!({
            "observations": observations.rows(),
            "dim": observations.dim,
            "worlds": observations.worlds,
            "out": args.out,
        });
        println!("{line}");
    } else if !quiet {
        println!(
            "explored {} worlds x {} steps: {} observations of {} ranges -> {}",
            spec.explore.worlds,
            spec.explore.steps,
            observations.rows(),
            observations.dim,
            args.out.display()
        );
    }
    Ok(())
}
