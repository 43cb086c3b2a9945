//! The fuzz corpora replayed as ordinary tests (CI does not fuzz): every committed input of
//! `fuzz/corpus/<target>/` (`seed-*` from real files, `regression-*` from crashes the fuzzer
//! found) goes through the loader its target fuzzes and must give a typed result, not a panic.
//! The seeds are real files, so they must also load.

use std::fs;
use std::path::{Path, PathBuf};

use templar_nav::spec::NavSpec;

const CORPUS: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../fuzz/corpus");

/// The committed inputs of one target.
fn inputs(target: &str) -> Vec<(PathBuf, Vec<u8>)> {
    let dir = Path::new(CORPUS).join(target);
    let mut files: Vec<PathBuf> = fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| {
            let name = p.file_name().unwrap().to_string_lossy();
            name.starts_with("seed-") || name.starts_with("regression-")
        })
        .collect();
    files.sort();
    assert!(!files.is_empty(), "no inputs in {}", dir.display());
    files
        .into_iter()
        .map(|p| {
            let bytes = fs::read(&p).unwrap();
            (p, bytes)
        })
        .collect()
}

fn is_seed(path: &Path) -> bool {
    path.file_name()
        .unwrap()
        .to_string_lossy()
        .starts_with("seed-")
}

/// Replays `target`: a seed must load, anything else may fail but with a message naming the
/// source.
fn replay<T, E: std::fmt::Display>(target: &str, load: impl Fn(&[u8]) -> Result<T, E>) {
    for (path, bytes) in inputs(target) {
        match load(&bytes) {
            Ok(_) => {}
            Err(e) if is_seed(&path) => panic!("{}: a seed must load: {e}", path.display()),
            Err(e) => {
                let message = e.to_string();
                assert!(message.contains("fuzz"), "{}: {message}", path.display());
            }
        }
    }
}

#[test]
fn library_corpus() {
    replay("library", |bytes| {
        templar::library::CapabilityLibrary::from_bytes(bytes, Path::new("fuzz.json"))
    });
}

#[test]
fn contexts_corpus() {
    replay("contexts", |bytes| {
        templar_cli::commands::contexts::from_bytes(bytes, Path::new("fuzz.json"))
            .map_err(|e| format!("{e:#}"))
    });
}

#[test]
fn world_geojson_corpus() {
    let spec = NavSpec::default();
    replay("world_geojson", |bytes| {
        let text = std::str::from_utf8(bytes).map_err(|e| format!("fuzz.geojson: {e}"))?;
        templar_nav::geojson::read::from_str(Path::new("fuzz.geojson"), text, &spec)
            .map_err(|e| format!("{:#}", anyhow::Error::from(e)))
    });
}

#[test]
fn spec_toml_corpus() {
    replay("spec_toml", |bytes| {
        let text = std::str::from_utf8(bytes).map_err(|e| format!("fuzz.toml: {e}"))?;
        templar_cli::config::parse(Path::new("fuzz.toml"), text)
            .map_err(|e| format!("{:#}", anyhow::Error::from(e)))
    });
}
