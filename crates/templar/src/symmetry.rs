//! Finite symmetry groups acting on observations, actions and predicates by permutations.
//!
//! A domain's symmetries (for navigation: the square's rotations and mirrors acting on the ring
//! of sensors) let one landmark stand for all its rotated and reflected copies (paper Fig. 1e).
//! Nothing here is domain specific: a [`GroupElement`] is three [`Permutation`]s, one per thing
//! the group acts on, and a [`SymmetryGroup`] is a closed set of them with its composition and
//! inverse tables.
//!
//! Convention: a permutation `p` moves the entry at index `i` to index `p.map(i)`, so
//! `(p.o)[p.map(i)] = o[i]`, and `compose(g, h)` is "first `h`, then `g`":
//! `(g∘h).o = g.(h.o)`.
//!
//! ```
//! use templar::symmetry::{GroupElement, Permutation, SymmetryGroup};
//! // The cyclic group of order 2 swapping the two halves of a 2-entry observation.
//! let swap = GroupElement::new(
//!     "swap",
//!     Permutation::new(vec![1, 0]).unwrap(),
//!     Permutation::identity(1),
//!     Permutation::identity(1),
//! );
//! let group = SymmetryGroup::from_generators(vec![swap], 16).unwrap();
//! assert_eq!(group.len(), 2);
//! let mut out = [0.0; 2];
//! group.act_observation(1, &[0.25, 0.75], &mut out).unwrap();
//! assert_eq!(out, [0.75, 0.25]);
//! assert_eq!(group.compose(1, 1), Some(0));
//! ```

pub mod square;

use std::collections::HashMap;
use std::collections::hash_map::Entry;

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Why a permutation or a group is invalid.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum SymmetryError {
    /// An image index is outside `0..n`.
    #[error("permutation of {len} entries maps {index} to {image}, outside 0..{len}")]
    ImageOutOfRange {
        /// The permutation's length.
        len: usize,
        /// The index whose image is wrong.
        index: usize,
        /// The offending image.
        image: usize,
    },
    /// Two indices map to the same image: not a bijection.
    #[error("permutation maps two indices to {image}: not a bijection")]
    NotBijection {
        /// The image hit twice.
        image: usize,
    },
    /// Two permutations (or a permutation and a buffer) of different lengths were combined.
    #[error("length mismatch: expected {expected}, found {found}")]
    LengthMismatch {
        /// The length required.
        expected: usize,
        /// The length given.
        found: usize,
    },
    /// An element's observation permutation has the wrong length.
    #[error(
        "element {element} ({name}) acts on {found} observation entries, the group on {expected}"
    )]
    ObservationDimension {
        /// Index of the element in the input.
        element: usize,
        /// Its name.
        name: String,
        /// The group's observation dimension.
        expected: usize,
        /// The element's.
        found: usize,
    },
    /// An element's action permutation has the wrong length.
    #[error("element {element} ({name}) acts on {found} actions, the group on {expected}")]
    ActionCount {
        /// Index of the element in the input.
        element: usize,
        /// Its name.
        name: String,
        /// The group's number of actions.
        expected: usize,
        /// The element's.
        found: usize,
    },
    /// An element's predicate permutation has the wrong length.
    #[error("element {element} ({name}) acts on {found} predicates, the group on {expected}")]
    PredicateCount {
        /// Index of the element in the input.
        element: usize,
        /// Its name.
        name: String,
        /// The group's number of predicates.
        expected: usize,
        /// The element's.
        found: usize,
    },
    /// No element at all.
    #[error("a group needs at least one element")]
    Empty,
    /// The identity is missing.
    #[error("the set of elements contains no identity")]
    NoIdentity,
    /// The same transformation appears twice.
    #[error("elements {first} and {second} are the same transformation")]
    DuplicateElement {
        /// First occurrence.
        first: usize,
        /// Second occurrence.
        second: usize,
    },
    /// The composition of two elements is not in the set.
    #[error("the composition of elements {left} and {right} is not in the set: not closed")]
    NotClosed {
        /// Left factor (applied second).
        left: usize,
        /// Right factor (applied first).
        right: usize,
    },
    /// An element index beyond the group.
    #[error("element {element} is not in a group of {len}")]
    ElementOutOfRange {
        /// The index given.
        element: usize,
        /// The group's order.
        len: usize,
    },
    /// Closure by composition exceeded the cap.
    #[error("closure of the generators exceeds {cap} elements")]
    TooLarge {
        /// The cap given.
        cap: usize,
    },
}

/// A bijection of `0..n`, validated on construction and on deserialisation.
#[derive(Debug, Clone, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(try_from = "Vec<usize>", into = "Vec<usize>")]
pub struct Permutation {
    images: Vec<usize>,
}

impl TryFrom<Vec<usize>> for Permutation {
    type Error = SymmetryError;
    fn try_from(images: Vec<usize>) -> Result<Self, Self::Error> {
        Self::new(images)
    }
}

impl From<Permutation> for Vec<usize> {
    fn from(p: Permutation) -> Self {
        p.images
    }
}

impl Permutation {
    /// The permutation sending `i` to `images[i]`; fails unless `images` is a bijection of
    /// `0..images.len()`.
    pub fn new(images: Vec<usize>) -> Result<Self, SymmetryError> {
        let len = images.len();
        let mut seen = vec![false; len];
        for (index, &image) in images.iter().enumerate() {
            if image >= len {
                return Err(SymmetryError::ImageOutOfRange { len, index, image });
            }
            if seen[image] {
                return Err(SymmetryError::NotBijection { image });
            }
            seen[image] = true;
        }
        Ok(Self { images })
    }

    /// The identity on `0..n`.
    pub fn identity(n: usize) -> Self {
        Self {
            images: (0..n).collect(),
        }
    }

    /// Number of entries permuted.
    pub fn len(&self) -> usize {
        self.images.len()
    }

    /// Whether it permutes nothing.
    pub fn is_empty(&self) -> bool {
        self.images.is_empty()
    }

    /// The image of `i`, `None` when `i` is out of range.
    pub fn map(&self, i: usize) -> Option<usize> {
        self.images.get(i).copied()
    }

    /// All images, `images()[i] = map(i)`.
    pub fn images(&self) -> &[usize] {
        &self.images
    }

    /// Whether it is the identity.
    pub fn is_identity(&self) -> bool {
        self.images.iter().enumerate().all(|(i, &j)| i == j)
    }

    /// Moves `input[i]` to `output[map(i)]`.
    pub fn apply(&self, input: &[f32], output: &mut [f32]) -> Result<(), SymmetryError> {
        let len = self.len();
        for found in [input.len(), output.len()] {
            if found != len {
                return Err(SymmetryError::LengthMismatch {
                    expected: len,
                    found,
                });
            }
        }
        for (&value, &image) in input.iter().zip(&self.images) {
            output[image] = value;
        }
        Ok(())
    }

    /// The inverse bijection.
    pub fn inverse(&self) -> Self {
        let mut images = vec![0; self.len()];
        for (i, &j) in self.images.iter().enumerate() {
            images[j] = i;
        }
        Self { images }
    }

    /// `self ∘ other`: first `other`, then `self`.
    pub fn compose(&self, other: &Self) -> Result<Self, SymmetryError> {
        if other.len() != self.len() {
            return Err(SymmetryError::LengthMismatch {
                expected: self.len(),
                found: other.len(),
            });
        }
        Ok(Self {
            images: other.images.iter().map(|&j| self.images[j]).collect(),
        })
    }
}

/// An element's three permutations, for finding it in a set.
type ElementKey = (Vec<usize>, Vec<usize>, Vec<usize>);

/// One symmetry: how it permutes observation entries, actions and predicates.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct GroupElement {
    /// A readable name for figures and logs ("rot90", "mirror-x").
    pub name: String,
    /// Its action on observation entries.
    pub observation: Permutation,
    /// Its action on action indices.
    pub action: Permutation,
    /// Its action on predicate indices.
    pub predicate: Permutation,
}

impl GroupElement {
    /// An element from its three permutations.
    pub fn new(
        name: impl Into<String>,
        observation: Permutation,
        action: Permutation,
        predicate: Permutation,
    ) -> Self {
        Self {
            name: name.into(),
            observation,
            action,
            predicate,
        }
    }

    /// Whether it acts trivially on everything.
    pub fn is_identity(&self) -> bool {
        self.observation.is_identity() && self.action.is_identity() && self.predicate.is_identity()
    }

    fn key(&self) -> ElementKey {
        (
            self.observation.images.clone(),
            self.action.images.clone(),
            self.predicate.images.clone(),
        )
    }

    /// `self ∘ other` (first `other`), named "self*other" unless one side is the identity.
    fn compose(&self, other: &Self) -> Result<Self, SymmetryError> {
        let name = if other.is_identity() {
            self.name.clone()
        } else if self.is_identity() {
            other.name.clone()
        } else {
            format!("{}*{}", self.name, other.name)
        };
        Ok(Self {
            name,
            observation: self.observation.compose(&other.observation)?,
            action: self.action.compose(&other.action)?,
            predicate: self.predicate.compose(&other.predicate)?,
        })
    }
}

/// A finite group of [`GroupElement`]s, identity at index 0, with composition and inverse
/// tables. Validated on construction and on deserialisation (only the elements are stored).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "GroupRepr", into = "GroupRepr")]
pub struct SymmetryGroup {
    elements: Vec<GroupElement>,
    /// `compose_table[g * len + h] = g∘h`.
    compose_table: Vec<usize>,
    inverse_table: Vec<usize>,
}

#[derive(Serialize, Deserialize)]
struct GroupRepr {
    elements: Vec<GroupElement>,
}

impl TryFrom<GroupRepr> for SymmetryGroup {
    type Error = SymmetryError;
    fn try_from(repr: GroupRepr) -> Result<Self, Self::Error> {
        Self::from_elements(repr.elements)
    }
}

impl From<SymmetryGroup> for GroupRepr {
    fn from(group: SymmetryGroup) -> Self {
        Self {
            elements: group.elements,
        }
    }
}

impl SymmetryGroup {
    /// The group `{e}` acting on `observation_dim` entries, `actions` actions and `predicates`
    /// predicates: the "without symmetry reduction" ablation.
    pub fn trivial(observation_dim: usize, actions: usize, predicates: usize) -> Self {
        Self {
            elements: vec![GroupElement::new(
                "identity",
                Permutation::identity(observation_dim),
                Permutation::identity(actions),
                Permutation::identity(predicates),
            )],
            compose_table: vec![0],
            inverse_table: vec![0],
        }
    }

    /// The group made of exactly these elements; fails unless they have consistent dimensions,
    /// are distinct, contain the identity and are closed under composition. The identity is
    /// moved to index 0, the others keep their order.
    pub fn from_elements(elements: Vec<GroupElement>) -> Result<Self, SymmetryError> {
        let first = elements.first().ok_or(SymmetryError::Empty)?;
        let (dim, actions, predicates) = (
            first.observation.len(),
            first.action.len(),
            first.predicate.len(),
        );
        for (element, g) in elements.iter().enumerate() {
            let name = g.name.clone();
            if g.observation.len() != dim {
                return Err(SymmetryError::ObservationDimension {
                    element,
                    name,
                    expected: dim,
                    found: g.observation.len(),
                });
            }
            if g.action.len() != actions {
                return Err(SymmetryError::ActionCount {
                    element,
                    name,
                    expected: actions,
                    found: g.action.len(),
                });
            }
            if g.predicate.len() != predicates {
                return Err(SymmetryError::PredicateCount {
                    element,
                    name,
                    expected: predicates,
                    found: g.predicate.len(),
                });
            }
        }
        let mut index: HashMap<ElementKey, usize> = HashMap::new();
        for (i, g) in elements.iter().enumerate() {
            if let Some(&first) = index.get(&g.key()) {
                return Err(SymmetryError::DuplicateElement { first, second: i });
            }
            index.insert(g.key(), i);
        }
        let identity = elements
            .iter()
            .position(GroupElement::is_identity)
            .ok_or(SymmetryError::NoIdentity)?;
        // Reorder so that the identity is element 0; `order[new] = old`.
        let mut order: Vec<usize> = vec![identity];
        order.extend((0..elements.len()).filter(|&i| i != identity));
        let mut new_of_old = vec![0; elements.len()];
        for (new, &old) in order.iter().enumerate() {
            new_of_old[old] = new;
        }
        let n = elements.len();
        let mut compose_table = vec![0; n * n];
        for (gn, &go) in order.iter().enumerate() {
            for (hn, &ho) in order.iter().enumerate() {
                let product = elements[go].compose(&elements[ho])?;
                let old = *index.get(&product.key()).ok_or(SymmetryError::NotClosed {
                    left: go,
                    right: ho,
                })?;
                compose_table[gn * n + hn] = new_of_old[old];
            }
        }
        // In a closed finite set of bijections every element has an inverse in the set.
        let inverse_table = (0..n)
            .map(|g| (0..n).find(|&h| compose_table[g * n + h] == 0).unwrap_or(0))
            .collect();
        let mut elements = elements;
        let identity_element = elements.remove(identity);
        elements.insert(0, identity_element);
        Ok(Self {
            elements,
            compose_table,
            inverse_table,
        })
    }

    /// The group generated by `generators` (closure under composition, identity added), failing
    /// with [`SymmetryError::TooLarge`] beyond `cap` elements. Elements are numbered in
    /// breadth-first order of word length, so the result does not depend on hashing.
    pub fn from_generators(
        generators: Vec<GroupElement>,
        cap: usize,
    ) -> Result<Self, SymmetryError> {
        let first = generators.first().ok_or(SymmetryError::Empty)?;
        let identity = GroupElement::new(
            "identity",
            Permutation::identity(first.observation.len()),
            Permutation::identity(first.action.len()),
            Permutation::identity(first.predicate.len()),
        );
        let mut elements = vec![identity];
        let mut seen: HashMap<ElementKey, usize> = HashMap::new();
        seen.insert(elements[0].key(), 0);
        let mut frontier = 0;
        while frontier < elements.len() {
            for generator in &generators {
                let product = generator.compose(&elements[frontier])?;
                if let Entry::Vacant(slot) = seen.entry(product.key()) {
                    if elements.len() >= cap {
                        return Err(SymmetryError::TooLarge { cap });
                    }
                    slot.insert(elements.len());
                    elements.push(product);
                }
            }
            frontier += 1;
        }
        Self::from_elements(elements)
    }

    /// Number of elements.
    pub fn len(&self) -> usize {
        self.elements.len()
    }

    /// Always false: a group has its identity.
    pub fn is_empty(&self) -> bool {
        self.elements.is_empty()
    }

    /// The elements, identity first.
    pub fn elements(&self) -> &[GroupElement] {
        &self.elements
    }

    /// Element `g`.
    pub fn element(&self, g: usize) -> Option<&GroupElement> {
        self.elements.get(g)
    }

    /// Element `g`'s name.
    pub fn name(&self, g: usize) -> Option<&str> {
        self.elements.get(g).map(|e| e.name.as_str())
    }

    /// The index of the element with this name.
    pub fn find(&self, name: &str) -> Option<usize> {
        self.elements.iter().position(|e| e.name == name)
    }

    /// Length of the observations the group acts on.
    pub fn observation_dim(&self) -> usize {
        self.elements[0].observation.len()
    }

    /// Number of actions the group acts on.
    pub fn actions(&self) -> usize {
        self.elements[0].action.len()
    }

    /// Number of predicates the group acts on.
    pub fn predicates(&self) -> usize {
        self.elements[0].predicate.len()
    }

    /// `g∘h` (first `h`, then `g`).
    pub fn compose(&self, g: usize, h: usize) -> Option<usize> {
        let n = self.len();
        if g >= n || h >= n {
            return None;
        }
        Some(self.compose_table[g * n + h])
    }

    /// `g^-1`.
    pub fn inverse(&self, g: usize) -> Option<usize> {
        self.inverse_table.get(g).copied()
    }

    /// `out = g.o`.
    pub fn act_observation(
        &self,
        g: usize,
        o: &[f32],
        out: &mut [f32],
    ) -> Result<(), SymmetryError> {
        let element = self
            .elements
            .get(g)
            .ok_or(SymmetryError::ElementOutOfRange {
                element: g,
                len: self.len(),
            })?;
        element.observation.apply(o, out)
    }

    /// `g.a` for an action index.
    pub fn act_action(&self, g: usize, a: usize) -> Option<usize> {
        self.elements.get(g)?.action.map(a)
    }

    /// `g.p` for a predicate index.
    pub fn act_predicate(&self, g: usize, p: usize) -> Option<usize> {
        self.elements.get(g)?.predicate.map(p)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// The square's group on a ring of `n` entries, 4 actions and 4 predicates, from two
    /// generators written out by hand: a quarter turn and the mirror `i -> -i`.
    fn dihedral(n: usize) -> SymmetryGroup {
        let turn = |m: usize| Permutation::new((0..m).map(|i| (i + m / 4) % m).collect()).unwrap();
        let flip = |m: usize| Permutation::new((0..m).map(|i| (m - i) % m).collect()).unwrap();
        let generators = vec![
            GroupElement::new("rot90", turn(n), turn(4), turn(4)),
            GroupElement::new("mirror", flip(n), flip(4), flip(4)),
        ];
        SymmetryGroup::from_generators(generators, 64).unwrap()
    }

    fn act(group: &SymmetryGroup, g: usize, o: &[f32]) -> Vec<f32> {
        let mut out = vec![0.0; o.len()];
        group.act_observation(g, o, &mut out).unwrap();
        out
    }

    #[test]
    fn generators_close_into_eight_elements_identity_first() {
        let group = dihedral(32);
        assert_eq!(group.len(), 8);
        assert!(group.elements()[0].is_identity());
        assert_eq!(group.name(0), Some("identity"));
        assert!(group.elements()[1..].iter().all(|e| !e.is_identity()));
    }

    #[test]
    fn permutation_rejects_non_bijections() {
        assert!(matches!(
            Permutation::new(vec![0, 0]),
            Err(SymmetryError::NotBijection { image: 0 })
        ));
        assert!(matches!(
            Permutation::new(vec![0, 2]),
            Err(SymmetryError::ImageOutOfRange {
                len: 2,
                index: 1,
                image: 2
            })
        ));
        let json = "[1, 1, 0]";
        assert!(serde_json::from_str::<Permutation>(json).is_err());
        let p: Permutation = serde_json::from_str("[2, 0, 1]").unwrap();
        assert_eq!(p.map(0), Some(2));
        assert_eq!(p.map(3), None);
    }

    #[test]
    fn permutation_inverse_and_compose() {
        let p = Permutation::new(vec![2, 0, 1]).unwrap();
        let q = Permutation::new(vec![1, 0, 2]).unwrap();
        assert!(p.compose(&p.inverse()).unwrap().is_identity());
        // (p∘q)(0) = p(q(0)) = p(1) = 0.
        assert_eq!(p.compose(&q).unwrap().images(), &[0, 2, 1]);
        assert!(matches!(
            p.compose(&Permutation::identity(2)),
            Err(SymmetryError::LengthMismatch {
                expected: 3,
                found: 2
            })
        ));
        let mut out = [0.0; 3];
        p.apply(&[1.0, 2.0, 3.0], &mut out).unwrap();
        assert_eq!(out, [2.0, 3.0, 1.0]);
        assert!(p.apply(&[1.0, 2.0], &mut out).is_err());
    }

    #[test]
    fn dimension_mismatches_are_rejected() {
        let e = |o: usize, a: usize, p: usize| {
            GroupElement::new(
                "e",
                Permutation::identity(o),
                Permutation::identity(a),
                Permutation::identity(p),
            )
        };
        let swap = |o: usize| Permutation::new((0..o).rev().collect()).unwrap();
        let other = |o: usize, a: usize, p: usize| GroupElement {
            name: "s".into(),
            observation: swap(o),
            ..e(o, a, p)
        };
        assert!(matches!(
            SymmetryGroup::from_elements(vec![e(4, 2, 2), other(3, 2, 2)]),
            Err(SymmetryError::ObservationDimension {
                element: 1,
                expected: 4,
                found: 3,
                ..
            })
        ));
        assert!(matches!(
            SymmetryGroup::from_elements(vec![e(4, 2, 2), other(4, 3, 2)]),
            Err(SymmetryError::ActionCount { element: 1, .. })
        ));
        assert!(matches!(
            SymmetryGroup::from_elements(vec![e(4, 2, 2), other(4, 2, 1)]),
            Err(SymmetryError::PredicateCount { element: 1, .. })
        ));
        assert!(matches!(
            SymmetryGroup::from_elements(vec![]),
            Err(SymmetryError::Empty)
        ));
    }

    #[test]
    fn a_non_closed_set_is_rejected() {
        let group = dihedral(8);
        // Drop rot270: rot90∘rot180 is no longer in the set.
        let rot270 = group
            .elements()
            .iter()
            .position(|e| e.observation.images() == [6, 7, 0, 1, 2, 3, 4, 5])
            .unwrap();
        let mut elements = group.elements().to_vec();
        elements.remove(rot270);
        assert!(matches!(
            SymmetryGroup::from_elements(elements),
            Err(SymmetryError::NotClosed { .. })
        ));
        let mut no_identity = group.elements().to_vec();
        no_identity.remove(0);
        assert!(matches!(
            SymmetryGroup::from_elements(no_identity),
            Err(SymmetryError::NoIdentity)
        ));
        let mut twice = group.elements().to_vec();
        twice.push(twice[3].clone());
        assert!(matches!(
            SymmetryGroup::from_elements(twice),
            Err(SymmetryError::DuplicateElement {
                first: 3,
                second: 8
            })
        ));
    }

    #[test]
    fn closure_beyond_the_cap_is_rejected() {
        let group = dihedral(8);
        let generators = group.elements()[1..].to_vec();
        assert!(matches!(
            SymmetryGroup::from_generators(generators.clone(), 7),
            Err(SymmetryError::TooLarge { cap: 7 })
        ));
        assert_eq!(
            SymmetryGroup::from_generators(generators, 8).unwrap().len(),
            8
        );
    }

    #[test]
    fn identity_moves_to_index_zero() {
        let group = dihedral(8);
        let mut elements = group.elements().to_vec();
        elements.rotate_left(3);
        let reordered = SymmetryGroup::from_elements(elements).unwrap();
        assert!(reordered.elements()[0].is_identity());
        for g in 0..8 {
            assert_eq!(reordered.compose(g, 0), Some(g));
            assert_eq!(reordered.compose(0, g), Some(g));
        }
    }

    #[test]
    fn trivial_group_has_one_element() {
        let group = SymmetryGroup::trivial(32, 17, 4);
        assert_eq!(group.len(), 1);
        assert_eq!(
            (group.observation_dim(), group.actions(), group.predicates()),
            (32, 17, 4)
        );
        assert_eq!(group.act_action(0, 5), Some(5));
        assert_eq!(group.act_action(1, 5), None);
        assert_eq!(group.act_predicate(0, 4), None);
    }

    #[test]
    fn serde_round_trip_and_rejects_a_corrupt_group() {
        let group = dihedral(8);
        let json = serde_json::to_string(&group).unwrap();
        let back: SymmetryGroup = serde_json::from_str(&json).unwrap();
        assert_eq!(back, group);
        let mut value: serde_json::Value = serde_json::from_str(&json).unwrap();
        value["elements"].as_array_mut().unwrap().remove(2);
        assert!(serde_json::from_value::<SymmetryGroup>(value).is_err());
    }

    proptest! {
        #[test]
        fn group_laws_hold_on_observations(o in prop::collection::vec(0.0f32..1.0, 16)) {
            let group = dihedral(16);
            let n = group.len();
            for g in 0..n {
                prop_assert_eq!(act(&group, 0, &o), o.clone());
                let inv = group.inverse(g).unwrap();
                prop_assert_eq!(group.compose(g, inv), Some(0));
                prop_assert_eq!(group.compose(inv, g), Some(0));
                prop_assert_eq!(act(&group, inv, &act(&group, g, &o)), o.clone());
                for h in 0..n {
                    let gh = group.compose(g, h).unwrap();
                    // Homomorphism: g.(h.o) == (g∘h).o.
                    prop_assert_eq!(act(&group, g, &act(&group, h, &o)), act(&group, gh, &o));
                    for k in 0..n {
                        let left = group.compose(group.compose(g, h).unwrap(), k);
                        let right = group.compose(g, group.compose(h, k).unwrap());
                        prop_assert_eq!(left, right);
                    }
                }
            }
        }

        #[test]
        fn actions_and_predicates_are_homomorphic_too(a in 0usize..4, p in 0usize..4) {
            let group = dihedral(16);
            for g in 0..group.len() {
                for h in 0..group.len() {
                    let gh = group.compose(g, h).unwrap();
                    let ha = group.act_action(h, a).unwrap();
                    prop_assert_eq!(group.act_action(g, ha), group.act_action(gh, a));
                    let hp = group.act_predicate(h, p).unwrap();
                    prop_assert_eq!(group.act_predicate(g, hp), group.act_predicate(gh, p));
                }
            }
        }
    }
}
