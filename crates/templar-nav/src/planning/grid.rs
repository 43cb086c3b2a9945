//! An independent reference for `L*`: 8-connected grid A* (`pathfinding`) on the *exact*
//! geometry (the agent's disc against the true walls and discs, no polygons, no navmesh).
//!
//! It shares nothing with the navmesh but the world, so agreement within [`bound`] checks the
//! whole `L*` pipeline (inflation, free space, triangulation, Polyanya). Used by
//! `tests/planning_cross_check.rs` and the property sweep (`examples/geometry_sweep.rs`).

use glam::Vec2;

use super::CIRCLE_SIDES;
use super::shapes::{circumscribed_excess, polygon_contains};
use crate::geometry::distance_to_segment;
use crate::world::World;

/// Worst ratio of an 8-connected (octile) path to the straight line it approximates:
/// `sqrt(4 - 2 sqrt 2)` at 22.5 degrees.
pub const OCTILE_RATIO: f32 = 1.082_4;

/// The exact clearance test: the agent's disc of `agent_radius` at `p` touches nothing (walls,
/// and the obstacles if `with_obstacles`), with a relative `slack` (> 1: stricter).
pub fn fits(world: &World, agent_radius: f32, p: Vec2, slack: f32, with_obstacles: bool) -> bool {
    let n = world.boundary.len();
    polygon_contains(&world.boundary, p)
        && (0..n).all(|i| {
            distance_to_segment(p, world.boundary[i], world.boundary[(i + 1) % n])
                >= agent_radius * slack
        })
        && (!with_obstacles
            || world
                .obstacles
                .iter()
                .all(|d| d.center.distance(p) >= (d.radius + agent_radius) * slack))
}

/// Cells of the grid of step `cell` over the world's bounding box (to bound the cost first).
pub fn cell_count(world: &World, cell: f32) -> usize {
    let (low, high) = bounds(world);
    let width = ((high.x - low.x) / cell).ceil() as usize + 1;
    let height = ((high.y - low.y) / cell).ceil() as usize + 1;
    width.saturating_mul(height)
}

fn bounds(world: &World) -> (Vec2, Vec2) {
    world
        .boundary
        .iter()
        .fold((Vec2::INFINITY, Vec2::NEG_INFINITY), |(l, h), v| {
            (l.min(*v), h.max(*v))
        })
}

/// Shortest 8-connected path between the free cell centres nearest start and goal, on cells
/// of step `cell` whose centre fits the disc, plus the two straight snaps to those centres;
/// `None` if either has no free cell within two cells or they are not connected.
pub fn grid_length(world: &World, agent_radius: f32, cell: f32) -> Option<f32> {
    let (low, high) = bounds(world);
    let width = ((high.x - low.x) / cell).ceil() as i32 + 1;
    let height = ((high.y - low.y) / cell).ceil() as i32 + 1;
    let center = |(i, j): (i32, i32)| low + Vec2::new(i as f32, j as f32) * cell;
    let free: Vec<bool> = (0..width * height)
        .map(|k| {
            fits(
                world,
                agent_radius,
                center((k % width, k / width)),
                1.0,
                true,
            )
        })
        .collect();
    let is_free = |(i, j): (i32, i32)| {
        i >= 0 && j >= 0 && i < width && j < height && free[(j * width + i) as usize]
    };
    let nearest = |p: Vec2| {
        let (ci, cj) = (
            ((p.x - low.x) / cell).round() as i32,
            ((p.y - low.y) / cell).round() as i32,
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
        cost as f32 / 1000.0 * cell
            + world.start.distance(center(from))
            + world.goal.distance(center(to)),
    )
}

/// The documented agreement bound: the range the grid length must fall in for `L*` =
/// `optimal` and grid step `cell`.
///
/// - Lower: `L* (1 - e) - 4 cell`, with `e` the circumscription excess of [`CIRCLE_SIDES`]
///   (`L*` may exceed the true optimum by that factor; the grid walks between free cell
///   centres and its snaps at both ends can cut up to a few cells).
/// - Upper: `L* x` [`OCTILE_RATIO`] `+ 4 cell`: an octile path is at most 8.24% longer than
///   the any-angle path it follows, plus the snaps. This needs a grid that can follow the
///   path: in a gap less than about a cell wider than the disc no row of free cell centres
///   may pass (sweep worlds 6300 and 8540: grid 13% longer, `L*` confirmed by the visibility
///   graph). The upper side is therefore checked with the grid of a disc one cell
///   [`thinner`], which passes every gap the disc passes.
pub fn bound(optimal: f32, cell: f32) -> (f32, f32) {
    let excess = circumscribed_excess(CIRCLE_SIDES);
    (
        optimal * (1.0 - excess) - 4.0 * cell,
        optimal * OCTILE_RATIO + 4.0 * cell,
    )
}

/// The agent radius of the grid the upper side of [`bound`] is checked with: one cell less.
pub fn thinner(agent_radius: f32, cell: f32) -> f32 {
    (agent_radius - cell).max(0.0)
}
