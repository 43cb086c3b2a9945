//! Generated polygons and worlds: simple, 4..=12 sides, often non-convex, valid and connected;
//! loaded worlds with specific faults give specific errors.

use glam::Vec2;
use templar_nav::geometry;
use templar_nav::spec::NavSpec;
use templar_nav::streams;
use templar_nav::world::{self, World, WorldError};

#[test]
fn thousand_polygons_are_simple_and_often_non_convex() {
    let spec = NavSpec::default();
    let mut non_convex = 0;
    let mut sides_seen = [false; 13];
    for seed in 0..1000u64 {
        let mut rng = streams::world_stream(seed, streams::GEOMETRY);
        let polygon =
            world::random_boundary(&spec.world, 2.0 * spec.agent.radius, &mut rng).unwrap();
        assert!(
            (4..=12).contains(&polygon.len()),
            "seed {seed}: {} sides",
            polygon.len()
        );
        assert!(
            geometry::is_simple(&polygon),
            "seed {seed} not simple: {polygon:?}"
        );
        assert!(geometry::is_counter_clockwise(&polygon));
        sides_seen[polygon.len()] = true;
        if !geometry::polygon_is_convex(&polygon) {
            non_convex += 1;
        }
    }
    assert!(non_convex >= 300, "only {non_convex} / 1000 non-convex");
    assert!(sides_seen[4..=12].iter().all(|&s| s), "{sides_seen:?}");
}

#[test]
fn generated_worlds_are_valid_connected_and_varied() {
    let spec = NavSpec::default();
    let mut areas = Vec::new();
    for seed in 100..160u64 {
        let world = World::generate(&spec, seed).unwrap();
        world.validate_connected(&spec).unwrap();
        for (i, a) in world.obstacles.iter().enumerate() {
            for b in &world.obstacles[i + 1..] {
                assert!(a.center.distance(b.center) >= a.radius + b.radius);
            }
        }
        areas.push(geometry::signed_area(&world.boundary));
    }
    let (lo, hi) = areas
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(l, h), &a| (l.min(a), h.max(a)));
    assert!(
        hi > 4.0 * lo,
        "areas from {lo} to {hi}: worlds should differ considerably in size"
    );
}

fn square_world() -> World {
    let spec = NavSpec::default();
    let obstacles = (0..10)
        .map(|i| templar_nav::world::Disc {
            center: Vec2::new(1.0 + 0.8 * i as f32, 8.0),
            radius: 0.2,
        })
        .collect();
    let world = World {
        seed: 0,
        boundary: vec![
            Vec2::new(0.0, 0.0),
            Vec2::new(10.0, 0.0),
            Vec2::new(10.0, 10.0),
            Vec2::new(0.0, 10.0),
        ],
        obstacles,
        start: Vec2::new(1.0, 1.0),
        goal: Vec2::new(9.0, 1.0),
    };
    world.validate_connected(&spec).unwrap();
    world
}

#[test]
fn self_intersecting_polygon_is_a_specific_error() {
    let mut world = square_world();
    world.boundary.swap(1, 2);
    assert!(matches!(
        world.validate(&NavSpec::default()),
        Err(WorldError::SelfIntersecting(_, _))
    ));
}

#[test]
fn start_inside_a_wall_is_a_specific_error() {
    let mut world = square_world();
    world.start = Vec2::new(0.05, 5.0);
    assert_eq!(
        world.validate(&NavSpec::default()),
        Err(WorldError::StartInWall(world.start))
    );
    world.start = Vec2::new(-3.0, 5.0);
    assert_eq!(
        world.validate(&NavSpec::default()),
        Err(WorldError::StartInWall(world.start))
    );
}

#[test]
fn other_faults_are_specific_errors() {
    let spec = NavSpec::default();
    let mut world = square_world();
    world.boundary.reverse();
    assert_eq!(world.validate(&spec), Err(WorldError::Clockwise));
    let mut world = square_world();
    world.boundary.truncate(3);
    assert!(matches!(
        world.validate(&spec),
        Err(WorldError::SideCount {
            sides: 3,
            min: 4,
            max: 12
        })
    ));
    let mut world = square_world();
    world.goal = world.obstacles[2].center;
    assert_eq!(world.validate(&spec), Err(WorldError::GoalInObstacle(2)));
    let mut world = square_world();
    world.obstacles.pop();
    assert!(matches!(
        world.validate(&spec),
        Err(WorldError::ObstacleCount { count: 9, .. })
    ));
    let mut world = square_world();
    world.goal = Vec2::new(2.0, 1.0);
    assert!(matches!(
        world.validate(&spec),
        Err(WorldError::StartGoalTooClose { .. })
    ));
    let mut world = square_world();
    world.start.x = f32::NAN;
    assert!(matches!(
        world.validate(&spec),
        Err(WorldError::NotFinite(_))
    ));
}

#[test]
fn disconnected_world_is_a_specific_error() {
    let spec = NavSpec::default();
    let mut world = square_world();
    // A wall of obstacles across the room between start (y = 1) and goal (moved to y = 9).
    for (i, o) in world.obstacles.iter_mut().enumerate() {
        o.center = Vec2::new(0.5 + i as f32, 5.0);
        o.radius = 0.35;
    }
    world.goal = Vec2::new(9.0, 9.0);
    assert_eq!(
        world.validate_connected(&spec),
        Err(WorldError::Disconnected)
    );
}
