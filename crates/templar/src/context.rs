//! Contexts: symmetry-reduced landmarks, and their identification from observations (eqs. 2-3).
//!
//! A perception pipeline (GNG, skeleton, landmark extraction) hands over [`RawLandmark`]s. Raw
//! landmarks that are copies of one another under the domain's [`SymmetryGroup`] (a corridor
//! running North-South and one running East-West) are merged into one [`Landmark`], and every
//! merged member keeps its *operator*, the element `g` with `canonical ≈ g.member` (paper
//! Fig. 1e). [`ContextSet::identify`] then finds, for an observation `o`, the landmark and element
//! minimising `|prototype - g.o|` (eq. 2); `g` maps the world frame into the landmark's
//! canonical frame, so the canonical observation is `g.o`.
//!
//! ```
//! use templar::context::{ContextSet, RawLandmark};
//! use templar::symmetry::SymmetryGroup;
//! let raw = vec![
//!     RawLandmark { prototype: vec![0.0, 1.0], fine: vec![vec![0.0, 1.0]], units: vec![0], samples: 5 },
//!     RawLandmark { prototype: vec![1.0, 1.0], fine: vec![vec![1.0, 1.0]], units: vec![1], samples: 3 },
//! ];
//! let contexts = ContextSet::build(raw, SymmetryGroup::trivial(2, 1, 1), 0.1).unwrap();
//! let id = contexts.identify(&[0.9, 1.0]).unwrap();
//! assert_eq!(id.landmark, 1);
//! assert!((id.distance - 0.1).abs() < 1e-6);
//! ```

use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::symmetry::{SymmetryError, SymmetryGroup};

mod nearest;
use nearest::Rows;

/// Contexts learned for another domain: their group acts on other counts of actions or
/// predicates, or on observations of another dimension, than the domain has.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
#[error(
    "the contexts' group acts on {group_actions} actions, {group_predicates} predicates and \
     {group_observation_dim}-entry observations; the domain has {actions}, {predicates} and \
     {observation_dim}"
)]
pub struct DomainMismatch {
    /// Actions the group acts on.
    pub group_actions: usize,
    /// Predicates the group acts on.
    pub group_predicates: usize,
    /// The group's observation dimension.
    pub group_observation_dim: usize,
    /// The domain's actions.
    pub actions: usize,
    /// The domain's predicates.
    pub predicates: usize,
    /// The domain's observation dimension.
    pub observation_dim: usize,
}

/// Why a context set cannot be built, loaded or queried.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ContextError {
    /// No landmark at all.
    #[error("a context set needs at least one landmark")]
    NoLandmarks,
    /// The merge distance is negative or not finite.
    #[error("merge_distance must be finite and >= 0, got {0}")]
    MergeDistance(f32),
    /// A prototype's length differs from the group's observation dimension.
    #[error("landmark {landmark}: prototype has {found} entries, the group acts on {expected}")]
    PrototypeDimension {
        /// The landmark (or raw landmark) index.
        landmark: usize,
        /// The group's observation dimension.
        expected: usize,
        /// The prototype's length.
        found: usize,
    },
    /// A fine unit's length differs from the observation dimension.
    #[error("landmark {landmark}: fine unit {unit} has {found} entries, expected {expected}")]
    FineDimension {
        /// The landmark (or raw landmark) index.
        landmark: usize,
        /// The fine unit's index within the landmark.
        unit: usize,
        /// The observation dimension.
        expected: usize,
        /// The unit's length.
        found: usize,
    },
    /// A landmark has no fine unit, so no fine state space.
    #[error("landmark {landmark} has no fine unit")]
    NoFineUnits {
        /// The landmark index.
        landmark: usize,
    },
    /// A prototype or fine unit holds NaN or an infinity.
    #[error("landmark {landmark} holds a non-finite value")]
    NonFinite {
        /// The landmark (or raw landmark) index.
        landmark: usize,
    },
    /// A landmark has no member.
    #[error("landmark {landmark} has no member")]
    NoMembers {
        /// The landmark index.
        landmark: usize,
    },
    /// A member's operator is not an element of the group.
    #[error(
        "landmark {landmark}, member {member}: operator {operator} is not in a group of {elements}"
    )]
    Operator {
        /// The landmark index.
        landmark: usize,
        /// The member index.
        member: usize,
        /// The stored operator.
        operator: usize,
        /// The group's order.
        elements: usize,
    },
    /// A stabiliser entry is not an element of the group.
    #[error("landmark {landmark}: stabiliser element {element} is not in a group of {elements}")]
    Stabiliser {
        /// The landmark index.
        landmark: usize,
        /// The stored element.
        element: usize,
        /// The group's order.
        elements: usize,
    },
    /// tau is negative or not finite.
    #[error("tau must be finite and >= 0, got {0}")]
    Tau(f32),
    /// The percentile is outside [0, 100].
    #[error("percentile must be in [0, 100], got {0}")]
    Percentile(f32),
    /// An observation of the wrong length.
    #[error("observation has {found} entries, expected {expected}")]
    ObservationDimension {
        /// The observation dimension.
        expected: usize,
        /// The length given.
        found: usize,
    },
    /// Row-major observations whose length is not a multiple of the dimension, or empty.
    #[error("{len} values are not a non-empty whole number of {dim}-entry observations")]
    ObservationRows {
        /// Number of values given.
        len: usize,
        /// The observation dimension.
        dim: usize,
    },
    /// An identification's landmark is not in this set.
    #[error("landmark {landmark} is not in a set of {landmarks}")]
    LandmarkOutOfRange {
        /// The landmark given.
        landmark: usize,
        /// Number of landmarks.
        landmarks: usize,
    },
    /// An identification's element is not in the group.
    #[error("element {element} is not in a group of {elements}")]
    ElementOutOfRange {
        /// The element given.
        element: usize,
        /// The group's order.
        elements: usize,
    },
    /// The group itself is invalid.
    #[error("symmetry group: {0}")]
    Symmetry(#[from] SymmetryError),
}

/// A landmark as perception found it, before symmetry reduction.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RawLandmark {
    /// The landmark's prototype observation.
    pub prototype: Vec<f32>,
    /// The GNG unit weights belonging to it: its fine state space.
    pub fine: Vec<Vec<f32>>,
    /// The GNG unit ids of those units.
    pub units: Vec<usize>,
    /// How many training observations it won.
    pub samples: usize,
}

/// One raw landmark merged into a [`Landmark`].
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Member {
    /// Its GNG unit ids.
    pub units: Vec<usize>,
    /// The element `g` with `canonical ≈ g.member`: which world direction maps to which.
    pub operator: usize,
    /// Training observations it won.
    pub samples: usize,
}

/// A symmetry-reduced landmark: a context.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Landmark {
    /// The canonical member's prototype.
    pub prototype: Vec<f32>,
    /// The fine state space: every member's fine units mapped into the canonical frame.
    pub fine: Vec<Vec<f32>>,
    /// The merged raw landmarks, canonical first (its operator is the identity).
    pub members: Vec<Member>,
    /// The elements leaving the prototype (nearly) unchanged, identity included.
    pub stabiliser: Vec<usize>,
    /// Training observations won by all members.
    pub samples: usize,
}

impl Landmark {
    /// A landmark no other was merged into: one member in the canonical frame (operator and
    /// stabiliser the identity alone) with GNG units `units`, fine units `fine` and `samples`
    /// training observations.
    pub fn unmerged(
        prototype: Vec<f32>,
        fine: Vec<Vec<f32>>,
        units: Vec<usize>,
        samples: usize,
    ) -> Self {
        Self {
            prototype,
            fine,
            members: vec![Member {
                units,
                operator: 0,
                samples,
            }],
            stabiliser: vec![0],
            samples,
        }
    }
}

/// The answer of [`ContextSet::identify`] (eq. 2).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Identification {
    /// The landmark matched.
    pub landmark: usize,
    /// The element `g` mapping the world frame into the landmark's canonical frame.
    pub element: usize,
    /// `|prototype - g.o|` (Euclidean).
    pub distance: f32,
    /// Whether `distance < tau` (always true before [`ContextSet::calibrate_tau`]).
    pub familiar: bool,
}

/// The landmark contexts of a domain, with the group they were reduced under.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "ContextSetRepr", into = "ContextSetRepr")]
pub struct ContextSet {
    group: SymmetryGroup,
    landmarks: Vec<Landmark>,
    merge_distance: f32,
    tau: Option<f32>,
    percentile: Option<f32>,
    /// `g^-1.prototype` for every (landmark, element), landmark-major: `d(P, g.o) =
    /// d(g^-1.P, o)`.
    transformed: Rows,
    /// Every landmark's fine units, for [`ContextSet::fine_state`].
    fine: Vec<Rows>,
}

#[derive(Serialize, Deserialize)]
struct ContextSetRepr {
    group: SymmetryGroup,
    landmarks: Vec<Landmark>,
    merge_distance: f32,
    tau: Option<f32>,
    percentile: Option<f32>,
}

impl TryFrom<ContextSetRepr> for ContextSet {
    type Error = ContextError;
    fn try_from(r: ContextSetRepr) -> Result<Self, Self::Error> {
        let mut set = Self {
            group: r.group,
            landmarks: r.landmarks,
            merge_distance: r.merge_distance,
            tau: r.tau,
            percentile: r.percentile,
            transformed: Rows::default(),
            fine: Vec::new(),
        };
        set.validate()?;
        set.precompute();
        Ok(set)
    }
}

impl From<ContextSet> for ContextSetRepr {
    fn from(s: ContextSet) -> Self {
        Self {
            group: s.group,
            landmarks: s.landmarks,
            merge_distance: s.merge_distance,
            tau: s.tau,
            percentile: s.percentile,
        }
    }
}

/// Observations up to this length are brought into the canonical frame on the stack.
const STACK_DIM: usize = 64;

/// `|a - g.b|^2` without materialising `g.b`: `(g.b)[g(i)] = b[i]`.
fn squared_distance_acted(a: &[f32], images: &[usize], b: &[f32]) -> f32 {
    b.iter()
        .zip(images)
        .map(|(&x, &j)| (a[j] - x) * (a[j] - x))
        .sum()
}

struct UnionFind {
    parent: Vec<usize>,
}

impl UnionFind {
    fn new(n: usize) -> Self {
        Self {
            parent: (0..n).collect(),
        }
    }
    fn find(&mut self, mut x: usize) -> usize {
        while self.parent[x] != x {
            self.parent[x] = self.parent[self.parent[x]];
            x = self.parent[x];
        }
        x
    }
    fn union(&mut self, a: usize, b: usize) {
        let (ra, rb) = (self.find(a), self.find(b));
        // Smaller root wins so the forest does not depend on call order beyond determinism.
        if ra != rb {
            let (lo, hi) = if ra < rb { (ra, rb) } else { (rb, ra) };
            self.parent[hi] = lo;
        }
    }
}

impl ContextSet {
    /// Symmetry-reduces `raw` under `group`: raw landmarks `a`, `b` are one landmark when
    /// `min_g |proto_a - g.proto_b| < merge_distance` (transitively). The canonical member of a
    /// merged landmark is the one with most samples (lowest index on ties); landmarks are ordered
    /// by samples, most first.
    pub fn build(
        raw: Vec<RawLandmark>,
        group: SymmetryGroup,
        merge_distance: f32,
    ) -> Result<Self, ContextError> {
        if !(merge_distance.is_finite() && merge_distance >= 0.0) {
            return Err(ContextError::MergeDistance(merge_distance));
        }
        if raw.is_empty() {
            return Err(ContextError::NoLandmarks);
        }
        let dim = group.observation_dim();
        for (landmark, r) in raw.iter().enumerate() {
            check_landmark_vectors(landmark, &r.prototype, &r.fine, dim)?;
        }
        let threshold = merge_distance * merge_distance;
        let elements = group.elements();
        // Nearest element mapping b onto a, and its squared distance.
        let best_operator = |a: &[f32], b: &[f32]| -> (usize, f32) {
            let mut best = (0, f32::INFINITY);
            for (g, e) in elements.iter().enumerate() {
                let d = squared_distance_acted(a, e.observation.images(), b);
                if d < best.1 {
                    best = (g, d);
                }
            }
            best
        };
        let mut forest = UnionFind::new(raw.len());
        for a in 0..raw.len() {
            for b in (a + 1)..raw.len() {
                if forest.find(a) == forest.find(b) {
                    continue;
                }
                if best_operator(&raw[a].prototype, &raw[b].prototype).1 < threshold {
                    forest.union(a, b);
                }
            }
        }
        let mut orbits: Vec<Vec<usize>> = Vec::new();
        let mut orbit_of_root = vec![usize::MAX; raw.len()];
        for i in 0..raw.len() {
            let root = forest.find(i);
            if orbit_of_root[root] == usize::MAX {
                orbit_of_root[root] = orbits.len();
                orbits.push(Vec::new());
            }
            orbits[orbit_of_root[root]].push(i);
        }
        let mut landmarks: Vec<(usize, Landmark)> = Vec::with_capacity(orbits.len());
        for orbit in orbits {
            // Most samples first, lowest index on ties (orbits are in increasing index order).
            let canonical = orbit.iter().copied().fold(orbit[0], |best, i| {
                if raw[i].samples > raw[best].samples {
                    i
                } else {
                    best
                }
            });
            let prototype = raw[canonical].prototype.clone();
            let mut order = vec![canonical];
            order.extend(orbit.iter().copied().filter(|&i| i != canonical));
            let mut members = Vec::with_capacity(order.len());
            let mut fine = Vec::new();
            for &i in &order {
                let operator = if i == canonical {
                    0
                } else {
                    best_operator(&prototype, &raw[i].prototype).0
                };
                for f in &raw[i].fine {
                    let mut mapped = vec![0.0; dim];
                    elements[operator].observation.apply(f, &mut mapped)?;
                    fine.push(mapped);
                }
                members.push(Member {
                    units: raw[i].units.clone(),
                    operator,
                    samples: raw[i].samples,
                });
            }
            let stabiliser = elements
                .iter()
                .enumerate()
                .filter(|&(g, e)| {
                    g == 0
                        || squared_distance_acted(&prototype, e.observation.images(), &prototype)
                            < threshold
                })
                .map(|(g, _)| g)
                .collect();
            let samples = members.iter().map(|m| m.samples).sum();
            landmarks.push((
                canonical,
                Landmark {
                    prototype,
                    fine,
                    members,
                    stabiliser,
                    samples,
                },
            ));
        }
        landmarks.sort_by(|(ia, a), (ib, b)| b.samples.cmp(&a.samples).then(ia.cmp(ib)));
        let mut set = Self {
            group,
            landmarks: landmarks.into_iter().map(|(_, l)| l).collect(),
            merge_distance,
            tau: None,
            percentile: None,
            transformed: Rows::default(),
            fine: Vec::new(),
        };
        set.precompute();
        Ok(set)
    }

    /// The "raw GNG nodes as contexts" ablation: every unit its own raw landmark (its own
    /// prototype and only fine unit), then [`ContextSet::build`]. A `merge_distance` of 0 keeps
    /// every unit apart.
    pub fn raw_units(
        units: &[Vec<f32>],
        samples: &[usize],
        group: SymmetryGroup,
        merge_distance: f32,
    ) -> Result<Self, ContextError> {
        let raw = units
            .iter()
            .enumerate()
            .map(|(i, u)| RawLandmark {
                prototype: u.clone(),
                fine: vec![u.clone()],
                units: vec![i],
                samples: samples.get(i).copied().unwrap_or(0),
            })
            .collect();
        Self::build(raw, group, merge_distance)
    }

    /// A set from stored parts (as a library file holds them), validated.
    pub fn from_parts(
        group: SymmetryGroup,
        landmarks: Vec<Landmark>,
        merge_distance: f32,
        tau: Option<f32>,
        percentile: Option<f32>,
    ) -> Result<Self, ContextError> {
        Self::try_from(ContextSetRepr {
            group,
            landmarks,
            merge_distance,
            tau,
            percentile,
        })
    }

    fn precompute(&mut self) {
        let dim = self.group.observation_dim();
        let elements = self.group.elements();
        let mut transformed = vec![0.0; self.landmarks.len() * elements.len() * dim];
        let rows = transformed.chunks_exact_mut(dim.max(1));
        let pairs = self
            .landmarks
            .iter()
            .flat_map(|l| elements.iter().map(move |e| (l, e)));
        for (out, (landmark, element)) in rows.zip(pairs) {
            // (g^-1.P)[i] = P[g(i)].
            for (slot, &j) in out.iter_mut().zip(element.observation.images()) {
                *slot = landmark.prototype[j];
            }
        }
        self.transformed = Rows::new(dim, transformed.chunks_exact(dim.max(1)));
        self.fine = self
            .landmarks
            .iter()
            .map(|l| Rows::new(dim, l.fine.iter().map(Vec::as_slice)))
            .collect();
    }

    /// Checks every index and dimension, as needed after loading from disk.
    pub fn validate(&self) -> Result<(), ContextError> {
        if !(self.merge_distance.is_finite() && self.merge_distance >= 0.0) {
            return Err(ContextError::MergeDistance(self.merge_distance));
        }
        if let Some(tau) = self.tau
            && !(tau.is_finite() && tau >= 0.0)
        {
            return Err(ContextError::Tau(tau));
        }
        if let Some(p) = self.percentile
            && !(0.0..=100.0).contains(&p)
        {
            return Err(ContextError::Percentile(p));
        }
        if self.landmarks.is_empty() {
            return Err(ContextError::NoLandmarks);
        }
        let dim = self.group.observation_dim();
        let elements = self.group.len();
        for (landmark, l) in self.landmarks.iter().enumerate() {
            check_landmark_vectors(landmark, &l.prototype, &l.fine, dim)?;
            if l.members.is_empty() {
                return Err(ContextError::NoMembers { landmark });
            }
            for (member, m) in l.members.iter().enumerate() {
                if m.operator >= elements {
                    return Err(ContextError::Operator {
                        landmark,
                        member,
                        operator: m.operator,
                        elements,
                    });
                }
            }
            if let Some(&element) = l.stabiliser.iter().find(|&&g| g >= elements) {
                return Err(ContextError::Stabiliser {
                    landmark,
                    element,
                    elements,
                });
            }
        }
        Ok(())
    }

    /// Eq. 2: the landmark and element minimising `|prototype - g.o|`, ties to the lowest
    /// (landmark, element). One pass over the precomputed `g^-1.prototype`, no allocation.
    pub fn identify(&self, o: &[f32]) -> Result<Identification, ContextError> {
        let dim = self.group.observation_dim();
        if o.len() != dim {
            return Err(ContextError::ObservationDimension {
                expected: dim,
                found: o.len(),
            });
        }
        let n = self.group.len();
        let best = if dim == 0 {
            (0, 0.0)
        } else {
            self.transformed.nearest(o)
        };
        let distance = best.1.sqrt();
        Ok(Identification {
            landmark: best.0 / n,
            element: best.0 % n,
            distance,
            familiar: self.tau.is_none_or(|tau| distance < tau),
        })
    }

    /// [`ContextSet::fine_state`] in `landmark` read through group element `element`: a
    /// rollout's fixed identification, whatever the observation's own distance.
    pub fn fine_state_in(
        &self,
        landmark: usize,
        element: usize,
        o: &[f32],
    ) -> Result<usize, ContextError> {
        let id = Identification {
            landmark,
            element,
            distance: 0.0,
            familiar: true,
        };
        self.fine_state(&id, o)
    }

    /// The nearest fine unit of `id`'s landmark to the canonical observation `g.o`.
    pub fn fine_state(&self, id: &Identification, o: &[f32]) -> Result<usize, ContextError> {
        let dim = self.group.observation_dim();
        if o.len() != dim {
            return Err(ContextError::ObservationDimension {
                expected: dim,
                found: o.len(),
            });
        }
        let landmark = self
            .landmarks
            .get(id.landmark)
            .ok_or(ContextError::LandmarkOutOfRange {
                landmark: id.landmark,
                landmarks: self.landmarks.len(),
            })?;
        let element = self
            .group
            .element(id.element)
            .ok_or(ContextError::ElementOutOfRange {
                element: id.element,
                elements: self.group.len(),
            })?;
        let images = element.observation.images();
        if dim <= STACK_DIM {
            let mut buffer = [0.0f32; STACK_DIM];
            let canonical = &mut buffer[..dim];
            for (&x, &j) in o.iter().zip(images) {
                canonical[j] = x;
            }
            return Ok(self.fine[id.landmark].nearest(canonical).0);
        }
        let mut best = (0, f32::INFINITY);
        for (u, f) in landmark.fine.iter().enumerate() {
            let d = squared_distance_acted(f, images, o);
            if d < best.1 {
                best = (u, d);
            }
        }
        Ok(best.0)
    }

    /// Sets tau to the `percentile` (in [0, 100], nearest rank) of the identification distances
    /// of `observations` (row-major) and returns it.
    pub fn calibrate_tau(
        &mut self,
        observations: &[f32],
        percentile: f32,
    ) -> Result<f32, ContextError> {
        if !(0.0..=100.0).contains(&percentile) {
            return Err(ContextError::Percentile(percentile));
        }
        let dim = self.group.observation_dim();
        if observations.is_empty() || dim == 0 || !observations.len().is_multiple_of(dim) {
            return Err(ContextError::ObservationRows {
                len: observations.len(),
                dim,
            });
        }
        // Each identification is independent: in parallel, collected in order.
        let mut distances = observations
            .par_chunks_exact(dim)
            .map(|o| self.identify(o).map(|id| id.distance))
            .collect::<Result<Vec<f32>, _>>()?;
        distances.sort_by(f32::total_cmp);
        let rank = ((percentile / 100.0) * distances.len() as f32).ceil() as usize;
        let tau = distances[rank.clamp(1, distances.len()) - 1];
        if !tau.is_finite() {
            return Err(ContextError::Tau(tau));
        }
        self.tau = Some(tau);
        self.percentile = Some(percentile);
        Ok(tau)
    }

    /// Sets tau directly (`None`: every observation is familiar).
    pub fn set_tau(&mut self, tau: Option<f32>) -> Result<(), ContextError> {
        if let Some(t) = tau
            && !(t.is_finite() && t >= 0.0)
        {
            return Err(ContextError::Tau(t));
        }
        self.tau = tau;
        self.percentile = None;
        Ok(())
    }

    /// The landmarks, most samples first.
    pub fn landmarks(&self) -> &[Landmark] {
        &self.landmarks
    }

    /// The fine units of `landmark` (at least 1: a landmark without units is one state).
    pub fn fine_units(&self, landmark: usize) -> usize {
        self.landmarks
            .get(landmark)
            .map_or(1, |l| l.fine.len().max(1))
    }

    /// Checks that the contexts fit a domain of `actions` actions, `predicates` predicates and
    /// observations of `observation_dim` entries: their group acts on exactly as many (the
    /// one check of training and of the agents that load a library).
    pub fn check_fit(
        &self,
        actions: usize,
        predicates: usize,
        observation_dim: usize,
    ) -> Result<(), DomainMismatch> {
        let g = &self.group;
        let mismatch = DomainMismatch {
            group_actions: g.actions(),
            group_predicates: g.predicates(),
            group_observation_dim: g.observation_dim(),
            actions,
            predicates,
            observation_dim,
        };
        let fits = (g.actions(), g.predicates(), g.observation_dim())
            == (actions, predicates, observation_dim);
        if fits { Ok(()) } else { Err(mismatch) }
    }

    /// Number of landmarks.
    pub fn len(&self) -> usize {
        self.landmarks.len()
    }

    /// Always false for a built or loaded set.
    pub fn is_empty(&self) -> bool {
        self.landmarks.is_empty()
    }

    /// The group the landmarks were reduced under.
    pub fn group(&self) -> &SymmetryGroup {
        &self.group
    }

    /// The merge distance used by [`ContextSet::build`].
    pub fn merge_distance(&self) -> f32 {
        self.merge_distance
    }

    /// The unfamiliarity threshold, `None` before calibration.
    pub fn tau(&self) -> Option<f32> {
        self.tau
    }

    /// The percentile tau was calibrated at.
    pub fn percentile(&self) -> Option<f32> {
        self.percentile
    }
}

/// A landmark's prototype and fine units: `dim`-long, finite, and at least one unit.
fn check_landmark_vectors(
    landmark: usize,
    prototype: &[f32],
    fine: &[Vec<f32>],
    dim: usize,
) -> Result<(), ContextError> {
    check_vector(landmark, prototype, dim)?;
    if fine.is_empty() {
        return Err(ContextError::NoFineUnits { landmark });
    }
    for (unit, f) in fine.iter().enumerate() {
        if f.len() != dim {
            return Err(ContextError::FineDimension {
                landmark,
                unit,
                expected: dim,
                found: f.len(),
            });
        }
        if f.iter().any(|x| !x.is_finite()) {
            return Err(ContextError::NonFinite { landmark });
        }
    }
    Ok(())
}

fn check_vector(landmark: usize, v: &[f32], dim: usize) -> Result<(), ContextError> {
    if v.len() != dim {
        return Err(ContextError::PrototypeDimension {
            landmark,
            expected: dim,
            found: v.len(),
        });
    }
    if v.iter().any(|x| !x.is_finite()) {
        return Err(ContextError::NonFinite { landmark });
    }
    Ok(())
}
