//! Exact planners on the stationary snapshot and on the static map.
//!
//! # `L*`: the optimal reference
//!
//! The paper compares the online agent with "an optimal A* shortest path, run on stationary
//! snapshots of the world": the obstacles are frozen where they are at `t = 0`, and `L*` is the
//! length of the shortest collision-free path of the agent's *disc* from the start to the goal
//! ([`optimal_path`]). It is computed any-angle and exactly (up to the polygonal approximation
//! below) with Polyanya on a constrained Delaunay navmesh (`polyanya` crate), not on a grid.
//!
//! # Guidance
//!
//! In a robot navigation stack a *global* planner plans on the static map (the walls, known in
//! advance) and hands the *local* planner a direction to follow; the local planner deals with
//! what moves. [`Guidance`] is that global planner: for any position it gives the unit direction
//! of the first leg of the shortest path to the goal on the walls-only map, and that path's
//! length. It is cheap (a few microseconds) because everything expensive is done once per world:
//! the shortest distance from the goal to every vertex of the walls' configuration-space
//! obstacles is computed by Dijkstra on the visibility graph; a query is then
//! `min over vertices v visible from p (and the goal if visible) of |p - v| + dist(v)`, tried in
//! increasing order of that value so that the first visible candidate is the answer.
//!
//! # Inflation (the agent is a disc, planning is for its centre)
//!
//! Planning is done for the agent's centre in configuration space, with geometry inflated by
//! hand ([`shapes`]) rather than by polyanya's `set_agent_radius` (which approximates arcs by
//! *inscribed* chords, i.e. lets paths cut slightly into the forbidden region, and only offsets
//! the outer boundary in a mode that keeps one component of the offset polygon):
//! - each wall edge becomes a band of half-width `a` (the agent radius) around it, and each
//!   boundary vertex a disc of radius `a`; their union is exactly the set of centres whose disc
//!   touches the wall, whichever side, so narrow passages close correctly;
//! - each obstacle disc of radius `r` becomes a disc of radius `r + a`;
//! - every disc is replaced by the regular [`CIRCLE_SIDES`]-gon that circumscribes it.
//!
//! The free space is the boundary minus the union of these convex pieces, computed exactly on a
//! fine integer grid by i_overlay and triangulated from those clean rings (`planning/navmesh.rs`): the
//! triangulation never sees a crossing or overlapping constraint, so it cannot loop or panic.
//! Snapping moves a vertex by at most half a grid step, about 1/8,000,000 of the world's
//! extent (6 micrometres in a 50 m world), negligible against the bound below.
//!
//! # Approximation bound
//!
//! The circumscribed pieces contain the true ones, so planned paths are collision-free and
//! `L*` is never shorter than the true optimum. A taut path follows straight legs (exact) and
//! arcs around discs; around the circumscribed `k`-gon an arc is lengthened by at most the
//! factor `(k / pi) tan(pi / k)`, so `L*` exceeds the true optimum by less than
//! [`shapes::circumscribed_excess`]`(32)` = 0.32%. The test `tests/planning_cross_check.rs` and
//! the property sweep (`bench/geometry_sweep.sh`) check `L*` against an independent 8-connected
//! grid A* on the exact geometry, within [`grid::bound`].

pub mod grid;
mod guidance;
pub(crate) mod navmesh;
pub mod shapes;

pub use guidance::Guidance;
pub use shapes::CIRCLE_SIDES;

use glam::Vec2;
use polyanya::Mesh;
use thiserror::Error;

use crate::scene::{Disc, World};
pub(crate) use navmesh::{FreeSpace, MeshBuffers, Navmesh};
use shapes::{
    Circumscriber, ConvexShape, counter_clockwise, polygon_contains, wall_shapes,
    wall_shapes_cutting,
};

/// Why a plan could not be computed (as opposed to "no path exists", which is `None`).
#[derive(Debug, Clone, PartialEq, Error)]
pub enum PlanError {
    /// The boundary needs at least three vertices.
    #[error("boundary has {0} vertices, at least 3 are needed")]
    BoundaryTooSmall(usize),
    /// A boundary vertex is NaN or infinite.
    #[error("boundary vertex {0} is not finite")]
    BoundaryNotFinite(usize),
    /// The agent radius must be finite and > 0.
    #[error("agent radius {0} must be finite and > 0")]
    AgentRadius(f32),
    /// An obstacle has a non-finite centre or a negative or non-finite radius.
    #[error("obstacle {0} has a non-finite centre or a radius that is not finite and >= 0")]
    Obstacle(usize),
    /// The start is not a free position of the agent's centre (in a wall, outside, or in an
    /// obstacle), so no navmesh polygon contains it.
    #[error("start {0} is not a free position for the agent")]
    StartBlocked(Vec2),
    /// The goal is not a free position of the agent's centre.
    #[error("goal {0} is not a free position for the agent")]
    GoalBlocked(Vec2),
    /// The navmesh triangulation met conflicting constraints. Its input is the exact free space
    /// on an integer grid (`planning/navmesh.rs`), which cannot have any, so this is a bug report, not an
    /// expected outcome: the property sweep (`bench/geometry_sweep.sh`) counts it and found none.
    #[error(
        "the navmesh triangulation met conflicting constraints (a bug: please report the world)"
    )]
    Triangulation,
}

/// A polyline from start to goal (both included) and its length.
#[derive(Debug, Clone, PartialEq)]
pub struct Path {
    /// The corners of the path, from the start to the goal.
    pub points: Vec<Vec2>,
    /// Its length.
    pub length: f32,
}

/// The boundary, checked and made counter-clockwise.
pub(crate) fn checked_boundary(world: &World, agent_radius: f32) -> Result<Vec<Vec2>, PlanError> {
    if !(agent_radius.is_finite() && agent_radius > 0.0) {
        return Err(PlanError::AgentRadius(agent_radius));
    }
    if world.boundary.len() < 3 {
        return Err(PlanError::BoundaryTooSmall(world.boundary.len()));
    }
    if let Some(i) = world.boundary.iter().position(|v| !v.is_finite()) {
        return Err(PlanError::BoundaryNotFinite(i));
    }
    Ok(counter_clockwise(&world.boundary))
}

/// The configuration-space shapes of the obstacles, checked.
pub(crate) fn obstacle_shapes(
    obstacles: &[Disc],
    agent_radius: f32,
) -> Result<Vec<ConvexShape>, PlanError> {
    obstacle_shapes_with(obstacles, agent_radius, CIRCLE_SIDES)
}

/// [`obstacle_shapes`] with polygons of `sides` sides.
pub(crate) fn obstacle_shapes_with(
    obstacles: &[Disc],
    agent_radius: f32,
    sides: usize,
) -> Result<Vec<ConvexShape>, PlanError> {
    let polygon = Circumscriber::new(sides);
    obstacles
        .iter()
        .enumerate()
        .map(|(i, disc)| {
            if disc.center.is_finite() && disc.radius.is_finite() && disc.radius >= 0.0 {
                Ok(polygon.around(disc.center, disc.radius + agent_radius))
            } else {
                Err(PlanError::Obstacle(i))
            }
        })
        .collect()
}

/// [`obstacle_shapes_with`] into `shapes` (their vertex lists reused), the corners from
/// `polygon`: for a planner that circumscribes every obstacle at every step.
pub(crate) fn obstacle_shapes_into(
    obstacles: &[Disc],
    agent_radius: f32,
    polygon: &Circumscriber,
    shapes: &mut Vec<ConvexShape>,
) -> Result<(), PlanError> {
    shapes.truncate(obstacles.len());
    for (i, disc) in obstacles.iter().enumerate() {
        if !(disc.center.is_finite() && disc.radius.is_finite() && disc.radius >= 0.0) {
            return Err(PlanError::Obstacle(i));
        }
        let radius = disc.radius + agent_radius;
        match shapes.get_mut(i) {
            Some(shape) => polygon.around_into(disc.center, radius, shape),
            None => shapes.push(polygon.around(disc.center, radius)),
        }
    }
    Ok(())
}

/// Whether the agent's centre at `point` is free: inside the boundary and outside every shape.
pub(crate) fn is_free(boundary: &[Vec2], shapes: &[ConvexShape], point: Vec2) -> bool {
    point.is_finite()
        && polygon_contains(boundary, point)
        && !shapes.iter().any(|s| s.contains(point, 0.0))
}

/// The free space of the walls alone for an agent of `agent_radius`, corner discs of `sides`.
pub(crate) fn walls_free_space(boundary: &[Vec2], agent_radius: f32, sides: usize) -> FreeSpace {
    FreeSpace::new(
        boundary,
        &shapes::wall_shapes_with(boundary, agent_radius, sides),
    )
}

/// The shortest path on `mesh`, start and goal included.
pub(crate) fn mesh_path(mesh: &mut Navmesh, from: Vec2, to: Vec2) -> Option<Path> {
    let found = mesh.path(from, to)?;
    let mut points = Vec::with_capacity(found.path.len() + 1);
    points.push(from);
    points.extend(found.path);
    Some(Path {
        points,
        length: found.length,
    })
}

/// The navmesh of the stationary snapshot (walls and the obstacles frozen at t = 0) for the
/// agent's centre, checked: the start and goal must be free and inside it. The mesh `L*` is
/// planned on ([`optimal_path`]).
pub fn snapshot_mesh(world: &World, agent_radius: f32) -> Result<Mesh, PlanError> {
    checked_mesh(snapshot_free_space(world, agent_radius)?, world).map(Navmesh::into_mesh)
}

/// The free space of the stationary snapshot, with the start and goal checked free.
fn snapshot_free_space(world: &World, agent_radius: f32) -> Result<FreeSpace, PlanError> {
    let boundary = checked_boundary(world, agent_radius)?;
    let (mut shapes, cutting) = wall_shapes_cutting(&boundary, agent_radius, CIRCLE_SIDES);
    shapes.extend(obstacle_shapes(&world.obstacles, agent_radius)?);
    if !is_free(&boundary, &shapes, world.start) {
        return Err(PlanError::StartBlocked(world.start));
    }
    if !is_free(&boundary, &shapes, world.goal) {
        return Err(PlanError::GoalBlocked(world.goal));
    }
    // The discs of the convex corners are many of the subtraction's segments and change
    // nothing inside the boundary.
    Ok(FreeSpace::cut(&boundary, &shapes, |k| {
        cutting.get(k).is_none_or(|&c| c)
    }))
}

/// The navmesh of `free`, checked: the start and goal must be inside it.
fn checked_mesh(free: FreeSpace, world: &World) -> Result<Navmesh, PlanError> {
    let mut mesh = free.mesh()?.ok_or(PlanError::StartBlocked(world.start))?;
    if !mesh.point_in_mesh(world.start) {
        return Err(PlanError::StartBlocked(world.start));
    }
    if !mesh.point_in_mesh(world.goal) {
        return Err(PlanError::GoalBlocked(world.goal));
    }
    Ok(mesh)
}

/// `L*`: the exact shortest collision-free path of the agent's disc from `world.start` to
/// `world.goal` in the stationary snapshot (walls and the obstacles frozen at t = 0).
///
/// `Ok(None)` means start and goal are not connected. Errors mean the question itself is
/// invalid (bad geometry, or a start or goal the agent cannot occupy).
///
/// Polyanya is asked both ways on the same mesh. Its search sometimes misses the optimum, in
/// one direction only (world 3020 of the property sweep: 4.00 m start to goal, 3.15 m goal to
/// start; the behaviour of vleue/polyanya#142): in about 2% of the sweep's worlds the two
/// lengths differ by more than [`AGREEMENT`]. Then the exact visibility graph on the same
/// shapes ([`Guidance::snapshot`], independent of the mesh) decides, so a wrong `L*` is never
/// returned silently.
pub fn optimal_path(world: &World, agent_radius: f32) -> Result<Option<Path>, PlanError> {
    let free = snapshot_free_space(world, agent_radius)?;
    // Start and goal in different parts of the free space: no mesh can join them (about a
    // fifth of the draws `World::generate` plans are rejected so).
    if free.separates(world.start, world.goal) {
        return Ok(None);
    }
    let mut mesh = checked_mesh(free, world)?;
    let forward = mesh_path(&mut mesh, world.start, world.goal);
    let backward = mesh_path(&mut mesh, world.goal, world.start);
    match (forward, backward) {
        (Some(f), Some(b)) if (f.length - b.length).abs() <= AGREEMENT * f.length.max(b.length) => {
            Ok(Some(f))
        }
        (None, None) => Ok(None),
        _ => Ok(Guidance::snapshot(world, agent_radius)?.path(world.start)),
    }
}

/// The relative difference between polyanya's two lengths (start to goal, goal to start) above
/// which [`optimal_path`] asks the visibility graph.
pub const AGREEMENT: f32 = 1e-4;

/// The shortest path on the walls-only map (no obstacles) with polyanya: the reference the
/// [`Guidance`] distances are checked against.
pub fn static_path(world: &World, agent_radius: f32) -> Result<Option<Path>, PlanError> {
    let boundary = checked_boundary(world, agent_radius)?;
    let shapes = wall_shapes(&boundary, agent_radius);
    if !is_free(&boundary, &shapes, world.start) {
        return Err(PlanError::StartBlocked(world.start));
    }
    if !is_free(&boundary, &shapes, world.goal) {
        return Err(PlanError::GoalBlocked(world.goal));
    }
    let Some(mut mesh) = walls_free_space(&boundary, agent_radius, CIRCLE_SIDES).mesh()? else {
        return Err(PlanError::StartBlocked(world.start));
    };
    Ok(mesh_path(&mut mesh, world.start, world.goal))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square_world(obstacles: Vec<Disc>, start: Vec2, goal: Vec2) -> World {
        World::test_room(0, obstacles, start, goal)
    }

    #[test]
    fn straight_line_in_empty_square() {
        let world = square_world(vec![], Vec2::new(1.0, 5.0), Vec2::new(9.0, 5.0));
        let path = optimal_path(&world, 0.2).unwrap().unwrap();
        assert!((path.length - 8.0).abs() < 1e-3, "{}", path.length);
        assert_eq!(path.points.first(), Some(&world.start));
        assert_eq!(path.points.last(), Some(&world.goal));
    }

    #[test]
    fn detour_around_one_disc_matches_the_analytic_length() {
        // Tangent-arc-tangent around a disc of radius R = 1 + 0.2 centred between start and
        // goal at distance d = 4 each: 2 sqrt(d^2 - R^2) + R (pi - 2 acos(R / d)).
        let disc = Disc {
            center: Vec2::new(5.0, 5.0),
            radius: 1.0,
        };
        let world = square_world(vec![disc], Vec2::new(1.0, 5.0), Vec2::new(9.0, 5.0));
        let path = optimal_path(&world, 0.2).unwrap().unwrap();
        let (r, d) = (1.2f32, 4.0f32);
        let exact =
            2.0 * (d * d - r * r).sqrt() + r * (std::f32::consts::PI - 2.0 * (r / d).acos());
        assert!(path.length >= exact - 1e-3, "{} < {exact}", path.length);
        let bound = exact * (1.0 + shapes::circumscribed_excess(CIRCLE_SIDES));
        assert!(path.length <= bound, "{} > {bound}", path.length);
    }

    #[test]
    fn wall_of_discs_disconnects() {
        let obstacles = (0..6)
            .map(|i| Disc {
                center: Vec2::new(5.0, 1.0 + 2.0 * i as f32),
                radius: 0.9,
            })
            .collect();
        let world = square_world(obstacles, Vec2::new(1.0, 5.0), Vec2::new(9.0, 5.0));
        assert_eq!(optimal_path(&world, 0.2).unwrap(), None);
    }

    #[test]
    fn start_in_obstacle_or_wall_is_an_error() {
        let disc = Disc {
            center: Vec2::new(2.0, 5.0),
            radius: 1.0,
        };
        let world = square_world(vec![disc], Vec2::new(2.0, 5.0), Vec2::new(9.0, 5.0));
        assert_eq!(
            optimal_path(&world, 0.2),
            Err(PlanError::StartBlocked(world.start))
        );
        let world = square_world(vec![], Vec2::new(1.0, 5.0), Vec2::new(9.9, 5.0));
        assert_eq!(
            optimal_path(&world, 0.2),
            Err(PlanError::GoalBlocked(world.goal))
        );
        let world = square_world(vec![], Vec2::new(1.0, 5.0), Vec2::new(12.0, 5.0));
        assert_eq!(
            optimal_path(&world, 0.2),
            Err(PlanError::GoalBlocked(world.goal))
        );
    }

    #[test]
    fn shapes_into_a_reused_list_are_the_fresh_ones() {
        let spec = crate::spec::NavSpec::default();
        let polygon = Circumscriber::new(12);
        let mut reused = Vec::new();
        for seed in 0..20 {
            let world = World::generate(&spec, seed).unwrap();
            // Fewer obstacles every other world: the list shrinks and grows again.
            let obstacles = &world.obstacles[..world.obstacles.len() - (seed as usize % 2) * 4];
            obstacle_shapes_into(obstacles, 0.3, &polygon, &mut reused).unwrap();
            assert_eq!(
                reused,
                obstacle_shapes_with(obstacles, 0.3, 12).unwrap(),
                "{seed}"
            );
        }
        let bad = [Disc {
            center: Vec2::new(f32::NAN, 0.0),
            radius: 1.0,
        }];
        assert_eq!(
            obstacle_shapes_into(&bad, 0.3, &polygon, &mut reused),
            Err(PlanError::Obstacle(0))
        );
    }

    #[test]
    fn bad_inputs_are_errors() {
        let mut world = square_world(vec![], Vec2::new(1.0, 5.0), Vec2::new(9.0, 5.0));
        assert_eq!(optimal_path(&world, 0.0), Err(PlanError::AgentRadius(0.0)));
        world.obstacles.push(Disc {
            center: Vec2::new(f32::NAN, 0.0),
            radius: 1.0,
        });
        assert_eq!(optimal_path(&world, 0.2), Err(PlanError::Obstacle(0)));
        world.boundary.truncate(2);
        assert_eq!(
            optimal_path(&world, 0.2),
            Err(PlanError::BoundaryTooSmall(2))
        );
    }
}
