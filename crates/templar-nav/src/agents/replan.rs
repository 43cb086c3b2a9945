//! `replan`: the privileged any-angle replanning baseline.
//!
//! It plans the exact shortest path of its disc from where it is to the goal with every
//! obstacle *where it is now* (frozen), and walks the first leg at full speed, slowing down only
//! to stop on the goal. Every step it checks that plan against the obstacles where they are
//! then, and plans again only when an obstacle has moved into a remaining leg (or the goal has
//! come into sight). It knows the obstacles' positions but not their future, so it
//! is the "plan on the current snapshot, replan as it changes" robot, the natural upper
//! reference for what a reactive agent with perfect perception could do.
//!
//! Cost: the walls' free space (the boundary minus bands and corner discs, see
//! [`crate::planning`]) is computed once in `reset`; when the goal is in sight (the straight
//! leg clears every shape) that leg is the plan and no mesh is built; otherwise each step
//! subtracts the current obstacles' circumscribed polygons, triangulates and queries (see
//! `benches/planning.rs` for the measured cost per step). No mesh is built for a start or goal
//! deeper inside an obstacle's shape than polyanya searches, nor for a start and goal the
//! obstacles leave in different parts of the free space: it would find no path.
//!
//! When no path exists now (an obstacle sits on the only passage, or on the goal) it follows
//! the static guidance if that step does not run into an obstacle, and waits otherwise.

use crate::episode::{Action, Controller, Percept, Privileged};
use crate::planning::shapes::{Circumscriber, ConvexShape, polygon_contains, wall_shapes_with};
use crate::planning::{
    FreeSpace, MeshBuffers, Path, checked_boundary, mesh_path, obstacle_shapes_into,
};
use crate::spec::AgentSpec;
use crate::world::{Disc, World};
use glam::Vec2;

/// Sides of the circumscribed polygons `replan` plans around: fewer than the 32 of `L*` because
/// the mesh is rebuilt every step; still collision-free (circumscribed), at most
/// `(k / pi) tan(pi / k) - 1` = 2.3% longer on the wrapped arcs for `k = 12`.
pub const REPLAN_SIDES: usize = 12;

/// The replanning baseline (privileged: it reads every obstacle's current position).
#[derive(Debug, Clone)]
pub struct Replan {
    agent_radius: f32,
    step_length: f32,
    walls: Option<Walls>,
    last_path: Option<Path>,
    /// Reused buffer of the obstacles grown by their reach.
    grown: Vec<Disc>,
    /// The corner directions of the [`REPLAN_SIDES`]-gons.
    corners: Circumscriber,
    /// What the last plan leaves for the next.
    spare: Scratch,
}

/// A plan's buffers, for the next plan: the obstacles' shapes and the mesh's.
#[derive(Debug, Clone, Default)]
struct Scratch {
    shapes: Vec<ConvexShape>,
    mesh: MeshBuffers,
}

/// The walls' part of the plan, the same every step of a world.
#[derive(Debug, Clone)]
struct Walls {
    boundary: Vec<Vec2>,
    /// The walls' configuration-space shapes the free space is cut from.
    shapes: Vec<ConvexShape>,
    free: FreeSpace,
}

impl Walls {
    /// Whether the straight leg `from to` stays inside the boundary and clear of the walls'
    /// shapes and of `obstacles` by [`IN_SIGHT_MARGIN`].
    fn in_sight(&self, from: Vec2, to: Vec2, obstacles: &[ConvexShape]) -> bool {
        let clear = |s: &ConvexShape| s.clear_of_segment(from, to, IN_SIGHT_MARGIN);
        polygon_contains(&self.boundary, from)
            && self.shapes.iter().all(clear)
            && obstacles.iter().all(clear)
    }
}

/// How far polyanya searches around a point for the mesh (its default `search_delta`).
const SEARCH_DELTA: f32 = 0.1;

/// How far (metres) the straight leg to the goal keeps from every shape for the plan to take it
/// without the mesh: far above the mesh's snapping (under 0.1 mm in a 50 m world) and `f32`
/// rounding.
const IN_SIGHT_MARGIN: f32 = 1e-3;

/// How deep (metres) a kept path may cut into a shape before it is planned again: the mesh's
/// snapping and `f32` rounding, far below the clearance.
const PASS_MARGIN: f32 = 1e-3;

/// Steps of obstacle motion the planner keeps clear of.
const REACH_STEPS: f32 = 2.0;

/// Extra clearance (metres) around walls and obstacles: the dynamics add heading noise, so a
/// path that only grazes a corner touches it on a fraction of the steps.
const CLEARANCE: f32 = 0.05;

impl Replan {
    /// A replanner for an agent of this body and speed.
    pub fn new(agent: &AgentSpec) -> Self {
        Self {
            agent_radius: agent.radius,
            step_length: agent.step_length,
            walls: None,
            last_path: None,
            grown: Vec::new(),
            corners: Circumscriber::new(REPLAN_SIDES),
            spare: Scratch::default(),
        }
    }

    /// The path planned at the last step (`None` if none was found then).
    pub fn last_path(&self) -> Option<&Path> {
        self.last_path.as_ref()
    }

    /// The shortest path from `position` to `goal` with `obstacles` frozen where they are, on
    /// the walls triangulation prepared by `reset`; `None` before `reset` or if disconnected.
    pub fn plan(&self, position: Vec2, goal: Vec2, obstacles: &[Disc]) -> Option<Path> {
        self.plan_from(position, goal, obstacles, None, &mut Scratch::default())
    }

    /// [`Replan::plan`], keeping `previous` (the last step's path) while it is still valid: its
    /// remaining legs from `position` pass through no wall's or obstacle's shape now. Only a
    /// path the obstacles have moved into is planned again (the issue-12 rule "replan when the
    /// path is invalidated"); the goal in sight still takes the straight leg.
    fn plan_from(
        &self,
        position: Vec2,
        goal: Vec2,
        obstacles: &[Disc],
        previous: Option<&Path>,
        spare: &mut Scratch,
    ) -> Option<Path> {
        let walls = self.walls.as_ref()?;
        let Scratch {
            shapes,
            mesh: spare,
        } = spare;
        obstacle_shapes_into(
            obstacles,
            self.agent_radius + CLEARANCE,
            &self.corners,
            shapes,
        )
        .ok()?;
        let shapes = &shapes[..];
        // Polyanya finds a point only within its search distance of the mesh: a start or goal
        // deeper inside an obstacle's shape has no path, so the mesh (the costly part: about
        // half of this agent's decisions plan from or to such a point, then plan again around
        // the ungrown obstacles) is not built for it. 1548 of 1549 test episodes unchanged,
        // success and median error equal, 2.2x fewer microseconds per decision.
        if shapes
            .iter()
            .any(|s| s.contains(goal, SEARCH_DELTA) || s.contains(position, SEARCH_DELTA))
        {
            return None;
        }
        // The goal in sight: the shortest path is the straight leg, the one polyanya would
        // find on the mesh, so the mesh is not built. The leg must clear every shape by far
        // more than the mesh's snapping and rounding, so the mesh has it too.
        if walls.in_sight(position, goal, shapes) {
            return Some(Path {
                points: vec![position, goal],
                length: position.distance(goal),
            });
        }
        if let Some(kept) =
            previous.and_then(|path| self.still_valid(walls, path, position, shapes))
        {
            return Some(kept);
        }
        let free = walls.free.without_in(shapes, spare);
        // Start and goal in different parts of the free space (an obstacle closing a passage),
        // or one of them off it (in the slack of shapes that overlap): the mesh would find no
        // path, so it is not built.
        if free.surely_no_path(position, goal) {
            return None;
        }
        let mut mesh = free.mesh_with(spare).ok()??;
        // The circumscribed shapes are slightly larger than the true forbidden region and the
        // dynamics are noisy, so the agent may stand just outside the mesh: plan from the
        // closest mesh point then (the first leg still starts at `position`).
        let from = if mesh.point_in_mesh(position) {
            position
        } else {
            mesh.closest_point(position)?
        };
        let path = mesh_path(&mut mesh, from, goal);
        mesh.recycle(spare);
        let mut path = path?;
        if from != position {
            path.length += from.distance(position);
            path.points.insert(0, position);
        }
        Some(path)
    }

    /// `path` from `position` on: its corners within a step of `position` dropped (the agent
    /// is there, within the dynamics' noise), `None` if a remaining leg passes through a shape
    /// (grazing an edge or touching a corner, as shortest paths do, is allowed).
    fn still_valid(
        &self,
        walls: &Walls,
        path: &Path,
        position: Vec2,
        obstacles: &[ConvexShape],
    ) -> Option<Path> {
        let (&goal, corners) = path.points.split_last()?;
        let ahead = corners
            .iter()
            .skip(1)
            .skip_while(|c| c.distance(position) <= self.step_length);
        let points: Vec<Vec2> = std::iter::once(position)
            .chain(ahead.copied())
            .chain(std::iter::once(goal))
            .collect();
        let blocked = |p: Vec2, q: Vec2| {
            walls
                .shapes
                .iter()
                .chain(obstacles)
                .any(|s| s.blocks(p, q, PASS_MARGIN))
        };
        if points.windows(2).any(|leg| blocked(leg[0], leg[1])) {
            return None;
        }
        let length = points.windows(2).map(|leg| leg[0].distance(leg[1])).sum();
        Some(Path { points, length })
    }

    fn heading_toward(&self, position: Vec2, target: Vec2, goal: Vec2) -> Action {
        let leg = target - position;
        let speed = (position.distance(goal) / self.step_length).min(1.0);
        Action {
            heading: leg.y.atan2(leg.x),
            speed,
        }
    }
}

impl Controller for Replan {
    fn name(&self) -> &str {
        "replan"
    }

    fn privileged(&self) -> bool {
        true
    }

    fn reset(&mut self, world: &World, _seed: u64) {
        self.last_path = None;
        self.walls = checked_boundary(world, self.agent_radius)
            .ok()
            .map(|boundary| {
                let shapes =
                    wall_shapes_with(&boundary, self.agent_radius + CLEARANCE, REPLAN_SIDES);
                let free = FreeSpace::new(&boundary, &shapes);
                Walls {
                    boundary,
                    shapes,
                    free,
                }
            });
    }

    fn act(&mut self, percept: &Percept<'_>, privileged: Option<&Privileged<'_>>) -> Action {
        let position = percept.position;
        let obstacles = privileged.map_or(&[][..], |p| p.obstacles);
        // Plan around where each obstacle can be by the time the agent gets there: its disc
        // grown by two steps of its own motion (a frozen snapshot alone lets the obstacles walk
        // into a path that only grazes them).
        let velocities = privileged.map_or(&[][..], |p| p.velocities);
        self.grown.clear();
        self.grown
            .extend(obstacles.iter().enumerate().map(|(i, disc)| Disc {
                center: disc.center,
                radius: disc.radius + REACH_STEPS * velocities.get(i).map_or(0.0, |v| v.length()),
            }));
        let grown = std::mem::take(&mut self.grown);
        let previous = self.last_path.take();
        let mut spare = std::mem::take(&mut self.spare);
        self.last_path = self
            .plan_from(
                position,
                percept.goal,
                &grown,
                previous.as_ref(),
                &mut spare,
            )
            .or_else(|| self.plan_from(position, percept.goal, obstacles, None, &mut spare));
        self.grown = grown;
        self.spare = spare;
        if let Some(path) = &self.last_path {
            // The first corner that is not where the agent already stands.
            if let Some(target) = path.points.iter().find(|p| p.distance(position) > 1e-6) {
                return self.heading_toward(position, *target, percept.goal);
            }
            return Action {
                heading: 0.0,
                speed: 0.0,
            };
        }
        let wait = Action {
            heading: 0.0,
            speed: 0.0,
        };
        if percept.guidance == Vec2::ZERO {
            return wait;
        }
        let next = position + percept.guidance * self.step_length;
        let clear = obstacles.iter().all(|disc| {
            disc.center.distance(next) > disc.radius + self.agent_radius + self.step_length
        });
        if clear {
            self.heading_toward(position, position + percept.guidance, percept.goal)
        } else {
            wait
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planning::obstacle_shapes_with;

    fn world() -> World {
        World {
            seed: 0,
            boundary: vec![
                Vec2::new(0.0, 0.0),
                Vec2::new(10.0, 0.0),
                Vec2::new(10.0, 10.0),
                Vec2::new(0.0, 10.0),
            ],
            obstacles: vec![],
            start: Vec2::new(1.0, 5.0),
            goal: Vec2::new(9.0, 5.0),
        }
    }

    fn percept(position: Vec2, goal: Vec2) -> Percept<'static> {
        Percept {
            step: 0,
            ranges: &[],
            position,
            goal,
            guidance: (goal - position).normalize_or_zero(),
            static_distance: position.distance(goal),
        }
    }

    #[test]
    fn goes_straight_when_clear_and_detours_around_a_current_obstacle() {
        let world = world();
        let mut replan = Replan::new(&AgentSpec::default());
        replan.reset(&world, 0);
        let action = replan.act(&percept(world.start, world.goal), None);
        assert!(
            action.heading.abs() < 1e-4 && action.speed == 1.0,
            "{action:?}"
        );
        let obstacles = [Disc {
            center: Vec2::new(5.0, 5.0),
            radius: 1.0,
        }];
        let velocities = [Vec2::ZERO];
        let privileged = Privileged {
            obstacles: &obstacles,
            velocities: &velocities,
        };
        let action = replan.act(&percept(world.start, world.goal), Some(&privileged));
        // Tangent to the disc grown by the agent radius and the clearance, r = 1 + 0.15 + 0.05,
        // at distance 4 (asin(r / 4) off the straight line), or at most to the circumscribed
        // polygon's corners at r / cos(pi / k).
        let r = 1.0 + 0.15 + CLEARANCE;
        let low = (r / 4.0).asin();
        let high = (r / (std::f32::consts::PI / REPLAN_SIDES as f32).cos() / 4.0).asin();
        let heading = action.heading.abs();
        assert!(
            heading > low - 2e-3 && heading < high + 2e-3,
            "{action:?} vs [{low}, {high}]"
        );
        assert!(replan.last_path().unwrap().length > 8.0);
    }

    #[test]
    fn a_path_is_kept_until_an_obstacle_moves_into_it() {
        let world = world();
        let mut replan = Replan::new(&AgentSpec::default());
        replan.reset(&world, 0);
        let velocities = [Vec2::ZERO];
        let act = |replan: &mut Replan, position: Vec2, center: Vec2| {
            let obstacles = [Disc {
                center,
                radius: 1.0,
            }];
            let privileged = Privileged {
                obstacles: &obstacles,
                velocities: &velocities,
            };
            replan.act(&percept(position, world.goal), Some(&privileged));
            replan.last_path().unwrap().points.clone()
        };
        let first = act(&mut replan, world.start, Vec2::new(5.0, 5.0));
        assert!(first.len() > 2, "a detour: {first:?}");
        // One step along the first leg, the obstacle a little further off the path: the
        // corners ahead are the same (a fresh plan would hug the moved obstacle instead).
        let step = world.start + (first[1] - world.start).normalize() * 0.2;
        let away = Vec2::new(5.0, 5.0) + (world.start - first[1]).normalize() * 0.1;
        let kept = act(&mut replan, step, away);
        assert_eq!(kept[0], step);
        assert_eq!(&kept[1..], &first[1..]);
        let mut fresh = Replan::new(&AgentSpec::default());
        fresh.reset(&world, 0);
        let replanned = act(&mut fresh, step, away);
        assert_ne!(
            &replanned[1..],
            &first[1..],
            "the moved obstacle changes a fresh plan"
        );
        // The obstacle steps onto the first leg's corner: planned again, around it.
        let onto = first[1];
        let moved = act(&mut replan, step, onto);
        assert_ne!(&moved[1..], &first[1..]);
        let shapes = obstacle_shapes_with(
            &[Disc {
                center: onto,
                radius: 1.0,
            }],
            AgentSpec::default().radius + CLEARANCE,
            REPLAN_SIDES,
        )
        .unwrap();
        assert!(
            moved
                .windows(2)
                .all(|leg| !shapes[0].blocks(leg[0], leg[1], PASS_MARGIN))
        );
    }

    #[test]
    fn the_goal_in_sight_is_the_path_the_mesh_gives() {
        // Seeded worlds, positions along the straight line from start to goal: wherever the
        // shortcut applies, polyanya on the full mesh returns the same straight leg.
        let spec = crate::spec::NavSpec::default();
        let (mut in_sight, mut checked) = (0, 0);
        for seed in 0..12 {
            let world = World::generate(&spec, seed).unwrap();
            let mut replan = Replan::new(&spec.agent);
            replan.reset(&world, 0);
            let walls = replan.walls.as_ref().unwrap();
            let shapes = obstacle_shapes_with(
                &world.obstacles,
                spec.agent.radius + CLEARANCE,
                REPLAN_SIDES,
            )
            .unwrap();
            let mut mesh = walls.free.without(&shapes).mesh().unwrap().unwrap();
            for k in 0..8 {
                let position = world.start.lerp(world.goal, k as f32 / 8.0);
                checked += 1;
                if walls.in_sight(position, world.goal, &shapes) {
                    in_sight += 1;
                    let path = mesh_path(&mut mesh, position, world.goal).unwrap();
                    assert_eq!(
                        path.points,
                        vec![position, world.goal],
                        "world {seed}, k {k}"
                    );
                }
            }
        }
        assert!(
            in_sight > 4 && in_sight < checked,
            "{in_sight} of {checked}"
        );
    }

    #[test]
    fn positions_without_a_path_are_the_ones_the_mesh_finds_no_path_from() {
        // Seeded worlds, the obstacles grown until they close passages and overlap, positions
        // along the straight line from start to goal and around each obstacle's shape (inside
        // it, in its slack, just outside): wherever the free space says there is surely no
        // path, the mesh, queried as `plan_from` queries it, finds none.
        let spec = crate::spec::NavSpec::default();
        let (mut decided, mut off, mut checked) = (0, 0, 0);
        for seed in 0..30 {
            let world = World::generate(&spec, seed).unwrap();
            let mut replan = Replan::new(&spec.agent);
            replan.reset(&world, 0);
            let walls = replan.walls.as_ref().unwrap();
            for grown in [0.3, 0.8, 1.3] {
                let reach = spec.agent.radius + CLEARANCE + grown;
                let shapes = obstacle_shapes_with(&world.obstacles, reach, REPLAN_SIDES).unwrap();
                let free = walls.free.without(&shapes);
                let Some(mesh) = free.mesh().unwrap() else {
                    continue;
                };
                let along = (0..16).map(|k| world.start.lerp(world.goal, k as f32 / 16.0));
                let around = world.obstacles.iter().flat_map(|disc| {
                    (0..8).flat_map(move |k| {
                        let angle = k as f32 * std::f32::consts::TAU / 8.0 + 0.3;
                        let direction = Vec2::new(angle.cos(), angle.sin());
                        [-0.15, -0.08, -0.03, 0.01, 0.05]
                            .map(|depth| disc.center + direction * (disc.radius + reach + depth))
                    })
                });
                for position in along.chain(around) {
                    checked += 1;
                    if !free.surely_no_path(position, world.goal) {
                        continue;
                    }
                    decided += 1;
                    let mut mesh = mesh.clone();
                    off += usize::from(!mesh.point_in_mesh(position));
                    let from = if mesh.point_in_mesh(position) {
                        Some(position)
                    } else {
                        mesh.closest_point(position)
                    };
                    let path = from.and_then(|from| mesh_path(&mut mesh, from, world.goal));
                    assert!(path.is_none(), "world {seed}, grown {grown}, {position}");
                    // Polyanya itself, with its tree, agrees.
                    let baked = mesh.into_mesh();
                    assert!(
                        baked.path(position, world.goal).is_none(),
                        "world {seed}, grown {grown}, {position}"
                    );
                }
            }
        }
        assert!(decided > 200 && decided < checked, "{decided} of {checked}");
        assert!(off > 20, "{off} off the mesh");
    }

    #[test]
    fn slows_down_at_the_goal() {
        let world = world();
        let mut replan = Replan::new(&AgentSpec::default());
        replan.reset(&world, 0);
        let position = world.goal - Vec2::new(0.075, 0.0);
        let action = replan.act(&percept(position, world.goal), None);
        assert!((action.speed - 0.5).abs() < 1e-4, "{action:?}");
    }

    #[test]
    fn waits_when_the_goal_is_covered_and_the_guidance_runs_into_it() {
        let world = world();
        let mut replan = Replan::new(&AgentSpec::default());
        replan.reset(&world, 0);
        let obstacles = [Disc {
            center: Vec2::new(8.5, 5.0),
            radius: 0.6,
        }];
        let velocities = [Vec2::ZERO];
        let privileged = Privileged {
            obstacles: &obstacles,
            velocities: &velocities,
        };
        let position = Vec2::new(7.5, 5.0);
        let action = replan.act(&percept(position, world.goal), Some(&privileged));
        assert_eq!(action.speed, 0.0);
        assert!(replan.last_path().is_none());
    }
}
