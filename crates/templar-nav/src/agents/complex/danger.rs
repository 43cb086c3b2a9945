//! The complex agent at a danger state: the learned action values decide which moves are safe.
//!
//! The policies' fine states include the danger states of [`crate::motion`] (the octant of the
//! nearest approaching obstacle, and whether it is near), learned among moving obstacles where a
//! collision pays [`crate::training::COLLISION_PENALTY`] and ends the rollout. So at a danger
//! state `Q_i(s, a)` of a member falls well below its best where the move tends to collide
//! (a collision forgoes about 2 in return: the penalty, and the progress and bonus of
//! continuing). The agent takes, among the moves every member rates within a margin of its
//! best, the one of most progress along the desired direction: what was learned says which
//! moves are safe, the plan says which of them to prefer.

use templar::policy::TabularPolicy;

use crate::actions::WAIT;

/// The canonical move (never [`WAIT`]) of most `progress` among those each of `members` rates
/// at `state` within `margin` of its best action value (a member without the state rates every
/// action alike); ties to the lowest action. `None` when no move qualifies (a member's only
/// good action is waiting).
pub(super) fn learned_safe_move(
    members: &[(&TabularPolicy, f32)],
    state: usize,
    margin: f32,
    progress: impl Fn(usize) -> f32,
) -> Option<usize> {
    let actions = members.first().map_or(0, |(policy, _)| policy.actions());
    let safe = |a: usize| {
        members.iter().all(|&(policy, _)| {
            policy.get(state).is_none_or(|values| {
                let best = values.iter().copied().fold(f32::NEG_INFINITY, f32::max);
                values.get(a).is_some_and(|&v| v >= best - margin)
            })
        })
    };
    let mut chosen: Option<(usize, f32)> = None;
    for a in (0..actions).filter(|&a| a != WAIT && safe(a)) {
        let p = progress(a);
        if chosen.is_none_or(|(_, best)| p > best) {
            chosen = Some((a, p));
        }
    }
    chosen.map(|(a, _)| a)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::actions::ACTIONS;

    /// A one-state policy with `q[a]` at its only state.
    fn policy(q: [f32; ACTIONS]) -> TabularPolicy {
        TabularPolicy::from_table(1, ACTIONS, q.to_vec()).unwrap()
    }

    #[test]
    fn the_safe_move_of_most_progress_is_taken_and_a_low_rated_one_never() {
        // Progress: action 0 most, then 1, 2, ...; the member rates 0 and 1 low (they collide).
        let progress = |a: usize| -(a as f32);
        let mut q = [1.0; ACTIONS];
        q[0] = -0.5;
        q[1] = 0.7;
        let p = policy(q);
        assert_eq!(learned_safe_move(&[(&p, 1.0)], 0, 0.2, progress), Some(2));
        // A wider margin admits action 1, not the colliding 0.
        assert_eq!(learned_safe_move(&[(&p, 1.0)], 0, 0.35, progress), Some(1));
    }

    #[test]
    fn every_member_must_rate_the_move_safe_and_waiting_is_never_chosen() {
        let progress = |a: usize| -(a as f32);
        let mut first = [1.0; ACTIONS];
        first[0] = 0.0;
        let mut second = [1.0; ACTIONS];
        second[1] = 0.0;
        let (a, b) = (policy(first), policy(second));
        assert_eq!(
            learned_safe_move(&[(&a, 0.5), (&b, 0.5)], 0, 0.2, progress),
            Some(2)
        );
        // Only waiting is rated well: no move qualifies.
        let mut wait_only = [0.0; ACTIONS];
        wait_only[WAIT] = 1.0;
        let w = policy(wait_only);
        assert_eq!(learned_safe_move(&[(&w, 1.0)], 0, 0.2, progress), None);
    }
}
