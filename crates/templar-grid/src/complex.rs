//! The complex agent (section 6) in the grid: a plan over the capability complex grounded in
//! the static map, found backwards from the goal, and simplices executed jointly.
//!
//! **Places** are the free cells. At each, the context is predicted from the static patch
//! (walls only) and identified (eq. 2). **Edges** go to the four neighbours: along world
//! predicate `p`, when the predicted context serves `p` with capability `c`, the success is
//! the option success of the core ([`OptionModel::capability_success`], `(1 - delta_c)` times
//! the [`TransitionWeighting::Available`] factor), at least [`UNSERVED_SUCCESS`], which a move
//! no capability serves (or from an unfamiliar patch) gets: the agent can always make the move
//! by the plan alone, and the graph stays connected (a capability no robustness world showed
//! has delta 1). The core's
//! backward planner ([`Planner`]) with failure weight [`FAILURE_WEIGHT`] gives every cell its
//! cost-to-go: cells plus `w` times the negative log-probability that every option succeeds.
//!
//! **Execution.** Where no option runs, the agent identifies its patch and takes the
//! predicates whose edges lie on a best route (cost of the edge plus the neighbour's
//! cost-to-go equals the cell's: two of them where both E and N lead down the plan); among
//! the capabilities serving them it executes the highest-dimensional simplex of the complex
//! ([`choose_simplex`]: "keep options open"), the blend of its members among the moves along
//! their predicates, until [`crate::rollout::judge`] ends the conjunction's episode, as in
//! joint training rollouts. Where nothing serves, it follows the plan's next edge.

use std::collections::HashMap;

use templar::agent::{AgentError, Choice, Execution};
use templar::complex::planner::{AbstractGraph, Edge, Planner, PlannerError};
use templar::complex::{OptionModel, TransitionWeighting, choose_simplex};
use templar::library::CapabilityLibrary;

use crate::agent::{PREDICATES, WAIT};
use crate::map::{Cell, DIRECTIONS};
use crate::obstacles::Obstacles;
use crate::patch::{self, DIM};
use crate::rollout;
use crate::world::World;

/// Weight of `-ln(success)` against one cell of travel.
pub const FAILURE_WEIGHT: f64 = 1.0;
/// Success of a move no capability of the predicted context serves.
pub const UNSERVED_SUCCESS: f64 = 0.5;
/// Slack when comparing costs-to-go (they are sums of floats).
const TIE: f64 = 1e-9;

/// The plan of one world: places, edges and cost-to-go (see the module docs).
#[derive(Debug, Clone)]
pub struct ComplexPlan {
    node: HashMap<Cell, usize>,
    /// `edge[n][p]`: the edge out of node `n` along predicate `p`.
    edge: Vec<[Option<usize>; PREDICATES]>,
    planner: Planner,
}

impl ComplexPlan {
    /// Builds the places of `world`'s static map for `library` and plans back from the goal.
    pub fn build(library: &CapabilityLibrary, world: &World) -> Result<Self, PlannerError> {
        let cells = world.map.free_cells();
        let node: HashMap<Cell, usize> = cells.iter().enumerate().map(|(i, &c)| (c, i)).collect();
        let walls_only = Obstacles::new(Vec::new(), 0.0, 0);
        let mut patch = [0.0; DIM];
        let identified: Vec<_> = cells
            .iter()
            .map(|&c| {
                patch::observe(&world.map, &walls_only, c, &mut patch);
                library
                    .contexts
                    .identify(&patch)
                    .ok()
                    .filter(|id| id.familiar)
            })
            .collect();
        let model = OptionModel {
            capabilities: &library.capabilities,
            complex: &library.complex,
            joint: &library.joint,
            transitions: &library.transitions,
            contexts: library.contexts.len(),
            weighting: TransitionWeighting::Available,
        };
        let group = library.contexts.group();
        let mut edges = Vec::new();
        let mut edge = vec![[None; PREDICATES]; cells.len()];
        for (from, &c) in cells.iter().enumerate() {
            for (p, d) in DIRECTIONS.iter().enumerate() {
                let Some(&to) = node.get(&(c.0 + d.0, c.1 + d.1)) else {
                    continue;
                };
                let next = identified[to].map_or(model.contexts, |id| id.landmark);
                let success = identified[from]
                    .and_then(|id| {
                        let capability = library.capabilities.serving(&id, p, group)?;
                        Some(model.capability_success(capability, id.landmark, next))
                    })
                    // The agent can always make the move by the plan alone.
                    .map_or(UNSERVED_SUCCESS, |s| s.max(UNSERVED_SUCCESS));
                edge[from][p] = Some(edges.len());
                edges.push(Edge {
                    from,
                    to,
                    length: 1.0,
                    success,
                    label: p,
                });
            }
        }
        let goal = node.get(&world.goal).copied().unwrap_or(0);
        let planner = Planner::new(
            AbstractGraph::new(cells.len(), edges)?,
            FAILURE_WEIGHT,
            &[goal],
        )?;
        Ok(Self {
            node,
            edge,
            planner,
        })
    }

    /// The cost-to-go of `cell` (infinite off the plan).
    pub fn cost_to_go(&self, cell: Cell) -> f64 {
        self.node
            .get(&cell)
            .map_or(f64::INFINITY, |&n| self.planner.cost_to_go(n))
    }

    /// The predicates whose edges out of `cell` lie on a best route.
    pub fn best_predicates(&self, cell: Cell) -> Vec<usize> {
        let Some(&n) = self.node.get(&cell) else {
            return Vec::new();
        };
        let here = self.planner.cost_to_go(n);
        let edges = self.planner.graph().edges();
        (0..PREDICATES)
            .filter(|&p| {
                self.edge[n][p].is_some_and(|e| {
                    let e = &edges[e];
                    let cost = e.length - FAILURE_WEIGHT * e.success.ln();
                    here.is_finite() && self.planner.cost_to_go(e.to) + cost <= here + TIE
                })
            })
            .collect()
    }

    /// The move of the plan's next edge from `cell` (wait at the goal or off the plan).
    pub fn action(&self, cell: Cell) -> usize {
        self.node
            .get(&cell)
            .and_then(|&n| self.planner.next_edge(n))
            .map_or(WAIT, |e| self.planner.graph().edges()[e].label)
    }

    /// The option to execute from `cell` seeing `observation`: the highest simplex among the
    /// capabilities serving the best predicates (see the module docs); `None` when the patch
    /// is unfamiliar or nothing serves them.
    pub fn start(
        &self,
        library: &CapabilityLibrary,
        cell: Cell,
        observation: &[f32],
    ) -> Result<Option<Execution>, AgentError> {
        let id = library.contexts.identify(observation)?;
        if !id.familiar {
            return Ok(None);
        }
        let group = library.contexts.group();
        let candidates: Vec<Choice> = self
            .best_predicates(cell)
            .into_iter()
            .filter_map(|predicate| {
                let capability = library.capabilities.serving(&id, predicate, group)?;
                let score = (1.0 - library.capabilities.get(capability)?.delta()) as f32;
                Some(Choice {
                    predicate,
                    capability,
                    score,
                })
            })
            .collect();
        let weighted: Vec<(usize, f32)> =
            candidates.iter().map(|c| (c.capability, c.score)).collect();
        let members: Vec<Choice> = choose_simplex(&library.complex, &weighted)
            .into_iter()
            .filter_map(|(c, _)| candidates.iter().find(|m| m.capability == c).copied())
            .collect();
        Ok((!members.is_empty()).then(|| Execution::new(&id, members)))
    }
}

/// The canonical actions a joint execution of `run` may take: the moves along its members'
/// canonical predicates (as joint training rollouts, [`rollout::conjunction_actions`]); `None`
/// for a single capability.
pub fn allowed(library: &CapabilityLibrary, run: &Execution) -> Option<Vec<bool>> {
    if run.members.len() < 2 {
        return None;
    }
    let group = library.contexts.group();
    let canonical: Vec<usize> = run
        .predicates()
        .into_iter()
        .filter_map(|p| group.act_predicate(run.element, p))
        .collect();
    Some(rollout::conjunction_actions(&canonical))
}
