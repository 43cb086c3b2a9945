//! Trains a capability library at the quick size (or loads one) and measures the capability and
//! complex agents on fresh test worlds.
//!
//! `cargo run --release -p templar-nav --example agents_measure -- LIBRARY.json [WORLDS]`
//! trains and saves the library when the file does not exist yet. `KIND=validation` measures on
//! validation worlds (training population beyond the training indices) instead of test worlds.

use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;

use rayon::prelude::*;
use templar_nav::agents::capability::{CapabilityAgent, CapabilityParams};
use templar_nav::agents::complex::{ComplexAgent, ComplexParams, TransitionWeighting};
use templar_nav::agents::registry;
use templar_nav::episode::{
    Controller, EpisodeOptions, EpisodeRecord, WorldPlan, run_episode_with,
};
use templar_nav::streams::{self, WorldKind};
use templar_nav::world::World;

use templar::library::CapabilityLibrary;
use templar_nav::experiment::ExperimentSpec;
use templar_nav::explore::collect_observations;
use templar_nav::perception::learn_contexts;
use templar_nav::training::{Navigation, train_domain};

/// Times only the controller's decisions.
struct Timed {
    inner: Box<dyn Controller + Send>,
    seconds: f64,
}

impl Controller for Timed {
    fn name(&self) -> &str {
        self.inner.name()
    }
    fn reset(&mut self, world: &World, seed: u64) {
        self.inner.reset(world, seed);
    }
    fn act(
        &mut self,
        percept: &templar_nav::episode::Percept<'_>,
        privileged: Option<&templar_nav::episode::Privileged<'_>>,
    ) -> templar_nav::episode::Action {
        let clock = Instant::now();
        let action = self.inner.act(percept, privileged);
        self.seconds += clock.elapsed().as_secs_f64();
        action
    }
    fn stats(&self) -> templar_nav::episode::ControllerStats {
        self.inner.stats()
    }
}

/// Prints every decision.
struct Traced {
    inner: Box<dyn Controller + Send>,
}

impl Controller for Traced {
    fn name(&self) -> &str {
        self.inner.name()
    }
    fn reset(&mut self, world: &World, seed: u64) {
        self.inner.reset(world, seed);
    }
    fn act(
        &mut self,
        percept: &templar_nav::episode::Percept<'_>,
        privileged: Option<&templar_nav::episode::Privileged<'_>>,
    ) -> templar_nav::episode::Action {
        let action = self.inner.act(percept, privileged);
        let (ray, nearest) = percept
            .ranges
            .iter()
            .copied()
            .enumerate()
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap_or((0, 1.0));
        println!(
            "step {} at ({:.3}, {:.3}) guidance ({:.2}, {:.2}) heading {:.1} deg speed {:.2} nearest ray {ray} {nearest:.3}",
            percept.step,
            percept.position.x,
            percept.position.y,
            percept.guidance.x,
            percept.guidance.y,
            action.heading.to_degrees(),
            action.speed,
        );
        action
    }
    fn stats(&self) -> templar_nav::episode::ControllerStats {
        self.inner.stats()
    }
}

fn main() {
    let mut args = std::env::args().skip(1);
    let path = PathBuf::from(args.next().unwrap_or_else(|| "/tmp/library.json".into()));
    let full = std::env::var("FULL").is_ok();
    let mut spec = if full {
        ExperimentSpec::default()
    } else {
        ExperimentSpec::default().quick()
    };
    // Knobs for measuring on a library with more simplices than the quick defaults admit.
    if let Some(bound) = std::env::var("ADMIT").ok().and_then(|v| v.parse().ok()) {
        spec.complex.admission_lower_bound = bound;
    }
    if let Some(episodes) = std::env::var("EPISODES").ok().and_then(|v| v.parse().ok()) {
        spec.training.model_based = spec.training.model_based.episodes(episodes);
    }
    let library = if path.exists() {
        CapabilityLibrary::load(&path).expect("library")
    } else {
        let clock = Instant::now();
        let observations = collect_observations(&spec, &|| {}).expect("explore");
        let perception = learn_contexts(&spec, &observations).expect("contexts");
        // NOMOTION=1: fine states without the motion class (the baseline library).
        let mut domain = Navigation::new(&spec).expect("spec");
        if std::env::var("NOMOTION").is_ok() {
            domain = domain.without_motion();
        }
        let trained = train_domain(&domain, &perception.contexts, &()).expect("train");
        trained.library.save(&path, false).expect("save");
        eprintln!("trained in {:.1} s", clock.elapsed().as_secs_f64());
        trained.library
    };
    eprintln!(
        "landmarks {} capabilities {} simplices {:?}",
        library.contexts.len(),
        library.capabilities.len(),
        library.complex.f_vector()
    );
    let worlds: usize = args.next().and_then(|a| a.parse().ok()).unwrap_or(100);
    let library = Arc::new(library);
    let mut nav = spec.nav();
    if std::env::var("NOOBS").is_ok() {
        nav.world.obstacles_min = 0;
        nav.world.obstacles_max = 0;
    }
    // CAP_NOESCAPE, CAP_NOFORWARD, CAP_WATCHDOG=steps (0 = off), CAP_BLIND: the capability
    // agent's options.
    let mut capability_params = CapabilityParams::default();
    if std::env::var("CAP_NOESCAPE").is_ok() {
        capability_params.escape_stuck = false;
    }
    if std::env::var("CAP_NOFORWARD").is_ok() {
        capability_params.forward_only = false;
    }
    // CAP_BLIND: the final capability and the fallback act in danger too (as before).
    if std::env::var("CAP_BLIND").is_ok() {
        capability_params.learned_in_danger = false;
    }
    if let Some(w) = std::env::var("CAP_WATCHDOG")
        .ok()
        .and_then(|v| v.parse::<usize>().ok())
    {
        capability_params.watchdog_steps = (w > 0).then_some(w);
    }
    let make = |k: usize| -> Box<dyn Controller + Send> {
        match k {
            0 => Box::new(CapabilityAgent::new(library.clone(), &spec, capability_params).unwrap()),
            1 => Box::new(
                CapabilityAgent::new(
                    library.clone(),
                    &spec,
                    CapabilityParams {
                        commit: true,
                        ..capability_params
                    },
                )
                .unwrap(),
            ),
            3 => registry::build("dwa", &spec, None).expect("dwa"),
            5 => registry::build("capability+shield", &spec, Some(&library)).expect("shield"),
            6 => registry::build("complex+shield", &spec, Some(&library)).expect("shield"),
            4 => registry::build("potential-field", &spec, None).expect("potential-field"),
            _ => Box::new({
                let mut params = ComplexParams::from_spec(&spec);
                // TRANS=off|available|predicted: the transition weighting of edge success.
                match std::env::var("TRANS").as_deref() {
                    Ok("off") => params.transitions = TransitionWeighting::Off,
                    Ok("available") => params.transitions = TransitionWeighting::Available,
                    Ok("predicted") => params.transitions = TransitionWeighting::Predicted,
                    _ => {}
                }
                if std::env::var("NOCONE").is_ok() {
                    params.cone_degrees = None;
                }
                if let Some(cone) = std::env::var("CONE").ok().and_then(|v| v.parse().ok()) {
                    params.cone_degrees = Some(cone);
                }
                if let Some(m) = std::env::var("MARGIN").ok().and_then(|v| v.parse().ok()) {
                    params.closing_margin_steps = m;
                }
                if let Some(c) = std::env::var("CLEAR").ok().and_then(|v| v.parse().ok()) {
                    params.clearance = Some(c);
                }
                if std::env::var("NOCLEAR").is_ok() {
                    params.clearance = None;
                }
                if let Some(d) = std::env::var("DODGE").ok().and_then(|v| v.parse().ok()) {
                    params.dodge_margin = Some(d);
                }
                if std::env::var("NODODGE").is_ok() {
                    params.dodge_margin = None;
                }
                if std::env::var("DODGE_ANY").is_ok() {
                    params.dodge_closing_only = false;
                }
                if std::env::var("RETREAT").is_ok() {
                    params.dodge_retreat = true;
                }
                if let Some(s) = std::env::var("RETREAT_SPEED")
                    .ok()
                    .and_then(|v| v.parse().ok())
                {
                    params.retreat_speed = s;
                }
                ComplexAgent::new(library.clone(), &spec, params).unwrap()
            }),
        }
    };
    // TRACE=i (with AGENTS=one agent) prints every step of world i: position, action, nearest
    // reading and its ray.
    if let Some(i) = std::env::var("TRACE")
        .ok()
        .and_then(|v| v.parse::<u64>().ok())
    {
        let k = [
            "capability",
            "capability-commit",
            "complex",
            "dwa",
            "potential-field",
        ]
        .iter()
        .position(|l| std::env::var("AGENTS").is_ok_and(|a| a == *l))
        .unwrap_or(0);
        let seed = streams::world_seed(spec.seed, WorldKind::Test, i);
        let world = World::generate(&nav, seed).expect("world");
        let plan = WorldPlan::new(&nav, &world).expect("plan");
        println!(
            "boundary {:?} start {:?} goal {:?}",
            world.boundary, world.start, world.goal
        );
        let mut agent = Traced { inner: make(k) };
        let record = run_episode_with(&plan, &nav, &world, &mut agent, &EpisodeOptions::default());
        println!("success {} steps {}", record.success, record.steps);
        return;
    }
    if std::env::var("DIAG").is_ok() {
        for i in 0..15u64 {
            let seed = streams::world_seed(spec.seed, WorldKind::Test, i);
            let world = World::generate(&nav, seed).expect("world");
            let plan = WorldPlan::new(&nav, &world).expect("plan");
            let mut agent =
                ComplexAgent::new(library.clone(), &spec, ComplexParams::from_spec(&spec)).unwrap();
            let record =
                run_episode_with(&plan, &nav, &world, &mut agent, &EpisodeOptions::default());
            let mut cap =
                CapabilityAgent::new(library.clone(), &spec, CapabilityParams::default()).unwrap();
            let other = run_episode_with(&plan, &nav, &world, &mut cap, &EpisodeOptions::default());
            println!(
                "world {i} steps {} err {:?} cap_err {:?} {:?} cap {:?}",
                record.steps,
                record.path_error,
                other.path_error,
                agent.counters(),
                cap.counters()
            );
        }
    }
    let labels = [
        "capability",
        "capability-commit",
        "complex",
        "dwa",
        "potential-field",
        "capability+shield",
        "complex+shield",
    ];
    // AGENTS=complex,dwa measures only those (the others print nothing).
    let only: Option<Vec<String>> = std::env::var("AGENTS")
        .ok()
        .map(|v| v.split(',').map(str::to_owned).collect());
    let wanted = |k: usize| {
        only.as_ref()
            .is_none_or(|o| o.iter().any(|n| n == labels[k]))
    };
    // FAILS=1 records trajectories and prints every failed episode (world index, where it ended).
    let fails = std::env::var("FAILS").is_ok();
    // KIND=validation: training-population worlds beyond those training uses, for tuning.
    let (kind, base) = match std::env::var("KIND").as_deref() {
        Ok("validation") => (WorldKind::Training, streams::VALIDATION_INDEX),
        _ => (WorldKind::Test, 0),
    };
    eprintln!("worlds: {worlds} of {kind:?} from index {base}");
    let results: Vec<Vec<(EpisodeRecord, f64)>> = (0..worlds)
        .into_par_iter()
        .map(|i| {
            let seed = streams::world_seed(spec.seed, kind, base + i as u64);
            let world = World::generate(&nav, seed).expect("world");
            let plan = WorldPlan::new(&nav, &world).expect("plan");
            (0..labels.len())
                .filter(|&k| wanted(k))
                .map(|k| {
                    let mut agent = Timed {
                        inner: make(k),
                        seconds: 0.0,
                    };
                    let options = EpisodeOptions {
                        record_trajectory: fails,
                        ..EpisodeOptions::default()
                    };
                    let record = run_episode_with(&plan, &nav, &world, &mut agent, &options);
                    if fails && !record.success {
                        let last = record
                            .trajectory
                            .as_ref()
                            .and_then(|t| t.last().copied())
                            .unwrap_or(world.start);
                        let recent = record.trajectory.as_ref().map_or(0.0, |t| {
                            let k = t.len().saturating_sub(40);
                            t[k..].windows(2).map(|w| w[0].distance(w[1])).sum::<f32>()
                        });
                        let net = record.trajectory.as_ref().map_or(0.0, |t| {
                            let k = t.len().saturating_sub(40);
                            t[k].distance(last)
                        });
                        println!(
                            "FAIL {} world {i} steps {}/{} collisions {} goal_distance {:.2} static {:.2} last40 travelled {:.2} net {:.2} at {:?} goal {:?}",
                            labels[k],
                            record.steps,
                            record.step_cap,
                            record.collisions,
                            last.distance(world.goal),
                            plan.guidance.at(last).map_or(f32::NAN, |(_, d)| d),
                            recent,
                            net,
                            last,
                            world.goal
                        );
                    }
                    (record, agent.seconds)
                })
                .collect()
        })
        .collect();
    let measured: Vec<&str> = (0..labels.len())
        .filter(|&k| wanted(k))
        .map(|k| labels[k])
        .collect();
    for (k, label) in measured.iter().enumerate() {
        let records: Vec<&(EpisodeRecord, f64)> = results.iter().map(|r| &r[k]).collect();
        let n = records.len() as f64;
        let success = records.iter().filter(|r| r.0.success).count() as f64 / n;
        let free = records.iter().filter(|r| r.0.collision_free).count() as f64 / n;
        let mut errors: Vec<f32> = records.iter().filter_map(|r| r.0.path_error).collect();
        errors.sort_by(f32::total_cmp);
        let median = errors.get(errors.len() / 2).copied().unwrap_or(f32::NAN);
        let steps: usize = records.iter().map(|r| r.0.steps).sum();
        let seconds: f64 = records.iter().map(|r| r.1).sum();
        let unfamiliar: u64 = records.iter().map(|r| r.0.stats.unfamiliar_steps).sum();
        let collisions: u64 = records.iter().map(|r| r.0.collisions).sum();
        println!(
            "{label:22} success {:.3} median_error {:.4} collision_free {:.3} collision_steps {} steps {} decision_time_per_step {:.2} us unfamiliar {:.3}",
            success,
            median,
            free,
            collisions,
            steps,
            1e6 * seconds / steps.max(1) as f64,
            unfamiliar as f64 / steps.max(1) as f64
        );
    }
}
