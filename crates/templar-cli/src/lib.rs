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
pub mod output;
pub mod world_file;

use cli::{Cli, Command, UsageError};
use commands::Env;
use config::ConfigError;
use world_file::WorldFileError;

/// Parses the command line, loads the configuration and runs the subcommand.
pub fn run() -> anyhow::Result<ExitCode> {
    let cli = Cli::parse();
    let spec = config::load(cli.global.config.as_deref())?;
    let env = Env {
        global: cli.global,
        spec,
    };
    match &cli.command {
        Command::World(args) => commands::world::run(&env, args)?,
        Command::Episode(args) => commands::episode::run(&env, args)?,
    }
    Ok(ExitCode::SUCCESS)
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

/// The error as the one line `main` prints (without the `templar: error: ` prefix).
pub fn error_line(err: &anyhow::Error) -> String {
    // `{:#}` joins the chain with ": "; newlines inside a message would break grep-ability.
    format!("{err:#}")
        .split_whitespace()
        .collect::<Vec<_>>()
        .join(" ")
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
    fn error_line_is_one_line_with_the_chain() {
        let err = anyhow::anyhow!("inner\nsecond line").context("outer");
        assert_eq!(error_line(&err), "outer: inner second line");
    }
}
