//! `templar reproduce`: the whole experiment of the paper with embedded defaults, every
//! artefact into one folder: explore -> GNG -> landmarks -> capabilities -> robustness ->
//! complex -> the ablation libraries -> evaluation of every agent -> figures -> report. The
//! rows that need no library are evaluated beside the learning, the learned rows after it.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use anyhow::{Context, Result};
use clap::Args;
use gng::GngModel;
use rayon::prelude::*;
use templar::library::CapabilityLibrary;
use templar::progress::Stage;
use templar::train::{instances, train_in_instances};
use templar_nav::agents::complex::{ComplexParams, PlaceModel};
use templar_nav::agents::registry::{self, RegistryError};
use templar_nav::eval::{
    AgentEntry, Evaluation, PipelineSummary, TestWorlds, sample_episode, summary::GngSummary,
};
use templar_nav::experiment::ExperimentSpec;
use templar_nav::explore::{Observations, collect_observations};
use templar_nav::perception::{Perception, contexts_from_model, learn_contexts_with};
use templar_nav::sim::RecordedWorld;
use templar_nav::streams::WorldKind;
use templar_nav::training::{Navigation, learn_contact};

use super::Env;
use super::contexts::{ContextsFile, KIND, SCHEMA_VERSION, experiment_spec};
use super::eval::{run_evaluation_in, write_outputs, write_svg};
use crate::figures::complex::{draw_complex, draw_plan};
use crate::figures::landmarks::draw_landmarks;
use crate::figures::policies::draw_policies;
use crate::output::{Overwrite, StageBars, stage_name, write_atomic};

/// Options of `templar reproduce`.
#[derive(Debug, Clone, Args)]
pub struct ReproduceArgs {
    /// The output folder (created if missing).
    #[arg(long, value_name = "DIR", default_value = "templar-reproduce")]
    pub out: PathBuf,
    /// The small pipeline (CI, smoke runs): see `ExperimentSpec::quick`.
    #[arg(long)]
    pub quick: bool,
    /// Replace an existing library in the folder.
    #[arg(long)]
    pub force: bool,
    /// Worker threads, 1..=1024; 0 or unset: one per core (rayon's default). Results do not
    /// depend on it.
    #[arg(long, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(0..=1024))]
    pub threads: Option<usize>,
    /// The capability agents learn new contexts during the evaluation (off by default).
    #[arg(long)]
    pub lifelong: bool,
    /// The domain: navigation (the paper's) or the grid.
    #[arg(long, value_enum, default_value_t = Domain::Nav)]
    pub domain: Domain,
}

/// The built-in domains of `templar reproduce`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Domain {
    /// Navigation among moving obstacles (the paper's experiment).
    Nav,
    /// Room-and-corridor grids with known contexts.
    Grid,
}

/// The ablation libraries: the same pipeline with one part of the spec changed.
pub const ABLATIONS: &[&str] = &["no-symmetry", "raw-nodes", "10-worlds"];

/// The spec of ablation `name`.
pub fn ablation_spec(spec: &ExperimentSpec, name: &str) -> ExperimentSpec {
    let mut s = spec.clone();
    match name {
        "no-symmetry" => s.contexts.symmetry = false,
        "raw-nodes" => s.contexts.raw_units = true,
        "10-worlds" => s.explore.worlds = 10,
        _ => {}
    }
    s
}

/// `spec` with its per-capability experience scaled by `reference / landmarks` when a run has
/// more landmarks than the reference (see [`learn`]).
pub fn equal_experience(
    spec: &ExperimentSpec,
    reference: Option<usize>,
    landmarks: usize,
) -> ExperimentSpec {
    let mut s = spec.clone();
    let Some(reference) = reference.filter(|&r| r > 0 && landmarks > r) else {
        return s;
    };
    let factor = reference as f64 / landmarks as f64;
    let scale = |n: usize, floor: usize| ((n as f64 * factor).round() as usize).max(floor);
    let episodes = scale(s.training.model_based.episodes as usize, 50);
    s.training.model_based = s.training.model_based.episodes(episodes as u64);
    s.training.robustness_rollouts = scale(s.training.robustness_rollouts, 20);
    s.training.joint_rollouts = scale(s.training.joint_rollouts, 20);
    s
}

/// The learned policies, the capability complex, and a sample plan of the `complex` agent on the
/// first test world (places coloured by planned direction, the executed trajectory).
fn write_library_figures(
    spec: &ExperimentSpec,
    library: &Arc<CapabilityLibrary>,
    dir: &Path,
) -> Result<()> {
    let title = format!("learned policies, seed {}", spec.seed);
    write_svg(dir, "policies", &draw_policies(library, &title))?;
    let title = format!("capability complex, seed {}", spec.seed);
    write_svg(dir, "complex", &draw_complex(library, &title))?;
    let entry = AgentEntry::new("complex", Some(Arc::clone(library)));
    if let Ok((world, Some(record))) = sample_episode(spec, &entry, 0) {
        let model = PlaceModel::build(library, spec, &world, &ComplexParams::from_spec(spec));
        let trajectory = record.trajectory.unwrap_or_default();
        let title = format!("complex agent's plan in test world 0 (seed {})", world.seed);
        write_svg(
            dir,
            "complex-plan",
            &draw_plan(&world, &model, &trajectory, &title),
        )?;
    }
    Ok(())
}

/// The main run's training and robustness worlds, generated once: the ablations draw the same
/// worlds (the same seed and world spec; `10-worlds` the first ten), so they take them from here
/// instead of generating them again.
struct Worlds {
    spec: ExperimentSpec,
    training: Vec<RecordedWorld>,
    robustness: Vec<RecordedWorld>,
}

impl Worlds {
    fn generate(spec: &ExperimentSpec) -> Result<Self> {
        let domain = Navigation::new(spec)?;
        let count = |kind, n| instances(&domain, kind, n).context("cannot generate the worlds");
        Ok(Self {
            spec: spec.clone(),
            training: count(WorldKind::Training, spec.explore.worlds)?,
            robustness: count(WorldKind::Robustness, spec.training.robustness_worlds)?,
        })
    }

    /// The training and robustness worlds `spec` trains in: these, when it draws from the same
    /// seed and world spec and no more of them; otherwise its own.
    fn for_spec(&self, spec: &ExperimentSpec) -> Result<(Vec<RecordedWorld>, Vec<RecordedWorld>)> {
        let (training, robustness) = (spec.explore.worlds, spec.training.robustness_worlds);
        let same = spec.seed == self.spec.seed && spec.nav() == self.spec.nav();
        if same && training <= self.training.len() && robustness <= self.robustness.len() {
            Ok((
                self.training[..training].to_vec(),
                self.robustness[..robustness].to_vec(),
            ))
        } else {
            let own = Self::generate(spec)?;
            Ok((own.training, own.robustness))
        }
    }
}

/// Stage times (seconds) by stage name.
type Stages = BTreeMap<String, f64>;

/// Whether the ablation `name` differs from the main run only in `contexts.*`: then exploration
/// and the GNG fit (which depend on `explore.*`, `gng.*`, the domain and the seed alone) are the
/// main run's, and are reused rather than recomputed.
pub fn reuses_network(name: &str) -> bool {
    matches!(name, "no-symmetry" | "raw-nodes")
}

/// Explores the training worlds at random.
fn explore(
    spec: &ExperimentSpec,
    prefix: &str,
    quiet: bool,
    stages: &mut Stages,
) -> Result<Observations> {
    let clock = Instant::now();
    let bars = StageBars::new(quiet, prefix);
    let observations = collect_observations(spec, &bars).context("exploration failed")?;
    bars.finish();
    stages.insert(format!("{prefix}explore"), clock.elapsed().as_secs_f64());
    Ok(observations)
}

/// The contexts of `observations`: from a GNG fitted to them, or from `network` (the main run's
/// GNG, fitted to the same observations).
fn perceive(
    spec: &ExperimentSpec,
    prefix: &str,
    quiet: bool,
    stages: &mut Stages,
    observations: &Observations,
    network: Option<&GngModel>,
) -> Result<Perception> {
    let bars = StageBars::new(quiet, prefix);
    let perception = match network {
        Some(model) => contexts_from_model(spec, observations, model.clone(), &bars),
        None => learn_contexts_with(spec, observations, &bars),
    }
    .context("perception failed")?;
    bars.finish();
    let t = perception.times;
    if network.is_some() {
        stages.insert(format!("{prefix}metrics"), t.metrics);
    } else {
        stages.insert(format!("{prefix}gng"), t.gng + t.metrics);
    }
    stages.insert(
        format!("{prefix}landmarks"),
        t.skeleton + t.landmarks + t.contexts,
    );
    Ok(perception)
}

/// Trains the capabilities of `perception`'s contexts.
///
/// With `reference` (the main library's landmark count), a run that finds more contexts (the
/// no-symmetry and raw-nodes ablations) gets the same total experience as the main run, spread
/// over its contexts: per-capability learning episodes and rollouts shrink by the ratio of
/// landmark counts (down to a floor). That keeps the ablation a comparison of representations at
/// equal experience, and keeps `reproduce` affordable (raw GNG nodes are hundreds of contexts).
fn train(
    spec: &ExperimentSpec,
    prefix: &str,
    quiet: bool,
    stages: &mut Stages,
    worlds: &Worlds,
    reference: Option<usize>,
    perception: &Perception,
) -> Result<CapabilityLibrary> {
    let bars = StageBars::new(quiet, prefix);
    let spec = &equal_experience(spec, reference, perception.contexts.len());
    let clock = Instant::now();
    let (training, robustness) = worlds.for_spec(spec)?;
    let generation = clock.elapsed().as_secs_f64();
    let domain = Navigation::new(spec)?;
    let trained = train_in_instances(&domain, &perception.contexts, training, robustness, &bars)
        .context("training failed")?;
    bars.finish();
    let mut t = trained.times;
    t.starts += generation;
    for (stage, seconds) in [
        (Stage::Starts, t.starts),
        (Stage::Learning, t.learning),
        (Stage::Robustness, t.robustness),
        (Stage::Joint, t.joint),
    ] {
        stages.insert(format!("{prefix}{}", stage_name(stage)), seconds);
    }
    Ok(trained.library)
}

/// The library of ablation `name`, its stage times under `{name}/`: exploring and fitting its
/// own GNG unless it reuses the main run's `observations` and `main`'s network.
fn learn_ablation(
    spec: &ExperimentSpec,
    name: &str,
    quiet: bool,
    worlds: &Worlds,
    observations: &Observations,
    main: &Perception,
) -> (Result<CapabilityLibrary>, Stages) {
    let mut stages = Stages::new();
    let prefix = format!("{name}/");
    let ablation = ablation_spec(spec, name);
    let reference = Some(main.contexts.len());
    let mut learn = || {
        let perception = if reuses_network(name) {
            perceive(
                &ablation,
                &prefix,
                quiet,
                &mut stages,
                observations,
                Some(&main.model),
            )?
        } else {
            let own = explore(&ablation, &prefix, quiet, &mut stages)?;
            perceive(&ablation, &prefix, quiet, &mut stages, &own, None)?
        };
        train(
            &ablation,
            &prefix,
            quiet,
            &mut stages,
            worlds,
            reference,
            &perception,
        )
    };
    let library = learn();
    (library, stages)
}

/// Adds `entry` if its controller can be built; an agent not in this build is reported and
/// left out rather than failing the whole run.
fn push_entry(spec: &ExperimentSpec, out: &mut Vec<AgentEntry>, entry: AgentEntry, quiet: bool) {
    if entry.is_optimal() {
        out.push(entry);
        return;
    }
    match registry::build(&entry.agent, spec, entry.library.as_ref()) {
        Ok(_) => out.push(entry),
        Err(e @ RegistryError::NotAvailable { .. }) | Err(e) => {
            if !quiet {
                eprintln!("templar: warning: leaving out {}: {e}", entry.display_name);
            }
        }
    }
}

/// The ablation an ablation row's display name (`capability-<name>`) names.
fn ablation_of(entry: &AgentEntry) -> &str {
    entry
        .display_name
        .strip_prefix("capability-")
        .unwrap_or(&entry.display_name)
}

/// A library's path and bytes, validated now and written at the end of the run.
fn checked(library: &CapabilityLibrary, path: &Path) -> Result<(PathBuf, Vec<u8>)> {
    library
        .validate()
        .map_err(|what| anyhow::anyhow!("cannot save {}: {what}", path.display()))?;
    Ok((path.to_path_buf(), library.to_bytes()?))
}

/// Runs `templar reproduce`.
pub fn run(env: &Env, args: &ReproduceArgs) -> Result<()> {
    let spec = experiment_spec(env, args.quick);
    crate::output::prepare_dir(&args.out)?;
    let library_path = args.out.join("library.json");
    if library_path.exists() && !args.force {
        anyhow::bail!(
            "{} exists already; not overwriting it (pass --force to replace it)",
            library_path.display()
        );
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.threads.unwrap_or(0))
        .build()
        .context("cannot start the worker threads")?;
    match args.domain {
        Domain::Nav => {
            // Written whole into a staging folder and swapped in at the end: a kill leaves
            // the old outputs or the new ones, never a mix.
            let staged = crate::output::StagedDir::begin(&args.out)?;
            pool.install(|| pipeline(env, args, &spec, staged.path()))?;
            staged.commit()
        }
        Domain::Grid => {
            pool.install(|| super::reproduce_grid::pipeline(env, &args.out, args.force))
        }
    }
}

/// The rows evaluated with one library: their entries (those that could be built) and their
/// evaluation (`None` when there is none).
struct Rows {
    entries: Vec<AgentEntry>,
    evaluation: Option<Evaluation>,
}

/// Builds and evaluates the rows of a library as soon as it is trained: the ablation's name
/// (`None` for the main library) and the library.
type EvaluateRows<'a> = dyn Fn(Option<&str>, &Arc<CapabilityLibrary>) -> Result<Rows> + Sync + 'a;

/// What the learning half of the pipeline hands the outputs: the main run's perception and
/// library, the rows of each library that trained (the main library's first), the result files
/// (written last) and the stage times.
struct Learned {
    perception: Perception,
    library: Arc<CapabilityLibrary>,
    rows: Vec<Rows>,
    pending: Vec<(PathBuf, Vec<u8>)>,
    stages: Stages,
}

/// Explores, perceives and trains the main library and the ablations, writing Fig. 1 and the
/// library figures into `dir`, and evaluates each library's rows with `evaluate` as soon as it
/// is trained.
fn learn_libraries(
    spec: &ExperimentSpec,
    quiet: bool,
    dir: &Path,
    evaluate: &EvaluateRows<'_>,
) -> Result<Learned> {
    let mut stages = Stages::new();
    let clock = Instant::now();
    let worlds = Worlds::generate(spec)?;
    stages.insert("worlds".into(), clock.elapsed().as_secs_f64());
    let observations = explore(spec, "", quiet, &mut stages)?;
    let perception = perceive(spec, "", quiet, &mut stages, &observations, None)?;
    let contexts_file = ContextsFile {
        schema_version: SCHEMA_VERSION,
        kind: KIND.to_owned(),
        spec: spec.clone(),
        stats: perception.stats.clone(),
        model: perception.model.clone(),
        contexts: perception.contexts.clone(),
    };
    // The result files (contexts and libraries) are written last, after every figure and the
    // summary (the order matters when the folder is written in place, see `StagedDir`).
    // `pending` holds them, checked, until then.
    let mut pending: Vec<(PathBuf, Vec<u8>)> =
        vec![(dir.join("contexts.json"), contexts_file.to_bytes()?)];

    // The main library and the ablations' train side by side: the ablations need only the main
    // run's contexts (their count, and the network two of them reuse), and each training is
    // deterministic on its own, so the results do not depend on the overlap. It fills the core
    // a single training leaves idle in its last pairs, its GNG fit and its figures. Each
    // library's rows are evaluated as soon as it is trained (each episode is deterministic on
    // its own too): the main library's while the ablations still train.
    let (main, ablations) = rayon::join(
        || -> Result<_> {
            let mut stages = Stages::new();
            let gallery = draw_landmarks(
                &perception.contexts,
                &format!("Fig. 1: landmark contexts, seed {}", spec.seed),
            );
            write_svg(dir, "fig1-landmarks", &gallery)?;
            let mut library = train(spec, "", quiet, &mut stages, &worlds, None, &perception)?;
            // The contact predicate, learned in the same worlds; the ablations' rows do not
            // use it.
            let clock = Instant::now();
            learn_contact(&spec.nav(), &worlds.training, &worlds.robustness).attach(&mut library);
            stages.insert("contact".into(), clock.elapsed().as_secs_f64());
            let checked = checked(&library, &dir.join("library.json"))?;
            let library = Arc::new(library);
            let (figures, rows) = rayon::join(
                || write_library_figures(spec, &library, dir),
                || evaluate(None, &library),
            );
            figures?;
            Ok((library, checked, stages, rows?))
        },
        || {
            ABLATIONS
                .par_iter()
                .map(|name| {
                    let (learned, stages) =
                        learn_ablation(spec, name, quiet, &worlds, &observations, &perception);
                    let learned = learned.map(Arc::new);
                    let rows = learned
                        .as_ref()
                        .ok()
                        .map(|library| evaluate(Some(name), library));
                    (learned, stages, rows)
                })
                .collect::<Vec<_>>()
        },
    );
    let (library, main_library, main_stages, main_rows) = main?;
    stages.extend(main_stages);
    pending.push(main_library);
    let mut rows = vec![main_rows];
    for (name, (learned, ablation_stages, ablation_rows)) in ABLATIONS.iter().zip(ablations) {
        stages.extend(ablation_stages);
        match learned {
            Ok(learned) => {
                pending.push(checked(
                    &learned,
                    &dir.join(format!("library-{name}.json")),
                )?);
                if let Some(ablation_rows) = ablation_rows {
                    rows.push(ablation_rows?);
                }
            }
            Err(e) if !quiet => eprintln!("templar: warning: ablation {name} failed: {e:#}"),
            Err(_) => {}
        }
    }
    // The recorded worlds (their obstacle walks and sensors) and the observations are
    // training's alone: dropped here, before the outputs are written.
    Ok(Learned {
        perception,
        library,
        rows,
        pending,
        stages,
    })
}

/// The nav pipeline, writing into `dir` (the staging folder of `args.out`).
fn pipeline(env: &Env, args: &ReproduceArgs, spec: &ExperimentSpec, dir: &Path) -> Result<()> {
    let quiet = env.global.quiet || env.global.json;
    let total = Instant::now();
    let mut names = spec.eval.agents.clone();
    if !names.iter().any(|n| n == "capability-no-delta") {
        names.push("capability-no-delta".into());
    }
    // Each agent's variant with the learned contact predicate, next to it.
    for inner in registry::WITH_CONTACT {
        let variant = format!("{inner}+contact");
        if let Some(at) = names.iter().position(|n| n == inner)
            && !names.contains(&variant)
        {
            names.insert(at + 1, variant);
        }
    }
    let needs_library = |name: &str| registry::NEEDS_LIBRARY.contains(&name);
    let mut baselines = Vec::new();
    for name in names.iter().filter(|n| !needs_library(n)) {
        push_entry(spec, &mut baselines, AgentEntry::new(name, None), quiet);
    }

    // The rows that need no library (the reference, the oracle* and the baselines) are most of
    // the evaluation's work and depend on nothing learned: they run on the test worlds beside
    // the whole learning, on the core its sequential parts (the GNG fit, each training's last
    // pairs) leave idle; each library's rows follow on the same worlds as soon as it is trained.
    // Each episode is deterministic on its own, so the overlap changes no result.
    let worlds = TestWorlds::new(0..spec.eval.worlds);
    let evaluate = |ablation: Option<&str>, library: &Arc<CapabilityLibrary>| -> Result<Rows> {
        let library = Some(Arc::clone(library));
        let mut entries = Vec::new();
        match ablation {
            None => {
                for name in names.iter().filter(|n| needs_library(n)) {
                    let entry = AgentEntry::new(name, library.clone());
                    push_entry(spec, &mut entries, entry, quiet);
                }
            }
            Some(name) => {
                let display = format!("capability-{name}");
                let entry = AgentEntry::renamed(&display, "capability", library);
                push_entry(spec, &mut entries, entry, quiet);
            }
        }
        if args.lifelong {
            entries = super::eval::with_lifelong(entries, spec)?;
        }
        let evaluation = (!entries.is_empty())
            .then(|| run_evaluation_in(spec, &entries, &worlds, "evaluate", quiet))
            .transpose()?;
        Ok(Rows {
            entries,
            evaluation,
        })
    };
    let (early, learned) = rayon::join(
        || -> Result<_> {
            (!baselines.is_empty())
                .then(|| run_evaluation_in(spec, &baselines, &worlds, "baselines", quiet))
                .transpose()
        },
        || learn_libraries(spec, quiet, dir, &evaluate),
    );
    let Learned {
        perception,
        library,
        rows,
        pending,
        mut stages,
    } = learned?;
    let early = early?;

    // The rows in the order of `names`, the ablations' last.
    let mut agents = Vec::new();
    for name in &names {
        let found = baselines
            .iter()
            .chain(&rows[0].entries)
            .find(|e| e.display_name == *name);
        agents.extend(found.cloned());
    }
    let mut parts = Vec::new();
    if let Some(early) = early {
        stages.insert("baselines/evaluate".into(), early.seconds);
        parts.push(early);
    }
    for (at, part) in rows.into_iter().enumerate() {
        if at > 0 {
            agents.extend(part.entries.iter().cloned());
        }
        if let Some(evaluation) = part.evaluation {
            // The main library's rows under `evaluate`, each ablation's under its own prefix.
            let stage = match part.entries.first() {
                Some(entry) if at > 0 => format!("{}/evaluate", ablation_of(entry)),
                _ => "evaluate".to_owned(),
            };
            stages.insert(stage, evaluation.seconds);
            parts.push(evaluation);
        }
    }
    let order = agents.iter().map(|a| a.display_name.clone()).collect();
    let evaluation = Evaluation::interleave(order, parts);
    let stats = &perception.stats;
    let pipeline = PipelineSummary {
        gng: Some(GngSummary {
            nodes: stats.nodes,
            edges: stats.edges,
            quantisation_error: f64::from(stats.quantisation_error),
        }),
        landmarks: Some(library.contexts.len()),
        capabilities: Some(library.capabilities.len()),
    };
    let library_ref = super::eval::LibraryRef {
        // Where it will be once the folder is swapped in.
        path: args.out.join("library.json"),
        checksum: library.checksum()?,
    };
    let mut summary = write_outputs(
        dir,
        spec,
        &agents,
        &evaluation,
        pipeline,
        stages,
        super::eval::Extras {
            library: Some(&library_ref),
            viewers: true,
            worlds: Some(&worlds),
        },
    )?;
    summary
        .stage_seconds
        .insert("total".into(), total.elapsed().as_secs_f64());
    super::eval::write_summary(dir, &summary, Some(&library_ref))?;
    for (path, bytes) in &pending {
        write_atomic(path, bytes, Overwrite::Allow)?;
    }
    if env.global.json {
        println!("{}", serde_json::to_string(&summary)?);
    } else if !env.global.quiet {
        print!("{}", summary.table());
        println!("stage times (s):");
        for (stage, seconds) in &summary.stage_seconds {
            println!("  {stage:<28} {seconds:8.2}");
        }
        println!("wrote {}", args.out.display());
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_ablations_that_change_contexts_alone_reuse_the_network() {
        let main = ExperimentSpec::default();
        for name in ABLATIONS {
            let ablation = ablation_spec(&main, name);
            let same_network = ablation.explore == main.explore
                && ablation.gng == main.gng
                && ablation.seed == main.seed
                && ablation.nav() == main.nav();
            assert_eq!(reuses_network(name), same_network, "{name}");
        }
    }

    #[test]
    fn ablations_with_more_contexts_get_the_same_total_experience() {
        let spec = ExperimentSpec::default();
        let episodes = spec.training.model_based.episodes;
        // Ten times the contexts: a tenth of the episodes and rollouts per capability.
        let scaled = equal_experience(&spec, Some(8), 80);
        assert_eq!(scaled.training.model_based.episodes, episodes / 10);
        assert_eq!(
            scaled.training.robustness_rollouts,
            spec.training.robustness_rollouts / 10
        );
        // Never below the floors, and nothing changes without more contexts.
        let floored = equal_experience(&spec, Some(1), 10_000);
        assert_eq!(floored.training.model_based.episodes, 50);
        assert_eq!(floored.training.robustness_rollouts, 20);
        assert_eq!(equal_experience(&spec, Some(8), 5), spec);
        assert_eq!(equal_experience(&spec, None, 500), spec);
    }
}
