//! `templar reproduce --domain grid`: the whole pipeline in the grid domain, through the same
//! core code as navigation: explore -> GNG -> landmarks under D4 -> capabilities -> robustness
//! -> complex -> evaluation of the capability agent against its BFS guidance -> Fig. 5 ->
//! summary.json and report.html, with perception measured against the ground-truth classes.

use std::path::Path;
use std::time::Instant;

use anyhow::{Context, Result};
use serde::Serialize;
use templar_grid::domain::train_library;
use templar_grid::evaluate::{self, AgentKind, Episode, Summary};
use templar_grid::perception::{TruthMatch, measure};
use templar_grid::spec::GridSpec;

use super::Env;
use super::eval::write_svg;
use crate::figures::histogram::draw_error_rows;
use crate::figures::svg::escape;
use crate::output::{Overwrite, write_atomic};

/// What summary.json holds.
#[derive(Debug, Serialize)]
struct GridSummary<'a> {
    domain: &'static str,
    spec: &'a GridSpec,
    landmarks: usize,
    capabilities: usize,
    infeasible: usize,
    simplices: usize,
    mean_delta: f64,
    truth: &'a TruthMatch,
    agents: &'a [Summary],
    seconds: f64,
}

/// Runs the grid pipeline into `dir` (which exists); `force` replaces a library there.
pub fn pipeline(env: &Env, dir: &Path, force: bool) -> Result<()> {
    let quiet = env.global.quiet || env.global.json;
    let spec = GridSpec::default();
    let clock = Instant::now();
    let (perception, truth) = measure(&spec).context("grid perception")?;
    let trained = train_library(&spec, &perception.contexts, &()).context("grid training")?;
    let library = &trained.library;
    library
        .save(&dir.join("library.json"), force)
        .with_context(|| format!("cannot save {}", dir.join("library.json").display()))?;
    let episodes = evaluate::evaluate(&spec, library).context("grid evaluation")?;
    let rows = evaluate::summarise(&episodes);
    let seconds = clock.elapsed().as_secs_f64();

    let capabilities = library.capabilities.capabilities();
    let summary = GridSummary {
        domain: "grid",
        spec: &spec,
        landmarks: perception.contexts.len(),
        capabilities: capabilities.len(),
        infeasible: library.capabilities.infeasible().len(),
        simplices: library.complex.simplices().filter(|s| s.len() >= 2).count(),
        mean_delta: capabilities.iter().map(|c| c.delta()).sum::<f64>()
            / capabilities.len().max(1) as f64,
        truth: &truth,
        agents: &rows,
        seconds,
    };
    write_atomic(
        &dir.join("summary.json"),
        &serde_json::to_vec_pretty(&summary)?,
        Overwrite::Allow,
    )?;
    let figure = draw_error_rows(spec.eval.worlds, &error_rows(&episodes), None);
    write_svg(dir, "fig5_path_error", &figure)?;
    write_atomic(
        &dir.join("report.html"),
        report(&summary, &figure.finish()).as_bytes(),
        Overwrite::Allow,
    )?;
    if !quiet {
        println!("{}", headline(&summary));
        print!("{}", evaluate::table(&rows));
        println!("outputs in {}", dir.display());
    }
    Ok(())
}

/// Fig. 5's rows: each agent's path errors.
fn error_rows(episodes: &[Episode]) -> Vec<(String, Vec<f64>)> {
    AgentKind::ALL
        .iter()
        .map(|&agent| {
            let errors = episodes
                .iter()
                .filter(|e| e.agent == agent)
                .filter_map(Episode::path_error)
                .collect();
            (agent.name().to_owned(), errors)
        })
        .collect()
}

fn headline(s: &GridSummary<'_>) -> String {
    format!(
        "grid: {} landmarks (ARI {:.3} vs classes, {:.3} vs orbits, purity {:.3}), {} capabilities (mean delta {:.3}), {} infeasible, {} joint simplices, {:.1} s",
        s.landmarks,
        s.truth.ari_classes,
        s.truth.ari_orbits,
        s.truth.purity_classes,
        s.capabilities,
        s.mean_delta,
        s.infeasible,
        s.simplices,
        s.seconds
    )
}

/// A self-contained report: the headline, the agents' table, Fig. 5 inline and the
/// perception contingency table.
fn report(s: &GridSummary<'_>, fig5: &str) -> String {
    let agents = table_html(
        &[
            "agent",
            "episodes",
            "success",
            "path error",
            "collisions / episode",
            "capability steps",
            "waits",
        ],
        s.agents.iter().map(|r| {
            vec![
                r.agent.name().to_owned(),
                r.episodes.to_string(),
                format!("{:.3}", r.success_rate),
                format!("{:.3}", r.mean_path_error),
                format!("{:.2}", r.mean_collisions),
                format!("{:.3}", r.capability_share),
                format!("{:.3}", r.wait_share),
            ]
        }),
    );
    format!(
        "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>templar: grid</title>\
         <style>body{{font-family:sans-serif;max-width:60em;margin:2em auto}}\
         td,th{{padding:2px 8px;border-bottom:1px solid #ddd;text-align:right}}</style></head>\
         <body><h1>templar reproduce --domain grid</h1><p>{}</p><h2>Evaluation</h2>{}\
         <h2>Fig. 5</h2>{}<h2>Perception against ground truth</h2><pre>{}</pre></body></html>\n",
        escape(&headline(s)),
        agents,
        fig5,
        escape(&s.truth.table())
    )
}

fn table_html(header: &[&str], rows: impl Iterator<Item = Vec<String>>) -> String {
    let mut html = String::from("<table><tr>");
    for h in header {
        html += &format!("<th>{}</th>", escape(h));
    }
    html += "</tr>";
    for row in rows {
        html += "<tr>";
        for cell in row {
            html += &format!("<td>{}</td>", escape(&cell));
        }
        html += "</tr>";
    }
    html + "</table>"
}
