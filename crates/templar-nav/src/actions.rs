//! The agent's actions: 16 evenly spaced headings and wait, as indices (what policies choose)
//! and as commands (what the dynamics execute). A leaf module: everything that moves the agent
//! or reasons about headings depends on it, it depends on nothing of the crate.
//!
//! ```
//! use templar_nav::actions::{WAIT, command, heading_vector};
//! assert_eq!(command(WAIT).speed, 0.0);
//! assert!((heading_vector(4) - glam::Vec2::Y).length() < 1e-6);
//! ```

use glam::Vec2;
use serde::{Deserialize, Serialize};

/// Number of movement headings, evenly spaced, heading `k` at `2 pi k / 16`.
pub const HEADINGS: usize = 16;
/// The action index of waiting (speed 0); fixed by every symmetry.
pub const WAIT: usize = 16;
/// Number of actions: the headings and wait.
pub const ACTIONS: usize = HEADINGS + 1;

/// A command: a world-frame heading and a speed as a fraction of the full step.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Action {
    /// Heading in radians, counter-clockwise from East.
    pub heading: f32,
    /// Fraction of the full step length, in [0, 1].
    pub speed: f32,
}

/// The command of action index `a`: heading `2 pi a / 16` at full speed, or standing still
/// for [`WAIT`] (and beyond).
pub fn command(a: usize) -> Action {
    if a >= HEADINGS {
        Action {
            heading: 0.0,
            speed: 0.0,
        }
    } else {
        Action {
            heading: std::f32::consts::TAU * a as f32 / HEADINGS as f32,
            speed: 1.0,
        }
    }
}

/// The unit vector of heading `k` (`2 pi k / 16` from East); zero for [`WAIT`] and beyond.
pub fn heading_vector(k: usize) -> Vec2 {
    if k >= HEADINGS {
        return Vec2::ZERO;
    }
    Vec2::from_angle(std::f32::consts::TAU * k as f32 / HEADINGS as f32)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn commands_point_along_their_heading_vectors() {
        for a in 0..HEADINGS {
            let c = command(a);
            assert_eq!(c.speed, 1.0);
            assert!((Vec2::from_angle(c.heading) - heading_vector(a)).length() < 1e-6);
        }
        assert_eq!(command(WAIT).speed, 0.0);
        assert_eq!(heading_vector(WAIT), Vec2::ZERO);
    }
}
