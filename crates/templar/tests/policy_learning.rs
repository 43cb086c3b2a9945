//! Q-learning on small synthetic MDPs written here: the learned policy must reach the goal and
//! beat a random policy, and the Q-values of a two-armed choice must come out in the right order.

use rand::{Rng, RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;
use templar::policy::{
    LocalTask, ModelBased, ModelBasedParams, PolicyLearner, QLearning, Step, evaluate,
    evaluate_greedy,
};

/// A 6 x 6 grid with a pit row: start in the left column, goal in the top-right corner, cells
/// (1..5, 2) are pits that end the rollout in failure. Actions E, N, W, S; 10% of moves slip to
/// a random direction, so the dynamics are stochastic and unknown to the learner.
struct PitGrid {
    x: i32,
    y: i32,
}

const SIZE: i32 = 6;

impl PitGrid {
    fn id(&self) -> usize {
        (self.y * SIZE + self.x) as usize
    }
}

impl LocalTask for PitGrid {
    fn states(&self) -> usize {
        (SIZE * SIZE) as usize
    }
    fn actions(&self) -> usize {
        4
    }
    fn reset(&mut self, rng: &mut dyn RngCore) -> Option<usize> {
        self.x = 0;
        self.y = rng.random_range(0..SIZE);
        Some(self.id())
    }
    fn step(&mut self, action: usize, rng: &mut dyn RngCore) -> Step {
        let action = if rng.random::<f32>() < 0.1 {
            rng.random_range(0..4)
        } else {
            action
        };
        let (dx, dy) = [(1, 0), (0, 1), (-1, 0), (0, -1)][action];
        self.x = (self.x + dx).clamp(0, SIZE - 1);
        self.y = (self.y + dy).clamp(0, SIZE - 1);
        let pit = self.y == 2 && (1..5).contains(&self.x);
        let goal = self.x == SIZE - 1 && self.y == SIZE - 1;
        Step {
            state: self.id(),
            reward: if goal {
                1.0
            } else if pit {
                -1.0
            } else {
                -0.01
            },
            done: goal || pit,
            success: goal,
        }
    }
}

#[test]
fn learned_policy_reaches_the_goal_and_beats_a_random_policy() {
    let mut task = PitGrid { x: 0, y: 0 };
    let learner = QLearning::default()
        .episodes(3000)
        .max_steps(60)
        .epsilon(0.3, 0.01);
    let learned = learner
        .learn(&mut task, &mut ChaCha8Rng::seed_from_u64(7))
        .unwrap();
    assert_eq!(learned.stats.episodes, 3000);
    assert!(learned.stats.successes > 0);

    let learned_rate = evaluate_greedy(
        &learned.policy,
        &mut task,
        500,
        60,
        &mut ChaCha8Rng::seed_from_u64(99),
    )
    .unwrap();
    let random_rate = evaluate(
        &mut task,
        &mut |_, rng| rng.random_range(0..4),
        500,
        60,
        &mut ChaCha8Rng::seed_from_u64(99),
    )
    .unwrap();
    assert_eq!(learned_rate.trials, 500);
    assert!(
        learned_rate.success_rate() > 0.85,
        "learned {learned_rate:?}"
    );
    assert!(random_rate.success_rate() < 0.2, "random {random_rate:?}");
}

#[test]
fn model_based_learning_reaches_the_goal_from_fewer_rollouts() {
    let mut task = PitGrid { x: 0, y: 0 };
    let learner: &dyn PolicyLearner = &ModelBased {
        max_steps: 60,
        params: ModelBasedParams::default().episodes(300),
    };
    let learned = learner
        .learn(&mut task, &mut ChaCha8Rng::seed_from_u64(7))
        .unwrap();
    let rate = evaluate_greedy(
        &learned.policy,
        &mut task,
        500,
        60,
        &mut ChaCha8Rng::seed_from_u64(99),
    )
    .unwrap();
    assert!(rate.success_rate() > 0.85, "model-based {rate:?}");
    // The greedy action next to the pit row, at (1, 3), is not South into the pit (action 3).
    assert_ne!(learned.policy.greedy(3 * 6 + 1), 3);
}

#[test]
fn learning_is_deterministic_under_a_seed() {
    let learner = QLearning::default().episodes(300).max_steps(40);
    let a = learner
        .learn(
            &mut PitGrid { x: 0, y: 0 },
            &mut ChaCha8Rng::seed_from_u64(3),
        )
        .unwrap();
    let b = learner
        .learn(
            &mut PitGrid { x: 0, y: 0 },
            &mut ChaCha8Rng::seed_from_u64(3),
        )
        .unwrap();
    assert_eq!(a, b);
}

/// One state, two arms ending the rollout: arm 0 pays 0.2, arm 1 pays 0.8 with probability 0.5
/// (mean 0.4), arm 2 pays nothing.
struct ThreeArms;

impl LocalTask for ThreeArms {
    fn states(&self) -> usize {
        1
    }
    fn actions(&self) -> usize {
        3
    }
    fn reset(&mut self, _rng: &mut dyn RngCore) -> Option<usize> {
        Some(0)
    }
    fn step(&mut self, action: usize, rng: &mut dyn RngCore) -> Step {
        let reward = match action {
            0 => 0.2,
            1 if rng.random::<bool>() => 0.8,
            _ => 0.0,
        };
        Step {
            state: 0,
            reward,
            done: true,
            success: reward > 0.0,
        }
    }
}

#[test]
fn q_values_order_the_arms_by_mean_reward() {
    let learner = QLearning::default()
        .episodes(4000)
        .alpha(0.02)
        .epsilon(1.0, 1.0)
        .initial_q(0.0);
    let learned = learner
        .learn(&mut ThreeArms, &mut ChaCha8Rng::seed_from_u64(11))
        .unwrap();
    let q = learned.policy.values(0);
    assert!(q[1] > q[0] && q[0] > q[2], "{q:?}");
    assert!(
        (q[0] - 0.2).abs() < 0.02 && (q[1] - 0.4).abs() < 0.1,
        "{q:?}"
    );
    assert_eq!(learned.policy.greedy(0), 1);
}

/// A task with no start anywhere.
struct Nowhere;

impl LocalTask for Nowhere {
    fn states(&self) -> usize {
        1
    }
    fn actions(&self) -> usize {
        1
    }
    fn reset(&mut self, _rng: &mut dyn RngCore) -> Option<usize> {
        None
    }
    fn step(&mut self, _action: usize, _rng: &mut dyn RngCore) -> Step {
        unreachable!("never started")
    }
}

#[test]
fn a_task_without_starts_is_an_error_not_a_panic() {
    let res = QLearning::default()
        .episodes(5)
        .learn(&mut Nowhere, &mut ChaCha8Rng::seed_from_u64(0));
    assert_eq!(res, Err(templar::policy::LearnError::NoStart(5)));
}
