//! The per-step trace agrees with the episode record, and recording it changes nothing else.

use templar_nav::agents::registry;
use templar_nav::episode::{EpisodeOptions, EpisodeRecord, WorldPlan, run_episode_with};
use templar_nav::experiment::ExperimentSpec;
use templar_nav::trace::Collision;
use templar_nav::world::World;

fn episode(name: &str, seed: u64, record_trace: bool) -> EpisodeRecord {
    let spec = ExperimentSpec::default();
    let nav = spec.nav();
    let world = World::generate(&nav, seed).unwrap();
    let plan = WorldPlan::new(&nav, &world).unwrap();
    let mut agent = registry::build(name, &spec, None).unwrap();
    let options = EpisodeOptions {
        record_trajectory: true,
        record_obstacles: true,
        record_trace,
        ..EpisodeOptions::default()
    };
    run_episode_with(&plan, &nav, &world, agent.as_mut(), &options)
}

#[test]
fn the_trace_matches_the_record_and_leaves_it_unchanged() {
    for (name, seed) in [("dwa", 3), ("orca", 4), ("potential-field", 5)] {
        let plain = episode(name, seed, false);
        let mut traced = episode(name, seed, true);
        let trace = traced.trace.take().expect("a trace when asked");
        assert_eq!(
            traced, plain,
            "{name}: recording the trace changed the episode"
        );
        assert_eq!(trace.steps.len(), plain.steps, "{name}");
        let trajectory = plain.trajectory.as_ref().unwrap();
        for (t, step) in trace.steps.iter().enumerate() {
            assert_eq!(step.position, trajectory[t], "{name} step {t}");
            assert_eq!(step.ranges.len(), 32);
            // Baselines explain nothing.
            assert!(step.decision.is_none());
        }
        assert_eq!(Some(&trace.end), trajectory.last());
        let count = |c: Collision| {
            trace
                .steps
                .iter()
                .filter(|s| s.collision == Some(c))
                .count()
        };
        assert_eq!(count(Collision::Wall) as u64, plain.wall_steps, "{name}");
        assert_eq!(
            count(Collision::OwnMove) as u64,
            plain.obstacle_steps,
            "{name}"
        );
        assert_eq!(
            count(Collision::Struck) as u64,
            plain.struck_steps,
            "{name}"
        );
        let obstacles = plain.obstacle_traces.as_ref().unwrap();
        assert_eq!(trace.steps[0].obstacles[0], obstacles[0][0]);
    }
}
