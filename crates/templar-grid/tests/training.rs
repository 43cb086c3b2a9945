//! The grid through the core training pipeline: capabilities learned, delta from robustness
//! rollouts, one seed giving the same library bytes whatever the thread count.

use templar::seed::on_threads;
use templar_grid::complex::ComplexPlan;
use templar_grid::domain::train_library;
use templar_grid::explore::collect_observations;
use templar_grid::map::DIRECTIONS;
use templar_grid::perception::learn_contexts;
use templar_grid::plan::Snapshot;
use templar_grid::spec::GridSpec;
use templar_grid::streams::Population;

/// A small spec: few worlds and episodes, so the test stays well under a few seconds.
fn spec() -> GridSpec {
    let mut spec = GridSpec {
        seed: 5,
        ..GridSpec::default()
    };
    spec.explore.worlds = 8;
    spec.training.starts_per_world = 60;
    spec.training.model_based = spec.training.model_based.episodes(120);
    spec.training.robustness_worlds = 3;
    spec.training.robustness_rollouts = 60;
    spec.training.joint_rollouts = 40;
    spec
}

fn trained(spec: &GridSpec) -> templar::library::CapabilityLibrary {
    let observations =
        collect_observations(spec, Population::Training, spec.explore.worlds).unwrap();
    let perception = learn_contexts(spec, &observations).unwrap();
    train_library(spec, &perception.contexts, &())
        .unwrap()
        .library
}

fn library_bytes(threads: usize) -> Vec<u8> {
    let spec = spec();
    on_threads(threads, || {
        let library = &trained(&spec);
        library.validate().unwrap();
        assert_eq!(library.actions, 5);
        assert_eq!(library.predicates, ["East", "North", "West", "South"]);
        let capabilities = library.capabilities.capabilities();
        // One cell in six steps is easy in open space: most landmarks have capabilities.
        assert!(
            capabilities.len() >= library.contexts.len(),
            "{} capabilities for {} landmarks",
            capabilities.len(),
            library.contexts.len()
        );
        // Delta comes from the robustness rollouts; a landmark no robustness world showed
        // has none (delta 1).
        let measured = capabilities
            .iter()
            .filter(|c| c.robustness.trials == 60)
            .count();
        assert!(2 * measured >= capabilities.len());
        for c in capabilities {
            assert!(c.robustness.trials == 60 || c.robustness.trials == 0);
            assert!((0.0..=1.0).contains(&c.delta()));
            // A learned capability beats the random policy from the same starts.
            assert!(c.evaluation.learned.successes >= c.evaluation.random.successes);
        }
        // Moving a cell is mostly achieved: some capability has delta below 0.5.
        assert!(capabilities.iter().any(|c| c.delta() < 0.5));
        library.to_bytes().unwrap()
    })
    .unwrap()
}

#[test]
fn capabilities_are_learned_with_delta_and_the_library_is_deterministic() {
    let one = library_bytes(1);
    let two = library_bytes(2);
    assert!(one == two, "the library depends on the thread count");
}

#[test]
fn the_complex_plan_descends_to_the_goal_and_its_best_moves_lie_on_it() {
    let spec = spec();
    let library = trained(&spec);
    for index in 0..5 {
        let seed = templar_grid::streams::world_seed(spec.seed, Population::Test, index);
        let world = templar_grid::world::World::generate(&spec.map, seed).unwrap();
        let plan = ComplexPlan::build(&library, &world).unwrap();
        assert_eq!(plan.cost_to_go(world.goal), 0.0);
        // Following the plan's next edges on the static map: the cost-to-go falls strictly at
        // every move (edge costs are >= 1 cell), so the goal comes within the free cells.
        let mut cell = world.start;
        let mut steps = 0;
        while cell != world.goal {
            let here = plan.cost_to_go(cell);
            assert!(here.is_finite(), "world {index}: {cell:?} off the plan");
            let best = plan.best_predicates(cell);
            let action = plan.action(cell);
            assert!(
                best.contains(&action),
                "world {index}: {action} not in {best:?}"
            );
            let d = DIRECTIONS[action];
            cell = (cell.0 + d.0, cell.1 + d.1);
            assert!(!world.map.is_wall(cell));
            assert!(plan.cost_to_go(cell) < here);
            steps += 1;
            assert!(steps <= world.map.free_cells().len());
        }
        // At least the static map's BFS distance, since every edge is one cell.
        let none = Default::default();
        let walls = Snapshot {
            map: &world.map,
            occupied: &none,
        };
        assert!(steps >= walls.distance(world.start, world.goal).unwrap());
    }
}
