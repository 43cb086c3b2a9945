//! Loading a capability library for this domain: the core's checks
//! ([`CapabilityLibrary::from_bytes`]: kind, version, indices, counts, checksum), then what only
//! the navigation domain knows: the provenance spec must be a valid spec that fits the data
//! (its ray count is the prototypes' length), every prototype and fine unit holds normalised
//! range readings in [0, 1], and a stored contact predicate fits its cells. A grid library (`provenance.producer` of the grid domain) is
//! refused here with a message that says so; [`load_any`] reads either domain's library for
//! commands that only print it.

use std::path::Path;

use anyhow::{Context, Result, bail};
use templar::library::CapabilityLibrary;
use templar_grid::spec::GridSpec;
use templar_nav::contact::ContactPredictor;
use templar_nav::experiment::ExperimentSpec;

/// `provenance.producer` of a library the grid domain trained.
const GRID_PRODUCER: &str = "templar-grid::domain";

/// Readings are normalised by the maximum range; a little slack for float rounding in the
/// symmetry mapping.
const READING_RANGE: std::ops::RangeInclusive<f32> = -1e-3..=1.0 + 1e-3;

/// A library loaded and checked for this domain, with the spec it was trained under.
#[derive(Debug, Clone)]
pub struct Loaded {
    /// The library.
    pub library: CapabilityLibrary,
    /// `provenance.spec`, when the library records one (libraries written by `templar train`
    /// and `reproduce` do).
    pub spec: Option<ExperimentSpec>,
}

/// The domain's checks of an already core-valid library; `path` names the file in errors.
pub fn check(library: CapabilityLibrary, path: &Path) -> Result<Loaded> {
    if is_grid(&library) {
        bail!(
            "{}: a grid library (provenance.producer = {GRID_PRODUCER:?}); this command reads navigation libraries (the grid's is `templar reproduce --domain grid`)",
            path.display()
        );
    }
    let dim = library.contexts.group().observation_dim();
    let spec = match library.provenance.get("spec") {
        None => None,
        Some(value) => {
            let spec: ExperimentSpec = serde_json::from_value(value.clone())
                .with_context(|| format!("{}: provenance.spec is not a spec", path.display()))?;
            spec.validate()
                .with_context(|| format!("{}: provenance.spec", path.display()))?;
            if spec.sensors.rays != dim {
                bail!(
                    "{}: provenance.spec.sensors.rays = {} but contexts.landmarks[*].prototype has {dim} entries",
                    path.display(),
                    spec.sensors.rays
                );
            }
            Some(spec)
        }
    };
    for (i, landmark) in library.contexts.landmarks().iter().enumerate() {
        let fine = landmark.fine.iter().enumerate().flat_map(|(u, f)| {
            f.iter()
                .enumerate()
                .map(move |(j, v)| (format!("fine[{u}][{j}]"), *v))
        });
        let prototype = landmark
            .prototype
            .iter()
            .enumerate()
            .map(|(j, v)| (format!("prototype[{j}]"), *v));
        if let Some((field, value)) = prototype
            .chain(fine)
            .find(|(_, v)| !READING_RANGE.contains(v))
        {
            bail!(
                "{}: contexts.landmarks[{i}].{field} = {value} is not a normalised range reading (accepted: 0..=1)",
                path.display()
            );
        }
    }
    ContactPredictor::from_library(&library).with_context(|| path.display().to_string())?;
    Ok(Loaded { library, spec })
}

/// Reads a library file and checks it ([`check`]).
pub fn load_checked(path: &Path) -> Result<Loaded> {
    let library = CapabilityLibrary::load(path)?;
    check(library, path)
}

/// Reads a library file and checks it, keeping only the library.
pub fn load(path: &Path) -> Result<CapabilityLibrary> {
    Ok(load_checked(path)?.library)
}

fn is_grid(library: &CapabilityLibrary) -> bool {
    library
        .provenance
        .get("producer")
        .and_then(serde_json::Value::as_str)
        == Some(GRID_PRODUCER)
}

/// Reads a library of either domain: a grid library is checked against its own spec (valid, and
/// its patch size is the prototypes' length), any other as [`load`] checks it.
pub fn load_any(path: &Path) -> Result<CapabilityLibrary> {
    let library = CapabilityLibrary::load(path)?;
    if !is_grid(&library) {
        return Ok(check(library, path)?.library);
    }
    if let Some(value) = library.provenance.get("spec") {
        let spec: GridSpec = serde_json::from_value(value.clone())
            .with_context(|| format!("{}: provenance.spec is not a grid spec", path.display()))?;
        spec.validate()
            .with_context(|| format!("{}: provenance.spec", path.display()))?;
    }
    let dim = library.contexts.group().observation_dim();
    if dim != templar_grid::patch::DIM {
        bail!(
            "{}: a grid library's contexts.landmarks[*].prototype has {dim} entries, the grid's patch has {}",
            path.display(),
            templar_grid::patch::DIM
        );
    }
    Ok(library)
}

/// The fields (dotted paths) where the library's training spec differs from the run's, leaving
/// out what may differ without changing what the library is (`seed`, `eval.*`).
pub fn spec_mismatch(trained: &ExperimentSpec, run: &ExperimentSpec) -> Vec<String> {
    let a = serde_json::to_value(trained).unwrap_or_default();
    let b = serde_json::to_value(run).unwrap_or_default();
    templar_nav::spec::differing_fields(&a, &b, "")
        .into_iter()
        .filter(|f| f != "seed" && !f.starts_with("eval."))
        .collect()
}
