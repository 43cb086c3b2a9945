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
        Self {
            radius: 0.15,
            step_length: 0.15,
            heading_noise: 0.1,
            step_noise: 0.1,
        }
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
        Self {
            rays: 32,
            max_range: 2.0,
        }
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
        Self {
            goal_radius: 0.2,
            cap_factor: 4.0,
            cap_extra: 200,
        }
    }
}

/// A spec value outside its accepted range, or a config file that does not parse.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SpecError {
    /// One field is outside its accepted range; `field` is the TOML path (`world.sides_min`).
    #[error("invalid value {value} for `{field}`: accepted {accepted}")]
    Field {
        /// The TOML path of the field.
        field: &'static str,
        /// The rejected value, printed.
        value: String,
        /// The accepted range, in words or Rust range notation.
        accepted: &'static str,
    },
    /// The TOML text does not parse or names an unknown field (the message names it).
    #[error("invalid navigation spec TOML: {0}")]
    Toml(String),
}

fn field_error(
    field: &'static str,
    value: impl std::fmt::Display,
    accepted: &'static str,
) -> SpecError {
    SpecError::Field {
        field,
        value: value.to_string(),
        accepted,
    }
}

fn check(
    ok: bool,
    field: &'static str,
    value: impl std::fmt::Display,
    accepted: &'static str,
) -> Result<(), SpecError> {
    if ok {
        Ok(())
    } else {
        Err(field_error(field, value, accepted))
    }
}

/// The largest world scale (metres) a spec may ask for.
pub const MAX_SCALE: f32 = 1000.0;

fn positive(field: &'static str, value: f32) -> Result<(), SpecError> {
    check(
        value.is_finite() && value > 0.0,
        field,
        value,
        "finite and > 0",
    )
}

fn non_negative(field: &'static str, value: f32) -> Result<(), SpecError> {
    check(
        value.is_finite() && value >= 0.0,
        field,
        value,
        "finite and >= 0",
    )
}

impl NavSpec {
    /// Checks every field; the first bad one is reported with its TOML path and accepted range.
    ///
    /// ```
    /// let mut spec = templar_nav::spec::NavSpec::default();
    /// assert!(spec.validate().is_ok());
    /// spec.sensors.rays = 30;
    /// assert!(spec.validate().unwrap_err().to_string().contains("sensors.rays"));
    /// ```
    pub fn validate(&self) -> Result<(), SpecError> {
        let w = &self.world;
        check(
            (4..=12).contains(&w.sides_min),
            "world.sides_min",
            w.sides_min,
            "4..=12",
        )?;
        check(
            (4..=12).contains(&w.sides_max),
            "world.sides_max",
            w.sides_max,
            "4..=12",
        )?;
        check(
            w.sides_min <= w.sides_max,
            "world.sides_min",
            w.sides_min,
            "<= world.sides_max",
        )?;
        positive("world.scale_min", w.scale_min)?;
        positive("world.scale_max", w.scale_max)?;
        // 1 km: far above the paper's 2-10 m, low enough that float geometry stays exact
        // to well under a millimetre and the step caps stay affordable.
        check(
            w.scale_max <= MAX_SCALE,
            "world.scale_max",
            w.scale_max,
            "<= 1000 (metres)",
        )?;
        check(
            w.scale_min <= w.scale_max,
            "world.scale_min",
            w.scale_min,
            "<= world.scale_max",
        )?;
        check(
            w.obstacles_max <= 64,
            "world.obstacles_max",
            w.obstacles_max,
            "0..=64",
        )?;
        check(
            w.obstacles_min <= w.obstacles_max,
            "world.obstacles_min",
            w.obstacles_min,
            "<= world.obstacles_max",
        )?;
        positive("world.obstacle_radius_min", w.obstacle_radius_min)?;
        positive("world.obstacle_radius_max", w.obstacle_radius_max)?;
        check(
            w.obstacle_radius_min <= w.obstacle_radius_max,
            "world.obstacle_radius_min",
            w.obstacle_radius_min,
            "<= world.obstacle_radius_max",
        )?;
        check(
            w.obstacle_radius_max < w.scale_min / 2.0,
            "world.obstacle_radius_max",
            w.obstacle_radius_max,
            "< world.scale_min / 2",
        )?;
        check(
            w.obstacle_speed_ratio.is_finite()
                && w.obstacle_speed_ratio > 0.0
                && w.obstacle_speed_ratio <= 1.0,
            "world.obstacle_speed_ratio",
            w.obstacle_speed_ratio,
            "(0, 1]",
        )?;
        non_negative("world.obstacle_turn_sigma", w.obstacle_turn_sigma)?;
        non_negative("world.start_goal_min_distance", w.start_goal_min_distance)?;
        check(
            w.start_goal_min_distance < 2.0 * w.scale_max,
            "world.start_goal_min_distance",
            w.start_goal_min_distance,
            "< 2 * world.scale_max",
        )?;
        let a = &self.agent;
        positive("agent.radius", a.radius)?;
        check(
            a.radius < w.scale_min / 2.0,
            "agent.radius",
            a.radius,
            "< world.scale_min / 2",
        )?;
        positive("agent.step_length", a.step_length)?;
        non_negative("agent.heading_noise", a.heading_noise)?;
        non_negative("agent.step_noise", a.step_noise)?;
        let s = &self.sensors;
        check(
            s.rays > 0 && s.rays.is_multiple_of(8) && s.rays <= 4096,
            "sensors.rays",
            s.rays,
            "a positive multiple of 8, <= 4096",
        )?;
        positive("sensors.max_range", s.max_range)?;
        check(
            s.max_range <= 2.0 * MAX_SCALE,
            "sensors.max_range",
            s.max_range,
            "<= 2000 (metres)",
        )?;
        let e = &self.episode;
        positive("episode.goal_radius", e.goal_radius)?;
        check(
            e.cap_factor.is_finite() && (1.0..=1000.0).contains(&e.cap_factor),
            "episode.cap_factor",
            e.cap_factor,
            "1..=1000",
        )?;
        check(
            e.cap_extra <= 10_000_000,
            "episode.cap_extra",
            e.cap_extra,
            "0..=10000000",
        )?;
        Ok(())
    }

    /// Parses a TOML config (missing fields take the paper's defaults) and validates it.
    pub fn from_toml_str(text: &str) -> Result<NavSpec, SpecError> {
        let spec: NavSpec = toml::from_str(text).map_err(|e| SpecError::Toml(e.to_string()))?;
        spec.validate()?;
        Ok(spec)
    }
}

/// Dotted paths of the leaves where two serialised specs `a` and `b` differ (`agent.radius`),
/// sorted; `prefix` is the path of `a` and `b` themselves ("" at the top).
pub fn differing_fields(a: &serde_json::Value, b: &serde_json::Value, prefix: &str) -> Vec<String> {
    use serde_json::Value;
    match (a, b) {
        (Value::Object(x), Value::Object(y)) => {
            let mut keys: Vec<&String> = x.keys().chain(y.keys()).collect();
            keys.sort();
            keys.dedup();
            keys.into_iter()
                .flat_map(|k| {
                    let path = if prefix.is_empty() {
                        k.clone()
                    } else {
                        format!("{prefix}.{k}")
                    };
                    differing_fields(
                        x.get(k).unwrap_or(&Value::Null),
                        y.get(k).unwrap_or(&Value::Null),
                        &path,
                    )
                })
                .collect()
        }
        _ if a == b => Vec::new(),
        _ => vec![prefix.to_owned()],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn field_of(spec: &NavSpec) -> &'static str {
        match spec.validate() {
            Err(SpecError::Field { field, .. }) => field,
            other => panic!("expected a field error, got {other:?}"),
        }
    }

    #[test]
    fn defaults_are_valid() {
        assert_eq!(NavSpec::default().validate(), Ok(()));
    }

    #[test]
    fn each_bad_field_is_named() {
        let mut s = NavSpec::default();
        s.world.sides_min = 3;
        assert_eq!(field_of(&s), "world.sides_min");
        let mut s = NavSpec::default();
        s.world.sides_max = 13;
        assert_eq!(field_of(&s), "world.sides_max");
        let mut s = NavSpec::default();
        s.world.sides_min = 9;
        s.world.sides_max = 8;
        assert_eq!(field_of(&s), "world.sides_min");
        let mut s = NavSpec::default();
        s.world.scale_max = -1.0;
        assert_eq!(field_of(&s), "world.scale_max");
        let mut s = NavSpec::default();
        s.world.obstacle_speed_ratio = 1.5;
        assert_eq!(field_of(&s), "world.obstacle_speed_ratio");
        let mut s = NavSpec::default();
        s.world.obstacle_speed_ratio = 0.0;
        assert_eq!(field_of(&s), "world.obstacle_speed_ratio");
        let mut s = NavSpec::default();
        s.agent.heading_noise = -0.1;
        assert_eq!(field_of(&s), "agent.heading_noise");
        let mut s = NavSpec::default();
        s.agent.step_length = f32::NAN;
        assert_eq!(field_of(&s), "agent.step_length");
        let mut s = NavSpec::default();
        s.sensors.rays = 12;
        assert_eq!(field_of(&s), "sensors.rays");
        let mut s = NavSpec::default();
        s.sensors.rays = 0;
        assert_eq!(field_of(&s), "sensors.rays");
        let mut s = NavSpec::default();
        s.episode.goal_radius = 0.0;
        assert_eq!(field_of(&s), "episode.goal_radius");
    }

    #[test]
    fn message_names_field_and_range() {
        let mut s = NavSpec::default();
        s.world.obstacle_speed_ratio = 2.0;
        let msg = s.validate().unwrap_err().to_string();
        assert!(
            msg.contains("world.obstacle_speed_ratio") && msg.contains("(0, 1]"),
            "{msg}"
        );
    }

    #[test]
    fn toml_partial_and_unknown_fields() {
        let s = NavSpec::from_toml_str("[sensors]\nrays = 16\n").unwrap();
        assert_eq!(s.sensors.rays, 16);
        assert_eq!(s.world, WorldSpec::default());
        let err = NavSpec::from_toml_str("[world]\nsidez_min = 4\n").unwrap_err();
        assert!(
            matches!(&err, SpecError::Toml(m) if m.contains("sidez_min")),
            "{err}"
        );
        let err = NavSpec::from_toml_str("[sensors]\nrays = 20\n").unwrap_err();
        assert!(matches!(
            err,
            SpecError::Field {
                field: "sensors.rays",
                ..
            }
        ));
    }

    #[test]
    fn toml_round_trip() {
        let s = NavSpec::default();
        let text = toml::to_string(&s).unwrap();
        assert_eq!(NavSpec::from_toml_str(&text).unwrap(), s);
    }
}
