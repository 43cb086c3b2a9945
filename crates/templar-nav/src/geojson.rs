//! Worlds as GeoJSON (RFC 7946), so shapely, QGIS or any path planner can read them.
//!
//! One `FeatureCollection`: the boundary as a `Polygon` (closed ring, counter-clockwise as the
//! RFC asks of exterior rings), each obstacle at t = 0 as a `Point` with properties
//! `{kind: "obstacle", radius}`, the start and the goal as `Point`s (`kind` "start" / "goal", with
//! the agent radius and the goal radius), and collection properties with the seed and the spec.
//! Coordinates are the world's metres, not longitude/latitude. [`read`] takes such a document
//! (or one drawn by hand) back to a world.

pub mod read;

use serde_json::{Value, json};

use crate::spec::NavSpec;
use crate::world::World;

fn point(x: f32, y: f32) -> Value {
    json!({ "type": "Point", "coordinates": [x, y] })
}

/// The world as a GeoJSON `FeatureCollection`.
pub fn world_to_geojson(world: &World, spec: &NavSpec) -> Value {
    let mut ring: Vec<Value> = world.boundary.iter().map(|p| json!([p.x, p.y])).collect();
    if let Some(first) = ring.first().cloned() {
        ring.push(first);
    }
    let mut features = vec![json!({
        "type": "Feature",
        "geometry": { "type": "Polygon", "coordinates": [ring] },
        "properties": { "kind": "boundary", "sides": world.boundary.len() },
    })];
    features.extend(world.obstacles.iter().enumerate().map(|(index, o)| {
        json!({
            "type": "Feature",
            "geometry": point(o.center.x, o.center.y),
            "properties": { "kind": "obstacle", "index": index, "radius": o.radius },
        })
    }));
    features.push(json!({
        "type": "Feature",
        "geometry": point(world.start.x, world.start.y),
        "properties": { "kind": "start", "radius": spec.agent.radius },
    }));
    features.push(json!({
        "type": "Feature",
        "geometry": point(world.goal.x, world.goal.y),
        "properties": { "kind": "goal", "radius": spec.episode.goal_radius },
    }));
    json!({
        "type": "FeatureCollection",
        "properties": {
            "seed": world.seed,
            "spec": serde_json::to_value(spec).unwrap_or(Value::Null),
        },
        "features": features,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::Disc;
    use glam::Vec2;

    #[test]
    fn feature_collection_shape() {
        let world = World {
            seed: 42,
            boundary: vec![
                Vec2::new(0.0, 0.0),
                Vec2::new(4.0, 0.0),
                Vec2::new(0.0, 4.0),
            ],
            obstacles: vec![Disc {
                center: Vec2::new(1.0, 1.0),
                radius: 0.25,
            }],
            start: Vec2::new(0.5, 0.5),
            goal: Vec2::new(2.0, 0.5),
        };
        let g = world_to_geojson(&world, &NavSpec::default());
        assert_eq!(g["type"], "FeatureCollection");
        assert_eq!(g["properties"]["seed"], 42);
        let features = g["features"].as_array().unwrap();
        assert_eq!(features.len(), 4);
        let ring = features[0]["geometry"]["coordinates"][0]
            .as_array()
            .unwrap();
        assert_eq!(ring.len(), 4);
        assert_eq!(ring[0], ring[3]);
        assert_eq!(features[1]["properties"]["kind"], "obstacle");
        assert_eq!(features[1]["properties"]["radius"], 0.25);
        assert_eq!(features[1]["geometry"]["coordinates"], json!([1.0, 1.0]));
        assert_eq!(features[2]["properties"]["kind"], "start");
        assert_eq!(features[3]["properties"]["kind"], "goal");
        assert_eq!(features[3]["geometry"]["coordinates"], json!([2.0, 0.5]));
    }
}
