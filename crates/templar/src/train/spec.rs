//! The training section every domain's spec embeds as its `[training]` table: the budgets and
//! rules of the pipeline, validated once, and [`TrainingSpec::params`] from it to the
//! pipeline's [`TrainParams`].
//!
//! A domain keeps its own defaults ([`TrainingSpec::deserialize_over`]: fields absent from a
//! partial table take the domain's values, not these) and names the fields that moved out of
//! its table, so that an old config is refused with the new place.

use serde::de::{DeserializeOwned, DeserializeSeed, Deserializer, Error as _, MapAccess, Visitor};
use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};
use thiserror::Error;

use super::TrainParams;
use crate::capability::Feasibility;
use crate::complex::JointRule;
use crate::policy::{LearnError, ModelBasedParams};
use crate::robustness::Z_95;

/// The pipeline's part of a domain's spec (`[training]`); the defaults are the paper's
/// navigation experiment (section 5).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrainingSpec {
    /// Steps a capability gets to make its predicate true (the learner's step cap too).
    pub step_budget: usize,
    /// Candidate starts sampled per training instance for the local tasks.
    pub starts_per_world: usize,
    /// The model-based learner of each capability's policy.
    pub model_based: ModelBasedParams,
    /// A predicate whose learned success rate stays below this is infeasible in the landmark.
    pub feasibility_min_success: f32,
    /// Fresh instances the robustness rollouts start in.
    pub robustness_worlds: usize,
    /// Rollouts per capability for delta (eq. 4) and for feasibility.
    pub robustness_rollouts: usize,
    /// A capability with delta above this is flagged as needing a finer context.
    pub flag_delta: f32,
    /// Joint rollouts per candidate simplex of the complex.
    pub joint_rollouts: usize,
    /// A simplex enters the complex when the Wilson lower bound of its joint success is above
    /// this.
    pub admission_lower_bound: f32,
}

impl Default for TrainingSpec {
    fn default() -> Self {
        Self {
            step_budget: 20,
            starts_per_world: 200,
            // 50 sweeps per replanning (the learner's default). 10 cut the paper-default
            // run's CPU by 8%, but over 5 training seeds the capability agent's collision-free
            // rate fell from 61.0% to 57.9% (one seed 60.0 -> 47.3), and the contact settings
            // were tuned on 50-sweep libraries (BENCHMARKS.md, "The training solve ... session
            // 7"): set `training.model_based.sweeps` to try it.
            model_based: ModelBasedParams::default()
                .episodes(3000)
                .epsilon(0.5, 0.02),
            feasibility_min_success: 0.3,
            robustness_worlds: 50,
            robustness_rollouts: 200,
            flag_delta: 0.5,
            joint_rollouts: 200,
            admission_lower_bound: 0.5,
        }
    }
}

/// A field of the training section is out of range.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("{field} = {value} is out of range (accepted: {accepted})")]
pub struct TrainingSpecError {
    /// Dotted path of the field (`training.step_budget`).
    pub field: &'static str,
    /// The value found.
    pub value: String,
    /// The accepted range.
    pub accepted: &'static str,
}

/// Fields that left the training section, with their new place.
const MOVED: [(&str, &str); 1] = [(
    "learner",
    "training.model_based (fields: episodes, gamma, epsilon_start, epsilon_end, initial_q, \
     sweeps, replan_every, settled_solve, settled_sweeps, tolerance; the step cap is training.step_budget)",
)];

/// Upper limits: far above any experiment's, low enough that a typo (`1e12`) is refused up
/// front instead of aborting on a failed allocation.
const MAX_STEPS: usize = 1_000_000;
const MAX_STARTS: usize = 100_000;
const MAX_WORLDS: usize = 100_000;
const MAX_ROLLOUTS: usize = 1_000_000;

impl TrainingSpec {
    /// The pipeline's parameters: this section with the run's master `seed` and the number of
    /// training instances (the domain's exploration worlds).
    pub fn params(&self, seed: u64, training_instances: usize) -> TrainParams {
        TrainParams {
            seed,
            training_instances,
            robustness_instances: self.robustness_worlds,
            starts_per_instance: self.starts_per_world,
            step_budget: self.step_budget as u64,
            learner: self.model_based,
            rollouts: self.robustness_rollouts as u64,
            feasibility: Feasibility {
                min_success: f64::from(self.feasibility_min_success),
            },
            joint_rollouts: self.joint_rollouts as u64,
            joint_rule: JointRule {
                z: Z_95,
                min_lower_bound: f64::from(self.admission_lower_bound),
            },
        }
    }

    /// Checks every field; the first bad one is reported with its path and accepted range.
    pub fn validate(&self) -> Result<(), TrainingSpecError> {
        let bad = |field, value: &dyn std::fmt::Display, accepted| {
            Err(TrainingSpecError {
                field,
                value: value.to_string(),
                accepted,
            })
        };
        let sizes = [
            (
                "training.step_budget",
                self.step_budget,
                MAX_STEPS,
                "1..=1000000",
            ),
            (
                "training.starts_per_world",
                self.starts_per_world,
                MAX_STARTS,
                "1..=100000",
            ),
            (
                "training.robustness_worlds",
                self.robustness_worlds,
                MAX_WORLDS,
                "1..=100000",
            ),
            (
                "training.robustness_rollouts",
                self.robustness_rollouts,
                MAX_ROLLOUTS,
                "1..=1000000",
            ),
            (
                "training.joint_rollouts",
                self.joint_rollouts,
                MAX_ROLLOUTS,
                "1..=1000000",
            ),
        ];
        for (field, value, max, accepted) in sizes {
            if value == 0 || value > max {
                return bad(field, &value, accepted);
            }
        }
        if let Err(e) = self.model_based.check(self.step_budget as u64) {
            let m = &self.model_based;
            let (field, value, accepted): (_, &dyn std::fmt::Display, _) = match e {
                LearnError::Episodes => ("training.model_based.episodes", &m.episodes, ">= 1"),
                LearnError::Gamma(_) => ("training.model_based.gamma", &m.gamma, "0..=1"),
                LearnError::EpsilonStart(_) => (
                    "training.model_based.epsilon_start",
                    &m.epsilon_start,
                    "0..=1",
                ),
                LearnError::EpsilonEnd(_) => {
                    ("training.model_based.epsilon_end", &m.epsilon_end, "0..=1")
                }
                LearnError::InitialQ(_) => {
                    ("training.model_based.initial_q", &m.initial_q, "finite")
                }
                LearnError::Sweeps => ("training.model_based.sweeps", &m.sweeps, ">= 1"),
                LearnError::ReplanEvery => {
                    ("training.model_based.replan_every", &m.replan_every, ">= 1")
                }
                LearnError::SettledSweeps => (
                    "training.model_based.settled_sweeps",
                    &m.settled_sweeps,
                    ">= 1",
                ),
                LearnError::Tolerance(_) => (
                    "training.model_based.tolerance",
                    &m.tolerance,
                    "finite, >= 0",
                ),
                // Only the step cap is left, and `step_budget` was checked above.
                _ => ("training.step_budget", &self.step_budget, ">= 1"),
            };
            return bad(field, value, accepted);
        }
        let unit = [
            (
                "training.feasibility_min_success",
                self.feasibility_min_success,
            ),
            ("training.flag_delta", self.flag_delta),
        ];
        for (field, value) in unit {
            if !(0.0..=1.0).contains(&value) {
                return bad(field, &value, "0..=1");
            }
        }
        if !(0.0..1.0).contains(&self.admission_lower_bound) {
            let v = self.admission_lower_bound;
            return bad("training.admission_lower_bound", &v, "0..1");
        }
        Ok(())
    }

    /// Deserialises a `[training]` table over a domain's `defaults` (for
    /// `#[serde(deserialize_with = ...)]`): fields absent from the table keep the domain's
    /// values; `moved` names the fields that left the table (`("displacement",
    /// "goals.displacement")`), refused with their new place, as is the old `learner`.
    pub fn deserialize_over<'de, D: Deserializer<'de>>(
        deserializer: D,
        defaults: &Self,
        moved: &[(&str, &str)],
    ) -> Result<Self, D::Error> {
        let moved: Vec<(&str, &str)> = MOVED.iter().chain(moved).copied().collect();
        deserialize_table(deserializer, "training", defaults, &moved)
    }
}

/// Deserialises the table `table` of a spec as a `T` over `defaults`: the table's fields replace
/// the defaults' (nested tables whole, as `#[serde(default)]` does), an unknown field is
/// refused as `T`'s own derive refuses it, and a field of `moved` (old name, new place) is
/// refused naming its new place. Errors are raised while the field's value is read, so a
/// path-tracking deserializer reports the field's path.
pub fn deserialize_table<'de, D, T>(
    deserializer: D,
    table: &'static str,
    defaults: &T,
    moved: &[(&str, &str)],
) -> Result<T, D::Error>
where
    D: Deserializer<'de>,
    T: Serialize + DeserializeOwned,
{
    let Ok(Value::Object(defaults)) = serde_json::to_value(defaults) else {
        return Err(D::Error::custom(format!(
            "{table}: defaults are not a table"
        )));
    };
    deserializer.deserialize_map(Table {
        table,
        defaults,
        moved,
        of: std::marker::PhantomData,
    })
}

struct Table<'m, T> {
    table: &'static str,
    defaults: Map<String, Value>,
    moved: &'m [(&'m str, &'m str)],
    of: std::marker::PhantomData<T>,
}

impl<'de, T: DeserializeOwned> Visitor<'de> for Table<'_, T> {
    type Value = T;

    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        write!(f, "the table `{}`", self.table)
    }

    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<T, A::Error> {
        let mut fields = self.defaults.clone();
        while let Some(key) = map.next_key::<String>()? {
            let value = map.next_value_seed(Field {
                table: &self,
                fields: &fields,
                key: &key,
            })?;
            fields.insert(key, value);
        }
        serde_json::from_value(Value::Object(fields)).map_err(A::Error::custom)
    }
}

/// One field's value, checked against `T` as it is read.
struct Field<'a, 'm, T> {
    table: &'a Table<'m, T>,
    fields: &'a Map<String, Value>,
    key: &'a str,
}

impl<'de, T: DeserializeOwned> DeserializeSeed<'de> for Field<'_, '_, T> {
    type Value = Value;

    fn deserialize<D: Deserializer<'de>>(self, deserializer: D) -> Result<Value, D::Error> {
        let value = Value::deserialize(deserializer)?;
        let table = self.table.table;
        if let Some((old, new)) = self.table.moved.iter().find(|(old, _)| *old == self.key) {
            return Err(D::Error::custom(format!("{table}.{old} moved to {new}")));
        }
        let mut trial = self.fields.clone();
        trial.insert(self.key.to_owned(), value.clone());
        serde_json::from_value::<T>(Value::Object(trial)).map_err(D::Error::custom)?;
        Ok(value)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, PartialEq, Deserialize)]
    struct Spec {
        #[serde(default = "small", deserialize_with = "training")]
        training: TrainingSpec,
    }

    fn small() -> TrainingSpec {
        TrainingSpec {
            step_budget: 6,
            starts_per_world: 100,
            ..TrainingSpec::default()
        }
    }

    fn training<'de, D: Deserializer<'de>>(d: D) -> Result<TrainingSpec, D::Error> {
        TrainingSpec::deserialize_over(d, &small(), &[("displacement", "goals.displacement")])
    }

    fn parse(json: &str) -> Result<Spec, String> {
        serde_json::from_str(json).map_err(|e| e.to_string())
    }

    #[test]
    fn the_defaults_are_valid() {
        TrainingSpec::default().validate().unwrap();
        small().validate().unwrap();
    }

    #[test]
    fn absent_fields_keep_the_domains_defaults() {
        assert_eq!(parse("{}").unwrap().training, small());
        let spec = parse(r#"{"training": {"joint_rollouts": 7}}"#).unwrap();
        assert_eq!(spec.training.step_budget, 6);
        assert_eq!(spec.training.joint_rollouts, 7);
        assert_eq!(spec.training.model_based, small().model_based);
    }

    #[test]
    fn moved_and_unknown_fields_are_refused_by_name() {
        let err = parse(r#"{"training": {"displacement": 1.0}}"#).unwrap_err();
        assert!(
            err.contains("training.displacement moved to goals.displacement"),
            "{err}"
        );
        let err = parse(r#"{"training": {"learner": {"episodes": 3}}}"#).unwrap_err();
        assert!(err.contains("training.model_based"), "{err}");
        let err = parse(r#"{"training": {"step_budgett": 3}}"#).unwrap_err();
        assert!(err.contains("unknown field `step_budgett`"), "{err}");
        let err = parse(r#"{"training": {"step_budget": "six"}}"#).unwrap_err();
        assert!(err.contains("invalid type"), "{err}");
    }

    #[test]
    fn each_bad_field_is_named() {
        for (edit, field) in [
            (
                &(|t: &mut TrainingSpec| t.joint_rollouts = 0) as &dyn Fn(&mut TrainingSpec),
                "training.joint_rollouts",
            ),
            (&|t| t.model_based.sweeps = 0, "training.model_based.sweeps"),
            (
                &|t| t.model_based.tolerance = -1.0,
                "training.model_based.tolerance",
            ),
            (
                &|t| t.admission_lower_bound = 1.0,
                "training.admission_lower_bound",
            ),
            (&|t| t.flag_delta = -0.1, "training.flag_delta"),
        ] {
            let mut t = TrainingSpec::default();
            edit(&mut t);
            assert_eq!(t.validate().unwrap_err().field, field);
        }
    }

    #[test]
    fn params_carry_the_section() {
        let p = small().params(9, 12);
        assert_eq!((p.seed, p.training_instances, p.step_budget), (9, 12, 6));
        assert_eq!(p.starts_per_instance, 100);
        assert_eq!(p.joint_rule.min_lower_bound, 0.5);
    }
}
