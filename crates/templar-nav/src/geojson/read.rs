//! Reading a world back from the GeoJSON that `templar world --geojson` writes, so a world can
//! be edited by hand (or drawn in QGIS) and then run: two stages, parse then validate.
//!
//! Strict on structure: exactly one boundary (a closed ring, matching its `sides` property when
//! present), one start and one goal, obstacle `index` properties unique. The collection's
//! `properties.seed` seeds the obstacles' motion; without it `--seed` does, else 0 with a
//! warning, and `--seed` contradicting it is refused. An embedded `properties.spec` must be a
//! valid spec; the world runs under the run's spec, with a warning naming the fields where the
//! two differ.

use std::path::{Path, PathBuf};

use crate::spec::{NavSpec, differing_fields};
use crate::world::{Disc, World, WorldError};
use glam::Vec2;
use serde_json::Value;

/// Why a world file was rejected: a usage error (exit code 2), always naming the file.
#[derive(Debug, thiserror::Error)]
pub enum WorldFileError {
    /// The file could not be read.
    #[error("cannot read world file {}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// Not JSON.
    #[error("world file {} is not JSON: {source}", path.display())]
    Json {
        /// The file.
        path: PathBuf,
        /// The parser's error (with line and column).
        source: serde_json::Error,
    },
    /// JSON, but not a world: `field` says where (`features[3].properties.radius`).
    #[error("world file {}: `{field}`: {problem}", path.display())]
    Field {
        /// The file.
        path: PathBuf,
        /// Where in the document.
        field: String,
        /// What is wrong there.
        problem: String,
    },
    /// A world, but not a valid one under the spec (self-intersecting, start in a wall...).
    #[error("world file {}", path.display())]
    Invalid {
        /// The file.
        path: PathBuf,
        /// What the validation found.
        #[source]
        source: WorldError,
    },
}

fn field_error(path: &Path, field: impl Into<String>, problem: &str) -> WorldFileError {
    WorldFileError::Field {
        path: path.to_owned(),
        field: field.into(),
        problem: problem.to_owned(),
    }
}

fn position(path: &Path, field: &str, value: &Value) -> Result<Vec2, WorldFileError> {
    let pair = value
        .as_array()
        .filter(|a| a.len() >= 2)
        .and_then(|a| Some(Vec2::new(a[0].as_f64()? as f32, a[1].as_f64()? as f32)))
        .ok_or_else(|| field_error(path, field, "expected a position [x, y] of numbers"))?;
    if pair.is_finite() {
        Ok(pair)
    } else {
        Err(field_error(path, field, "coordinates must be finite"))
    }
}

/// The seed a world file's world gets, and the note to print about it.
///
/// The file's `properties.seed` is the world's seed (it drives the obstacles' motion). A file
/// without one (drawn by hand) takes `--seed`, or 0 with a warning. `--seed` together with a
/// file that has a different seed is refused: the two would name different worlds.
fn world_seed(path: &Path, doc: &Value, cli_seed: Option<u64>) -> Result<Seeded, WorldFileError> {
    let file_seed = match &doc["properties"]["seed"] {
        Value::Null => None,
        v => Some(v.as_u64().ok_or_else(|| {
            field_error(path, "properties.seed", "expected an integer in 0..=2^64-1")
        })?),
    };
    match (file_seed, cli_seed) {
        (Some(f), Some(c)) if f != c => Err(field_error(
            path,
            "properties.seed",
            &format!(
                "the file's seed {f} conflicts with --seed {c} (drop --seed, or edit the file)"
            ),
        )),
        (Some(seed), _) | (None, Some(seed)) => Ok(Seeded {
            seed,
            warning: None,
        }),
        (None, None) => Ok(Seeded {
            seed: 0,
            warning: Some(format!(
                "world file {}: no properties.seed; the obstacles move with seed 0 (pass --seed to choose)",
                path.display()
            )),
        }),
    }
}

struct Seeded {
    seed: u64,
    warning: Option<String>,
}

/// A world read from a file, with what the reader should be told about it.
#[derive(Debug, Clone)]
pub struct Loaded {
    /// The world.
    pub world: World,
    /// Things that are accepted but worth a line on stderr (a missing seed, an embedded spec
    /// that differs from the run's).
    pub warnings: Vec<String>,
}

/// The embedded `properties.spec` (as `templar world --geojson` writes it), checked: it must be
/// a valid spec; where it differs from the run's `spec` the world is still run under the run's
/// spec, with a warning naming the fields.
fn embedded_spec(
    path: &Path,
    doc: &Value,
    spec: &NavSpec,
) -> Result<Option<String>, WorldFileError> {
    let value = &doc["properties"]["spec"];
    if value.is_null() {
        return Ok(None);
    }
    let embedded: NavSpec = serde_json::from_value(value.clone())
        .map_err(|e| field_error(path, "properties.spec", &e.to_string()))?;
    embedded
        .validate()
        .map_err(|e| field_error(path, "properties.spec", &e.to_string()))?;
    let differing = differing_fields(
        &serde_json::to_value(&embedded).unwrap_or(Value::Null),
        &serde_json::to_value(spec).unwrap_or(Value::Null),
        "",
    );
    if differing.is_empty() {
        return Ok(None);
    }
    Ok(Some(format!(
        "world file {}: its properties.spec differs from this run's spec in {}; running under this run's spec",
        path.display(),
        differing.join(", ")
    )))
}

/// The boundary ring: closed (first position repeated last, as RFC 7946 asks), returned open;
/// `sides`, when present, must count its vertices.
fn boundary_ring(path: &Path, i: usize, feature: &Value) -> Result<Vec<Vec2>, WorldFileError> {
    let at = |rest: &str| format!("features[{i}].{rest}");
    let ring = feature["geometry"]["coordinates"][0]
        .as_array()
        .ok_or_else(|| field_error(path, at("geometry.coordinates"), "expected a polygon ring"))?;
    let mut vertices = ring
        .iter()
        .enumerate()
        .map(|(j, v)| position(path, &at(&format!("geometry.coordinates[0][{j}]")), v))
        .collect::<Result<Vec<_>, _>>()?;
    if vertices.len() < 4 || vertices.first() != vertices.last() {
        return Err(field_error(
            path,
            at("geometry.coordinates[0]"),
            "expected a closed ring: at least 4 positions, the last equal to the first",
        ));
    }
    vertices.pop();
    match &feature["properties"]["sides"] {
        Value::Null => {}
        v if v.as_u64() == Some(vertices.len() as u64) => {}
        v => {
            return Err(field_error(
                path,
                at("properties.sides"),
                &format!("is {v} but the ring has {} vertices", vertices.len()),
            ));
        }
    }
    Ok(vertices)
}

/// Puts `value` into `slot`, refusing a second feature of the same kind.
fn once<T>(
    path: &Path,
    i: usize,
    slot: &mut Option<T>,
    kind: &str,
    value: T,
) -> Result<(), WorldFileError> {
    if slot.is_some() {
        return Err(field_error(
            path,
            format!("features[{i}]"),
            &format!("a second {kind} feature (a world has exactly one)"),
        ));
    }
    *slot = Some(value);
    Ok(())
}

/// Parses the GeoJSON `text` of a world (stage 1: structure only, no geometry checks);
/// `cli_seed` is `--seed`: it seeds a file without `properties.seed` and must agree with one
/// that has it.
pub fn parse(path: &Path, text: &str, cli_seed: Option<u64>) -> Result<World, WorldFileError> {
    parse_with(path, text, cli_seed).map(|(world, _)| world)
}

fn parse_with(
    path: &Path,
    text: &str,
    cli_seed: Option<u64>,
) -> Result<(World, Option<String>), WorldFileError> {
    let doc: Value = serde_json::from_str(text).map_err(|source| WorldFileError::Json {
        path: path.to_owned(),
        source,
    })?;
    if doc["type"] != "FeatureCollection" {
        return Err(field_error(path, "type", "expected \"FeatureCollection\""));
    }
    let features = doc["features"]
        .as_array()
        .ok_or_else(|| field_error(path, "features", "expected an array of features"))?;
    let seeded = world_seed(path, &doc, cli_seed)?;
    let (mut boundary, mut start, mut goal) = (None, None, None);
    // Obstacles by their `index` property when given (so a reordered file keeps its numbering),
    // else in file order; each index at most once.
    let mut obstacles: Vec<(u64, Disc)> = Vec::new();
    for (i, feature) in features.iter().enumerate() {
        let at = |rest: &str| format!("features[{i}].{rest}");
        let kind = feature["properties"]["kind"].as_str().ok_or_else(|| {
            field_error(
                path,
                at("properties.kind"),
                "expected one of \"boundary\", \"obstacle\", \"start\", \"goal\"",
            )
        })?;
        let coordinates = &feature["geometry"]["coordinates"];
        match kind {
            "boundary" => {
                let ring = boundary_ring(path, i, feature)?;
                once(path, i, &mut boundary, kind, ring)?;
            }
            "obstacle" => {
                let center = position(path, &at("geometry.coordinates"), coordinates)?;
                let radius = feature["properties"]["radius"]
                    .as_f64()
                    .map(|r| r as f32)
                    .filter(|r| r.is_finite() && *r > 0.0)
                    .ok_or_else(|| {
                        field_error(path, at("properties.radius"), "expected a number > 0")
                    })?;
                let index = match &feature["properties"]["index"] {
                    Value::Null => obstacles.len() as u64,
                    v => v.as_u64().ok_or_else(|| {
                        field_error(path, at("properties.index"), "expected an integer >= 0")
                    })?,
                };
                if obstacles.iter().any(|(j, _)| *j == index) {
                    return Err(field_error(
                        path,
                        at("properties.index"),
                        &format!("obstacle index {index} appears twice"),
                    ));
                }
                obstacles.push((index, Disc { center, radius }));
            }
            "start" => {
                let p = position(path, &at("geometry.coordinates"), coordinates)?;
                once(path, i, &mut start, kind, p)?;
            }
            "goal" => {
                let p = position(path, &at("geometry.coordinates"), coordinates)?;
                once(path, i, &mut goal, kind, p)?;
            }
            _ => {
                return Err(field_error(
                    path,
                    at("properties.kind"),
                    "expected one of \"boundary\", \"obstacle\", \"start\", \"goal\"",
                ));
            }
        }
    }
    obstacles.sort_by_key(|(index, _)| *index);
    let missing = |what: &str| field_error(path, "features", &format!("no {what} feature"));
    let world = World {
        seed: seeded.seed,
        boundary: boundary.ok_or_else(|| missing("boundary"))?,
        obstacles: obstacles.into_iter().map(|(_, o)| o).collect(),
        start: start.ok_or_else(|| missing("start"))?,
        goal: goal.ok_or_else(|| missing("goal"))?,
    };
    Ok((world, seeded.warning))
}

/// Parses `text` and checks the world's geometry under `spec` ([`World::validate`]) and the
/// embedded spec; everything [`load`] does except reading the file and the connectivity check
/// (the planner's), so the fuzzer can call it.
pub fn from_str(path: &Path, text: &str, spec: &NavSpec) -> Result<Loaded, WorldFileError> {
    from_str_seeded(path, text, spec, None)
}

fn from_str_seeded(
    path: &Path,
    text: &str,
    spec: &NavSpec,
    cli_seed: Option<u64>,
) -> Result<Loaded, WorldFileError> {
    let (world, seed_warning) = parse_with(path, text, cli_seed)?;
    let doc: Value = serde_json::from_str(text).map_err(|source| WorldFileError::Json {
        path: path.to_owned(),
        source,
    })?;
    let spec_warning = embedded_spec(path, &doc, spec)?;
    world
        .validate(spec)
        .map_err(|source| WorldFileError::Invalid {
            path: path.to_owned(),
            source,
        })?;
    Ok(Loaded {
        world,
        warnings: seed_warning.into_iter().chain(spec_warning).collect(),
    })
}

/// Reads, parses and validates a world file (stage 2: the world's own checks under `spec`,
/// connectivity included); `cli_seed` is `--seed`.
pub fn load(path: &Path, spec: &NavSpec, cli_seed: Option<u64>) -> Result<Loaded, WorldFileError> {
    let text = std::fs::read_to_string(path).map_err(|source| WorldFileError::Read {
        path: path.to_owned(),
        source,
    })?;
    let loaded = from_str_seeded(path, &text, spec, cli_seed)?;
    loaded
        .world
        .validate_connected(spec)
        .map_err(|source| WorldFileError::Invalid {
            path: path.to_owned(),
            source,
        })?;
    Ok(loaded)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn world() -> World {
        World::generate(&NavSpec::default(), 5).unwrap()
    }

    fn text(world: &World) -> String {
        super::super::world_to_geojson(world, &NavSpec::default()).to_string()
    }

    #[test]
    fn round_trip_gives_the_same_world() {
        let w = world();
        let back = parse(Path::new("w.geojson"), &text(&w), None).unwrap();
        assert_eq!(back.seed, w.seed);
        assert_eq!(back.boundary, w.boundary);
        assert_eq!(back.obstacles, w.obstacles);
        assert_eq!((back.start, back.goal), (w.start, w.goal));
    }

    #[test]
    fn missing_radius_names_the_feature() {
        let w = world();
        let mut doc: Value = serde_json::from_str(&text(&w)).unwrap();
        doc["features"][1]["properties"]
            .as_object_mut()
            .unwrap()
            .remove("radius");
        let err = parse(Path::new("w.geojson"), &doc.to_string(), None).unwrap_err();
        let msg = err.to_string();
        assert!(matches!(err, WorldFileError::Field { .. }));
        assert!(msg.contains("features[1].properties.radius"), "{msg}");
    }

    #[test]
    fn not_json_is_an_error_naming_the_file() {
        let err = parse(Path::new("w.geojson"), "{ nope", None).unwrap_err();
        assert!(matches!(err, WorldFileError::Json { .. }));
        assert!(err.to_string().contains("w.geojson"));
    }

    #[test]
    fn start_moved_outside_fails_validation() {
        let dir = tempfile::tempdir().unwrap();
        let mut w = world();
        w.start = Vec2::new(1e4, 1e4);
        let path = dir.path().join("w.geojson");
        std::fs::write(&path, text(&w)).unwrap();
        let err = load(&path, &NavSpec::default(), None).unwrap_err();
        assert!(
            matches!(
                err,
                WorldFileError::Invalid {
                    source: WorldError::StartInWall(_),
                    ..
                }
            ),
            "{err:?}"
        );
    }
}
