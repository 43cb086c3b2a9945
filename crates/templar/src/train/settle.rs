//! Removing the learner's optimism from the executed policy.

use rand::RngCore;

use crate::policy::{LocalTask, PolicyError, Step, TabularPolicy};

/// Counts the (state, action) pairs a learner tried, so that the optimism it gave untried pairs
/// can be removed from the executed policy ([`settle_untried`]).
pub struct VisitCounting<'t, T: LocalTask> {
    task: &'t mut T,
    state: usize,
    /// `visits[s * actions + a]`: times action `a` was taken in state `s`.
    pub visits: Vec<u32>,
}

impl<'t, T: LocalTask> VisitCounting<'t, T> {
    /// Wraps `task` with zero counts.
    pub fn new(task: &'t mut T) -> Self {
        let n = task.states() * task.actions();
        Self {
            task,
            state: 0,
            visits: vec![0; n],
        }
    }
}

impl<T: LocalTask> LocalTask for VisitCounting<'_, T> {
    fn states(&self) -> usize {
        self.task.states()
    }

    fn actions(&self) -> usize {
        self.task.actions()
    }

    fn reset(&mut self, rng: &mut dyn RngCore) -> Option<usize> {
        let state = self.task.reset(rng)?;
        self.state = state;
        Some(state)
    }

    fn step(&mut self, action: usize, rng: &mut dyn RngCore) -> Step {
        let actions = self.task.actions();
        if let Some(v) = self.visits.get_mut(self.state * actions + action) {
            *v += 1;
        }
        let step = self.task.step(action, rng);
        self.state = step.state;
        step
    }
}

/// The executed policy of a learned table: the learner valued untried pairs optimistically (to
/// explore them), which would make the greedy policy try them in rarely visited states and
/// dominate the normalised blends of simplices. In a visited state an untried action is valued
/// as the worst tried one; an unvisited state gets `prior(a)` (the domain's action prior for
/// the capability's predicate), so its greedy action follows the prior.
///
/// `visits` must have one count per entry of `policy` (from [`VisitCounting`] of its task).
pub fn settle_untried(
    policy: &TabularPolicy,
    visits: &[u32],
    prior: impl Fn(usize) -> f32,
) -> Result<TabularPolicy, PolicyError> {
    let (states, actions) = (policy.states(), policy.actions());
    debug_assert_eq!(visits.len(), states * actions, "visits of another table");
    let mut table = policy.table().to_vec();
    for (s, row) in table.chunks_mut(actions.max(1)).enumerate().take(states) {
        let tried = |a: usize| visits.get(s * actions + a).is_some_and(|&v| v > 0);
        let worst = (0..actions)
            .filter(|&a| tried(a))
            .map(|a| row[a])
            .fold(f32::INFINITY, f32::min);
        for (a, v) in row.iter_mut().enumerate() {
            if tried(a) {
                continue;
            }
            *v = if worst.is_finite() { worst } else { prior(a) };
        }
    }
    // Same shape as a valid table; fails only on a non-finite prior.
    TabularPolicy::from_table(states, actions, table)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn untried_actions_take_the_worst_tried_value_or_the_prior_where_nothing_was_tried() {
        // 2 states x 3 actions, optimistic 9 where untried.
        let policy = TabularPolicy::from_table(2, 3, vec![0.5, 9.0, -0.25, 9.0, 9.0, 9.0]).unwrap();
        // State 0: actions 0 and 2 tried; state 1: nothing tried.
        let visits = [3, 0, 1, 0, 0, 0];
        let prior = [0.1, 0.7, -0.3];
        let settled = settle_untried(&policy, &visits, |a| prior[a]).unwrap();
        assert_eq!(settled.values(0), &[0.5, -0.25, -0.25]);
        assert_eq!(settled.values(1), &prior);
        assert_eq!(settled.greedy(1), 1);
    }

    #[test]
    fn a_non_finite_prior_is_an_error_not_a_table() {
        let policy = TabularPolicy::new(1, 2, 1.0).unwrap();
        assert!(settle_untried(&policy, &[0, 0], |_| f32::NAN).is_err());
    }
}
