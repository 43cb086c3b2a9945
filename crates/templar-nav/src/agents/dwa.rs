//! The Dynamic Window Approach baseline (Fox, Burgard & Thrun 1997), after PythonRobotics'
//! `dynamic_window_approach.py`, on the same information as the capability agent: the 32 range
//! readings and the static-map guidance. It never reads obstacle positions.
//!
//! The controller keeps an internal unicycle state (heading, speed, yaw rate) with acceleration
//! and yaw-rate limits; each step it samples `(v, omega)` inside the dynamic window reachable in
//! one step, rolls each pair out for `predict_time` steps against the obstacle points
//! reconstructed from the range readings, rejects rollouts that come closer than the agent's
//! radius plus a margin, and keeps the cheapest by the PythonRobotics score
//! `to_goal_cost_gain * heading error + speed_cost_gain * speed deficit + obstacle_cost_gain /
//! clearance`. Our agent is holonomic, so the chosen internal heading and speed are sent as the
//! action directly.
//!
//! ## Mapping of PythonRobotics' values to our agent
//!
//! PythonRobotics' robot has radius 1 m and top speed 1 m/s, and decides every 0.1 s. Ours moves
//! one radius (`step_length`) per step at full speed, so one of our steps is one PythonRobotics
//! second: speeds are fractions of `step_length` per step, accelerations fractions of it per
//! step, angles per step, lengths in agent radii. Hence `max_yaw_rate` 40 deg/step,
//! `max_accel` 0.2 top speed/step, `max_delta_yaw_rate` 40 deg/step, `predict_time` 3 steps
//! with 10 sub-steps each (their `dt` 0.1 s), gains 0.15 / 1.0 / 1.0, clearance cost
//! `radius / distance`. Their 0.01 m/s and 0.1 deg/s sampling resolutions are replaced by fixed
//! sample counts over the window, a cost bounded per step.
//!
//! ## Adaptations (documented departures)
//!
//! - The trajectory's initial state is not collision-checked and the collision threshold never
//!   exceeds the current clearance, so an agent pushed close to an obstacle by noise or by a
//!   moving disc can still move away instead of freezing.
//! - The desired speed falls linearly to zero inside `slow_distance` of the goal (PythonRobotics
//!   stops at the goal by a separate check), so the speed cost does not make it orbit the goal.
//! - If every sample collides the agent stops and rotates in place (PythonRobotics' stuck rule).
//! - The clearance cost measures the gap beyond the agent's disc and the safety margin,
//!   `radius / (distance - radius (1 + safety_margin))`, the clearance every other agent keeps,
//!   instead of PythonRobotics' centre distance (`margin_in_cost`; on 200 training worlds
//!   collision-free 32.0% -> 45.5% with gain 0.3 and margin 0.5, success 100%, median error
//!   6.0% -> 8.9%; sweep in BENCHMARKS.md).
//! - Hit points beyond the reach of every rollout (top speed x `predict_time` + clearance + one
//!   diameter) are dropped before scoring: they cannot collide, and their clearance term is
//!   nearly equal for every sample.

use std::f32::consts::PI;

use glam::Vec2;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::episode::{Action, Controller, Percept, Privileged};
use crate::spec::NavSpec;
use crate::world::World;

/// The DWA tunables, in units of our agent (see the module doc for the mapping).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DwaParams {
    /// Slowest speed as a fraction of the top speed; negative = reversing (PythonRobotics: -0.5).
    pub min_speed: f32,
    /// Largest yaw rate, radians per step (PythonRobotics: 40 deg/s).
    pub max_yaw_rate: f32,
    /// Largest change of speed per step, as a fraction of the top speed (PythonRobotics: 0.2).
    pub max_accel: f32,
    /// Largest change of yaw rate per step, radians per step (PythonRobotics: 40 deg/s^2).
    pub max_delta_yaw_rate: f32,
    /// Number of speed samples across the window (at least 2).
    pub speed_samples: usize,
    /// Number of yaw-rate samples across the window (at least 2).
    pub yaw_rate_samples: usize,
    /// Rollout horizon in steps (PythonRobotics: 3 s).
    pub predict_time: f32,
    /// Integration sub-steps per step (PythonRobotics: dt = 0.1 s, so 10).
    pub sub_steps: usize,
    /// Weight of the heading error toward the guidance target (PythonRobotics: 0.15).
    pub to_goal_cost_gain: f32,
    /// Weight of the speed deficit, as a fraction of top speed (PythonRobotics: 1.0).
    pub speed_cost_gain: f32,
    /// Weight of the clearance cost (PythonRobotics: 1.0; 0.3 chosen by the training-world
    /// sweep in BENCHMARKS.md, with `margin_in_cost`).
    pub obstacle_cost_gain: f32,
    /// Extra clearance beyond the agent's radius, as a fraction of the radius (0.5 chosen by
    /// the same sweep).
    pub safety_margin: f32,
    /// Whether the clearance cost measures the gap beyond the agent's disc *and* the safety
    /// margin (`radius / (distance - radius (1 + safety_margin))`), as the other agents' margins
    /// do, instead of PythonRobotics' distance from the centre (`radius / distance`).
    pub margin_in_cost: bool,
    /// Distance of the guidance target along the guidance direction, in sensor ranges.
    pub lookahead: f32,
    /// Distance to the goal, in agent radii, inside which the desired speed falls to zero.
    pub slow_distance: f32,
    /// Below this speed and commanded speed (fraction of top speed) the agent counts as stuck
    /// and rotates (PythonRobotics: 0.001).
    pub stuck_threshold: f32,
}

impl Default for DwaParams {
    fn default() -> Self {
        Self {
            min_speed: -0.5,
            max_yaw_rate: 40f32.to_radians(),
            max_accel: 0.2,
            max_delta_yaw_rate: 40f32.to_radians(),
            speed_samples: 7,
            yaw_rate_samples: 21,
            predict_time: 3.0,
            sub_steps: 10,
            to_goal_cost_gain: 0.15,
            speed_cost_gain: 1.0,
            obstacle_cost_gain: 0.3,
            safety_margin: 0.5,
            margin_in_cost: true,
            lookahead: 1.0,
            slow_distance: 4.0,
            stuck_threshold: 0.001,
        }
    }
}

/// An invalid DWA parameter: one variant per field.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum DwaParamsError {
    /// `min_speed` must be in [-1, 1).
    #[error("dwa.min_speed must be in [-1, 1), got {0}")]
    MinSpeed(f32),
    /// `max_yaw_rate` must be in (0, pi].
    #[error("dwa.max_yaw_rate must be in (0, pi], got {0}")]
    MaxYawRate(f32),
    /// `max_accel` must be in (0, 2].
    #[error("dwa.max_accel must be in (0, 2], got {0}")]
    MaxAccel(f32),
    /// `max_delta_yaw_rate` must be in (0, 2 pi].
    #[error("dwa.max_delta_yaw_rate must be in (0, 2 pi], got {0}")]
    MaxDeltaYawRate(f32),
    /// `speed_samples` must be in 2..=100.
    #[error("dwa.speed_samples must be in 2..=100, got {0}")]
    SpeedSamples(usize),
    /// `yaw_rate_samples` must be in 2..=200.
    #[error("dwa.yaw_rate_samples must be in 2..=200, got {0}")]
    YawRateSamples(usize),
    /// `predict_time` must be in (0, 50].
    #[error("dwa.predict_time must be in (0, 50], got {0}")]
    PredictTime(f32),
    /// `sub_steps` must be in 1..=100.
    #[error("dwa.sub_steps must be in 1..=100, got {0}")]
    SubSteps(usize),
    /// `to_goal_cost_gain` must be finite and >= 0.
    #[error("dwa.to_goal_cost_gain must be finite and >= 0, got {0}")]
    ToGoalCostGain(f32),
    /// `speed_cost_gain` must be finite and >= 0.
    #[error("dwa.speed_cost_gain must be finite and >= 0, got {0}")]
    SpeedCostGain(f32),
    /// `obstacle_cost_gain` must be finite and >= 0.
    #[error("dwa.obstacle_cost_gain must be finite and >= 0, got {0}")]
    ObstacleCostGain(f32),
    /// `safety_margin` must be in [0, 10].
    #[error("dwa.safety_margin must be in [0, 10], got {0}")]
    SafetyMargin(f32),
    /// `lookahead` must be in (0, 100].
    #[error("dwa.lookahead must be in (0, 100], got {0}")]
    Lookahead(f32),
    /// `slow_distance` must be in [0, 100].
    #[error("dwa.slow_distance must be in [0, 100], got {0}")]
    SlowDistance(f32),
    /// `stuck_threshold` must be in [0, 1).
    #[error("dwa.stuck_threshold must be in [0, 1), got {0}")]
    StuckThreshold(f32),
}

fn in_range(x: f32, low: f32, high: f32) -> bool {
    x >= low && x <= high
}

impl DwaParams {
    /// Checks every field; the first invalid one is reported.
    pub fn check(&self) -> Result<(), DwaParamsError> {
        use DwaParamsError as E;
        let p = self;
        if !(in_range(p.min_speed, -1.0, 1.0) && p.min_speed < 1.0) {
            return Err(E::MinSpeed(p.min_speed));
        }
        if !(p.max_yaw_rate > 0.0 && p.max_yaw_rate <= PI) {
            return Err(E::MaxYawRate(p.max_yaw_rate));
        }
        if !(p.max_accel > 0.0 && p.max_accel <= 2.0) {
            return Err(E::MaxAccel(p.max_accel));
        }
        if !(p.max_delta_yaw_rate > 0.0 && p.max_delta_yaw_rate <= 2.0 * PI) {
            return Err(E::MaxDeltaYawRate(p.max_delta_yaw_rate));
        }
        if !(2..=100).contains(&p.speed_samples) {
            return Err(E::SpeedSamples(p.speed_samples));
        }
        if !(2..=200).contains(&p.yaw_rate_samples) {
            return Err(E::YawRateSamples(p.yaw_rate_samples));
        }
        if !(p.predict_time > 0.0 && p.predict_time <= 50.0) {
            return Err(E::PredictTime(p.predict_time));
        }
        if !(1..=100).contains(&p.sub_steps) {
            return Err(E::SubSteps(p.sub_steps));
        }
        if !(p.to_goal_cost_gain.is_finite() && p.to_goal_cost_gain >= 0.0) {
            return Err(E::ToGoalCostGain(p.to_goal_cost_gain));
        }
        if !(p.speed_cost_gain.is_finite() && p.speed_cost_gain >= 0.0) {
            return Err(E::SpeedCostGain(p.speed_cost_gain));
        }
        if !(p.obstacle_cost_gain.is_finite() && p.obstacle_cost_gain >= 0.0) {
            return Err(E::ObstacleCostGain(p.obstacle_cost_gain));
        }
        if !in_range(p.safety_margin, 0.0, 10.0) {
            return Err(E::SafetyMargin(p.safety_margin));
        }
        if !(p.lookahead > 0.0 && p.lookahead <= 100.0) {
            return Err(E::Lookahead(p.lookahead));
        }
        if !in_range(p.slow_distance, 0.0, 100.0) {
            return Err(E::SlowDistance(p.slow_distance));
        }
        if !(p.stuck_threshold >= 0.0 && p.stuck_threshold < 1.0) {
            return Err(E::StuckThreshold(p.stuck_threshold));
        }
        Ok(())
    }
}

/// Unit vectors of the sensor rays, ray `i` at `2 pi i / n` counter-clockwise from East.
pub(crate) fn ray_directions(rays: usize) -> Vec<Vec2> {
    (0..rays)
        .map(|i| Vec2::from_angle(2.0 * PI * i as f32 / rays.max(1) as f32))
        .collect()
}

/// The direction to follow: the static-map guidance, or straight at the goal when there is none
/// (no static path, or already at the goal's corner).
pub(crate) fn guidance_direction(percept: &Percept<'_>) -> Vec2 {
    let g = percept.guidance;
    if g.is_finite() && g.length_squared() > 0.25 {
        g.normalize()
    } else {
        (percept.goal - percept.position).normalize_or_zero()
    }
}

/// The length left to the goal: the static path length, or the straight line without one.
pub(crate) fn distance_to_goal(percept: &Percept<'_>) -> f32 {
    if percept.static_distance.is_finite() {
        percept.static_distance
    } else {
        percept.position.distance(percept.goal)
    }
}

/// The point the local planner steers at: along the guidance direction at
/// `min(static distance, lookahead)`.
pub(crate) fn guidance_target(percept: &Percept<'_>, lookahead: f32) -> Vec2 {
    percept.position + guidance_direction(percept) * distance_to_goal(percept).min(lookahead)
}

/// Fills `points` with the world-frame ray hits closer than the maximum range.
pub(crate) fn hit_points(
    percept: &Percept<'_>,
    directions: &[Vec2],
    max_range: f32,
    points: &mut Vec<Vec2>,
) {
    points.clear();
    for (&r, &d) in percept.ranges.iter().zip(directions) {
        if r.is_finite() && r < 0.999 {
            points.push(percept.position + d * (r.max(0.0) * max_range));
        }
    }
}

/// Width of the point lanes: eight f32 fill one AVX register, two SSE ones.
const LANES: usize = 8;

/// Far enough that a padding point is never the nearest (squared distance 1e36 < f32::MAX)
/// when at least one real point exists; lanes are not used without one.
const PADDING: f32 = 1e18;

/// The hit points as x and y lanes padded with far points, so that the distance scan of a
/// rollout's sub-step compiles to packed arithmetic. The rollout's result is unchanged: the
/// minimum over points is exact whatever the order.
#[derive(Debug, Clone, Default)]
struct Lanes {
    xs: Vec<[f32; LANES]>,
    ys: Vec<[f32; LANES]>,
}

impl Lanes {
    fn fill(&mut self, points: &[Vec2]) {
        self.xs.clear();
        self.ys.clear();
        for chunk in points.chunks(LANES) {
            let mut x = [PADDING; LANES];
            let mut y = [PADDING; LANES];
            for (k, q) in chunk.iter().enumerate() {
                x[k] = q.x;
                y[k] = q.y;
            }
            self.xs.push(x);
            self.ys.push(y);
        }
    }

    fn is_empty(&self) -> bool {
        self.xs.is_empty()
    }

    /// The smallest squared distance from `p` to a point (as `Vec2::distance_squared`).
    fn nearest_squared(&self, p: Vec2) -> f32 {
        let mut best = [f32::INFINITY; LANES];
        for (x, y) in self.xs.iter().zip(&self.ys) {
            for k in 0..LANES {
                let dx = p.x - x[k];
                let dy = p.y - y[k];
                let d = dx * dx + dy * dy;
                best[k] = if d < best[k] { d } else { best[k] };
            }
        }
        // Halved pairwise: the lanes hold no NaN, so the minimum is the same in any order.
        let min = |a: f32, b: f32| if b < a { b } else { a };
        let quarter: [f32; 4] = std::array::from_fn(|k| min(best[k], best[k + 4]));
        min(min(quarter[0], quarter[2]), min(quarter[1], quarter[3]))
    }
}

/// A sample `(v, omega)` of the window, with what its cost needs before the clearance scan.
#[derive(Debug, Clone, Copy)]
struct Candidate {
    /// Position in PythonRobotics' sample order (speeds outer, yaw rates inner): the first
    /// sample of the lowest cost wins, as there.
    index: usize,
    speed: f32,
    omega: f32,
    /// The internal heading at the rollout's end.
    yaw: f32,
    /// The rollout's end point.
    end: Vec2,
    /// `speed_cost_gain * speed deficit`.
    speed_cost: f32,
    /// A lower bound of the cost without its clearance term, without trigonometry.
    bound: f32,
}

/// More than the rounding of the heading error (`atan2`, the difference, `wrap_angle`: a few
/// ulps of angles below 4 pi) and of [`angle_floor`]'s own arithmetic, by orders of magnitude.
const ANGLE_SLACK: f32 = 1e-3;

/// A lower bound of the angle between the nonzero `u` and the unit vector `h` without
/// trigonometry, below `wrap_angle(atan2(u) - yaw).abs()` for `h` = `yaw`'s direction: for an
/// angle `phi` in [0, pi/2] with `t = tan phi`, `t / (1 + t) <= phi` (equal at 0, and the
/// derivative of the difference is `1 - 1 / (cos + sin)^2 >= 0`); beyond pi/2 the same of
/// the excess. [`ANGLE_SLACK`] covers the rounding of both sides.
fn angle_floor(u: Vec2, h: Vec2) -> f32 {
    let c = u.dot(h);
    let s = u.perp_dot(h).abs();
    let phi = if c >= 0.0 {
        s / (s + c)
    } else {
        std::f32::consts::FRAC_PI_2 + -c / (s - c)
    };
    if phi - ANGLE_SLACK > 0.0 {
        phi - ANGLE_SLACK
    } else {
        0.0
    }
}

/// The monotone map of `f32::total_cmp`'s order onto `u32`'s.
fn ordered_bits(x: f32) -> u32 {
    let b = x.to_bits();
    if b >> 31 == 1 { !b } else { b | 0x8000_0000 }
}

fn wrap_angle(a: f32) -> f32 {
    let s = a.sin();
    let c = a.cos();
    s.atan2(c)
}

/// The Dynamic Window Approach controller (`dwa`), non-privileged.
#[derive(Debug, Clone)]
pub struct Dwa {
    params: DwaParams,
    radius: f32,
    max_speed: f32,
    max_range: f32,
    directions: Vec<Vec2>,
    points: Vec<Vec2>,
    /// The kept points as coordinate lanes, padded to a multiple of [`LANES`] (see
    /// [`Lanes`]).
    lanes: Lanes,
    /// Per yaw-rate sample, the heading after each sub-step (shared by every speed sample).
    headings: Vec<Vec2>,
    /// Per sample, the position after each sub-step.
    rollouts: Vec<Vec2>,
    /// The samples of the last decision (the buffers are kept for their allocations).
    candidates: Vec<Candidate>,
    /// The samples' scan order: their bounds' bits (ordered as the floats), then the index.
    order: Vec<u64>,
    /// Per yaw-rate sample, the internal heading at the rollouts' end and its direction.
    end_yaws: Vec<(f32, Vec2)>,
    yaw: f32,
    speed: f32,
    yaw_rate: f32,
}

impl Dwa {
    /// A DWA controller scaled to the agent and sensors of `spec`.
    pub fn new(spec: &NavSpec, params: DwaParams) -> Result<Self, DwaParamsError> {
        params.check()?;
        Ok(Self {
            params,
            radius: spec.agent.radius,
            max_speed: spec.agent.step_length,
            max_range: spec.sensors.max_range,
            directions: ray_directions(spec.sensors.rays),
            points: Vec::with_capacity(spec.sensors.rays),
            lanes: Lanes::default(),
            headings: Vec::new(),
            rollouts: Vec::new(),
            candidates: Vec::new(),
            order: Vec::new(),
            end_yaws: Vec::new(),
            yaw: 0.0,
            speed: 0.0,
            yaw_rate: 0.0,
        })
    }

    /// The parameters in use (written into result files).
    pub fn params(&self) -> &DwaParams {
        &self.params
    }

    /// Sub-steps of a rollout.
    fn rollout_steps(&self) -> usize {
        let p = &self.params;
        (p.predict_time * p.sub_steps as f32).ceil().max(1.0) as usize
    }

    /// The cost of a sample whose rollout came no closer to a point than `sqrt(min_sq)`
    /// (`f32::INFINITY`: no point to come close to). Rounding is monotone, so a larger `min_sq`
    /// never gives a larger cost: with a partial minimum this is a lower bound of the cost.
    fn cost(&self, base: f32, min_sq: f32) -> f32 {
        let p = &self.params;
        let clearance = if !min_sq.is_finite() {
            0.0
        } else if p.margin_in_cost {
            // The gap beyond the margin disc; floored so a sample already inside it is
            // expensive, not infinite, and the least deep one still wins.
            let gap = min_sq.sqrt() - self.radius * (1.0 + p.safety_margin);
            self.radius / gap.max(0.05 * self.radius)
        } else {
            self.radius / min_sq.sqrt().max(1e-6)
        };
        base + p.obstacle_cost_gain * clearance
    }

    /// The smallest squared distance of the rollout `path` of sample `index` from a point
    /// (`f32::INFINITY` without one), or `None` if it collides or cannot beat `best` (cost,
    /// index) with a cost of at least `bound` before its clearance term. The sub-steps are
    /// scanned from the last: the minimum and the collision do not depend on the order, and
    /// the end of a rollout is where it usually meets what lies ahead.
    fn scan(
        &self,
        bound: f32,
        index: usize,
        path: &[Vec2],
        collision_sq: f32,
        best: Option<(f32, usize)>,
    ) -> Option<f32> {
        if self.lanes.is_empty() {
            return Some(f32::INFINITY);
        }
        let mut min_sq = f32::INFINITY;
        for &pos in path.iter().rev() {
            // The nearest point of this sub-step decides both the collision and the
            // clearance: the same answer as checking point by point, in SIMD lanes.
            let d = self.lanes.nearest_squared(pos);
            if d < collision_sq {
                return None;
            }
            if d < min_sq {
                min_sq = d;
                if best.is_some_and(|b| !beats((self.cost(bound, min_sq), index), b)) {
                    return None;
                }
            }
        }
        Some(min_sq)
    }

    /// `to_goal_cost_gain * heading error + speed_cost_gain * speed deficit`: the cost of
    /// `candidate` without its clearance term, hence a lower bound of it.
    fn base(&self, candidate: &Candidate, target: Vec2) -> f32 {
        let to_target = target - candidate.end;
        let heading_error = if to_target.length_squared() > 1e-12 {
            wrap_angle(to_target.y.atan2(to_target.x) - candidate.yaw).abs()
        } else {
            0.0
        };
        self.params.to_goal_cost_gain * heading_error + candidate.speed_cost
    }
}

/// Whether (cost, index) `a` comes before `b`: the lower cost, then the earlier sample.
fn beats(a: (f32, usize), b: (f32, usize)) -> bool {
    a.0 < b.0 || (a.0 == b.0 && a.1 < b.1)
}

impl Controller for Dwa {
    fn name(&self) -> &str {
        "dwa"
    }

    fn reset(&mut self, world: &World, _seed: u64) {
        let d = world.goal - world.start;
        self.yaw = if d.length_squared() > 0.0 {
            d.y.atan2(d.x)
        } else {
            0.0
        };
        self.speed = 0.0;
        self.yaw_rate = 0.0;
    }

    fn act(&mut self, percept: &Percept<'_>, _privileged: Option<&Privileged<'_>>) -> Action {
        let p = self.params.clone();
        let mut points = std::mem::take(&mut self.points);
        hit_points(percept, &self.directions, self.max_range, &mut points);
        self.points = points;

        let start = percept.position;
        let target = guidance_target(percept, p.lookahead * self.max_range);
        let remaining = distance_to_goal(percept);
        let slow = p.slow_distance * self.radius;
        let desired_speed = if slow > 0.0 {
            self.max_speed * (remaining / slow).min(1.0)
        } else {
            self.max_speed
        };
        let current_clearance = self
            .points
            .iter()
            .map(|q| start.distance(*q))
            .fold(f32::INFINITY, f32::min);
        let collision_distance =
            (self.radius * (1.0 + p.safety_margin)).min(current_clearance * 0.999);

        // The dynamic window: what the limits let us reach in one step.
        let v_min = (self.speed - p.max_accel * self.max_speed).max(p.min_speed * self.max_speed);
        let v_max = (self.speed + p.max_accel * self.max_speed).min(self.max_speed);
        let w_min = (self.yaw_rate - p.max_delta_yaw_rate).max(-p.max_yaw_rate);
        let w_max = (self.yaw_rate + p.max_delta_yaw_rate).min(p.max_yaw_rate);

        // Points beyond the reach of every rollout cannot collide, and their clearance term is
        // almost the same for every sample: drop them (most of the sensor range) to bound the cost.
        let reach = v_min.abs().max(v_max.abs()) * p.predict_time
            + collision_distance.max(0.0)
            + 2.0 * self.radius;
        let reach_sq = reach * reach;
        self.points
            .retain(|q| q.distance_squared(start) <= reach_sq);
        self.lanes.fill(&self.points);

        // Every sample's rollout, and its cost without the clearance term. A yaw-rate
        // sample's headings are the same for every speed: rotated once, by a fixed complex
        // factor per sub-step rather than trigonometry.
        let dt = 1.0 / p.sub_steps as f32;
        let n = self.rollout_steps();
        let start_heading = Vec2::from_angle(self.yaw);
        let mut headings = std::mem::take(&mut self.headings);
        headings.clear();
        let omegas = (0..p.yaw_rate_samples)
            .map(|j| w_min + (w_max - w_min) * j as f32 / (p.yaw_rate_samples - 1) as f32);
        for omega in omegas.clone() {
            let turn = Vec2::from_angle(omega * dt);
            let mut heading = start_heading;
            headings.extend((0..n).map(|_| {
                heading = turn.rotate(heading);
                heading
            }));
        }
        // The heading at each yaw-rate sample's end, for the bound of its heading error.
        let mut end_yaws = std::mem::take(&mut self.end_yaws);
        end_yaws.clear();
        end_yaws.extend(omegas.clone().map(|omega| {
            let yaw = self.yaw + omega * dt * n as f32;
            (yaw, Vec2::from_angle(yaw))
        }));
        let mut rollouts = std::mem::take(&mut self.rollouts);
        let mut candidates = std::mem::take(&mut self.candidates);
        let mut order = std::mem::take(&mut self.order);
        rollouts.clear();
        candidates.clear();
        order.clear();
        for i in 0..p.speed_samples {
            let v = v_min + (v_max - v_min) * i as f32 / (p.speed_samples - 1) as f32;
            let speed_deficit = (desired_speed - v).abs() / self.max_speed;
            let speed_cost = p.speed_cost_gain * speed_deficit;
            for (j, omega) in omegas.clone().enumerate() {
                let mut pos = start;
                rollouts.extend(headings[j * n..(j + 1) * n].iter().map(|&heading| {
                    pos += heading * (v * dt);
                    pos
                }));
                let (yaw, direction) = end_yaws[j];
                let to_target = target - pos;
                let heading_floor = if to_target.length_squared() > 1e-12 {
                    angle_floor(to_target, direction)
                } else {
                    0.0
                };
                // Below the base: the gain is >= 0 and rounding is monotone.
                let bound = p.to_goal_cost_gain * heading_floor + speed_cost;
                let index = candidates.len();
                order.push((u64::from(ordered_bits(bound)) << 32) | index as u64);
                candidates.push(Candidate {
                    index,
                    speed: v,
                    omega,
                    yaw,
                    end: pos,
                    speed_cost,
                    bound,
                });
            }
        }
        // Branch and bound: the cheapest bounds first, and a sample whose bound, refined by its
        // clearance so far, cannot beat the best is dropped (its cost could only be higher, or
        // equal and later); the heading error's trigonometry only for the samples that pass
        // the whole scan. The choice is the full window's: the first sample of the lowest cost.
        order.sort_unstable();
        let collision_sq = collision_distance * collision_distance;
        let mut best: Option<(f32, usize)> = None;
        let mut chosen = None;
        for &key in &order {
            let candidate = &candidates[key as u32 as usize];
            if best.is_some_and(|b| !beats((candidate.bound, candidate.index), b)) {
                if best.is_some_and(|(c, _)| candidate.bound > c) {
                    break;
                }
                continue;
            }
            let path = &rollouts[candidate.index * n..(candidate.index + 1) * n];
            let Some(min_sq) =
                self.scan(candidate.bound, candidate.index, path, collision_sq, best)
            else {
                continue;
            };
            let cost = self.cost(self.base(candidate, target), min_sq);
            if best.is_none_or(|b| beats((cost, candidate.index), b)) {
                best = Some((cost, candidate.index));
                chosen = Some((cost, candidate.speed, candidate.omega));
            }
        }
        self.order = order;
        self.end_yaws = end_yaws;
        self.headings = headings;
        self.rollouts = rollouts;
        self.candidates = candidates;
        let best = chosen;
        let (v, mut w) = match best {
            Some((_, v, w)) => (v, w),
            None => (0.0, -p.max_delta_yaw_rate),
        };
        let stuck = p.stuck_threshold * self.max_speed;
        if best.is_some() && v.abs() < stuck && self.speed.abs() < stuck && remaining > slow {
            w = -p.max_delta_yaw_rate;
        }
        self.speed = v;
        self.yaw_rate = w;
        self.yaw = wrap_angle(self.yaw + w);
        let heading = if v < 0.0 {
            wrap_angle(self.yaw + PI)
        } else {
            self.yaw
        };
        Action {
            heading,
            speed: (v.abs() / self.max_speed).clamp(0.0, 1.0),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn percept<'a>(ranges: &'a [f32], guidance: Vec2) -> Percept<'a> {
        Percept {
            step: 0,
            ranges,
            position: Vec2::ZERO,
            goal: Vec2::new(10.0, 0.0),
            guidance,
            static_distance: 10.0,
        }
    }

    /// The window as it was scored before the branch and bound: every sample rolled out and
    /// scanned in full, sub-steps in order, the first of the lowest cost kept.
    fn full_window_act(dwa: &mut Dwa, percept: &Percept<'_>) -> Action {
        let p = dwa.params.clone();
        let mut points = Vec::new();
        hit_points(percept, &dwa.directions, dwa.max_range, &mut points);
        let start = percept.position;
        let target = guidance_target(percept, p.lookahead * dwa.max_range);
        let remaining = distance_to_goal(percept);
        let slow = p.slow_distance * dwa.radius;
        let desired_speed = if slow > 0.0 {
            dwa.max_speed * (remaining / slow).min(1.0)
        } else {
            dwa.max_speed
        };
        let current_clearance = points
            .iter()
            .map(|q| start.distance(*q))
            .fold(f32::INFINITY, f32::min);
        let collision_distance =
            (dwa.radius * (1.0 + p.safety_margin)).min(current_clearance * 0.999);
        let v_min = (dwa.speed - p.max_accel * dwa.max_speed).max(p.min_speed * dwa.max_speed);
        let v_max = (dwa.speed + p.max_accel * dwa.max_speed).min(dwa.max_speed);
        let w_min = (dwa.yaw_rate - p.max_delta_yaw_rate).max(-p.max_yaw_rate);
        let w_max = (dwa.yaw_rate + p.max_delta_yaw_rate).min(p.max_yaw_rate);
        let reach = v_min.abs().max(v_max.abs()) * p.predict_time
            + collision_distance.max(0.0)
            + 2.0 * dwa.radius;
        points.retain(|q| q.distance_squared(start) <= reach * reach);
        let dt = 1.0 / p.sub_steps as f32;
        let n = (p.predict_time * p.sub_steps as f32).ceil().max(1.0) as usize;
        let mut best: Option<(f32, f32, f32)> = None;
        for i in 0..p.speed_samples {
            let v = v_min + (v_max - v_min) * i as f32 / (p.speed_samples - 1) as f32;
            'sample: for j in 0..p.yaw_rate_samples {
                let omega = w_min + (w_max - w_min) * j as f32 / (p.yaw_rate_samples - 1) as f32;
                let turn = Vec2::from_angle(omega * dt);
                let mut heading = Vec2::from_angle(dwa.yaw);
                let mut pos = start;
                let mut min_sq = f32::INFINITY;
                for _ in 0..n {
                    heading = turn.rotate(heading);
                    pos += heading * (v * dt);
                    for q in &points {
                        let d = pos.distance_squared(*q);
                        if d < collision_distance * collision_distance {
                            continue 'sample;
                        }
                        min_sq = min_sq.min(d);
                    }
                }
                let yaw = dwa.yaw + omega * dt * n as f32;
                let to_target = target - pos;
                let heading_error = if to_target.length_squared() > 1e-12 {
                    wrap_angle(to_target.y.atan2(to_target.x) - yaw).abs()
                } else {
                    0.0
                };
                let speed_deficit = (desired_speed - v).abs() / dwa.max_speed;
                let clearance = if !min_sq.is_finite() {
                    0.0
                } else {
                    let gap = min_sq.sqrt() - dwa.radius * (1.0 + p.safety_margin);
                    dwa.radius / gap.max(0.05 * dwa.radius)
                };
                let cost = p.to_goal_cost_gain * heading_error
                    + p.speed_cost_gain * speed_deficit
                    + p.obstacle_cost_gain * clearance;
                if best.is_none_or(|(c, _, _)| cost < c) {
                    best = Some((cost, v, omega));
                }
            }
        }
        let (v, mut w) = best.map_or((0.0, -p.max_delta_yaw_rate), |(_, v, w)| (v, w));
        let stuck = p.stuck_threshold * dwa.max_speed;
        if best.is_some() && v.abs() < stuck && dwa.speed.abs() < stuck && remaining > slow {
            w = -p.max_delta_yaw_rate;
        }
        dwa.speed = v;
        dwa.yaw_rate = w;
        dwa.yaw = wrap_angle(dwa.yaw + w);
        let heading = if v < 0.0 {
            wrap_angle(dwa.yaw + PI)
        } else {
            dwa.yaw
        };
        Action {
            heading,
            speed: (v.abs() / dwa.max_speed).clamp(0.0, 1.0),
        }
    }

    #[test]
    fn the_bounded_window_chooses_what_the_full_window_chooses() {
        use rand::{Rng, SeedableRng};
        let spec = NavSpec::default();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(12);
        let (mut moved, mut stood) = (0, 0);
        for case in 0..400 {
            let mut dwa = Dwa::new(&spec, DwaParams::default()).unwrap();
            dwa.yaw = rng.random_range(-PI..PI);
            dwa.speed = rng.random_range(-0.5..1.0) * dwa.max_speed;
            dwa.yaw_rate = rng.random_range(-0.7..0.7);
            // Open space, a few walls and discs, or crowded (every sample collides).
            let near = [0.0, 0.3, 0.9][case % 3];
            let ranges: Vec<f32> = (0..spec.sensors.rays)
                .map(|_| {
                    if rng.random_bool(near) {
                        rng.random_range(0.02..0.5)
                    } else {
                        1.0
                    }
                })
                .collect();
            let guidance = Vec2::from_angle(rng.random_range(-PI..PI));
            let mut p = percept(&ranges, guidance);
            p.static_distance = rng.random_range(0.1..10.0);
            let mut reference = dwa.clone();
            let ours = dwa.act(&p, None);
            let theirs = full_window_act(&mut reference, &p);
            assert_eq!(
                ours.heading.to_bits(),
                theirs.heading.to_bits(),
                "case {case}"
            );
            assert_eq!(ours.speed.to_bits(), theirs.speed.to_bits(), "case {case}");
            assert_eq!(
                (
                    dwa.speed.to_bits(),
                    dwa.yaw_rate.to_bits(),
                    dwa.yaw.to_bits()
                ),
                (
                    reference.speed.to_bits(),
                    reference.yaw_rate.to_bits(),
                    reference.yaw.to_bits()
                ),
                "case {case}"
            );
            if ours.speed > 0.0 {
                moved += 1;
            } else {
                stood += 1;
            }
        }
        // Both outcomes were exercised: a move chosen, and standing (every sample collides).
        assert!(moved > 100 && stood > 10, "moved {moved}, stood {stood}");
    }

    /// The bound is below the heading error as the window computes it, at every angle,
    /// length and heading (also unwrapped ones, and near alignment and opposition), and
    /// within a factor 0.6 of it.
    #[test]
    fn the_heading_floor_is_below_the_heading_error() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let offsets = [
            0.0,
            1e-7,
            -1e-7,
            1e-4,
            -1e-4,
            0.5,
            PI / 2.0,
            PI - 1e-6,
            PI,
            -PI,
        ];
        let mut tight = 0;
        for case in 0..200_000 {
            let yaw = rng.random_range(-9.0f32..9.0);
            let angle = if case % 2 == 0 {
                yaw + offsets[case / 2 % offsets.len()]
            } else {
                rng.random_range(-PI..PI)
            };
            let length = 10f32.powf(rng.random_range(-5.0..1.5));
            let u = Vec2::from_angle(angle) * length;
            let error = wrap_angle(u.y.atan2(u.x) - yaw).abs();
            let floor = angle_floor(u, Vec2::from_angle(yaw));
            assert!(floor <= error, "case {case}: {floor} > {error}");
            assert!(floor >= 0.6 * error - 2.0 * ANGLE_SLACK, "case {case}");
            tight += usize::from(error - floor < 2.0 * ANGLE_SLACK);
        }
        assert!(tight > 10_000, "{tight}");
    }

    #[test]
    fn invalid_parameters_are_named() {
        let spec = NavSpec::default();
        let bad = DwaParams {
            speed_samples: 1,
            ..DwaParams::default()
        };
        assert!(matches!(
            Dwa::new(&spec, bad),
            Err(DwaParamsError::SpeedSamples(1))
        ));
        let bad = DwaParams {
            max_accel: f32::NAN,
            ..DwaParams::default()
        };
        assert!(matches!(
            Dwa::new(&spec, bad),
            Err(DwaParamsError::MaxAccel(_))
        ));
        assert!(DwaParams::default().check().is_ok());
    }

    #[test]
    fn accelerates_along_guidance_in_open_space() {
        let spec = NavSpec::default();
        let mut dwa = Dwa::new(&spec, DwaParams::default()).unwrap();
        let ranges = vec![1.0; 32];
        let mut last = Action {
            heading: 0.0,
            speed: 0.0,
        };
        for _ in 0..8 {
            last = dwa.act(&percept(&ranges, Vec2::X), None);
        }
        // Starts at yaw 0 (reset not called), so it should drive East and speed up to the top.
        assert!(last.speed > 0.99, "speed {}", last.speed);
        assert!(
            wrap_angle(last.heading).abs() < 0.2,
            "heading {}",
            last.heading
        );
    }

    #[test]
    fn does_not_drive_into_a_close_obstacle_ahead() {
        let spec = NavSpec::default();
        let mut dwa = Dwa::new(&spec, DwaParams::default()).unwrap();
        dwa.speed = spec.agent.step_length;
        // A wall 0.3 m East: rays within +-30 deg of East report it.
        let mut ranges = vec![1.0; 32];
        for i in [30, 31, 0, 1, 2] {
            ranges[i] = 0.3 / spec.sensors.max_range;
        }
        let a = dwa.act(&percept(&ranges, Vec2::X), None);
        let step = Vec2::from_angle(a.heading) * a.speed * spec.agent.step_length;
        assert!(
            step.x < 0.3 - spec.agent.radius,
            "moved {step:?} toward the wall"
        );
    }
}
