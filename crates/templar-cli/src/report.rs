//! `report.html`: one self-contained page (inline CSS, inline SVG) with the summary table, the
//! stage times and every figure of the output folder; it opens from disk with no network.

use std::fmt::Write as _;
use std::path::Path;

use anyhow::{Context, Result};
use templar_nav::eval::{OPTIMAL, Summary};

use crate::figures::svg::escape;

const CSS: &str = "body{font-family:'DejaVu Sans',Helvetica,Arial,sans-serif;margin:2em auto;max-width:1100px;color:#222}\
table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #ccc;padding:4px 8px;text-align:right}\
th{background:#f0f0f0}td:first-child,th:first-child{text-align:left}.ci{color:#777;font-size:85%}\
figure{margin:2em 0}figure svg{max-width:100%;height:auto;border:1px solid #eee}figcaption{color:#555}";

fn pct(v: Option<f64>, ci: Option<[f64; 2]>) -> String {
    match (v, ci) {
        (Some(v), Some([lo, hi])) => format!(
            "{:.1}<span class=\"ci\"> [{:.1}, {:.1}]</span>",
            100.0 * v,
            100.0 * lo,
            100.0 * hi
        ),
        (Some(v), None) => format!("{:.1}", 100.0 * v),
        _ => "&ndash;".to_owned(),
    }
}

/// The summary table as HTML.
pub fn table(summary: &Summary) -> String {
    let mut out = String::from(
        "<table><tr><th>agent</th><th>episodes</th><th>success %</th><th>collision-free %</th>\
         <th>no blocked move %</th><th>struck steps</th><th>median error %</th><th>mean error %</th><th>p90 error %</th><th>mean steps</th>\
         <th>&micro;s / decision</th><th>unfamiliar %</th></tr>\n",
    );
    for name in &summary.agent_order {
        let Some(a) = summary.agents.get(name) else {
            continue;
        };
        let mark = if a.privileged && name != OPTIMAL {
            " *"
        } else {
            ""
        };
        let _ = writeln!(
            out,
            "<tr><td>{}{mark}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
            escape(name),
            a.episodes,
            pct(a.success_rate, a.success_rate_ci),
            pct(a.collision_free_rate, a.collision_free_rate_ci),
            pct(a.no_blocked_move_rate, a.no_blocked_move_rate_ci),
            a.mean_struck_steps
                .map_or("&ndash;".into(), |s| format!("{s:.2}")),
            pct(a.median_path_error, a.median_path_error_ci),
            pct(a.mean_path_error, a.mean_path_error_ci),
            pct(a.p90_path_error, a.p90_path_error_ci),
            a.mean_steps.map_or("&ndash;".into(), |s| format!("{s:.1}")),
            a.mean_decision_us
                .map_or("&ndash;".into(), |s| format!("{s:.1}")),
            pct(a.unfamiliar_rate, None),
        );
    }
    let _ = writeln!(
        out,
        "<tr><td>paper (myopic agent)</td><td>{}</td><td>&ndash;</td><td>&ndash;</td><td>&ndash;</td><td>&ndash;</td><td>{}</td><td colspan=\"5\"></td></tr></table>",
        summary.paper.test_worlds,
        escape(&summary.paper.path_error)
    );
    out
}

fn num(v: Option<f64>, ci: Option<[f64; 2]>, digits: usize) -> String {
    match (v, ci) {
        (Some(v), Some([lo, hi])) => {
            format!("{v:.digits$}<span class=\"ci\"> [{lo:.digits$}, {hi:.digits$}]</span>")
        }
        (Some(v), None) => format!("{v:.digits$}"),
        _ => "&ndash;".to_owned(),
    }
}

/// The collision table as HTML: collision-free overall and over the worlds the `oracle*`
/// showed avoidable, contacts, minimum clearance, time to goal, collision steps by cause.
pub fn collision_table(summary: &Summary) -> String {
    let mut out = format!(
        "<p>{} of {} test worlds avoidable (the <code>oracle*</code> found a collision-free plan from the start).</p>\n",
        summary
            .avoidable_worlds
            .map_or("&ndash;".into(), |n| n.to_string()),
        summary.test_worlds
    );
    out.push_str(
        "<table><tr><th>agent</th><th>collision-free %</th><th>collision-free % (avoidable worlds)</th>\
         <th>contacts / episode</th><th>min clearance (m)</th><th>time to goal (steps)</th>\
         <th>wall steps</th><th>own-move steps</th><th>struck steps</th></tr>\n",
    );
    for name in &summary.agent_order {
        let Some(a) = summary.agents.get(name) else {
            continue;
        };
        if name == OPTIMAL {
            continue;
        }
        let mark = if a.privileged { " *" } else { "" };
        let _ = writeln!(
            out,
            "<tr><td>{}{mark}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
            escape(name),
            pct(a.collision_free_rate, a.collision_free_rate_ci),
            pct(
                a.collision_free_rate_avoidable,
                a.collision_free_rate_avoidable_ci
            ),
            num(a.mean_contacts, a.mean_contacts_ci, 2),
            num(a.mean_min_clearance, a.mean_min_clearance_ci, 3),
            num(a.mean_time_to_goal, a.mean_time_to_goal_ci, 1),
            num(a.mean_wall_steps, None, 2),
            num(a.mean_obstacle_steps, None, 2),
            num(a.mean_struck_steps, None, 2),
        );
    }
    out.push_str("</table>\n");
    out
}

/// The inline form of an SVG file: without its XML declaration.
fn inline_svg(text: &str) -> &str {
    text.find("<svg").map_or(text, |i| &text[i..])
}

/// Links to the episode viewers in `dir/viewer/` (none when the folder is absent): the Fig. 4
/// worlds with every agent, then each agent's worst episodes.
fn viewer_links(dir: &Path) -> Result<String> {
    let folder = dir.join("viewer");
    if !folder.is_dir() {
        return Ok(String::new());
    }
    let mut names: Vec<String> = std::fs::read_dir(&folder)
        .with_context(|| format!("cannot list {}", folder.display()))?
        .filter_map(|e| e.ok().map(|e| e.file_name().to_string_lossy().into_owned()))
        .filter(|n| n.ends_with(".html"))
        .collect();
    names.sort();
    let mut html = String::from(
        "<h2>Episode viewers</h2>\n<p>Step-by-step replays (open in a browser): scan, identified landmark, applicable and chosen capabilities, collisions by cause.</p>\n",
    );
    for (heading, prefix) in [
        ("Fig. 4 worlds, every agent", "world-"),
        (
            "Each agent's worst episodes (failures first, then the largest path error)",
            "worst-",
        ),
        (
            "A sample episode of each Fig. 5 bin (every bin's episodes: fig5-bins.html)",
            "bin-",
        ),
    ] {
        let _ = write!(html, "<h3>{heading}</h3>\n<p>");
        for name in names.iter().filter(|n| n.starts_with(prefix)) {
            let label = name.trim_end_matches(".html").trim_start_matches(prefix);
            let _ = write!(
                html,
                "<a href=\"viewer/{}\">{}</a> ",
                escape(name),
                escape(label)
            );
        }
        html.push_str("</p>\n");
    }
    Ok(html)
}

/// The page for `summary` with every `*.svg` of `dir` inlined (sorted by name).
pub fn render(summary: &Summary, dir: &Path) -> Result<String> {
    let mut html = format!(
        "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>templar report, seed {}</title><style>{CSS}</style></head><body>\n\
         <h1>templar: reusable local policy templates</h1>\n<p>Rosman &amp; Ramamoorthy (2012), section 5. Version {}, seed {}, {} test worlds.</p>\n",
        summary.seed,
        escape(&summary.version),
        summary.seed,
        summary.test_worlds
    );
    html.push_str("<h2>Agents side by side</h2>\n");
    html.push_str(&table(summary));
    html.push_str("<p>Intervals: 95% bootstrap percentile. Path error over successes. * privileged: sees the true obstacle states.</p>\n");
    html.push_str("<h2>Collisions</h2>\n");
    html.push_str(&collision_table(summary));
    html.push_str("<p>A step counts as a collision when the agent's move was blocked (by a wall, or by an obstacle it moved into) or it ends the step overlapping an obstacle (struck); at most one per step. Clearance: the smallest gap between the agent's disc and any wall or obstacle over the episode, negative while overlapping. Time to goal over successes.</p>\n");
    html.push_str(
        "<h2>Pipeline</h2>\n<table><tr><th>quantity</th><th>this run</th><th>paper</th></tr>\n",
    );
    let gng = summary.gng;
    let _ = writeln!(
        html,
        "<tr><td>GNG nodes</td><td>{}</td><td>{}</td></tr><tr><td>landmarks</td><td>{}</td><td>{}</td></tr><tr><td>capabilities</td><td>{}</td><td>&ndash;</td></tr></table>",
        gng.map_or("&ndash;".into(), |g| g.nodes.to_string()),
        summary.paper.gng_nodes,
        summary
            .landmarks
            .map_or("&ndash;".into(), |l| l.to_string()),
        summary.paper.landmarks,
        summary
            .capabilities
            .map_or("&ndash;".into(), |c| c.to_string()),
    );
    html.push_str("<h2>Stage times</h2>\n<table><tr><th>stage</th><th>seconds</th></tr>\n");
    for (stage, seconds) in &summary.stage_seconds {
        let _ = writeln!(
            html,
            "<tr><td>{}</td><td>{seconds:.2}</td></tr>",
            escape(stage)
        );
    }
    html.push_str("</table>\n<h2>Figures</h2>\n");
    let mut figures: Vec<_> = std::fs::read_dir(dir)
        .with_context(|| format!("cannot list {}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "svg"))
        .collect();
    figures.sort();
    for path in figures {
        let text = std::fs::read_to_string(&path)
            .with_context(|| format!("cannot read {}", path.display()))?;
        let name = path
            .file_name()
            .map(|n| n.to_string_lossy())
            .unwrap_or_default();
        let _ = writeln!(
            html,
            "<figure>{}<figcaption>{}</figcaption></figure>",
            inline_svg(&text),
            escape(&name)
        );
    }
    if dir.join("fig5-bins.html").is_file() {
        html.push_str("<p>Fig. 5's bins link to <a href=\"fig5-bins.html\">the list of their episodes</a>, with their viewers.</p>\n");
    }
    html.push_str(&viewer_links(dir)?);
    if !summary.skipped_worlds.is_empty() {
        let _ = writeln!(
            html,
            "<p>{} test worlds could not be generated and were left out (listed in summary.json).</p>",
            summary.skipped_worlds.len()
        );
    }
    html.push_str("</body></html>\n");
    Ok(html)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inline_svg_drops_the_declaration() {
        assert_eq!(inline_svg("<?xml version=\"1.0\"?>\n<svg/>"), "<svg/>");
    }
}
