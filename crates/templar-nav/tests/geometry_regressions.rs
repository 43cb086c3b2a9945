//! One regression test per fixed geometry bug, named after what broke.

use templar_nav::episode::WorldPlan;
use templar_nav::eval::{test_world, test_world_seed};
use templar_nav::experiment::ExperimentSpec;
use templar_nav::planning::{Guidance, grid, optimal_path, snapshot_mesh};
use templar_nav::spec::NavSpec;
use templar_nav::world::{Disc, World, WorldError};

/// `templar eval --agents optimal --worlds 20` with `[agent] radius = 0.3` never finished: the
/// constrained Delaunay triangulation under polyanya looped on the overlapping
/// configuration-space shapes of test world 19 (seed 2012).
#[test]
fn radius_0_3_eval_world_19_of_seed_2012_no_longer_hangs() {
    let mut spec = ExperimentSpec::default();
    assert_eq!(spec.seed, 2012);
    spec.agent.radius = 0.3;
    let (world, plan) = test_world(&spec, 19).expect("test world 19 generates and plans");
    assert_eq!(world.seed, test_world_seed(&spec, 19));
    let optimal = plan.optimal.expect("generated worlds are connected");
    // At least the straight line, and a path of corners that adds up.
    assert!(optimal.length >= world.start.distance(world.goal) - 1e-4);
    let legs: f32 = optimal.points.windows(2).map(|w| w[0].distance(w[1])).sum();
    assert!((legs - optimal.length).abs() <= 1e-3 * optimal.length);
}

/// The first 20 test worlds at radius 0.3 (the whole failing command) all plan.
#[test]
fn radius_0_3_first_twenty_eval_worlds_plan() {
    let mut spec = ExperimentSpec::default();
    spec.agent.radius = 0.3;
    for index in 0..20 {
        test_world(&spec, index).unwrap_or_else(|e| panic!("world {index}: {e}"));
    }
}

fn scaled(world: &World, factor: f32) -> World {
    World {
        seed: world.seed,
        boundary: world.boundary.iter().map(|&p| p * factor).collect(),
        obstacles: world
            .obstacles
            .iter()
            .map(|o| Disc {
                center: o.center * factor,
                radius: o.radius,
            })
            .collect(),
        start: world.start * factor,
        goal: world.goal * factor,
    }
}

/// A world file scaled 1e5x (about 660 km across) made `episode --agent replan --world FILE`
/// run for hours: it passed validation, and every per-world cost grows with the size. It is
/// now refused by the size limit of generated worlds, before any planning.
#[test]
fn world_scaled_1e5_is_refused_as_too_large() {
    let spec = NavSpec::default();
    let world = World::generate(&spec, 7).unwrap();
    world.validate(&spec).unwrap();
    let huge = scaled(&world, 1e5);
    match huge.validate(&spec) {
        Err(WorldError::TooLarge {
            diameter,
            max,
            scale_max,
        }) => {
            assert!(diameter > 1e5, "{diameter}");
            assert_eq!(max, 2.0 * spec.world.scale_max);
            assert_eq!(scale_max, spec.world.scale_max);
        }
        other => panic!("{other:?}"),
    }
    let message = huge.validate(&spec).unwrap_err().to_string();
    assert!(message.contains("world.scale_max"), "{message}");
    // Connectivity validation refuses it the same way (it validates first).
    assert!(matches!(
        huge.validate_connected(&spec),
        Err(WorldError::TooLarge { .. })
    ));
}

/// Even planned directly (no validation), the 1e5x world is bounded and right: the navmesh
/// grid scales with the world, so `L*` comes back, at least the straight line and at most the
/// original `L*` scaled (that path, scaled, stays clear of the walls and of the obstacles,
/// whose radii were not scaled).
#[test]
fn world_scaled_1e5_plans_in_bounded_time_without_validation() {
    let spec = NavSpec::default();
    let world = World::generate(&spec, 7).unwrap();
    let original = WorldPlan::new(&spec, &world).unwrap().optimal.unwrap();
    let huge = scaled(&world, 1e5);
    let optimal = WorldPlan::new(&spec, &huge)
        .expect("plans")
        .optimal
        .expect("connected");
    let straight = huge.start.distance(huge.goal);
    assert!(
        optimal.length >= straight * (1.0 - 1e-6),
        "{} < {straight}",
        optimal.length
    );
    let scaled_original = original.length * 1e5;
    assert!(
        optimal.length <= scaled_original * (1.0 + 1e-5),
        "{} > {scaled_original}",
        optimal.length
    );
}

/// Generated worlds never exceed the size limit loaded worlds are held to.
#[test]
fn generated_worlds_are_within_the_size_limit() {
    let mut spec = NavSpec::default();
    spec.world.scale_min = spec.world.scale_max;
    for seed in 0..20 {
        World::generate(&spec, seed)
            .unwrap()
            .validate(&spec)
            .unwrap();
    }
}

/// A spec no boundary can satisfy ends with a clear error naming the budget and the reasons,
/// in bounded time (one draw, since the boundary sampler's own budget is spent).
#[test]
fn impossible_boundary_spec_says_why_in_bounded_draws() {
    let mut spec = NavSpec::default();
    spec.world.scale_min = 1.0;
    spec.world.scale_max = 1.0;
    spec.world.sides_min = 12;
    spec.world.sides_max = 12;
    spec.world.obstacle_radius_max = 0.2;
    spec.world.obstacle_radius_min = 0.1;
    spec.world.start_goal_min_distance = 0.5;
    spec.agent.radius = 0.4;
    let err = World::generate(&spec, 1).unwrap_err();
    let WorldError::GenerationFailed {
        tries, rejections, ..
    } = &err
    else {
        panic!("{err:?}");
    };
    assert_eq!((*tries, rejections.boundary), (1, 1));
    let message = err.to_string();
    assert!(
        message.starts_with("could not draw a world with a connected start and goal in 1 tries"),
        "{message}"
    );
    assert!(message.contains("agent radius 0.4"), "{message}");
}

#[path = "sweep_support/mod.rs"]
mod sweep_support;

/// Sweep world `index` (sweep seed 2012), its agent radius, `L*` and the grid cell.
fn sweep_world(index: u64) -> (World, f32, f32, f32) {
    let (spec, radius, seed) = sweep_support::draw_spec(2012, index);
    let world = World::generate_unchecked(&spec, radius, seed).expect("sweep world generates");
    let optimal = optimal_path(&world, radius)
        .expect("plans")
        .expect("connected");
    (world, radius, optimal.length, radius / 4.0)
}

/// Sweep world 3020: polyanya's search from start to goal returns 4.00 m, from goal to start
/// 3.15 m (the visibility graph: 3.1457 m; grid A* 3.41 m, so 4.00 was outside the bound).
/// `optimal_path` sees the two disagree and lets the visibility graph decide.
#[test]
fn sweep_world_3020_polyanya_one_way_detour_is_not_returned() {
    let (world, radius, optimal, cell) = sweep_world(3020);
    let mesh = snapshot_mesh(&world, radius).unwrap();
    let forward = mesh.path(world.start, world.goal).unwrap().length;
    let backward = mesh.path(world.goal, world.start).unwrap().length;
    assert!(
        forward > 1.2 * backward,
        "the defect: {forward} vs {backward}"
    );
    assert!(optimal < 3.2, "L* {optimal}");
    let grid = grid::grid_length(&world, radius, cell).unwrap();
    let (lower, upper) = grid::bound(optimal, cell);
    assert!(
        (lower..=upper).contains(&grid),
        "grid {grid} vs L* {optimal}"
    );
}

/// Sweep worlds 6300 and 8540: the grid A* was 13% longer than `L*` (over the bound) because
/// its cell centres cannot pass a gap barely wider than the disc. `L*` is right (polyanya both
/// ways and the visibility graph agree); the grid of a disc one cell thinner passes.
#[test]
fn sweep_worlds_6300_and_8540_narrow_gaps_are_within_the_thinner_grid_bound() {
    for index in [6300, 8540] {
        let (world, radius, optimal, cell) = sweep_world(index);
        let visibility = Guidance::snapshot(&world, radius)
            .unwrap()
            .path(world.start)
            .unwrap()
            .length;
        assert!(
            (visibility - optimal).abs() < 1e-3 * optimal,
            "{index}: {visibility} vs {optimal}"
        );
        let (lower, upper) = grid::bound(optimal, cell);
        let exact = grid::grid_length(&world, radius, cell).unwrap();
        assert!(
            exact > upper,
            "{index}: the exact-radius grid {exact} no longer detours"
        );
        assert!(exact >= lower);
        let thinner = grid::grid_length(&world, grid::thinner(radius, cell), cell).unwrap();
        assert!(
            thinner <= upper,
            "{index}: thinner grid {thinner} > {upper}"
        );
    }
}
