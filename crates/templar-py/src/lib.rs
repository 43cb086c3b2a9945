//! # templar-py: the compiled core of the `templar` Python package
//!
//! Built by maturin as `templar._core` inside the pure-Python package in `python/` (the layout
//! of pydantic-core and tokenizers). Everything that runs is templar-nav's own: the episode
//! stepped from outside ([`episode`]), the worlds ([`worlds`]), the specs with field paths
//! ([`spec`]); [`bindings`] only converts between Python and Rust.
//!
//! The modules other than [`bindings`] hold no Python type, so `cargo test` checks them
//! without an interpreter.
#![warn(missing_docs)]

pub mod bindings;
pub mod driver;
pub mod episode;
pub mod render;
pub mod spec;
pub mod worlds;

use pyo3::prelude::*;

/// An error and its sources on one line, `outer: inner: innermost`, as the CLI prints them.
pub fn error_chain(error: &dyn std::error::Error) -> String {
    let mut message = error.to_string();
    let mut source = error.source();
    while let Some(s) = source {
        message.push_str(": ");
        message.push_str(&s.to_string());
        source = s.source();
    }
    message
}

/// The compiled core of the `templar` package.
#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    bindings::register(m)
}
