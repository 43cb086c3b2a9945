//! The complex agent's safety: how fast what each ray sees approaches, the headings safe at
//! each safety level, the admissible canonical actions of the blend, the moves the static map's
//! walls leave open.
//!
//! Safety levels relax (no clearance, then half a step and the bare radius) within the cone
//! first; near moving obstacles only once the agent counts as blocked. A wall point already
//! nearer than the margins forbids only approaching moves, so the agent never waits forever
//! beside a wall.

use glam::Vec2;
use templar::capability::world_action;

use super::ComplexAgent;
use crate::actions::{ACTIONS, HEADINGS, WAIT, heading_vector};
use crate::agents::capability::{clear_of_walls, heading_action};
use crate::episode::{Action, Percept};
use crate::geometry;

/// Clearance kept beside a move from the points the rays see (metres beyond the radius).
pub const SIDE_MARGIN: f32 = 0.03;

/// Shrinkage of a reading (metres) below what a static scene explains that counts as noise.
pub const CLOSING_NOISE: f32 = 0.03;

/// Number of safety levels the admissible headings relax through (see
/// [`ComplexAgent`]'s `safe_headings`).
pub const SAFETY_LEVELS: usize = 3;

/// Longest gap (in steps) between the previous scan's neighbouring points that still counts as
/// one surface when predicting the static reading.
pub const CLOSING_BRIDGE_STEPS: f32 = 2.0;

impl ComplexAgent {
    /// Estimates, per ray, how fast what it sees approaches (metres per step, 0 when nothing
    /// does), from this scan and the previous one: the previous scan's points (world frame)
    /// joined into a polyline are what a static scene would show; a ray reading shorter than
    /// that polyline along it, by more than noise, sees something that moved towards the agent.
    /// A reading where the previous scan saw nothing within range, nearer than the agent's own
    /// motion explains, is something that came into view.
    pub(super) fn estimate_closing(&mut self, percept: &Percept<'_>) {
        let n = percept.ranges.len();
        let max_range = self.spec.sensors.max_range;
        let step = self.spec.agent.step_length;
        let cap = step;
        let bridge = CLOSING_BRIDGE_STEPS * step;
        let direction = |j: usize| Vec2::from_angle(std::f32::consts::TAU * j as f32 / n as f32);
        self.closing.clear();
        self.closing.resize(n, 0.0);
        if self.previous_scan.len() == n
            && let Some(origin) = self.last_position
        {
            let moved = origin.distance(percept.position);
            for j in 0..n {
                if percept.ranges[j] >= 1.0 {
                    continue;
                }
                let reading = percept.ranges[j] * max_range;
                let u = direction(j);
                let mut expected: Option<f32> = None;
                for k in 0..n {
                    let (Some(a), Some(b)) =
                        (self.previous_scan[k], self.previous_scan[(k + 1) % n])
                    else {
                        continue;
                    };
                    if a.distance(b) > bridge {
                        continue;
                    }
                    if let Some(t) = geometry::ray_segment(percept.position, u, a, b) {
                        expected = Some(expected.map_or(t, |e| e.min(t)));
                    }
                }
                let expected = match expected {
                    Some(e) => e,
                    // Unseen before: within range less what the agent's motion brought in.
                    None if self.previous_scan[j].is_none() => max_range - moved,
                    None => continue,
                };
                let excess = expected - reading - CLOSING_NOISE;
                if excess > 0.0 {
                    self.closing[j] = excess.min(cap);
                }
            }
        }
        self.previous_scan.clear();
        self.previous_scan.extend((0..n).map(|j| {
            (percept.ranges[j] < 1.0)
                .then(|| percept.position + direction(j) * percept.ranges[j] * max_range)
        }));
    }

    /// Whether a move along world action `world` from `position` keeps the disc swept over
    /// `wall_reach` of a step clear of the static map's walls (map knowledge, as the
    /// plan's edges); always with no reach set, for waiting, or before `reset`.
    pub(super) fn clear_of_walls(&self, position: Vec2, world: Option<usize>) -> bool {
        if let (Some((at, open)), Some(h)) = (self.wall_filter.as_ref(), world)
            && *at == position
            && h < HEADINGS
        {
            return open[h];
        }
        match (self.params.wall_reach, self.model.as_ref()) {
            (Some(reach), Some(model)) => clear_of_walls(
                position,
                world.unwrap_or(WAIT),
                reach * self.spec.agent.step_length,
                self.spec.agent.radius,
                &model.boundary,
            ),
            _ => true,
        }
    }

    /// With [`ComplexParams::wall_risk`](super::ComplexParams::wall_risk), the world headings
    /// the noise-aware wall filter passes at `position` ([`crate::wall_risk::WallRisk::open_headings`]).
    /// `in_force` false: the relaxed threshold ([`ComplexParams::wall_risk_patience`]).
    pub(super) fn open_headings(
        &self,
        position: Vec2,
        in_force: bool,
    ) -> Option<(Vec2, [bool; HEADINGS])> {
        let (threshold, reach, model) = (
            self.params.wall_risk?,
            self.params.wall_reach?,
            self.model.as_ref()?,
        );
        let threshold = if in_force {
            threshold
        } else {
            threshold.max(self.params.wall_risk_relaxed)
        };
        let reach = reach * self.spec.agent.step_length;
        let open = (self.wall_model).open_headings(position, reach, threshold, &model.boundary);
        Some((position, open))
    }

    /// Whether the noise-aware filter acts this step, the static-map distance to the goal
    /// being `distance`: not after [`ComplexParams::wall_risk_patience`] steps without a new
    /// least distance, until the next one.
    pub(super) fn wall_risk_in_force(&mut self, distance: f32) -> bool {
        let (best, since) = &mut self.best_distance;
        if distance < *best - 1e-3 {
            *best = distance;
            *since = 0;
        } else {
            *since += 1;
        }
        *since < self.params.wall_risk_patience
    }

    /// Whether `action` from `position` keeps to [`ComplexParams::wall_risk`] where
    /// [`ComplexParams::wall_risk_everywhere`] asks it to (always otherwise, and while the
    /// filter gives way).
    pub(super) fn wall_risk_heeded(&self, position: Vec2, action: Action) -> bool {
        match (self.params.wall_risk, self.model.as_ref()) {
            (Some(t), Some(model))
                if self.params.wall_risk_everywhere && self.wall_filter.is_some() =>
            {
                let p = (self.wall_model).probability_along(
                    position,
                    action.heading,
                    action.speed,
                    &model.boundary,
                );
                p <= t
            }
            _ => true,
        }
    }

    /// Full speed along `direction`, or, where that breaks [`Self::wall_risk_heeded`], along
    /// the heading nearest it that the wall filter passes.
    pub(super) fn walled_heading(&self, position: Vec2, direction: Vec2) -> Action {
        let action = heading_action(direction);
        if self.wall_risk_heeded(position, action) {
            return action;
        }
        (0..HEADINGS)
            .filter(|&h| self.clear_of_walls(position, Some(h)))
            .max_by(|&a, &b| {
                heading_vector(a)
                    .dot(direction)
                    .total_cmp(&heading_vector(b).dot(direction))
            })
            .map_or(action, crate::actions::command)
    }

    /// The world headings safe at safety `level` (0: the clearance ahead and the margins
    /// beside; 1: no clearance beyond a full step ahead; 2: half a step ahead and the bare radius
    /// beside, seen points not moved on). At every level a seen point already nearer than the
    /// distance to keep only forbids moves that approach it: moving away from a wall the agent
    /// stands close to is always safe.
    pub(super) fn safe_headings(
        &self,
        ranges: &[f32],
        closing: &[f32],
        level: usize,
    ) -> [bool; HEADINGS] {
        let n = ranges.len();
        let max_range = self.spec.sensors.max_range.max(1e-6);
        let step = self.spec.agent.step_length;
        let radius = self.spec.agent.radius;
        let need = self.params.clearance.map(|c| match level {
            0 => (radius + step + c) / max_range,
            1 => (radius + step) / max_range,
            _ => (radius + 0.5 * step) / max_range,
        });
        let margin_steps = if level >= 2 {
            0.0
        } else {
            self.params.closing_margin_steps
        };
        // The seen points (agent frame), moved on by one step of their closing speed, each with
        // the distance the move must keep from it.
        let points: Vec<(Vec2, f32)> = (0..n)
            .filter(|&j| ranges[j] < 1.0)
            .map(|j| {
                let u = Vec2::from_angle(std::f32::consts::TAU * j as f32 / n as f32);
                let speed = if level >= 2 {
                    0.0
                } else {
                    closing.get(j).copied().unwrap_or(0.0)
                };
                let point = u * (ranges[j] * max_range - speed).max(0.0);
                let keep = if level >= 2 {
                    radius
                } else {
                    radius + SIDE_MARGIN + margin_steps * speed
                };
                // A wall (the static map explains the reading) does not move: once nearer than
                // the distance to keep, only moves that approach it are unsafe.
                let wall = self
                    .map_ranges
                    .get(j)
                    .is_some_and(|&m| (m - ranges[j]) * max_range <= CLOSING_NOISE);
                let keep = if wall || level >= 2 {
                    keep.min(point.length() - 1e-4)
                } else {
                    keep
                };
                (point, keep)
            })
            .collect();
        let mut safe_world = [false; HEADINGS];
        for (world, safe) in safe_world.iter_mut().enumerate() {
            let heading = heading_vector(world);
            let ahead = need.is_none_or(|need| {
                n == 0 || {
                    // Ahead: the ray along the heading and its two neighbours (the disc's width).
                    let centre = world * n / HEADINGS;
                    [n - 1, 0, 1].iter().all(|&o| {
                        let j = (centre + o) % n;
                        let speed = closing.get(j).copied().unwrap_or(0.0);
                        ranges[j] * max_range - margin_steps * speed >= need * max_range
                    })
                }
            });
            let end = heading * step * 1.2;
            let beside = need.is_none()
                || points
                    .iter()
                    .all(|&(p, reach)| geometry::distance_to_segment(p, Vec2::ZERO, end) >= reach);
            *safe = ahead && beside;
        }
        safe_world
    }

    /// The canonical actions the blend may choose: the safe world headings nearest the desired
    /// direction (the two neighbours of its exact angle, widened by one heading each side while
    /// none of them is safe, up to `cone_degrees`, then every safe heading), or wait when none is.
    /// Safe: the rays along the heading read at least the clearance, and no seen point, moved
    /// on by its estimated closing speed, is within the radius (grown with that speed) of the
    /// move.
    pub(super) fn admissible(
        &self,
        ranges: &[f32],
        closing: &[f32],
        group: &templar::symmetry::SymmetryGroup,
        element: usize,
        desired: Vec2,
    ) -> [bool; ACTIONS] {
        // Safety levels, strictest first; the first with any safe heading is used, so a narrow
        // passage or a wall already nearer than the margins never leaves only waiting.
        // With `wait_for_obstacles`, near a moving obstacle waiting is kept (to let it pass, at
        // no path length) until the agent counts as blocked.
        let max_range = self.spec.sensors.max_range;
        let obstacle_seen = (0..ranges.len()).any(|j| {
            ranges[j] < 1.0
                && self
                    .map_ranges
                    .get(j)
                    .is_none_or(|&m| (m - ranges[j]) * max_range > CLOSING_NOISE)
        });
        let levels = if self.params.wait_for_obstacles
            && obstacle_seen
            && self.still < self.params.blocked_steps
        {
            1
        } else {
            SAFETY_LEVELS
        };
        // World headings by angular distance from the desired direction.
        let per = std::f32::consts::TAU / HEADINGS as f32;
        let angle = desired.y.atan2(desired.x).rem_euclid(std::f32::consts::TAU) / per;
        let below = (angle.floor() as usize) % HEADINGS;
        let widest = self.params.cone_degrees.map_or(HEADINGS / 2, |c| {
            ((c.to_radians() / per).ceil() as usize).clamp(1, HEADINGS / 2)
        });
        let within_cone = |safe_world: &[bool; HEADINGS]| {
            let mut chosen = [false; HEADINGS];
            for widen in 0..widest {
                let h = HEADINGS;
                let mut any = false;
                for world in [(below + h - widen) % h, (below + 1 + widen) % h] {
                    if safe_world[world] {
                        chosen[world] = true;
                        any = true;
                    }
                }
                if any {
                    return Some(chosen);
                }
            }
            None
        };
        // Within the cone at the strictest level that has a safe heading there (so a narrow
        // passage ahead is taken at a relaxed level rather than turned away from at a strict
        // one), else any safe heading at the strictest level that has one.
        let mut first_safe: Option<[bool; HEADINGS]> = None;
        let mut chosen = None;
        for level in 0..levels {
            let safe_world = self.safe_headings(ranges, closing, level);
            if let Some(c) = within_cone(&safe_world) {
                chosen = Some(c);
                break;
            }
            if first_safe.is_none() && safe_world.iter().any(|&b| b) {
                first_safe = Some(safe_world);
            }
        }
        let chosen = chosen.or(first_safe).unwrap_or([false; HEADINGS]);
        let any = chosen.iter().any(|&b| b);
        let mut allowed = [false; ACTIONS];
        for (a, slot) in allowed.iter_mut().enumerate() {
            let world = world_action(group, element, a).unwrap_or(WAIT);
            *slot = if any {
                world < HEADINGS && chosen[world]
            } else {
                world == WAIT
            };
        }
        allowed
    }
}

#[cfg(test)]
mod tests {
    use std::sync::Arc;

    use super::*;
    use crate::agents::complex::{ComplexParams, open_space_library};
    use crate::experiment::ExperimentSpec;

    /// A complex agent of an open-space library (no simulator, no world).
    fn agent() -> (ComplexAgent, ExperimentSpec) {
        let spec = ExperimentSpec::default();
        let library = open_space_library(&spec);
        let agent = ComplexAgent::new(Arc::new(library), &spec, ComplexParams::default()).unwrap();
        (agent, spec)
    }

    #[test]
    fn open_space_is_safe_everywhere_and_a_near_point_forbids_only_approaching_it() {
        let (mut agent, spec) = agent();
        let rays = spec.sensors.rays;
        let open = vec![1.0; rays];
        let still = vec![0.0; rays];
        for level in 0..SAFETY_LEVELS {
            assert!(agent.safe_headings(&open, &still, level).iter().all(|&s| s));
        }
        // A wall point dead East, nearer than the radius plus a step: moving East is unsafe,
        // moving West is safe at every level; the static map explains the reading (a wall).
        let mut near = open.clone();
        near[0] = (spec.agent.radius + 0.5 * spec.agent.step_length) / spec.sensors.max_range;
        agent.map_ranges = near.clone();
        for level in 0..SAFETY_LEVELS {
            let safe = agent.safe_headings(&near, &still, level);
            assert!(!safe[0], "level {level}: East into the wall");
            assert!(safe[HEADINGS / 2], "level {level}: West away from it");
        }
    }

    #[test]
    fn with_no_safe_heading_the_blend_may_only_wait() {
        let (mut agent, spec) = agent();
        let rays = spec.sensors.rays;
        // Walls all around, touching the disc.
        let boxed = vec![spec.agent.radius / spec.sensors.max_range; rays];
        agent.map_ranges = boxed.clone();
        let closing = vec![0.0; rays];
        let group = agent.library.contexts.group().clone();
        let allowed = agent.admissible(&boxed, &closing, &group, 0, glam::Vec2::X);
        for (a, &ok) in allowed.iter().enumerate() {
            assert_eq!(ok, a == WAIT, "action {a}");
        }
    }

    #[test]
    fn a_move_whose_swept_disc_reaches_a_wall_is_closed_and_the_filter_can_be_off() {
        use crate::episode::Controller;
        use crate::world::World;

        let (mut agent, spec) = agent();
        let corner = |x: f32, y: f32| glam::Vec2::new(x, y);
        let world = World {
            seed: 0,
            boundary: vec![
                corner(0.0, 0.0),
                corner(4.0, 0.0),
                corner(4.0, 4.0),
                corner(0.0, 4.0),
            ],
            obstacles: vec![],
            start: corner(1.0, 2.0),
            goal: corner(3.0, 2.0),
        };
        agent.reset(&world, 0);
        // A gap of 0.1 m to the West wall, less than a step: West closed, East and North open.
        let position = corner(spec.agent.radius + 0.1, 2.0);
        let west = HEADINGS / 2;
        assert!(!agent.clear_of_walls(position, Some(west)));
        assert!(agent.clear_of_walls(position, Some(0)));
        assert!(agent.clear_of_walls(position, Some(HEADINGS / 4)));
        assert!(agent.clear_of_walls(position, Some(WAIT)));
        agent.params.wall_reach = None;
        assert!(agent.clear_of_walls(position, Some(west)));
    }
}
