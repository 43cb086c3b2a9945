//! The artificial potential field baseline (Khatib 1986) on the same information as the
//! capability agent: the range readings and the static-map guidance. It never reads obstacle
//! positions.
//!
//! The attractive force is a unit vector toward a lookahead point on the guidance direction
//! (conic potential, so its pull does not grow with distance); each range reading whose
//! clearance `d` (range minus the agent's radius) is below the influence distance `d0` pushes
//! away along its ray with Khatib's gradient `k (1/d - 1/d0) / d^2` (distances in agent radii,
//! so the field scales with the agent). The heading is the direction of the sum; the speed falls
//! with the nearest clearance and near the goal.
//!
//! Local minima: when the agent has moved less than `stuck_fraction` of what it could have over
//! the last `stuck_window` steps, it adds a tangential force (perpendicular to the attraction)
//! for `escape_steps`; the side is drawn from the controller's own seeded stream
//! (`streams::CONTROLLER`), so a run is reproducible and two stuck spells need not turn the same
//! way.

use glam::Vec2;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use super::dwa::{distance_to_goal, guidance_target, ray_directions};
use crate::episode::{Action, Controller, Percept, Privileged};
use crate::spec::NavSpec;
use crate::streams;
use crate::world::World;

/// The potential-field tunables, lengths in agent radii or sensor ranges.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PotentialFieldParams {
    /// Distance of the attraction point along the guidance direction, in sensor ranges.
    pub lookahead: f32,
    /// Magnitude of the attractive force.
    pub attractive_gain: f32,
    /// Khatib's repulsive gain `k`, per range reading.
    pub repulsive_gain: f32,
    /// Influence distance `d0` of an obstacle reading, in agent radii of clearance.
    pub influence_distance: f32,
    /// Clearance (agent radii) below which the speed is reduced linearly.
    pub slow_clearance: f32,
    /// Slowest speed fraction when moving near obstacles (never zero, to keep moving).
    pub min_speed: f32,
    /// Distance to the goal (agent radii) inside which the speed falls linearly.
    pub slow_distance: f32,
    /// Number of steps over which progress is measured to detect a local minimum.
    pub stuck_window: usize,
    /// A local minimum is declared when the displacement over the window is below this fraction
    /// of `stuck_window * step_length`.
    pub stuck_fraction: f32,
    /// Magnitude of the tangential escape force, relative to the attractive gain.
    pub escape_gain: f32,
    /// How long an escape lasts, in steps.
    pub escape_steps: usize,
}

impl Default for PotentialFieldParams {
    fn default() -> Self {
        Self {
            lookahead: 1.0,
            attractive_gain: 1.0,
            repulsive_gain: 1.0,
            influence_distance: 4.0,
            slow_clearance: 2.0,
            min_speed: 0.3,
            slow_distance: 4.0,
            stuck_window: 10,
            stuck_fraction: 0.2,
            escape_gain: 2.0,
            escape_steps: 15,
        }
    }
}

/// An invalid potential-field parameter: one variant per field.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum PotentialFieldParamsError {
    /// `lookahead` must be in (0, 100].
    #[error("potential_field.lookahead must be in (0, 100], got {0}")]
    Lookahead(f32),
    /// `attractive_gain` must be in (0, 1e6].
    #[error("potential_field.attractive_gain must be in (0, 1e6], got {0}")]
    AttractiveGain(f32),
    /// `repulsive_gain` must be in [0, 1e6].
    #[error("potential_field.repulsive_gain must be in [0, 1e6], got {0}")]
    RepulsiveGain(f32),
    /// `influence_distance` must be in (0, 100].
    #[error("potential_field.influence_distance must be in (0, 100], got {0}")]
    InfluenceDistance(f32),
    /// `slow_clearance` must be in [0, 100].
    #[error("potential_field.slow_clearance must be in [0, 100], got {0}")]
    SlowClearance(f32),
    /// `min_speed` must be in (0, 1].
    #[error("potential_field.min_speed must be in (0, 1], got {0}")]
    MinSpeed(f32),
    /// `slow_distance` must be in [0, 100].
    #[error("potential_field.slow_distance must be in [0, 100], got {0}")]
    SlowDistance(f32),
    /// `stuck_window` must be in 1..=1000.
    #[error("potential_field.stuck_window must be in 1..=1000, got {0}")]
    StuckWindow(usize),
    /// `stuck_fraction` must be in [0, 1].
    #[error("potential_field.stuck_fraction must be in [0, 1], got {0}")]
    StuckFraction(f32),
    /// `escape_gain` must be in [0, 1e6].
    #[error("potential_field.escape_gain must be in [0, 1e6], got {0}")]
    EscapeGain(f32),
    /// `escape_steps` must be in 0..=10000.
    #[error("potential_field.escape_steps must be in 0..=10000, got {0}")]
    EscapeSteps(usize),
}

fn in_range(x: f32, low: f32, high: f32) -> bool {
    x >= low && x <= high
}

impl PotentialFieldParams {
    /// Checks every field; the first invalid one is reported.
    pub fn check(&self) -> Result<(), PotentialFieldParamsError> {
        use PotentialFieldParamsError as E;
        let p = self;
        if !(p.lookahead > 0.0 && p.lookahead <= 100.0) {
            return Err(E::Lookahead(p.lookahead));
        }
        if !(p.attractive_gain > 0.0 && p.attractive_gain <= 1e6) {
            return Err(E::AttractiveGain(p.attractive_gain));
        }
        if !in_range(p.repulsive_gain, 0.0, 1e6) {
            return Err(E::RepulsiveGain(p.repulsive_gain));
        }
        if !(p.influence_distance > 0.0 && p.influence_distance <= 100.0) {
            return Err(E::InfluenceDistance(p.influence_distance));
        }
        if !in_range(p.slow_clearance, 0.0, 100.0) {
            return Err(E::SlowClearance(p.slow_clearance));
        }
        if !(p.min_speed > 0.0 && p.min_speed <= 1.0) {
            return Err(E::MinSpeed(p.min_speed));
        }
        if !in_range(p.slow_distance, 0.0, 100.0) {
            return Err(E::SlowDistance(p.slow_distance));
        }
        if !(1..=1000).contains(&p.stuck_window) {
            return Err(E::StuckWindow(p.stuck_window));
        }
        if !in_range(p.stuck_fraction, 0.0, 1.0) {
            return Err(E::StuckFraction(p.stuck_fraction));
        }
        if !in_range(p.escape_gain, 0.0, 1e6) {
            return Err(E::EscapeGain(p.escape_gain));
        }
        if p.escape_steps > 10_000 {
            return Err(E::EscapeSteps(p.escape_steps));
        }
        Ok(())
    }
}

/// The potential-field controller (`potential-field`), non-privileged.
#[derive(Debug, Clone)]
pub struct PotentialField {
    params: PotentialFieldParams,
    radius: f32,
    step_length: f32,
    max_range: f32,
    directions: Vec<Vec2>,
    /// Ring buffer of the last `stuck_window + 1` positions.
    history: Vec<Vec2>,
    seen: usize,
    escape_left: usize,
    escape_side: f32,
    rng: ChaCha8Rng,
}

impl PotentialField {
    /// A potential-field controller scaled to the agent and sensors of `spec`.
    pub fn new(
        spec: &NavSpec,
        params: PotentialFieldParams,
    ) -> Result<Self, PotentialFieldParamsError> {
        params.check()?;
        let window = params.stuck_window + 1;
        Ok(Self {
            params,
            radius: spec.agent.radius,
            step_length: spec.agent.step_length,
            max_range: spec.sensors.max_range,
            directions: ray_directions(spec.sensors.rays),
            history: vec![Vec2::ZERO; window],
            seen: 0,
            escape_left: 0,
            escape_side: 1.0,
            rng: streams::world_stream(0, streams::CONTROLLER),
        })
    }

    /// The parameters in use (written into result files).
    pub fn params(&self) -> &PotentialFieldParams {
        &self.params
    }

    /// Records the position; true if the agent has barely moved over the whole window.
    fn stalled(&mut self, position: Vec2) -> bool {
        let n = self.history.len();
        let slot = self.seen % n;
        self.history[slot] = position;
        self.seen += 1;
        if self.seen < n {
            return false;
        }
        let oldest = self.history[self.seen % n];
        let budget = self.params.stuck_window as f32 * self.step_length;
        position.distance(oldest) < self.params.stuck_fraction * budget
    }
}

impl Controller for PotentialField {
    fn name(&self) -> &str {
        "potential-field"
    }

    fn reset(&mut self, _world: &World, seed: u64) {
        self.rng = streams::world_stream(seed, streams::CONTROLLER);
        self.seen = 0;
        self.escape_left = 0;
        self.escape_side = 1.0;
    }

    fn act(&mut self, percept: &Percept<'_>, _privileged: Option<&Privileged<'_>>) -> Action {
        let p = &self.params;
        let target = guidance_target(percept, p.lookahead * self.max_range);
        let attraction = (target - percept.position).normalize_or_zero() * p.attractive_gain;

        let mut repulsion = Vec2::ZERO;
        let mut nearest = f32::INFINITY;
        for (&r, &d) in percept.ranges.iter().zip(&self.directions) {
            if !(r.is_finite() && r < 0.999) {
                continue;
            }
            // Clearance in agent radii, floored so that contact gives a large, finite push.
            let clearance = ((r.max(0.0) * self.max_range - self.radius) / self.radius).max(0.05);
            nearest = nearest.min(clearance);
            if clearance < p.influence_distance {
                let magnitude = p.repulsive_gain * (1.0 / clearance - 1.0 / p.influence_distance)
                    / (clearance * clearance);
                repulsion -= d * magnitude;
            }
        }

        let stalled = self.stalled(percept.position);
        if self.escape_left == 0 && stalled {
            self.escape_left = self.params.escape_steps;
            self.escape_side = if self.rng.random::<bool>() { 1.0 } else { -1.0 };
            // Start a fresh window so the escape is judged on its own progress.
            self.seen = 0;
        }
        let p = &self.params;
        let mut force = attraction + repulsion;
        if self.escape_left > 0 {
            self.escape_left -= 1;
            force += attraction.perp() * (self.escape_side * p.escape_gain);
        }

        let heading = if force.length_squared() > 1e-12 {
            force.y.atan2(force.x)
        } else {
            attraction.y.atan2(attraction.x)
        };
        let near_obstacle = if p.slow_clearance > 0.0 {
            (nearest / p.slow_clearance).clamp(p.min_speed, 1.0)
        } else {
            1.0
        };
        let slow = p.slow_distance * self.radius;
        let near_goal = if slow > 0.0 {
            (distance_to_goal(percept) / slow).clamp(0.0, 1.0)
        } else {
            1.0
        };
        // Never slower than needed to cover the goal radius in one step at the goal.
        let speed = near_obstacle.min(near_goal.max(p.min_speed));
        Action {
            heading,
            speed: speed.clamp(0.0, 1.0),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn percept<'a>(ranges: &'a [f32], position: Vec2) -> Percept<'a> {
        Percept {
            step: 0,
            ranges,
            position,
            goal: Vec2::new(10.0, 0.0),
            guidance: Vec2::X,
            static_distance: 10.0 - position.x,
        }
    }

    #[test]
    fn invalid_parameters_are_named() {
        let spec = NavSpec::default();
        let bad = PotentialFieldParams {
            min_speed: 0.0,
            ..Default::default()
        };
        assert!(matches!(
            PotentialField::new(&spec, bad),
            Err(PotentialFieldParamsError::MinSpeed(_))
        ));
    }

    #[test]
    fn heads_along_guidance_in_open_space_at_full_speed() {
        let spec = NavSpec::default();
        let mut pf = PotentialField::new(&spec, Default::default()).unwrap();
        let ranges = vec![1.0; 32];
        let a = pf.act(&percept(&ranges, Vec2::ZERO), None);
        assert!(a.heading.abs() < 1e-5);
        assert!((a.speed - 1.0).abs() < 1e-6);
    }

    #[test]
    fn a_close_reading_pushes_the_heading_away() {
        let spec = NavSpec::default();
        let mut pf = PotentialField::new(&spec, Default::default()).unwrap();
        // An obstacle North-East (ray 4 = 45 deg) at one radius of clearance.
        let mut ranges = vec![1.0; 32];
        ranges[4] = 2.0 * spec.agent.radius / spec.sensors.max_range;
        let a = pf.act(&percept(&ranges, Vec2::ZERO), None);
        assert!(
            a.heading < -0.05,
            "heading {} should turn South of East",
            a.heading
        );
        assert!(a.speed < 1.0);
    }

    #[test]
    fn escapes_sideways_when_stalled() {
        let spec = NavSpec::default();
        let params = PotentialFieldParams::default();
        let window = params.stuck_window;
        let mut pf = PotentialField::new(&spec, params).unwrap();
        let ranges = vec![1.0; 32];
        let mut last = Action {
            heading: 0.0,
            speed: 0.0,
        };
        // Same position every step: a local minimum.
        for _ in 0..=window {
            last = pf.act(&percept(&ranges, Vec2::ZERO), None);
        }
        assert!(
            last.heading.abs() > 0.5,
            "heading {} has no tangential part",
            last.heading
        );
    }
}
