//! A world instance: the boundary polygon, the obstacles at t = 0, the start and the goal.
//!
//! Generation (`World::generate`) lives here too; the obstacles' motion is in `obstacles`.

use glam::Vec2;

pub use crate::scene::{Disc, World};

use rand::Rng;

use crate::geometry;
use crate::planning::{self, Path, PlanError};
use crate::spec::{NavSpec, SpecError, WorldSpec};
use crate::streams;

/// Extra clearance kept between the agent at the start or goal and any wall or obstacle, so that
/// the planner's slightly enlarged (circumscribed) shapes still leave them free.
pub const FREE_MARGIN: f32 = 0.05;
/// Whole-world draws tried before [`World::generate`] gives up.
pub const MAX_WORLD_TRIES: usize = 200;
/// Draws tried for each polygon, obstacle and start/goal pair within one world draw.
pub const MAX_PLACEMENT_TRIES: usize = 500;

/// Why a world is invalid, or could not be generated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum WorldError {
    /// The spec itself is invalid.
    #[error(transparent)]
    Spec(#[from] SpecError),
    /// The boundary has a side count outside the spec's range.
    #[error(
        "boundary has {sides} sides, accepted {min}..={max} (world.sides_min..=world.sides_max)"
    )]
    SideCount {
        /// Sides of the boundary.
        sides: usize,
        /// `world.sides_min`.
        min: usize,
        /// `world.sides_max`.
        max: usize,
    },
    /// A coordinate is NaN or infinite.
    #[error("world contains a non-finite coordinate or radius ({0})")]
    NotFinite(&'static str),
    /// Two boundary edges cross, touch or fold back (edge `i` runs from vertex `i` to `i + 1`).
    #[error("boundary is self-intersecting: edges {0} and {1} meet")]
    SelfIntersecting(usize, usize),
    /// The boundary runs clockwise; worlds are stored counter-clockwise.
    #[error("boundary is clockwise, it must be counter-clockwise")]
    Clockwise,
    /// The agent's disc at the start is outside the boundary or overlaps a wall.
    #[error("start {0} is outside the world or the agent's disc there overlaps a wall")]
    StartInWall(Vec2),
    /// The agent's disc at the goal is outside the boundary or overlaps a wall.
    #[error("goal {0} is outside the world or the agent's disc there overlaps a wall")]
    GoalInWall(Vec2),
    /// The agent's disc at the start overlaps obstacle `index`.
    #[error("start overlaps obstacle {0}")]
    StartInObstacle(usize),
    /// The agent's disc at the goal overlaps obstacle `index`.
    #[error("goal overlaps obstacle {0}")]
    GoalInObstacle(usize),
    /// The number of obstacles is outside the spec's range.
    #[error(
        "{count} obstacles, accepted {min}..={max} (world.obstacles_min..=world.obstacles_max)"
    )]
    ObstacleCount {
        /// Obstacles in the world.
        count: usize,
        /// `world.obstacles_min`.
        min: usize,
        /// `world.obstacles_max`.
        max: usize,
    },
    /// Obstacle `index` is not entirely inside the boundary.
    #[error("obstacle {0} is not inside the world")]
    ObstacleOutside(usize),
    /// Obstacle radius outside the spec's range.
    #[error(
        "obstacle {index} has radius {radius}, accepted world.obstacle_radius_min..=world.obstacle_radius_max"
    )]
    ObstacleRadius {
        /// Which obstacle.
        index: usize,
        /// Its radius.
        radius: f32,
    },
    /// Start and goal are closer than `world.start_goal_min_distance`.
    #[error(
        "start and goal are {distance} apart, accepted >= {min} (world.start_goal_min_distance)"
    )]
    StartGoalTooClose {
        /// Their straight-line distance.
        distance: f32,
        /// `world.start_goal_min_distance`.
        min: f32,
    },
    /// No collision-free path joins start and goal in the stationary snapshot.
    #[error("start and goal are not connected in the stationary snapshot")]
    Disconnected,
    /// The planner rejected the world.
    #[error("planner: {0}")]
    Planning(#[from] PlanError),
    /// The world is larger than any the spec generates: its diameter (the largest distance
    /// between two boundary vertices) exceeds `2 world.scale_max`. Every per-world cost (the
    /// step cap, the sensors' ranges, the planner's grid) grows with it, so it is refused
    /// before any work.
    #[error(
        "world is {diameter} m across, accepted <= {max} m (2 x world.scale_max = {scale_max})"
    )]
    TooLarge {
        /// The largest distance between two boundary vertices.
        diameter: f32,
        /// `2 world.scale_max`.
        max: f32,
        /// `world.scale_max`.
        scale_max: f32,
    },
    /// Generation hit its bound of draws (the spec asks for something too hard to draw).
    #[error(
        "could not draw a world with a connected start and goal in {tries} tries (seed {seed}, \
         agent radius {agent_radius}, scale {scale_min}..{scale_max} m, \
         {obstacles_min}..={obstacles_max} obstacles): {rejections}; relax the world spec"
    )]
    GenerationFailed {
        /// The world seed.
        seed: u64,
        /// Draws tried.
        tries: usize,
        /// `agent.radius`.
        agent_radius: f32,
        /// `world.scale_min`.
        scale_min: f32,
        /// `world.scale_max`.
        scale_max: f32,
        /// `world.obstacles_min`.
        obstacles_min: usize,
        /// `world.obstacles_max`.
        obstacles_max: usize,
        /// How the draws failed.
        rejections: Rejections,
    },
}

/// Why a world draw was rejected: the stage of [`World::generate`] that ran out of tries.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Rejection {
    /// No simple boundary with long enough edges and a fair area.
    Boundary,
    /// No start and goal far enough apart with room for the agent.
    Endpoints,
    /// The obstacles did not fit.
    Obstacles,
    /// Start and goal not connected in the stationary snapshot (or not free for the planner).
    Disconnected,
}

/// How many draws were rejected at each stage.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Rejections {
    /// [`Rejection::Boundary`].
    pub boundary: usize,
    /// [`Rejection::Endpoints`].
    pub endpoints: usize,
    /// [`Rejection::Obstacles`].
    pub obstacles: usize,
    /// [`Rejection::Disconnected`].
    pub disconnected: usize,
}

impl Rejections {
    fn count(&mut self, rejection: Rejection) {
        *match rejection {
            Rejection::Boundary => &mut self.boundary,
            Rejection::Endpoints => &mut self.endpoints,
            Rejection::Obstacles => &mut self.obstacles,
            Rejection::Disconnected => &mut self.disconnected,
        } += 1;
    }
}

impl std::fmt::Display for Rejections {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} without a boundary, {} without start and goal, {} without room for the \
             obstacles, {} disconnected",
            self.boundary, self.endpoints, self.obstacles, self.disconnected
        )
    }
}

/// A random simple counter-clockwise polygon of `spec.sides_min..=spec.sides_max` sides, drawn
/// from `rng`, or `None` if [`MAX_PLACEMENT_TRIES`] draws all failed.
///
/// Vertices are random points at radius `[0.35, 1] x scale` (scale drawn in
/// `[scale_min, scale_max]`) and uniform angles, in random order, untangled by 2-opt moves
/// (reversing the chain between two crossing edges strictly shortens the tour, so it ends with no
/// crossing). Unlike sorting by angle, this reaches polygons that are not star-shaped, with deep
/// pockets and narrow passages.
pub fn random_boundary(spec: &WorldSpec, min_edge: f32, rng: &mut impl Rng) -> Option<Vec<Vec2>> {
    for _ in 0..MAX_PLACEMENT_TRIES {
        let sides = rng.random_range(spec.sides_min..=spec.sides_max);
        let scale = if spec.scale_max > spec.scale_min {
            rng.random_range(spec.scale_min..=spec.scale_max)
        } else {
            spec.scale_min
        };
        let mut points: Vec<Vec2> = (0..sides)
            .map(|_| {
                let radius = scale * rng.random_range(0.35f32..=1.0);
                let angle = rng.random_range(0.0..std::f32::consts::TAU);
                Vec2::from_angle(angle) * radius
            })
            .collect();
        if !untangle(&mut points) {
            continue;
        }
        if geometry::signed_area(&points) < 0.0 {
            points.reverse();
        }
        let edges_long_enough = geometry::edges(&points).all(|(a, b)| a.distance(b) >= min_edge);
        // A thin sliver has no room for start, goal and obstacles; ask for a fair share of the
        // scale's disc.
        let area_fair = geometry::signed_area(&points) >= 0.12 * (scale * scale) as f64;
        if edges_long_enough && area_fair && geometry::is_simple(&points) {
            return Some(points);
        }
    }
    None
}

/// 2-opt: while two edges cross, reverse the chain between them. Returns false if the move
/// bound was hit (degenerate, e.g. collinear, points).
fn untangle(points: &mut [Vec2]) -> bool {
    let n = points.len();
    for _ in 0..(50 * n * n) {
        match geometry::first_self_intersection(points) {
            None => return true,
            Some((i, j)) if i < j && !(i == 0 && j == n - 1) && j != i + 1 => {
                points[i + 1..=j].reverse();
            }
            Some(_) => return false,
        }
    }
    false
}

/// A uniform point of `polygon`'s bounding box (the caller tests where it fell).
pub(crate) fn random_point_in(polygon: &[Vec2], rng: &mut impl Rng) -> Vec2 {
    let (mut lo, mut hi) = (Vec2::splat(f32::INFINITY), Vec2::splat(f32::NEG_INFINITY));
    for &p in polygon {
        lo = lo.min(p);
        hi = hi.max(p);
    }
    Vec2::new(rng.random_range(lo.x..=hi.x), rng.random_range(lo.y..=hi.y))
}

impl World {
    /// A 10 m x 10 m square room with corner (0, 0), for unit tests with hand-placed discs.
    #[cfg(test)]
    pub(crate) fn test_room(seed: u64, obstacles: Vec<Disc>, start: Vec2, goal: Vec2) -> Self {
        World {
            seed,
            boundary: vec![
                Vec2::new(0.0, 0.0),
                Vec2::new(10.0, 0.0),
                Vec2::new(10.0, 10.0),
                Vec2::new(0.0, 10.0),
            ],
            obstacles,
            start,
            goal,
        }
    }

    /// Generates world `seed`: boundary, start and goal, then obstacles, all from
    /// `streams::world_stream(seed, streams::GEOMETRY)`. A draw that fails any check (including
    /// connectivity in the stationary snapshot, via [`planning::optimal_path`]) is discarded
    /// and the stream continues, up to [`MAX_WORLD_TRIES`] draws; a draw that finds no boundary
    /// in [`MAX_PLACEMENT_TRIES`] polygons ends it at once. Out of draws, the error says how
    /// each draw failed.
    pub fn generate(spec: &NavSpec, seed: u64) -> Result<World, WorldError> {
        Self::generate_planned(spec, seed).map(|(world, _)| world)
    }

    /// [`World::generate`] with the `L*` path its connectivity check planned: what
    /// [`planning::optimal_path`] returns for the world, so a caller that needs `L*` does not
    /// plan it a second time (`WorldPlan::with_optimal`).
    pub fn generate_planned(spec: &NavSpec, seed: u64) -> Result<(World, Path), WorldError> {
        spec.validate()?;
        Self::generate_unchecked_planned(&spec.world, spec.agent.radius, seed)
    }

    /// [`World::generate`] without validating the spec: for property sweeps over ranges wider
    /// than a spec accepts (`examples/geometry_sweep.rs`). Still bounded by
    /// [`MAX_WORLD_TRIES`] draws of at most [`MAX_PLACEMENT_TRIES`] tries per stage.
    pub fn generate_unchecked(
        w: &WorldSpec,
        agent_radius: f32,
        seed: u64,
    ) -> Result<World, WorldError> {
        Self::generate_unchecked_planned(w, agent_radius, seed).map(|(world, _)| world)
    }

    fn generate_unchecked_planned(
        w: &WorldSpec,
        agent_radius: f32,
        seed: u64,
    ) -> Result<(World, Path), WorldError> {
        let mut rng = streams::world_stream(seed, streams::GEOMETRY);
        let mut rejections = Rejections::default();
        let mut tries = 0;
        while tries < MAX_WORLD_TRIES {
            tries += 1;
            match Self::draw(w, agent_radius, seed, &mut rng) {
                Ok(planned) => return Ok(planned),
                // The boundary sampler already spent its own budget of tries: polygons with
                // these sides and edges of at least an agent diameter are out of reach, and
                // redrawing the world would only repeat that.
                Err(Rejection::Boundary) => {
                    rejections.count(Rejection::Boundary);
                    break;
                }
                Err(rejection) => rejections.count(rejection),
            }
        }
        Err(WorldError::GenerationFailed {
            seed,
            tries,
            agent_radius,
            scale_min: w.scale_min,
            scale_max: w.scale_max,
            obstacles_min: w.obstacles_min,
            obstacles_max: w.obstacles_max,
            rejections,
        })
    }

    fn draw(
        w: &WorldSpec,
        agent: f32,
        seed: u64,
        rng: &mut impl Rng,
    ) -> Result<(World, Path), Rejection> {
        let boundary = random_boundary(w, 2.0 * agent, rng).ok_or(Rejection::Boundary)?;
        let free_for_agent =
            |p: Vec2| geometry::disc_inside_polygon(p, agent, &boundary, FREE_MARGIN);
        let mut endpoints = None;
        for _ in 0..MAX_PLACEMENT_TRIES {
            let start = random_point_in(&boundary, rng);
            let goal = random_point_in(&boundary, rng);
            if start.distance(goal) >= w.start_goal_min_distance
                && free_for_agent(start)
                && free_for_agent(goal)
            {
                endpoints = Some((start, goal));
                break;
            }
        }
        let (start, goal) = endpoints.ok_or(Rejection::Endpoints)?;
        let count = rng.random_range(w.obstacles_min..=w.obstacles_max);
        let mut obstacles: Vec<Disc> = Vec::with_capacity(count);
        let mut tries = 0;
        while obstacles.len() < count {
            tries += 1;
            if tries > MAX_PLACEMENT_TRIES * count.max(1) {
                return Err(Rejection::Obstacles);
            }
            let radius = if w.obstacle_radius_max > w.obstacle_radius_min {
                rng.random_range(w.obstacle_radius_min..=w.obstacle_radius_max)
            } else {
                w.obstacle_radius_min
            };
            let center = random_point_in(&boundary, rng);
            // Clear of start and goal by one agent diameter more than touching, so an episode
            // never begins in contact.
            let clear_endpoint = radius + 3.0 * agent + FREE_MARGIN;
            if geometry::disc_inside_polygon(center, radius, &boundary, FREE_MARGIN)
                && center.distance(start) >= clear_endpoint
                && center.distance(goal) >= clear_endpoint
                && obstacles
                    .iter()
                    .all(|o| o.center.distance(center) >= o.radius + radius)
            {
                obstacles.push(Disc { center, radius });
            }
        }
        let world = World {
            seed,
            boundary,
            obstacles,
            start,
            goal,
        };
        match planning::optimal_path(&world, agent) {
            Ok(Some(path)) => Ok((world, path)),
            _ => Err(Rejection::Disconnected),
        }
    }

    /// Checks a loaded world against the spec: size, side count, simplicity, orientation, obstacles
    /// inside, start and goal free and far enough apart. Connectivity is checked separately by
    /// [`World::validate_connected`] because it needs the planner.
    pub fn validate(&self, spec: &NavSpec) -> Result<(), WorldError> {
        let w = &spec.world;
        let agent = spec.agent.radius;
        let finite = self.boundary.iter().all(|p| p.is_finite())
            && self.start.is_finite()
            && self.goal.is_finite()
            && self
                .obstacles
                .iter()
                .all(|o| o.center.is_finite() && o.radius.is_finite());
        if !finite {
            return Err(WorldError::NotFinite("boundary, start, goal or obstacles"));
        }
        let sides = self.boundary.len();
        if !(w.sides_min..=w.sides_max).contains(&sides) {
            return Err(WorldError::SideCount {
                sides,
                min: w.sides_min,
                max: w.sides_max,
            });
        }
        // After the side count: the diameter is quadratic in it.
        let diameter = geometry::diameter(&self.boundary);
        if diameter.is_nan() || diameter > 2.0 * w.scale_max {
            return Err(WorldError::TooLarge {
                diameter,
                max: 2.0 * w.scale_max,
                scale_max: w.scale_max,
            });
        }
        if let Some((i, j)) = geometry::first_self_intersection(&self.boundary) {
            return Err(WorldError::SelfIntersecting(i, j));
        }
        if geometry::signed_area(&self.boundary) <= 0.0 {
            return Err(WorldError::Clockwise);
        }
        if !geometry::disc_inside_polygon(self.start, agent, &self.boundary, 0.0) {
            return Err(WorldError::StartInWall(self.start));
        }
        if !geometry::disc_inside_polygon(self.goal, agent, &self.boundary, 0.0) {
            return Err(WorldError::GoalInWall(self.goal));
        }
        let count = self.obstacles.len();
        if !(w.obstacles_min..=w.obstacles_max).contains(&count) {
            return Err(WorldError::ObstacleCount {
                count,
                min: w.obstacles_min,
                max: w.obstacles_max,
            });
        }
        for (index, o) in self.obstacles.iter().enumerate() {
            if !(w.obstacle_radius_min..=w.obstacle_radius_max).contains(&o.radius) {
                return Err(WorldError::ObstacleRadius {
                    index,
                    radius: o.radius,
                });
            }
            if !geometry::disc_inside_polygon(o.center, o.radius, &self.boundary, 0.0) {
                return Err(WorldError::ObstacleOutside(index));
            }
            if o.center.distance(self.start) < o.radius + agent {
                return Err(WorldError::StartInObstacle(index));
            }
            if o.center.distance(self.goal) < o.radius + agent {
                return Err(WorldError::GoalInObstacle(index));
            }
        }
        let distance = self.start.distance(self.goal);
        if distance < w.start_goal_min_distance {
            return Err(WorldError::StartGoalTooClose {
                distance,
                min: w.start_goal_min_distance,
            });
        }
        Ok(())
    }

    /// [`World::validate`], then connectivity of start and goal in the stationary snapshot.
    pub fn validate_connected(&self, spec: &NavSpec) -> Result<(), WorldError> {
        self.validate(spec)?;
        match planning::optimal_path(self, spec.agent.radius)? {
            Some(_) => Ok(()),
            None => Err(WorldError::Disconnected),
        }
    }

    /// The agent's disc at the start.
    pub fn start_disc(&self, spec: &NavSpec) -> Disc {
        Disc {
            center: self.start,
            radius: spec.agent.radius,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn generated_worlds_validate_and_are_connected() {
        let spec = NavSpec::default();
        for seed in 0..10 {
            let world = World::generate(&spec, seed).unwrap();
            assert_eq!(world.seed, seed);
            world.validate_connected(&spec).unwrap();
        }
    }

    #[test]
    fn same_seed_same_world_other_seed_other_world() {
        let spec = NavSpec::default();
        assert_eq!(
            World::generate(&spec, 5).unwrap(),
            World::generate(&spec, 5).unwrap()
        );
        assert_ne!(
            World::generate(&spec, 5).unwrap(),
            World::generate(&spec, 6).unwrap()
        );
    }

    #[test]
    fn invalid_spec_is_an_error() {
        let mut spec = NavSpec::default();
        spec.sensors.rays = 7;
        assert!(matches!(
            World::generate(&spec, 0),
            Err(WorldError::Spec(_))
        ));
    }

    #[test]
    fn impossible_spec_hits_the_bound() {
        let mut spec = NavSpec::default();
        // A 3 m start-goal distance cannot fit in worlds of radius at most 1.05 m.
        spec.world.scale_min = 1.0;
        spec.world.scale_max = 1.05;
        spec.world.start_goal_min_distance = 2.09;
        spec.world.obstacle_radius_max = 0.2;
        assert!(matches!(
            World::generate(&spec, 3),
            Err(WorldError::GenerationFailed { seed: 3, .. })
        ));
    }
}
