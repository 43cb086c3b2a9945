//! `templar view`: replay agents' episodes in one world as a self-contained HTML page; and the
//! viewers `reproduce` links from its report (Fig. 4's worlds, each agent's worst episodes,
//! the Fig. 5 bins' samples).

use std::collections::BTreeMap;
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use anyhow::{Context, Result};
use clap::Args;
use rayon::prelude::*;
use templar::library::CapabilityLibrary;
use templar_nav::episode::{EpisodeOptions, EpisodeRecord, WorldPlan, run_episode_with};
use templar_nav::eval::{self, AgentEntry, EpisodeResult, Evaluation, TestWorlds};
use templar_nav::experiment::ExperimentSpec;
use templar_nav::world::World;

use super::episode::controller;
use super::{Env, obtain_world, world};
use crate::figures::bins_page::Viewers;
use crate::output::{Overwrite, write_atomic};
use crate::viewer::{PageInfo, Replay, page};

/// Options of `templar view`.
#[derive(Debug, Clone, Args)]
pub struct ViewArgs {
    /// The capability library the `capability`, `capability-no-delta` and `complex` agents act
    /// from.
    #[arg(long, value_name = "FILE")]
    pub library: Option<PathBuf>,
    /// Generate the world from this seed (as `templar world --seed`).
    #[arg(long, value_name = "SEED", conflicts_with = "world")]
    pub world_seed: Option<u64>,
    /// Load the world from a GeoJSON file instead.
    #[arg(long, value_name = "FILE")]
    pub world: Option<PathBuf>,
    /// The agents to replay side by side, comma-separated (any of `templar episode`'s).
    #[arg(
        long,
        value_name = "NAMES",
        value_delimiter = ',',
        default_value = "complex,dwa,orca"
    )]
    pub agents: Vec<String>,
    /// The HTML file to write.
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
}

/// What to record for a page: the trajectory, the obstacles and the per-step trace.
pub const TRACED: EpisodeOptions = EpisodeOptions {
    record_trajectory: true,
    record_obstacles: true,
    max_steps_override: None,
    record_trace: true,
};

/// A traced episode and the library its agent acted from (for its landmark glyphs).
type Traced = (EpisodeRecord, Option<Arc<CapabilityLibrary>>);

/// Episodes of each agent linked from the report, worst first.
pub const WORST: usize = 10;

/// The page of `episodes` (record, the library its agent acted from) in `world`.
fn render(
    spec: &ExperimentSpec,
    world: &World,
    episodes: &[Traced],
    title: &str,
) -> Result<String> {
    let replays: Vec<Replay<'_>> = episodes
        .iter()
        .map(|(record, library)| Replay {
            record,
            contexts: library.as_deref().map(|l| &l.contexts),
        })
        .collect();
    let info = PageInfo {
        title,
        agent_radius: spec.agent.radius,
        max_range: spec.sensors.max_range,
    };
    Ok(page(world, &replays, &info)?)
}

/// Runs `templar view`.
pub fn run(env: &Env, args: &ViewArgs) -> Result<()> {
    let spec = env.spec.spec();
    let library = match &args.library {
        Some(path) => Some(Arc::new(CapabilityLibrary::load(path)?)),
        None => None,
    };
    // Check every agent before the (slower) world generation: a typo fails at once.
    let mut agents = args
        .agents
        .iter()
        .map(|name| controller(name, env.spec.experiment(), library.as_ref()))
        .collect::<Result<Vec<_>>>()?;
    let seed = args.world_seed.or(env.global.seed).unwrap_or(0);
    let world = match &args.world {
        Some(path) => obtain_world(env, Some(path))?,
        None => world::generate(spec, seed)?,
    };
    let plan = WorldPlan::new(spec, &world)
        .with_context(|| format!("cannot plan world {}", world.seed))?;
    let episodes: Vec<_> = agents
        .iter_mut()
        .map(|agent| {
            let record = run_episode_with(&plan, spec, &world, agent.as_mut(), &TRACED);
            (record, library.clone())
        })
        .collect();
    let title = format!("templar view: world {}", world.seed);
    let html = render(env.spec.experiment(), &world, &episodes, &title)?;
    write_atomic(&args.out, html.as_bytes(), Overwrite::Allow)?;
    if !env.global.quiet {
        println!(
            "wrote {} ({} agents, {} KB)",
            args.out.display(),
            episodes.len(),
            html.len() / 1024
        );
    }
    Ok(())
}

/// The traced episodes of `agents` in a test world ([`eval::test_world`]); `None` when no
/// agent ran (every one the reference row).
fn traced(
    spec: &ExperimentSpec,
    agents: &[&AgentEntry],
    world: &World,
    plan: &WorldPlan,
) -> Result<Option<Vec<Traced>>> {
    let mut episodes = Vec::new();
    for entry in agents {
        if let Some(mut record) = eval::episode_in(spec, entry, world, plan, &TRACED)? {
            record.agent.clone_from(&entry.display_name);
            episodes.push((record, entry.library.clone()));
        }
    }
    Ok((!episodes.is_empty()).then_some(episodes))
}

/// An agent's episodes, worst first: failures, then by path error, then by collisions.
pub fn worst<'a>(episodes: &'a [EpisodeResult], agent: &str, n: usize) -> Vec<&'a EpisodeResult> {
    let mut mine: Vec<&EpisodeResult> = episodes.iter().filter(|e| e.agent == agent).collect();
    mine.sort_by(|a, b| {
        a.success
            .cmp(&b.success)
            .then(
                b.path_error
                    .unwrap_or(0.0)
                    .total_cmp(&a.path_error.unwrap_or(0.0)),
            )
            .then(b.collisions.cmp(&a.collisions))
            .then(a.world_index.cmp(&b.world_index))
    });
    mine.truncate(n);
    mine
}

/// The file name of the viewer of test world `index` with every agent.
pub fn world_page(index: usize) -> String {
    format!("world-{index:04}.html")
}

/// The file name of the viewer of `agent`'s `rank`-th worst episode (in test world `index`).
pub fn worst_page(agent: &str, rank: usize, index: usize) -> String {
    format!("worst-{agent}-{rank:02}-world-{index:04}.html")
}

/// The file name of the viewer of `agent`'s sample episode of Fig. 5 bin `bin` (test world
/// `index`).
pub fn bin_page(agent: &str, bin: usize, index: usize) -> String {
    format!("bin-{agent}-{bin:02}-world-{index:04}.html")
}

/// One episode per non-empty Fig. 5 bin of each agent, for a viewer: the bin's median by path
/// error (ties by world): `(agent, bin, test world)`.
pub fn bin_samples(bins: &[(&str, Vec<Vec<&EpisodeResult>>)]) -> Vec<(String, usize, usize)> {
    let mut samples = Vec::new();
    for (agent, per_bin) in bins {
        for (bin, members) in per_bin.iter().enumerate() {
            let mut members = members.clone();
            members.sort_by(|a, b| {
                a.path_error
                    .unwrap_or(0.0)
                    .total_cmp(&b.path_error.unwrap_or(0.0))
                    .then(a.world_index.cmp(&b.world_index))
            });
            if let Some(e) = members.get(members.len() / 2) {
                samples.push((agent.to_string(), bin, e.world_index));
            }
        }
    }
    samples
}

/// A page to write: file name, title prefix, its agents, the test world.
type PageJob<'a> = (String, String, Vec<&'a AgentEntry>, usize);

/// The viewer pages the report links (`dir/viewer/`): every agent in each of the Fig. 4 worlds,
/// each agent's [`WORST`] worst episodes on its own, and a sample episode of each Fig. 5 bin not
/// already among those. The first two the evaluation alone decides; the bins' samples need the
/// summary's bins, so they are planned after it ([`ReportViewers::add_bin_samples`]), and the
/// first pages can be written meanwhile. Pages are independent: each batch is written in
/// parallel.
pub struct ReportViewers<'a> {
    runnable: Vec<&'a AgentEntry>,
    pages: Vec<PageJob<'a>>,
}

impl<'a> ReportViewers<'a> {
    /// The pages of the Fig. 4 worlds `fig4` and of each agent's worst episodes.
    pub fn new(agents: &'a [AgentEntry], evaluation: &Evaluation, fig4: &[usize]) -> Self {
        let runnable: Vec<&AgentEntry> = agents.iter().filter(|a| !a.is_optimal()).collect();
        let mut pages: Vec<PageJob<'_>> = fig4
            .iter()
            .map(|&index| {
                let name = world_page(index);
                (
                    name,
                    format!("test world {index}: every agent"),
                    runnable.clone(),
                    index,
                )
            })
            .collect();
        for entry in &runnable {
            let worst_episodes = worst(&evaluation.episodes, &entry.display_name, WORST);
            for (rank, e) in worst_episodes.into_iter().enumerate() {
                let title = format!(
                    "{}: worst episode {} of {WORST}, test world {}",
                    entry.display_name,
                    rank + 1,
                    e.world_index
                );
                let name = worst_page(&entry.display_name, rank + 1, e.world_index);
                pages.push((name, title, vec![*entry], e.world_index));
            }
        }
        Self { runnable, pages }
    }

    /// The pages planned so far.
    pub fn len(&self) -> usize {
        self.pages.len()
    }

    /// Whether no page is planned.
    pub fn is_empty(&self) -> bool {
        self.pages.is_empty()
    }

    /// Adds the sample episode of each Fig. 5 bin of `bins` whose (agent, world) no page shows
    /// yet.
    pub fn add_bin_samples(&mut self, bins: &[(&str, Vec<Vec<&EpisodeResult>>)]) {
        let covered = |pages: &[PageJob<'_>], agent: &str, index: usize| {
            pages.iter().any(|(_, _, entries, i)| {
                *i == index && entries.iter().any(|e| e.display_name == agent)
            })
        };
        for (agent, bin, index) in bin_samples(bins) {
            let Some(entry) = self.runnable.iter().find(|e| e.display_name == agent) else {
                continue;
            };
            if covered(&self.pages, &agent, index) {
                continue;
            }
            let title = format!(
                "{agent}: Fig. 5 bin {} of {}, test world {index}",
                bin + 1,
                crate::figures::histogram::BINS
            );
            self.pages
                .push((bin_page(&agent, bin, index), title, vec![*entry], index));
        }
    }

    /// Writes the pages `range` into `dir/viewer/`, each test world from `worlds` (or generated
    /// when it is not kept there): whether each was written (not when every agent of it is the
    /// reference row).
    pub fn write(
        &self,
        dir: &Path,
        spec: &ExperimentSpec,
        worlds: &TestWorlds,
        range: Range<usize>,
    ) -> Result<Vec<bool>> {
        let out = dir.join("viewer");
        std::fs::create_dir_all(&out)
            .with_context(|| format!("cannot create {}", out.display()))?;
        // Many pages show the same world (Fig. 4's, and worlds several agents do worst in):
        // each world is planned once for all its pages, not once per page and agent.
        let mut by_world: BTreeMap<usize, Vec<usize>> = BTreeMap::new();
        for page in range.clone() {
            by_world.entry(self.pages[page].3).or_default().push(page);
        }
        let per_world = by_world
            .par_iter()
            .map(|(&index, members)| {
                let (world, plan) = worlds.planned(spec, index)?;
                members
                    .par_iter()
                    .map(|&page| {
                        let (name, title, entries, _) = &self.pages[page];
                        let Some(episodes) = traced(spec, entries, &world, &plan)? else {
                            return Ok((page, false));
                        };
                        let title = format!("{title} (seed {})", world.seed);
                        let html = render(spec, &world, &episodes, &title)?;
                        write_atomic(&out.join(name), html.as_bytes(), Overwrite::Allow)?;
                        Ok((page, true))
                    })
                    .collect::<Result<Vec<_>>>()
            })
            .collect::<Result<Vec<_>>>()?;
        let mut written = vec![false; range.len()];
        for (page, done) in per_world.into_iter().flatten() {
            written[page - range.start] = done;
        }
        Ok(written)
    }

    /// The viewer of each (agent, test world) among the pages, `written` telling which were
    /// (one flag per page, in order): the first page showing it.
    pub fn viewers(&self, written: &[bool]) -> Viewers {
        let mut viewers = Viewers::new();
        for ((name, _, entries, index), _) in self.pages.iter().zip(written).filter(|(_, w)| **w) {
            for entry in entries {
                viewers
                    .entry((entry.display_name.clone(), *index))
                    .or_insert_with(|| name.clone());
            }
        }
        viewers
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn result(index: usize, success: bool, error: Option<f32>, collisions: u64) -> EpisodeResult {
        EpisodeResult {
            world_seed: index as u64,
            world_index: index,
            agent: "a".into(),
            privileged: false,
            success,
            path_length: 1.0,
            optimal_length: Some(1.0),
            path_error: error,
            collisions,
            collision_free: collisions == 0,
            blocked_steps: collisions,
            struck_steps: 0,
            wall_steps: collisions,
            obstacle_steps: 0,
            min_clearance: None,
            time_to_goal: success.then_some(10),
            avoidable: None,
            steps: 10,
            step_cap: 100,
            unfamiliar_steps: 0,
            decisions: 0,
        }
    }

    #[test]
    fn worst_puts_failures_first_then_the_largest_errors() {
        let episodes = vec![
            result(0, true, Some(0.1), 0),
            result(1, false, None, 0),
            result(2, true, Some(0.5), 0),
            result(3, true, Some(0.1), 4),
        ];
        let order: Vec<usize> = worst(&episodes, "a", 3)
            .iter()
            .map(|e| e.world_index)
            .collect();
        assert_eq!(order, vec![1, 2, 3]);
        assert!(worst(&episodes, "b", 3).is_empty());
    }
}
