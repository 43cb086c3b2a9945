//! `templar.World`: one world (walls, obstacles at t = 0, start, goal, seed) as a Python object:
//! what `reset` puts in `info["world"]` and what the agents of `templar.agents` read.

use std::path::Path;
use std::sync::Arc;

use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use templar_nav::geojson::read as world_file;
use templar_nav::spec::NavSpec;

use super::{error, from_json, to_json};

/// One world. ``geojson()`` gives it as ``templar world --geojson`` writes it.
#[pyclass(module = "templar._core", frozen, eq)]
#[derive(Debug, Clone, PartialEq)]
pub struct World {
    /// The world.
    pub inner: Arc<templar_nav::world::World>,
}

impl World {
    /// A world from GeoJSON (a dict, or its text), structure checked only.
    pub fn from_value(value: &Bound<'_, PyAny>) -> PyResult<Self> {
        if let Ok(world) = value.cast::<World>() {
            return Ok(world.get().clone());
        }
        let py = value.py();
        let text = match value.extract::<String>() {
            Ok(text) => text,
            Err(_) => to_json(value)?,
        };
        let world = world_file::parse(Path::new("world"), &text, None)
            .map_err(|e| error(py, "WorldError", &e.to_string(), "world"))?;
        Ok(Self {
            inner: Arc::new(world),
        })
    }
}

#[pymethods]
impl World {
    /// A world from a GeoJSON dict or text (as ``templar world --geojson`` writes).
    #[staticmethod]
    fn from_geojson(geojson: &Bound<'_, PyAny>) -> PyResult<Self> {
        Self::from_value(geojson)
    }

    /// The world's seed (obstacle walk and dynamics noise derive from it).
    #[getter]
    fn seed(&self) -> u64 {
        self.inner.seed
    }

    /// The boundary polygon, counter-clockwise, one vertex per row.
    #[getter]
    fn boundary<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let rows: Vec<Vec<f32>> = self
            .inner
            .boundary
            .iter()
            .map(|p| p.to_array().to_vec())
            .collect();
        Ok(PyArray2::from_vec2(py, &rows)?)
    }

    /// The obstacles at t = 0, one row per disc: x, y, radius.
    #[getter]
    fn obstacles<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let rows: Vec<Vec<f32>> = self
            .inner
            .obstacles
            .iter()
            .map(|d| vec![d.center.x, d.center.y, d.radius])
            .collect();
        Ok(PyArray2::from_vec2(py, &rows)?)
    }

    /// Where the agent starts.
    #[getter]
    fn start<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f32>> {
        PyArray1::from_slice(py, &self.inner.start.to_array())
    }

    /// Where it must go.
    #[getter]
    fn goal<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f32>> {
        PyArray1::from_slice(py, &self.inner.goal.to_array())
    }

    /// The world as a GeoJSON dict (the agent's radius from the default spec).
    fn geojson<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let value = templar_nav::geojson::world_to_geojson(&self.inner, &NavSpec::default());
        from_json(py, &value.to_string())
    }

    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, (String,))> {
        let value = templar_nav::geojson::world_to_geojson(&slf.get().inner, &NavSpec::default());
        Ok((
            slf.get_type().getattr("from_geojson")?,
            (value.to_string(),),
        ))
    }

    fn __repr__(&self) -> String {
        format!(
            "World(seed={}, sides={})",
            self.inner.seed,
            self.inner.boundary.len()
        )
    }
}
