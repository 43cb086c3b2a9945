//! The bag of goals (paper section 4): four predicates, "displaced at least `D` East, North,
//! West or South, without collision, within a step budget", and their conjunctions (the
//! simplices of section 6: East AND North = moved diagonally North-East).
//!
//! A predicate is judged on the displacement of a rollout from its start. The displacement must
//! reach `D` along the predicate's direction and lie within a cone of half-angle
//! `cone_degrees` around it, so that sliding sideways along a wall does not count; with a cone
//! wider than 45 degrees two adjacent predicates can hold at once.
//!
//! ```
//! use glam::Vec2;
//! use templar_nav::goals::Goals;
//! let goals = Goals::new(1.0, 67.5, 20);
//! assert!(goals.holds(0, Vec2::new(1.1, 0.2)));
//! assert!(!goals.holds(1, Vec2::new(1.1, 0.2)));
//! assert!(goals.holds_all(&[0, 1], Vec2::new(1.05, 1.02)));
//! ```

use glam::Vec2;
use serde::{Deserialize, Serialize};

use crate::actions::{HEADINGS, heading_vector};
use crate::experiment::ExperimentSpec;
use crate::ring::{ACTIONS, PREDICATES, predicate_vector};

/// The predicates' parameters, from an [`ExperimentSpec`]'s `goals` and the training section's
/// step budget.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Goals {
    /// Displacement `D` asked for along the predicate's direction (metres).
    pub displacement: f32,
    /// Cosine of the cone's half-angle.
    pub cone_cos: f32,
    /// Steps a rollout gets.
    pub step_budget: usize,
}

/// How a rollout stands, as far as its predicates are concerned (the core's).
pub use templar::train::Outcome;

impl Goals {
    /// Goals for displacement `displacement`, cone half-angle `cone_degrees` and `step_budget`.
    pub fn new(displacement: f32, cone_degrees: f32, step_budget: usize) -> Self {
        Self {
            displacement,
            cone_cos: cone_degrees.to_radians().cos(),
            step_budget,
        }
    }

    /// The goals of a spec.
    pub fn from_spec(spec: &ExperimentSpec) -> Self {
        let g = &spec.goals;
        Self::new(g.displacement, g.cone_degrees, spec.training.step_budget)
    }

    /// Progress of `displacement` along predicate `p`'s direction, in units of `D`.
    pub fn progress(&self, p: usize, displacement: Vec2) -> f32 {
        displacement.dot(predicate_vector(p)) / self.displacement
    }

    /// Whether predicate `p` holds for a displacement: at least `D` along its direction and
    /// inside its cone. An unknown predicate never holds.
    pub fn holds(&self, p: usize, displacement: Vec2) -> bool {
        if p >= PREDICATES {
            return false;
        }
        let along = displacement.dot(predicate_vector(p));
        let length = displacement.length();
        along >= self.displacement && along >= self.cone_cos * length
    }

    /// Whether every predicate of `set` holds at once (the conjunction of a simplex); the empty
    /// set never holds, so that no rollout succeeds by asking nothing.
    pub fn holds_all(&self, set: &[usize], displacement: Vec2) -> bool {
        !set.is_empty() && set.iter().all(|&p| self.holds(p, displacement))
    }

    /// The outcome after `steps` steps with `displacement` so far, `collided` on the last one:
    /// collision beats success (the predicate says "without collision"), success beats timeout.
    pub fn judge(
        &self,
        set: &[usize],
        displacement: Vec2,
        collided: bool,
        steps: usize,
    ) -> Outcome {
        if collided {
            Outcome::Collision
        } else if self.holds_all(set, displacement) {
            Outcome::Success
        } else if steps >= self.step_budget {
            Outcome::Timeout
        } else {
            Outcome::Running
        }
    }
}

/// The canonical actions a joint rollout of the canonical predicates `set` may take: headings
/// within `cone_cos` of the conjunction's direction (the normalised sum of the predicates'
/// directions), as the complex agent restricts its simplex blends; every action if the set has
/// no direction.
pub fn conjunction_actions(set: &[usize], cone_cos: f32) -> [bool; ACTIONS] {
    let direction = set
        .iter()
        .map(|&p| predicate_vector(p))
        .sum::<Vec2>()
        .normalize_or_zero();
    let mut allowed = [true; ACTIONS];
    if direction == Vec2::ZERO {
        return allowed;
    }
    for (a, ok) in allowed.iter_mut().enumerate() {
        *ok = a < HEADINGS && heading_vector(a).dot(direction) >= cone_cos - 1e-4;
    }
    allowed
}

#[cfg(test)]
mod tests {
    use super::*;

    fn goals() -> Goals {
        Goals::new(1.0, 67.5, 20)
    }

    #[test]
    fn each_predicate_needs_the_displacement_along_its_direction() {
        let g = goals();
        assert!(g.holds(0, Vec2::new(1.0, 0.0)));
        assert!(!g.holds(0, Vec2::new(0.99, 0.0)));
        assert!(g.holds(1, Vec2::new(0.0, 1.5)));
        assert!(g.holds(2, Vec2::new(-1.2, 0.3)));
        assert!(g.holds(3, Vec2::new(0.1, -1.01)));
        assert!(!g.holds(3, Vec2::new(0.0, 1.01)));
        assert!(!g.holds(4, Vec2::new(5.0, 5.0)));
    }

    #[test]
    fn sliding_outside_the_cone_does_not_count() {
        let g = goals();
        // 1 along East and 3 North: the angle is 71.6 degrees > 67.5.
        assert!(!g.holds(0, Vec2::new(1.0, 3.0)));
        // 1 along East and 2 North: 63.4 degrees.
        assert!(g.holds(0, Vec2::new(1.0, 2.0)));
        let narrow = Goals::new(1.0, 30.0, 20);
        assert!(!narrow.holds(0, Vec2::new(1.0, 1.0)));
    }

    #[test]
    fn conjunctions_need_every_member() {
        let g = goals();
        assert!(g.holds_all(&[0, 1], Vec2::new(1.0, 1.0)));
        assert!(!g.holds_all(&[0, 1], Vec2::new(1.5, 0.5)));
        assert!(!g.holds_all(&[0, 2], Vec2::new(1.0, 0.0)));
        assert!(!g.holds_all(&[], Vec2::new(1.0, 1.0)));
        // With a cone below 45 degrees the diagonal is in neither cone.
        assert!(!Goals::new(1.0, 40.0, 20).holds_all(&[0, 1], Vec2::new(2.0, 2.0)));
    }

    #[test]
    fn collision_beats_success_and_success_beats_timeout() {
        let g = goals();
        let far = Vec2::new(2.0, 0.0);
        assert_eq!(g.judge(&[0], far, true, 3), Outcome::Collision);
        assert_eq!(g.judge(&[0], far, false, 20), Outcome::Success);
        assert_eq!(g.judge(&[0], Vec2::ZERO, false, 20), Outcome::Timeout);
        assert_eq!(g.judge(&[0], Vec2::ZERO, false, 19), Outcome::Running);
    }
}
