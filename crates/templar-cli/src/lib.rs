//! # templar-cli: the `templar` binary as a library
//!
//! Subcommands, configuration loading, figures (SVG and PNG with an embedded font) and output
//! helpers. The binary (`main.rs`) only calls [`run`] and maps its outcome to an exit code
//! with [`exit_code`]; keeping everything here lets the subcommands share the figure and
//! output code and be tested without spawning a process.
#![warn(missing_docs)]

use std::process::ExitCode;

use clap::Parser as _;

pub mod cli;
pub mod commands;
pub mod config;
pub mod figures;
pub mod library_file;
pub mod output;
pub mod report;
pub mod viewer;

use cli::{Cli, Command, UsageError};
use commands::Env;
use config::ConfigError;
use templar_nav::geojson::read::WorldFileError;

/// Parses the command line, loads the configuration and runs the subcommand.
pub fn run() -> anyhow::Result<ExitCode> {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(err) => return parse_failure(&err),
    };
    let spec = config::load(cli.global.config.as_deref())?;
    let env = Env {
        global: cli.global,
        spec,
    };
    match &cli.command {
        Command::World(args) => commands::world::run(&env, args)?,
        Command::Episode(args) => commands::episode::run(&env, args)?,
        Command::Train(args) => commands::train::run(&env, args)?,
        Command::Explore(args) => commands::explore::run(&env, args)?,
        Command::Contexts(args) => commands::contexts::run(&env, args)?,
        Command::Show(args) => commands::show::run(&env, args)?,
        Command::Eval(args) => commands::eval::run(&env, args)?,
        Command::Merge(args) => commands::merge::run(&env, args)?,
        Command::Reproduce(args) => commands::reproduce::run(&env, args)?,
        Command::View(args) => commands::view::run(&env, args)?,
    }
    Ok(ExitCode::SUCCESS)
}

/// Help and version go out as clap prints them; a real mistake becomes one usage-error line
/// (clap's own report spans several lines with the usage, which scripts cannot grep).
fn parse_failure(err: &clap::Error) -> anyhow::Result<ExitCode> {
    use clap::error::ErrorKind;
    match err.kind() {
        ErrorKind::DisplayHelp
        | ErrorKind::DisplayVersion
        | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand => {
            err.print()?;
            Ok(if err.use_stderr() {
                ExitCode::from(2)
            } else {
                ExitCode::SUCCESS
            })
        }
        _ => Err(UsageError(clap_message(err)).into()),
    }
}

/// clap's report up to its usage block, on one line, without its `error: ` prefix, pointing
/// at `--help`.
fn clap_message(err: &clap::Error) -> String {
    let text = err.render().to_string();
    let message = text
        .lines()
        .take_while(|l| !l.starts_with("Usage:") && !l.starts_with("For more information"))
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect::<Vec<_>>()
        .join(" ");
    let message = message.strip_prefix("error: ").unwrap_or(&message);
    format!("{message} (see templar --help)")
}

/// Exit code 2 for mistakes the user can fix in the command or the config, 1 otherwise.
pub fn exit_code(err: &anyhow::Error) -> ExitCode {
    let usage = err
        .chain()
        .any(|e| e.is::<ConfigError>() || e.is::<UsageError>() || e.is::<WorldFileError>());
    if usage {
        ExitCode::from(2)
    } else {
        ExitCode::FAILURE
    }
}

/// The error as the one line `main` prints (without the `templar: error: ` prefix): the chain
/// joined with ": ", skipping a cause whose text its parent already shows (many errors embed
/// their source as `{0}`), so nothing is said twice.
pub fn error_line(err: &anyhow::Error) -> String {
    let mut parts: Vec<String> = Vec::new();
    for cause in err.chain() {
        // Newlines inside a message would break grep-ability.
        let text = cause
            .to_string()
            .split_whitespace()
            .collect::<Vec<_>>()
            .join(" ");
        if parts.last().is_some_and(|parent| parent.contains(&text)) {
            continue;
        }
        parts.push(text);
    }
    parts.join(": ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn config_errors_exit_with_two_and_runtime_errors_with_one() {
        let usage = anyhow::Error::from(UsageError("bad".into())).context("while parsing");
        assert_eq!(exit_code(&usage), ExitCode::from(2));
        let runtime = anyhow::anyhow!("disk full");
        assert_eq!(exit_code(&runtime), ExitCode::FAILURE);
    }

    #[test]
    fn clap_mistakes_become_one_line() {
        let err = Cli::try_parse_from(["templar", "frob"]).unwrap_err();
        let msg = clap_message(&err);
        assert!(
            msg.contains("frob") && msg.ends_with("(see templar --help)"),
            "{msg}"
        );
        assert!(!msg.contains('\n') && !msg.starts_with("error"), "{msg}");
        let err = Cli::try_parse_from(["templar", "episode"]).unwrap_err();
        assert!(
            clap_message(&err).contains("--agent"),
            "{}",
            clap_message(&err)
        );
    }

    #[test]
    fn a_cause_its_parent_already_shows_is_not_repeated() {
        let err = templar_nav::experiment::ExperimentSpec::from_toml_str("[gng]\nmax_nodes = 1\n")
            .unwrap_err();
        let line = error_line(&anyhow::Error::from(err).context("config file c.toml"));
        assert_eq!(line.matches("max_nodes must be >= 2").count(), 1, "{line}");
        assert!(line.starts_with("config file c.toml: gng: "), "{line}");
    }

    #[test]
    fn error_line_is_one_line_with_the_chain() {
        let err = anyhow::anyhow!("inner\nsecond line").context("outer");
        assert_eq!(error_line(&err), "outer: inner second line");
    }
}
