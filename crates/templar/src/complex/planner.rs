//! A backward planner over an abstract graph of contexts (section 6: "the agent reasons
//! iteratively backwards from the goal").
//!
//! Nodes are abstract states (contexts, or contexts x simplices: the domain decides); an edge is
//! an option (a capability or a simplex) that moves the agent from one node to another with a
//! length cost `l` and a success probability `p` (from robustness or the [`super::TransitionModel`]).
//!
//! Formulation: each edge costs `c = l - w ln p` with failure weight `w >= 0`, and the planner
//! minimises the sum along a path, i.e. `L - w ln(prod p)`: the path length plus `w` times the
//! negative log-probability that every option on it succeeds. `w = 0` gives the shortest path,
//! large `w` the most reliable one; edges with `p = 0` are never used. Since `c >= 0`, Dijkstra
//! from the goal on the reversed edges gives the exact cost-to-go of every node and the best
//! next edge to take from it.
//!
//! ```
//! use templar::complex::planner::{AbstractGraph, Edge, Planner};
//! let graph = AbstractGraph::new(3, vec![
//!     Edge { from: 0, to: 2, length: 1.0, success: 0.1, label: 0 },
//!     Edge { from: 0, to: 1, length: 1.0, success: 1.0, label: 1 },
//!     Edge { from: 1, to: 2, length: 1.0, success: 1.0, label: 2 },
//! ]).unwrap();
//! let mut planner = Planner::new(graph, 1.0, &[2]).unwrap();
//! assert_eq!(planner.next_edge(0), Some(1)); // 2 + 0 beats 1 - ln 0.1 = 3.3
//! planner.set_success(1, 0.01).unwrap();
//! assert_eq!(planner.next_edge(0), Some(0));
//! ```

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// One option between two nodes.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Edge {
    /// Source node.
    pub from: usize,
    /// Target node.
    pub to: usize,
    /// Length cost (>= 0, finite).
    pub length: f64,
    /// Success probability in [0, 1].
    pub success: f64,
    /// The domain's label (a capability or simplex id), carried through untouched.
    pub label: usize,
}

/// Invalid graphs and queries.
#[derive(Debug, Error, PartialEq)]
pub enum PlannerError {
    /// An edge endpoint is not a node.
    #[error("edge {edge} connects {from} -> {to}, but there are only {nodes} nodes")]
    Endpoint {
        /// Edge index.
        edge: usize,
        /// Its source.
        from: usize,
        /// Its target.
        to: usize,
        /// Number of nodes.
        nodes: usize,
    },
    /// An edge length is negative or not finite.
    #[error("edge {edge} has length {length}; it must be finite and >= 0")]
    Length {
        /// Edge index.
        edge: usize,
        /// The length.
        length: f64,
    },
    /// A success probability is outside [0, 1].
    #[error("edge {edge} has success probability {success}; it must lie in [0, 1]")]
    Success {
        /// Edge index.
        edge: usize,
        /// The probability.
        success: f64,
    },
    /// The failure weight is negative or not finite.
    #[error("failure weight {0} must be finite and >= 0")]
    FailureWeight(f64),
    /// A goal is not a node.
    #[error("goal {goal} is not a node (there are {nodes})")]
    Goal {
        /// The goal.
        goal: usize,
        /// Number of nodes.
        nodes: usize,
    },
    /// The edge index does not exist.
    #[error("no edge {0}")]
    NoEdge(usize),
}

/// Nodes `0..nodes` and validated edges. Built per query by the domain (from capabilities and
/// the transition model), so it has no file form.
#[derive(Clone, Debug, PartialEq)]
pub struct AbstractGraph {
    nodes: usize,
    edges: Vec<Edge>,
    /// The edges into each node, ascending, for the backward search: those into `v` are
    /// `incoming[starts[v]..starts[v + 1]]` (one list for all nodes, not one per node).
    incoming: Vec<usize>,
    starts: Vec<usize>,
}

fn check_edge(i: usize, e: &Edge, nodes: usize) -> Result<(), PlannerError> {
    if e.from >= nodes || e.to >= nodes {
        return Err(PlannerError::Endpoint {
            edge: i,
            from: e.from,
            to: e.to,
            nodes,
        });
    }
    if !(e.length.is_finite() && e.length >= 0.0) {
        return Err(PlannerError::Length {
            edge: i,
            length: e.length,
        });
    }
    if !(0.0..=1.0).contains(&e.success) {
        return Err(PlannerError::Success {
            edge: i,
            success: e.success,
        });
    }
    Ok(())
}

impl AbstractGraph {
    /// A graph of `nodes` nodes; every edge is validated.
    pub fn new(nodes: usize, edges: Vec<Edge>) -> Result<Self, PlannerError> {
        let mut starts = vec![0; nodes + 1];
        for (i, e) in edges.iter().enumerate() {
            check_edge(i, e, nodes)?;
            starts[e.to + 1] += 1;
        }
        for v in 0..nodes {
            starts[v + 1] += starts[v];
        }
        let mut incoming = vec![0; edges.len()];
        let mut next = starts.clone();
        for (i, e) in edges.iter().enumerate() {
            incoming[next[e.to]] = i;
            next[e.to] += 1;
        }
        Ok(Self {
            nodes,
            edges,
            incoming,
            starts,
        })
    }

    /// The edges into `node`, ascending.
    fn incoming(&self, node: usize) -> &[usize] {
        &self.incoming[self.starts[node]..self.starts[node + 1]]
    }

    /// Number of nodes.
    pub fn nodes(&self) -> usize {
        self.nodes
    }

    /// The edges, by index.
    pub fn edges(&self) -> &[Edge] {
        &self.edges
    }

    /// Sets the success probability of edge `edge` (e.g. after an observed failure).
    pub fn set_success(&mut self, edge: usize, success: f64) -> Result<(), PlannerError> {
        let nodes = self.nodes;
        let e = self.edges.get_mut(edge).ok_or(PlannerError::NoEdge(edge))?;
        let mut updated = *e;
        updated.success = success;
        check_edge(edge, &updated, nodes)?;
        *e = updated;
        Ok(())
    }
}

/// The cost-to-go of every node and the best edge out of it.
#[derive(Clone, Debug, PartialEq)]
pub struct Plan {
    /// `cost_to_go[v]`, infinite if no goal is reachable from `v`.
    pub cost_to_go: Vec<f64>,
    /// The edge to take from `v` (`None` at a goal or if unreachable).
    pub next_edge: Vec<Option<usize>>,
}

#[derive(PartialEq)]
struct Entry {
    cost: f64,
    node: usize,
}

impl Eq for Entry {}

impl Ord for Entry {
    fn cmp(&self, other: &Self) -> Ordering {
        // Min-heap on cost, then on node id, so ties settle deterministically.
        other
            .cost
            .total_cmp(&self.cost)
            .then_with(|| other.node.cmp(&self.node))
    }
}

impl PartialOrd for Entry {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

/// The edge cost `l - w ln p` (infinite for `p = 0`).
pub fn edge_cost(edge: &Edge, failure_weight: f64) -> f64 {
    if edge.success <= 0.0 {
        f64::INFINITY
    } else {
        // `-ln p` is >= 0 for p <= 1; the max guards against -0.0.
        edge.length + failure_weight * (-edge.success.ln()).max(0.0)
    }
}

/// Dijkstra from `goals` on the reversed edges of `graph`. Among equal-cost edges out of a
/// node, the lowest edge index wins.
pub fn plan(
    graph: &AbstractGraph,
    failure_weight: f64,
    goals: &[usize],
) -> Result<Plan, PlannerError> {
    if !(failure_weight.is_finite() && failure_weight >= 0.0) {
        return Err(PlannerError::FailureWeight(failure_weight));
    }
    let n = graph.nodes;
    let mut cost_to_go = vec![f64::INFINITY; n];
    let mut next_edge = vec![None; n];
    let mut settled = vec![false; n];
    let mut heap = BinaryHeap::new();
    for &g in goals {
        if g >= n {
            return Err(PlannerError::Goal { goal: g, nodes: n });
        }
        cost_to_go[g] = 0.0;
        heap.push(Entry { cost: 0.0, node: g });
    }
    while let Some(Entry { cost, node }) = heap.pop() {
        if settled[node] {
            continue;
        }
        settled[node] = true;
        for &i in graph.incoming(node) {
            let e = &graph.edges[i];
            if settled[e.from] {
                continue;
            }
            let c = cost + edge_cost(e, failure_weight);
            if !c.is_finite() {
                continue;
            }
            let better = c < cost_to_go[e.from]
                || (c == cost_to_go[e.from] && next_edge[e.from].is_some_and(|j| i < j));
            if better {
                cost_to_go[e.from] = c;
                next_edge[e.from] = Some(i);
                heap.push(Entry {
                    cost: c,
                    node: e.from,
                });
            }
        }
    }
    Ok(Plan {
        cost_to_go,
        next_edge,
    })
}

/// A graph, goals and the current plan, replanned after every change.
#[derive(Clone, Debug, PartialEq)]
pub struct Planner {
    graph: AbstractGraph,
    failure_weight: f64,
    goals: Vec<usize>,
    plan: Plan,
}

impl Planner {
    /// Plans toward `goals` on `graph`.
    pub fn new(
        graph: AbstractGraph,
        failure_weight: f64,
        goals: &[usize],
    ) -> Result<Self, PlannerError> {
        let plan = plan(&graph, failure_weight, goals)?;
        Ok(Self {
            graph,
            failure_weight,
            goals: goals.to_vec(),
            plan,
        })
    }

    /// The graph.
    pub fn graph(&self) -> &AbstractGraph {
        &self.graph
    }

    /// The current plan.
    pub fn plan(&self) -> &Plan {
        &self.plan
    }

    /// The best edge out of `node` (`None` at a goal, if unreachable, or not a node).
    pub fn next_edge(&self, node: usize) -> Option<usize> {
        self.plan.next_edge.get(node).copied().flatten()
    }

    /// The cost-to-go of `node` (infinite if unreachable or not a node).
    pub fn cost_to_go(&self, node: usize) -> f64 {
        self.plan
            .cost_to_go
            .get(node)
            .copied()
            .unwrap_or(f64::INFINITY)
    }

    /// The edges of the plan from `node` to a goal (empty at a goal or if unreachable).
    pub fn path(&self, node: usize) -> Vec<usize> {
        let mut path = Vec::new();
        let mut v = node;
        // Costs strictly decrease along the plan except on zero-cost edges; the bound keeps
        // even those from looping.
        while let Some(e) = self.next_edge(v) {
            if path.len() >= self.graph.nodes {
                break;
            }
            path.push(e);
            v = self.graph.edges[e].to;
        }
        path
    }

    /// Updates edge `edge`'s success probability and replans.
    pub fn set_success(&mut self, edge: usize, success: f64) -> Result<(), PlannerError> {
        self.graph.set_success(edge, success)?;
        self.replan()
    }

    /// Recomputes the plan (after edits to the graph or goals).
    pub fn replan(&mut self) -> Result<(), PlannerError> {
        self.plan = plan(&self.graph, self.failure_weight, &self.goals)?;
        Ok(())
    }

    /// Changes the goals and replans.
    pub fn set_goals(&mut self, goals: &[usize]) -> Result<(), PlannerError> {
        self.goals = goals.to_vec();
        self.replan()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn edge(from: usize, to: usize, length: f64, success: f64) -> Edge {
        Edge {
            from,
            to,
            length,
            success,
            label: from * 10 + to,
        }
    }

    #[test]
    fn invalid_graphs_and_queries_are_rejected_by_variant() {
        assert!(matches!(
            AbstractGraph::new(2, vec![edge(0, 2, 1.0, 1.0)]),
            Err(PlannerError::Endpoint { edge: 0, .. })
        ));
        assert!(matches!(
            AbstractGraph::new(2, vec![edge(0, 1, -1.0, 1.0)]),
            Err(PlannerError::Length { .. })
        ));
        assert!(matches!(
            AbstractGraph::new(2, vec![edge(0, 1, 1.0, 1.5)]),
            Err(PlannerError::Success { .. })
        ));
        let g = AbstractGraph::new(2, vec![edge(0, 1, 1.0, 0.5)]).unwrap();
        assert!(matches!(
            plan(&g, -1.0, &[1]),
            Err(PlannerError::FailureWeight(_))
        ));
        assert!(matches!(
            plan(&g, 1.0, &[2]),
            Err(PlannerError::Goal { .. })
        ));
        let mut p = Planner::new(g, 1.0, &[1]).unwrap();
        assert_eq!(p.set_success(3, 0.5), Err(PlannerError::NoEdge(3)));
        assert!(p.set_success(0, f64::NAN).is_err());
        assert_eq!(p.graph().edges()[0].success, 0.5);
    }

    #[test]
    fn zero_probability_edges_are_never_used_and_unreachable_nodes_have_no_edge() {
        let g = AbstractGraph::new(3, vec![edge(0, 1, 1.0, 0.0), edge(2, 1, 1.0, 1.0)]).unwrap();
        let p = Planner::new(g, 1.0, &[1]).unwrap();
        assert_eq!(p.next_edge(0), None);
        assert!(p.cost_to_go(0).is_infinite());
        assert_eq!(p.path(2), vec![1]);
        assert_eq!(p.path(1), Vec::<usize>::new());
    }
}
