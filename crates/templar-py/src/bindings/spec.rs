//! `templar.Spec`: an experiment spec (the TOML file's schema) as a Python object.

use pyo3::prelude::*;
use pyo3::types::PyDict;
use templar_nav::experiment::ExperimentSpec;

use super::{error, from_json, to_json};
use crate::spec::{SpecFieldError, parse_spec};

/// An experiment spec: every parameter of a run, with the paper's values as defaults.
///
/// Built from a dict of the TOML file's schema (`{"world": {"sides_max": 8}, "seed": 3}`);
/// absent fields keep their defaults. A bad field raises `templar.errors.SpecError` naming its
/// path.
#[pyclass(module = "templar._core", frozen, eq)]
#[derive(Debug, Clone, PartialEq)]
pub struct Spec {
    /// The parsed, validated spec.
    pub inner: ExperimentSpec,
}

/// The spec error as `templar.errors.SpecError`.
pub fn spec_error(py: Python<'_>, e: &SpecFieldError) -> PyErr {
    error(py, "SpecError", &e.message, &e.field)
}

/// A spec from `None` (defaults), a `Spec`, a dict, or JSON text.
pub fn spec_from(value: Option<&Bound<'_, PyAny>>) -> PyResult<ExperimentSpec> {
    let Some(value) = value.filter(|v| !v.is_none()) else {
        return Ok(ExperimentSpec::default());
    };
    let py = value.py();
    if let Ok(spec) = value.cast::<Spec>() {
        return Ok(spec.get().inner.clone());
    }
    let text = if value.is_instance_of::<PyDict>() {
        to_json(value)?
    } else if let Ok(text) = value.extract::<String>() {
        text
    } else {
        return Err(error(
            py,
            "SpecError",
            "a spec must be a dict, a Spec or None",
            "",
        ));
    };
    parse_spec(&text).map_err(|e| spec_error(py, &e))
}

#[pymethods]
impl Spec {
    #[new]
    #[pyo3(signature = (spec = None))]
    fn new(spec: Option<&Bound<'_, PyAny>>) -> PyResult<Self> {
        Ok(Self {
            inner: spec_from(spec)?,
        })
    }

    /// The spec of a TOML file's text (the file `--config` reads).
    #[staticmethod]
    fn from_toml(py: Python<'_>, text: &str) -> PyResult<Self> {
        ExperimentSpec::from_toml_str(text)
            .map(|inner| Self { inner })
            .map_err(|e| error(py, "SpecError", &e.to_string(), ""))
    }

    /// The small pipeline of `reproduce --quick` with the other fields of this spec.
    fn quick(&self) -> Self {
        Self {
            inner: self.inner.clone().quick(),
        }
    }

    /// The master seed.
    #[getter]
    fn seed(&self) -> u64 {
        self.inner.seed
    }

    /// Every field as a dict of the TOML file's schema.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        from_json(py, &self.to_json())
    }

    /// Every field as JSON text.
    fn to_json(&self) -> String {
        serde_json::to_string(&self.inner).unwrap_or_default()
    }

    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, (String,))> {
        let class = slf.get_type().into_any();
        Ok((class, (slf.get().to_json(),)))
    }

    fn __repr__(&self) -> String {
        format!("Spec(seed={})", self.inner.seed)
    }
}
