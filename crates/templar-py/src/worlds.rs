//! Where an environment's world comes from: generated from a seed (as `templar world --seed`),
//! or read from the GeoJSON that `templar world --geojson` writes (as `templar episode
//! --world`), then planned once (`L*`, guidance).

use std::path::Path;
use std::sync::Arc;

use templar_nav::episode::WorldPlan;
use templar_nav::geojson::read::{self as world_file, WorldFileError};
use templar_nav::planning;
use templar_nav::spec::NavSpec;
use templar_nav::world::World;

use crate::episode::PlannedWorld;

/// Where the next world comes from.
#[derive(Debug, Clone, PartialEq)]
pub enum WorldSource {
    /// `World::generate(spec, seed)`.
    Seed(u64),
    /// A GeoJSON FeatureCollection as text; its `properties.seed` (or the given seed) seeds the
    /// obstacle walk and the dynamics noise.
    GeoJson {
        /// The document.
        text: String,
        /// The seed when the document has none.
        default_seed: u64,
    },
}

/// A world that could not be made or planned; `field` points into the GeoJSON when it is at
/// fault (`features[3].properties.radius`).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{message}")]
pub struct WorldSourceError {
    /// Where in the GeoJSON document, if there.
    pub field: String,
    /// The whole message.
    pub message: String,
}

impl WorldSourceError {
    fn new(field: impl Into<String>, error: &dyn std::error::Error) -> Self {
        Self {
            field: field.into(),
            message: crate::error_chain(error),
        }
    }
}

/// The GeoJSON's name in messages.
const DOCUMENT: &str = "options[\"world\"]";

/// Makes and plans the world of `source` under `spec`.
pub fn planned_world(
    spec: &NavSpec,
    source: &WorldSource,
) -> Result<PlannedWorld, WorldSourceError> {
    // A generated world comes with its L* (its connectivity check planned it); a file's is
    // planned here.
    let (world, optimal) = match source {
        WorldSource::Seed(seed) => {
            let (world, optimal) =
                World::generate_planned(spec, *seed).map_err(|e| WorldSourceError::new("", &e))?;
            (world, Some(optimal))
        }
        WorldSource::GeoJson { text, default_seed } => {
            // The file's own seed wins; `default_seed` seeds only a file without one (the CLI's
            // `--seed` must instead agree with a file's seed).
            let file_seeded = serde_json::from_str::<serde_json::Value>(text)
                .is_ok_and(|doc| !doc["properties"]["seed"].is_null());
            let seed = (!file_seeded).then_some(*default_seed);
            let world =
                world_file::parse(Path::new(DOCUMENT), text, seed).map_err(|e| match &e {
                    WorldFileError::Field { field, .. } => WorldSourceError::new(field.clone(), &e),
                    _ => WorldSourceError::new("", &e),
                })?;
            world
                .validate(spec)
                .map_err(|e| WorldSourceError::new("", &e))?;
            let optimal = planning::optimal_path(&world, spec.agent.radius)
                .map_err(|e| WorldSourceError::new("", &e))?;
            (world, optimal)
        }
    };
    let plan = WorldPlan::with_optimal(spec, &world, optimal)
        .map_err(|e| WorldSourceError::new("", &e))?;
    Ok(PlannedWorld {
        world: Arc::new(world),
        plan: Arc::new(plan),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use templar_nav::geojson::world_to_geojson;

    #[test]
    fn a_world_round_trips_through_geojson() {
        let spec = NavSpec::default();
        let generated = planned_world(&spec, &WorldSource::Seed(9)).unwrap();
        let text = world_to_geojson(&generated.world, &spec).to_string();
        let read = planned_world(
            &spec,
            &WorldSource::GeoJson {
                text,
                default_seed: 0,
            },
        )
        .unwrap();
        assert_eq!(read.world, generated.world);
    }

    #[test]
    fn a_bad_feature_is_named() {
        let text =
            r#"{"type": "FeatureCollection", "features": [{"properties": {"kind": "rock"}}]}"#;
        let source = WorldSource::GeoJson {
            text: text.into(),
            default_seed: 0,
        };
        let err = planned_world(&NavSpec::default(), &source).unwrap_err();
        assert_eq!(err.field, "features[0].properties.kind");
    }
}
