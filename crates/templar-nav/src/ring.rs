//! The symmetry of the square acting on the sensor ring, the 17 actions and the 4 predicates.
//!
//! The ring of world-aligned range sensors looks the same after a quarter turn or a mirror of
//! the world, up to a relabelling of the rays: a corridor running North-South is a corridor
//! running East-West read through a rotation. The dihedral group of the square (8 elements) thus
//! lets one landmark stand for up to 8 (paper Fig. 1e).
//!
//! Every element maps the angle `theta` to `r * 90° + s * theta`, which on `n` evenly spaced
//! directions is [`templar::symmetry::square::direction_map`]; rays, headings and predicates all
//! use it with their own `n`.
//!
//! ```
//! use templar_nav::ring::{square_ring, ACTIONS, WAIT};
//! let group = square_ring(32).unwrap();
//! assert_eq!(group.len(), 8);
//! let rot90 = group.find("rot90").unwrap();
//! assert_eq!(group.act_action(rot90, 0), Some(4)); // East heading -> North heading
//! assert_eq!(group.act_action(rot90, WAIT), Some(WAIT));
//! assert_eq!(group.act_predicate(rot90, 0), Some(1)); // East -> North
//! assert_eq!(group.actions(), ACTIONS);
//! ```

use glam::Vec2;
use thiserror::Error;

use templar::symmetry::square::{ELEMENTS, direction_map};
use templar::symmetry::{GroupElement, Permutation, SymmetryError, SymmetryGroup};

pub use crate::actions::{ACTIONS, HEADINGS, WAIT, heading_vector};

/// Number of predicates in the bag of goals.
pub const PREDICATES: usize = 4;
/// Predicate names by index (index x 90 degrees).
pub const PREDICATE_NAMES: [&str; PREDICATES] = ["East", "North", "West", "South"];

/// Why the ring group cannot be built.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum RingError {
    /// Quarter turns map rays onto rays only when their number is a positive multiple of 4.
    #[error("rays must be a positive multiple of 4 for the square's symmetries, got {0}")]
    Rays(usize),
    /// The permutations did not form a group (a bug, reported rather than panicking).
    #[error("square symmetry group: {0}")]
    Group(#[from] SymmetryError),
}

/// The dihedral group of the square acting on `rays` sensors, the [`ACTIONS`] actions and the
/// [`PREDICATES`] predicates; element names as in [`ELEMENTS`] ("rot90", "mirror-x", ...).
pub fn square_ring(rays: usize) -> Result<SymmetryGroup, RingError> {
    if rays == 0 || !rays.is_multiple_of(4) {
        return Err(RingError::Rays(rays));
    }
    let elements = ELEMENTS
        .iter()
        .map(|&(name, turns, mirrored)| {
            let mut actions = direction_map(HEADINGS, turns, mirrored);
            actions.push(WAIT);
            Ok(GroupElement::new(
                name,
                Permutation::new(direction_map(rays, turns, mirrored))?,
                Permutation::new(actions)?,
                Permutation::new(direction_map(PREDICATES, turns, mirrored))?,
            ))
        })
        .collect::<Result<Vec<_>, SymmetryError>>()?;
    Ok(SymmetryGroup::from_elements(elements)?)
}

/// The unit vector of predicate `p` (0 East, 1 North, 2 West, 3 South); zero beyond.
pub fn predicate_vector(p: usize) -> Vec2 {
    match p {
        0 => Vec2::X,
        1 => Vec2::Y,
        2 => Vec2::NEG_X,
        3 => Vec2::NEG_Y,
        _ => Vec2::ZERO,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Normalised ranges of `n` rays from the origin to the line `direction . x = distance`
    /// (a straight wall), max range 1.
    fn wall_scan(n: usize, direction: f32, distance: f32) -> Vec<f32> {
        (0..n)
            .map(|i| {
                let theta = std::f32::consts::TAU * i as f32 / n as f32;
                let c = (theta - direction).cos();
                if c > 1e-6 {
                    (distance / c).min(1.0)
                } else {
                    1.0
                }
            })
            .collect()
    }

    fn rotate(v: Vec2, quarter_turns: usize, mirrored: bool) -> Vec2 {
        let v = if mirrored { Vec2::new(v.x, -v.y) } else { v };
        Vec2::from_angle(std::f32::consts::FRAC_PI_2 * quarter_turns as f32).rotate(v)
    }

    #[test]
    fn rotating_an_east_wall_scan_gives_the_north_wall_scan() {
        let group = square_ring(32).unwrap();
        let rot90 = group.find("rot90").unwrap();
        let east = wall_scan(32, 0.0, 0.4);
        let north = wall_scan(32, std::f32::consts::FRAC_PI_2, 0.4);
        let mut rotated = vec![0.0; 32];
        group.act_observation(rot90, &east, &mut rotated).unwrap();
        for (a, b) in rotated.iter().zip(&north) {
            assert!((a - b).abs() < 1e-5, "{rotated:?} vs {north:?}");
        }
        // And the scan is not rotation-invariant, so the check has teeth.
        assert!(east.iter().zip(&north).any(|(a, b)| (a - b).abs() > 0.1));
    }

    #[test]
    fn every_element_maps_a_wall_scan_to_the_transformed_wall_scan() {
        let group = square_ring(32).unwrap();
        for (g, &(name, turns, mirrored)) in ELEMENTS.iter().enumerate() {
            assert_eq!(group.name(g), Some(name));
            // A wall at 30 degrees, 0.5 away; its normal transforms like any direction.
            let normal = Vec2::from_angle(std::f32::consts::FRAC_PI_6);
            let image = rotate(normal, turns, mirrored);
            let scan = wall_scan(32, normal.to_angle(), 0.5);
            let expected = wall_scan(32, image.to_angle(), 0.5);
            let mut out = vec![0.0; 32];
            group.act_observation(g, &scan, &mut out).unwrap();
            for (a, b) in out.iter().zip(&expected) {
                assert!((a - b).abs() < 1e-4, "{name}: {out:?} vs {expected:?}");
            }
        }
    }

    #[test]
    fn acting_on_a_heading_equals_transforming_its_vector() {
        let group = square_ring(32).unwrap();
        for (g, &(name, turns, mirrored)) in ELEMENTS.iter().enumerate() {
            for k in 0..HEADINGS {
                let image = group.act_action(g, k).unwrap();
                let expected = rotate(heading_vector(k), turns, mirrored);
                assert!(
                    (heading_vector(image) - expected).length() < 1e-5,
                    "{name} {k}"
                );
            }
            assert_eq!(group.act_action(g, WAIT), Some(WAIT));
            for p in 0..PREDICATES {
                let image = group.act_predicate(g, p).unwrap();
                let expected = rotate(predicate_vector(p), turns, mirrored);
                assert!(
                    (predicate_vector(image) - expected).length() < 1e-5,
                    "{name} {p}"
                );
            }
        }
    }

    #[test]
    fn the_group_is_the_dihedral_group_of_order_eight() {
        let group = square_ring(32).unwrap();
        assert_eq!(group.len(), 8);
        let rot90 = group.find("rot90").unwrap();
        let rot180 = group.find("rot180").unwrap();
        let mirror = group.find("mirror-x").unwrap();
        assert_eq!(group.compose(rot90, rot90), Some(rot180));
        assert_eq!(group.compose(mirror, mirror), Some(0));
        // Mirror-rotation-mirror is the opposite rotation: not abelian.
        let rot270 = group.find("rot270").unwrap();
        let conjugate = group
            .compose(mirror, group.compose(rot90, mirror).unwrap())
            .unwrap();
        assert_eq!(conjugate, rot270);
        assert_ne!(group.compose(rot90, mirror), group.compose(mirror, rot90));
    }

    #[test]
    fn rays_not_a_multiple_of_four_are_rejected() {
        assert!(matches!(square_ring(30), Err(RingError::Rays(30))));
        assert!(matches!(square_ring(0), Err(RingError::Rays(0))));
        assert_eq!(square_ring(4).unwrap().observation_dim(), 4);
    }

    #[test]
    fn heading_vectors_point_the_documented_way() {
        assert!((heading_vector(4) - Vec2::Y).length() < 1e-6);
        assert!((heading_vector(2) - Vec2::new(0.5f32.sqrt(), 0.5f32.sqrt())).length() < 1e-6);
        assert_eq!(heading_vector(WAIT), Vec2::ZERO);
        assert_eq!(PREDICATE_NAMES[3], "South");
    }
}
