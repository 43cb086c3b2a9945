//! Skeletonisation: "removing spurious edges which do not affect the topology of the network"
//! (Rosman & Ramamoorthy 2012, section 3).
//!
//! **Rule.** An edge `a-b` is spurious when it is the strictly longest side of a triangle of the
//! network: some unit `c` is joined to both `a` and `b` with `|ac| < |ab|` and `|cb| < |ab|`
//! (Euclidean lengths between unit weights). Every spurious edge is removed; the result is the
//! same whether decided on the original network or edge by edge, longest first, on the shrinking
//! graph, because the witnesses of an edge are strictly shorter and so are still present when it
//! is considered.
//!
//! **Connectivity is preserved.** By induction on length: for a removed edge `a-b` with witness
//! `c`, the shorter edges `a-c` and `c-b` are either kept or removed, and if removed their
//! endpoints are (induction hypothesis) still connected in the skeleton; so `a` and `b` stay
//! connected, and no connected component splits. Strict inequality makes the induction
//! well-founded (ties are kept). The rule thins the dense 2-simplices Fritzke's competitive
//! Hebbian rule builds in high dimension into a sparse graph that keeps the shape.

use petgraph::graph::{NodeIndex, UnGraph};

use crate::model::{GngModel, component_labels, squared_distance};

/// The skeleton of a network: the same units `0..len()` (node `i` of the graph is unit `i`),
/// fewer edges, weighted by Euclidean length.
#[derive(Debug, Clone)]
pub struct Skeleton {
    graph: UnGraph<(), f32>,
    removed: Vec<(usize, usize)>,
}

impl Skeleton {
    /// Skeletonises `model` by the triangle rule of the module documentation.
    pub fn from_model(model: &GngModel) -> Self {
        let length2 = |a: usize, b: usize| squared_distance(model.weights(a), model.weights(b));
        let mut graph = UnGraph::with_capacity(model.len(), model.edge_count());
        for _ in 0..model.len() {
            graph.add_node(());
        }
        let mut removed = Vec::new();
        for (a, b) in model.edges() {
            let ab = length2(a, b);
            let spurious = model.neighbours(a).iter().any(|&c| {
                c != b && model.has_edge(c, b) && length2(a, c) < ab && length2(c, b) < ab
            });
            if spurious {
                removed.push((a, b));
            } else {
                graph.add_edge(NodeIndex::new(a), NodeIndex::new(b), ab.sqrt());
            }
        }
        Self { graph, removed }
    }

    /// The skeleton graph (node weights empty, edge weights = Euclidean lengths).
    pub fn graph(&self) -> &UnGraph<(), f32> {
        &self.graph
    }

    /// Number of units.
    pub fn len(&self) -> usize {
        self.graph.node_count()
    }

    /// Whether the skeleton has no units (never, for a skeleton of a `GngModel`).
    pub fn is_empty(&self) -> bool {
        self.graph.node_count() == 0
    }

    /// Number of kept edges.
    pub fn edge_count(&self) -> usize {
        self.graph.edge_count()
    }

    /// Kept edges `(a, b)` with `a < b`, in the model's edge order.
    pub fn edges(&self) -> impl Iterator<Item = (usize, usize)> + '_ {
        self.graph.edge_indices().filter_map(|e| {
            self.graph
                .edge_endpoints(e)
                .map(|(a, b)| (a.index(), b.index()))
        })
    }

    /// Neighbours of unit `i` in the skeleton (empty when out of range).
    pub fn neighbours(&self, i: usize) -> impl Iterator<Item = usize> + '_ {
        let node = (i < self.len()).then(|| NodeIndex::new(i));
        node.into_iter()
            .flat_map(|n| self.graph.neighbors(n).map(|m| m.index()))
    }

    /// Edges removed as spurious, `(a, b)` with `a < b`.
    pub fn removed_edges(&self) -> &[(usize, usize)] {
        &self.removed
    }

    /// Connected component label of each unit, `0..count` in order of first unit.
    pub fn component_labels(&self) -> Vec<usize> {
        component_labels(self.len(), self.edges())
    }

    /// Number of connected components (equal to the model's, see the module documentation).
    pub fn component_count(&self) -> usize {
        self.component_labels()
            .into_iter()
            .max()
            .map_or(0, |m| m + 1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn longest_side_of_a_triangle_goes() {
        // Right triangle 0=(0,0), 1=(1,0), 2=(0,1): the hypotenuse 1-2 is spurious.
        let m = GngModel::from_parts(
            2,
            vec![0.0, 0.0, 1.0, 0.0, 0.0, 1.0],
            vec![(0, 1, 0), (0, 2, 0), (1, 2, 0)],
        )
        .unwrap();
        let s = Skeleton::from_model(&m);
        assert_eq!(s.removed_edges(), &[(1, 2)]);
        assert_eq!(s.edge_count(), 2);
        assert_eq!(s.component_count(), 1);
    }

    #[test]
    fn equilateral_triangle_is_kept() {
        let h = 3.0f32.sqrt() / 2.0;
        let m = GngModel::from_parts(
            2,
            vec![0.0, 0.0, 1.0, 0.0, 0.5, h],
            vec![(0, 1, 0), (0, 2, 0), (1, 2, 0)],
        )
        .unwrap();
        // Lengths are equal up to rounding; at most the one rounded longest side can go.
        assert!(Skeleton::from_model(&m).edge_count() >= 2);
    }

    fn random_model() -> impl Strategy<Value = GngModel> {
        (3usize..25).prop_flat_map(|n| {
            (
                proptest::collection::vec(-1.0f32..1.0, n * 3),
                proptest::collection::vec((0..n, 0..n), 0..n * 3),
            )
                .prop_map(move |(weights, pairs)| {
                    let mut edges = Vec::new();
                    for (a, b) in pairs {
                        let (a, b) = (a.min(b), a.max(b));
                        if a != b && !edges.iter().any(|&(x, y, _)| (x, y) == (a, b)) {
                            edges.push((a, b, 0));
                        }
                    }
                    GngModel::from_parts(3, weights, edges).unwrap()
                })
        })
    }

    proptest! {
        #[test]
        fn skeletonising_never_changes_the_components(model in random_model()) {
            let skeleton = Skeleton::from_model(&model);
            prop_assert_eq!(skeleton.component_labels(), model.component_labels());
            prop_assert_eq!(skeleton.edge_count() + skeleton.removed_edges().len(),
                model.edge_count());
        }
    }
}
