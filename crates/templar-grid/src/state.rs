//! The fine state of a capability inside its landmark: which of the four neighbouring cells
//! are blocked (wall or obstacle), read in the landmark's canonical frame.
//!
//! The landmark is the context; inside it, what decides whether a move of one cell succeeds
//! now is whether that cell is blocked. The nearest GNG fine unit (the default state) aliases
//! patches that differ in exactly that cell (a landmark has about eight units for 25 binary
//! cells): on 200 test worlds the capability agent on units alone moved into walls 267 times
//! and waited 844 steps in one state whose training patches mostly had its West cell blocked
//! while the test patch had it free. Units x neighbours (8 x 16 states) is too sparse for 300
//! learning rollouts of at most 6 steps (single-sample values: a blocked move valued 0.98
//! after one slip succeeded). Numbers: BENCHMARKS.md, "Grid domain: the capability agent".

use templar::context::{ContextError, ContextSet};

use crate::agent::MOVES;
use crate::map::DIRECTIONS;
use crate::patch;

/// Blocked-neighbour patterns: one bit per move.
pub const NEIGHBOURHOODS: usize = 1 << MOVES;

/// Size of every landmark's fine state space.
pub const FINE_STATES: usize = NEIGHBOURHOODS;

/// The fine state of world patch `observation` in `landmark` read through group element
/// `element`: bit `g.k` set when the world neighbour along move `k` is blocked (so bit `k~`
/// is the canonical move `k~`). Errors as [`ContextSet::fine_state_in`] (landmark, element
/// or dimension out of range).
pub fn fine_state(
    contexts: &ContextSet,
    landmark: usize,
    element: usize,
    observation: &[f32],
) -> Result<usize, ContextError> {
    contexts.fine_state_in(landmark, element, observation)?;
    let group = contexts.group();
    let mut bits = 0;
    for (k, d) in DIRECTIONS.iter().enumerate() {
        let blocked = observation.get(patch::index(*d)).is_some_and(|&v| v > 0.5);
        // fine_state_in checked the element, and the group acts on the moves.
        if let (true, Some(canonical)) = (blocked, group.act_action(element, k)) {
            bits |= 1 << canonical;
        }
    }
    Ok(bits)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::patch::{DIM, group, index};
    use templar::context::RawLandmark;

    /// One landmark with two fine units (open, a wall to the East) under D4.
    fn contexts() -> ContextSet {
        let open = vec![0.0; DIM];
        let mut east = vec![0.0; DIM];
        east[index((1, 0))] = 1.0;
        let raw = vec![RawLandmark {
            prototype: open.clone(),
            fine: vec![open, east],
            units: vec![0, 1],
            samples: 10,
        }];
        ContextSet::build(raw, group().unwrap(), 0.05).unwrap()
    }

    #[test]
    fn the_state_is_the_canonical_blocked_neighbours() {
        let contexts = contexts();
        let mut north = [0.0; DIM];
        north[index((0, 1))] = 1.0;
        let identity = contexts.group().find("identity").unwrap();
        // Under the identity, North blocked is bit 1.
        assert_eq!(fine_state(&contexts, 0, identity, &north).unwrap(), 0b0010);
        // A quarter turn maps world North to canonical West (bit 2).
        let rot90 = contexts.group().find("rot90").unwrap();
        assert_eq!(fine_state(&contexts, 0, rot90, &north).unwrap(), 0b0100);
        assert!(fine_state(&contexts, 3, identity, &north).is_err());
        assert!(fine_state(&contexts, 0, identity, &north[..3]).is_err());
    }

    #[test]
    fn the_bits_are_the_blocked_neighbours_of_the_canonical_patch() {
        let contexts = contexts();
        let group = contexts.group();
        for pattern in 0..NEIGHBOURHOODS {
            let mut world = [0.0; DIM];
            for (k, d) in DIRECTIONS.iter().enumerate() {
                if pattern & (1 << k) != 0 {
                    world[index(*d)] = 1.0;
                }
            }
            for g in 0..group.len() {
                let mut canonical = [0.0; DIM];
                group.act_observation(g, &world, &mut canonical).unwrap();
                let expected = DIRECTIONS
                    .iter()
                    .enumerate()
                    .filter(|(_, d)| canonical[index(**d)] > 0.5)
                    .fold(0, |bits, (k, _)| bits | 1 << k);
                let state = fine_state(&contexts, 0, g, &world).unwrap();
                assert_eq!(
                    state % NEIGHBOURHOODS,
                    expected,
                    "pattern {pattern} element {g}"
                );
            }
        }
    }
}
