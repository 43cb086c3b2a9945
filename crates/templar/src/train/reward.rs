//! The reward every local task pays (one shape for every domain; a domain adds only its
//! progress term, [`crate::train::Domain::progress`]).
//!
//! Each step pays the progress it made towards the predicates minus [`Reward::step_cost`], so
//! that shorter rollouts are preferred; reaching the predicates pays
//! [`Reward::success_bonus`] and ends the episode; a collision pays
//! [`Reward::collision_penalty`] (and nothing else) and ends it; the step budget ends it
//! without bonus.

use serde::Serialize;

use super::Outcome;

/// The constants of the reward shape.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Reward {
    /// Cost of every step (in units of a predicate's whole progress).
    pub step_cost: f32,
    /// Paid when the predicates become true.
    pub success_bonus: f32,
    /// Paid on a collision (negative).
    pub collision_penalty: f32,
}

impl Default for Reward {
    /// Steps cost 0.02, success pays 1, a collision -1.
    fn default() -> Self {
        Self {
            step_cost: 0.02,
            success_bonus: 1.0,
            collision_penalty: -1.0,
        }
    }
}

impl Reward {
    /// The reward of a step that made `progress` and ended in `outcome`.
    pub fn pay(&self, progress: f32, outcome: Outcome) -> f32 {
        match outcome {
            Outcome::Running | Outcome::Timeout => progress - self.step_cost,
            Outcome::Success => progress - self.step_cost + self.success_bonus,
            Outcome::Collision => self.collision_penalty,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_collision_pays_only_its_penalty_and_success_its_bonus_on_top() {
        let r = Reward {
            step_cost: 0.25,
            success_bonus: 2.0,
            collision_penalty: -3.0,
        };
        assert_eq!(r.pay(0.5, Outcome::Running), 0.25);
        assert_eq!(r.pay(0.5, Outcome::Timeout), 0.25);
        assert_eq!(r.pay(0.5, Outcome::Success), 2.25);
        assert_eq!(r.pay(0.5, Outcome::Collision), -3.0);
    }
}
