//! The `templar` command-line tool: generate worlds, run episodes, draw them.
//!
//! Exit codes: 0 on success, 2 for a usage or configuration mistake, 1 for a failure at run
//! time. Errors print as one line `templar: error: ...`.

use std::process::ExitCode;

fn main() -> ExitCode {
    match templar_cli::run() {
        Ok(code) => code,
        Err(err) => {
            eprintln!("templar: error: {}", templar_cli::error_line(&err));
            templar_cli::exit_code(&err)
        }
    }
}
