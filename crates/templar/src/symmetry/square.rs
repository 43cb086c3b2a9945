//! The dihedral group of the square (D4, 8 elements) by its geometric action, for domains whose
//! observations, actions and predicates live on square-symmetric directions or lattices.
//!
//! Every element maps the angle `theta` to `r * 90° + s * theta` (a quarter-turn count `r`, and
//! `s = -1` for mirrors): on `n` evenly spaced directions that is the index map
//! `i -> r * n / 4 + s * i (mod n)` ([`direction_map`]), on lattice points the mirror
//! `(x, y) -> (x, -y)` followed by `r` quarter turns ([`lattice_map`]). A domain builds its
//! [`crate::symmetry::SymmetryGroup`] from [`ELEMENTS`] with the maps that fit its data.
//!
//! ```
//! use templar::symmetry::square::{direction_map, lattice_map, neighbour_pairs};
//! assert_eq!(direction_map(4, 1, false), vec![1, 2, 3, 0]); // East -> North, ...
//! assert_eq!(neighbour_pairs(4), vec![[0, 1], [1, 2], [2, 3], [3, 0]]);
//! assert_eq!(lattice_map((1, 0), 1, false), (0, 1));
//! assert_eq!(lattice_map((1, 2), 0, true), (1, -2));
//! ```

/// `(name, quarter turns, mirrored)`: the 8 elements as `theta -> r * 90° + s * theta`.
pub const ELEMENTS: [(&str, usize, bool); 8] = [
    ("identity", 0, false),
    ("rot90", 1, false),
    ("rot180", 2, false),
    ("rot270", 3, false),
    // theta -> -theta: reflection across the x axis (y -> -y).
    ("mirror-x", 0, true),
    // theta -> 90° - theta: reflection across the diagonal y = x.
    ("mirror-diagonal", 1, true),
    // theta -> 180° - theta: reflection across the y axis (x -> -x).
    ("mirror-y", 2, true),
    // theta -> 270° - theta: reflection across the anti-diagonal y = -x.
    ("mirror-antidiagonal", 3, true),
];

/// The index map of `i -> quarter_turns * n / 4 + s * i (mod n)` on `n` directions (`n` a
/// multiple of 4 for the map to be a symmetry; `i` at angle `i * 360° / n`).
pub fn direction_map(n: usize, quarter_turns: usize, mirrored: bool) -> Vec<usize> {
    let offset = quarter_turns * n / 4;
    (0..n)
        .map(|i| {
            let signed = if mirrored { (n - i) % n } else { i };
            (offset + signed) % n
        })
        .collect()
}

/// The image of lattice point `(x, y)` (x East, y North): mirrored across the x axis if
/// `mirrored`, then turned counter-clockwise by `quarter_turns` quarter turns.
pub fn lattice_map((x, y): (i32, i32), quarter_turns: usize, mirrored: bool) -> (i32, i32) {
    let mut p = if mirrored { (x, -y) } else { (x, y) };
    for _ in 0..quarter_turns % 4 {
        p = (-p.1, p.0);
    }
    p
}

/// Each of `n` directions (counter-clockwise order) with its counter-clockwise neighbour:
/// `[0, 1], [1, 2], ..., [n - 1, 0]` (the predicate pairs of adjacent directions, which may
/// hold together).
pub fn neighbour_pairs(n: usize) -> Vec<[usize; 2]> {
    (0..n).map(|i| [i, (i + 1) % n]).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lattice_and_direction_maps_agree_on_the_four_unit_vectors() {
        let units = [(1, 0), (0, 1), (-1, 0), (0, -1)];
        for &(name, turns, mirrored) in &ELEMENTS {
            let map = direction_map(4, turns, mirrored);
            for (i, &u) in units.iter().enumerate() {
                assert_eq!(lattice_map(u, turns, mirrored), units[map[i]], "{name} {i}");
            }
        }
    }

    #[test]
    fn the_elements_are_distinct_on_an_asymmetric_point() {
        let mut images: Vec<_> = ELEMENTS
            .iter()
            .map(|&(_, t, m)| lattice_map((2, 1), t, m))
            .collect();
        images.sort_unstable();
        images.dedup();
        assert_eq!(images.len(), 8);
    }
}
