//! `templar eval`: agents side by side on fresh test worlds; writes the episodes, timings,
//! summary, Fig. 4, Fig. 5 and report.html into one folder.

use std::collections::BTreeMap;
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use anyhow::{Context, Result};
use clap::Args;
use templar::library::CapabilityLibrary;
use templar_nav::agents::registry::{self, RegistryError};
use templar_nav::episode::EpisodeOptions;
use templar_nav::eval::{self, AgentEntry, Evaluation, PipelineSummary, Summary, TestWorlds};
use templar_nav::experiment::ExperimentSpec;
use templar_nav::lifelong::{LifelongParams, LifelongTrainer};

use super::Env;
use super::contexts::experiment_spec;
use super::merge::{Shard, ShardManifest, write_manifest};
use super::view::ReportViewers;
use crate::cli::UsageError;
use crate::figures::bins_page::{self, Viewers};
use crate::figures::histogram::{BINS_PAGE, bin_members, draw_histogram};
use crate::figures::worlds::{Panel, draw_worlds};
use crate::figures::{png, svg::Svg};
use crate::output::{Overwrite, progress, write_atomic};
use crate::report;

/// Sample worlds in Fig. 4.
pub const FIG4_WORLDS: usize = 6;

/// Options of `templar eval`.
#[derive(Debug, Clone, Args)]
pub struct EvalArgs {
    /// The capability library the capability agents act from.
    #[arg(long, value_name = "FILE")]
    pub library: Option<PathBuf>,
    /// Comma-separated agents (`optimal` is the L* reference row).
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "optimal,dwa,potential-field,orca,replan"
    )]
    pub agents: Vec<String>,
    /// Test worlds, 1..=1000000 (default: the spec's `eval.worlds`).
    #[arg(long, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..=1_000_000))]
    pub worlds: Option<usize>,
    /// The output folder (created if missing).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// The small evaluation of `reproduce --quick`.
    #[arg(long)]
    pub quick: bool,
    /// The capability agents learn new contexts from persistently unfamiliar observations,
    /// their capabilities trained offline in training worlds (off by default).
    #[arg(long)]
    pub lifelong: bool,
    /// Evaluate only the K-th of N disjoint slices of the test worlds (each world keeps its
    /// seed and streams); combine the N folders with `templar merge`.
    #[arg(long, value_name = "K/N")]
    pub shard: Option<Shard>,
}

/// Writes a figure document as `<stem>.svg` and `<stem>.png` in `dir`.
pub fn write_document(dir: &Path, stem: &str, document: &str) -> Result<()> {
    write_atomic(
        &dir.join(format!("{stem}.svg")),
        document.as_bytes(),
        Overwrite::Allow,
    )?;
    let bytes = png::to_png(document, super::PNG_SCALE)?;
    write_atomic(&dir.join(format!("{stem}.png")), &bytes, Overwrite::Allow)
}

/// Writes an [`Svg`] figure as `<stem>.svg` and `<stem>.png` in `dir`.
pub fn write_svg(dir: &Path, stem: &str, figure: &Svg) -> Result<()> {
    write_document(dir, stem, &figure.finish())
}

/// The row Fig. 4 shows: the complex agent if evaluated, else a capability agent, else the
/// first controller.
fn fig4_entry(agents: &[AgentEntry]) -> Option<&AgentEntry> {
    ["complex", "capability"]
        .iter()
        .find_map(|name| agents.iter().find(|a| a.display_name == *name))
        .or_else(|| agents.iter().find(|a| !a.is_optimal()))
}

/// Fig. 4's panels: `entry`'s episodes (trajectory and obstacle traces) in the first
/// [`FIG4_WORLDS`] test worlds that generate, with their indices; the worlds from `worlds` (or
/// generated when not kept there).
fn fig4_panels<'a>(
    spec: &ExperimentSpec,
    entry: &'a AgentEntry,
    worlds: &TestWorlds,
) -> (&'a AgentEntry, Vec<(usize, Panel)>) {
    let options = EpisodeOptions {
        record_trajectory: true,
        record_obstacles: true,
        ..EpisodeOptions::default()
    };
    let mut panels = Vec::new();
    for index in 0..spec.eval.worlds {
        if panels.len() == FIG4_WORLDS {
            break;
        }
        let Ok((world, plan)) = worlds.planned(spec, index) else {
            continue;
        };
        if let Ok(Some(record)) = eval::episode_in(spec, entry, &world, &plan, &options) {
            panels.push((index, Panel { world, record }));
        }
    }
    (entry, panels)
}

/// Runs the evaluation with a progress bar.
pub fn run_evaluation(
    spec: &ExperimentSpec,
    agents: &[AgentEntry],
    quiet: bool,
) -> Result<Evaluation> {
    run_evaluation_of(spec, agents, 0..spec.eval.worlds, quiet)
}

/// [`run_evaluation`] on the test worlds `indices` only.
pub fn run_evaluation_of(
    spec: &ExperimentSpec,
    agents: &[AgentEntry],
    indices: Range<usize>,
    quiet: bool,
) -> Result<Evaluation> {
    let bar = progress(indices.len() as u64, "evaluate", quiet);
    let evaluation = eval::evaluate_worlds(spec, agents, indices, &|| bar.inc(1))
        .context("evaluation failed")?;
    bar.finish_and_clear();
    Ok(evaluation)
}

/// [`run_evaluation`] on shared test worlds (`reproduce`: the rows that need no library beside
/// the training, each library's rows once it is trained), its progress bar labelled `label`.
pub fn run_evaluation_in(
    spec: &ExperimentSpec,
    agents: &[AgentEntry],
    worlds: &TestWorlds,
    label: &str,
    quiet: bool,
) -> Result<Evaluation> {
    let bar = progress(worlds.len() as u64, label, quiet);
    let evaluation =
        eval::evaluate_in(spec, agents, worlds, &|| bar.inc(1)).context("evaluation failed")?;
    bar.finish_and_clear();
    Ok(evaluation)
}

/// The library an evaluation acted from, as summary.json records it.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LibraryRef {
    /// The file (absolute when it can be resolved).
    pub path: PathBuf,
    /// Its checksum ([`CapabilityLibrary::checksum`]).
    pub checksum: String,
}

/// summary.json: the summary, with the library it acted from when there was one.
#[derive(serde::Serialize)]
struct SummaryFile<'a> {
    #[serde(flatten)]
    summary: &'a Summary,
    #[serde(skip_serializing_if = "Option::is_none")]
    library: Option<&'a LibraryRef>,
}

/// Writes summary.json into `dir`.
pub fn write_summary(dir: &Path, summary: &Summary, library: Option<&LibraryRef>) -> Result<()> {
    let file = SummaryFile { summary, library };
    write_atomic(
        &dir.join("summary.json"),
        serde_json::to_string_pretty(&file)?.as_bytes(),
        Overwrite::Allow,
    )
}

/// What [`write_outputs`] records beyond the evaluation.
#[derive(Debug, Clone, Copy, Default)]
pub struct Extras<'a> {
    /// The library the evaluation acted from, for summary.json.
    pub library: Option<&'a LibraryRef>,
    /// Write the episode viewers the report links (`viewer/`).
    pub viewers: bool,
    /// The evaluation's test worlds, when it kept them: the figures and viewers replay their
    /// episodes there instead of generating the worlds again.
    pub worlds: Option<&'a TestWorlds>,
}

/// Writes episodes.jsonl, timings.json, summary.json, Fig. 4, Fig. 5 (its bins linked to
/// fig5-bins.html, the list of each bin's episodes) and report.html into
/// `dir`, and returns the summary; with `viewers`, also the episode viewers the report links
/// (`viewer/`, see [`ReportViewers`]).
pub fn write_outputs(
    dir: &Path,
    spec: &ExperimentSpec,
    agents: &[AgentEntry],
    evaluation: &Evaluation,
    pipeline: PipelineSummary,
    mut stage_seconds: BTreeMap<String, f64>,
    extras: Extras<'_>,
) -> Result<Summary> {
    let Extras {
        library,
        viewers,
        worlds,
    } = extras;
    let generated = TestWorlds::default();
    let worlds = worlds.unwrap_or(&generated);
    write_atomic(
        &dir.join("episodes.jsonl"),
        evaluation.episodes_jsonl().as_bytes(),
        Overwrite::Allow,
    )?;
    write_atomic(
        &dir.join("timings.json"),
        evaluation.timings_json().as_bytes(),
        Overwrite::Allow,
    )?;
    let clock = Instant::now();
    let fig4 = fig4_entry(agents).map(|entry| fig4_panels(spec, entry, worlds));
    let fig4_worlds: Vec<usize> = fig4
        .as_ref()
        .map(|(_, panels)| panels.iter().map(|(index, _)| *index).collect())
        .unwrap_or_default();
    let mut pages = viewers.then(|| ReportViewers::new(agents, evaluation, &fig4_worlds));
    let first_pages = pages.as_ref().map_or(0, ReportViewers::len);
    // The summary (its rows in parallel), then the figures, beside the viewer pages the
    // evaluation alone decides (Fig. 4's worlds, the worst episodes). Each figure is one core's
    // work (resvg renders a picture on one thread), and the pages keep the other core busy; the
    // figures are drawn one after the other, as each one's picture is tens of MB.
    let (summarised, written) = rayon::join(
        || -> Result<(Summary, f64)> {
            let summary = eval::summarise(spec, evaluation, pipeline, stage_seconds.clone());
            write_svg(
                dir,
                "fig5-histogram",
                &draw_histogram(&summary, &evaluation.episodes),
            )?;
            if let Some((entry, panels)) = fig4 {
                let panels: Vec<Panel> = panels.into_iter().map(|(_, panel)| panel).collect();
                let title = format!(
                    "Fig. 4: {} sample test worlds, {} agent (obstacle traces, trajectory, goal)",
                    panels.len(),
                    entry.display_name
                );
                write_document(dir, "fig4-worlds", &draw_worlds(&panels, &title))?;
            }
            Ok((summary, clock.elapsed().as_secs_f64()))
        },
        || {
            pages
                .as_ref()
                .map(|p| p.write(dir, spec, worlds, 0..first_pages))
                .transpose()
        },
    );
    let (summary, figures) = summarised?;
    stage_seconds.insert("figures".into(), figures);
    let bins = bin_members(&summary, &evaluation.episodes);
    let mut viewer_pages = Viewers::new();
    if let (Some(pages), Some(mut written)) = (pages.as_mut(), written?) {
        // The Fig. 5 bins' samples, once the bins are known.
        pages.add_bin_samples(&bins);
        written.extend(pages.write(dir, spec, worlds, first_pages..pages.len())?);
        viewer_pages = pages.viewers(&written);
        stage_seconds.insert("viewers".into(), clock.elapsed().as_secs_f64());
    }
    write_atomic(
        &dir.join(BINS_PAGE),
        bins_page::render(&bins, &viewer_pages).as_bytes(),
        Overwrite::Allow,
    )?;
    let summary = Summary {
        stage_seconds,
        ..summary
    };
    write_summary(dir, &summary, library)?;
    let html = report::render(&summary, dir)?;
    write_atomic(&dir.join("report.html"), html.as_bytes(), Overwrite::Allow)?;
    Ok(summary)
}

/// The rows for `names`, with `library` for the agents that need one.
pub fn entries(
    names: &[String],
    spec: &ExperimentSpec,
    library: Option<&Arc<CapabilityLibrary>>,
) -> Result<Vec<AgentEntry>> {
    let mut out = Vec::new();
    for name in names {
        let name = name.trim();
        if name == eval::OPTIMAL {
            out.push(AgentEntry::new(name, None));
            continue;
        }
        match registry::build(name, spec, library) {
            Ok(_) => out.push(AgentEntry::new(name, library.cloned())),
            Err(e @ (RegistryError::Unknown { .. } | RegistryError::NeedsLibrary { .. })) => {
                return Err(UsageError(e.to_string()).into());
            }
            Err(e) => return Err(anyhow::Error::from(e).context(format!("agent `{name}`"))),
        }
    }
    Ok(out)
}

/// The capability rows (`capability`, `capability-no-delta`) of `agents` learning new contexts
/// (`--lifelong`), each with its own trainer of the default lifelong budgets.
pub fn with_lifelong(agents: Vec<AgentEntry>, spec: &ExperimentSpec) -> Result<Vec<AgentEntry>> {
    agents
        .into_iter()
        .map(|entry| {
            // By display name: the ablation rows (capability agents too) keep their libraries.
            if !matches!(
                entry.display_name.as_str(),
                "capability" | "capability-no-delta"
            ) {
                return Ok(entry);
            }
            let trainer = LifelongTrainer::new(spec, LifelongParams::default())
                .context("lifelong learning")?;
            Ok(entry.with_lifelong(Arc::new(trainer)))
        })
        .collect()
}

/// Warns when the library was trained under another spec than this run's (a quick library in
/// a full evaluation, another agent radius), naming the fields; or when it records none.
fn warn_mismatch(env: &Env, path: &Path, trained: Option<&ExperimentSpec>, run: &ExperimentSpec) {
    let message = match trained {
        None => "records no training spec; cannot check it against this run's".to_owned(),
        Some(trained) => {
            let fields = crate::library_file::spec_mismatch(trained, run);
            if fields.is_empty() {
                return;
            }
            format!(
                "was trained under another spec than this run's: {} differ",
                fields.join(", ")
            )
        }
    };
    if !env.global.quiet {
        eprintln!("templar: warning: library {} {message}", path.display());
    }
}

/// Runs `templar eval`.
pub fn run(env: &Env, args: &EvalArgs) -> Result<()> {
    let mut spec = experiment_spec(env, args.quick);
    if let Some(worlds) = args.worlds {
        spec.eval.worlds = worlds;
    }
    let loaded = match &args.library {
        Some(path) => {
            let loaded = crate::library_file::load_checked(path)?;
            warn_mismatch(env, path, loaded.spec.as_ref(), &spec);
            Some(loaded.library)
        }
        None => None,
    };
    let library_ref = args
        .library
        .as_ref()
        .zip(loaded.as_ref())
        .map(|(path, l)| -> Result<LibraryRef> {
            Ok(LibraryRef {
                path: std::fs::canonicalize(path).unwrap_or_else(|_| path.clone()),
                checksum: l.checksum()?,
            })
        })
        .transpose()?;
    let library = loaded.map(Arc::new);
    let worlds = match args.shard {
        Some(shard) if shard.n > spec.eval.worlds => {
            return Err(UsageError(format!(
                "--shard {shard}: more shards than the {} test worlds",
                spec.eval.worlds
            ))
            .into());
        }
        Some(shard) => eval::shard_worlds(spec.eval.worlds, shard.k, shard.n),
        None => 0..spec.eval.worlds,
    };
    let mut agents = entries(&args.agents, &spec, library.as_ref())?;
    if args.lifelong {
        agents = with_lifelong(agents, &spec)?;
    }
    crate::output::prepare_dir(&args.out)?;
    let quiet = env.global.quiet || env.global.json;
    let evaluation = run_evaluation_of(&spec, &agents, worlds.clone(), quiet)?;
    let pipeline = PipelineSummary {
        landmarks: library.as_ref().map(|l| l.contexts.len()),
        capabilities: library.as_ref().map(|l| l.capabilities.len()),
        ..PipelineSummary::default()
    };
    let stages = BTreeMap::from([("evaluate".to_owned(), evaluation.seconds)]);
    let summary = write_outputs(
        &args.out,
        &spec,
        &agents,
        &evaluation,
        pipeline,
        stages,
        Extras {
            library: library_ref.as_ref(),
            ..Extras::default()
        },
    )?;
    if let Some(shard) = args.shard {
        let manifest = ShardManifest {
            shard,
            worlds: [worlds.start, worlds.end],
            agents: args.agents.iter().map(|a| a.trim().to_owned()).collect(),
            lifelong: args.lifelong,
            library: library_ref.clone(),
        };
        write_manifest(&args.out, &manifest)?;
    }
    if env.global.json {
        println!("{}", serde_json::to_string(&summary)?);
    } else if !env.global.quiet {
        print!("{}", summary.table());
        println!("wrote {}", args.out.display());
    }
    Ok(())
}
