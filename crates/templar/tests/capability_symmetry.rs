//! The rotated-landmark rule: a landmark seen rotated serves world predicates through the
//! canonical capability for the rotated predicate, and its canonical actions come back rotated.

use templar::capability::{Capability, CapabilitySet, world_action};
use templar::context::Identification;
use templar::policy::TabularPolicy;
use templar::robustness::Robustness;
use templar::symmetry::{GroupElement, Permutation, SymmetryGroup};

/// C4 acting on 4 sensors, 4 actions and 4 predicates indexed E, N, W, S: the generator rotates
/// by 90 degrees counter-clockwise, so it maps direction `i` to `i + 1 mod 4`.
fn rotations() -> SymmetryGroup {
    let rot = || Permutation::new(vec![1, 2, 3, 0]).unwrap();
    SymmetryGroup::from_generators(vec![GroupElement::new("rot90", rot(), rot(), rot())], 8)
        .unwrap()
}

const EAST: usize = 0;
const NORTH: usize = 1;
const WEST: usize = 2;
const SOUTH: usize = 3;

#[test]
fn a_rotated_landmark_is_served_by_the_canonical_capability_for_the_rotated_predicate() {
    let group = rotations();
    assert_eq!(group.len(), 4);
    let rot90 = (0..4)
        .find(|&g| group.act_predicate(g, EAST) == Some(NORTH))
        .unwrap();

    // Landmark 0 is a dead end open to the canonical East only; landmark 1 affords North.
    let mut set = CapabilitySet::default();
    let policy = || TabularPolicy::new(3, 4, 0.0).unwrap();
    let east = set
        .insert(Capability::new(0, EAST, policy(), Robustness::new(9, 10)))
        .unwrap();
    let other = set
        .insert(Capability::new(1, NORTH, policy(), Robustness::new(9, 10)))
        .unwrap();

    // Seen in the world open to the South: rot90 maps the world South onto the canonical East.
    assert_eq!(set.serving_in(0, rot90, SOUTH, &group), Some(east));
    let seen = Identification {
        landmark: 0,
        element: rot90,
        distance: 0.1,
        familiar: true,
    };
    assert_eq!(set.serving(&seen, SOUTH, &group), Some(east));
    // World West would be canonical South: the dead end does not afford it.
    assert_eq!(set.serving_in(0, rot90, WEST, &group), None);
    assert_eq!(set.serving_in(0, rot90, EAST, &group), None);
    // Identity: world and canonical frames agree.
    assert_eq!(set.serving_in(0, 0, EAST, &group), Some(east));
    assert_eq!(set.serving_in(1, 0, NORTH, &group), Some(other));
    assert_eq!(set.serving_in(1, rot90, NORTH, &group), None);
    // Out-of-range element or predicate: no capability, no panic.
    assert_eq!(set.serving_in(0, 17, EAST, &group), None);
    assert_eq!(set.serving_in(0, 0, 9, &group), None);

    // The canonical East action runs in the world as South.
    assert_eq!(world_action(&group, rot90, EAST), Some(SOUTH));
    assert_eq!(world_action(&group, 0, NORTH), Some(NORTH));
}
