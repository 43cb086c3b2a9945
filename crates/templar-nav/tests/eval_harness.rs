//! The evaluation harness: determinism across thread counts, every episode within its cap,
//! the reference row, and the summary's keys.

use std::collections::BTreeMap;

use glam::Vec2;
use templar::seed::on_threads;
use templar_nav::agents::registry;
use templar_nav::episode::{EpisodeOptions, WorldPlan, run_episode_with};
use templar_nav::eval::{self, AgentEntry, PipelineSummary};
use templar_nav::experiment::ExperimentSpec;
use templar_nav::world::{Disc, World};

const BASELINES: [&str; 4] = ["replan", "dwa", "potential-field", "orca"];

fn spec(worlds: usize) -> ExperimentSpec {
    let mut spec = ExperimentSpec {
        seed: 41,
        ..ExperimentSpec::default()
    };
    spec.eval.worlds = worlds;
    spec.eval.bootstrap = 50;
    spec
}

fn entries(names: &[&str]) -> Vec<AgentEntry> {
    names.iter().map(|n| AgentEntry::new(n, None)).collect()
}

#[test]
fn episodes_file_is_byte_identical_on_one_and_two_threads() {
    let spec = spec(6);
    let agents = entries(&["optimal", "oracle", "dwa", "potential-field", "orca"]);
    let one = on_threads(1, || eval::evaluate(&spec, &agents, &|| {}).unwrap()).unwrap();
    let two = on_threads(2, || eval::evaluate(&spec, &agents, &|| {}).unwrap()).unwrap();
    assert_eq!(one.episodes_jsonl(), two.episodes_jsonl());
    assert_eq!(one.episodes.len(), 6 * 5);
    // World order, then agent order within a world.
    let order: Vec<(usize, &str)> = one
        .episodes
        .iter()
        .map(|e| (e.world_index, e.agent.as_str()))
        .take(5)
        .collect();
    // Only the oracle* tells whether a world was avoidable.
    assert!(
        one.episodes
            .iter()
            .all(|e| e.avoidable.is_some() == (e.agent == "oracle"))
    );
    assert_eq!(
        order,
        [
            (0, "optimal"),
            (0, "oracle"),
            (0, "dwa"),
            (0, "potential-field"),
            (0, "orca"),
        ]
    );
}

#[test]
fn rows_evaluated_in_two_parts_on_kept_worlds_interleave_to_one_evaluation() {
    let spec = spec(6);
    let names = ["optimal", "oracle", "dwa", "potential-field", "orca"];
    let whole = eval::evaluate(&spec, &entries(&names), &|| {}).unwrap();
    let (first, worlds) = on_threads(2, || {
        eval::evaluate_keeping_worlds(&spec, &entries(&["optimal", "dwa", "orca"]), 0..6, &|| {})
            .unwrap()
    })
    .unwrap();
    assert_eq!(worlds.len(), 6);
    let second = on_threads(1, || {
        eval::evaluate_in(
            &spec,
            &entries(&["oracle", "potential-field"]),
            &worlds,
            &|| {},
        )
        .unwrap()
    })
    .unwrap();
    let order = names.map(String::from).to_vec();
    let joined = eval::Evaluation::interleave(order.clone(), vec![second, first]);
    assert_eq!(joined.agents, order);
    assert_eq!(joined.episodes_jsonl(), whole.episodes_jsonl());
    assert_eq!(joined.skipped, whole.skipped);
    let calls = |e: &eval::Evaluation| -> Vec<(String, u64)> {
        e.timings
            .iter()
            .map(|(n, t)| (n.clone(), t.calls))
            .collect()
    };
    assert_eq!(calls(&joined), calls(&whole));
}

#[test]
fn evaluations_sharing_test_worlds_at_the_same_time_equal_one_evaluation() {
    // Two row sets on the same fresh worlds side by side (as reproduce runs the baselines beside
    // each library's rows): whichever needs a world first generates it, the other waits for it
    // or plans only its guidance again; the interleaved result is one evaluation's, bit for bit.
    let spec = spec(6);
    let names = ["optimal", "oracle", "dwa", "potential-field", "orca"];
    let whole = eval::evaluate(&spec, &entries(&names), &|| {}).unwrap();
    let worlds = eval::TestWorlds::new(0..6);
    let (first, second) = on_threads(2, || {
        rayon::join(
            || {
                eval::evaluate_in(
                    &spec,
                    &entries(&["optimal", "dwa", "orca"]),
                    &worlds,
                    &|| {},
                )
            },
            || {
                eval::evaluate_in(
                    &spec,
                    &entries(&["oracle", "potential-field"]),
                    &worlds,
                    &|| {},
                )
            },
        )
    })
    .unwrap();
    let order = names.map(String::from).to_vec();
    let joined = eval::Evaluation::interleave(order, vec![second.unwrap(), first.unwrap()]);
    assert_eq!(joined.episodes_jsonl(), whole.episodes_jsonl());
    assert_eq!(joined.skipped, whole.skipped);
    // The kept worlds serve a later replay as a fresh generation would.
    let (world, plan) = worlds.planned(&spec, 3).unwrap();
    let (fresh, fresh_plan) = eval::test_world(&spec, 3).unwrap();
    assert_eq!(world.seed, fresh.seed);
    assert_eq!(plan.optimal, fresh_plan.optimal);
}

#[test]
fn every_agent_meets_the_same_world_and_optimal_is_the_reference() {
    let spec = spec(3);
    let run = eval::evaluate(&spec, &entries(&["optimal", "dwa", "replan"]), &|| {}).unwrap();
    for world in 0..3 {
        let rows: Vec<_> = run
            .episodes
            .iter()
            .filter(|e| e.world_index == world)
            .collect();
        assert_eq!(rows.len(), 3);
        let seed = eval::test_world_seed(&spec, world);
        assert!(rows.iter().all(|e| e.world_seed == seed));
        assert!(
            rows.iter()
                .all(|e| e.optimal_length == rows[0].optimal_length)
        );
        let optimal = rows[0];
        assert!(optimal.success && optimal.path_error == Some(0.0));
        assert_eq!(Some(optimal.path_length), optimal.optimal_length);
    }
    assert!(run.timings["dwa"].calls > 0);
    assert_eq!(run.timings["optimal"].calls, 0);
}

#[test]
fn every_baseline_ends_every_episode_within_the_cap_on_200_worlds() {
    let spec = spec(200);
    let run = eval::evaluate(&spec, &entries(&BASELINES), &|| {}).unwrap();
    // A world whose generation fails is skipped and listed, never silently dropped.
    assert!(run.skipped.len() <= 4, "{:?}", run.skipped);
    assert_eq!(
        run.episodes.len() + run.skipped.len() * BASELINES.len(),
        200 * BASELINES.len()
    );
    for e in &run.episodes {
        assert!(e.steps <= e.step_cap, "{e:?}");
        assert!(e.success || e.steps == e.step_cap, "{e:?}");
        assert_eq!(e.path_error.is_some(), e.success, "{e:?}");
    }
    // The privileged planner should reach nearly every goal.
    let replan = run.of("replan").filter(|e| e.success).count();
    assert!(replan >= 180, "replan reached {replan} of 200");
    eprintln!("skipped worlds: {:?}", run.skipped);
}

/// Two 4 x 4 rooms joined by a corridor of 0.6 m (two agent diameters), the goal in the far
/// room: the corridor is the only way.
fn narrow_passage() -> World {
    let boundary = [
        (0.0, 0.0),
        (4.0, 0.0),
        (4.0, 1.7),
        (6.0, 1.7),
        (6.0, 0.0),
        (10.0, 0.0),
        (10.0, 4.0),
        (6.0, 4.0),
        (6.0, 2.3),
        (4.0, 2.3),
        (4.0, 4.0),
        (0.0, 4.0),
    ]
    .map(|(x, y)| Vec2::new(x, y))
    .to_vec();
    World {
        seed: 99,
        boundary,
        obstacles: vec![
            Disc {
                center: Vec2::new(2.0, 3.2),
                radius: 0.2,
            },
            Disc {
                center: Vec2::new(8.0, 0.8),
                radius: 0.2,
            },
        ],
        start: Vec2::new(1.0, 1.0),
        goal: Vec2::new(9.0, 3.0),
    }
}

#[test]
fn a_goal_behind_a_narrow_passage_ends_within_the_cap() {
    let spec = spec(1);
    let nav = spec.nav();
    let world = narrow_passage();
    let plan = WorldPlan::new(&nav, &world).unwrap();
    let optimal = plan.optimal.as_ref().unwrap().length;
    // The path must go through the corridor: longer than the straight line.
    assert!(optimal > world.start.distance(world.goal), "{optimal}");
    for name in BASELINES {
        let mut agent = registry::build(name, &spec, None).unwrap();
        let record = run_episode_with(
            &plan,
            &nav,
            &world,
            agent.as_mut(),
            &EpisodeOptions::default(),
        );
        assert!(record.steps <= record.step_cap, "{name}: {record:?}");
        if name == "replan" {
            assert!(record.success, "replan failed the corridor: {record:?}");
        }
    }
}

#[test]
fn summary_has_every_row_and_its_intervals() {
    let spec = spec(8);
    let names = ["optimal", "oracle", "dwa", "orca"];
    let run = eval::evaluate(&spec, &entries(&names), &|| {}).unwrap();
    let stages = BTreeMap::from([("evaluate".to_owned(), run.seconds)]);
    let summary = eval::summarise(&spec, &run, PipelineSummary::default(), stages);
    let optimal = &summary.agents["optimal"];
    assert_eq!(optimal.episodes, 8);
    assert_eq!(optimal.success_rate, Some(1.0));
    assert_eq!(optimal.median_path_error, Some(0.0));
    assert_eq!(optimal.success_rate_ci, Some([1.0, 1.0]));
    assert!(summary.agents["orca"].privileged && !summary.agents["dwa"].privileged);
    let dwa = &summary.agents["dwa"];
    if let (Some(m), Some([lo, hi])) = (dwa.mean_path_error, dwa.mean_path_error_ci) {
        assert!(lo <= m && m <= hi, "{lo} {m} {hi}");
    }
    // Every key of an agent's row: templar-cli's reproduce_cli test, on the written file.
    let json: serde_json::Value = serde_json::to_value(&summary).unwrap();
    for key in [
        "gng",
        "landmarks",
        "capabilities",
        "stage_seconds",
        "spec",
        "seed",
        "version",
        "paper",
    ] {
        assert!(json.get(key).is_some(), "missing {key}");
    }
    assert_eq!(json["paper"]["gng_nodes"], 593);
    // The split covers the collisions exactly; the reference row never collides.
    for e in &run.episodes {
        assert_eq!(e.blocked_steps + e.struck_steps, e.collisions, "{e:?}");
    }
    // Wall and own-move steps split the blocked ones; a collision-free episode never overlapped.
    for e in &run.episodes {
        assert_eq!(e.wall_steps + e.obstacle_steps, e.blocked_steps, "{e:?}");
        if e.collision_free && e.agent != "optimal" {
            assert!(e.min_clearance.unwrap() >= 0.0, "{e:?}");
        }
        assert_eq!(e.time_to_goal.is_some(), e.success, "{e:?}");
    }
    let avoidable = run
        .episodes
        .iter()
        .filter(|e| e.avoidable == Some(true))
        .count();
    assert_eq!(summary.avoidable_worlds, Some(avoidable));
    for name in &names[1..] {
        let row = &summary.agents[*name];
        assert_eq!(row.avoidable_episodes, avoidable, "{name}");
        let contacts = run.of(name).map(|e| e.collisions as f64).sum::<f64>() / 8.0;
        assert!(
            (row.mean_contacts.unwrap() - contacts).abs() < 1e-9,
            "{name}"
        );
        let [lo, hi] = row.mean_min_clearance_ci.unwrap();
        let m = row.mean_min_clearance.unwrap();
        assert!(lo <= m && m <= hi, "{name}: {lo} {m} {hi}");
    }
    assert!(summary.agents["oracle"].privileged);
    assert!(summary.collision_table().contains("oracle *"));
    assert_eq!(optimal.no_blocked_move_rate, Some(1.0));
    assert_eq!(optimal.mean_struck_steps, Some(0.0));
    for a in summary.agents.values() {
        let (free, no_block) = (
            a.collision_free_rate.unwrap(),
            a.no_blocked_move_rate.unwrap(),
        );
        assert!(free <= no_block, "{free} > {no_block}");
    }
    let table = summary.table();
    assert!(
        table.contains("orca *") && table.contains("paper") && table.contains("no-block %"),
        "{table}"
    );
}

#[test]
fn unknown_and_duplicate_agents_are_rejected_before_running() {
    let spec = spec(2);
    let err = eval::evaluate(&spec, &entries(&["dwa", "teleport"]), &|| {}).unwrap_err();
    assert!(err.to_string().contains("teleport"), "{err}");
    let err = eval::evaluate(&spec, &entries(&["dwa", "dwa"]), &|| {}).unwrap_err();
    assert!(matches!(err, eval::EvalError::Duplicate(_)), "{err}");
}
