//! `templar merge`: the folders of `templar eval --shard K/N` as one evaluation folder. Every
//! metric and interval is recomputed from the merged episodes by the code of an unsharded run,
//! so the merged episodes.jsonl and summary are the unsharded run's.

use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};
use std::str::FromStr;
use std::sync::Arc;

use anyhow::{Context, Result, bail};
use clap::Args;
use serde::{Deserialize, Serialize};
use templar::library::CapabilityLibrary;
use templar_nav::eval::{self, DecisionTiming, EpisodeResult, Evaluation, PipelineSummary};
use templar_nav::experiment::ExperimentSpec;

use super::Env;
use super::eval::{LibraryRef, entries, with_lifelong, write_outputs};
use crate::cli::UsageError;
use crate::output::{Overwrite, write_atomic};

/// The file in a shard folder that makes it one.
pub const MANIFEST: &str = "shard.json";

/// `K/N`: the K-th (1-based) of N slices of the test worlds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    /// Which slice, from 1.
    pub k: usize,
    /// How many slices.
    pub n: usize,
}

impl FromStr for Shard {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        let bad = || format!("`{s}` is not K/N with 1 <= K <= N (e.g. 2/8)");
        let (k, n) = s.split_once('/').ok_or_else(bad)?;
        let (k, n): (usize, usize) = (
            k.trim().parse().map_err(|_| bad())?,
            n.trim().parse().map_err(|_| bad())?,
        );
        if k == 0 || k > n {
            return Err(bad());
        }
        Ok(Self { k, n })
    }
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.k, self.n)
    }
}

/// `shard.json`: what a shard folder holds and what it must agree on with its siblings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShardManifest {
    /// Which slice.
    pub shard: Shard,
    /// Its test-world indices, `[start, end)`.
    pub worlds: [usize; 2],
    /// The rows, as given to `--agents`.
    pub agents: Vec<String>,
    /// Whether the capability rows learned new contexts (`--lifelong`).
    pub lifelong: bool,
    /// The library, if one was given.
    pub library: Option<LibraryRef>,
}

/// Options of `templar merge`.
#[derive(Debug, Clone, Args)]
pub struct MergeArgs {
    /// The shard folders (`templar eval --shard K/N --out DIR`), one per K, in any order.
    #[arg(required = true, value_name = "DIR")]
    pub dirs: Vec<PathBuf>,
    /// The merged folder (created if missing; not one of the shards).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// The library the shards used, if it moved since (checked against its recorded hash).
    #[arg(long, value_name = "FILE")]
    pub library: Option<PathBuf>,
}

/// One shard folder, read.
struct ShardDir {
    dir: PathBuf,
    manifest: ShardManifest,
    /// `summary.json`'s spec, as written (compared as JSON, not as parsed floats).
    spec: serde_json::Value,
    summary: eval::Summary,
    evaluation: Evaluation,
}

fn read_json<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    serde_json::from_str(&text).with_context(|| format!("{} is malformed", path.display()))
}

fn read_shard(dir: &Path) -> Result<ShardDir> {
    let manifest_path = dir.join(MANIFEST);
    if !manifest_path.is_file() {
        return Err(UsageError(format!(
            "{} is not a shard folder (no {MANIFEST}; write one with `templar eval --shard K/N`)",
            dir.display()
        ))
        .into());
    }
    let manifest: ShardManifest = read_json(&manifest_path)?;
    let raw: serde_json::Value = read_json(&dir.join("summary.json"))?;
    let summary: eval::Summary = serde_json::from_value(raw.clone())
        .with_context(|| format!("{}/summary.json is malformed", dir.display()))?;
    let episodes_path = dir.join("episodes.jsonl");
    let text = std::fs::read_to_string(&episodes_path)
        .with_context(|| format!("cannot read {}", episodes_path.display()))?;
    let episodes = text
        .lines()
        .enumerate()
        .map(|(i, line)| {
            serde_json::from_str::<EpisodeResult>(line)
                .with_context(|| format!("{} line {}", episodes_path.display(), i + 1))
        })
        .collect::<Result<Vec<_>>>()?;
    let [start, end] = manifest.worlds;
    if let Some(e) = episodes
        .iter()
        .find(|e| !(start..end).contains(&e.world_index))
    {
        bail!(
            "{}: test world {} is outside shard {}'s worlds {start}..{end}",
            episodes_path.display(),
            e.world_index,
            manifest.shard
        );
    }
    let timings_value: serde_json::Value = read_json(&dir.join("timings.json"))?;
    let timings: BTreeMap<String, DecisionTiming> =
        serde_json::from_value(timings_value["agents"].clone())
            .with_context(|| format!("{}/timings.json is malformed", dir.display()))?;
    let seconds = timings_value["evaluation_seconds"].as_f64().unwrap_or(0.0);
    let evaluation = Evaluation::from_parts(&summary, episodes, timings, seconds);
    Ok(ShardDir {
        dir: dir.to_owned(),
        spec: raw["spec"].clone(),
        manifest,
        summary,
        evaluation,
    })
}

/// Refuses shards that are not the N disjoint slices of one evaluation.
fn check_shards(shards: &[ShardDir]) -> Result<()> {
    let first = &shards[0];
    let n = first.manifest.shard.n;
    let refuse = |msg: String| -> Result<()> { Err(UsageError(msg).into()) };
    for s in &shards[1..] {
        let (a, b) = (first.dir.display(), s.dir.display());
        if s.summary.seed != first.summary.seed {
            return refuse(format!(
                "{a} and {b} are shards of different seeds ({} and {})",
                first.summary.seed, s.summary.seed
            ));
        }
        if s.spec != first.spec {
            return refuse(format!("{a} and {b} are shards of different specs"));
        }
        if s.manifest.shard.n != n {
            return refuse(format!(
                "{a} and {b} split the test worlds differently ({} and {})",
                first.manifest.shard, s.manifest.shard
            ));
        }
        if s.manifest.agents != first.manifest.agents
            || s.manifest.lifelong != first.manifest.lifelong
        {
            return refuse(format!("{a} and {b} evaluated different agents"));
        }
        let hash = |d: &ShardDir| d.manifest.library.as_ref().map(|l| l.checksum.clone());
        if hash(s) != hash(first) {
            return refuse(format!("{a} and {b} used different libraries"));
        }
    }
    let worlds = first.summary.spec.eval.worlds;
    let mut seen: BTreeMap<usize, &Path> = BTreeMap::new();
    for s in shards {
        let k = s.manifest.shard.k;
        if let Some(other) = seen.insert(k, &s.dir) {
            return refuse(format!(
                "shard {} is given twice ({} and {})",
                s.manifest.shard,
                other.display(),
                s.dir.display()
            ));
        }
        let expected = eval::shard_worlds(worlds, k, n);
        if s.manifest.worlds != [expected.start, expected.end] {
            bail!(
                "{}: shard {} should hold test worlds {}..{}, its manifest says {}..{}",
                s.dir.display(),
                s.manifest.shard,
                expected.start,
                expected.end,
                s.manifest.worlds[0],
                s.manifest.worlds[1]
            );
        }
    }
    let missing: Vec<String> = (1..=n)
        .filter(|k| !seen.contains_key(k))
        .map(|k| format!("{k}/{n}"))
        .collect();
    if !missing.is_empty() {
        return refuse(format!("missing shard(s) {}", missing.join(", ")));
    }
    Ok(())
}

/// The library the shards used: `--library` or the recorded path, checked by hash.
fn shard_library(
    recorded: Option<&LibraryRef>,
    given: Option<&Path>,
) -> Result<Option<Arc<CapabilityLibrary>>> {
    let Some(recorded) = recorded else {
        return Ok(None);
    };
    let path = given.unwrap_or(&recorded.path);
    let library = CapabilityLibrary::load(path).with_context(|| {
        format!(
            "cannot load the shards' library {}; pass --library",
            path.display()
        )
    })?;
    let checksum = library.checksum()?;
    if checksum != recorded.checksum {
        return Err(UsageError(format!(
            "{} is not the library the shards used (checksum {} against {})",
            path.display(),
            checksum,
            recorded.checksum
        ))
        .into());
    }
    Ok(Some(Arc::new(library)))
}

/// Runs `templar merge`.
pub fn run(env: &Env, args: &MergeArgs) -> Result<()> {
    let out = std::path::absolute(&args.out).unwrap_or_else(|_| args.out.clone());
    for dir in &args.dirs {
        if std::path::absolute(dir).is_ok_and(|d| d == out) {
            return Err(UsageError(format!(
                "--out {} is one of the shards; merge into a new folder",
                args.out.display()
            ))
            .into());
        }
    }
    let mut shards = args
        .dirs
        .iter()
        .map(|d| read_shard(d))
        .collect::<Result<Vec<_>>>()?;
    check_shards(&shards)?;
    shards.sort_by_key(|s| s.manifest.shard.k);
    let first = &shards[0];
    let spec: ExperimentSpec = first.summary.spec.clone();
    let manifest = first.manifest.clone();
    let library = shard_library(manifest.library.as_ref(), args.library.as_deref())?;
    let pipeline = PipelineSummary {
        gng: first.summary.gng,
        landmarks: first.summary.landmarks,
        capabilities: first.summary.capabilities,
    };
    let mut agents = entries(&manifest.agents, &spec, library.as_ref())?;
    if manifest.lifelong {
        agents = with_lifelong(agents, &spec)?;
    }
    let order = first.evaluation.agents.clone();
    let evaluation = Evaluation::concat(order, shards.into_iter().map(|s| s.evaluation).collect());
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create {}", args.out.display()))?;
    let stages = BTreeMap::from([("evaluate".to_owned(), evaluation.seconds)]);
    let summary = write_outputs(
        &args.out,
        &spec,
        &agents,
        &evaluation,
        pipeline,
        stages,
        super::eval::Extras {
            library: manifest.library.as_ref(),
            ..super::eval::Extras::default()
        },
    )?;
    if env.global.json {
        println!("{}", serde_json::to_string(&summary)?);
    } else if !env.global.quiet {
        print!("{}", summary.table());
        println!(
            "merged {} shards into {}",
            manifest.shard.n,
            args.out.display()
        );
    }
    Ok(())
}

/// Writes `shard.json` into a shard's folder.
pub fn write_manifest(dir: &Path, manifest: &ShardManifest) -> Result<()> {
    write_atomic(
        &dir.join(MANIFEST),
        serde_json::to_string_pretty(manifest)?.as_bytes(),
        Overwrite::Allow,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shard_parses_k_of_n_and_refuses_the_rest() {
        assert_eq!("2/8".parse::<Shard>(), Ok(Shard { k: 2, n: 8 }));
        for bad in ["0/3", "4/3", "3", "a/3", "1/0", "-1/2"] {
            assert!(bad.parse::<Shard>().is_err(), "{bad}");
        }
    }
}
