//! The command line: global options and one subcommand per file in `commands/`.

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand};

use crate::commands;

/// templar: reusable local policy templates (Rosman & Ramamoorthy 2012) for navigation among
/// moving obstacles.
#[derive(Debug, Parser)]
#[command(name = "templar", version, about, propagate_version = true)]
pub struct Cli {
    /// Options every subcommand understands.
    #[command(flatten)]
    pub global: GlobalArgs,
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// Options shared by every subcommand.
#[derive(Debug, Clone, Args)]
pub struct GlobalArgs {
    /// No progress bars, no summary lines (errors are still printed).
    #[arg(long, short, global = true)]
    pub quiet: bool,
    /// Print machine-readable JSON on stdout instead of text.
    #[arg(long, global = true)]
    pub json: bool,
    /// A TOML file overriding the experiment spec (`seed` and the `[world]`, `[agent]`,
    /// `[sensors]`, `[episode]`, `[explore]`, `[gng]`, `[contexts]`, `[goals]`, `[training]`,
    /// `[complex]`, `[eval]` tables); unset fields keep the paper's values.
    #[arg(long, global = true, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// The master seed: every random stream derives from it. Without it the config file's
    /// `seed` (pipeline commands) or 0 (a single world) is used.
    #[arg(long, global = true)]
    pub seed: Option<u64>,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Generate one world, export it as GeoJSON and draw it (paper Fig. 4 style).
    World(commands::world::WorldArgs),
    /// Run one episode of an agent in one world, print its metrics and draw it.
    Episode(commands::episode::EpisodeArgs),
    /// Learn the capability library (contexts, capabilities, robustness, complex).
    Train(commands::train::TrainArgs),
    /// Explore the training worlds at random and write the observations (.npy or .bin).
    Explore(commands::explore::ExploreArgs),
    /// Learn the landmark contexts (exploration, GNG, landmarks, symmetry, tau) into a file.
    Contexts(commands::contexts::ContextsArgs),
    /// Evaluate agents side by side on fresh test worlds (summary, Fig. 4, Fig. 5, report).
    Eval(commands::eval::EvalArgs),
    /// Combine the folders of `eval --shard K/N` into one (summary, figures, report).
    Merge(commands::merge::MergeArgs),
    /// Run the whole paper experiment with embedded defaults into one folder.
    Reproduce(commands::reproduce::ReproduceArgs),
    /// Print the summary of a file templar wrote (contexts, ...).
    Show(commands::show::ShowArgs),
    /// Replay agents' episodes in one world as a self-contained HTML page (step by step).
    View(commands::view::ViewArgs),
}

/// A mistake in how templar was called (unknown agent, bad option value): exit code 2.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct UsageError(pub String);

#[cfg(test)]
mod tests {
    use super::*;
    use clap::CommandFactory;

    #[test]
    fn command_line_definition_is_consistent() {
        Cli::command().debug_assert();
    }

    #[test]
    fn global_options_go_after_the_subcommand() {
        let cli = Cli::try_parse_from(["templar", "world", "--seed", "5", "--json"]).unwrap();
        assert_eq!(cli.global.seed, Some(5));
        assert!(cli.global.json);
        assert!(matches!(cli.command, Command::World(_)));
    }
}
