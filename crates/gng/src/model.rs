//! The trained network: compact units `0..len()`, weights, edges with ages, errors.

use serde::{Deserialize, Serialize};

use crate::errors::ModelError;

const LANES: usize = 8;

/// Squared Euclidean distance, written with eight independent accumulators so that the compiler
/// turns it into SIMD code (a plain fold is a serial dependency it may not reorder).
#[inline]
pub(crate) fn squared_distance(a: &[f32], b: &[f32]) -> f32 {
    let mut acc = [0.0f32; LANES];
    let tail = add_squares(&mut acc, a, b);
    reduce(&acc) + tail
}

/// [`squared_distance`] (the same bits) if it is below `bound`, else `None`, from the first
/// half of the coordinates when they already reach it: every term is >= 0 and float addition
/// is monotone, so the accumulators halfway, reduced the same way, bound the whole sum below.
#[inline]
pub(crate) fn squared_distance_below(a: &[f32], b: &[f32], bound: f32) -> Option<f32> {
    let mut acc = [0.0f32; LANES];
    let half = a.len().min(b.len()) / (2 * LANES) * LANES;
    if half > 0 {
        add_squares(&mut acc, &a[..half], &b[..half]);
        if reduce(&acc) >= bound {
            return None;
        }
    }
    let tail = add_squares(&mut acc, &a[half..], &b[half..]);
    let d = reduce(&acc) + tail;
    (d < bound).then_some(d)
}

/// Adds `(a[i] - b[i])^2` to `acc[i % LANES]` over the whole chunks of `LANES` and returns the
/// sum over the rest.
#[inline]
fn add_squares(acc: &mut [f32; LANES], a: &[f32], b: &[f32]) -> f32 {
    let ca = a.chunks_exact(LANES);
    let cb = b.chunks_exact(LANES);
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        for k in 0..LANES {
            let d = x[k] - y[k];
            acc[k] += d * d;
        }
    }
    let mut tail = 0.0f32;
    for (x, y) in ra.iter().zip(rb) {
        let d = x - y;
        tail += d * d;
    }
    tail
}

#[inline]
fn reduce(acc: &[f32; LANES]) -> f32 {
    ((acc[0] + acc[4]) + (acc[1] + acc[5])) + ((acc[2] + acc[6]) + (acc[3] + acc[7]))
}

/// The two units nearest to `x` in a unit-major weight array with at least two units:
/// `(s1, squared distance, s2, squared distance)`. Ties go to the lower index.
#[inline]
pub(crate) fn two_nearest_in(weights: &[f32], dim: usize, x: &[f32]) -> (usize, f32, usize, f32) {
    let (mut s1, mut d1, mut s2, mut d2) = (0usize, f32::INFINITY, 0usize, f32::INFINITY);
    for (i, w) in weights.chunks_exact(dim).enumerate() {
        // Only a unit nearer than the second nearest so far changes the answer.
        let Some(d) = squared_distance_below(w, x, d2) else {
            continue;
        };
        if d < d1 {
            s2 = s1;
            d2 = d1;
            s1 = i;
            d1 = d;
        } else {
            s2 = i;
            d2 = d;
        }
    }
    (s1, d1, s2, d2)
}

/// One edge of the network, `a < b`, with its age (samples since it was last refreshed by a
/// winner/runner-up pair).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Edge {
    /// Lower unit index.
    pub a: usize,
    /// Higher unit index.
    pub b: usize,
    /// Age in samples.
    pub age: u32,
}

/// Serialised form: the adjacency lists are derived, so they are rebuilt (and the whole model
/// validated) on load rather than trusted.
#[derive(Serialize, Deserialize)]
struct ModelData {
    dim: usize,
    weights: Vec<f32>,
    errors: Vec<f64>,
    edges: Vec<Edge>,
    samples_seen: u64,
}

/// A trained Growing Neural Gas: units `0..len()` with weight vectors, accumulated errors and an
/// undirected edge set (the induced Delaunay triangulation Fritzke's rule approximates).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "ModelData", into = "ModelData")]
pub struct GngModel {
    pub(crate) dim: usize,
    pub(crate) weights: Vec<f32>,
    pub(crate) errors: Vec<f64>,
    pub(crate) edges: Vec<Edge>,
    pub(crate) neighbours: Vec<Vec<usize>>,
    pub(crate) samples_seen: u64,
}

impl TryFrom<ModelData> for GngModel {
    type Error = ModelError;
    fn try_from(m: ModelData) -> Result<Self, ModelError> {
        let mut model = GngModel::from_parts(
            m.dim,
            m.weights,
            m.edges.iter().map(|e| (e.a, e.b, e.age)).collect(),
        )?;
        if m.errors.len() != model.len() {
            return Err(ModelError::ErrorCount {
                errors: m.errors.len(),
                units: model.len(),
            });
        }
        model.errors = m.errors;
        model.samples_seen = m.samples_seen;
        Ok(model)
    }
}

impl From<GngModel> for ModelData {
    fn from(m: GngModel) -> Self {
        ModelData {
            dim: m.dim,
            weights: m.weights,
            errors: m.errors,
            edges: m.edges,
            samples_seen: m.samples_seen,
        }
    }
}

impl GngModel {
    /// Builds a model from unit weights (unit-major, `dim` values each) and edges
    /// `(a, b, age)`; errors start at zero. Useful to load a network from elsewhere or to
    /// continue training it with `partial_fit`.
    pub fn from_parts(
        dim: usize,
        weights: Vec<f32>,
        edges: Vec<(usize, usize, u32)>,
    ) -> Result<Self, ModelError> {
        if dim == 0 {
            return Err(ModelError::ZeroDimension);
        }
        if !weights.len().is_multiple_of(dim) {
            return Err(ModelError::RaggedWeights {
                len: weights.len(),
                dim,
            });
        }
        let units = weights.len() / dim;
        if units < 2 {
            return Err(ModelError::TooFewUnits(units));
        }
        if let Some(i) = weights.iter().position(|w| !w.is_finite()) {
            return Err(ModelError::NotFinite(i));
        }
        let mut neighbours = vec![Vec::new(); units];
        let mut list = Vec::with_capacity(edges.len());
        for (k, &(a, b, age)) in edges.iter().enumerate() {
            for unit in [a, b] {
                if unit >= units {
                    return Err(ModelError::EdgeOutOfRange {
                        edge: k,
                        unit,
                        units,
                    });
                }
            }
            if a == b {
                return Err(ModelError::SelfLoop(k));
            }
            let (a, b) = (a.min(b), a.max(b));
            if neighbours[a].contains(&b) {
                return Err(ModelError::DuplicateEdge(k));
            }
            neighbours[a].push(b);
            neighbours[b].push(a);
            list.push(Edge { a, b, age });
        }
        list.sort_by_key(|e| (e.a, e.b));
        for n in &mut neighbours {
            n.sort_unstable();
        }
        Ok(Self {
            dim,
            weights,
            errors: vec![0.0; units],
            edges: list,
            neighbours,
            samples_seen: 0,
        })
    }

    /// Number of units.
    pub fn len(&self) -> usize {
        self.errors.len()
    }

    /// Always false: a model has at least two units.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Dimension of the weight vectors.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// Weight vector of unit `i`. Panics when `i >= len()`.
    pub fn weights(&self, i: usize) -> &[f32] {
        &self.weights[i * self.dim..(i + 1) * self.dim]
    }

    /// All weights, unit-major (`len() * dim()` values).
    pub fn all_weights(&self) -> &[f32] {
        &self.weights
    }

    /// Accumulated (decayed) error of unit `i`. Panics when `i >= len()`.
    pub fn error(&self, i: usize) -> f64 {
        self.errors[i]
    }

    /// Number of edges.
    pub fn edge_count(&self) -> usize {
        self.edges.len()
    }

    /// Edges as `(a, b)` with `a < b`, sorted.
    pub fn edges(&self) -> impl ExactSizeIterator<Item = (usize, usize)> + '_ {
        self.edges.iter().map(|e| (e.a, e.b))
    }

    /// Edges with their ages, sorted.
    pub fn edges_with_age(&self) -> &[Edge] {
        &self.edges
    }

    /// Topological neighbours of unit `i`, sorted. Panics when `i >= len()`.
    pub fn neighbours(&self, i: usize) -> &[usize] {
        &self.neighbours[i]
    }

    /// Whether units `a` and `b` share an edge.
    pub fn has_edge(&self, a: usize, b: usize) -> bool {
        self.neighbours
            .get(a)
            .is_some_and(|n| n.binary_search(&b).is_ok())
    }

    /// Total number of samples the network was trained on (over all `fit`/`partial_fit` calls).
    pub fn samples_seen(&self) -> u64 {
        self.samples_seen
    }

    /// The unit nearest to `x` and its **squared** Euclidean distance.
    /// Panics when `x.len() != dim()`.
    pub fn nearest(&self, x: &[f32]) -> (usize, f32) {
        let (s1, d1, _, _) = self.two_nearest(x);
        (s1, d1)
    }

    /// The two nearest units `(s1, d1, s2, d2)` with **squared** distances, `d1 <= d2`.
    /// Panics when `x.len() != dim()`.
    pub fn two_nearest(&self, x: &[f32]) -> (usize, f32, usize, f32) {
        assert_eq!(
            x.len(),
            self.dim,
            "query dimension differs from the model's"
        );
        two_nearest_in(&self.weights, self.dim, x)
    }

    /// Connected component label of every unit (labels `0..count`, in order of first unit).
    pub fn component_labels(&self) -> Vec<usize> {
        component_labels(self.len(), self.edges())
    }

    /// Number of connected components of the network.
    pub fn component_count(&self) -> usize {
        self.component_labels()
            .into_iter()
            .max()
            .map_or(0, |m| m + 1)
    }
}

/// Connected component labels by union-find, relabelled `0..count` in order of first unit.
pub(crate) fn component_labels(
    units: usize,
    edges: impl Iterator<Item = (usize, usize)>,
) -> Vec<usize> {
    let mut parent: Vec<usize> = (0..units).collect();
    fn find(parent: &mut [usize], mut i: usize) -> usize {
        while parent[i] != i {
            parent[i] = parent[parent[i]];
            i = parent[i];
        }
        i
    }
    for (a, b) in edges {
        let (ra, rb) = (find(&mut parent, a), find(&mut parent, b));
        if ra != rb {
            parent[ra.max(rb)] = ra.min(rb);
        }
    }
    let mut label = vec![usize::MAX; units];
    let mut next = 0;
    (0..units)
        .map(|i| {
            let r = find(&mut parent, i);
            if label[r] == usize::MAX {
                label[r] = next;
                next += 1;
            }
            label[r]
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn squared_distance_matches_definition_for_odd_lengths() {
        let a: Vec<f32> = (0..19).map(|i| i as f32).collect();
        let b = vec![1.0f32; 19];
        // sum_{i=0}^{18} (i - 1)^2 = 1 + sum_{k=0}^{17} k^2 = 1 + 1785
        assert_eq!(squared_distance(&a, &b), 1786.0);
    }

    #[test]
    fn the_bounded_distance_is_the_distance_below_its_bound() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        // The bound `partial` (the first half's sum) is reached halfway: the early answer.
        for dim in [1, 7, 8, 15, 16, 17, 32, 36, 64] {
            for _ in 0..200 {
                let a: Vec<f32> = (0..dim).map(|_| rng.random_range(-2.0..2.0)).collect();
                let b: Vec<f32> = (0..dim).map(|_| rng.random_range(-2.0..2.0)).collect();
                let d = squared_distance(&a, &b);
                let partial = squared_distance(&a[..dim / 16 * 8], &b[..dim / 16 * 8]);
                for bound in [d, d * 0.5, d * 1.5, partial, f32::INFINITY] {
                    let below = squared_distance_below(&a, &b, bound);
                    assert_eq!(below.map(f32::to_bits), (d < bound).then_some(d.to_bits()));
                }
            }
        }
    }

    #[test]
    fn two_nearest_equals_the_full_scan() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
        for dim in [2, 16, 33] {
            for units in [2, 3, 40] {
                let w: Vec<f32> = (0..units * dim)
                    .map(|_| rng.random_range(-1.0..1.0))
                    .collect();
                let x: Vec<f32> = (0..dim).map(|_| rng.random_range(-1.0..1.0)).collect();
                let d: Vec<f32> = w.chunks(dim).map(|u| squared_distance(u, &x)).collect();
                let mut order: Vec<usize> = (0..units).collect();
                order.sort_by(|&i, &j| d[i].total_cmp(&d[j]).then(i.cmp(&j)));
                let (s1, s2) = (order[0], order[1]);
                assert_eq!(two_nearest_in(&w, dim, &x), (s1, d[s1], s2, d[s2]));
            }
        }
    }

    #[test]
    fn two_nearest_orders_by_distance() {
        let w = [0.0, 0.0, 5.0, 5.0, 1.0, 0.0, 3.0, 0.0];
        let (s1, d1, s2, d2) = two_nearest_in(&w, 2, &[0.9, 0.0]);
        assert_eq!((s1, s2), (2, 0));
        assert!(
            (d1 - 0.01).abs() < 1e-6 && (d2 - 0.81).abs() < 1e-6,
            "{d1} {d2}"
        );
    }

    #[test]
    fn from_parts_rejects_bad_edges() {
        let w = vec![0.0; 6];
        assert_eq!(
            GngModel::from_parts(2, w.clone(), vec![(0, 3, 0)]),
            Err(ModelError::EdgeOutOfRange {
                edge: 0,
                unit: 3,
                units: 3
            })
        );
        assert_eq!(
            GngModel::from_parts(2, w.clone(), vec![(1, 1, 0)]),
            Err(ModelError::SelfLoop(0))
        );
        assert_eq!(
            GngModel::from_parts(2, w.clone(), vec![(0, 1, 0), (1, 0, 0)]),
            Err(ModelError::DuplicateEdge(1))
        );
        assert_eq!(
            GngModel::from_parts(2, vec![0.0; 2], vec![]),
            Err(ModelError::TooFewUnits(1))
        );
    }

    #[test]
    fn components_of_two_pairs() {
        let m =
            GngModel::from_parts(1, vec![0.0, 1.0, 5.0, 6.0], vec![(0, 1, 0), (2, 3, 0)]).unwrap();
        assert_eq!(m.component_labels(), vec![0, 0, 1, 1]);
        assert_eq!(m.component_count(), 2);
    }

    #[test]
    fn deserialising_rejects_inconsistent_model() {
        let bad = r#"{"dim":1,"weights":[0.0,1.0],"errors":[0.0],"edges":[],"samples_seen":0}"#;
        let err = serde_json::from_str::<GngModel>(bad)
            .unwrap_err()
            .to_string();
        assert!(err.contains("1 errors for 2 units"), "{err}");
    }
}
