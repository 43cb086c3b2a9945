//! `fig5-bins.html`: what Fig. 5's bins link to. One section per bin: its episodes (test
//! world, path error, collisions), each linked to a viewer where the output folder has one.
//!
//! A reader clicking a bin of the long tail wants to watch those episodes. Viewers are written
//! for the Fig. 4 worlds, each agent's worst episodes and one episode per bin (the bin's
//! median, `commands::view::bin_samples`), so every non-empty bin reaches at least one
//! viewer while the folder stays within its size budget; the list names the rest, to replay
//! with `templar view`.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use templar_nav::eval::EpisodeResult;

use super::histogram::{BINS, bin_anchor};
use super::svg::escape;

/// The viewer of each (agent, test world) that has one: file name under `viewer/`.
pub type Viewers = BTreeMap<(String, usize), String>;

/// The page for `bins` ([`super::histogram::bin_members`]) with links into `viewers`.
pub fn render(bins: &[(&str, Vec<Vec<&EpisodeResult>>)], viewers: &Viewers) -> String {
    let mut html = String::from(
        "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>Fig. 5 bins</title><style>\
         body{font-family:'DejaVu Sans',Helvetica,Arial,sans-serif;margin:2em auto;max-width:1100px;color:#222}\
         section{margin:1em 0}section:target{background:#fff6d5}li{display:inline-block;margin:0 1em 0.3em 0}\
         .none{color:#777}</style></head><body>\n<h1>Fig. 5: the episodes in each bin</h1>\n\
         <p><a href=\"report.html\">report</a>. Linked: episodes with a viewer (open in a browser); \
         the others replay with <code>templar view --world-seed SEED --agents AGENT</code>.</p>\n",
    );
    for (agent, per_bin) in bins {
        let _ = writeln!(html, "<h2>{}</h2>", escape(agent));
        for (bin, members) in per_bin.iter().enumerate().filter(|(_, m)| !m.is_empty()) {
            let _ = write!(
                html,
                "<section id=\"{}\"><h3>bin {} of {BINS}: {} episodes</h3><ul>",
                escape(&bin_anchor(agent, bin)),
                bin + 1,
                members.len()
            );
            for e in members {
                let label = format!(
                    "world {} (seed {}): {:.1}%, {} collisions",
                    e.world_index,
                    e.world_seed,
                    100.0 * e.path_error.unwrap_or(0.0),
                    e.collisions
                );
                match viewers.get(&(agent.to_string(), e.world_index)) {
                    Some(page) => {
                        let _ = write!(
                            html,
                            "<li><a href=\"viewer/{}\">{}</a></li>",
                            escape(page),
                            escape(&label)
                        );
                    }
                    None => {
                        let _ = write!(html, "<li class=\"none\">{}</li>", escape(&label));
                    }
                }
            }
            html.push_str("</ul></section>\n");
        }
    }
    html.push_str("</body></html>\n");
    html
}
