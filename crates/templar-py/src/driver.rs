//! The state behind one environment: the spec, the reward, the current [`Episode`], which
//! world comes next, and the actions taken so far (an episode is replayed from them to restore
//! a pickled environment exactly: everything else follows from the world's seed).

use templar_nav::actions::Action;
use templar_nav::spec::NavSpec;

use crate::episode::{Episode, PlannedWorld, Reward, Transition};
use crate::worlds::{WorldSource, WorldSourceError, planned_world};

/// The world seed of the `k`-th episode after a reset with seed `base`: episode 0 and every
/// later one draw from the same reset seed, so a seeded environment visits the same worlds.
pub fn episode_world_seed(base: u64, k: u64) -> u64 {
    templar::seed::mix(base, k)
}

/// Why a step could not be taken.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StepError {
    /// No episode is running: `reset` first, or again after the episode ended.
    #[error("the episode is over or was never started: call reset()")]
    NeedsReset,
    /// A discrete action outside `0..17`.
    #[error("action {0} is out of range: accepted 0..=16 (16 headings, then wait)")]
    Action(i64),
}

/// One environment's state.
#[derive(Debug, Clone)]
pub struct Driver {
    nav: NavSpec,
    reward: Reward,
    step_cap: Option<usize>,
    episode: Option<Episode>,
    source: Option<WorldSource>,
    actions: Vec<Action>,
    /// The last world planned, reused when the same world comes again (fixed-world training).
    cache: Option<(WorldSource, PlannedWorld)>,
}

impl Driver {
    /// A driver with no episode yet.
    pub fn new(nav: NavSpec, reward: Reward, step_cap: Option<usize>) -> Self {
        Self {
            nav,
            reward,
            step_cap,
            episode: None,
            source: None,
            actions: Vec::new(),
            cache: None,
        }
    }

    /// The domain spec.
    pub fn nav(&self) -> &NavSpec {
        &self.nav
    }

    /// The reward.
    pub fn reward(&self) -> Reward {
        self.reward
    }

    /// The step cap override.
    pub fn step_cap(&self) -> Option<usize> {
        self.step_cap
    }

    /// Starts a new episode in the world of `source`.
    pub fn reset(&mut self, source: WorldSource) -> Result<(), WorldSourceError> {
        let world = match &self.cache {
            Some((cached, world)) if *cached == source => world.clone(),
            _ => {
                let world = planned_world(&self.nav, &source)?;
                self.cache = Some((source.clone(), world.clone()));
                world
            }
        };
        self.episode = Some(Episode::new(&self.nav, world, self.reward, self.step_cap));
        self.source = Some(source);
        self.actions.clear();
        Ok(())
    }

    /// One step; the episode stays readable after it ends, but takes no further step.
    pub fn step(&mut self, action: Action) -> Result<Transition, StepError> {
        let episode = self.episode.as_mut().ok_or(StepError::NeedsReset)?;
        if episode.is_over() {
            return Err(StepError::NeedsReset);
        }
        self.actions.push(action);
        Ok(episode.step(action))
    }

    /// The current episode.
    pub fn episode(&self) -> Option<&Episode> {
        self.episode.as_ref()
    }

    /// The world of the current episode and the actions taken in it: enough to rebuild it.
    pub fn history(&self) -> Option<(&WorldSource, &[Action])> {
        Some((self.source.as_ref()?, &self.actions))
    }

    /// Rebuilds an episode from its [`Driver::history`].
    pub fn replay(
        &mut self,
        source: WorldSource,
        actions: &[Action],
    ) -> Result<(), WorldSourceError> {
        self.reset(source)?;
        for &action in actions {
            // A history comes from a driver that took these steps, so none is refused.
            if self.step(action).is_err() {
                break;
            }
        }
        Ok(())
    }
}

/// The command of discrete action `a` (`0..16` headings, `16` wait), or an error.
pub fn discrete_action(a: i64) -> Result<Action, StepError> {
    let index = usize::try_from(a)
        .ok()
        .filter(|&i| i < templar_nav::actions::ACTIONS)
        .ok_or(StepError::Action(a))?;
    Ok(templar_nav::actions::command(index))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_replayed_episode_is_the_same_episode() {
        let mut a = Driver::new(NavSpec::default(), Reward::default(), None);
        a.reset(WorldSource::Seed(episode_world_seed(1, 0)))
            .unwrap();
        for k in 0..30 {
            a.step(discrete_action(k % 17).unwrap()).unwrap();
        }
        let (source, actions) = a.history().unwrap();
        let mut b = Driver::new(NavSpec::default(), Reward::default(), None);
        b.replay(source.clone(), actions).unwrap();
        let (ea, eb) = (a.episode().unwrap(), b.episode().unwrap());
        assert_eq!(ea.trajectory(), eb.trajectory());
        assert_eq!(ea.obstacles(), eb.obstacles());
        let mut next = [a.clone(), b];
        let steps: Vec<_> = next
            .iter_mut()
            .map(|d| d.step(discrete_action(3).unwrap()).unwrap())
            .collect();
        assert_eq!(
            steps[0], steps[1],
            "the noise stream continues where it was"
        );
    }

    #[test]
    fn out_of_range_actions_and_steps_without_reset_are_refused() {
        assert_eq!(discrete_action(17), Err(StepError::Action(17)));
        assert_eq!(discrete_action(-1), Err(StepError::Action(-1)));
        let mut d = Driver::new(NavSpec::default(), Reward::default(), Some(2));
        assert_eq!(
            d.step(discrete_action(0).unwrap()),
            Err(StepError::NeedsReset)
        );
        d.reset(WorldSource::Seed(3)).unwrap();
        d.step(discrete_action(16).unwrap()).unwrap();
        assert!(d.step(discrete_action(16).unwrap()).unwrap().truncated);
        assert_eq!(
            d.step(discrete_action(16).unwrap()),
            Err(StepError::NeedsReset)
        );
    }
}
