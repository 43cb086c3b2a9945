//! The observation: the world-aligned occupancy of the agent's 5x5 neighbourhood, and the
//! square's group D4 acting on it, on the actions and on the predicates.
//!
//! Entry `(dy + 2) * 5 + (dx + 2)` is 1 when cell `agent + (dx, dy)` is wall (or outside the
//! map) or holds an obstacle, else 0; the centre is 1 only when an obstacle stands on the agent.
//! An element of D4 moves cell offset `v` to `g(v)` ([`templar::symmetry::square::lattice_map`]),
//! move `k` to the move along `g(DIRECTIONS[k])`, fixes wait, and maps predicates like moves.
//!
//! ```
//! use templar_grid::patch::{group, index, SIDE};
//! let d4 = group().unwrap();
//! let rot90 = d4.find("rot90").unwrap();
//! let mut east_wall = [0.0; SIDE * SIDE];
//! east_wall[index((1, 0))] = 1.0;
//! let mut out = [0.0; SIDE * SIDE];
//! d4.act_observation(rot90, &east_wall, &mut out).unwrap();
//! assert_eq!(out[index((0, 1))], 1.0); // the wall is now North
//! assert_eq!(d4.act_action(rot90, 0), Some(1)); // East -> North
//! ```

use templar::symmetry::square::{ELEMENTS, direction_map, lattice_map};
use templar::symmetry::{GroupElement, Permutation, SymmetryError, SymmetryGroup};

use crate::agent::{MOVES, PREDICATES, WAIT};
use crate::map::{Cell, Map};
use crate::obstacles::Obstacles;

/// Cells along a side of the patch.
pub const SIDE: usize = 5;
/// Largest offset from the centre.
pub const RADIUS: i32 = 2;
/// Entries of an observation.
pub const DIM: usize = SIDE * SIDE;

/// The entry of cell offset `(dx, dy)`, both in `-2..=2`.
pub fn index((dx, dy): Cell) -> usize {
    ((dy + RADIUS) as usize) * SIDE + (dx + RADIUS) as usize
}

/// The cell offset of entry `i < DIM`.
pub fn offset(i: usize) -> Cell {
    ((i % SIDE) as i32 - RADIUS, (i / SIDE) as i32 - RADIUS)
}

/// Writes the occupancy around `centre` into `out[..DIM]`.
pub fn observe(map: &Map, obstacles: &Obstacles, centre: Cell, out: &mut [f32]) {
    for (i, o) in out.iter_mut().enumerate().take(DIM) {
        let (dx, dy) = offset(i);
        let c = (centre.0 + dx, centre.1 + dy);
        let wall = (dx, dy) != (0, 0) && map.is_wall(c);
        *o = f32::from(u8::from(wall || obstacles.occupies(c)));
    }
}

/// D4 acting on patches, actions and predicates; element names as in
/// [`templar::symmetry::square::ELEMENTS`].
pub fn group() -> Result<SymmetryGroup, SymmetryError> {
    let elements = ELEMENTS
        .iter()
        .map(|&(name, turns, mirrored)| {
            let cells = (0..DIM)
                .map(|i| index(lattice_map(offset(i), turns, mirrored)))
                .collect();
            let mut actions = direction_map(MOVES, turns, mirrored);
            actions.push(WAIT);
            Ok(GroupElement::new(
                name,
                Permutation::new(cells)?,
                Permutation::new(actions)?,
                Permutation::new(direction_map(PREDICATES, turns, mirrored))?,
            ))
        })
        .collect::<Result<Vec<_>, SymmetryError>>()?;
    SymmetryGroup::from_elements(elements)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn index_and_offset_are_inverse() {
        for i in 0..DIM {
            assert_eq!(index(offset(i)), i);
        }
        assert_eq!(index((0, 0)), 12);
        assert_eq!(offset(0), (-2, -2));
    }
}
