//! `templar train`: contexts (from a file or the perception stage), then capabilities, their
//! robustness and the complex, saved as a capability library; and `templar show library.json`,
//! the library as a table.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context as _, Result};
use clap::Args;
use templar::context::ContextSet;
use templar::library::CapabilityLibrary;
use templar::robustness::Z_95;
use templar_nav::contact::{Assessment, ContactPredictor};
use templar_nav::experiment::ExperimentSpec;
use templar_nav::explore::collect_observations;
use templar_nav::perception::learn_contexts_with;
use templar_nav::training::train_library;

use super::{Env, write_figure};
use crate::figures::policies::draw_policies;
use crate::output::StageBars;

/// `templar train`.
#[derive(Debug, Clone, Args)]
pub struct TrainArgs {
    /// The small pipeline (`ExperimentSpec::quick`), for smoke runs.
    #[arg(long)]
    pub quick: bool,
    /// A contexts file (`templar contexts --out`) to train for; without it the perception
    /// stage runs first.
    #[arg(long, value_name = "FILE")]
    pub contexts: Option<PathBuf>,
    /// Where to write the library.
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
    /// Replace an existing library.
    #[arg(long)]
    pub force: bool,
}

/// The experiment spec of this run: the config's, `--seed` (only when given), `--quick`.
pub fn experiment(env: &Env, quick: bool) -> ExperimentSpec {
    let mut spec = env.spec.experiment().clone();
    spec.seed = env.global.seed.unwrap_or(spec.seed);
    if quick { spec.quick() } else { spec }
}

/// The contexts of a contexts file (`templar contexts --out`), checked as `show` checks it:
/// kind, schema version, fields, checksum.
pub fn read_contexts(path: &Path) -> Result<ContextSet> {
    Ok(super::contexts::load(path)?.contexts)
}

/// Runs `templar train`.
pub fn run(env: &Env, args: &TrainArgs) -> Result<()> {
    let spec = experiment(env, args.quick);
    if args.out.exists() && !args.force {
        anyhow::bail!("{} exists (use --force to replace it)", args.out.display());
    }
    crate::output::prepare_parent(&args.out)?;
    let quiet = env.global.quiet || env.global.json;
    let mut stage_times: Vec<(&str, f64)> = Vec::new();
    let contexts = match &args.contexts {
        Some(path) => read_contexts(path)?,
        None => {
            let clock = Instant::now();
            let bars = StageBars::new(quiet, "");
            let observations = collect_observations(&spec, &bars)?;
            bars.finish();
            stage_times.push(("explore", clock.elapsed().as_secs_f64()));
            let clock = Instant::now();
            let perception = learn_contexts_with(&spec, &observations, &())?;
            stage_times.push(("perception", clock.elapsed().as_secs_f64()));
            perception.contexts
        }
    };
    let bars = StageBars::new(quiet, "");
    let trained = train_library(&spec, &contexts, &bars)?;
    bars.finish();
    let t = trained.times;
    stage_times.extend([
        ("starts", t.starts),
        ("learning", t.learning),
        ("robustness", t.robustness),
        ("joint", t.joint),
        ("contact", trained.contact_seconds),
    ]);
    let library = &trained.library;
    // Checked before the figures, written after them: a kill in between leaves the old library
    // with new figures, never a new library next to old figures.
    library
        .validate()
        .map_err(|what| anyhow::anyhow!("{}: inconsistent library: {what}", args.out.display()))?;
    let figure = draw_policies(
        library,
        &format!(
            "Greedy canonical actions per fine state, seed {}",
            spec.seed
        ),
    );
    write_figure(
        &figure,
        Some(&args.out.with_file_name("policies.svg")),
        Some(&args.out.with_file_name("policies.png")),
    )?;
    library
        .save(&args.out, args.force)
        .with_context(|| format!("cannot save {}", args.out.display()))?;
    if env.global.json {
        let times: serde_json::Map<String, serde_json::Value> = stage_times
            .iter()
            .map(|(k, v)| ((*k).to_string(), serde_json::json!(v)))
            .collect();
        println!(
            "{}",
            serde_json::json!({
                "library": args.out,
                "landmarks": library.contexts.len(),
                "capabilities": library.capabilities.len(),
                "infeasible": library.capabilities.infeasible().len(),
                "f_vector": library.complex.f_vector(),
                "seconds": times,
            })
        );
    } else if !env.global.quiet {
        print!("{}", library_table(library));
        for (stage, seconds) in &stage_times {
            println!("{stage:>11}: {seconds:.2} s");
        }
        println!("wrote {}", args.out.display());
    }
    Ok(())
}

/// `templar show` for a capability library file.
pub fn show(env: &Env, path: &Path) -> Result<()> {
    let library = crate::library_file::load_any(path)?;
    if env.global.json {
        println!("{}", serde_json::to_string(&library.capabilities)?);
    } else {
        print!("{}", library_table(&library));
        println!("checksum {}", library.checksum()?);
    }
    Ok(())
}

fn rate(r: &templar::robustness::Robustness) -> String {
    if r.trials == 0 {
        "-".to_string()
    } else {
        format!("{:.2}", r.success_rate())
    }
}

/// The library as a table: one row per (landmark, predicate), then the complex's f-vector.
pub fn library_table(library: &CapabilityLibrary) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "{:>8} {:>9} {:>8} {:>6} {:>20} {:>7} {:>6} {:>8} {:>7}",
        "landmark",
        "predicate",
        "feasible",
        "trials",
        "delta [95% interval]",
        "learned",
        "random",
        "straight",
        "flagged"
    );
    let flag = library
        .provenance
        .pointer("/spec/training/flag_delta")
        .and_then(serde_json::Value::as_f64)
        .unwrap_or(0.5);
    let set = &library.capabilities;
    for l in 0..library.contexts.len() {
        for (p, name) in library.predicates.iter().enumerate() {
            if let Some(id) = set.find(l, p) {
                let Some(c) = set.get(id) else { continue };
                let (lo, hi) = c.robustness.delta_interval(Z_95);
                let delta = if c.robustness.trials == 0 {
                    "-".to_string()
                } else {
                    format!("{:.2} [{lo:.2}, {hi:.2}]", c.delta())
                };
                let flagged = c.robustness.trials > 0 && c.delta() > flag;
                let _ = writeln!(
                    out,
                    "{l:>8} {name:>9} {:>8} {:>6} {delta:>20} {:>7} {:>6} {:>8} {:>7}",
                    "yes",
                    c.robustness.trials,
                    rate(&c.evaluation.learned),
                    rate(&c.evaluation.random),
                    rate(&c.evaluation.straight),
                    if flagged { "yes" } else { "no" },
                );
            } else if let Some(f) = set
                .infeasible()
                .iter()
                .find(|f| f.context == l && f.predicate == p)
            {
                let _ = writeln!(
                    out,
                    "{l:>8} {name:>9} {:>8} {:>6} {:>20} {:>7} {:>6} {:>8} {:>7}",
                    "no",
                    f.success.trials,
                    "-",
                    rate(&f.success),
                    "-",
                    "-",
                    "-"
                );
            }
        }
    }
    let _ = writeln!(
        out,
        "{} landmarks, {} capabilities, {} infeasible; complex f-vector {:?}",
        library.contexts.len(),
        set.len(),
        set.infeasible().len(),
        library.complex.f_vector()
    );
    // Loaded libraries are checked; one that is not (a fresh training) prints what it has.
    if let Ok(Some(contact)) = ContactPredictor::from_library(library) {
        out.push_str(&contact_lines(&contact));
    }
    out
}

/// The learned contact predicate: its tables' cells and steps, and the held-out assessment.
fn contact_lines(contact: &ContactPredictor) -> String {
    let line = |table: &str, model: &templar_nav::contact::ContactModel, a: &Assessment| {
        let steps: u64 = model.trials.iter().map(|&t| u64::from(t)).sum();
        format!(
            "contact predicate, {table}: {} cells, {steps} steps; held out: {} steps, {:.1}% rated safe (p <= {}), delta {:.4}, recall {:.3}\n",
            model.cells(),
            a.samples,
            100.0 * a.safe as f64 / a.samples.max(1) as f64,
            contact.threshold,
            a.delta(),
            a.recall(),
        )
    };
    line("moving", &contact.moving, &contact.assessment)
        + &line("waiting", &contact.waiting, &contact.wait_assessment)
}
