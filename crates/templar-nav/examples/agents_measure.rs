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
use templar_nav::agents::complex::{ComplexAgent, ComplexParams, Execution, TransitionWeighting};
use templar_nav::agents::registry;
use templar_nav::agents::shield::{Shield, ShieldParams};
use templar_nav::contact::{ContactModel, ContactParams};
use templar_nav::episode::{
    Controller, EpisodeOptions, EpisodeRecord, WorldPlan, run_episode_with,
};
use templar_nav::rollout::MAX_TIME_OFFSET;
use templar_nav::sim::RecordedWorld;
use templar_nav::streams::{self, WorldKind};
use templar_nav::world::World;

use templar::library::CapabilityLibrary;
use templar::train::train_library;
use templar_nav::experiment::ExperimentSpec;
use templar_nav::explore::collect_observations;
use templar_nav::perception::learn_contexts;
use templar_nav::training::Navigation;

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
        spec.training.admission_lower_bound = bound;
    }
    // NOSETTLE=1: the learner ends without the settled solve (values keep the optimism).
    if std::env::var("NOSETTLE").is_ok() {
        spec.training.model_based.settled_solve = false;
    }
    if let Some(seed) = std::env::var("SEED").ok().and_then(|v| v.parse().ok()) {
        spec.seed = seed;
    }
    if let Some(gamma) = std::env::var("GAMMA").ok().and_then(|v| v.parse().ok()) {
        spec.training.model_based.gamma = gamma;
    }
    // FEASIBLE=min_success: the feasibility bound of the trained library.
    if let Some(bound) = std::env::var("FEASIBLE").ok().and_then(|v| v.parse().ok()) {
        spec.training.feasibility_min_success = bound;
    }
    if let Some(episodes) = std::env::var("EPISODES").ok().and_then(|v| v.parse().ok()) {
        spec.training.model_based = spec.training.model_based.episodes(episodes);
    }
    let library = if path.exists() {
        CapabilityLibrary::load(&path).expect("library")
    } else {
        let clock = Instant::now();
        let observations = collect_observations(&spec, &()).expect("explore");
        let perception = learn_contexts(&spec, &observations).expect("contexts");
        // NOMOTION=1: fine states without the motion class (the baseline library).
        let mut domain = Navigation::new(&spec).expect("spec");
        if std::env::var("NOMOTION").is_ok() {
            domain = domain.without_motion();
        }
        // LAYOUT=octant|drift|contact|full: the danger states' layout (motion::DangerLayout;
        // octant = session 4's octant x near).
        if let Some(layout) = std::env::var("LAYOUT")
            .ok()
            .and_then(|v| templar_nav::motion::DangerLayout::named(&v))
        {
            domain = domain.with_layout(layout);
        }
        let trained = train_library(&domain, &perception.contexts, &()).expect("train");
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
    // KIND=validation (from `streams::VALIDATION_INDEX`) or KIND=train (from 1,000,000, the
    // complex agent's tuning in BENCHMARKS.md): training-population worlds far beyond what
    // training draws, from index OFFSET if given; the default is the test worlds from 0.
    let (kind, offset) = match std::env::var("KIND").as_deref() {
        Ok("validation") => (WorldKind::Training, streams::VALIDATION_INDEX),
        Ok("train") => (WorldKind::Training, 1_000_000),
        Ok("robustness") => (WorldKind::Robustness, 1_000_000),
        _ => (WorldKind::Test, 0),
    };
    let offset = std::env::var("OFFSET")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(offset);
    eprintln!("worlds {worlds} of {kind:?} from index {offset}");
    // The contact predictor (`templar_nav::contact`): the library's, or estimated here from
    // the spec's training worlds (CONTACT_WORLDS of them, default `explore.worlds`; horizon
    // CONTACT_HORIZON), and assessed on as many held-out training-population worlds.
    let contact = contact_model(&spec);
    let wait_contact = wait_contact_model(&spec, &contact);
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
    // CAP_DANGER_FALLBACK=min_cos: with no capability serving the guidance at a near danger,
    // the best-valued capability within that cosine of the guidance acts instead of the walk.
    if let Some(c) = std::env::var("CAP_DANGER_FALLBACK")
        .ok()
        .and_then(|v| v.parse::<f32>().ok())
    {
        capability_params.learned_fallback_in_danger = Some(c);
    }
    // CAP_WALLS=reach: the executed action's swept disc clears the walls over that fraction of
    // a step.
    if let Some(r) = std::env::var("CAP_WALLS")
        .ok()
        .and_then(|v| v.parse::<f32>().ok())
    {
        capability_params.wall_reach = (r > 0.0).then_some(r);
    }
    // CAP_WALL_RISK=p: the wall mask passes only moves whose probability of a wall this step,
    // under the heading and step noise, is at most p (wall_risk); CAP_WALL_RISK_ALL=1: the
    // final approach and the fallback heed it too.
    if let Some(p) = std::env::var("CAP_WALL_RISK")
        .ok()
        .and_then(|v| v.parse::<f32>().ok())
    {
        capability_params.wall_risk = (p >= 0.0).then_some(p);
    }
    if let Ok(v) = std::env::var("CAP_WALL_RISK_ALL") {
        capability_params.wall_risk_everywhere = v == "1";
    }
    // CAP_WALL_RISK_PATIENCE=steps: without a new least distance to the goal for that long,
    // the nominal sweep alone masks until the next one.
    if let Some(n) = std::env::var("CAP_WALL_RISK_PATIENCE")
        .ok()
        .and_then(|v| v.parse::<usize>().ok())
    {
        capability_params.wall_risk_patience = n;
    }
    // CAP_WALL_RISK_RELAXED=p: the threshold after CAP_WALL_RISK_PATIENCE.
    if let Some(p) = std::env::var("CAP_WALL_RISK_RELAXED")
        .ok()
        .and_then(|v| v.parse::<f32>().ok())
    {
        capability_params.wall_risk_relaxed = p;
    }
    if let Some(w) = std::env::var("CAP_WATCHDOG")
        .ok()
        .and_then(|v| v.parse::<usize>().ok())
    {
        capability_params.watchdog_steps = (w > 0).then_some(w);
    }
    // CAP_CONTACT=t, CAP_CONTACT_FALLBACK=t, CAP_CONTACT_FINAL=t, CAP_CONTACT_WEIGHT=w: where
    // the capability agent consults the contact predictor (its executed action, its fallback
    // along the guidance, its final approach), CAP_CONTACT_BACKWARD=1|0 (its moves against
    // the predicate where no forward one is safe), CAP_CONTACT_WAIT_FIRST=1|0 (wait before
    // turning, with CONTACT_WAIT=1); CAP_CONTACT_DEFAULT=1 starts from
    // `CapabilityParams::with_contact()`; CONTACT_WAIT=1 rates waiting by the waiting table.
    if std::env::var("CAP_CONTACT_DEFAULT").is_ok() {
        let tuned = CapabilityParams::with_contact();
        capability_params.contact_threshold = tuned.contact_threshold;
        capability_params.contact_fallback_threshold = tuned.contact_fallback_threshold;
        capability_params.contact_final_threshold = tuned.contact_final_threshold;
        capability_params.contact_weight = tuned.contact_weight;
        capability_params.contact_backward = tuned.contact_backward;
        capability_params.contact_wait_first = tuned.contact_wait_first;
        capability_params.progress_weight = tuned.progress_weight;
        capability_params.wall_risk = tuned.wall_risk;
        capability_params.wall_risk_everywhere = tuned.wall_risk_everywhere;
    }
    if let Ok(v) = std::env::var("CAP_CONTACT_BACKWARD") {
        capability_params.contact_backward = v == "1";
    }
    if let Ok(v) = std::env::var("CAP_CONTACT_WAIT_FIRST") {
        capability_params.contact_wait_first = v == "1";
    }
    let threshold = |k: &str| {
        let t = std::env::var(k).ok()?.parse::<f32>().ok()?;
        Some((t >= 0.0).then_some(t))
    };
    if let Some(t) = threshold("CAP_CONTACT") {
        capability_params.contact_threshold = t;
    }
    if let Some(t) = threshold("CAP_CONTACT_FALLBACK") {
        capability_params.contact_fallback_threshold = t;
    }
    if let Some(t) = threshold("CAP_CONTACT_FINAL") {
        capability_params.contact_final_threshold = t;
    }
    if let Some(w) = std::env::var("CAP_CONTACT_WEIGHT")
        .ok()
        .and_then(|v| v.parse::<f32>().ok())
    {
        capability_params.contact_weight = w;
    }
    // CAP_PROGRESS=b: the executed capability's scaled values gain b x each heading's cosine
    // with the guidance.
    if let Some(b) = std::env::var("CAP_PROGRESS")
        .ok()
        .and_then(|v| v.parse::<f32>().ok())
    {
        capability_params.progress_weight = b;
    }
    let capability = || {
        let agent = CapabilityAgent::new(library.clone(), &spec, capability_params)
            .unwrap()
            .with_contact_model(contact.clone());
        match wait_contact.clone() {
            Some(m) => agent.with_wait_contact_model(m),
            None => agent,
        }
    };
    let make = |k: usize| -> Box<dyn Controller + Send> {
        match k {
            0 => Box::new(capability()),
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
            5 => Box::new(
                Shield::with_params(
                    Box::new(
                        CapabilityAgent::new(library.clone(), &spec, capability_params).unwrap(),
                    ),
                    &spec.nav(),
                    shield_params(ShieldParams::default()),
                )
                .expect("shield"),
            ),
            6 => Box::new(
                Shield::with_params(
                    Box::new(
                        ComplexAgent::new(
                            library.clone(),
                            &spec,
                            complex_params(ComplexParams::shielded(&spec)),
                        )
                        .unwrap(),
                    ),
                    &spec.nav(),
                    shield_params(ShieldParams::behind_complex()),
                )
                .expect("shield"),
            ),
            4 => registry::build("potential-field", &spec, None).expect("potential-field"),
            _ => {
                let agent =
                    ComplexAgent::new(library.clone(), &spec, complex_params(complex_base(&spec)))
                        .unwrap()
                        .with_contact_model(contact.clone());
                match wait_contact.clone() {
                    Some(m) => Box::new(agent.with_wait_contact_model(m)),
                    None => Box::new(agent),
                }
            }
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
        let seed = streams::world_seed(spec.seed, kind, offset + i);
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
    // TAIL=n: where the extra length of the complex agent's n worst-error episodes comes from
    // (see `tail`).
    if let Some(n) = std::env::var("TAIL").ok().and_then(|v| v.parse().ok()) {
        let agent = |_: usize| {
            let agent =
                ComplexAgent::new(library.clone(), &spec, complex_params(complex_base(&spec)))
                    .unwrap()
                    .with_contact_model(contact.clone());
            match wait_contact.clone() {
                Some(m) => agent.with_wait_contact_model(m),
                None => agent,
            }
        };
        tail(&agent, &spec, &nav, (kind, offset), worlds, n);
        return;
    }
    // WALL_DIAG=1: the wall contacts of the capability agent (AGENTS=capability) or the
    // complex agent (see `wall_diagnose`).
    if std::env::var("WALL_DIAG").is_ok() {
        let k = if std::env::var("AGENTS").is_ok_and(|a| a == "capability") {
            0
        } else {
            2
        };
        wall_diagnose(&|| make(k), &nav, (spec.seed, kind, offset), worlds);
        return;
    }
    // CAP_EXCESS=1: where the capability agent's extra length goes (see `capability_excess`).
    if std::env::var("CAP_EXCESS").is_ok() {
        capability_excess(&capability, &spec, &nav, (kind, offset), worlds);
        return;
    }
    // DIAG=1: the complex agent's collision steps split by what it was doing (see `diagnose`).
    if std::env::var("DIAG").is_ok() {
        let params = complex_params(complex_base(&spec));
        diagnose(
            &library,
            (&contact, wait_contact.as_ref()),
            &spec,
            &nav,
            params,
            (kind, offset),
            worlds,
        );
        return;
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
    let results: Vec<Vec<(EpisodeRecord, f64)>> = (0..worlds)
        .into_par_iter()
        .map(|i| {
            let seed = streams::world_seed(spec.seed, kind, offset + i as u64);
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
                    if std::env::var("PRINT_ERRORS").is_ok() {
                        println!("ERR {} world {i} error {:?} steps {}", labels[k], record.path_error, record.steps);
                    }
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
        if std::env::var("QUANTILES").is_ok() {
            let q = |f: f64| {
                errors
                    .get((f * errors.len() as f64) as usize)
                    .copied()
                    .unwrap_or(f32::NAN)
            };
            eprintln!(
                "{label}: path error p10 {:.4} p25 {:.4} p50 {:.4} p75 {:.4} p90 {:.4}",
                q(0.1),
                q(0.25),
                q(0.5),
                q(0.75),
                q(0.9)
            );
        }
        let steps: usize = records.iter().map(|r| r.0.steps).sum();
        let seconds: f64 = records.iter().map(|r| r.1).sum();
        let unfamiliar: u64 = records.iter().map(|r| r.0.stats.unfamiliar_steps).sum();
        let collisions: u64 = records.iter().map(|r| r.0.collisions).sum();
        let per_episode = |f: &dyn Fn(&EpisodeRecord) -> u64| {
            records.iter().map(|r| f(&r.0)).sum::<u64>() as f64 / n
        };
        println!(
            "{label:22} success {:.3} median_error {:.4} collision_free {:.3} collision_steps {} (wall/own/struck per ep {:.2}/{:.2}/{:.2}) steps {} decision_time_per_step {:.2} us unfamiliar {:.3}",
            success,
            median,
            free,
            collisions,
            per_episode(&|r| r.wall_steps),
            per_episode(&|r| r.obstacle_steps),
            per_episode(&|r| r.struck_steps),
            steps,
            1e6 * seconds / steps.max(1) as f64,
            unfamiliar as f64 / steps.max(1) as f64
        );
    }
}

/// Training-population worlds `from..from + count` with their obstacles' walk recorded.
fn recorded_worlds(spec: &ExperimentSpec, from: u64, count: usize) -> Vec<RecordedWorld> {
    let nav = spec.nav();
    (0..count as u64)
        .into_par_iter()
        .map(|i| {
            let seed = streams::world_seed(spec.seed, WorldKind::Training, from + i);
            let world = World::generate(&nav, seed).expect("world");
            RecordedWorld::new(world, &nav, MAX_TIME_OFFSET)
        })
        .collect()
}

/// The contact predictor estimated on the spec's training worlds, its held-out errors printed.
fn contact_model(spec: &ExperimentSpec) -> Arc<ContactModel> {
    let env = |k: &str| std::env::var(k).ok().and_then(|v| v.parse::<usize>().ok());
    let count = env("CONTACT_WORLDS").unwrap_or(spec.explore.worlds);
    let mut params = ContactParams::default();
    if let Some(h) = env("CONTACT_HORIZON") {
        params.horizon = h;
    }
    if let Some(s) = env("CONTACT_STARTS") {
        params.starts = s;
    }
    let clock = Instant::now();
    let worlds = recorded_worlds(spec, 0, count);
    let mut model = ContactModel::estimate(&spec.nav(), &worlds, params);
    // CONTACT_REFINE=k: k times re-estimated with rollouts that follow the previous model's
    // decisions (threshold CONTACT_FOLLOW, default 0.1) after each rated move.
    for _ in 0..refinements() {
        model = model.refined(&model, &spec.nav(), &worlds, follow_threshold());
    }
    let seconds = clock.elapsed().as_secs_f64();
    let trials: u32 = model.trials.iter().sum();
    let contacts: u32 = model.contacts.iter().sum();
    eprintln!(
        "contact model: {count} worlds, {trials} steps, {contacts} contacts, horizon {}, in {seconds:.1} s",
        params.horizon
    );
    if std::env::var("CONTACT_ASSESS").is_ok() {
        let held_out = recorded_worlds(spec, streams::VALIDATION_INDEX + 500_000, count);
        for threshold in [0.05, 0.1, 0.2, 0.3, 0.5] {
            let a = model.assess(&spec.nav(), &held_out, threshold);
            eprintln!(
                "held out: {} steps, contact rate {:.4}, brier {:.4}; threshold {threshold}: safe {:.3} of steps, delta {:.4}, recall {:.3}",
                a.samples,
                a.contacts as f64 / a.samples.max(1) as f64,
                a.brier,
                a.safe as f64 / a.samples.max(1) as f64,
                a.delta(),
                a.recall()
            );
        }
        for (cell, (t, c)) in model.trials.iter().zip(&model.contacts).enumerate() {
            if *t > 0 {
                eprintln!(
                    "cell {cell:3} trials {t:6} contacts {c:6} p {:.3}",
                    (*c as f32 + 1.0) / (*t as f32 + 2.0)
                );
            }
        }
    }
    Arc::new(model)
}

fn refinements() -> usize {
    std::env::var("CONTACT_REFINE")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(0)
}

fn follow_threshold() -> f32 {
    std::env::var("CONTACT_FOLLOW")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(0.1)
}

/// The waiting table of the contact predictor (CONTACT_WAIT=1); with CONTACT_REFINE, its
/// rollouts follow `moves`' decisions after waiting.
fn wait_contact_model(spec: &ExperimentSpec, moves: &ContactModel) -> Option<Arc<ContactModel>> {
    std::env::var("CONTACT_WAIT").ok()?;
    let mut m = ContactModel::empty(moves.params, spec.nav().agent.step_length);
    m.wait = true;
    let worlds = recorded_worlds(spec, 0, spec.explore.worlds);
    // CONTACT_REFINE_WAIT=1: only the waiting table follows the moves' decisions.
    if refinements() > 0 || std::env::var("CONTACT_REFINE_WAIT").is_ok() {
        return Some(Arc::new(m.refined(
            moves,
            &spec.nav(),
            &worlds,
            follow_threshold(),
        )));
    }
    Some(Arc::new(m.estimated(&spec.nav(), &worlds)))
}

/// The complex agent's parameters before the knobs: `complex+contact`'s
/// (`ComplexParams::contact`) with CONTACT_DEFAULT=1 (and CONTACT_WAIT=1 for its waiting
/// table), else the plain agent's.
fn complex_base(spec: &ExperimentSpec) -> ComplexParams {
    if std::env::var("CONTACT_DEFAULT").is_ok() {
        ComplexParams::contact(spec)
    } else {
        ComplexParams::from_spec(spec)
    }
}

/// The complex agent's parameters: `params`, changed by the environment's knobs.
fn complex_params(mut params: ComplexParams) -> ComplexParams {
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
    // NOWAIT, WAIT, CORNERED, LEARNED_IN_DANGER (BLIND_IN_DANGER: off), BLOCKED=steps: the
    // options of the same names.
    if std::env::var("NOWAIT").is_ok() {
        params.wait_for_obstacles = false;
    }
    if std::env::var("WAIT").is_ok() {
        params.wait_for_obstacles = true;
    }
    // CONTACT_NEAREST=1: at a danger, the safe move nearest the desired direction.
    if std::env::var("CONTACT_NEAREST").is_ok() {
        params.contact_nearest = true;
    }
    // CONTACT_WAIT_PROGRESS=c: waiting's progress under CONTACT_NEAREST.
    if let Some(c) = std::env::var("CONTACT_WAIT_PROGRESS")
        .ok()
        .and_then(|v| v.parse().ok())
    {
        params.contact_wait_progress = c;
    }
    // CONTACT_WALL_MARGIN=m (0: off): under CONTACT_NEAREST, the safe moves clear of the walls
    // with m on the radius first.
    if let Some(m) = std::env::var("CONTACT_WALL_MARGIN")
        .ok()
        .and_then(|v| v.parse::<f32>().ok())
    {
        params.contact_wall_margin = (m > 0.0).then_some(m);
    }
    if std::env::var("CORNERED").is_ok() {
        params.unfiltered_when_cornered = true;
    }
    if std::env::var("LEARNED_IN_DANGER").is_ok() {
        params.learned_in_danger = true;
    }
    if std::env::var("BLIND_IN_DANGER").is_ok() {
        params.learned_in_danger = false;
    }
    // DANGER_WEIGHT=w: the learned move's progress weight at a near danger; NO_DANGER_WEIGHT:
    // the rules act there.
    if let Some(w) = std::env::var("DANGER_WEIGHT")
        .ok()
        .and_then(|v| v.parse().ok())
    {
        params.danger_progress_weight = Some(w);
    }
    // CONTACT_THRESHOLD=p (off by default), CONTACT_WEIGHT=w: the learned move's use of the
    // contact predictor.
    if let Some(t) = std::env::var("CONTACT_THRESHOLD")
        .ok()
        .and_then(|v| v.parse().ok())
    {
        params.contact_threshold = Some(t);
    }
    if let Some(t) = std::env::var("CONTACT_GATE")
        .ok()
        .and_then(|v| v.parse().ok())
    {
        params.contact_gate = Some(t);
    }
    if let Some(t) = std::env::var("CONTACT_BLEND")
        .ok()
        .and_then(|v| v.parse().ok())
    {
        params.contact_blend_threshold = Some(t);
    }
    if let Some(w) = std::env::var("CONTACT_WEIGHT")
        .ok()
        .and_then(|v| v.parse().ok())
    {
        params.contact_weight = w;
    }
    if std::env::var("NO_DANGER_WEIGHT").is_ok() {
        params.danger_progress_weight = None;
    }
    // WALLS=reach (0: off): the swept disc of a chosen move clears the walls over that
    // fraction of a step.
    if let Some(r) = std::env::var("WALLS").ok().and_then(|v| v.parse().ok()) {
        params.wall_reach = (r > 0.0).then_some(r);
    }
    // WALL_RISK=p: the wall filter passes only moves whose probability of a wall this step,
    // under the heading and step noise, is at most p (wall_risk); WALL_RISK_ALL=1: the final
    // approach and the fallback heed it too.
    if let Some(p) = std::env::var("WALL_RISK")
        .ok()
        .and_then(|v| v.parse::<f32>().ok())
    {
        params.wall_risk = (p >= 0.0).then_some(p);
    }
    if let Ok(v) = std::env::var("WALL_RISK_ALL") {
        params.wall_risk_everywhere = v == "1";
    }
    // WALL_RISK_PATIENCE=steps: without a new least distance to the goal for that long, the
    // nominal sweep alone filters until the next one.
    if let Some(n) = std::env::var("WALL_RISK_PATIENCE")
        .ok()
        .and_then(|v| v.parse::<usize>().ok())
    {
        params.wall_risk_patience = n;
    }
    // WALL_RISK_RELAXED=p: the threshold after WALL_RISK_PATIENCE.
    if let Some(p) = std::env::var("WALL_RISK_RELAXED")
        .ok()
        .and_then(|v| v.parse::<f32>().ok())
    {
        params.wall_risk_relaxed = p;
    }
    if let Some(b) = std::env::var("BLOCKED").ok().and_then(|v| v.parse().ok()) {
        params.blocked_steps = b;
    }
    params
}

/// The complex agent recording what each step did.
struct Diagnosed {
    agent: ComplexAgent,
    steps: Vec<Execution>,
}

impl Controller for Diagnosed {
    fn name(&self) -> &str {
        self.agent.name()
    }
    fn reset(&mut self, world: &World, seed: u64) {
        self.agent.reset(world, seed);
        self.steps.clear();
    }
    fn act(
        &mut self,
        percept: &templar_nav::episode::Percept<'_>,
        privileged: Option<&templar_nav::episode::Privileged<'_>>,
    ) -> templar_nav::episode::Action {
        let action = self.agent.act(percept, privileged);
        self.steps.push(self.agent.execution());
        action
    }
    fn explain(&self) -> Option<templar_nav::trace::Decision> {
        self.agent.explain()
    }
}

/// Splits the complex agent's collision steps by cause and by what it was doing: the mode of
/// its decision, dodging, detouring, only waiting admissible; the gap to the nearest obstacle
/// when it decided; whether the contact continues one (a run of contact steps); and whether
/// one of the 17 actions, noise-free, would have been collision-free that step (judged by the
/// episode's own rule against the obstacles' true next positions).
fn diagnose(
    library: &Arc<CapabilityLibrary>,
    (contact, wait_contact): (&Arc<ContactModel>, Option<&Arc<ContactModel>>),
    spec: &ExperimentSpec,
    nav: &templar_nav::spec::NavSpec,
    params: ComplexParams,
    (kind, offset): (WorldKind, u64),
    worlds: usize,
) {
    use std::collections::BTreeMap;
    use templar_nav::actions::{ACTIONS, command};
    use templar_nav::dynamics;
    use templar_nav::trace::Collision;

    let tallies: Vec<BTreeMap<String, u64>> = (0..worlds)
        .into_par_iter()
        .map(|i| {
            let mut tally = BTreeMap::new();
            let mut add = |key: String| *tally.entry(key).or_insert(0u64) += 1;
            let seed = streams::world_seed(spec.seed, kind, offset + i as u64);
            let world = World::generate(nav, seed).expect("world");
            let plan = WorldPlan::new(nav, &world).expect("plan");
            let agent = ComplexAgent::new(library.clone(), spec, params)
                .unwrap()
                .with_contact_model(contact.clone());
            let agent = match wait_contact {
                Some(m) => agent.with_wait_contact_model(m.clone()),
                None => agent,
            };
            let mut agent = Diagnosed {
                agent,
                steps: Vec::new(),
            };
            let options = EpisodeOptions {
                record_trace: true,
                ..EpisodeOptions::default()
            };
            let record = run_episode_with(&plan, nav, &world, &mut agent, &options);
            let trace = record.trace.expect("trace");
            let radius = nav.agent.radius;
            let discs = |centres: &[glam::Vec2]| -> Vec<templar_nav::world::Disc> {
                centres
                    .iter()
                    .zip(&world.obstacles)
                    .map(|(&center, d)| templar_nav::world::Disc {
                        center,
                        radius: d.radius,
                    })
                    .collect()
            };
            add("steps".into());
            let mut previous_contact = false;
            let mut first_seen = false;
            // Which causes the episode's contacts had: an episode with wall contacts only
            // is kept clean by the walls alone.
            let mut causes = std::collections::BTreeSet::new();
            for (t, step) in trace.steps.iter().enumerate() {
                let Some(collision) = step.collision else {
                    previous_contact = false;
                    continue;
                };
                let cause = match collision {
                    Collision::Wall => "wall",
                    Collision::OwnMove => "own",
                    Collision::Struck => "struck",
                };
                let mode = step
                    .decision
                    .as_ref()
                    .map_or("none".to_string(), |d| format!("{:?}", d.mode));
                let execution = agent.steps.get(t).copied().unwrap_or_default();
                let doing = if execution.learned_move {
                    format!("{mode}+learned")
                } else if execution.detour {
                    format!("{mode}+detour")
                } else if execution.waiting_only {
                    format!("{mode}+wait-only")
                } else {
                    mode
                };
                let now = discs(&step.obstacles);
                let gap = dynamics::clearance(step.position, radius, &[], &now);
                let gap = if gap < 0.0 {
                    "<0"
                } else if gap < 0.1 {
                    "<0.1"
                } else if gap < 0.3 {
                    "<0.3"
                } else {
                    ">=0.3"
                };
                let after = trace
                    .steps
                    .get(t + 1)
                    .map_or(&trace.end_obstacles, |s| &s.obstacles);
                let next = discs(after);
                let escape = (0..ACTIONS).any(|a| {
                    let c = command(a);
                    let target = step.position
                        + glam::Vec2::from_angle(c.heading) * c.speed * nav.agent.step_length;
                    !dynamics::resolve(step.position, target, radius, &world.boundary, &next)
                        .collision
                });
                let run = if previous_contact { "continued" } else { "new" };
                previous_contact = true;
                let moving = if step.action.speed > 0.0 {
                    "moving"
                } else {
                    "waiting"
                };
                causes.insert(cause);
                add(format!("all {cause}"));
                add(format!("all {run} {cause}"));
                add(format!("all {cause} {moving}"));
                if run == "new" {
                    if cause == "wall" {
                        // Whether the move, noise-free, cleared the walls over 1.5 / 1 step.
                        let heading = glam::Vec2::from_angle(step.action.heading);
                        let clear = |reach: f32| {
                            step.action.speed == 0.0
                                || templar_nav::geometry::swept_disc_clear_of_walls(
                                    step.position,
                                    step.position + heading * reach * nav.agent.step_length,
                                    radius,
                                    &world.boundary,
                                )
                        };
                        add(format!(
                            "new wall doing {doing}, clear over 1.5 {} over 1 {}",
                            clear(1.5),
                            clear(1.0)
                        ));
                    }
                    // What starts a contact decides the collision-free rate.
                    add(format!("new {cause}"));
                    add(format!("new {cause} doing {doing}"));
                    add(format!("new {cause} gap {gap}"));
                    add(format!("new {cause} escape {escape}"));
                    if let Some((risk, least)) = execution.contact_risk {
                        let bin = |p: f32| {
                            [0.02, 0.05, 0.1, 0.2, 0.4]
                                .iter()
                                .take_while(|&&e| p >= e)
                                .count()
                        };
                        add(format!(
                            "new {cause} risk bin {} least bin {}",
                            bin(risk),
                            bin(least)
                        ));
                        // Cornered (no move rated safe): what the step before did.
                        if risk > 0.1 {
                            let before = t.checked_sub(1).and_then(|b| agent.steps.get(b));
                            let what =
                                before.map_or("none".to_string(), |e| match e.contact_risk {
                                    Some((r, _)) => format!("learned, risk bin {}", bin(r)),
                                    None if e.learned_move => "learned".into(),
                                    None => "blend".into(),
                                });
                            add(format!("new {cause} cornered, the step before {what}"));
                        }
                    }
                    add(format!("new {cause} {moving}"));
                }
                if !first_seen {
                    first_seen = true;
                    add(format!("first {cause} doing {doing}"));
                    if std::env::var("DIAG_PRINT").is_ok() {
                        println!("first contact world {i} step {t} {cause} {doing} {moving}");
                    }
                }
            }
            if !causes.is_empty() {
                let causes: Vec<&str> = causes.into_iter().collect();
                add(format!("episodes with contacts by {}", causes.join("+")));
            }
            tally
        })
        .collect();
    let mut total: BTreeMap<String, u64> = BTreeMap::new();
    for tally in tallies {
        for (k, v) in tally {
            *total.entry(k).or_insert(0) += v;
        }
    }
    for (k, v) in total {
        println!("{k:40} {v:8} {:.3}/ep", v as f64 / worlds as f64);
    }
}

/// The wall contacts of `make`'s agent over `worlds` episodes: the episodes by the causes of
/// their contacts; each new wall contact (not continuing one) by the decision's mode, the gap
/// to the wall when it decided, and the probability of a wall the executed command had under
/// the noise ([`WallRisk`]), with whether its disc swept over 1.5 steps noise-free cleared the
/// walls; and the wall steps that continue a contact.
fn wall_diagnose(
    make: &(dyn Fn() -> Box<dyn Controller + Send> + Sync),
    nav: &templar_nav::spec::NavSpec,
    (seed, kind, offset): (u64, WorldKind, u64),
    worlds: usize,
) {
    use std::collections::{BTreeMap, BTreeSet};
    use templar_nav::trace::Collision;
    use templar_nav::wall_risk::WallRisk;

    let risk = WallRisk::new(&nav.agent);
    let radius = nav.agent.radius;
    let bin = |p: f32, edges: &[f32]| -> String {
        let k = edges.iter().take_while(|&&e| p >= e).count();
        match k {
            0 => format!("<{}", edges[0]),
            k => format!(">={}", edges[k - 1]),
        }
    };
    let tallies: Vec<BTreeMap<String, u64>> = (0..worlds)
        .into_par_iter()
        .map(|i| {
            let mut tally = BTreeMap::new();
            let mut add = |key: String| *tally.entry(key).or_insert(0u64) += 1;
            let world_seed = streams::world_seed(seed, kind, offset + i as u64);
            let world = World::generate(nav, world_seed).expect("world");
            let plan = WorldPlan::new(nav, &world).expect("plan");
            let mut agent = make();
            let options = EpisodeOptions {
                record_trace: true,
                ..EpisodeOptions::default()
            };
            let record = run_episode_with(&plan, nav, &world, agent.as_mut(), &options);
            let trace = record.trace.expect("trace");
            let mut causes = BTreeSet::new();
            let mut previous_wall = false;
            for step in &trace.steps {
                let wall = step.collision == Some(Collision::Wall);
                if let Some(c) = step.collision {
                    causes.insert(match c {
                        Collision::Wall => "wall",
                        Collision::OwnMove => "own",
                        Collision::Struck => "struck",
                    });
                }
                let mode = step
                    .decision
                    .as_ref()
                    .map_or("none".to_string(), |d| format!("{:?}", d.mode));
                let a = step.action;
                let p = risk.probability_along(step.position, a.heading, a.speed, &world.boundary);
                if wall && previous_wall {
                    add("wall continued".into());
                    add(format!(
                        "wall continued {mode} risk {}",
                        bin(p, &[0.01, 0.05, 0.2, 0.5])
                    ));
                    if std::env::var("WALL_PRINT").is_ok() {
                        let gap = templar_nav::geometry::distance_to_boundary(
                            step.position,
                            &world.boundary,
                        ) - radius;
                        let risks: Vec<String> = (0..16)
                            .map(|h| format!("{:.2}", risk.probability(step.position, h, &world.boundary)))
                            .collect();
                        println!(
                            "continued world {i} at {:?} gap {gap:.4} {mode} heading {:.3} risk {p:.2} headings {}",
                            step.position,
                            a.heading,
                            risks.join(" ")
                        );
                    }
                } else if wall {
                    let gap =
                        templar_nav::geometry::distance_to_boundary(step.position, &world.boundary)
                            - radius;
                    let heading = glam::Vec2::from_angle(a.heading);
                    let clear = templar_nav::geometry::swept_disc_clear_of_walls(
                        step.position,
                        step.position + heading * 1.5 * nav.agent.step_length,
                        radius,
                        &world.boundary,
                    );
                    add("wall new".into());
                    add(format!("wall new {mode}"));
                    add(format!(
                        "wall new {mode} risk {}",
                        bin(p, &[0.01, 0.05, 0.2, 0.5])
                    ));
                    add(format!(
                        "wall new gap {}",
                        bin(gap, &[0.02, 0.05, 0.1, 0.2])
                    ));
                    add(format!("wall new clear over 1.5 {clear}"));
                    if causes.len() == 1 {
                        add(format!("wall new before other contacts {mode}"));
                    }
                }
                previous_wall = wall;
            }
            if !causes.is_empty() {
                let causes: Vec<&str> = causes.into_iter().collect();
                add(format!("episodes with contacts by {}", causes.join("+")));
            }
            if record.collision_free {
                add("episodes collision-free".into());
            }
            if record.success {
                add("episodes successful".into());
            }
            tally
        })
        .collect();
    let mut total: BTreeMap<String, u64> = BTreeMap::new();
    for tally in tallies {
        for (k, v) in tally {
            *total.entry(k).or_insert(0) += v;
        }
    }
    for (k, v) in total {
        println!("{k:48} {v:8} {:.3}/ep", v as f64 / worlds as f64);
    }
}

/// The complex agent's `n` worst path errors over `worlds` episodes, their extra length split
/// by what each step did. A step's loss is its travel minus what it took off the static
/// shortest distance to the goal (the guidance's), so an episode's losses add up to its extra
/// length. Steps are classed as the learned move at a danger (by its angle to the desired
/// direction), the blend or fallback along the guidance or along the plan where the two
/// disagree, a blocked replan's detour, the final capability; "return" marks the non-danger
/// steps within 10 steps after a learned move's run. Runs at a danger are counted with the
/// obstacle nearest at their start: "same obstacle" when the previous run's was the same one.
fn tail(
    agent: &(dyn Fn(usize) -> ComplexAgent + Sync),
    spec: &ExperimentSpec,
    nav: &templar_nav::spec::NavSpec,
    (kind, offset): (WorldKind, u64),
    worlds: usize,
    n: usize,
) {
    use std::collections::BTreeMap;

    let episodes: Vec<(usize, f32, f32, BTreeMap<String, f64>)> = (0..worlds)
        .into_par_iter()
        .map(|i| {
            let seed = streams::world_seed(spec.seed, kind, offset + i as u64);
            let world = World::generate(nav, seed).expect("world");
            let plan = WorldPlan::new(nav, &world).expect("plan");
            let mut diagnosed = Diagnosed {
                agent: agent(i),
                steps: Vec::new(),
            };
            let options = EpisodeOptions {
                record_trace: true,
                ..EpisodeOptions::default()
            };
            let record = run_episode_with(&plan, nav, &world, &mut diagnosed, &options);
            let trace = record.trace.expect("trace");
            let mut tally: BTreeMap<String, f64> = BTreeMap::new();
            let Some(error) = record.path_error else {
                return (i, f32::NEG_INFINITY, 0.0, tally);
            };
            let mut add = |k: &str, v: f64| *tally.entry(k.to_string()).or_insert(0.0) += v;
            let distance = |p: glam::Vec2| plan.guidance.at(p).map_or(f32::NAN, |(_, d)| d);
            let mut since_run = usize::MAX;
            let mut previous: Option<(bool, usize)> = None; // (in a run, its obstacle)
            let mut planned_before = None;
            for (t, step) in trace.steps.iter().enumerate() {
                let next = trace.steps.get(t + 1).map_or(trace.end, |s| s.position);
                let loss =
                    step.position.distance(next) - (distance(step.position) - distance(next));
                let e = diagnosed.steps.get(t).copied().unwrap_or_default();
                let nearest = step
                    .obstacles
                    .iter()
                    .enumerate()
                    .min_by(|a, b| {
                        a.1.distance(step.position)
                            .total_cmp(&b.1.distance(step.position))
                    })
                    .map_or(usize::MAX, |(k, _)| k);
                let class = if e.learned_move {
                    if step.action.speed == 0.0 {
                        "learned wait".to_string()
                    } else {
                        let heading = glam::Vec2::from_angle(step.action.heading);
                        let angle = heading.angle_to(e.desired).abs().to_degrees();
                        let bin = [23.0, 46.0, 91.0, 181.0]
                            .iter()
                            .take_while(|&&b| angle >= b)
                            .count();
                        let bins = ["<23", "23-45", "45-90", ">90"];
                        format!("learned {} deg", bins[bin.min(3)])
                    }
                } else if e.detour {
                    "detour (blocked replan)".into()
                } else if e.desired == glam::Vec2::ZERO {
                    "final".into()
                } else if since_run <= 10 {
                    format!("return {}", if e.planned { "plan" } else { "guidance" })
                } else if e.planned {
                    "blend along the plan".into()
                } else {
                    "blend along the guidance".into()
                };
                add(&format!("loss {class}"), f64::from(loss));
                if class == "learned >90 deg"
                    && let Some(f) = e.side_risk
                {
                    let bin = if f.is_infinite() {
                        "walls"
                    } else if f <= 0.1 {
                        "<=0.1"
                    } else {
                        ">0.1"
                    };
                    let w = e
                        .wait_risk
                        .map_or("?", |w| if w <= 0.1 { "<=0.1" } else { ">0.1" });
                    add(
                        &format!("steps {class}, least side risk {bin}, wait risk {w}"),
                        1.0,
                    );
                }
                if class.starts_with("learned")
                    && let Some(f) = e.forward_risk
                {
                    let bin = if f.is_infinite() {
                        "walls"
                    } else if f <= 0.05 {
                        "<=0.05"
                    } else if f <= 0.1 {
                        "<=0.1"
                    } else if f <= 0.3 {
                        "<=0.3"
                    } else {
                        ">0.3"
                    };
                    add(&format!("steps {class}, least forward risk {bin}"), 1.0);
                    let (risk, _) = e.contact_risk.unwrap_or_default();
                    let chosen = if risk <= 0.05 {
                        "<=0.05"
                    } else if risk <= 0.1 {
                        "<=0.1"
                    } else {
                        ">0.1"
                    };
                    add(&format!("steps {class}, chosen risk {chosen}"), 1.0);
                }
                add(&format!("steps {class}"), 1.0);
                if e.desired != glam::Vec2::ZERO {
                    if planned_before.is_some_and(|p| p != e.planned) {
                        add("desired flips plan/guidance", 1.0);
                    }
                    planned_before = Some(e.planned);
                }
                if e.learned_move {
                    if !previous.is_some_and(|(run, _)| run) {
                        add("danger runs", 1.0);
                        if previous.is_some_and(|(_, o)| o == nearest) {
                            add("danger runs, same obstacle as the last run", 1.0);
                        }
                    }
                    previous = Some((true, nearest));
                    since_run = 0;
                } else {
                    if let Some((run, o)) = previous.as_mut()
                        && *run
                    {
                        *run = false;
                        let _ = o;
                    }
                    since_run = since_run.saturating_add(1);
                }
            }
            let excess = record.path_length - record.optimal_length.unwrap_or(0.0);
            (i, error, excess, tally)
        })
        .collect();
    let mut order: Vec<usize> = (0..episodes.len()).collect();
    order.sort_by(|&a, &b| episodes[b].1.total_cmp(&episodes[a].1));
    let mut total: BTreeMap<String, f64> = BTreeMap::new();
    // TAIL_SKIP=m: from the (m+1)-th worst on (the median's neighbourhood, say).
    let skip = std::env::var("TAIL_SKIP")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(0);
    for &k in order.iter().skip(skip).take(n) {
        let (i, error, excess, tally) = &episodes[k];
        let losses: f64 = tally
            .iter()
            .filter(|(k, _)| k.starts_with("loss"))
            .map(|(_, v)| v)
            .sum();
        println!("world {i} error {error:.3} extra {excess:.2} m (losses {losses:.2} m)");
        if std::env::var("TAIL_PRINT").is_ok() {
            for (k, v) in tally {
                println!("    {k:44} {v:8.2}");
            }
        }
        for (k, v) in tally {
            *total.entry(k.clone()).or_insert(0.0) += v;
        }
    }
    for (k, v) in total {
        println!("{k:48} {v:8.2}");
    }
}

/// The shield's parameters `params`, changed by SHIELD_HORIZON (steps), SHIELD_MARGIN (radii),
/// SHIELD_SPREAD and SHIELD_DISC (metres).
fn shield_params(mut params: ShieldParams) -> ShieldParams {
    let knob = |name: &str| std::env::var(name).ok().and_then(|v| v.parse::<f32>().ok());
    if let Some(h) = knob("SHIELD_HORIZON") {
        params.orca.time_horizon = h;
    }
    if let Some(m) = knob("SHIELD_MARGIN") {
        params.orca.safety_margin = m;
    }
    if let Some(s) = knob("SHIELD_SPREAD") {
        params.orca.spread = s;
    }
    params.disc_radius = knob("SHIELD_DISC").or(params.disc_radius);
    params
}

/// Where the capability agent's extra length goes over `worlds` episodes. A step's loss is its
/// travel minus what it took off the static shortest distance to the goal (the guidance's), so
/// an episode's losses add up to `L - (d0 - d_end)`; `L* - d0` (the frozen obstacles' detour) is
/// the rest of `L - L*`. Steps are classed by mode (final, fallback, capability), a near
/// danger (an obstacle within `motion::NEAR_RANGE` of the disc), and for the capability the
/// cosine of the executed heading with the guidance and of the chosen predicate with it.
/// Printed: each class's steps and loss per episode (in units of `L*`, mean over episodes), and
/// the median path error with that class's loss removed.
fn capability_excess<A: Controller + Send>(
    make: &(dyn Fn() -> A + Sync),
    spec: &ExperimentSpec,
    nav: &templar_nav::spec::NavSpec,
    (kind, offset): (WorldKind, u64),
    worlds: usize,
) {
    use std::collections::BTreeMap;
    use templar_nav::dynamics;
    use templar_nav::ring::predicate_vector;
    use templar_nav::trace::Mode;

    struct Episode {
        error: f32,
        optimal: f32,
        losses: BTreeMap<String, (u64, f32)>,
    }
    let episodes: Vec<Option<Episode>> = (0..worlds)
        .into_par_iter()
        .map(|i| {
            let seed = streams::world_seed(spec.seed, kind, offset + i as u64);
            let world = World::generate(nav, seed).expect("world");
            let plan = WorldPlan::new(nav, &world).expect("plan");
            let mut agent = make();
            let options = EpisodeOptions {
                record_trace: true,
                ..EpisodeOptions::default()
            };
            let record = run_episode_with(&plan, nav, &world, &mut agent, &options);
            let error = record.path_error?;
            let optimal = record.optimal_length?;
            let trace = record.trace.expect("trace");
            let radius = nav.agent.radius;
            let distance = |p: glam::Vec2| plan.guidance.at(p).map_or(f32::NAN, |(_, d)| d);
            let mut losses: BTreeMap<String, (u64, f32)> = BTreeMap::new();
            let mut add = |key: String, loss: f32| {
                let e = losses.entry(key).or_insert((0, 0.0));
                e.0 += 1;
                e.1 += loss;
            };
            let d0 = distance(world.start);
            add("snapshot L*-d0".into(), optimal - d0);
            for (t, step) in trace.steps.iter().enumerate() {
                let next = trace.steps.get(t + 1).map_or(trace.end, |s| s.position);
                let travelled = step.position.distance(next);
                let (d, dn) = (distance(step.position), distance(next));
                let loss = if d.is_finite() && dn.is_finite() {
                    travelled - (d - dn)
                } else {
                    0.0
                };
                let discs: Vec<templar_nav::world::Disc> = step
                    .obstacles
                    .iter()
                    .zip(&world.obstacles)
                    .map(|(&center, o)| templar_nav::world::Disc {
                        center,
                        radius: o.radius,
                    })
                    .collect();
                let gap = dynamics::clearance(step.position, radius, &[], &discs);
                let danger = if gap < templar_nav::motion::NEAR_RANGE {
                    "danger"
                } else {
                    "clear"
                };
                let guidance = plan
                    .guidance
                    .at(step.position)
                    .map_or(glam::Vec2::ZERO, |g| g.0);
                let heading = glam::Vec2::from_angle(step.action.heading);
                let moving = step.action.speed > 0.0;
                let cos_bin = |c: f32| {
                    if c >= 0.98 {
                        "on (>=0.98)"
                    } else if c >= 0.9 {
                        "22.5 (0.9-0.98)"
                    } else if c >= 0.7 {
                        "45 (0.7-0.9)"
                    } else if c > 0.0 {
                        "67.5 (0-0.7)"
                    } else {
                        "back (<=0)"
                    }
                };
                let decision = step.decision.as_ref();
                let mode = decision.map_or(Mode::Fallback, |d| d.mode);
                let blocked = moving && travelled < 0.25 * nav.agent.step_length;
                let class = match mode {
                    Mode::Final => "final".to_string(),
                    Mode::Fallback => format!("fallback {danger}"),
                    _ => {
                        let d = decision.expect("a capability step explains itself");
                        let predicate = d
                            .applicable
                            .iter()
                            .find(|a| d.chosen.first() == Some(&a.capability))
                            .map(|a| a.predicate);
                        let pc = predicate.map_or(f32::NAN, |p| predicate_vector(p).dot(guidance));
                        let how = if !moving {
                            "wait".to_string()
                        } else if blocked {
                            "blocked".to_string()
                        } else {
                            format!("heading {}", cos_bin(heading.dot(guidance)))
                        };
                        let pbin = if pc >= 0.92 { "pred on" } else { "pred off" };
                        format!("capability {danger} {how} {pbin}")
                    }
                };
                add(class.clone(), loss);
                let coarse = class.split(' ').take(2).collect::<Vec<_>>().join(" ");
                add(format!("= {coarse}"), loss);
            }
            Some(Episode {
                error,
                optimal,
                losses,
            })
        })
        .collect();
    let episodes: Vec<Episode> = episodes.into_iter().flatten().collect();
    let n = episodes.len() as f64;
    let median = |v: &mut Vec<f32>| {
        v.sort_by(f32::total_cmp);
        v.get(v.len() / 2).copied().unwrap_or(f32::NAN)
    };
    let mut errors: Vec<f32> = episodes.iter().map(|e| e.error).collect();
    println!(
        "episodes {} median error {:.4}",
        episodes.len(),
        median(&mut errors)
    );
    let mut keys: Vec<String> = episodes
        .iter()
        .flat_map(|e| e.losses.keys().cloned())
        .collect();
    keys.sort();
    keys.dedup();
    for key in keys {
        let steps: u64 = episodes
            .iter()
            .map(|e| e.losses.get(&key).map_or(0, |l| l.0))
            .sum();
        let share: f64 = episodes
            .iter()
            .map(|e| e.losses.get(&key).map_or(0.0, |l| l.1 / e.optimal) as f64)
            .sum::<f64>()
            / n;
        let mut without: Vec<f32> = episodes
            .iter()
            .map(|e| e.error - e.losses.get(&key).map_or(0.0, |l| l.1) / e.optimal)
            .collect();
        println!(
            "{key:50} steps/ep {:7.2} loss/L* {:+.4} median without {:.4}",
            steps as f64 / n,
            share,
            median(&mut without)
        );
    }
}
