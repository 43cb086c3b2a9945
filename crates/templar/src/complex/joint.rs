//! Evidence that several capabilities' predicates can be held together, and the rule that turns
//! it into simplices.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use super::simplicial::{ComplexError, SimplicialComplex};
use super::sorted_key;
use crate::robustness::{Robustness, Z_95};

/// When a candidate simplex enters the complex: the Wilson lower bound (at `z`) of the success
/// of the conjunction reaches `min_lower_bound`. A lower bound rather than the raw rate so that
/// 2 lucky successes out of 2 joint attempts do not make a simplex.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct JointRule {
    /// Normal quantile of the interval.
    pub z: f64,
    /// Minimum lower bound on the joint success probability.
    pub min_lower_bound: f64,
}

impl Default for JointRule {
    fn default() -> Self {
        Self {
            z: Z_95,
            min_lower_bound: 0.5,
        }
    }
}

impl JointRule {
    /// Whether `evidence` supports the conjunction.
    pub fn admits(&self, evidence: &Robustness) -> bool {
        evidence.trials > 0 && evidence.lower_bound(self.z) >= self.min_lower_bound
    }
}

/// Per candidate simplex (sorted capability ids, at least two), success counts of executing the
/// member policies jointly and checking whether the conjunction of their predicates held.
/// Counts accumulate, so later experience can make a simplex enter or leave the complex.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(from = "RawJoint", into = "RawJoint")]
pub struct JointEvidence {
    evidence: BTreeMap<Vec<usize>, Robustness>,
}

/// JSON maps need string keys, so the file holds a list of (simplex, counts).
#[derive(Serialize, Deserialize)]
struct RawJoint {
    entries: Vec<JointEntry>,
}

#[derive(Serialize, Deserialize)]
struct JointEntry {
    simplex: Vec<usize>,
    evidence: Robustness,
}

impl From<RawJoint> for JointEvidence {
    fn from(raw: RawJoint) -> Self {
        let mut joint = JointEvidence::default();
        for entry in raw.entries {
            joint.merge(&entry.simplex, &entry.evidence);
        }
        joint
    }
}

impl From<JointEvidence> for RawJoint {
    fn from(joint: JointEvidence) -> Self {
        RawJoint {
            entries: joint
                .evidence
                .into_iter()
                .map(|(simplex, evidence)| JointEntry { simplex, evidence })
                .collect(),
        }
    }
}

impl JointEvidence {
    /// Records one joint execution of the capabilities in `simplex` (any order). Single
    /// capabilities carry no joint evidence (their robustness is theirs): ignored.
    pub fn record(&mut self, simplex: &[usize], success: bool) {
        let key = sorted_key(simplex);
        if key.len() >= 2 {
            self.evidence
                .entry(key.into_owned())
                .or_default()
                .record(success);
        }
    }

    /// Adds counts for `simplex`.
    pub fn merge(&mut self, simplex: &[usize], counts: &Robustness) {
        let key = sorted_key(simplex);
        if key.len() >= 2 {
            self.evidence
                .entry(key.into_owned())
                .or_default()
                .merge(counts);
        }
    }

    /// The counts for `simplex`, if any.
    pub fn get(&self, simplex: &[usize]) -> Option<&Robustness> {
        self.evidence.get(&*sorted_key(simplex))
    }

    /// Every candidate with its counts, in lexicographic order.
    pub fn iter(&self) -> impl Iterator<Item = (&[usize], &Robustness)> {
        self.evidence.iter().map(|(k, v)| (k.as_slice(), v))
    }

    /// Number of candidates.
    pub fn len(&self) -> usize {
        self.evidence.len()
    }

    /// Whether there is no evidence.
    pub fn is_empty(&self) -> bool {
        self.evidence.is_empty()
    }

    /// The complex this evidence supports: every vertex in `vertices`, plus every candidate
    /// admitted by `rule` whose members are all in `vertices`. Rebuilt from the counts, so a
    /// simplex whose evidence weakened leaves it.
    pub fn complex(
        &self,
        vertices: impl IntoIterator<Item = usize>,
        rule: &JointRule,
    ) -> Result<SimplicialComplex, ComplexError> {
        let mut complex = SimplicialComplex::default();
        for v in vertices {
            complex.insert(&[v])?;
        }
        for (simplex, evidence) in &self.evidence {
            if rule.admits(evidence) && simplex.iter().all(|&v| complex.contains(&[v])) {
                complex.insert(simplex)?;
            }
        }
        Ok(complex)
    }

    /// The largest capability id mentioned, for validation.
    pub fn max_vertex(&self) -> Option<usize> {
        self.evidence.keys().filter_map(|k| k.last().copied()).max()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_simplex_enters_on_strong_evidence_and_leaves_when_it_weakens() {
        let rule = JointRule::default();
        let mut joint = JointEvidence::default();
        for _ in 0..2 {
            joint.record(&[1, 0], true);
        }
        // 2/2: lower bound 0.34 < 0.5.
        assert!(!joint.complex(0..2, &rule).unwrap().contains(&[0, 1]));
        for _ in 0..18 {
            joint.record(&[0, 1], true);
        }
        assert_eq!(joint.get(&[0, 1]), Some(&Robustness::new(20, 20)));
        assert!(joint.complex(0..2, &rule).unwrap().contains(&[0, 1]));
        for _ in 0..30 {
            joint.record(&[0, 1], false);
        }
        let complex = joint.complex(0..2, &rule).unwrap();
        assert!(!complex.contains(&[0, 1]));
        assert_eq!(complex.vertices(), vec![0, 1]);
    }

    #[test]
    fn single_capabilities_carry_no_joint_evidence_and_serde_round_trips() {
        let mut joint = JointEvidence::default();
        joint.record(&[3], true);
        joint.record(&[3, 3], true);
        assert!(joint.is_empty());
        joint.record(&[4, 2], false);
        let json = serde_json::to_string(&joint).unwrap();
        assert_eq!(
            json,
            r#"{"entries":[{"simplex":[2,4],"evidence":{"successes":0,"trials":1}}]}"#
        );
        assert_eq!(serde_json::from_str::<JointEvidence>(&json).unwrap(), joint);
    }
}
