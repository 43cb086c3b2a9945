//! The parameters of the navigation domain, with the paper's values (section 5) as defaults.
//!
//! Every field is settable from a TOML file (`[world]`, `[agent]`, `[sensors]`, `[episode]`
//! tables) and is written into every result file, so a number can always be traced back to the
//! parameters that produced it. Lengths are in metres, one time step is one control step.

use serde::{Deserialize, Serialize};

/// Everything that defines the navigation domain.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
pub struct NavSpec {
    /// How worlds are generated.
    pub world: WorldSpec,
    /// The agent's body and its (hidden) stochastic dynamics.
    pub agent: AgentSpec,
    /// The ring of range sensors.
    pub sensors: SensorSpec,
    /// When an episode succeeds or gives up.
    pub episode: EpisodeSpec,
}

/// World generation: a random simple polygon with moving disc obstacles.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct WorldSpec {
    /// Fewest sides of the boundary polygon (paper: 4).
    pub sides_min: usize,
    /// Most sides of the boundary polygon (paper: 12).
    pub sides_max: usize,
    /// Smallest world scale: the radius of the circle the polygon's vertices are drawn in.
    pub scale_min: f32,
    /// Largest world scale.
    pub scale_max: f32,
    /// Fewest dynamic obstacles (paper: 10).
    pub obstacles_min: usize,
    /// Most dynamic obstacles (paper: 15).
    pub obstacles_max: usize,
    /// Smallest obstacle radius.
    pub obstacle_radius_min: f32,
    /// Largest obstacle radius.
    pub obstacle_radius_max: f32,
    /// Obstacle speed as a fraction of the agent's speed (paper: 0.6).
    pub obstacle_speed_ratio: f32,
    /// Standard deviation of an obstacle's heading change per step (radians): the random walk.
    pub obstacle_turn_sigma: f32,
    /// Least straight-line distance between start and goal.
    pub start_goal_min_distance: f32,
}

impl Default for WorldSpec {
    fn default() -> Self {
        Self {
            sides_min: 4,
            sides_max: 12,
            scale_min: 3.0,
            scale_max: 10.0,
            obstacles_min: 10,
            obstacles_max: 15,
            obstacle_radius_min: 0.15,
            obstacle_radius_max: 0.35,
            obstacle_speed_ratio: 0.6,
            obstacle_turn_sigma: 0.5,
            start_goal_min_distance: 3.0,
        }
    }
}

/// The agent: a disc with noisy motion that controllers never see.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AgentSpec {
    /// Radius of the agent's disc.
    pub radius: f32,
    /// Length of one full-speed step (the agent's speed, per step).
    pub step_length: f32,
    /// Standard deviation of the heading noise added to every commanded heading (radians).
    pub heading_noise: f32,
    /// Standard deviation of the multiplicative step-length noise (fraction of the step).
    pub step_noise: f32,
}

impl Default for AgentSpec {
    fn default() -> Self {
        Self { radius: 0.15, step_length: 0.15, heading_noise: 0.1, step_noise: 0.1 }
    }
}

/// The ring of world-aligned range sensors.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SensorSpec {
    /// Number of rays, evenly spaced, ray 0 pointing East, counter-clockwise (paper: 32).
    /// Must be a multiple of 8 so that the square's symmetries map rays onto rays.
    pub rays: usize,
    /// Maximum range R; readings are normalised by it into [0, 1].
    pub max_range: f32,
}

impl Default for SensorSpec {
    fn default() -> Self {
        Self { rays: 32, max_range: 2.0 }
    }
}

/// Episode termination.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EpisodeSpec {
    /// The goal is reached when the agent's centre is this close to it.
    pub goal_radius: f32,
    /// Step cap = `cap_factor * L* / step_length + cap_extra`: every episode ends.
    pub cap_factor: f32,
    /// Constant part of the step cap.
    pub cap_extra: usize,
}

impl Default for EpisodeSpec {
    fn default() -> Self {
        Self { goal_radius: 0.2, cap_factor: 4.0, cap_extra: 200 }
    }
}
