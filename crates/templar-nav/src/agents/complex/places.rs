//! The abstract model of the complex agent: places over the static map, edges weighted by the
//! options' success ([`templar::complex::OptionModel`]), and the backward plan from the goal.

use std::sync::{Arc, Weak};

use glam::Vec2;
use templar::complex::planner::{AbstractGraph, Edge, Planner};
use templar::complex::{OptionModel, TransitionWeighting};
use templar::context::Identification;
use templar::library::CapabilityLibrary;
use templar::symmetry::SymmetryGroup;

use super::ComplexParams;
use crate::experiment::ExperimentSpec;
use crate::geometry::{self, Clearance};
use crate::ring::PREDICATES;
use crate::sensors::RangeSensor;
use crate::world::World;

/// Largest number of places along one side of the grid, so a huge world cannot exhaust memory.
pub const MAX_CELLS_PER_SIDE: usize = 400;

/// One place of the model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Place {
    /// The cell's centre.
    pub centre: Vec2,
    /// The context identified from the static scan there.
    pub identification: Identification,
}

/// The eight planned directions: `d` points at `d * 45` degrees (0 East, 1 North-East, ...).
pub fn direction_vector(d: usize) -> Vec2 {
    Vec2::from_angle(std::f32::consts::FRAC_PI_4 * (d % 8) as f32)
}

/// The world predicates a direction holds: one for an axis, two adjacent ones for a diagonal.
pub fn direction_predicates(d: usize) -> ([usize; 2], usize) {
    let d = d % 8;
    if d.is_multiple_of(2) {
        ([d / 2, d / 2], 1)
    } else {
        ([d / 2, (d / 2 + 1) % PREDICATES], 2)
    }
}

/// The success of the move in each planned direction out of a place, memoised for one world:
/// it depends only on the place's identification `(L, g)` (which capabilities serve the
/// direction) and, where [`OptionModel::depends_on_destination`], on the landmark entered, and a
/// world's hundreds of places share a few identifications.
struct DirectionSuccesses<'a> {
    options: OptionModel<'a>,
    group: &'a SymmetryGroup,
    unserved_success: f64,
    /// `[(L * |G| + g) * 8 + d]`: the success, `None` for no edge; empty where the destination
    /// matters.
    memo: Vec<Option<Option<f64>>>,
}

impl<'a> DirectionSuccesses<'a> {
    fn new(library: &'a CapabilityLibrary, params: &ComplexParams) -> Self {
        let options = OptionModel {
            capabilities: &library.capabilities,
            complex: &library.complex,
            joint: &library.joint,
            transitions: &library.transitions,
            contexts: library.contexts.len(),
            weighting: params.transitions,
        };
        let group = library.contexts.group();
        let slots = if options.depends_on_destination() {
            0
        } else {
            library.contexts.len() * group.len() * 8
        };
        Self {
            options,
            group,
            unserved_success: f64::from(params.unserved_success),
            memo: vec![None; slots],
        }
    }

    /// The success of direction `d` from a place identified as `id` into one of landmark `to`;
    /// `None` where the direction has no edge (a diagonal not served by a simplex).
    fn get(&mut self, id: &Identification, d: usize, to: usize) -> Option<f64> {
        let slot = (id.element < self.group.len())
            .then(|| (id.landmark * self.group.len() + id.element) * 8 + d)
            .filter(|&slot| slot < self.memo.len());
        if let Some(slot) = slot
            && let Some(success) = self.memo[slot]
        {
            return success;
        }
        let success = self.compute(id, d, to);
        if let Some(slot) = slot {
            self.memo[slot] = Some(success);
        }
        success
    }

    fn compute(&self, id: &Identification, d: usize, to: usize) -> Option<f64> {
        let serving = |p| self.options.capabilities.serving(id, p, self.group);
        let ([p, q], members) = direction_predicates(d);
        if members == 1 {
            Some(serving(p).map_or(self.unserved_success, |c| {
                self.options.capability_success(c, id.landmark, to)
            }))
        } else {
            let (Some(a), Some(b)) = (serving(p), serving(q)) else {
                return None;
            };
            self.options.simplex_success(a, b, id.landmark, to)
        }
    }
}

/// Everything [`PlaceModel::build`] reads, the numbers by their bits and the library by its
/// identity: equal inputs build equal models.
#[derive(Debug, Clone)]
pub(super) struct BuildInputs {
    library: Weak<CapabilityLibrary>,
    transitions: TransitionWeighting,
    rays: usize,
    bits: Vec<u32>,
}

impl BuildInputs {
    pub(super) fn new(
        library: &Arc<CapabilityLibrary>,
        spec: &ExperimentSpec,
        world: &World,
        params: &ComplexParams,
    ) -> Self {
        let mut bits = vec![
            spec.agent.radius,
            spec.agent.step_length,
            spec.sensors.max_range,
            params.cell_steps,
            params.failure_weight,
            params.simplex_bonus,
            params.unserved_success,
            world.goal.x,
            world.goal.y,
        ];
        bits.extend(world.boundary.iter().flat_map(|p| [p.x, p.y]));
        Self {
            library: Arc::downgrade(library),
            transitions: params.transitions,
            rays: spec.sensors.rays,
            bits: bits.into_iter().map(f32::to_bits).collect(),
        }
    }
}

impl PartialEq for BuildInputs {
    fn eq(&self, other: &Self) -> bool {
        // A live `Weak` keeps its allocation, so equal pointers are the same library.
        Weak::ptr_eq(&self.library, &other.library)
            && self.transitions == other.transitions
            && self.rays == other.rays
            && self.bits == other.bits
    }
}

/// Places, edges and the backward plan of one world (see the module docs).
#[derive(Debug, Clone)]
pub struct PlaceModel {
    origin: Vec2,
    cell: f32,
    columns: usize,
    rows: usize,
    node_of_cell: Vec<Option<usize>>,
    pub(super) places: Vec<Place>,
    planner: Option<Planner>,
    goal_node: Option<usize>,
    pub(super) boundary: Vec<Vec2>,
    radius: f32,
}

impl PlaceModel {
    /// Builds the model of `world` (walls only) for `library` and plans backwards from the goal.
    pub fn build(
        library: &CapabilityLibrary,
        spec: &ExperimentSpec,
        world: &World,
        params: &ComplexParams,
    ) -> Self {
        let radius = spec.agent.radius;
        let cell = (params.cell_steps * spec.agent.step_length).max(1e-3);
        let (lo, hi) = world.boundary.iter().fold(
            (Vec2::splat(f32::INFINITY), Vec2::splat(f32::NEG_INFINITY)),
            |(lo, hi), &p| (lo.min(p), hi.max(p)),
        );
        let span = (hi - lo).max(Vec2::ZERO);
        let columns = ((span.x / cell).ceil() as usize).clamp(1, MAX_CELLS_PER_SIDE);
        let rows = ((span.y / cell).ceil() as usize).clamp(1, MAX_CELLS_PER_SIDE);
        let cell = cell.max(span.x / columns as f32).max(span.y / rows as f32);
        let sensor =
            RangeSensor::with_rays(&world.boundary, spec.sensors.rays, spec.sensors.max_range);
        let mut ranges = vec![0.0; sensor.rays()];
        let mut node_of_cell = vec![None; columns * rows];
        let mut places = Vec::new();
        for r in 0..rows {
            for c in 0..columns {
                let centre = lo + Vec2::new((c as f32 + 0.5) * cell, (r as f32 + 0.5) * cell);
                if !geometry::disc_inside_polygon(centre, radius, &world.boundary, 0.0) {
                    continue;
                }
                sensor.scan(centre, &[], &mut ranges);
                let Ok(identification) = library.contexts.identify(&ranges) else {
                    continue;
                };
                node_of_cell[r * columns + c] = Some(places.len());
                places.push(Place {
                    centre,
                    identification,
                });
            }
        }
        let mut model = Self {
            origin: lo,
            cell,
            columns,
            rows,
            node_of_cell,
            places,
            planner: None,
            goal_node: None,
            boundary: world.boundary.clone(),
            radius,
        };
        let edges = model.edges(library, world, radius, params);
        model.goal_node = model.node_at(world.goal).or_else(|| {
            // The goal's own cell may be too tight for the disc: take the nearest place.
            (0..model.places.len()).min_by(|&a, &b| {
                let da = model.places[a].centre.distance_squared(world.goal);
                let db = model.places[b].centre.distance_squared(world.goal);
                da.total_cmp(&db)
            })
        });
        if let (Some(goal), Ok(graph)) = (
            model.goal_node,
            AbstractGraph::new(model.places.len(), edges),
        ) {
            model.planner = Planner::new(graph, f64::from(params.failure_weight), &[goal]).ok();
        }
        model
    }

    fn edges(
        &self,
        library: &CapabilityLibrary,
        world: &World,
        radius: f32,
        params: &ComplexParams,
    ) -> Vec<Edge> {
        let mut successes = DirectionSuccesses::new(library, params);
        let steps: [(isize, isize); 8] = std::array::from_fn(|d| {
            let v = direction_vector(d);
            (v.x.round() as isize, v.y.round() as isize)
        });
        let mut edges = Vec::new();
        for r in 0..self.rows {
            for c in 0..self.columns {
                let Some(from) = self.node_of_cell[r * self.columns + c] else {
                    continue;
                };
                let place = &self.places[from];
                // Computed at the first move tested: most interior moves need no wall test.
                let mut clearance = None;
                for (d, &(dc, dr)) in steps.iter().enumerate() {
                    let (nc, nr) = (c as isize + dc, r as isize + dr);
                    if nc < 0 || nr < 0 || nc as usize >= self.columns || nr as usize >= self.rows {
                        continue;
                    }
                    let Some(to) = self.node_of_cell[nr as usize * self.columns + nc as usize]
                    else {
                        continue;
                    };
                    let to_landmark = self.places[to].identification.landmark;
                    let Some(success) = successes.get(&place.identification, d, to_landmark) else {
                        continue;
                    };
                    if success <= 0.0 {
                        continue;
                    }
                    let target = self.places[to].centre;
                    let clearance = clearance
                        .get_or_insert_with(|| Clearance::new(place.centre, &world.boundary));
                    if !clearance.certifies(place.centre, target, radius)
                        && !geometry::swept_disc_clear_of_walls(
                            place.centre,
                            target,
                            radius,
                            &world.boundary,
                        )
                    {
                        continue;
                    }
                    let members = direction_predicates(d).1;
                    let bonus = 1.0 - params.simplex_bonus * (members - 1) as f32;
                    edges.push(Edge {
                        from,
                        to,
                        length: f64::from(place.centre.distance(target) * bonus.max(0.0)),
                        success: success.clamp(0.0, 1.0),
                        label: d,
                    });
                }
            }
        }
        edges
    }

    /// The places, in node order.
    pub fn places(&self) -> &[Place] {
        &self.places
    }

    /// The side of a place.
    pub fn cell(&self) -> f32 {
        self.cell
    }

    /// The place whose cell contains `position`, if it is a place.
    pub fn node_at(&self, position: Vec2) -> Option<usize> {
        let local = (position - self.origin) / self.cell;
        if !(local.x >= 0.0 && local.y >= 0.0) {
            return None;
        }
        let (c, r) = (local.x as usize, local.y as usize);
        if c >= self.columns || r >= self.rows {
            return None;
        }
        self.node_of_cell[r * self.columns + c]
    }

    /// The goal's place.
    pub fn goal_node(&self) -> Option<usize> {
        self.goal_node
    }

    /// The planned direction index (see [`direction_vector`]) at `node`; `None` at the goal or
    /// where no plan reaches it.
    pub fn planned_direction(&self, node: usize) -> Option<usize> {
        let planner = self.planner.as_ref()?;
        let edge = planner.next_edge(node)?;
        planner.graph().edges().get(edge).map(|e| e.label)
    }

    /// The any-angle direction of the plan from `position` (string pulling): towards the
    /// farthest place of the planned chain from `node`, within `reach` metres, that the disc can
    /// reach straight from `position` on the static map; `None` where no plan leaves `node`.
    pub fn pulled_direction(&self, node: usize, position: Vec2, reach: f32) -> Option<Vec2> {
        let planner = self.planner.as_ref()?;
        let edges = planner.graph().edges();
        let mut current = node;
        let mut aim = None;
        // The chain is acyclic (a shortest-path tree), the bound only guards the cost.
        let limit = ((reach / self.cell).ceil() as usize + 2).min(self.places.len());
        for _ in 0..limit {
            let Some(edge) = planner.next_edge(current) else {
                break;
            };
            current = edges.get(edge)?.to;
            let centre = self.places[current].centre;
            if centre.distance(position) > reach {
                break;
            }
            if !geometry::swept_disc_clear_of_walls(position, centre, self.radius, &self.boundary) {
                break;
            }
            aim = Some(centre);
        }
        let aim = aim.or_else(|| {
            // Not even the next place is in line of sight: its direction.
            let edge = planner.next_edge(node)?;
            Some(self.places[edges.get(edge)?.to].centre)
        })?;
        let direction = (aim - position).normalize_or_zero();
        (direction.length_squared() > 0.0).then_some(direction)
    }

    /// The planned cost-to-go at `node` (infinite if unreachable).
    pub fn cost_to_go(&self, node: usize) -> f64 {
        self.planner
            .as_ref()
            .map_or(f64::INFINITY, |p| p.cost_to_go(node))
    }

    /// Multiplies the success of the planned edge out of `node` by `factor` and replans;
    /// returns whether there was an edge to penalise.
    pub fn penalise(&mut self, node: usize, factor: f32) -> bool {
        let Some(planner) = self.planner.as_mut() else {
            return false;
        };
        let Some(edge) = planner.next_edge(node) else {
            return false;
        };
        let success = planner.graph().edges()[edge].success * f64::from(factor.clamp(0.0, 1.0));
        planner.set_success(edge, success).is_ok()
    }
}

#[cfg(test)]
mod tests {
    use templar::capability::Capability;
    use templar::context::{ContextSet, Landmark};
    use templar::policy::TabularPolicy;
    use templar::robustness::Robustness;

    use super::*;
    use crate::ring::{ACTIONS, PREDICATE_NAMES, square_ring};

    /// Two landmarks under the square's group: landmark 0 affords every predicate, landmark 1
    /// East and North; 1-simplices {0, 1} (with joint evidence), {1, 2} and {4, 5}; transitions
    /// that differ by destination.
    fn library() -> CapabilityLibrary {
        let rays = 8;
        let landmark = |level: f32| {
            Landmark::unmerged(vec![level; rays], vec![vec![level; rays]], vec![0], 10)
        };
        let group = square_ring(rays).unwrap();
        let contexts =
            ContextSet::from_parts(group, vec![landmark(1.0), landmark(0.3)], 0.6, None, None)
                .unwrap();
        let names = PREDICATE_NAMES.iter().map(|s| s.to_string()).collect();
        let mut library = CapabilityLibrary::new(serde_json::Value::Null, contexts, names);
        let policy = TabularPolicy::new(1, ACTIONS, 0.0).unwrap();
        for (context, predicate, successes) in [
            (0, 0, 9),
            (0, 1, 8),
            (0, 2, 7),
            (0, 3, 6),
            (1, 0, 5),
            (1, 1, 4),
        ] {
            let robustness = Robustness::new(successes, 10);
            let capability = Capability::new(context, predicate, policy.clone(), robustness);
            library.capabilities.insert(capability).unwrap();
        }
        for simplex in [[0, 1], [1, 2], [4, 5]] {
            library.complex.insert(&simplex).unwrap();
        }
        library.joint.merge(&[0, 1], &Robustness::new(7, 10));
        library.transitions = templar::complex::TransitionModel::new(3, 0.0);
        for (from, option, to, count) in [
            (0, &[0][..], 0, 3),
            (0, &[0], 1, 1),
            (0, &[0, 1], 1, 2),
            (1, &[4], 0, 1),
            (1, &[4], 2, 1),
        ] {
            library.transitions.add(from, option, to, count);
        }
        library
    }

    #[test]
    fn the_memoised_direction_successes_are_the_option_models() {
        let library = library();
        let elements = library.contexts.group().len();
        for weighting in [
            TransitionWeighting::Off,
            TransitionWeighting::Available,
            TransitionWeighting::Predicted,
        ] {
            let params = ComplexParams {
                transitions: weighting,
                ..ComplexParams::default()
            };
            let mut memo = DirectionSuccesses::new(&library, &params);
            let mut seen = Vec::new();
            // Twice, so that the second round reads what the first stored.
            for _ in 0..2 {
                for landmark in 0..2 {
                    for element in 0..elements {
                        let id = Identification {
                            landmark,
                            element,
                            distance: 0.0,
                            familiar: true,
                        };
                        for d in 0..8 {
                            for to in 0..2 {
                                let fresh =
                                    DirectionSuccesses::new(&library, &params).compute(&id, d, to);
                                let memoised = memo.get(&id, d, to);
                                assert_eq!(
                                    memoised.map(f64::to_bits),
                                    fresh.map(f64::to_bits),
                                    "{weighting:?}, {id:?}, direction {d}, into {to}"
                                );
                                seen.push(((landmark, element, d, to), fresh));
                            }
                        }
                    }
                }
            }
            // The cases the memo must tell apart occur: a success that depends on the element
            // (which capability serves a direction) and, under `Predicted`, on the destination.
            type Key = (usize, usize, usize, usize);
            let differs = |same: &dyn Fn(&Key, &Key) -> bool| {
                seen.iter()
                    .any(|(k, s)| seen.iter().any(|(j, t)| same(k, j) && s != t))
            };
            let by_element = differs(&|k, j| (k.0, k.2, k.3) == (j.0, j.2, j.3));
            assert!(by_element, "{weighting:?}: element");
            let by_destination = differs(&|k, j| (k.0, k.1, k.2) == (j.0, j.1, j.2));
            assert_eq!(
                by_destination,
                weighting == TransitionWeighting::Predicted,
                "{weighting:?}: destination"
            );
        }
    }
}
