//! Exploration and the perception pipeline on small specs: determinism across thread counts,
//! file round trips, and contexts that every training observation identifies to.

use templar::seed::on_threads;
use templar_nav::experiment::ExperimentSpec;
use templar_nav::explore::{Observations, collect_observations};
use templar_nav::perception::learn_contexts;

fn small_spec(worlds: usize, steps: usize) -> ExperimentSpec {
    let mut spec = ExperimentSpec {
        seed: 3,
        ..ExperimentSpec::default()
    };
    spec.explore.worlds = worlds;
    spec.explore.steps = steps;
    spec.gng = spec.gng.max_nodes(80);
    spec
}

fn explore_on(threads: usize, spec: &ExperimentSpec) -> Observations {
    on_threads(threads, || collect_observations(spec, &()).unwrap()).unwrap()
}

#[test]
fn exploration_is_bit_identical_with_one_or_two_threads() {
    let spec = small_spec(6, 40);
    let one = explore_on(1, &spec);
    let two = explore_on(2, &spec);
    assert_eq!(one.rows(), 6 * 40);
    assert_eq!(one.dim, 32);
    let bits = |o: &Observations| o.data.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&one), bits(&two));
    assert!(one.data.iter().all(|x| (0.0..=1.0).contains(x)));
    // Worlds are different places: the first observation of each world differs.
    assert_ne!(one.row(0), one.row(40));
}

#[test]
fn world_order_is_kept_and_a_world_does_not_depend_on_the_others() {
    let spec = small_spec(3, 30);
    let fewer = explore_on(2, &small_spec(2, 30));
    let all = explore_on(2, &spec);
    assert_eq!(&all.data[..fewer.data.len()], fewer.data.as_slice());
}

#[test]
fn the_explorer_moves_around() {
    let spec = small_spec(1, 150);
    let obs = explore_on(1, &spec);
    let distinct = (1..obs.rows())
        .filter(|&i| obs.row(i) != obs.row(i - 1))
        .count();
    assert!(
        distinct > 100,
        "only {distinct} of 149 steps changed the view"
    );
}

#[test]
fn npy_and_bin_files_round_trip() {
    let dir = tempfile::tempdir().unwrap();
    let obs = explore_on(2, &small_spec(2, 25));
    let npy = dir.path().join("obs.npy");
    obs.write_npy(&npy).unwrap();
    let back = Observations::read_npy(&npy).unwrap();
    assert_eq!((back.dim, back.rows()), (32, 50));
    assert_eq!(back.data, obs.data);
    let bin = dir.path().join("obs.bin");
    obs.write_bin(&bin).unwrap();
    assert_eq!(Observations::read_bin(&bin).unwrap(), obs);
    // Only the two files: no temporary left behind.
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 2);
    let err = Observations::read_npy(&bin).unwrap_err();
    assert!(err.to_string().contains("obs.bin"), "{err}");
}

#[test]
fn contexts_cover_every_training_observation() {
    let spec = small_spec(8, 150);
    let obs = explore_on(2, &spec);
    let perception = learn_contexts(&spec, &obs).unwrap();
    let stats = &perception.stats;
    assert_eq!(stats.observations, 8 * 150);
    assert_eq!(stats.nodes, 80);
    assert!(stats.landmarks >= 2, "{stats:?}");
    assert!(stats.raw_landmarks >= stats.landmarks);
    assert!(stats.tau > 0.0);
    let contexts = &perception.contexts;
    assert_eq!(contexts.len(), stats.landmarks);
    let mut familiar = 0;
    for o in obs.data.chunks_exact(obs.dim) {
        let id = contexts.identify(o).unwrap();
        assert!(id.landmark < contexts.len());
        assert!(id.element < contexts.group().len());
        familiar += usize::from(id.familiar);
    }
    // tau is the 99th percentile: about 1% of the training observations lie beyond it.
    assert!(familiar as f32 >= 0.985 * obs.rows() as f32, "{familiar}");
    // Every unit belongs to exactly one landmark's fine state space.
    let units: usize = contexts.landmarks().iter().map(|l| l.fine.len()).sum();
    assert_eq!(units, 80);
}

#[test]
fn no_symmetry_keeps_every_raw_landmark_apart() {
    let mut spec = small_spec(8, 150);
    spec.contexts.symmetry = false;
    spec.contexts.merge_distance = 0.0;
    let obs = explore_on(2, &spec);
    let perception = learn_contexts(&spec, &obs).unwrap();
    assert_eq!(perception.stats.landmarks, perception.stats.raw_landmarks);
    assert_eq!(perception.contexts.group().len(), 1);
}
