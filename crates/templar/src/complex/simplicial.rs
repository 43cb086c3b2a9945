//! An abstract simplicial complex over vertex ids.
//!
//! Storage: every simplex as a sorted, duplicate-free vertex list in a `BTreeSet<Vec<usize>>`.
//! A `BTreeSet` because iteration order is then deterministic (byte-stable files, deterministic
//! tie-breaking in [`SimplicialComplex::highest_in`]) and the complexes here are small (tens of
//! capabilities, simplices of a few vertices), so the log-time lookups cost nothing that
//! matters. Not petgraph: a graph stores only 1-simplices, and "North, East and a third
//! predicate together" is a 2-simplex that a graph's triangle cannot tell apart from three
//! pairwise-compatible edges whose triple conjunction fails.

use std::collections::BTreeSet;

use serde::{Deserialize, Serialize};
use thiserror::Error;

use super::sorted_key;

/// The largest simplex [`SimplicialComplex::insert`] accepts: closing under faces inserts
/// `2^k - 1` simplices, so a bound keeps a bad input from exhausting memory.
pub const MAX_SIMPLEX_VERTICES: usize = 16;

/// Errors of the complex.
#[derive(Debug, Error, PartialEq, Eq)]
pub enum ComplexError {
    /// A simplex needs at least one vertex.
    #[error("a simplex needs at least one vertex")]
    EmptySimplex,
    /// The simplex has more distinct vertices than [`MAX_SIMPLEX_VERTICES`].
    #[error("a simplex of {0} vertices exceeds the limit of {MAX_SIMPLEX_VERTICES}")]
    TooLarge(usize),
}

/// A simplicial complex: a set of simplices closed under taking faces.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(try_from = "RawComplex", into = "RawComplex")]
pub struct SimplicialComplex {
    simplices: BTreeSet<Vec<usize>>,
}

/// Files store only the maximal simplices: the faces follow, and a file cannot then describe a
/// set that is not closed under faces.
#[derive(Serialize, Deserialize)]
struct RawComplex {
    maximal: Vec<Vec<usize>>,
}

impl TryFrom<RawComplex> for SimplicialComplex {
    type Error = ComplexError;
    fn try_from(raw: RawComplex) -> Result<Self, ComplexError> {
        let mut complex = SimplicialComplex::default();
        for simplex in &raw.maximal {
            complex.insert(simplex)?;
        }
        Ok(complex)
    }
}

impl From<SimplicialComplex> for RawComplex {
    fn from(complex: SimplicialComplex) -> Self {
        RawComplex {
            maximal: complex
                .maximal_simplices()
                .into_iter()
                .map(<[usize]>::to_vec)
                .collect(),
        }
    }
}

impl SimplicialComplex {
    /// Inserts `simplex` (any order, duplicates ignored) and all its faces. Returns whether
    /// the simplex itself was new.
    pub fn insert(&mut self, simplex: &[usize]) -> Result<bool, ComplexError> {
        let simplex = sorted_key(simplex);
        if simplex.is_empty() {
            return Err(ComplexError::EmptySimplex);
        }
        if simplex.len() > MAX_SIMPLEX_VERTICES {
            return Err(ComplexError::TooLarge(simplex.len()));
        }
        if self.simplices.contains(&*simplex) {
            return Ok(false);
        }
        let k = simplex.len();
        for mask in 1u32..(1u32 << k) {
            let face: Vec<usize> = (0..k)
                .filter(|&i| mask & (1 << i) != 0)
                .map(|i| simplex[i])
                .collect();
            self.simplices.insert(face);
        }
        Ok(true)
    }

    /// Removes `v` and every simplex containing it (its cofaces). Returns how many simplices
    /// were removed.
    pub fn remove_vertex(&mut self, v: usize) -> usize {
        let before = self.simplices.len();
        self.simplices.retain(|s| s.binary_search(&v).is_err());
        before - self.simplices.len()
    }

    /// Removes `simplex` and all its cofaces, keeping its proper faces (the lifelong update when
    /// evidence no longer supports a conjunction). Returns how many simplices were removed.
    pub fn remove_simplex(&mut self, simplex: &[usize]) -> usize {
        let simplex = sorted_key(simplex);
        if simplex.is_empty() {
            return 0;
        }
        let before = self.simplices.len();
        self.simplices.retain(|s| !is_subset(&simplex, s));
        before - self.simplices.len()
    }

    /// Whether `simplex` (any order) is in the complex.
    pub fn contains(&self, simplex: &[usize]) -> bool {
        self.simplices.contains(&*sorted_key(simplex))
    }

    /// Every simplex, in lexicographic order of sorted vertex lists.
    pub fn simplices(&self) -> impl Iterator<Item = &[usize]> {
        self.simplices.iter().map(Vec::as_slice)
    }

    /// Number of simplices (of every dimension).
    pub fn len(&self) -> usize {
        self.simplices.len()
    }

    /// Whether there are no simplices.
    pub fn is_empty(&self) -> bool {
        self.simplices.is_empty()
    }

    /// The vertices (0-simplices), ascending.
    pub fn vertices(&self) -> Vec<usize> {
        self.simplices
            .iter()
            .filter(|s| s.len() == 1)
            .map(|s| s[0])
            .collect()
    }

    /// The simplices containing `v`, in lexicographic order.
    pub fn simplices_containing(&self, v: usize) -> Vec<&[usize]> {
        self.simplices
            .iter()
            .filter(|s| s.binary_search(&v).is_ok())
            .map(Vec::as_slice)
            .collect()
    }

    /// The simplices that are faces of no other simplex, in lexicographic order.
    pub fn maximal_simplices(&self) -> Vec<&[usize]> {
        // By closure, `s` is not maximal iff some simplex with one more vertex contains it, so
        // striking the codimension-1 faces of every simplex leaves exactly the maximal ones.
        let mut non_maximal: BTreeSet<Vec<usize>> = BTreeSet::new();
        for s in &self.simplices {
            if s.len() > 1 {
                for skip in 0..s.len() {
                    let mut face = s.clone();
                    face.remove(skip);
                    non_maximal.insert(face);
                }
            }
        }
        self.simplices
            .iter()
            .filter(|s| !non_maximal.contains(*s))
            .map(Vec::as_slice)
            .collect()
    }

    /// The highest-dimensional simplex whose vertices all lie in `vertices` ("keep options
    /// open": the largest set of capabilities that can be held together among those
    /// applicable). Ties go to the lexicographically smallest simplex. `None` if no vertex of
    /// `vertices` is in the complex.
    pub fn highest_in(&self, vertices: &[usize]) -> Option<&[usize]> {
        let allowed = sorted_key(vertices);
        let mut best: Option<&Vec<usize>> = None;
        for s in &self.simplices {
            if best.is_some_and(|b| b.len() >= s.len()) {
                continue;
            }
            if is_subset(s, &allowed) {
                best = Some(s);
            }
        }
        best.map(Vec::as_slice)
    }

    /// The dimension (largest simplex size minus one); `None` for the empty complex.
    pub fn dimension(&self) -> Option<usize> {
        self.simplices.iter().map(Vec::len).max().map(|n| n - 1)
    }

    /// `f[k]` = number of k-simplices, for `k` in `0..=dimension`.
    pub fn f_vector(&self) -> Vec<usize> {
        let mut f = vec![0; self.dimension().map_or(0, |d| d + 1)];
        for s in &self.simplices {
            f[s.len() - 1] += 1;
        }
        f
    }

    /// The largest vertex id, for validation against the capability table.
    pub fn max_vertex(&self) -> Option<usize> {
        self.simplices
            .iter()
            .filter_map(|s| s.last().copied())
            .max()
    }
}

/// Whether sorted `a` is a subset of sorted `b`.
fn is_subset(a: &[usize], b: &[usize]) -> bool {
    let mut j = 0;
    for &x in a {
        while j < b.len() && b[j] < x {
            j += 1;
        }
        if j == b.len() || b[j] != x {
            return false;
        }
        j += 1;
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn insert_closes_under_faces_and_counts_per_dimension() {
        let mut c = SimplicialComplex::default();
        assert_eq!(c.insert(&[3, 1, 2, 1]), Ok(true));
        assert_eq!(c.insert(&[1, 2]), Ok(false));
        assert_eq!(c.f_vector(), vec![3, 3, 1]);
        assert_eq!(c.dimension(), Some(2));
        assert!(c.contains(&[2, 3]) && c.contains(&[3]));
        assert_eq!(c.insert(&[]), Err(ComplexError::EmptySimplex));
        let big: Vec<usize> = (0..17).collect();
        assert_eq!(c.insert(&big), Err(ComplexError::TooLarge(17)));
        assert_eq!(SimplicialComplex::default().dimension(), None);
        assert!(SimplicialComplex::default().f_vector().is_empty());
    }

    #[test]
    fn highest_in_prefers_dimension_then_lexicographic_order() {
        let mut c = SimplicialComplex::default();
        c.insert(&[0, 1]).unwrap();
        c.insert(&[2, 3]).unwrap();
        c.insert(&[1, 4, 5]).unwrap();
        c.insert(&[7]).unwrap();
        assert_eq!(c.highest_in(&[0, 1, 2, 3]), Some(&[0, 1][..]));
        assert_eq!(c.highest_in(&[5, 4, 1, 0]), Some(&[1, 4, 5][..]));
        assert_eq!(c.highest_in(&[7, 9]), Some(&[7][..]));
        assert_eq!(c.highest_in(&[9]), None);
        assert_eq!(c.highest_in(&[]), None);
    }

    #[test]
    fn remove_simplex_keeps_its_proper_faces() {
        let mut c = SimplicialComplex::default();
        c.insert(&[0, 1, 2]).unwrap();
        assert_eq!(c.remove_simplex(&[1, 0]), 2);
        assert!(!c.contains(&[0, 1]) && !c.contains(&[0, 1, 2]));
        assert!(c.contains(&[0, 2]) && c.contains(&[0]) && c.contains(&[1]));
        assert_eq!(c.maximal_simplices(), vec![&[0, 2][..], &[1, 2][..]]);
    }

    #[test]
    fn serde_stores_maximal_simplices_and_round_trips() {
        let mut c = SimplicialComplex::default();
        c.insert(&[0, 1, 2]).unwrap();
        c.insert(&[2, 5]).unwrap();
        let json = serde_json::to_string(&c).unwrap();
        assert_eq!(json, r#"{"maximal":[[0,1,2],[2,5]]}"#);
        assert_eq!(serde_json::from_str::<SimplicialComplex>(&json).unwrap(), c);
        assert!(serde_json::from_str::<SimplicialComplex>(r#"{"maximal":[[]]}"#).is_err());
    }

    fn arbitrary_simplices() -> impl Strategy<Value = Vec<Vec<usize>>> {
        prop::collection::vec(prop::collection::vec(0usize..12, 1..6), 0..12)
    }

    proptest! {
        #[test]
        fn every_face_of_every_simplex_is_in_the_complex(simplices in arbitrary_simplices()) {
            let mut c = SimplicialComplex::default();
            for s in &simplices {
                c.insert(s).unwrap();
            }
            for s in &simplices {
                prop_assert!(c.contains(s));
            }
            for s in c.simplices() {
                for skip in 0..s.len() {
                    if s.len() > 1 {
                        let mut face = s.to_vec();
                        face.remove(skip);
                        prop_assert!(c.contains(&face), "{:?} missing face {:?}", s, face);
                    }
                }
            }
            // Every simplex is a face of some maximal simplex.
            let maximal = c.maximal_simplices();
            for s in c.simplices() {
                prop_assert!(maximal.iter().any(|m| is_subset(s, m)));
            }
        }

        #[test]
        fn removing_a_vertex_removes_exactly_its_cofaces(
            simplices in arbitrary_simplices(),
            v in 0usize..12,
        ) {
            let mut c = SimplicialComplex::default();
            for s in &simplices {
                c.insert(s).unwrap();
            }
            let before: Vec<Vec<usize>> = c.simplices().map(<[usize]>::to_vec).collect();
            let cofaces = c.simplices_containing(v).len();
            prop_assert_eq!(c.remove_vertex(v), cofaces);
            prop_assert!(c.simplices_containing(v).is_empty());
            for s in &before {
                prop_assert_eq!(c.contains(s), !s.contains(&v));
            }
        }
    }
}
