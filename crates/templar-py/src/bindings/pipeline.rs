//! The pipeline from Python: explore -> fit_contexts -> train -> evaluate, each the library
//! function the CLI calls, run with the GIL released.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::Arc;

use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray2};
use pyo3::prelude::*;
use serde::{Deserialize, Serialize};
use templar::context::ContextSet;
use templar::library::CapabilityLibrary;
use templar_nav::agents::registry::{self, RegistryError};
use templar_nav::eval::{self, AgentEntry, PipelineSummary};
use templar_nav::experiment::ExperimentSpec;
use templar_nav::explore::{Observations, collect_observations};
use templar_nav::perception::{PerceptionStats, learn_contexts};
use templar_nav::training::train_library;

use super::spec::{Spec, spec_from};
use super::{error, from_json, to_json};

/// A pipeline failure as `templar.errors.PipelineError` with its whole error chain.
fn pipeline_error(py: Python<'_>, stage: &str, e: &dyn std::error::Error) -> PyErr {
    let message = format!("{stage}: {}", crate::error_chain(e));
    error(py, "PipelineError", &message, "")
}

/// `spec` with `seed` replacing its master seed when given.
fn seeded(spec: Option<&Bound<'_, PyAny>>, seed: Option<u64>) -> PyResult<ExperimentSpec> {
    let mut spec = spec_from(spec)?;
    if let Some(seed) = seed {
        spec.seed = seed;
    }
    Ok(spec)
}

/// Random exploration of the spec's training worlds: the observations, one row per step
/// (`explore.worlds * explore.steps` rows of `sensors.rays` ranges), as `templar explore`.
#[pyfunction]
#[pyo3(signature = (spec = None, seed = None))]
pub fn explore<'py>(
    py: Python<'py>,
    spec: Option<&Bound<'py, PyAny>>,
    seed: Option<u64>,
) -> PyResult<Bound<'py, PyArray2<f32>>> {
    let spec = seeded(spec, seed)?;
    let observations = py
        .detach(|| collect_observations(&spec, &()))
        .map_err(|e| pipeline_error(py, "explore", &e))?;
    let rows = observations.rows();
    PyArray1::from_vec(py, observations.data).reshape([rows, observations.dim])
}

/// Landmark contexts learned from observations (GNG, skeleton, landmarks, symmetry, `tau`).
#[pyclass(module = "templar._core", frozen)]
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Contexts {
    /// The context set.
    pub contexts: ContextSet,
    /// The perception measurements (GNG size and fit, landmark counts).
    pub stats: Option<PerceptionStats>,
}

#[pymethods]
impl Contexts {
    /// Number of landmark contexts.
    fn __len__(&self) -> usize {
        self.contexts.len()
    }

    /// The unfamiliarity threshold `tau`.
    #[getter]
    fn tau(&self) -> Option<f32> {
        self.contexts.tau()
    }

    /// The landmark prototypes, one row per landmark.
    #[getter]
    fn prototypes<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let rows: Vec<Vec<f32>> = self
            .contexts
            .landmarks()
            .iter()
            .map(|l| l.prototype.clone())
            .collect();
        Ok(PyArray2::from_vec2(py, &rows)?)
    }

    /// The perception measurements as a dict (None for contexts read from a library).
    #[getter]
    fn stats<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        from_json(py, &serde_json::to_string(&self.stats).unwrap_or_default())
    }

    /// The contexts as JSON text.
    fn to_json(&self) -> String {
        serde_json::to_string(self).unwrap_or_default()
    }

    /// Contexts from [`Contexts::to_json`] text (or a CLI contexts file's text).
    #[staticmethod]
    fn from_json(py: Python<'_>, text: &str) -> PyResult<Self> {
        let value: serde_json::Value = serde_json::from_str(text)
            .map_err(|e| error(py, "LibraryError", &format!("contexts: not JSON: {e}"), ""))?;
        let stats = value
            .get("stats")
            .cloned()
            .and_then(|s| serde_json::from_value(s).ok());
        let inner = value.get("contexts").cloned().unwrap_or(value);
        let contexts: ContextSet = serde_json::from_value(inner).map_err(|e| {
            error(
                py,
                "LibraryError",
                &format!("not a context set: {e}"),
                "contexts",
            )
        })?;
        contexts.validate().map_err(|e| {
            error(
                py,
                "LibraryError",
                &format!("inconsistent context set: {e}"),
                "contexts",
            )
        })?;
        Ok(Self { contexts, stats })
    }

    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, (String,))> {
        Ok((slf.get_type().getattr("from_json")?, (slf.get().to_json(),)))
    }

    fn __repr__(&self) -> String {
        format!(
            "Contexts(landmarks={}, tau={:?})",
            self.contexts.len(),
            self.contexts.tau()
        )
    }
}

/// Contexts from observations (`rows x sensors.rays`, float32) under the spec's `gng` and
/// `contexts` parameters, as `templar contexts`.
#[pyfunction]
#[pyo3(signature = (observations, params = None, seed = None))]
pub fn fit_contexts(
    py: Python<'_>,
    observations: PyReadonlyArray2<'_, f32>,
    params: Option<&Bound<'_, PyAny>>,
    seed: Option<u64>,
) -> PyResult<Contexts> {
    let spec = seeded(params, seed)?;
    let view = observations.as_array();
    let dim = view.shape()[1];
    let observations = Observations {
        data: view.iter().copied().collect(),
        dim,
        worlds: spec.explore.worlds,
    };
    let perception = py
        .detach(|| learn_contexts(&spec, &observations))
        .map_err(|e| pipeline_error(py, "contexts", &e))?;
    Ok(Contexts {
        contexts: perception.contexts,
        stats: Some(perception.stats),
    })
}

/// A capability library (the CLI's `library.json`).
#[pyclass(module = "templar._core", frozen)]
#[derive(Debug, Clone)]
pub struct Library {
    /// The library, shared with the agents built from it.
    pub inner: Arc<CapabilityLibrary>,
}

/// `spec` when given, else the spec `library` was trained under, else the paper's.
pub fn spec_or_library(
    spec: Option<&Bound<'_, PyAny>>,
    library: Option<&Library>,
) -> PyResult<ExperimentSpec> {
    match (
        spec.filter(|s| !s.is_none()),
        library.and_then(Library::spec),
    ) {
        (None, Some(trained)) => Ok(trained),
        (given, _) => spec_from(given),
    }
}

impl Library {
    /// The spec the library was trained under (its provenance), if it holds one.
    pub fn spec(&self) -> Option<ExperimentSpec> {
        serde_json::from_value(self.inner.provenance.get("spec")?.clone()).ok()
    }
}

fn library_error(py: Python<'_>, e: &dyn std::error::Error) -> PyErr {
    error(py, "LibraryError", &crate::error_chain(e), "")
}

#[pymethods]
impl Library {
    /// Reads a library file (as `templar eval --library`), checking its version and contents.
    #[staticmethod]
    fn load(py: Python<'_>, path: PathBuf) -> PyResult<Self> {
        CapabilityLibrary::load(&path)
            .map(|l| Self { inner: Arc::new(l) })
            .map_err(|e| library_error(py, &e))
    }

    /// Writes the library atomically; an existing file is replaced only with `force`.
    #[pyo3(signature = (path, force = false))]
    fn save(&self, py: Python<'_>, path: PathBuf, force: bool) -> PyResult<()> {
        self.inner
            .save(&path, force)
            .map_err(|e| library_error(py, &e))
    }

    /// The library file's bytes.
    fn to_bytes(&self, py: Python<'_>) -> PyResult<Vec<u8>> {
        self.inner.to_bytes().map_err(|e| library_error(py, &e))
    }

    /// A library from a file's bytes.
    #[staticmethod]
    fn from_bytes(py: Python<'_>, data: Vec<u8>) -> PyResult<Self> {
        CapabilityLibrary::from_bytes(&data, std::path::Path::new("<bytes>"))
            .map(|l| Self { inner: Arc::new(l) })
            .map_err(|e| library_error(py, &e))
    }

    /// The capabilities as plain records: id, context, predicate, delta, robustness,
    /// evaluation and training statistics (the policy tables left out).
    #[getter]
    fn capabilities<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let names = &self.inner.predicates;
        let records: Vec<serde_json::Value> = self
            .inner
            .capabilities
            .capabilities()
            .iter()
            .enumerate()
            .map(|(id, c)| {
                let mut record = serde_json::to_value(c).unwrap_or_default();
                if let Some(map) = record.as_object_mut() {
                    map.remove("policy");
                    map.insert("id".into(), id.into());
                    map.insert("delta".into(), c.robustness.delta().into());
                    let name = serde_json::to_value(c.predicate)
                        .ok()
                        .and_then(|p| p.as_u64())
                        .and_then(|p| names.get(p as usize).cloned());
                    if let Some(name) = name {
                        map.insert("predicate_name".into(), name.into());
                    }
                }
                record
            })
            .collect();
        from_json(py, &serde_json::to_string(&records).unwrap_or_default())
    }

    /// The landmark contexts the library acts in.
    #[getter]
    fn contexts(&self) -> Contexts {
        Contexts {
            contexts: self.inner.contexts.clone(),
            stats: None,
        }
    }

    /// The provenance (spec, seeds, counts) as a dict.
    #[getter]
    fn provenance<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        from_json(py, &self.inner.provenance.to_string())
    }

    /// The spec the library was trained under.
    #[getter(spec)]
    fn py_spec(&self) -> Option<Spec> {
        self.spec().map(|inner| Spec { inner })
    }

    fn __len__(&self) -> usize {
        self.inner.capabilities.capabilities().len()
    }

    fn __reduce__<'py>(
        slf: &Bound<'py, Self>,
    ) -> PyResult<(Bound<'py, PyAny>, (Bound<'py, pyo3::types::PyBytes>,))> {
        let bytes = slf.get().to_bytes(slf.py())?;
        let bytes = pyo3::types::PyBytes::new(slf.py(), &bytes);
        Ok((slf.get_type().getattr("from_bytes")?, (bytes,)))
    }

    fn __repr__(&self) -> String {
        format!(
            "Library(contexts={}, capabilities={})",
            self.inner.contexts.len(),
            self.__len__()
        )
    }
}

/// Capabilities learned for `contexts` in the spec's training worlds, rated in fresh worlds,
/// and their complex, as `templar train`.
#[pyfunction]
#[pyo3(signature = (contexts, spec = None, seed = None))]
pub fn train(
    py: Python<'_>,
    contexts: &Contexts,
    spec: Option<&Bound<'_, PyAny>>,
    seed: Option<u64>,
) -> PyResult<Library> {
    let spec = seeded(spec, seed)?;
    let trained = py
        .detach(|| train_library(&spec, &contexts.contexts, &()))
        .map_err(|e| pipeline_error(py, "train", &e))?;
    Ok(Library {
        inner: Arc::new(trained.library),
    })
}

/// The evaluation of `agents` on `worlds` fresh test worlds: what `summary.json` holds, with
/// `episodes` (one record per world and agent, as `episodes.jsonl`) and `timings`. With
/// `shard = (k, n)` only the k-th of n contiguous slices of the test worlds (as `templar eval
/// --shard K/N`), and a `shard` record; [`merge`] joins the n results.
#[pyfunction]
#[pyo3(signature = (library = None, agents = None, worlds = None, seed = None, spec = None, shard = None))]
pub fn evaluate<'py>(
    py: Python<'py>,
    library: Option<&Library>,
    agents: Option<Vec<String>>,
    worlds: Option<usize>,
    seed: Option<u64>,
    spec: Option<&Bound<'py, PyAny>>,
    shard: Option<(usize, usize)>,
) -> PyResult<Bound<'py, PyAny>> {
    let mut spec = spec_or_library(spec, library)?;
    if let Some(seed) = seed {
        spec.seed = seed;
    }
    if let Some(worlds) = worlds {
        if worlds == 0 {
            return Err(error(py, "SpecError", "worlds must be >= 1", "eval.worlds"));
        }
        spec.eval.worlds = worlds;
    }
    let indices = shard_range(py, spec.eval.worlds, shard)?;
    let names = agents.unwrap_or_else(|| spec.eval.agents.clone());
    let shared = library.map(|l| Arc::clone(&l.inner));
    let mut entries = Vec::new();
    for name in &names {
        if name == eval::OPTIMAL {
            entries.push(AgentEntry::new(name, None));
            continue;
        }
        registry::build(name, &spec, shared.as_ref()).map_err(|e| agent_error(py, &e))?;
        entries.push(AgentEntry::new(name, shared.clone()));
    }
    let evaluation = py
        .detach(|| eval::evaluate_worlds(&spec, &entries, indices.clone(), &|| {}))
        .map_err(|e| pipeline_error(py, "evaluate", &e))?;
    let pipeline = PipelineSummary {
        landmarks: library.map(|l| l.inner.contexts.len()),
        capabilities: library.map(|l| l.inner.capabilities.capabilities().len()),
        ..PipelineSummary::default()
    };
    let mut value = evaluation_record(&spec, &evaluation, pipeline);
    if let (Some((k, n)), Some(map)) = (shard, value.as_object_mut()) {
        let record = serde_json::json!({"k": k, "n": n, "worlds": [indices.start, indices.end]});
        map.insert("shard".into(), record);
    }
    from_json(py, &value.to_string())
}

/// The test worlds of shard `(k, n)` among `worlds` (all of them without a shard), refused as
/// `templar eval --shard` refuses: `1 <= k <= n <= worlds`.
fn shard_range(
    py: Python<'_>,
    worlds: usize,
    shard: Option<(usize, usize)>,
) -> PyResult<std::ops::Range<usize>> {
    let Some((k, n)) = shard else {
        return Ok(0..worlds);
    };
    if k == 0 || k > n {
        let message = format!("shard ({k}, {n}): k must be in 1..=n");
        return Err(error(py, "SpecError", &message, "shard"));
    }
    if n > worlds {
        let message = format!("shard ({k}, {n}): more shards than the {worlds} test worlds");
        return Err(error(py, "SpecError", &message, "shard"));
    }
    Ok(eval::shard_worlds(worlds, k, n))
}

/// What [`evaluate`] returns: the summary with the episodes and timings.
fn evaluation_record(
    spec: &ExperimentSpec,
    evaluation: &eval::Evaluation,
    pipeline: PipelineSummary,
) -> serde_json::Value {
    let stages = BTreeMap::from([("evaluate".to_owned(), evaluation.seconds)]);
    let summary = eval::summarise(spec, evaluation, pipeline, stages);
    let mut value = serde_json::to_value(&summary).unwrap_or_default();
    if let Some(map) = value.as_object_mut() {
        map.insert(
            "episodes".into(),
            serde_json::to_value(&evaluation.episodes).unwrap_or_default(),
        );
        let timings: serde_json::Value =
            serde_json::from_str(&evaluation.timings_json()).unwrap_or_default();
        map.insert("timings".into(), timings);
    }
    value
}

/// One result of `evaluate(..., shard=(k, n))`, read back.
struct ShardResult {
    k: usize,
    n: usize,
    summary: eval::Summary,
    evaluation: eval::Evaluation,
}

/// Parses a shard's result dict; `at` names it in errors.
fn shard_result(value: serde_json::Value, at: &str) -> Result<ShardResult, String> {
    let field =
        |name: &str| format!("{at}: no valid \"{name}\" (not a result of evaluate(shard=...))");
    let shard = &value["shard"];
    let (Some(k), Some(n)) = (shard["k"].as_u64(), shard["n"].as_u64()) else {
        return Err(field("shard"));
    };
    let episodes =
        serde_json::from_value(value["episodes"].clone()).map_err(|_| field("episodes"))?;
    let timings =
        serde_json::from_value(value["timings"]["agents"].clone()).map_err(|_| field("timings"))?;
    let seconds = value["timings"]["evaluation_seconds"]
        .as_f64()
        .unwrap_or(0.0);
    let summary: eval::Summary = serde_json::from_value(value).map_err(|e| format!("{at}: {e}"))?;
    let evaluation = eval::Evaluation::from_parts(&summary, episodes, timings, seconds);
    Ok(ShardResult {
        k: k as usize,
        n: n as usize,
        summary,
        evaluation,
    })
}

/// Refuses shards that are not the n slices of one evaluation; sorts them by k.
fn check_shards(shards: &mut [ShardResult]) -> Result<(), String> {
    shards.sort_by_key(|s| s.k);
    let first = &shards[0];
    for s in shards.iter() {
        if s.summary.spec != first.summary.spec {
            return Err(format!("shards {} and {} of different specs", first.k, s.k));
        }
        if s.summary.agent_order != first.summary.agent_order {
            return Err(format!(
                "shards {} and {} evaluated different agents",
                first.k, s.k
            ));
        }
    }
    let n = first.n;
    let ks: Vec<usize> = shards.iter().map(|s| s.k).collect();
    if shards.iter().any(|s| s.n != n) || ks != (1..=n).collect::<Vec<_>>() {
        return Err(format!("shards {ks:?} are not each of 1..={n} once"));
    }
    Ok(())
}

/// The results of `evaluate(..., shard=(k, n))` for every k as the unsharded result: the
/// episodes in world order and every figure recomputed from them, as `templar merge`.
#[pyfunction]
pub fn merge<'py>(py: Python<'py>, shards: Vec<Bound<'py, PyAny>>) -> PyResult<Bound<'py, PyAny>> {
    let refuse =
        |message: String| error(py, "PipelineError", &format!("merge: {message}"), "shards");
    if shards.is_empty() {
        return Err(refuse("no shards".into()));
    }
    let mut results = Vec::new();
    for (i, shard) in shards.iter().enumerate() {
        let value: serde_json::Value = serde_json::from_str(&to_json(shard)?)
            .map_err(|e| refuse(format!("shards[{i}]: {e}")))?;
        results.push(shard_result(value, &format!("shards[{i}]")).map_err(refuse)?);
    }
    check_shards(&mut results).map_err(refuse)?;
    let first = &results[0].summary;
    let spec = first.spec.clone();
    let pipeline = PipelineSummary {
        gng: first.gng,
        landmarks: first.landmarks,
        capabilities: first.capabilities,
    };
    let order = first.agent_order.clone();
    let evaluation =
        eval::Evaluation::concat(order, results.into_iter().map(|s| s.evaluation).collect());
    from_json(
        py,
        &evaluation_record(&spec, &evaluation, pipeline).to_string(),
    )
}

/// An agent that could not be built, as `templar.errors.AgentError`.
pub fn agent_error(py: Python<'_>, e: &RegistryError) -> PyErr {
    error(py, "AgentError", &e.to_string(), "agents")
}
