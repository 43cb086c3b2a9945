//! `templar contexts`: exploration + perception (GNG, skeleton, landmarks, symmetry reduction,
//! tau), written as a versioned contexts file with the landmark gallery next to it.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::Args;
use gng::GngModel;
use serde::{Deserialize, Serialize};
use templar::context::ContextSet;
use templar_nav::experiment::ExperimentSpec;
use templar_nav::explore::collect_observations;
use templar_nav::perception::{PerceptionStats, learn_contexts_with};

use super::{Env, write_figure};
use crate::figures::landmarks::draw_landmarks;
use crate::output::{Overwrite, StageBars, prepare_parent, write_atomic};

/// The `kind` of a contexts file.
pub const KIND: &str = "contexts";
/// The schema version this build writes and reads: 2 added the `checksum` field (version 1
/// files are refused as such).
pub const SCHEMA_VERSION: u32 = 2;

/// Options of `templar contexts`.
#[derive(Debug, Clone, Args)]
pub struct ContextsArgs {
    /// Where to write the contexts file (JSON); `landmarks.svg` and `landmarks.png` go next to
    /// it.
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
    /// The small pipeline of `reproduce --quick`.
    #[arg(long)]
    pub quick: bool,
    /// Replace an existing contexts file.
    #[arg(long)]
    pub force: bool,
}

/// The contexts file: everything needed to identify contexts again, and how it was made.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContextsFile {
    /// [`SCHEMA_VERSION`].
    pub schema_version: u32,
    /// Always [`KIND`].
    pub kind: String,
    /// The spec that produced it.
    pub spec: ExperimentSpec,
    /// What the pipeline measured.
    pub stats: PerceptionStats,
    /// The fitted network.
    pub model: GngModel,
    /// The landmark contexts.
    pub contexts: ContextSet,
}

/// The experiment spec of a pipeline command: the config's, with `--seed` as master seed
/// when given (the global flag wins over the file's `seed`), made small by `--quick`.
pub fn experiment_spec(env: &Env, quick: bool) -> ExperimentSpec {
    let mut spec = env.spec.experiment().clone();
    spec.seed = env.global.seed.unwrap_or(spec.seed);
    if quick { spec.quick() } else { spec }
}

/// The text summary `contexts` and `show` print, identical for the same file.
pub fn summary(file: &ContextsFile) -> String {
    let s = &file.stats;
    let mut out = String::new();
    let _ = writeln!(
        out,
        "contexts (seed {}): {} observations from {} worlds x {} steps",
        file.spec.seed, s.observations, file.spec.explore.worlds, file.spec.explore.steps
    );
    let _ = writeln!(
        out,
        "gng: {} nodes, {} edges, QE {:.4}, TE {:.4}; skeleton {} edges, {} components",
        s.nodes, s.edges, s.quantisation_error, s.topographic_error, s.skeleton_edges, s.components
    );
    let symmetry = if file.spec.contexts.raw_units {
        "raw units"
    } else if file.spec.contexts.symmetry {
        "square symmetry"
    } else {
        "no symmetry"
    };
    let _ = writeln!(
        out,
        "landmarks: {} before symmetry, {} after ({symmetry}, merge distance {}, prototype spacing {})",
        s.raw_landmarks,
        s.landmarks,
        file.spec.contexts.merge_distance,
        s.prototype_spacing
            .map_or_else(|| "-".to_owned(), |d| format!("{d:.3}"))
    );
    let _ = writeln!(
        out,
        "tau {:.4} ({}th percentile), {:.1}% of training observations familiar",
        s.tau,
        100.0 * file.spec.contexts.tau_percentile,
        100.0 * s.familiar_fraction
    );
    if let Ok(checksum) = file.checksum() {
        let _ = writeln!(out, "checksum {checksum}");
    }
    let group = file.contexts.group();
    let name = |g: usize| group.name(g).unwrap_or("?").to_owned();
    for (i, l) in file.contexts.landmarks().iter().enumerate() {
        let operators: Vec<String> = l.members.iter().map(|m| name(m.operator)).collect();
        let stabiliser: Vec<String> = l.stabiliser.iter().map(|&g| name(g)).collect();
        let _ = writeln!(
            out,
            "  landmark {i}: {} units, {} observations, operators [{}], stabiliser [{}]",
            l.fine.len(),
            l.samples,
            operators.join(", "),
            stabiliser.join(", ")
        );
    }
    out
}

/// Prints the file's summary (text, or the stats as JSON with `--json`).
pub fn print(env: &Env, file: &ContextsFile) -> Result<()> {
    if env.global.json {
        println!("{}", serde_json::to_string(&file.stats)?);
    } else if !env.global.quiet {
        print!("{}", summary(file));
    }
    Ok(())
}

impl ContextsFile {
    /// The checksum of the canonical payload (the file as compact JSON, without `checksum`).
    pub fn checksum(&self) -> Result<String> {
        Ok(templar::library::checksum(&serde_json::to_vec(self)?))
    }

    /// The file's bytes: compact JSON with `checksum` added.
    pub fn to_bytes(&self) -> Result<Vec<u8>> {
        let mut value = serde_json::to_value(self)?;
        if let serde_json::Value::Object(map) = &mut value {
            map.insert("checksum".to_owned(), self.checksum()?.into());
        }
        Ok(serde_json::to_vec(&value)?)
    }
}

/// Checks a parsed contexts file: header (kind and schema version, as `show` does), fields,
/// the context set's own consistency, then the checksum.
pub fn from_json(mut value: serde_json::Value, path: &Path) -> Result<ContextsFile> {
    let (kind, _) = super::show::header(&value, path)?;
    if kind != KIND {
        bail!("{}: a {kind} file, not a contexts file", path.display());
    }
    let stored = value
        .as_object_mut()
        .and_then(|map| map.remove("checksum"))
        .and_then(|c| c.as_str().map(str::to_owned));
    let file: ContextsFile = serde_json::from_value(value)
        .with_context(|| format!("{}: not a valid contexts file", path.display()))?;
    let actual = file.checksum()?;
    if stored.as_deref() != Some(actual.as_str()) {
        bail!(
            "{}: checksum mismatch: the file says {}, its content hashes to {actual} (damaged or edited; rerun templar contexts)",
            path.display(),
            stored.as_deref().unwrap_or("none")
        );
    }
    Ok(file)
}

/// Parses and checks contexts file bytes ([`from_json`]); `path` names the file in errors.
pub fn from_bytes(bytes: &[u8], path: &Path) -> Result<ContextsFile> {
    let value: serde_json::Value =
        serde_json::from_slice(bytes).with_context(|| format!("{}: not JSON", path.display()))?;
    from_json(value, path)
}

/// Reads and checks a contexts file.
pub fn load(path: &Path) -> Result<ContextsFile> {
    let bytes = std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
    from_bytes(&bytes, path)
}

/// Runs `templar contexts`.
pub fn run(env: &Env, args: &ContextsArgs) -> Result<()> {
    let spec = experiment_spec(env, args.quick);
    let overwrite = if args.force {
        Overwrite::Allow
    } else {
        Overwrite::Refuse
    };
    if overwrite == Overwrite::Refuse && args.out.exists() {
        // Fail before the work rather than after it.
        write_atomic(&args.out, b"", overwrite)?;
    }
    prepare_parent(&args.out)?;
    let quiet = env.global.quiet;
    let clock = Instant::now();
    let bars = StageBars::new(quiet, "");
    let observations = collect_observations(&spec, &bars).context("exploration failed")?;
    bars.finish();
    let explore_seconds = clock.elapsed().as_secs_f64();
    let perception =
        learn_contexts_with(&spec, &observations, &bars).context("perception failed")?;
    bars.finish();
    let file = ContextsFile {
        schema_version: SCHEMA_VERSION,
        kind: KIND.to_owned(),
        spec,
        stats: perception.stats,
        model: perception.model,
        contexts: perception.contexts,
    };
    // The gallery first: a kill between the two writes leaves the old contexts file with new
    // figures, never a new file next to figures of the old one.
    let figure = draw_landmarks(
        &file.contexts,
        &format!("Landmark contexts, seed {}", file.spec.seed),
    );
    let svg = args.out.with_file_name("landmarks.svg");
    let png = args.out.with_file_name("landmarks.png");
    write_figure(&figure, Some(&svg), Some(&png))?;
    write_atomic(&args.out, &file.to_bytes()?, overwrite)?;
    print(env, &file)?;
    if !quiet && !env.global.json {
        let t = perception.times;
        eprintln!(
            "time: explore {explore_seconds:.2} s, gng {:.2} s, metrics {:.2} s, skeleton {:.2} s, landmarks {:.2} s, contexts {:.2} s",
            t.gng, t.metrics, t.skeleton, t.landmarks, t.contexts
        );
    }
    Ok(())
}
