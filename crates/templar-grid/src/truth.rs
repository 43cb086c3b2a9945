//! Ground truth for perception: the classes of 3x3 neighbourhoods up to D4.
//!
//! The 8 cells around a free centre take 2^8 = 256 occupancy patterns; up to the square's 8
//! symmetries they fall into 51 orbits (Burnside: (256 + 2 x 4 + 16 + 4 x 32) / 8). A person
//! names them by the four edge cells (N, E, S, W) first, as a few [`Class`]es:
//! open (nothing), outer corner (only diagonal cells: beside a convex corner or a door jamb),
//! wall, corner, corridor, dead end, enclosed. Both labellings are D4-invariant, like the
//! symmetry-reduced landmarks they are compared with.

use serde::Serialize;
use templar::symmetry::square::{ELEMENTS, lattice_map};

use crate::map::Cell;
use crate::patch;

/// The ring of 8 cells around the centre, bit `k` of a code is `RING[k]`.
pub const RING: [Cell; 8] = [
    (1, 0),
    (1, 1),
    (0, 1),
    (-1, 1),
    (-1, 0),
    (-1, -1),
    (0, -1),
    (1, -1),
];

/// Number of D4 orbits of 3x3 neighbourhoods.
pub const ORBITS: usize = 51;

/// A human name for a 3x3 neighbourhood up to D4, by its occupied edge cells.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
pub enum Class {
    /// Nothing occupied.
    Open,
    /// No edge cell, some diagonal cell occupied.
    OuterCorner,
    /// One edge cell.
    Wall,
    /// Two adjacent edge cells.
    Corner,
    /// Two opposite edge cells.
    Corridor,
    /// Three edge cells.
    DeadEnd,
    /// All four edge cells.
    Enclosed,
}

impl Class {
    /// Every class, in table order.
    pub const ALL: [Class; 7] = [
        Class::Open,
        Class::OuterCorner,
        Class::Wall,
        Class::Corner,
        Class::Corridor,
        Class::DeadEnd,
        Class::Enclosed,
    ];

    /// The class's name.
    pub fn name(self) -> &'static str {
        match self {
            Class::Open => "open",
            Class::OuterCorner => "outer corner",
            Class::Wall => "wall",
            Class::Corner => "corner",
            Class::Corridor => "corridor",
            Class::DeadEnd => "dead end",
            Class::Enclosed => "enclosed",
        }
    }

    /// The class of a neighbourhood code.
    pub fn of(code: u8) -> Class {
        let bit = |k: usize| code >> k & 1 == 1;
        // Edge cells are the even ring positions: E, N, W, S.
        let edges = [bit(0), bit(2), bit(4), bit(6)];
        match edges.iter().filter(|&&e| e).count() {
            0 if code == 0 => Class::Open,
            0 => Class::OuterCorner,
            1 => Class::Wall,
            2 if edges[0] == edges[2] => Class::Corridor,
            2 => Class::Corner,
            3 => Class::DeadEnd,
            _ => Class::Enclosed,
        }
    }

    /// Its index in [`Class::ALL`].
    pub fn index(self) -> usize {
        self as usize
    }
}

/// The 3x3 neighbourhood code of a 5x5 patch: bit `k` set when `RING[k]` is occupied (> 0.5).
pub fn code(patch: &[f32]) -> u8 {
    RING.iter().enumerate().fold(0, |code, (k, &c)| {
        let occupied = patch.get(patch::index(c)).is_some_and(|&v| v > 0.5);
        code | u8::from(occupied) << k
    })
}

/// The image of a code under the D4 element `(quarter_turns, mirrored)`.
pub fn act(code: u8, quarter_turns: usize, mirrored: bool) -> u8 {
    RING.iter().enumerate().fold(0, |image, (k, &c)| {
        let target = lattice_map(c, quarter_turns, mirrored);
        let j = RING.iter().position(|&r| r == target).unwrap_or(k);
        image | (code >> k & 1) << j
    })
}

/// The orbit's representative: the smallest code among the 8 images.
pub fn canonical(code: u8) -> u8 {
    ELEMENTS
        .iter()
        .map(|&(_, turns, mirrored)| act(code, turns, mirrored))
        .min()
        .unwrap_or(code)
}

/// The orbit representatives, ascending: [`ORBITS`] of them.
pub fn orbits() -> Vec<u8> {
    let mut reps: Vec<u8> = (0..=u8::MAX).map(canonical).collect();
    reps.sort_unstable();
    reps.dedup();
    reps
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn there_are_51_orbits_as_burnside_counts() {
        assert_eq!(orbits().len(), ORBITS);
    }

    #[test]
    fn orbits_per_class_match_the_hand_count() {
        // Corner cells up to each class's stabiliser (counted by hand, Burnside on the
        // corners): open 1, outer corner 6 - 1, wall 10, corner 12, corridor 7, dead end 10,
        // enclosed 6.
        let mut per_class = [0usize; 7];
        for rep in orbits() {
            per_class[Class::of(rep).index()] += 1;
        }
        assert_eq!(per_class, [1, 5, 10, 12, 7, 10, 6]);
    }

    #[test]
    fn classes_are_invariant_under_d4() {
        for code in 0..=u8::MAX {
            for &(name, turns, mirrored) in &ELEMENTS {
                let image = act(code, turns, mirrored);
                assert_eq!(Class::of(image), Class::of(code), "{name} {code:08b}");
                assert_eq!(canonical(image), canonical(code));
            }
        }
    }

    #[test]
    fn named_patterns_get_their_class() {
        let bits = |cells: &[Cell]| {
            cells.iter().fold(0u8, |c, cell| {
                c | 1 << RING.iter().position(|r| r == cell).unwrap()
            })
        };
        assert_eq!(Class::of(0), Class::Open);
        assert_eq!(Class::of(bits(&[(1, 1)])), Class::OuterCorner);
        assert_eq!(Class::of(bits(&[(0, 1), (1, 1), (-1, 1)])), Class::Wall);
        assert_eq!(Class::of(bits(&[(0, 1), (1, 0)])), Class::Corner);
        assert_eq!(Class::of(bits(&[(1, 0), (-1, 0)])), Class::Corridor);
        assert_eq!(Class::of(bits(&[(1, 0), (-1, 0), (0, 1)])), Class::DeadEnd);
        assert_eq!(Class::of(0b0101_0101), Class::Enclosed);
    }

    #[test]
    fn a_patch_code_reads_the_inner_ring() {
        let mut patch = [0.0; patch::DIM];
        patch[patch::index((0, 1))] = 1.0;
        patch[patch::index((2, 2))] = 1.0; // outer ring: not part of the code
        assert_eq!(code(&patch), 0b0000_0100);
    }
}
