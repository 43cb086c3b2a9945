//! Every parameter of the grid domain, with its defaults, validated in one place.

use gng::GngParams;
use gng::landmarks::LandmarkParams;
use serde::{Deserialize, Deserializer, Serialize};
use templar::perception::ContextParams;
use templar::policy::ModelBasedParams;
use templar::train::{TrainingSpec, TrainingSpecError};
use thiserror::Error;

/// A field of the spec is out of range.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SpecError {
    /// `field` has `value`, outside `accepted`.
    #[error("{field} = {value}: expected {accepted}")]
    Field {
        /// The field's path.
        field: &'static str,
        /// Its value.
        value: String,
        /// What would be accepted.
        accepted: &'static str,
    },
    /// The GNG parameters are invalid.
    #[error("gng: {0}")]
    Gng(#[from] gng::GngParamsError),
}

/// The maps: sizes, rooms, corridors, obstacles.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MapSpec {
    /// Smallest width and height in cells (border walls included).
    pub size_min: usize,
    /// Largest width and height in cells.
    pub size_max: usize,
    /// Fewest rooms a map tries to place.
    pub rooms_min: usize,
    /// Most rooms a map tries to place.
    pub rooms_max: usize,
    /// Shortest room side (free cells).
    pub room_side_min: usize,
    /// Longest room side (free cells).
    pub room_side_max: usize,
    /// Corridors beyond the spanning tree that connects the rooms (they make loops).
    pub extra_corridors: usize,
    /// Fewest dynamic obstacles.
    pub obstacles_min: usize,
    /// Most dynamic obstacles.
    pub obstacles_max: usize,
    /// Probability per step that an obstacle tries a move to a random 4-neighbour (0.6: the
    /// paper's obstacles move at 0.6 x the agent's speed).
    pub obstacle_move_probability: f32,
    /// Smallest BFS distance (cells) between start and goal in the static snapshot.
    pub start_goal_min_distance: usize,
}

impl Default for MapSpec {
    fn default() -> Self {
        Self {
            size_min: 16,
            size_max: 64,
            rooms_min: 2,
            rooms_max: 10,
            room_side_min: 3,
            room_side_max: 10,
            extra_corridors: 2,
            obstacles_min: 2,
            obstacles_max: 8,
            obstacle_move_probability: 0.6,
            start_goal_min_distance: 8,
        }
    }
}

/// The agent's hidden dynamics.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AgentSpec {
    /// Probability that a move goes perpendicular to the commanded one (either side, half each).
    pub slip_perpendicular: f32,
    /// Probability that a move does not happen at all.
    pub slip_stay: f32,
}

impl Default for AgentSpec {
    fn default() -> Self {
        Self {
            slip_perpendicular: 0.1,
            slip_stay: 0.05,
        }
    }
}

/// Random exploration of training worlds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ExploreSpec {
    /// Training worlds explored.
    pub worlds: usize,
    /// Steps per world; every step records one observation.
    pub steps: usize,
    /// Probability per step of drawing a new random direction (persistence makes the walk
    /// follow corridors and reach walls instead of dithering in a room).
    pub turn_probability: f32,
    /// Held-out test worlds explored the same way to measure perception against ground truth.
    pub truth_worlds: usize,
}

impl Default for ExploreSpec {
    fn default() -> Self {
        Self {
            worlds: 50,
            steps: 300,
            turn_probability: 0.2,
            truth_worlds: 20,
        }
    }
}

/// The grid's training section: a step budget of 6 (a predicate asks for one cell; slip and
/// obstacles make it take more than one move), fewer starts, learner episodes and rollouts than
/// navigation's.
pub fn training_defaults() -> TrainingSpec {
    TrainingSpec {
        step_budget: 6,
        starts_per_world: 100,
        model_based: ModelBasedParams::default().episodes(300),
        feasibility_min_success: 0.3,
        robustness_worlds: 10,
        robustness_rollouts: 100,
        flag_delta: 0.5,
        joint_rollouts: 100,
        admission_lower_bound: 0.5,
    }
}

/// `[training]` over the grid's defaults.
fn training_table<'de, D: Deserializer<'de>>(d: D) -> Result<TrainingSpec, D::Error> {
    TrainingSpec::deserialize_over(d, &training_defaults(), &[])
}

/// The evaluation in fresh test worlds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EvalSpec {
    /// Test worlds, disjoint from training and robustness worlds.
    pub worlds: usize,
    /// An episode's step cap is this times the optimum `L*`.
    pub step_factor: usize,
}

impl Default for EvalSpec {
    fn default() -> Self {
        Self {
            worlds: 200,
            step_factor: 4,
        }
    }
}

/// The grid domain's spec: one seed and every parameter.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GridSpec {
    /// The master seed.
    pub seed: u64,
    /// Maps and obstacles.
    pub map: MapSpec,
    /// Agent dynamics.
    pub agent: AgentSpec,
    /// Exploration.
    pub explore: ExploreSpec,
    /// The Growing Neural Gas over the 25-entry patches.
    pub gng: GngParams,
    /// From GNG units to landmark contexts.
    pub contexts: ContextParams,
    /// Capabilities, robustness and the complex: the core's training section.
    #[serde(deserialize_with = "training_table")]
    pub training: TrainingSpec,
    /// The evaluation.
    pub eval: EvalSpec,
}

impl Default for GridSpec {
    fn default() -> Self {
        Self {
            seed: 0,
            map: MapSpec::default(),
            agent: AgentSpec::default(),
            explore: ExploreSpec::default(),
            // A patch is 25 binary cells, far fewer distinct values than 32 ranges: 200 units.
            gng: GngParams::new().max_nodes(200),
            // The navigation domain's values and criterion, not tuned on the ground truth:
            // persistence 0.07, merge distance about half the median spacing of raw prototypes
            // (1.21-1.35 on seeds 0-4, example `perception`).
            contexts: ContextParams {
                landmarks: LandmarkParams {
                    persistence_fraction: 0.07,
                    ..LandmarkParams::default()
                },
                merge_distance: 0.6,
                tau_percentile: 0.99,
                raw_units: false,
            },
            training: training_defaults(),
            eval: EvalSpec::default(),
        }
    }
}

fn field<T: std::fmt::Display>(
    field: &'static str,
    value: T,
    accepted: &'static str,
) -> Result<(), SpecError> {
    Err(SpecError::Field {
        field,
        value: value.to_string(),
        accepted,
    })
}

fn probability(name: &'static str, p: f32) -> Result<(), SpecError> {
    if (0.0..=1.0).contains(&p) {
        Ok(())
    } else {
        field(name, p, "0..=1")
    }
}

impl From<TrainingSpecError> for SpecError {
    fn from(e: TrainingSpecError) -> Self {
        SpecError::Field {
            field: e.field,
            value: e.value,
            accepted: e.accepted,
        }
    }
}

impl GridSpec {
    /// Checks every field; nothing downstream re-checks.
    pub fn validate(&self) -> Result<(), SpecError> {
        let m = &self.map;
        if m.room_side_min == 0 {
            return field("map.room_side_min", m.room_side_min, ">= 1");
        }
        if m.room_side_max < m.room_side_min {
            return field("map.room_side_max", m.room_side_max, ">= map.room_side_min");
        }
        if m.size_min < m.room_side_max + 2 {
            return field("map.size_min", m.size_min, ">= map.room_side_max + 2");
        }
        if m.size_max < m.size_min || m.size_max > 1024 {
            return field("map.size_max", m.size_max, "map.size_min..=1024");
        }
        if m.rooms_min == 0 || m.rooms_max < m.rooms_min {
            return field("map.rooms_min", m.rooms_min, "1..=map.rooms_max");
        }
        if m.obstacles_max < m.obstacles_min {
            return field("map.obstacles_max", m.obstacles_max, ">= map.obstacles_min");
        }
        probability("map.obstacle_move_probability", m.obstacle_move_probability)?;
        let a = &self.agent;
        probability("agent.slip_perpendicular", a.slip_perpendicular)?;
        probability("agent.slip_stay", a.slip_stay)?;
        if a.slip_perpendicular + a.slip_stay > 1.0 {
            return field(
                "agent.slip_stay",
                a.slip_stay,
                "<= 1 - agent.slip_perpendicular",
            );
        }
        let e = &self.explore;
        if e.worlds == 0 {
            return field("explore.worlds", e.worlds, ">= 1");
        }
        if e.steps == 0 {
            return field("explore.steps", e.steps, ">= 1");
        }
        probability("explore.turn_probability", e.turn_probability)?;
        self.gng.clone().check()?;
        let c = &self.contexts;
        probability(
            "contexts.landmarks.persistence_fraction",
            c.landmarks.persistence_fraction,
        )?;
        if !(c.merge_distance >= 0.0 && c.merge_distance.is_finite()) {
            return field("contexts.merge_distance", c.merge_distance, ">= 0, finite");
        }
        if !(c.tau_percentile > 0.0 && c.tau_percentile <= 1.0) {
            return field("contexts.tau_percentile", c.tau_percentile, "(0, 1]");
        }
        if self.eval.step_factor == 0 {
            return field("eval.step_factor", self.eval.step_factor, ">= 1");
        }
        self.training.validate()?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_spec_is_valid() {
        GridSpec::default().validate().unwrap();
    }

    #[test]
    fn a_partial_training_table_keeps_the_grids_defaults() {
        let spec: GridSpec =
            serde_json::from_str(r#"{"training": {"joint_rollouts": 7}}"#).unwrap();
        assert_eq!(
            spec.training,
            TrainingSpec {
                joint_rollouts: 7,
                ..training_defaults()
            }
        );
        let err = GridSpec {
            training: TrainingSpec {
                joint_rollouts: 0,
                ..training_defaults()
            },
            ..GridSpec::default()
        }
        .validate()
        .unwrap_err();
        assert!(err.to_string().contains("training.joint_rollouts"), "{err}");
    }

    #[test]
    fn a_map_smaller_than_a_room_is_refused() {
        let mut spec = GridSpec::default();
        spec.map.size_min = 8;
        spec.map.size_max = 8;
        assert!(matches!(
            spec.validate(),
            Err(SpecError::Field {
                field: "map.size_min",
                ..
            })
        ));
    }

    #[test]
    fn slip_probabilities_must_sum_to_at_most_one() {
        let mut spec = GridSpec::default();
        spec.agent.slip_perpendicular = 0.7;
        spec.agent.slip_stay = 0.5;
        assert!(matches!(
            spec.validate(),
            Err(SpecError::Field {
                field: "agent.slip_stay",
                ..
            })
        ));
    }
}
