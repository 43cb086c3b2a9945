//! A per-step trace of one episode, for replaying it (`templar view`).
//!
//! The episode loop records it only when [`crate::episode::EpisodeOptions::record_trace`] is on;
//! then, after each `act`, it asks the controller to [`Controller::explain`] its choice. Off (as
//! in `eval`), nothing is recorded and `explain` is never called, so evaluation costs nothing.
//!
//! [`Controller::explain`]: crate::episode::Controller::explain

use glam::Vec2;
use serde::{Deserialize, Serialize};
use templar::context::Identification;
use templar::library::CapabilityLibrary;

use crate::agents::capability::AgentCounters;
use crate::dynamics::CollisionCause;
use crate::episode::Action;
use crate::ring::PREDICATES;

/// Why a step counted as a collision ([`CollisionCause`], serialisable).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Collision {
    /// The move was blocked by a wall.
    Wall,
    /// The move was blocked by an obstacle: the agent drove into it.
    OwnMove,
    /// The move was free but an obstacle moved into the agent.
    Struck,
}

impl From<CollisionCause> for Collision {
    fn from(cause: CollisionCause) -> Self {
        match cause {
            CollisionCause::Wall => Self::Wall,
            CollisionCause::Obstacle => Self::OwnMove,
            CollisionCause::Struck => Self::Struck,
        }
    }
}

/// How a capability-driven controller chose its action at one step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    /// The final capability: the goal in sight, straight at it.
    Final,
    /// No capability applied (or the watchdog fired): along the guidance directly.
    Fallback,
    /// One capability.
    Capability,
    /// A blend of the capabilities of a simplex (complex agent).
    Simplex,
}

impl Mode {
    /// The mode of the step that moved the counters from `before` to `after`; `chosen` is the
    /// number of capabilities executed.
    pub fn between(before: AgentCounters, after: AgentCounters, chosen: usize) -> Self {
        if after.final_steps > before.final_steps {
            Self::Final
        } else if after.fallback_steps > before.fallback_steps || chosen == 0 {
            Self::Fallback
        } else if after.simplex_steps > before.simplex_steps {
            Self::Simplex
        } else {
            Self::Capability
        }
    }
}

/// A capability applicable in the identified context (eq. 3).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Applicable {
    /// Its index in the library.
    pub capability: usize,
    /// The world predicate it serves here (0 = East, counter-clockwise).
    pub predicate: usize,
    /// Its failure probability `delta`.
    pub delta: f64,
}

/// What a capability-driven controller perceived and chose at one step.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Decision {
    /// How the action was chosen.
    pub mode: Mode,
    /// The identified context (eq. 2), unless the step never identified one.
    pub identification: Option<Identification>,
    /// The capabilities applicable in that context, one per served world predicate.
    pub applicable: Vec<Applicable>,
    /// The capabilities executed (one, or a simplex's members); empty otherwise.
    pub chosen: Vec<usize>,
}

/// The last step's identification and choice, kept by a controller for
/// [`crate::episode::Controller::explain`]: two stores per step, so it costs nothing measurable
/// when nobody asks.
#[derive(Debug, Clone, Default)]
pub struct DecisionMemo {
    /// The step's identification, if any.
    pub identification: Option<Identification>,
    /// The capabilities executed.
    pub chosen: Vec<usize>,
    /// The controller's counters before the step.
    pub before: AgentCounters,
}

impl DecisionMemo {
    /// Forgets the previous step; `counters` are the controller's before this one.
    pub fn start(&mut self, counters: AgentCounters) {
        self.identification = None;
        self.chosen.clear();
        self.before = counters;
    }

    /// The decision, given the controller's counters `after` the step, with the applicable
    /// capabilities looked up in `library` now.
    pub fn decision(&self, library: &CapabilityLibrary, after: AgentCounters) -> Decision {
        let group = library.contexts.group();
        let applicable = self
            .identification
            .iter()
            .flat_map(|id| {
                (0..PREDICATES).filter_map(move |p| {
                    let c = library.capabilities.serving(id, p, group)?;
                    let delta = library.capabilities.get(c).map_or(1.0, |c| c.delta());
                    Some(Applicable {
                        capability: c,
                        predicate: p,
                        delta,
                    })
                })
            })
            .collect();
        Decision {
            mode: Mode::between(self.before, after, self.chosen.len()),
            identification: self.identification,
            applicable,
            chosen: self.chosen.clone(),
        }
    }
}

/// One step of an episode: the state the controller saw and what followed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TraceStep {
    /// The agent's position when it acted.
    pub position: Vec2,
    /// The obstacles' centres when it acted (the scan saw them there).
    pub obstacles: Vec<Vec2>,
    /// The scan: normalised ranges, ray `i` at `2 pi i / n` from East.
    pub ranges: Vec<f32>,
    /// The command.
    pub action: Action,
    /// Why the step counted as a collision, if it did.
    pub collision: Option<Collision>,
    /// The controller's explanation, if it gives one.
    pub decision: Option<Decision>,
}

/// The trace of one episode: one [`TraceStep`] per step taken; the final position is the
/// record's trajectory's last point, or [`Trace::end`].
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Trace {
    /// The steps, in order.
    pub steps: Vec<TraceStep>,
    /// The agent's position after the last step.
    pub end: Vec2,
    /// The obstacles' centres after the last step.
    pub end_obstacles: Vec<Vec2>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mode_follows_the_counters() {
        let before = AgentCounters::default();
        let mut after = before;
        assert_eq!(Mode::between(before, after, 1), Mode::Capability);
        assert_eq!(Mode::between(before, after, 0), Mode::Fallback);
        after.simplex_steps += 1;
        assert_eq!(Mode::between(before, after, 2), Mode::Simplex);
        after.final_steps += 1;
        assert_eq!(Mode::between(before, after, 0), Mode::Final);
    }
}
