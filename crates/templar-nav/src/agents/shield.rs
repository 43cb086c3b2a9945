//! A rule-based safety layer (`complex+shield`, `capability+shield`): velocity obstacles on
//! obstacle tracks estimated from the scans, around a learned agent's choice.
//!
//! Not privileged. Each step the wrapped agent chooses its action; the shield then
//!
//! 1. finds the rays that read shorter than the walls-only scan (the static map, as in
//!    [`crate::motion`]) and groups neighbouring rays whose hit points are close into one seen
//!    obstacle, a disc of the largest obstacle radius behind the nearest hit;
//! 2. tracks each disc to the nearest one of the previous step (within what an obstacle and the
//!    scan's jitter can move), giving its velocity (zero when new);
//! 3. executes the velocity nearest the agent's chosen one that ORCA ([`Orca::avoid`], orca*'s
//!    tuned defaults, or [`ShieldParams::behind_complex`]) finds free of those tracks and the
//!    walls.
//!
//! With nothing seen the agent's action is executed unchanged. The learned agent keeps its own
//! name with `+shield`, so its unshielded result stays visible beside it.

use glam::Vec2;

use crate::agents::orca::{Orca, OrcaParams, OrcaParamsError};
use crate::episode::{Action, Controller, ControllerStats, Percept, Privileged};
use crate::sensors::RangeSensor;
use crate::spec::NavSpec;
use crate::world::{Disc, World};

/// Least gap (metres) between the walls-only range and a reading for an obstacle hit.
const OBSTACLE_GAP: f32 = 0.02;
/// Largest distance (metres) between the hit points of neighbouring rays on one obstacle.
const SAME_OBSTACLE: f32 = 0.35;
/// Scan jitter (metres) allowed on top of an obstacle's step when matching tracks.
const TRACK_SLACK: f32 = 0.1;

/// The shield's tunables; the default is orca*'s tuned options and the largest obstacle radius.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ShieldParams {
    /// The velocity obstacle's options (the tuned orca* defaults unless swept).
    pub orca: OrcaParams,
    /// Radius (metres) of a seen obstacle's disc behind its nearest hit; `None`: the world's
    /// largest obstacle radius (a scan cannot tell the size).
    pub disc_radius: Option<f32>,
}

impl ShieldParams {
    /// Behind the complex agent (`complex+shield`): half orca*'s safety margin (0.25 radii).
    /// Chosen on 200 training worlds (paper-default library; sweep in BENCHMARKS.md): 86.5%
    /// collision-free, success 100%, median path error 9.7%, against 86.0% / 99.5% / 13.2% with
    /// orca*'s 0.5. Behind the capability agent the default stays (0.25 there: 86.0% -> 81.0%).
    pub fn behind_complex() -> Self {
        Self {
            orca: OrcaParams {
                safety_margin: 0.25,
                ..OrcaParams::default()
            },
            disc_radius: None,
        }
    }
}

/// A learned agent behind the shield (see the module docs).
pub struct Shield {
    inner: Box<dyn Controller + Send>,
    name: String,
    orca: Orca,
    rays: usize,
    max_range: f32,
    step_length: f32,
    radius: f32,
    obstacle_speed: f32,
    sensor: Option<RangeSensor>,
    walls: Vec<f32>,
    previous: Vec<Disc>,
    seen: Vec<Disc>,
    velocities: Vec<Vec2>,
}

impl Shield {
    /// `inner` behind the shield, for the agent and sensors of `spec`; named `<inner>+shield`.
    pub fn new(inner: Box<dyn Controller + Send>, spec: &NavSpec) -> Result<Self, OrcaParamsError> {
        Self::with_params(inner, spec, ShieldParams::default())
    }

    /// [`Shield::new`] with `params`.
    pub fn with_params(
        inner: Box<dyn Controller + Send>,
        spec: &NavSpec,
        params: ShieldParams,
    ) -> Result<Self, OrcaParamsError> {
        Ok(Self {
            name: format!("{}+shield", inner.name()),
            inner,
            orca: Orca::new(spec, params.orca)?,
            rays: spec.sensors.rays,
            max_range: spec.sensors.max_range,
            step_length: spec.agent.step_length,
            radius: (params.disc_radius)
                .unwrap_or(spec.world.obstacle_radius_max)
                .max(0.0),
            obstacle_speed: spec.world.obstacle_speed_ratio * spec.agent.step_length,
            sensor: None,
            walls: Vec::new(),
            previous: Vec::new(),
            seen: Vec::new(),
            velocities: Vec::new(),
        })
    }

    /// The discs seen in `ranges` from `position` (step 1 of the module docs).
    fn see(&mut self, ranges: &[f32], position: Vec2) {
        self.seen.clear();
        let Some(sensor) = self.sensor.as_ref() else {
            return;
        };
        self.walls.resize(sensor.rays(), 1.0);
        sensor.scan(position, &[], &mut self.walls);
        let n = ranges.len().min(self.walls.len());
        let hit = |j: usize| {
            ranges[j] < 1.0 && (self.walls[j] - ranges[j]) * self.max_range >= OBSTACLE_GAP
        };
        let point = |j: usize| position + sensor.directions()[j] * ranges[j] * self.max_range;
        // Start the circular walk after a ray without a hit, so no group is split in two.
        let Some(first) = (0..n).find(|&j| !hit(j)) else {
            return;
        };
        // Per group: its last ray, nearest reading and that reading's direction.
        let mut group: Option<(usize, f32, Vec2)> = None;
        let mut found = Vec::new();
        for k in 1..=n {
            let j = (first + k) % n;
            let continues = group.is_some_and(|(last, _, _)| {
                hit(j) && point(last).distance(point(j)) <= SAME_OBSTACLE
            });
            if !continues && let Some((_, nearest, direction)) = group.take() {
                found.push((nearest, direction));
            }
            if hit(j) {
                let reading = ranges[j] * self.max_range;
                let direction = sensor.directions()[j];
                group = Some(match group {
                    Some((_, nearest, d)) if nearest <= reading => (j, nearest, d),
                    _ => (j, reading, direction),
                });
            }
        }
        found.extend(group.map(|(_, nearest, direction)| (nearest, direction)));
        let radius = self.radius;
        self.seen
            .extend(found.into_iter().map(|(nearest, direction)| Disc {
                center: position + direction * (nearest + radius),
                radius,
            }));
    }

    /// The velocity of each seen disc from the previous step's (step 2 of the module docs).
    fn track(&mut self) {
        let reach = self.obstacle_speed + TRACK_SLACK;
        self.velocities.clear();
        for disc in &self.seen {
            let matched = self
                .previous
                .iter()
                .map(|p| disc.center - p.center)
                .filter(|d| d.length() <= reach)
                .min_by(|a, b| a.length().total_cmp(&b.length()));
            self.velocities
                .push(matched.map_or(Vec2::ZERO, |v| v.clamp_length_max(self.obstacle_speed)));
        }
        self.previous.clone_from(&self.seen);
    }
}

impl Controller for Shield {
    fn name(&self) -> &str {
        &self.name
    }

    fn reset(&mut self, world: &World, seed: u64) {
        self.inner.reset(world, seed);
        self.orca.reset(world, seed);
        self.sensor = Some(RangeSensor::with_rays(
            &world.boundary,
            self.rays,
            self.max_range,
        ));
        self.previous.clear();
        self.seen.clear();
    }

    fn act(&mut self, percept: &Percept<'_>, _privileged: Option<&Privileged<'_>>) -> Action {
        let chosen = self.inner.act(percept, None);
        self.see(percept.ranges, percept.position);
        self.track();
        if self.seen.is_empty() {
            return chosen;
        }
        let preferred = Vec2::from_angle(chosen.heading) * chosen.speed * self.step_length;
        self.orca
            .avoid(percept.position, preferred, &self.seen, &self.velocities)
    }

    fn stats(&self) -> ControllerStats {
        self.inner.stats()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::episode::StraightWalk;

    #[test]
    fn a_head_on_obstacle_in_a_corridor_is_let_pass() {
        let spec = NavSpec::default();
        let agent = Vec2::new(3.0, 1.0);
        // A 10 m x 2 m corridor; a disc comes West at the obstacles' speed, straight at the agent.
        let corridor = World {
            seed: 1,
            boundary: vec![
                Vec2::new(0.0, 0.0),
                Vec2::new(10.0, 0.0),
                Vec2::new(10.0, 2.0),
                Vec2::new(0.0, 2.0),
            ],
            obstacles: vec![],
            start: agent,
            goal: Vec2::new(9.0, 1.0),
        };
        let speed = spec.world.obstacle_speed_ratio * spec.agent.step_length;
        let disc = |t: f32| Disc {
            center: Vec2::new(4.2 - speed * t, 1.0),
            radius: 0.3,
        };
        let sensor = RangeSensor::new(&corridor, &spec);
        let mut shield = Shield::new(Box::new(StraightWalk::east()), &spec).unwrap();
        assert_eq!(shield.name(), "straight+shield");
        shield.reset(&corridor, 1);
        let mut action = None;
        for t in 0..2 {
            let ranges = sensor.scan_vec(agent, &[disc(t as f32)]);
            let percept = Percept {
                step: t,
                ranges: &ranges,
                position: agent,
                goal: corridor.goal,
                guidance: Vec2::X,
                static_distance: 6.0,
            };
            action = Some(shield.act(&percept, None));
        }
        let action = action.unwrap();
        let velocity = Vec2::from_angle(action.heading) * action.speed * spec.agent.step_length;
        let gap = |v: Vec2, k: f32| {
            (agent + v * k).distance(disc(1.0 + k).center) - 0.3 - spec.agent.radius
        };
        // Straight on, the agent would touch the disc within three steps; shielded it does not.
        assert!(gap(Vec2::X * spec.agent.step_length, 3.0) < 0.0);
        for k in 1..=3 {
            assert!(gap(velocity, k as f32) > 0.0, "step {k}: {action:?}");
        }
    }

    /// A 12 m x 1.6 m corridor along x whose one disc (radius 0.3) walks straight West (no
    /// turns) down its middle, head-on at an agent walking East from (1, 0.8) to (11, 0.8):
    /// the world seed is the first whose disc's seeded heading is within 2 degrees of West.
    fn head_on_corridor(spec: &NavSpec) -> World {
        let corridor = |seed: u64| World {
            seed,
            boundary: vec![
                Vec2::new(0.0, 0.0),
                Vec2::new(12.0, 0.0),
                Vec2::new(12.0, 1.6),
                Vec2::new(0.0, 1.6),
            ],
            obstacles: vec![Disc {
                center: Vec2::new(9.0, 0.8),
                radius: 0.3,
            }],
            start: Vec2::new(1.0, 0.8),
            goal: Vec2::new(11.0, 0.8),
        };
        let west = (0..10_000)
            .find(|&seed| {
                let v = crate::obstacles::ObstacleSim::new(&corridor(seed), spec).velocities()[0];
                v.normalize().dot(-Vec2::X) > 2f32.to_radians().cos()
            })
            .expect("a seed heading West");
        corridor(west)
    }

    #[test]
    fn a_full_episode_of_complex_with_the_shield_gets_out_of_a_head_on_obstacles_way() {
        use std::sync::Arc;

        use crate::agents::registry;
        use crate::episode::{EpisodeOptions, run_episode};
        use crate::experiment::ExperimentSpec;

        let mut experiment = ExperimentSpec::default();
        experiment.world.obstacle_turn_sigma = 0.0;
        let spec = experiment.nav();
        let world = head_on_corridor(&spec);
        let options = EpisodeOptions {
            record_trajectory: true,
            record_obstacles: true,
            ..EpisodeOptions::default()
        };
        // The straight walk (and the complex agent alone: no capability applies in this
        // library, so it walks the guidance, the same straight line) meets the disc.
        let straight = run_episode(&spec, &world, &mut StraightWalk::east(), &options).unwrap();
        assert!(
            straight.collisions > 0,
            "the straight walk must meet the disc"
        );
        let library = Arc::new(crate::agents::complex::open_space_library(&experiment));
        let mut alone = registry::build("complex", &experiment, Some(&library)).unwrap();
        let unshielded = run_episode(&spec, &world, alone.as_mut(), &options).unwrap();
        assert!(
            unshielded.collisions > 0,
            "unshielded, the agent walks into the disc"
        );
        let mut agent = registry::build("complex+shield", &experiment, Some(&library)).unwrap();
        assert_eq!(agent.name(), "complex+shield");
        let record = run_episode(&spec, &world, agent.as_mut(), &options).unwrap();
        assert!(record.success, "{record:?}");
        assert_eq!(record.collisions, 0, "{record:?}");
        assert!(record.min_clearance > 0.0);
        // It met the disc (the disc ends West of where the agent passed it) and stepped aside.
        let path = record.trajectory.unwrap();
        let disc = &record.obstacle_traces.unwrap()[0];
        let passed = path.iter().zip(disc).any(|(a, d)| a.x > d.x);
        assert!(passed, "the agent and the disc crossed");
        let aside = path.iter().map(|p| (p.y - 0.8).abs()).fold(0.0, f32::max);
        assert!(aside > 0.15, "largest sidestep {aside}");
        assert!(record.path_error.unwrap() < 0.25, "{:?}", record.path_error);
    }
}
