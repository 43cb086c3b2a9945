//! The complex agent at a danger state: the learned action values weighed against the plan.
//!
//! The policies' fine states include the danger states of [`crate::motion`] (the octant of the
//! nearest approaching obstacle, and whether it is near), learned among moving obstacles where a
//! collision pays [`templar::train::Reward::collision_penalty`] and ends the rollout. So at a danger
//! state a member's `Q_i(s, a)` falls well below its best where the move tends to collide (a
//! collision forgoes about 2 in return: the penalty, and the progress and bonus of continuing).
//! The agent takes the move maximising the learned values of the capabilities applicable in
//! the context (whatever their predicates, they share the danger states) plus a weight times
//! its progress along the plan's desired direction: what was learned says which moves are safe,
//! the plan says which of the safe ones to prefer.

use templar::policy::TabularPolicy;

use crate::actions::WAIT;

/// The canonical move (never [`WAIT`] unless `may_wait`: measured, waiting where an obstacle
/// approaches gets the agent struck, unless a learned contact risk rates it) maximising `sum_i w_i Q_i(state, a) / sum_i w_i + bonus(a)` (the plan's
/// progress, less any learned contact risk) over `members` `(policy, w_i)` among the moves the first of `opens` that
/// admits any admits (every move if none does); a member without the state adds nothing. Ties
/// to the lowest action; `None` without members.
pub(super) fn learned_move(
    members: &[(&TabularPolicy, f32)],
    state: usize,
    bonus: impl Fn(usize) -> f32,
    opens: &[&dyn Fn(usize) -> bool],
    may_wait: bool,
) -> Option<usize> {
    let actions = members.first()?.0.actions();
    let total: f32 = members
        .iter()
        .map(|&(_, w)| w)
        .sum::<f32>()
        .max(f32::EPSILON);
    let score = |a: usize| {
        let learned: f32 = members
            .iter()
            .filter_map(|&(policy, w)| policy.get(state).and_then(|v| v.get(a)).map(|&q| w * q))
            .sum();
        learned / total + bonus(a)
    };
    let best = |admit: &dyn Fn(usize) -> bool| {
        let mut chosen: Option<(usize, f32)> = None;
        for a in (0..actions).filter(|&a| (may_wait || a != WAIT) && admit(a)) {
            let s = score(a);
            if chosen.is_none_or(|(_, best)| s > best) {
                chosen = Some((a, s));
            }
        }
        chosen.map(|(a, _)| a)
    };
    opens
        .iter()
        .find_map(|open| best(open))
        .or_else(|| best(&|_| true))
}

/// The move of most `progress` among the `actions` that `safe` admits, ties to the lower
/// `risk`, then to the lowest action; `None` if it admits none.
pub(super) fn nearest_safe(
    actions: usize,
    progress: impl Fn(usize) -> f32,
    risk: &[f32],
    safe: &dyn Fn(usize) -> bool,
) -> Option<usize> {
    let mut chosen: Option<(usize, f32, f32)> = None;
    for a in (0..actions).filter(|&a| safe(a)) {
        let (p, r) = (progress(a), risk.get(a).copied().unwrap_or(1.0));
        if chosen.is_none_or(|(_, bp, br)| p > bp || (p == bp && r < br)) {
            chosen = Some((a, p, r));
        }
    }
    chosen.map(|(a, _, _)| a)
}

/// [`nearest_safe`] among the moves `roomy` admits too (their disc clears the walls with a
/// margin, so that the heading noise does not take them into a wall they just pass), or among
/// all that `safe` admits if none of them is roomy.
pub(super) fn nearest_roomy(
    actions: usize,
    progress: impl Fn(usize) -> f32,
    risk: &[f32],
    safe: &dyn Fn(usize) -> bool,
    roomy: &dyn Fn(usize) -> bool,
) -> Option<usize> {
    nearest_safe(actions, &progress, risk, &|a| safe(a) && roomy(a))
        .or_else(|| nearest_safe(actions, &progress, risk, safe))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::actions::ACTIONS;

    /// A one-state policy with `q[a]` at its only state.
    fn policy(q: [f32; ACTIONS]) -> TabularPolicy {
        TabularPolicy::from_table(1, ACTIONS, q.to_vec()).unwrap()
    }

    /// Progress 1.0 for action 0, 0.9 for 1, ...
    fn progress(a: usize) -> f32 {
        1.0 - 0.1 * a as f32
    }

    #[test]
    fn a_move_rated_as_colliding_yields_to_a_safe_one_unless_progress_weighs_more() {
        let mut q = [1.0; ACTIONS];
        q[0] = -0.5;
        q[1] = 0.2;
        let p = policy(q);
        // 0: -0.5 + 0.45, 1: 0.2 + 0.405, 2: 1.0 + 0.36 (3: 1.0 + 0.315).
        assert_eq!(
            learned_move(&[(&p, 1.0)], 0, |a| 0.45 * progress(a), &[], false),
            Some(2)
        );
        // Weighted ten times more, progress wins: 0: 9.5, 1: 9.2, 2: 9.0.
        assert_eq!(
            learned_move(&[(&p, 1.0)], 0, |a| 10.0 * progress(a), &[], false),
            Some(0)
        );
    }

    #[test]
    fn the_heavier_member_decides_and_waiting_is_never_chosen() {
        let mut east = [0.0; ACTIONS];
        east[3] = 1.0;
        east[WAIT] = 5.0;
        let mut north = [0.0; ACTIONS];
        north[5] = 1.0;
        let (e, n) = (policy(east), policy(north));
        let flat = |_: usize| 0.0;
        assert_eq!(
            learned_move(&[(&e, 0.7), (&n, 0.3)], 0, flat, &[], false),
            Some(3)
        );
        assert_eq!(
            learned_move(&[(&e, 0.3), (&n, 0.7)], 0, flat, &[], false),
            Some(5)
        );
        assert_eq!(learned_move(&[], 0, flat, &[], false), None);
    }

    #[test]
    fn a_closed_move_is_never_chosen_unless_every_move_is_closed() {
        let mut q = [0.0; ACTIONS];
        q[3] = 1.0;
        q[4] = 0.5;
        let p = policy(q);
        let flat = |_: usize| 0.0;
        assert_eq!(
            learned_move(&[(&p, 1.0)], 0, flat, &[&|a| a != 3], false),
            Some(4)
        );
        assert_eq!(
            learned_move(&[(&p, 1.0)], 0, flat, &[&|_| false], false),
            Some(3)
        );
        // The first filter admitting a move decides: 4 is closed by the first, so 3.
        assert_eq!(
            learned_move(&[(&p, 1.0)], 0, flat, &[&|_| false, &|a| a != 4], false),
            Some(3)
        );
        assert_eq!(
            learned_move(&[(&p, 1.0)], 0, flat, &[&|a| a == 5, &|a| a != 3], false),
            Some(5)
        );
    }

    #[test]
    fn the_safe_move_of_most_progress_is_taken_ties_to_the_less_risky() {
        let risk = [0.3, 0.05, 0.08, 0.01];
        let safe = |a: usize| risk[a] <= 0.1;
        let progress = [1.0, 0.5, 0.5, 0.2];
        assert_eq!(nearest_safe(4, |a| progress[a], &risk, &safe), Some(1));
        assert_eq!(
            nearest_safe(4, |a| progress[a], &risk, &|a| a >= 2),
            Some(2)
        );
        assert_eq!(nearest_safe(4, |a| progress[a], &risk, &|_| false), None);
    }

    #[test]
    fn a_safe_move_with_room_from_the_walls_comes_before_a_nearer_one_without() {
        let risk = [0.01, 0.05, 0.08, 0.3];
        let safe = |a: usize| risk[a] <= 0.1;
        let progress = [1.0, 0.7, 0.5, 0.9];
        // 0 passes a wall too closely: 1 is the nearest with room (3 has room but is unsafe).
        let roomy = |a: usize| a != 0;
        assert_eq!(
            nearest_roomy(4, |a| progress[a], &risk, &safe, &roomy),
            Some(1)
        );
        // No safe move has room: the nearest safe one.
        assert_eq!(
            nearest_roomy(4, |a| progress[a], &risk, &safe, &|a| a == 3),
            Some(0)
        );
        assert_eq!(
            nearest_roomy(4, |a| progress[a], &risk, &|_| false, &roomy),
            None
        );
    }
}
