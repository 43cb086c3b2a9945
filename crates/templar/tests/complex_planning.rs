//! The capability complex learned from a synthetic joint-feasibility table, and the backward
//! planner on a small hand-built model, before and after an injected failure.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use templar::complex::planner::{AbstractGraph, Edge, Planner};
use templar::complex::{JointEvidence, JointRule, SimplicialComplex, TransitionModel};

/// Capabilities: 0 = open/North, 1 = open/East, 2 = open/South, 3 = corridor/North,
/// 4 = corridor/East (a corridor with a side opening: each alone feasible, not both at once).
/// Joint successes are Bernoulli draws with the probabilities of the table.
#[test]
fn the_learned_complex_has_exactly_the_jointly_feasible_edges() {
    let table: [(&[usize], f64); 5] = [
        (&[0, 1], 0.9),  // North + East in the open: diagonal.
        (&[1, 2], 0.85), // East + South in the open.
        (&[0, 2], 0.0),  // North + South: contradictory.
        (&[3, 4], 0.05), // North + East in the corridor: walls.
        (&[0, 1, 2], 0.0),
    ];
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let mut joint = JointEvidence::default();
    for (simplex, p) in table {
        for _ in 0..40 {
            joint.record(simplex, rng.random::<f64>() < p);
        }
    }
    let complex = joint.complex(0..5, &JointRule::default()).unwrap();
    let edges: Vec<&[usize]> = complex.simplices().filter(|s| s.len() == 2).collect();
    assert_eq!(edges, vec![&[0, 1][..], &[1, 2][..]]);
    assert_eq!(complex.f_vector(), vec![5, 2]);
    // Among the capabilities applicable in the open, the highest simplex is an edge.
    assert_eq!(complex.highest_in(&[0, 1, 2]), Some(&[0, 1][..]));
    assert_eq!(complex.highest_in(&[3, 4]), Some(&[3][..]));

    // Lifelong: new evidence that the corridor does afford North + East brings the edge in.
    for _ in 0..200 {
        joint.record(&[3, 4], true);
    }
    let complex = joint.complex(0..5, &JointRule::default()).unwrap();
    assert!(complex.contains(&[3, 4]));
    // A vertex whose capability was dropped takes its simplices with it.
    let mut dropped = complex.clone();
    dropped.remove_vertex(1);
    assert_eq!(
        dropped.maximal_simplices(),
        vec![&[0][..], &[2][..], &[3, 4][..]]
    );
    assert_eq!(SimplicialComplex::default().highest_in(&[0]), None);
}

fn edge(from: usize, to: usize, length: f64, success: f64, label: usize) -> Edge {
    Edge {
        from,
        to,
        length,
        success,
        label,
    }
}

/// Contexts 0..5, goal 4. Route A: 0 -> 1 -> 4, lengths 1 + 1, reliable. Route B: 0 -> 2 -> 3 ->
/// 4, lengths 1 + 1 + 1. Shortcut C: 0 -> 4, length 1.5, success 0.3.
/// With failure weight 1: A = 2 - 2 ln 0.95 = 2.1026, B = 3 - 3 ln 0.99 = 3.0302,
/// C = 1.5 - ln 0.3 = 2.7040. So A is best, then C, then B.
#[test]
fn the_planner_finds_the_best_plan_and_switches_after_an_injected_failure() {
    let graph = AbstractGraph::new(
        5,
        vec![
            edge(0, 1, 1.0, 0.95, 10),
            edge(1, 4, 1.0, 0.95, 11),
            edge(0, 2, 1.0, 0.99, 20),
            edge(2, 3, 1.0, 0.99, 21),
            edge(3, 4, 1.0, 0.99, 22),
            edge(0, 4, 1.5, 0.3, 30),
        ],
    )
    .unwrap();
    let mut planner = Planner::new(graph, 1.0, &[4]).unwrap();
    assert_eq!(planner.path(0), vec![0, 1]);
    assert!((planner.cost_to_go(0) - 2.102_586).abs() < 1e-5);
    assert_eq!(planner.next_edge(4), None);
    assert_eq!(planner.cost_to_go(4), 0.0);

    // Failures on 1 -> 4 learned into the transition model: 1 success in 10.
    let mut transitions = TransitionModel::new(5, 0.0);
    transitions.add(1, &[11], 4, 1);
    transitions.add(1, &[11], 2, 9);
    planner
        .set_success(1, transitions.probability(1, &[11], 4))
        .unwrap();
    // A now costs 1 - ln 0.95 + 1 - ln 0.1 = 4.3539 > C = 2.7040.
    assert_eq!(planner.path(0), vec![5]);
    // From 1 itself the only way is still 1 -> 4.
    assert_eq!(planner.path(1), vec![1]);

    // The shortcut fails completely: B is left.
    planner.set_success(5, 0.0).unwrap();
    assert_eq!(planner.path(0), vec![2, 3, 4]);
    assert!((planner.cost_to_go(0) - 3.030_151).abs() < 1e-5);

    // Failure weight 0: the shortest path, whatever the risk.
    let shortest = Planner::new(planner.graph().clone(), 0.0, &[4]).unwrap();
    assert_eq!(shortest.path(0), vec![0, 1]);
}
