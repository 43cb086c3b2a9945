//! `L*` (polyanya on the circumscribed configuration space) against an independent 8-connected
//! grid A* (`planning::grid`) on the exact geometry, within its documented bound
//! (`grid::bound`), and `Guidance` against polyanya on the walls.
//!
//! The worlds are built here (random star polygons + discs) so that the check does not depend
//! on the world generator; each is seeded.

use glam::Vec2;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use templar_nav::planning::{Guidance, grid, optimal_path, shapes, static_path};
use templar_nav::world::{Disc, World};

const AGENT_RADIUS: f32 = 0.15;
/// Grid cell: a quarter of the agent radius.
const CELL: f32 = AGENT_RADIUS / 4.0;

fn rng(seed: u64) -> ChaCha8Rng {
    templar::seed::stream(seed, 0, 77)
}

fn fits(world: &World, p: Vec2, slack: f32, with_obstacles: bool) -> bool {
    grid::fits(world, AGENT_RADIUS, p, slack, with_obstacles)
}

/// A seeded star-polygon world, or `None` when sampling found no start and goal 2 apart.
fn star_world(seed: u64) -> Option<World> {
    let mut rng = rng(seed);
    let sides = rng.random_range(4..=12);
    let scale = rng.random_range(3.0..6.0f32);
    let mut angles: Vec<f32> = (0..sides)
        .map(|_| rng.random_range(0.0..std::f32::consts::TAU))
        .collect();
    angles.sort_by(f32::total_cmp);
    let boundary: Vec<Vec2> = angles
        .iter()
        .map(|a| scale * rng.random_range(0.4..1.0f32) * Vec2::new(a.cos(), a.sin()))
        .collect();
    let mut world = World {
        seed,
        boundary,
        obstacles: vec![],
        start: Vec2::ZERO,
        goal: Vec2::ZERO,
    };
    let count = rng.random_range(10..=15);
    let mut tries = 0;
    while world.obstacles.len() < count && tries < 10_000 {
        tries += 1;
        let center = Vec2::new(
            rng.random_range(-scale..scale),
            rng.random_range(-scale..scale),
        );
        if shapes::polygon_contains(&world.boundary, center) {
            world.obstacles.push(Disc {
                center,
                radius: rng.random_range(0.15..0.35),
            });
        }
    }
    // Bounded rejection sampling: a world without two free points 2 apart gets other seeds.
    let free_point = |world: &World, rng: &mut ChaCha8Rng| {
        (0..10_000).find_map(|_| {
            let p = Vec2::new(
                rng.random_range(-scale..scale),
                rng.random_range(-scale..scale),
            );
            fits(world, p, 1.05, true).then_some(p)
        })
    };
    for _ in 0..100 {
        let (Some(start), Some(goal)) =
            (free_point(&world, &mut rng), free_point(&world, &mut rng))
        else {
            break;
        };
        if goal.distance(start) > 2.0 {
            world.start = start;
            world.goal = goal;
            return Some(world);
        }
    }
    None
}

#[test]
fn optimal_length_agrees_with_a_fine_grid_astar() {
    let mut ratios = Vec::new();
    let mut disagreements = 0;
    let mut unconnected = 0;
    for seed in 0..120u64 {
        let Some(world) = star_world(seed) else {
            continue;
        };
        let optimal = optimal_path(&world, AGENT_RADIUS).expect("valid world");
        let grid = grid::grid_length(&world, AGENT_RADIUS, CELL);
        match (optimal, grid) {
            (Some(path), Some(grid)) => {
                // The documented bound (`grid::bound`).
                let (lower, upper) = grid::bound(path.length, CELL);
                assert!(
                    grid >= lower,
                    "seed {seed}: grid {grid} < L* {} (lower {lower})",
                    path.length
                );
                assert!(
                    grid <= upper,
                    "seed {seed}: grid {grid} > {upper} (L* {})",
                    path.length
                );
                ratios.push(grid / path.length);
                // The polyline is a valid path: its length is the sum of its legs.
                let legs: f32 = path.points.windows(2).map(|w| w[0].distance(w[1])).sum();
                assert!(
                    (legs - path.length).abs() < 1e-3 * path.length,
                    "seed {seed}"
                );
                // Every corner keeps the disc off every wall and obstacle.
                assert!(
                    path.points.iter().all(|p| fits(&world, *p, 0.999, true)),
                    "seed {seed}"
                );
            }
            (None, None) => unconnected += 1,
            // Gaps within a cell of the disc's diameter are open for one method and closed for
            // the other; they must be rare.
            (optimal, grid) => {
                eprintln!(
                    "seed {seed}: L* {:?} grid {grid:?}",
                    optimal.map(|p| p.length)
                );
                disagreements += 1;
            }
        }
    }
    assert!(
        disagreements <= 6,
        "{disagreements} connectivity disagreements in 120 worlds"
    );
    eprintln!("{unconnected} worlds unconnected for both");
    assert!(ratios.len() >= 90, "{} connected worlds", ratios.len());
    ratios.sort_by(f32::total_cmp);
    let median = ratios[ratios.len() / 2];
    // The grid is longer than the any-angle optimum by a few percent: an octile path along a
    // uniformly random direction is on average (4 / pi)(sin 45 + (sqrt 2 - 1)(1 - cos 45)) =
    // 1.055 times longer, plus the cell quantisation at corners and snaps (measured 1.064 at
    // a quarter radius cell, 1.079 at half a radius: it converges as the cell shrinks).
    assert!(
        median > 1.03 && median < 1.075,
        "median grid / L* = {median}"
    );
}

#[test]
fn guidance_distance_equals_the_walls_only_polyanya_length() {
    for seed in 0..100u64 {
        let Some(world) = star_world(seed) else {
            continue;
        };
        let guidance = Guidance::new(&world, AGENT_RADIUS).unwrap();
        let reference = static_path(&world, AGENT_RADIUS)
            .unwrap()
            .expect("walls-only connected");
        let (direction, distance) = guidance.at(world.start).expect("guidance at the start");
        assert!(
            (distance - reference.length).abs() <= 1e-3 * reference.length + 1e-3,
            "seed {seed}: guidance {distance} vs polyanya {}",
            reference.length
        );
        let first_leg = (reference.points[1] - reference.points[0]).normalize();
        assert!(
            direction.dot(first_leg) > 0.999,
            "seed {seed}: {direction} vs {first_leg}"
        );
    }
}

#[test]
fn guidance_with_line_of_sight_points_at_the_goal() {
    let mut checked = 0;
    for seed in 0..100u64 {
        let Some(world) = star_world(seed) else {
            continue;
        };
        let guidance = Guidance::new(&world, AGENT_RADIUS).unwrap();
        let mut rng = rng(seed ^ 0xABCD);
        for _ in 0..40 {
            let p = Vec2::new(rng.random_range(-6.0..6.0), rng.random_range(-6.0..6.0));
            // Line of sight for the disc: every point of the segment keeps 1.05 r off the walls.
            let clear =
                (0..=100).all(|k| fits(&world, p.lerp(world.goal, k as f32 / 100.0), 1.05, false));
            if !clear || p.distance(world.goal) < 0.1 {
                continue;
            }
            let (direction, distance) = guidance.at(p).expect("free point has guidance");
            let straight = world.goal - p;
            assert!(
                direction.dot(straight.normalize()) > 0.99999,
                "seed {seed} at {p}"
            );
            assert!(
                (distance - straight.length()).abs() < 1e-4,
                "seed {seed} at {p}"
            );
            checked += 1;
        }
    }
    assert!(checked > 300, "only {checked} points with line of sight");
}
