//! The Python face of the crate: classes and functions of `templar._core`. Errors are raised as
//! the `ValueError` subclasses of `templar.errors`, with the field path.

pub mod agent;
pub mod bench;
pub mod env;
pub mod grid;
pub mod pipeline;
pub mod spec;
pub mod vector;
pub mod world;

use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::episode::Reward;
use crate::worlds::{WorldSource, WorldSourceError};

/// The exception `class` of `templar.errors`, built with `(message, field)`.
pub fn error(py: Python<'_>, class: &str, message: &str, field: &str) -> PyErr {
    let built = py
        .import("templar.errors")
        .and_then(|m| m.getattr(class))
        .and_then(|c| c.call1((message, field)));
    match built {
        Ok(instance) => PyErr::from_value(instance),
        Err(e) => e,
    }
}

/// A world error as `templar.errors.WorldError`.
pub fn world_error(py: Python<'_>, e: &WorldSourceError) -> PyErr {
    error(py, "WorldError", &e.message, &e.field)
}

/// JSON text of a Python object (dicts, lists, numbers, strings).
pub fn to_json(value: &Bound<'_, PyAny>) -> PyResult<String> {
    let json = value.py().import("json")?;
    json.call_method1("dumps", (value,))?.extract()
}

/// A Python object from JSON text.
pub fn from_json<'py>(py: Python<'py>, text: &str) -> PyResult<Bound<'py, PyAny>> {
    py.import("json")?.call_method1("loads", (text,))
}

/// The reward from a dict of the [`Reward`] fields (absent ones keep their defaults).
pub fn reward_from(py: Python<'_>, value: Option<&Bound<'_, PyAny>>) -> PyResult<Reward> {
    parse_as(py, value, "reward", "reward")
}

/// A `what` from a dict of its schema (absent fields keep their defaults; None gives the
/// default); a bad field is raised as `SpecError` whose field path starts at `root` ("" for
/// a spec's top level, as `explore.worlds`).
pub fn parse_as<T: serde::de::DeserializeOwned + Default>(
    py: Python<'_>,
    value: Option<&Bound<'_, PyAny>>,
    what: &str,
    root: &str,
) -> PyResult<T> {
    let Some(value) = value.filter(|v| !v.is_none()) else {
        return Ok(T::default());
    };
    let text = to_json(value)?;
    let mut de = serde_json::Deserializer::from_str(&text);
    serde_path_to_error::deserialize(&mut de).map_err(|e| {
        let path = e.path().to_string();
        let field = match (path.as_str(), root) {
            (".", _) => root.to_owned(),
            (_, "") => path,
            _ => format!("{root}.{path}"),
        };
        error(
            py,
            "SpecError",
            &format!("invalid {what}: {}", e.inner()),
            &field,
        )
    })
}

/// The step-cap override, checked (at least 1).
pub fn step_cap(py: Python<'_>, max_steps: Option<usize>) -> PyResult<Option<usize>> {
    if max_steps == Some(0) {
        return Err(error(
            py,
            "SpecError",
            "max_steps must be >= 1",
            "max_steps",
        ));
    }
    Ok(max_steps)
}

/// The settings every environment takes: the spec, the reward and the step-cap override (which
/// must be at least 1), checked; the driver of one world under them.
pub fn driver_from(
    py: Python<'_>,
    spec: Option<&Bound<'_, PyAny>>,
    reward: Option<&Bound<'_, PyAny>>,
    max_steps: Option<usize>,
) -> PyResult<(
    templar_nav::experiment::ExperimentSpec,
    crate::driver::Driver,
)> {
    let spec = spec::spec_from(spec)?;
    let reward = reward_from(py, reward)?;
    let max_steps = step_cap(py, max_steps)?;
    let driver = crate::driver::Driver::new(spec.nav(), reward, max_steps);
    Ok((spec, driver))
}

/// The world of a reset: an int seed, or a GeoJSON dict (or its text).
pub fn world_source(value: &Bound<'_, PyAny>, default_seed: u64) -> PyResult<WorldSource> {
    let py = value.py();
    if let Ok(seed) = value.extract::<u64>() {
        return Ok(WorldSource::Seed(seed));
    }
    if let Ok(world) = value.cast::<world::World>() {
        let world = world.get().inner.as_ref();
        let spec = templar_nav::spec::NavSpec::default();
        let text = templar_nav::geojson::world_to_geojson(world, &spec).to_string();
        return Ok(WorldSource::GeoJson { text, default_seed });
    }
    let text = if let Ok(text) = value.extract::<String>() {
        text
    } else if value.is_instance_of::<PyDict>() {
        to_json(value)?
    } else {
        return Err(error(
            py,
            "WorldError",
            "options[\"world\"] must be a seed (int >= 0), a templar.World or a GeoJSON FeatureCollection (dict)",
            "world",
        ));
    };
    Ok(WorldSource::GeoJson { text, default_seed })
}

/// The module's contents.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<spec::Spec>()?;
    m.add_class::<env::NavCore>()?;
    m.add_class::<vector::VectorCore>()?;
    m.add_class::<grid::GridCore>()?;
    m.add_class::<pipeline::Contexts>()?;
    m.add_class::<pipeline::Library>()?;
    m.add_class::<agent::Agent>()?;
    m.add_class::<world::World>()?;
    m.add_function(wrap_pyfunction!(env::episode_world_seed, m)?)?;
    m.add_function(wrap_pyfunction!(pipeline::explore, m)?)?;
    m.add_function(wrap_pyfunction!(pipeline::fit_contexts, m)?)?;
    m.add_function(wrap_pyfunction!(pipeline::train, m)?)?;
    m.add_function(wrap_pyfunction!(pipeline::evaluate, m)?)?;
    m.add_function(wrap_pyfunction!(pipeline::merge, m)?)?;
    m.add_function(wrap_pyfunction!(agent::agent_names, m)?)?;
    m.add_function(wrap_pyfunction!(bench::rust_step_seconds, m)?)?;
    Ok(())
}
