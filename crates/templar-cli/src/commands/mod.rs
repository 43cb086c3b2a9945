//! One module per subcommand; each exposes `XxxArgs` (clap) and `run(&Env, &XxxArgs)`.

use std::path::Path;

use anyhow::Result;

use crate::cli::GlobalArgs;
use crate::config::ValidSpec;
use crate::figures::{png, svg::Svg};
use crate::output::{Overwrite, write_atomic};
use templar_nav::geojson::read as world_file;
use templar_nav::world::World;

pub mod contexts;
pub mod episode;
pub mod eval;
pub mod explore;
pub mod merge;
pub mod reproduce;
pub mod reproduce_grid;
pub mod show;
pub mod train;
pub mod view;
pub mod world;

/// What every subcommand gets: the global options and the validated spec.
#[derive(Debug, Clone)]
pub struct Env {
    /// `--quiet`, `--json`, `--config`, `--seed`.
    pub global: GlobalArgs,
    /// The spec loaded from `--config` (or the paper's defaults).
    pub spec: ValidSpec,
}

/// The world of this run: loaded from `file` (validated; its warnings go to stderr) if given,
/// else generated from `--seed`.
pub fn obtain_world(env: &Env, file: Option<&Path>) -> Result<World> {
    let spec = env.spec.spec();
    match file {
        Some(path) => {
            let loaded = world_file::load(path, spec, env.global.seed)?;
            for warning in &loaded.warnings {
                eprintln!("templar: warning: {warning}");
            }
            Ok(loaded.world)
        }
        None => world::generate(spec, env.global.seed.unwrap_or(0)),
    }
}

/// Pixels per SVG unit in PNG figures: twice the SVG size reads well on high-density screens.
pub const PNG_SCALE: f32 = 2.0;

/// Writes a figure as SVG and/or PNG where asked; figures are always replaced.
pub fn write_figure(figure: &Svg, svg: Option<&Path>, png_path: Option<&Path>) -> Result<()> {
    let document = figure.finish();
    if let Some(path) = svg {
        write_atomic(path, document.as_bytes(), Overwrite::Allow)?;
    }
    if let Some(path) = png_path {
        let bytes = png::to_png(&document, PNG_SCALE)?;
        write_atomic(path, &bytes, Overwrite::Allow)?;
    }
    Ok(())
}
