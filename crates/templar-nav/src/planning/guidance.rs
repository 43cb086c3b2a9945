//! Static-map guidance: the first leg of the shortest walls-only path to the goal, in a few
//! microseconds per query.

use glam::Vec2;

use super::shapes::{ConvexShape, polygon_contains, wall_shapes};
use super::{Path, PlanError, checked_boundary, obstacle_shapes};
use crate::scene::World;

/// A visibility-graph vertex: a corner of one of the walls' configuration-space shapes.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Node {
    position: Vec2,
    /// The neighbouring corners on its shape, for the tangency test.
    previous: Vec2,
    next: Vec2,
    /// Shortest distance to the goal.
    distance: f32,
    /// The next corner on that shortest path (an index into `nodes`); `None`: the goal.
    toward: Option<usize>,
}

/// The global planner of the navigation stack: shortest paths to the goal on the static map
/// (walls only, no obstacles), precomputed once per world.
///
/// Method: the walls become convex configuration-space shapes (see the module doc). Every
/// shape corner that is free is a vertex of the visibility graph; Dijkstra from the goal gives
/// each its exact shortest distance. Only edges tangent to the shape at their corner can lie on
/// a shortest path (a taut path wraps a corner, it never enters it), which prunes most pairs
/// before any visibility test. A query `at(p)` ranks the tangent corners by
/// `|p - v| + dist(v)` and returns the first one visible from `p` (the goal itself first, if
/// visible): that is the minimum over visible corners, i.e. the exact first leg.
#[derive(Debug, Clone)]
pub struct Guidance {
    shapes: Vec<ConvexShape>,
    boundary: Vec<Vec2>,
    nodes: Vec<Node>,
    goal: Vec2,
    /// Length tolerance: grazing a shape by less than this does not block a segment.
    margin: f32,
}

impl Guidance {
    /// Precompute the static shortest distances to `world.goal` for an agent of `agent_radius`.
    pub fn new(world: &World, agent_radius: f32) -> Result<Self, PlanError> {
        let boundary = checked_boundary(world, agent_radius)?;
        let shapes = wall_shapes(&boundary, agent_radius);
        Self::build(boundary, shapes, world.goal)
    }

    /// The same visibility graph on the stationary snapshot (walls and the obstacles frozen at
    /// t = 0): exact shortest paths on the geometry `L*` is planned on, independent of the
    /// navmesh and polyanya. Slower than polyanya (all obstacle corners are vertices), so it is
    /// the arbiter when polyanya contradicts itself ([`super::optimal_path`]), not the default.
    pub fn snapshot(world: &World, agent_radius: f32) -> Result<Self, PlanError> {
        let boundary = checked_boundary(world, agent_radius)?;
        let mut shapes = wall_shapes(&boundary, agent_radius);
        shapes.extend(obstacle_shapes(&world.obstacles, agent_radius)?);
        Self::build(boundary, shapes, world.goal)
    }

    fn build(boundary: Vec<Vec2>, shapes: Vec<ConvexShape>, goal: Vec2) -> Result<Self, PlanError> {
        let (low, high) = boundary
            .iter()
            .fold((Vec2::INFINITY, Vec2::NEG_INFINITY), |(lo, hi), v| {
                (lo.min(*v), hi.max(*v))
            });
        let margin = 1e-5 * (high - low).max_element().max(1.0);
        if !(goal.is_finite()
            && polygon_contains(&boundary, goal)
            && !shapes.iter().any(|s| s.contains(goal, margin)))
        {
            return Err(PlanError::GoalBlocked(goal));
        }
        let mut nodes = Vec::new();
        for shape in &shapes {
            let n = shape.vertices.len();
            for i in 0..n {
                let position = shape.vertices[i];
                if polygon_contains(&boundary, position)
                    && !shapes.iter().any(|s| s.contains(position, margin))
                {
                    nodes.push(Node {
                        position,
                        previous: shape.vertices[(i + n - 1) % n],
                        next: shape.vertices[(i + 1) % n],
                        distance: f32::INFINITY,
                        toward: None,
                    });
                }
            }
        }
        let mut guidance = Self {
            shapes,
            boundary,
            nodes,
            goal,
            margin,
        };
        guidance.dijkstra();
        guidance.drop_unreached();
        Ok(guidance)
    }

    /// Removes the corners that do not reach the goal, keeping `toward` pointing right.
    fn drop_unreached(&mut self) {
        let mut index = vec![None; self.nodes.len()];
        let mut kept = 0;
        for (i, node) in self.nodes.iter().enumerate() {
            if node.distance.is_finite() {
                index[i] = Some(kept);
                kept += 1;
            }
        }
        self.nodes.retain(|node| node.distance.is_finite());
        for node in &mut self.nodes {
            node.toward = node.toward.and_then(|t| index[t]);
        }
    }

    /// Dense Dijkstra from the goal; a corner is relaxed from another only along a segment
    /// tangent at both ends and free of shapes.
    fn dijkstra(&mut self) {
        let n = self.nodes.len();
        let mut done = vec![false; n];
        for i in 0..n {
            let node = self.nodes[i];
            if tangent(&node, self.goal) && self.visible(self.goal, node.position) {
                self.nodes[i].distance = node.position.distance(self.goal);
            }
        }
        loop {
            let best = (0..n)
                .filter(|&i| !done[i] && self.nodes[i].distance.is_finite())
                .min_by(|&a, &b| self.nodes[a].distance.total_cmp(&self.nodes[b].distance));
            let Some(u) = best else { break };
            done[u] = true;
            let from = self.nodes[u];
            for v in (0..n).filter(|&v| !done[v]) {
                let to = self.nodes[v];
                let candidate = from.distance + from.position.distance(to.position);
                if candidate < to.distance
                    && tangent(&from, to.position)
                    && tangent(&to, from.position)
                    && self.visible(from.position, to.position)
                {
                    self.nodes[v].distance = candidate;
                    self.nodes[v].toward = Some(u);
                }
            }
        }
    }

    fn visible(&self, a: Vec2, b: Vec2) -> bool {
        !self.shapes.iter().any(|s| s.blocks(a, b, self.margin))
    }

    /// `position` moved out of any shape it is inside (the circumscribed shapes are slightly
    /// larger than the true forbidden region, so an agent touching a wall can be inside one).
    fn free_point(&self, position: Vec2) -> Option<Vec2> {
        if !polygon_contains(&self.boundary, position) {
            return None;
        }
        let mut point = position;
        for _ in 0..4 {
            let Some(shape) = self.shapes.iter().find(|s| s.contains(point, self.margin)) else {
                return Some(point);
            };
            let n = shape.vertices.len();
            let (depth, normal) = (0..n)
                .map(|i| {
                    let edge = shape.vertices[(i + 1) % n] - shape.vertices[i];
                    let inward = edge.perp().normalize_or_zero();
                    ((point - shape.vertices[i]).dot(inward), -inward)
                })
                .fold((f32::INFINITY, Vec2::ZERO), |best, x| {
                    if x.0 < best.0 { x } else { best }
                });
            point += normal * (depth + 2.0 * self.margin);
        }
        (!self.shapes.iter().any(|s| s.contains(point, self.margin))
            && polygon_contains(&self.boundary, point))
        .then_some(point)
    }

    /// Unit direction of the first leg of the shortest static path from `position` to the goal,
    /// and that path's length; `None` if no static path exists (or `position` is outside the
    /// world). At the goal the direction is zero.
    pub fn at(&self, position: Vec2) -> Option<(Vec2, f32)> {
        let first = self.first_corner(position)?;
        let next = first.map_or(self.goal, |i| self.nodes[i].position);
        let leg = next - position;
        let rest = first.map_or(0.0, |i| self.nodes[i].distance);
        Some((leg.normalize_or_zero(), leg.length() + rest))
    }

    /// The shortest path from `from` to the goal (both included) along the graph's corners;
    /// `None` if there is none.
    pub fn path(&self, from: Vec2) -> Option<Path> {
        let mut corner = self.first_corner(from)?;
        let mut points = vec![from];
        // `toward` strictly decreases the distance, so this visits each corner at most once.
        while let Some(i) = corner {
            points.push(self.nodes[i].position);
            corner = self.nodes[i].toward;
        }
        points.push(self.goal);
        let length = points.windows(2).map(|w| w[0].distance(w[1])).sum();
        Some(Path { points, length })
    }

    /// The first corner of the shortest path from `position` (made free) to the goal (`None`:
    /// the goal is in sight): the tangent corners ranked by `|p - v| + dist(v)`, the first
    /// visible.
    fn first_corner(&self, position: Vec2) -> Option<Option<usize>> {
        if !position.is_finite() {
            return None;
        }
        let point = self.free_point(position)?;
        if self.visible(point, self.goal) {
            return Some(None);
        }
        let mut ranked: Vec<(f32, usize)> = self
            .nodes
            .iter()
            .enumerate()
            .filter(|(_, node)| {
                node.position.distance_squared(point) > self.margin * self.margin
                    && tangent(node, point)
            })
            .map(|(i, node)| (node.position.distance(point) + node.distance, i))
            .collect();
        ranked.sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
        ranked
            .into_iter()
            .find(|&(_, i)| self.visible(point, self.nodes[i].position))
            .map(|(_, i)| Some(i))
    }

    /// The goal the distances are measured to.
    pub fn goal(&self) -> Vec2 {
        self.goal
    }

    /// Number of visibility-graph vertices that reach the goal (a size for benchmarks).
    pub fn vertex_count(&self) -> usize {
        self.nodes.len()
    }
}

/// Whether the line from `other` through the corner keeps the corner's shape on one side,
/// i.e. the segment could be part of a taut path wrapping that corner.
fn tangent(node: &Node, other: Vec2) -> bool {
    let direction = node.position - other;
    let a = direction.perp_dot(node.previous - node.position);
    let b = direction.perp_dot(node.next - node.position);
    let tolerance = 1e-4 * direction.length() * (node.next - node.position).length();
    !((a > tolerance && b < -tolerance) || (a < -tolerance && b > tolerance))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An L-shaped room: the goal is around the reflex corner at (4, 4).
    fn l_world() -> World {
        World {
            seed: 0,
            boundary: vec![
                Vec2::new(0.0, 0.0),
                Vec2::new(8.0, 0.0),
                Vec2::new(8.0, 4.0),
                Vec2::new(4.0, 4.0),
                Vec2::new(4.0, 8.0),
                Vec2::new(0.0, 8.0),
            ],
            obstacles: vec![],
            start: Vec2::new(7.0, 2.0),
            goal: Vec2::new(2.0, 7.0),
        }
    }

    #[test]
    fn line_of_sight_points_at_the_goal() {
        let guidance = Guidance::new(&l_world(), 0.2).unwrap();
        let (direction, distance) = guidance.at(Vec2::new(2.0, 2.0)).unwrap();
        assert!(
            (direction - Vec2::new(0.0, 1.0)).length() < 1e-5,
            "{direction}"
        );
        assert!((distance - 5.0).abs() < 1e-5);
    }

    #[test]
    fn around_the_corner_heads_for_the_inflated_corner() {
        let guidance = Guidance::new(&l_world(), 0.2).unwrap();
        let position = Vec2::new(7.0, 2.0);
        let (direction, distance) = guidance.at(position).unwrap();
        // The corner of the configuration space is the disc of radius 0.2 around (4, 4).
        let corner = Vec2::new(4.0, 4.0);
        let to_corner = corner - position;
        let angle = direction.angle_to(to_corner);
        // The tangent to that disc passes below-left of the corner, at the angle asin(r / d)
        // (clockwise from the direction of travel to the line to the corner).
        let expected = -(0.2 / to_corner.length()).asin();
        assert!((angle - expected).abs() < 0.003, "{angle} vs {expected}");
        let lower = position.distance(corner) + corner.distance(Vec2::new(2.0, 7.0)) - 0.4;
        assert!(distance > lower && distance < lower + 0.8, "{distance}");
    }

    #[test]
    fn outside_the_world_is_none() {
        let guidance = Guidance::new(&l_world(), 0.2).unwrap();
        assert_eq!(guidance.at(Vec2::new(6.0, 6.0)), None);
        assert_eq!(guidance.at(Vec2::new(f32::NAN, 1.0)), None);
    }

    #[test]
    fn touching_a_wall_still_gets_guidance() {
        let guidance = Guidance::new(&l_world(), 0.2).unwrap();
        let (direction, _) = guidance.at(Vec2::new(6.0, 0.2)).unwrap();
        assert!(direction.length() > 0.99);
    }
}
