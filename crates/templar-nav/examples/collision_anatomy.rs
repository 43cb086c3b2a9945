//! Why the capability agent collides: per collision step, how the action was chosen, what the
//! motion class was, how near and how fast the obstacle was, and what the chosen capability's
//! Q-values said at the fine state (recomputed from the trace exactly as the agent computes it).
//!
//! `collision_anatomy LIBRARY.json [WORLDS]` on validation worlds (training population, indices
//! from `streams::VALIDATION_INDEX`, far beyond those training uses); `KIND=test` for test worlds.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::Arc;

use rayon::prelude::*;
use templar::library::CapabilityLibrary;
use templar::train::Domain;
use templar_nav::agents::capability::{CapabilityAgent, CapabilityParams, world_index};
use templar_nav::episode::{EpisodeOptions, WorldPlan, run_episode_with};
use templar_nav::experiment::ExperimentSpec;
use templar_nav::motion::{self, MotionTracker};
use templar_nav::ring::WAIT;
use templar_nav::sensors::RangeSensor;
use templar_nav::streams::{self, WorldKind};
use templar_nav::trace::{Collision, Mode};
use templar_nav::training::Navigation;
use templar_nav::world::World;

#[derive(Default)]
struct Tally {
    counts: BTreeMap<String, u64>,
}

impl Tally {
    fn add(&mut self, key: String) {
        *self.counts.entry(key).or_default() += 1;
    }
    fn merge(&mut self, other: Tally) {
        for (k, v) in other.counts {
            *self.counts.entry(k).or_default() += v;
        }
    }
}

fn main() {
    let mut args = std::env::args().skip(1);
    let path = PathBuf::from(args.next().expect("LIBRARY.json"));
    let worlds: u64 = args.next().and_then(|a| a.parse().ok()).unwrap_or(200);
    let spec = if std::env::var("FULL").is_ok() {
        ExperimentSpec::default()
    } else {
        ExperimentSpec::default().quick()
    };
    let (kind, base) = match std::env::var("KIND").as_deref() {
        Ok("test") => (WorldKind::Test, 0),
        _ => (WorldKind::Training, streams::VALIDATION_INDEX),
    };
    let library = Arc::new(CapabilityLibrary::load(&path).expect("library"));
    let domain = Navigation::new(&spec).expect("spec");
    let nav = spec.nav();
    let agent_radius = nav.agent.radius;
    let max_range = nav.sensors.max_range;
    let tallies: Vec<Tally> = (0..worlds)
        .into_par_iter()
        .map(|i| {
            let mut tally = Tally::default();
            let world = World::generate(&nav, streams::world_seed(spec.seed, kind, base + i))
                .expect("world");
            let plan = WorldPlan::new(&nav, &world).expect("plan");
            let mut agent =
                CapabilityAgent::new(library.clone(), &spec, CapabilityParams::default())
                    .unwrap();
            let options = EpisodeOptions {
                record_trace: true,
                ..EpisodeOptions::default()
            };
            let record = run_episode_with(&plan, &nav, &world, &mut agent, &options);
            tally.add("episodes".into());
            if record.collision_free {
                tally.add("episodes collision-free".into());
            }
            let trace = record.trace.expect("trace");
            let group = library.contexts.group();
            let sensor = RangeSensor::with_rays(&world.boundary, group.observation_dim(), max_range);
            let mut walls = vec![0.0; sensor.rays()];
            let mut tracker = MotionTracker::default();
            let mut first_collision_seen = false;
            let mut class_now = 0;
            for (t, step) in trace.steps.iter().enumerate() {
                sensor.scan(step.position, &[], &mut walls);
                tracker.observe(&step.ranges, &walls, step.position, max_range);
                let element = step
                    .decision
                    .as_ref()
                    .and_then(|d| d.identification)
                    .map_or(0, |id| id.element);
                let class_before = class_now;
                class_now = tracker.class(group, element);
                let Some(cause) = step.collision else {
                    continue;
                };
                let cause = match cause {
                    Collision::Wall => "wall",
                    Collision::OwnMove => "own",
                    Collision::Struck => "struck",
                };
                let decision = step.decision.as_ref();
                // A fallback before identification is the watchdog's; after it, no capability
                // served the guidance.
                let mode = decision.map_or("none".to_string(), |d| match d.mode {
                    Mode::Fallback if d.identification.is_none() => "Watchdog".to_string(),
                    Mode::Fallback => "NoCapability".to_string(),
                    m => format!("{m:?}"),
                });
                // The first contact of the episode (later ones follow from it).
                let first = if first_collision_seen { "later" } else { "first" };
                first_collision_seen = true;
                tally.add(format!("steps {cause} {mode}"));
                tally.add(format!("steps {cause} {mode} {first}"));
                // The rest describes first contacts only: they decide the collision-free rate.
                if first == "later" {
                    continue;
                }
                // Nearest obstacle: gap, and closing speed over the last step.
                let nearest = step
                    .obstacles
                    .iter()
                    .enumerate()
                    .map(|(k, c)| (k, c.distance(step.position) - world.obstacles[k].radius))
                    .min_by(|a, b| a.1.total_cmp(&b.1));
                let (gap, closing) = nearest.map_or((f32::NAN, f32::NAN), |(k, d)| {
                    let gap = d - agent_radius;
                    let closing = t
                        .checked_sub(1)
                        .map(|p| {
                            let before = trace.steps[p].obstacles[k];
                            let rel_before = before - step.position;
                            let rel_now = step.obstacles[k] - step.position;
                            rel_before.length() - rel_now.length()
                        })
                        .unwrap_or(f32::NAN);
                    (gap, closing)
                });
                let class = class_now;
                if cause != "wall" {
                    let gap_bin = if gap < 0.05 {
                        "<5cm"
                    } else if gap < 0.15 {
                        "<15cm"
                    } else if gap < 0.3 {
                        "<30cm"
                    } else {
                        ">=30cm"
                    };
                    let obstacle_moving = if closing > 0.02 {
                        "obstacle-closing"
                    } else {
                        "obstacle-not-closing"
                    };
                    tally.add(format!(
                        "first {cause} {mode} class{} (before {}) gap{gap_bin} {obstacle_moving}",
                        if class == 0 { "0" } else { ">0" },
                        if class_before == 0 { "0" } else { ">0" }
                    ));
                }
                let Some(d) = decision.filter(|d| d.mode == Mode::Capability) else {
                    continue;
                };
                let (Some(id), Some(&c)) = (d.identification, d.chosen.first()) else {
                    continue;
                };
                let Some(capability) = library.capabilities.get(c) else {
                    continue;
                };
                let policy = &capability.policy;
                let Ok(state) =
                    motion::fine_state(&library.contexts, &id, &step.ranges, class, policy.states())
                else {
                    continue;
                };
                let world_action = world_index(&step.action);
                let canonical = group
                    .act_action(id.element, world_action)
                    .unwrap_or(WAIT);
                let row = policy.values(state);
                // An unvisited state was settled to the action prior (straight to the
                // predicate): `cos(heading - direction)`, wait 0.
                let prior: Vec<f32> = (0..row.len())
                    .map(|a| domain.action_prior(capability.predicate, a))
                    .collect();
                let unvisited = row.iter().zip(&prior).all(|(q, p)| (q - p).abs() < 1e-6);
                let untried = row.iter().filter(|&&q| q == row[canonical]).count();
                let chosen_q = row[canonical];
                let best = row.iter().copied().fold(f32::NEG_INFINITY, f32::max);
                let state_kind = if unvisited {
                    "state-unvisited"
                } else if chosen_q < 0.0 {
                    "action-valued-bad"
                } else {
                    "action-valued-ok"
                };
                tally.add(format!(
                    "first capability {cause} class{} {state_kind}{}",
                    if class == 0 { "0" } else { ">0" },
                    if chosen_q < best { " (not greedy)" } else { "" }
                ));
                if std::env::var("VERBOSE").is_ok() {
                    println!(
                        "world {i} t {t} {cause} class {class} gap {gap:.3} closing {closing:.3} cap {c} pred {:?} state {state} a~ {canonical} q {chosen_q:.3} best {best:.3} ties {untried} delta {:.3}",
                        capability.predicate,
                        capability.delta()
                    );
                }
            }
            tally
        })
        .collect();
    let mut total = Tally::default();
    for t in tallies {
        total.merge(t);
    }
    for (k, v) in &total.counts {
        println!("{v:6}  {k}");
    }
}
