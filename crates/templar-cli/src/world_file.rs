//! Reading a world back from the GeoJSON that `templar world --geojson` writes, so a world can
//! be edited by hand (or drawn in QGIS) and then run: two stages, parse then validate.

use std::path::{Path, PathBuf};

use glam::Vec2;
use serde_json::Value;
use templar_nav::spec::NavSpec;
use templar_nav::world::{Disc, World, WorldError};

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

/// Parses the GeoJSON `text` of a world (stage 1: structure only, no geometry checks).
pub fn parse(path: &Path, text: &str, default_seed: u64) -> Result<World, WorldFileError> {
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
    let seed = match &doc["properties"]["seed"] {
        Value::Null => default_seed,
        v => v.as_u64().ok_or_else(|| {
            field_error(path, "properties.seed", "expected an integer in 0..=2^64-1")
        })?,
    };
    let (mut boundary, mut start, mut goal) = (None, None, None);
    let mut obstacles = Vec::new();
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
                let ring = coordinates[0].as_array().ok_or_else(|| {
                    field_error(path, at("geometry.coordinates"), "expected a polygon ring")
                })?;
                let mut vertices = ring
                    .iter()
                    .enumerate()
                    .map(|(j, v)| position(path, &at(&format!("geometry.coordinates[0][{j}]")), v))
                    .collect::<Result<Vec<_>, _>>()?;
                // GeoJSON rings repeat the first position last; worlds do not.
                if vertices.len() > 1 && vertices.first() == vertices.last() {
                    vertices.pop();
                }
                boundary = Some(vertices);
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
                obstacles.push(Disc { center, radius });
            }
            "start" => start = Some(position(path, &at("geometry.coordinates"), coordinates)?),
            "goal" => goal = Some(position(path, &at("geometry.coordinates"), coordinates)?),
            _ => {
                return Err(field_error(
                    path,
                    at("properties.kind"),
                    "expected one of \"boundary\", \"obstacle\", \"start\", \"goal\"",
                ));
            }
        }
    }
    let missing = |what: &str| field_error(path, "features", &format!("no {what} feature"));
    Ok(World {
        seed,
        boundary: boundary.ok_or_else(|| missing("boundary"))?,
        obstacles,
        start: start.ok_or_else(|| missing("start"))?,
        goal: goal.ok_or_else(|| missing("goal"))?,
    })
}

/// Reads, parses and validates a world file (stage 2: the world's own checks under `spec`,
/// connectivity included).
pub fn load(path: &Path, spec: &NavSpec, default_seed: u64) -> Result<World, WorldFileError> {
    let text = std::fs::read_to_string(path).map_err(|source| WorldFileError::Read {
        path: path.to_owned(),
        source,
    })?;
    let world = parse(path, &text, default_seed)?;
    world
        .validate(spec)
        .and_then(|()| world.validate_connected(spec))
        .map_err(|source| WorldFileError::Invalid {
            path: path.to_owned(),
            source,
        })?;
    Ok(world)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn world() -> World {
        World::generate(&NavSpec::default(), 5).unwrap()
    }

    fn text(world: &World) -> String {
        templar_nav::geojson::world_to_geojson(world, &NavSpec::default()).to_string()
    }

    #[test]
    fn round_trip_gives_the_same_world() {
        let w = world();
        let back = parse(Path::new("w.geojson"), &text(&w), 0).unwrap();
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
        let err = parse(Path::new("w.geojson"), &doc.to_string(), 0).unwrap_err();
        let msg = err.to_string();
        assert!(matches!(err, WorldFileError::Field { .. }));
        assert!(msg.contains("features[1].properties.radius"), "{msg}");
    }

    #[test]
    fn not_json_is_an_error_naming_the_file() {
        let err = parse(Path::new("w.geojson"), "{ nope", 0).unwrap_err();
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
        let err = load(&path, &NavSpec::default(), 0).unwrap_err();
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
