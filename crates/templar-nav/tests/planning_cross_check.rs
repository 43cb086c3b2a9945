//! `L*` (polyanya on the circumscribed configuration space) against an independent 8-connected
//! grid A* (`pathfinding`) on the exact geometry, and `Guidance` against polyanya on the walls.
//!
//! The worlds are built here (random star polygons + discs) so that the check does not depend
//! on the world generator; each is seeded.

use glam::Vec2;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use templar_nav::planning::{CIRCLE_SIDES, Guidance, optimal_path, shapes, static_path};
use templar_nav::world::{Disc, World};

const AGENT_RADIUS: f32 = 0.15;
/// Grid cell: a quarter of the agent radius.
const CELL: f32 = AGENT_RADIUS / 4.0;
/// Worst ratio of an 8-connected (octile) path to the straight line it approximates:
/// `sqrt(4 - 2 sqrt 2)` at 22.5 degrees.
const OCTILE_RATIO: f32 = 1.082_4;

fn rng(seed: u64) -> ChaCha8Rng {
    templar::seed::stream(seed, 0, 77)
}

fn segment_distance(p: Vec2, a: Vec2, b: Vec2) -> f32 {
    let ab = b - a;
    let t = ((p - a).dot(ab) / ab.length_squared()).clamp(0.0, 1.0);
    p.distance(a + ab * t)
}

fn inside(polygon: &[Vec2], p: Vec2) -> bool {
    let n = polygon.len();
    let mut inside = false;
    for i in 0..n {
        let (a, b) = (polygon[i], polygon[(i + 1) % n]);
        if (a.y > p.y) != (b.y > p.y) && p.x < a.x + (p.y - a.y) / (b.y - a.y) * (b.x - a.x) {
            inside = !inside;
        }
    }
    inside
}

/// The exact clearance test: the agent's disc at `p` touches nothing (walls or discs), with a
/// relative `slack` (> 1: stricter).
fn fits(world: &World, p: Vec2, slack: f32, with_obstacles: bool) -> bool {
    let n = world.boundary.len();
    inside(&world.boundary, p)
        && (0..n).all(|i| {
            segment_distance(p, world.boundary[i], world.boundary[(i + 1) % n])
                >= AGENT_RADIUS * slack
        })
        && (!with_obstacles
            || world
                .obstacles
                .iter()
                .all(|d| d.center.distance(p) >= (d.radius + AGENT_RADIUS) * slack))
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
        if inside(&world.boundary, center) {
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

/// Shortest 8-connected path between the cell centres nearest start and goal, on cells whose
/// centre fits the disc; plus the two straight snaps to those centres.
fn grid_length(world: &World) -> Option<f32> {
    let (low, high) = world
        .boundary
        .iter()
        .fold((Vec2::INFINITY, Vec2::NEG_INFINITY), |(l, h), v| {
            (l.min(*v), h.max(*v))
        });
    let width = ((high.x - low.x) / CELL).ceil() as i32 + 1;
    let height = ((high.y - low.y) / CELL).ceil() as i32 + 1;
    let center = |(i, j): (i32, i32)| low + Vec2::new(i as f32, j as f32) * CELL;
    let free: Vec<bool> = (0..width * height)
        .map(|k| fits(world, center((k % width, k / width)), 1.0, true))
        .collect();
    let is_free = |(i, j): (i32, i32)| {
        i >= 0 && j >= 0 && i < width && j < height && free[(j * width + i) as usize]
    };
    let nearest = |p: Vec2| {
        let (ci, cj) = (
            ((p.x - low.x) / CELL).round() as i32,
            ((p.y - low.y) / CELL).round() as i32,
        );
        (-2..=2)
            .flat_map(|di| (-2..=2).map(move |dj| (ci + di, cj + dj)))
            .filter(|c| is_free(*c))
            .min_by(|a, b| center(*a).distance(p).total_cmp(&center(*b).distance(p)))
    };
    let from = nearest(world.start)?;
    let to = nearest(world.goal)?;
    // Integer costs in 1/1000 of a cell: 1000 straight, 1414 diagonal.
    let (_, cost) = pathfinding::prelude::astar(
        &from,
        |&(i, j)| {
            let mut next = Vec::with_capacity(8);
            for (di, dj) in [
                (1, 0),
                (-1, 0),
                (0, 1),
                (0, -1),
                (1, 1),
                (1, -1),
                (-1, 1),
                (-1, -1),
            ] {
                let c = (i + di, j + dj);
                if is_free(c) {
                    next.push((c, if di != 0 && dj != 0 { 1414u32 } else { 1000 }));
                }
            }
            next
        },
        |&(i, j)| {
            let (dx, dy) = ((i - to.0).unsigned_abs(), (j - to.1).unsigned_abs());
            1000 * dx.max(dy) + 414 * dx.min(dy)
        },
        |c| *c == to,
    )?;
    Some(
        cost as f32 / 1000.0 * CELL
            + world.start.distance(center(from))
            + world.goal.distance(center(to)),
    )
}

#[test]
fn optimal_length_agrees_with_a_fine_grid_astar() {
    let excess = shapes::circumscribed_excess(CIRCLE_SIDES);
    let mut ratios = Vec::new();
    let mut disagreements = 0;
    let mut unconnected = 0;
    for seed in 0..120u64 {
        let Some(world) = star_world(seed) else {
            continue;
        };
        let optimal = optimal_path(&world, AGENT_RADIUS).expect("valid world");
        let grid = grid_length(&world);
        match (optimal, grid) {
            (Some(path), Some(grid)) => {
                // The grid walks between free cell centres, so it can cut a corner by up to half
                // a cell diagonal per wrapped obstacle; L* can be longer than the truth by the
                // circumscription excess. Lower bound: a few cells below L* (1 - excess).
                let lower = path.length * (1.0 - excess) - 4.0 * CELL;
                assert!(
                    grid >= lower,
                    "seed {seed}: grid {grid} < L* {} (lower {lower})",
                    path.length
                );
                // Octile paths are at most 8.24% longer than the any-angle path they follow,
                // plus the snaps at both ends.
                let upper = path.length * OCTILE_RATIO + 4.0 * CELL;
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
