//! The whole experiment in one spec: the domain, and every stage of the pipeline.
//!
//! `ExperimentSpec::default()` is the paper's experiment (section 5): 100 training worlds x 300
//! exploration steps, a GNG of up to 600 units, landmarks by persistence, four predicates per
//! landmark, robustness from fresh worlds, evaluation on 1549 test worlds. A TOML file sets any
//! field (`[world]`, `[agent]`, `[sensors]`, `[episode]`, `[explore]`, `[gng]`, `[contexts]`,
//! `[goals]`, `[training]` (the core's training section), `[complex]`,
//! `[eval]`, and `seed` at the top); the whole spec is written into
//! every result file, so every number can be traced to what produced it.

use serde::de::Deserializer;
use serde::{Deserialize, Serialize};
use templar::train::spec::deserialize_table;
use templar::train::{TrainingSpec, TrainingSpecError};
use thiserror::Error;

use crate::spec::{AgentSpec, EpisodeSpec, NavSpec, SensorSpec, SpecError, WorldSpec};

/// Every parameter of a run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ExperimentSpec {
    /// The master seed; every stream of the run is derived from it.
    pub seed: u64,
    /// World generation.
    pub world: WorldSpec,
    /// The agent's body and hidden dynamics.
    pub agent: AgentSpec,
    /// The range-sensor ring.
    pub sensors: SensorSpec,
    /// Episode termination.
    pub episode: EpisodeSpec,
    /// Random exploration (the observations the contexts are learned from).
    pub explore: ExploreSpec,
    /// The Growing Neural Gas over the observations.
    pub gng: gng::GngParams,
    /// Landmarks, symmetry reduction and identification.
    pub contexts: ContextSpec,
    /// The bag of goals.
    pub goals: GoalSpec,
    /// Policy learning, feasibility, robustness and the complex's joint evidence: the core's
    /// training section.
    #[serde(deserialize_with = "training_table")]
    pub training: TrainingSpec,
    /// The complex agent's planning (section 6).
    #[serde(deserialize_with = "complex_table")]
    pub complex: ComplexSpec,
    /// The evaluation (Fig. 5).
    pub eval: EvalSpec,
}

impl Default for ExperimentSpec {
    fn default() -> Self {
        Self {
            seed: 2012,
            world: WorldSpec::default(),
            agent: AgentSpec::default(),
            sensors: SensorSpec::default(),
            episode: EpisodeSpec::default(),
            explore: ExploreSpec::default(),
            gng: gng::GngParams::default(),
            contexts: ContextSpec::default(),
            goals: GoalSpec::default(),
            training: TrainingSpec::default(),
            complex: ComplexSpec::default(),
            eval: EvalSpec::default(),
        }
    }
}

/// Random exploration of training worlds (paper: 100 worlds x 300 steps).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ExploreSpec {
    /// Training worlds explored.
    pub worlds: usize,
    /// Steps per world; every step records one observation.
    pub steps: usize,
    /// Probability per step of drawing a new random heading (persistence keeps the rest, so the
    /// walk follows corridors and reaches corners instead of dithering in open space).
    pub turn_probability: f32,
}

impl Default for ExploreSpec {
    fn default() -> Self {
        Self {
            worlds: 100,
            steps: 300,
            turn_probability: 0.1,
        }
    }
}

/// From GNG units to symmetry-reduced landmark contexts.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ContextSpec {
    /// The mode analysis that turns the skeleton into landmarks.
    pub landmarks: gng::landmarks::LandmarkParams,
    /// Two landmarks are one up to symmetry when some group element brings their prototypes
    /// closer than this (Euclidean, normalised ranges).
    pub merge_distance: f32,
    /// `tau` is this percentile (in (0, 1]) of the identification distances of the training
    /// observations: beyond it an observation is unfamiliar.
    pub tau_percentile: f32,
    /// Reduce landmarks by the square's symmetries (off: the ablation without symmetry).
    pub symmetry: bool,
    /// Use every GNG unit as its own context (the raw-nodes ablation).
    pub raw_units: bool,
}

impl Default for ContextSpec {
    fn default() -> Self {
        Self {
            // Measured on 5 seeds x 30 000 observations: the gng default 0.2 leaves 2-3 modes;
            // 0.07 gives 4-12 raw landmarks, 4-8 after symmetry (perception report).
            landmarks: gng::landmarks::LandmarkParams {
                persistence_fraction: 0.07,
                ..gng::landmarks::LandmarkParams::default()
            },
            // About half the median spacing (~1.0-1.3) between distinct raw prototypes.
            merge_distance: 0.6,
            tau_percentile: 0.99,
            symmetry: true,
            raw_units: false,
        }
    }
}

/// The bag of goals (`[goals]`): what a predicate asks for ([`crate::goals`]); its step budget
/// is the training section's `step_budget`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GoalSpec {
    /// Displacement D a predicate asks for along its direction (metres).
    pub displacement: f32,
    /// Half-angle of the cone around the predicate's direction the displacement must lie in
    /// (degrees); above 45 the predicates of adjacent directions can hold together.
    pub cone_degrees: f32,
}

impl Default for GoalSpec {
    fn default() -> Self {
        Self {
            displacement: 1.0,
            cone_degrees: 67.5,
        }
    }
}

/// The capability complex agent's planning (`[complex]`; the complex's training is in the
/// training section).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ComplexSpec {
    /// Weight of `-ln(1 - delta)` against travel length in the planner's edge costs (metres).
    pub failure_weight: f32,
}

impl Default for ComplexSpec {
    fn default() -> Self {
        Self {
            failure_weight: 1.0,
        }
    }
}

/// `[training]` over the paper's defaults; the goals' fields moved to `[goals]`.
fn training_table<'de, D: Deserializer<'de>>(d: D) -> Result<TrainingSpec, D::Error> {
    TrainingSpec::deserialize_over(
        d,
        &TrainingSpec::default(),
        &[
            ("displacement", "goals.displacement"),
            ("cone_degrees", "goals.cone_degrees"),
        ],
    )
}

/// `[complex]`; the complex's training moved to `[training]`.
fn complex_table<'de, D: Deserializer<'de>>(d: D) -> Result<ComplexSpec, D::Error> {
    deserialize_table(
        d,
        "complex",
        &ComplexSpec::default(),
        &[
            ("joint_rollouts", "training.joint_rollouts"),
            ("admission_lower_bound", "training.admission_lower_bound"),
        ],
    )
}

/// The evaluation on fresh test worlds (paper: 1549).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EvalSpec {
    /// Test worlds, disjoint from training and robustness worlds.
    pub worlds: usize,
    /// The agents run side by side on every world.
    pub agents: Vec<String>,
    /// Bootstrap resamples for the 95% intervals of the summary.
    pub bootstrap: usize,
}

impl Default for EvalSpec {
    fn default() -> Self {
        Self {
            worlds: 1549,
            agents: [
                "optimal",
                "oracle",
                "capability",
                "complex",
                "dwa",
                "potential-field",
                "orca",
                "replan",
                "capability+shield",
                "complex+shield",
            ]
            .map(String::from)
            .to_vec(),
            bootstrap: 1000,
        }
    }
}

/// Upper limits of the spec's sizes: far above the paper's values (100 worlds x 300 steps, 600
/// GNG units, 1549 test worlds), low enough that a typo (`steps = 1e12`) is refused up front
/// instead of aborting on a failed allocation.
const MAX_WORLDS: usize = 100_000;
const MAX_STEPS: usize = 1_000_000;
const MAX_EVAL_WORLDS: usize = 1_000_000;
const MAX_BOOTSTRAP: usize = 100_000;
const MAX_GNG_NODES: usize = 100_000;
const MAX_GNG_EPOCHS: usize = 10_000;
/// The exploration's observation matrix: at most 2^28 readings (1 GiB of f32).
const MAX_OBSERVATION_FLOATS: u128 = 1 << 28;
/// What `eval.agents` accepts, for its error message: `optimal` and every name of
/// [`crate::agents::registry::KNOWN`] (a test keeps the two in step).
const AGENT_NAMES: &str = "optimal, oracle, replan, dwa, potential-field, orca, capability, \
     capability-no-delta, complex, capability+shield, complex+shield, capability+contact, \
     complex+contact";

/// A field of the experiment spec is out of range.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ExperimentError {
    /// The domain part.
    #[error(transparent)]
    Domain(#[from] SpecError),
    /// The GNG part.
    #[error("gng: {0}")]
    Gng(#[from] gng::GngParamsError),
    /// Any other field: its path, its value and what is accepted.
    #[error("{field} = {value} is out of range (accepted: {accepted})")]
    Field {
        /// Dotted path of the field, as in the TOML file.
        field: &'static str,
        /// The value found.
        value: String,
        /// The accepted range.
        accepted: &'static str,
    },
    /// The TOML text does not parse or names an unknown field.
    #[error("{0}")]
    Toml(String),
}

impl From<TrainingSpecError> for ExperimentError {
    fn from(e: TrainingSpecError) -> Self {
        ExperimentError::Field {
            field: e.field,
            value: e.value,
            accepted: e.accepted,
        }
    }
}

impl ExperimentSpec {
    /// The domain part of the spec.
    pub fn nav(&self) -> NavSpec {
        NavSpec {
            world: self.world.clone(),
            agent: self.agent.clone(),
            sensors: self.sensors.clone(),
            episode: self.episode.clone(),
        }
    }

    /// A small version of the same pipeline, for CI and smoke runs (`reproduce --quick`).
    pub fn quick(mut self) -> Self {
        self.explore.worlds = 12;
        self.gng = self.gng.max_nodes(150).max_epochs(4);
        self.training.starts_per_world = 120;
        self.training.model_based = self.training.model_based.episodes(600);
        self.training.robustness_worlds = 10;
        self.training.robustness_rollouts = 40;
        self.training.joint_rollouts = 40;
        self.eval.worlds = 40;
        self.eval.bootstrap = 200;
        self
    }

    /// Parses a TOML file's text; unknown fields and out-of-range values are errors naming
    /// the field.
    pub fn from_toml_str(text: &str) -> Result<Self, ExperimentError> {
        let spec: Self = toml::from_str(text).map_err(|e| ExperimentError::Toml(e.to_string()))?;
        spec.validate()?;
        Ok(spec)
    }

    /// Checks every field; the first bad one is reported with its accepted range.
    pub fn validate(&self) -> Result<(), ExperimentError> {
        self.nav().validate()?;
        self.gng.clone().check()?;
        let field = |field: &'static str, value: &dyn std::fmt::Display, accepted| {
            Err(ExperimentError::Field {
                field,
                value: value.to_string(),
                accepted,
            })
        };
        // Sizes first, before anything is allocated from them: each count has a range and the
        // observation matrix (worlds x steps x rays floats) a memory cap.
        let sizes: [(&'static str, usize, usize, &'static str); 6] = [
            (
                "explore.worlds",
                self.explore.worlds,
                MAX_WORLDS,
                "1..=100000",
            ),
            (
                "explore.steps",
                self.explore.steps,
                MAX_STEPS,
                "1..=1000000",
            ),
            (
                "eval.worlds",
                self.eval.worlds,
                MAX_EVAL_WORLDS,
                "1..=1000000",
            ),
            (
                "eval.bootstrap",
                self.eval.bootstrap,
                MAX_BOOTSTRAP,
                "10..=100000",
            ),
            (
                "gng.max_nodes",
                self.gng.clone().check()?.max_nodes(),
                MAX_GNG_NODES,
                "2..=100000",
            ),
            (
                "gng.max_epochs",
                self.gng.clone().check()?.max_epochs(),
                MAX_GNG_EPOCHS,
                "1..=10000",
            ),
        ];
        for (name, value, max, accepted) in sizes {
            if value == 0 || value > max {
                return field(name, &value, accepted);
            }
        }
        let e = &self.explore;
        let floats = (e.worlds as u128) * (e.steps as u128) * (self.sensors.rays as u128);
        if floats > MAX_OBSERVATION_FLOATS {
            return field(
                "explore.steps",
                &format!(
                    "{} (x {} worlds x {} rays = {floats} readings)",
                    e.steps, e.worlds, self.sensors.rays
                ),
                "explore.worlds x explore.steps x sensors.rays <= 268435456 (1 GiB of readings)",
            );
        }
        if self.eval.agents.is_empty() {
            return field("eval.agents", &"[]", "at least one agent");
        }
        for name in &self.eval.agents {
            let name = name.trim();
            if name != crate::eval::OPTIMAL && !crate::agents::registry::KNOWN.contains(&name) {
                return field("eval.agents", &format!("{name:?}"), AGENT_NAMES);
            }
        }
        if !(0.0..=1.0).contains(&e.turn_probability) {
            return field("explore.turn_probability", &e.turn_probability, "0..=1");
        }
        let c = &self.contexts;
        if !(c.landmarks.persistence_fraction >= 0.0 && c.landmarks.persistence_fraction <= 1.0) {
            let v = c.landmarks.persistence_fraction;
            return field("contexts.landmarks.persistence_fraction", &v, "0..=1");
        }
        if !(c.merge_distance >= 0.0 && c.merge_distance.is_finite()) {
            return field("contexts.merge_distance", &c.merge_distance, ">= 0, finite");
        }
        if !(c.tau_percentile > 0.0 && c.tau_percentile <= 1.0) {
            return field("contexts.tau_percentile", &c.tau_percentile, "(0, 1]");
        }
        self.training.validate()?;
        let g = &self.goals;
        if !(g.displacement > 0.0 && g.displacement.is_finite()) {
            return field("goals.displacement", &g.displacement, "> 0, finite");
        }
        if !(g.cone_degrees > 0.0 && g.cone_degrees < 90.0) {
            return field("goals.cone_degrees", &g.cone_degrees, "(0, 90)");
        }
        let x = &self.complex;
        if !(x.failure_weight >= 0.0 && x.failure_weight.is_finite()) {
            return field("complex.failure_weight", &x.failure_weight, ">= 0, finite");
        }
        if self.eval.bootstrap < 10 {
            return field("eval.bootstrap", &self.eval.bootstrap, "10..=100000");
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_agents_error_message_names_every_known_agent() {
        let listed: Vec<&str> = AGENT_NAMES.split(", ").collect();
        let mut known = vec![crate::eval::OPTIMAL];
        known.extend_from_slice(crate::agents::registry::KNOWN);
        assert_eq!(listed, known);
    }

    #[test]
    fn defaults_are_the_papers_and_valid() {
        let spec = ExperimentSpec::default();
        assert_eq!(spec.explore.worlds, 100);
        assert_eq!(spec.explore.steps, 300);
        assert_eq!(spec.eval.worlds, 1549);
        assert_eq!(spec.sensors.rays, 32);
        spec.validate().unwrap();
        spec.quick().validate().unwrap();
    }

    #[test]
    fn toml_round_trip_is_lossless() {
        let spec = ExperimentSpec::default();
        let text = toml::to_string(&spec).unwrap();
        assert_eq!(ExperimentSpec::from_toml_str(&text).unwrap(), spec);
    }

    #[test]
    fn a_partial_table_keeps_the_other_defaults() {
        let spec = ExperimentSpec::from_toml_str("[gng]\nmax_nodes = 80\n").unwrap();
        assert_eq!(spec.gng.clone().check().unwrap().max_nodes(), 80);
        let paper = ExperimentSpec::default().gng.check().unwrap();
        assert_eq!(spec.gng.check().unwrap().lambda(), paper.lambda());
    }

    #[test]
    fn every_size_is_bounded_and_the_message_gives_the_range() {
        for (toml, field, range) in [
            (
                "[explore]\nsteps = 1000000000000\n",
                "explore.steps",
                "1..=1000000",
            ),
            ("[explore]\nworlds = 0\n", "explore.worlds", "1..=100000"),
            (
                "[gng]\nmax_nodes = 1000000\n",
                "gng.max_nodes",
                "2..=100000",
            ),
            ("[eval]\nworlds = 2000000\n", "eval.worlds", "1..=1000000"),
            (
                "[training]\njoint_rollouts = 0\n",
                "training.joint_rollouts",
                "1..=1000000",
            ),
            ("[eval]\nbootstrap = 5\n", "eval.bootstrap", "10..=100000"),
        ] {
            let err = ExperimentSpec::from_toml_str(toml).unwrap_err().to_string();
            assert!(err.contains(field) && err.contains(range), "{toml}: {err}");
        }
        // Each count within range, their product (the observation matrix) not.
        let err = ExperimentSpec::from_toml_str("[explore]\nworlds = 100000\nsteps = 1000\n")
            .unwrap_err()
            .to_string();
        assert!(err.contains("1 GiB"), "{err}");
    }

    #[test]
    fn an_unknown_agent_is_named() {
        let err = ExperimentSpec::from_toml_str("[eval]\nagents = [\"optimal\", \"bogus\"]\n")
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("eval.agents") && err.contains("\"bogus\""),
            "{err}"
        );
        ExperimentSpec::from_toml_str("[eval]\nagents = [\"optimal\", \"dwa\"]\n").unwrap();
    }

    #[test]
    fn a_bad_field_is_named() {
        let err = ExperimentSpec::from_toml_str("[goals]\ncone_degrees = 120.0\n").unwrap_err();
        assert!(err.to_string().contains("goals.cone_degrees"), "{err}");
        let err = ExperimentSpec::from_toml_str("[explore]\nwrolds = 3\n").unwrap_err();
        assert!(err.to_string().contains("wrolds"), "{err}");
    }

    #[test]
    fn the_old_learner_field_is_refused_naming_the_new_one() {
        let err = ExperimentSpec::from_toml_str("[training.learner]\nepisodes = 10\n").unwrap_err();
        let text = err.to_string();
        assert!(text.contains("training.model_based"), "{text}");
        let spec =
            ExperimentSpec::from_toml_str("[training.model_based]\nepisodes = 10\n").unwrap();
        assert_eq!(spec.training.model_based.episodes, 10);
    }

    #[test]
    fn moved_fields_are_refused_naming_their_new_place() {
        for (toml, new) in [
            (
                "[complex]\njoint_rollouts = 10\n",
                "training.joint_rollouts",
            ),
            (
                "[complex]\nadmission_lower_bound = 0.4\n",
                "training.admission_lower_bound",
            ),
            ("[training]\ndisplacement = 1.5\n", "goals.displacement"),
            ("[training]\ncone_degrees = 60.0\n", "goals.cone_degrees"),
        ] {
            let err = ExperimentSpec::from_toml_str(toml).unwrap_err().to_string();
            assert!(err.contains(&format!("moved to {new}")), "{toml}: {err}");
        }
        // A partial table keeps the paper's values of the rest.
        let spec = ExperimentSpec::from_toml_str("[training]\njoint_rollouts = 10\n").unwrap();
        assert_eq!(spec.training.joint_rollouts, 10);
        assert_eq!(
            spec.training,
            TrainingSpec {
                joint_rollouts: 10,
                ..TrainingSpec::default()
            }
        );
    }

    #[test]
    fn model_based_parameters_are_checked_by_field() {
        for (toml, field) in [
            ("sweeps = 0", "training.model_based.sweeps"),
            ("replan_every = 0", "training.model_based.replan_every"),
            ("gamma = 1.5", "training.model_based.gamma"),
            ("episodes = 0", "training.model_based.episodes"),
        ] {
            let text = format!("[training.model_based]\n{toml}\n");
            match ExperimentSpec::from_toml_str(&text) {
                Err(ExperimentError::Field { field: f, .. }) => assert_eq!(f, field),
                other => panic!("{toml}: {other:?}"),
            }
        }
    }
}
