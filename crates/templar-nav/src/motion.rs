//! Motion perception from successive scans: which rays see a moving obstacle, how fast it
//! closes in, and from which direction, in a form the symmetry group can permute.
//!
//! A ring of range readings alone cannot tell "an obstacle approaching from the East" from "a
//! wall to the East". Two things can: the **walls-only scan** (the same rays cast against the
//! static map, which a navigation stack has as its global map, like the guidance), and the
//! **range rate** between successive scans. A ray that reads shorter than the walls-only ray
//! sees an obstacle; its range rate, with the agent's own displacement taken out
//! (a static point at range `r` along ray direction `u` reads `r - d.u` after the agent moved
//! by `d`), is the obstacle's own closing speed along the ray.
//!
//! [`estimate`] returns the per-ray closing speeds and the ray of the nearest approaching
//! obstacle; [`canonical_class`] maps that ray through a symmetry element (the `g` of context
//! identification) to one of 8 canonical directions (octants, 0 = East, counter-clockwise), so
//! that a capability's fine state can include "approaching from canonical direction k".
//!
//! # Motion in the fine state
//!
//! A [`MotionTracker`] keeps the previous scan and position of one agent (a training rollout or
//! an online agent: the same code, so training and execution see the same state) and reports the
//! **motion class** of the nearest *danger*: an obstacle approaching within [`DANGER_RANGE`], or
//! any obstacle (approaching or not: own moves into slow or receding discs collide too) within
//! [`NEAR_RANGE`]. Class 0 is no danger; else `1 + 2 k + near` for the canonical octant `k`
//! ([`SECTORS`]) of the danger ray and `near` = whether it reads within [`NEAR_RANGE`] (contact
//! within about two steps).
//!
//! A capability's fine state ([`fine_state`]) is its landmark's fine unit when there is no
//! danger, and one of [`DANGER_STATES`] states after the units otherwise: `units + class - 1`.
//! The danger states are shared by all fine units of the landmark, so that what a capability
//! learns about getting out of an obstacle's way in one place holds in every place of its
//! context: the per-unit alternative (`class * units + unit`) split the same experience over
//! hundreds of units and did not learn to dodge within the budget (issue 11 note).

use glam::Vec2;
use templar::context::{ContextError, ContextSet, Identification};
use templar::symmetry::SymmetryGroup;

/// Canonical sectors a danger is placed in (octants, 0 centred on East, counter-clockwise).
pub const SECTORS: usize = 8;
/// Motion classes: none, or one per (sector, near or not).
pub const MOTION_CLASSES: usize = 1 + 2 * SECTORS;
/// Fine states a capability adds to its landmark's units for the danger classes.
pub const DANGER_STATES: usize = MOTION_CLASSES - 1;
/// Largest reading (metres, from the agent's centre) at which an approaching obstacle is a
/// danger: about four steps of the fastest closing (agent and obstacle head-on).
pub const DANGER_RANGE: f32 = 1.0;
/// Largest reading at which any obstacle is a danger, and a danger counts as near: the gap to a
/// disc read there is at most 0.35 m, closed within about two steps head-on.
pub const NEAR_RANGE: f32 = 0.5;

/// The tunables of [`estimate`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotionParams {
    /// Least gap (metres) between the walls-only range and the reading for a ray to see an
    /// obstacle (the agent's noisy motion makes both scans agree only to a few millimetres).
    pub obstacle_gap: f32,
    /// Least closing speed (metres per step) for an obstacle to count as approaching.
    pub approach_speed: f32,
}

impl Default for MotionParams {
    fn default() -> Self {
        Self {
            obstacle_gap: 0.02,
            approach_speed: 0.02,
        }
    }
}

/// What [`estimate`] saw.
#[derive(Debug, Clone, PartialEq)]
pub struct MotionEstimate {
    /// Per ray: the obstacle's closing speed along the ray (metres per step, positive =
    /// approaching), 0 where the ray sees no obstacle now or did not one step ago.
    pub closing: Vec<f32>,
    /// The ray of the nearest obstacle closing faster than `approach_speed`, if any.
    pub approaching: Option<usize>,
    /// The ray of the nearest obstacle seen now, approaching or not, if any.
    pub nearest: Option<usize>,
}

/// Motion from the `previous` and `current` scans (normalised by `max_range`, ray `i` at angle
/// `2 pi i / n`), the `walls_only` scan at the current position, and the agent's
/// `displacement` over the step (see the module doc). Slices of unequal lengths give no
/// obstacle on the rays they do not share.
pub fn estimate(
    previous: &[f32],
    current: &[f32],
    walls_only: &[f32],
    displacement: Vec2,
    max_range: f32,
    params: &MotionParams,
) -> MotionEstimate {
    let n = current.len();
    let nearest = nearest_obstacle(current, walls_only, max_range, params);
    let mut raw = vec![None; n];
    for i in 0..n {
        let (Some(&before), Some(&wall)) = (previous.get(i), walls_only.get(i)) else {
            continue;
        };
        let now = current[i] * max_range;
        let sees_obstacle = (wall - current[i]) * max_range >= params.obstacle_gap;
        // A ray at its maximum range one step ago saw nothing that can be tracked.
        if !sees_obstacle || before >= 1.0 {
            continue;
        }
        let direction = Vec2::from_angle(std::f32::consts::TAU * i as f32 / n as f32);
        let expected = before * max_range - displacement.dot(direction);
        raw[i] = Some(expected - now);
    }
    // A ray grazing a disc's edge hits a different point of it after a move, which reads as a
    // fast approach; the least closing speed among a ray and its neighbours on the same
    // obstacle is the central ray's, the one the static-point model holds for.
    let mut closing = vec![0.0; n];
    let mut best: Option<(usize, f32)> = None;
    for i in 0..n {
        let Some(own) = raw[i] else {
            continue;
        };
        let speed = [raw[(i + n - 1) % n], raw[(i + 1) % n]]
            .into_iter()
            .flatten()
            .fold(own, f32::min);
        closing[i] = speed;
        let now = current[i] * max_range;
        // The nearest approaching obstacle is the most imminent one; on a disc the oblique rays
        // close faster than the central one (the chord shortens), so speed would pick an edge.
        if speed >= params.approach_speed && best.is_none_or(|(_, r)| now < r) {
            best = Some((i, now));
        }
    }
    MotionEstimate {
        closing,
        approaching: best.map(|(i, _)| i),
        nearest,
    }
}

/// The ray of the nearest reading of `current` that is shorter than the `walls_only` scan by at
/// least `obstacle_gap` (an obstacle), if any: needs no history.
pub fn nearest_obstacle(
    current: &[f32],
    walls_only: &[f32],
    max_range: f32,
    params: &MotionParams,
) -> Option<usize> {
    current
        .iter()
        .zip(walls_only)
        .enumerate()
        .filter(|(_, (now, wall))| (**wall - **now) * max_range >= params.obstacle_gap)
        .min_by(|a, b| a.1.0.total_cmp(b.1.0))
        .map(|(i, _)| i)
}

/// The canonical octant (0 = East, counter-clockwise, of 8) of ray `ray` of `rays` after the
/// group element `g` (`None` if `g` or `ray` is out of range).
pub fn canonical_class(group: &SymmetryGroup, g: usize, ray: usize) -> Option<usize> {
    canonical_sector(group, g, ray, 8)
}

/// The canonical sector (0 centred on East, counter-clockwise, of `sectors`) of ray `ray` after
/// the group element `g` (`None` if `g` or `ray` is out of range, or `sectors` is 0).
pub fn canonical_sector(
    group: &SymmetryGroup,
    g: usize,
    ray: usize,
    sectors: usize,
) -> Option<usize> {
    let element = group.element(g)?;
    let rays = element.observation.len();
    let image = element.observation.map(ray)?;
    (sectors > 0).then(|| ((image * sectors + rays / 2) / rays) % sectors)
}

/// The fine state of observation `o` identified as `id`, with motion class `class`, in a policy
/// of `states` states: the nearest fine unit of `id`'s landmark (of `units`) without danger,
/// `units + class - 1` with one; the unit when the policy has no danger states (a library
/// learned without motion, or with the per-unit quadrant classes of before, which then act as
/// without motion).
pub fn fine_state(
    contexts: &ContextSet,
    id: &Identification,
    o: &[f32],
    class: usize,
    states: usize,
) -> Result<usize, ContextError> {
    let unit = contexts.fine_state(id, o)?;
    let units = contexts
        .landmarks()
        .get(id.landmark)
        .map_or(1, |l| l.fine.len().max(1));
    let danger = (1..MOTION_CLASSES).contains(&class) && states == units + DANGER_STATES;
    Ok(if danger { units + class - 1 } else { unit })
}

/// One agent's scan history, for its motion class (see the module docs).
#[derive(Debug, Clone, Default)]
pub struct MotionTracker {
    params: MotionParams,
    previous: Vec<f32>,
    previous_position: Option<Vec2>,
    danger: Option<usize>,
    danger_range: f32,
}

impl MotionTracker {
    /// A tracker with no history.
    pub fn new(params: MotionParams) -> Self {
        Self {
            params,
            ..Self::default()
        }
    }

    /// Forgets the history (a new episode or rollout).
    pub fn reset(&mut self) {
        self.previous.clear();
        self.previous_position = None;
        self.danger = None;
        self.danger_range = f32::INFINITY;
    }

    /// Takes the scan `ranges` (normalised by `max_range`) made at `position`, with `walls_only`
    /// the walls-only scan there, and returns the danger ray (see the module docs): the nearer
    /// of the nearest obstacle approaching within [`DANGER_RANGE`] (none on the first scan) and
    /// the nearest obstacle within [`NEAR_RANGE`].
    pub fn observe(
        &mut self,
        ranges: &[f32],
        walls_only: &[f32],
        position: Vec2,
        max_range: f32,
    ) -> Option<usize> {
        let reading = |ray: usize| ranges[ray] * max_range;
        let approaching = self.previous_position.and_then(|before| {
            estimate(
                &self.previous,
                ranges,
                walls_only,
                position - before,
                max_range,
                &self.params,
            )
            .approaching
            .filter(|&ray| reading(ray) <= DANGER_RANGE)
        });
        let near = nearest_obstacle(ranges, walls_only, max_range, &self.params)
            .filter(|&ray| reading(ray) <= NEAR_RANGE);
        self.danger = match (approaching, near) {
            (Some(a), Some(n)) => Some(if reading(n) < reading(a) { n } else { a }),
            (a, n) => a.or(n),
        };
        self.danger_range = self.danger.map_or(f32::INFINITY, reading);
        self.previous.clear();
        self.previous.extend_from_slice(ranges);
        self.previous_position = Some(position);
        self.danger
    }

    /// The ray [`MotionTracker::observe`] last reported.
    pub fn danger(&self) -> Option<usize> {
        self.danger
    }

    /// Whether the last danger reads within [`NEAR_RANGE`] (contact within about two steps).
    pub fn near_danger(&self) -> bool {
        self.danger.is_some() && self.danger_range <= NEAR_RANGE
    }

    /// The motion class of the last scan read through group element `g`: 0, or
    /// `1 + 2 k + near` for the canonical octant `k` of the danger ray (see the module docs).
    pub fn class(&self, group: &SymmetryGroup, g: usize) -> usize {
        let near = usize::from(self.danger_range <= NEAR_RANGE);
        self.danger
            .and_then(|ray| canonical_sector(group, g, ray, SECTORS))
            .map_or(0, |k| 1 + 2 * k + near)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ring::square_ring;
    use crate::sensors::RangeSensor;
    use crate::spec::NavSpec;
    use crate::world::{Disc, World};

    #[test]
    fn an_approaching_disc_is_told_from_a_wall_and_from_a_receding_one() {
        let spec = NavSpec::default();
        let max_range = spec.sensors.max_range;
        let agent = Vec2::new(5.0, 5.0);
        let world = World::test_room(3, vec![], agent, agent);
        let sensor = RangeSensor::new(&world, &spec);
        let walls = sensor.scan_vec(agent, &[]);
        let disc = |x: f32| Disc {
            center: Vec2::new(x, 5.0),
            radius: 0.3,
        };
        // A disc 1.5 m East closing by 0.09 m while the agent waits; the walls are 5 m away.
        let before = sensor.scan_vec(agent, &[disc(6.5)]);
        let after = sensor.scan_vec(agent, &[disc(6.41)]);
        let params = MotionParams::default();
        let seen = estimate(&before, &after, &walls, Vec2::ZERO, max_range, &params);
        assert_eq!(seen.approaching, Some(0));
        assert!((seen.closing[0] - 0.09).abs() < 1e-3, "{}", seen.closing[0]);
        // Going away: nothing approaches. Walls alone: nothing is an obstacle.
        let away = estimate(&after, &before, &walls, Vec2::ZERO, max_range, &params);
        assert_eq!(away.approaching, None);
        let static_scan = estimate(&walls, &walls, &walls, Vec2::ZERO, max_range, &params);
        assert!(static_scan.closing.iter().all(|&c| c == 0.0));
        // The agent driving 0.15 m at a disc that stands still: its own motion is taken out.
        let moved = agent + Vec2::new(0.15, 0.0);
        let walls_moved = sensor.scan_vec(moved, &[]);
        let driving = estimate(
            &sensor.scan_vec(agent, &[disc(6.5)]),
            &sensor.scan_vec(moved, &[disc(6.5)]),
            &walls_moved,
            Vec2::new(0.15, 0.0),
            max_range,
            &params,
        );
        assert_eq!(driving.approaching, None, "{:?}", driving.closing[0]);
    }

    #[test]
    fn the_motion_class_is_the_canonical_octant_and_nearness_of_the_danger() {
        let spec = NavSpec::default();
        let max_range = spec.sensors.max_range;
        let agent = Vec2::new(5.0, 5.0);
        let world = World::test_room(3, vec![], agent, agent);
        let sensor = RangeSensor::new(&world, &spec);
        let walls = sensor.scan_vec(agent, &[]);
        let scan = |x: f32| {
            sensor.scan_vec(
                agent,
                &[Disc {
                    center: Vec2::new(x, 5.0),
                    radius: 0.3,
                }],
            )
        };
        let group = square_ring(32).unwrap();
        let rot90 = group.find("rot90").unwrap();
        let mut tracker = MotionTracker::default();
        // No history and 0.7 m away: no danger. Then closing to 0.61 m: approaching East,
        // not near (class 1 + 2 x 0 + 0); North (octant 2: class 5) after a quarter turn.
        assert_eq!(tracker.observe(&scan(6.0), &walls, agent, max_range), None);
        assert_eq!(tracker.class(&group, 0), 0);
        assert_eq!(
            tracker.observe(&scan(5.91), &walls, agent, max_range),
            Some(0)
        );
        assert_eq!(tracker.class(&group, 0), 1);
        assert_eq!(tracker.class(&group, rot90), 5);
        assert!(!tracker.near_danger());
        // Within the near range: near (class 2), even on a first scan and standing still.
        tracker.reset();
        assert_eq!(
            tracker.observe(&scan(5.75), &walls, agent, max_range),
            Some(0)
        );
        assert_eq!(tracker.class(&group, 0), 2);
        assert!(tracker.near_danger());
        assert_eq!(
            tracker.observe(&scan(5.75), &walls, agent, max_range),
            Some(0)
        );
        assert_eq!(tracker.class(&group, rot90), 6);
        // The same approach beyond the danger range sets no class.
        tracker.reset();
        tracker.observe(&scan(6.5), &walls, agent, max_range);
        assert_eq!(tracker.observe(&scan(6.41), &walls, agent, max_range), None);
        assert_eq!(tracker.class(&group, 0), 0);
    }

    #[test]
    fn a_danger_class_is_a_state_after_the_units_only_in_a_policy_with_danger_states() {
        let spec = NavSpec::default();
        let agent = Vec2::new(5.0, 5.0);
        let world = World::test_room(3, vec![], agent, agent);
        let o = RangeSensor::new(&world, &spec).scan_vec(agent, &[]);
        let units: Vec<Vec<f32>> = vec![o.clone(), o.iter().map(|r| r * 0.5).collect()];
        let contexts = ContextSet::build(
            vec![templar::context::RawLandmark {
                prototype: o.clone(),
                fine: units,
                units: vec![0, 1],
                samples: 2,
            }],
            square_ring(32).unwrap(),
            0.0,
        )
        .unwrap();
        let id = contexts.identify(&o).unwrap();
        let unit = contexts.fine_state(&id, &o).unwrap();
        let with_danger = 2 + DANGER_STATES;
        assert_eq!(
            fine_state(&contexts, &id, &o, 0, with_danger).unwrap(),
            unit
        );
        assert_eq!(fine_state(&contexts, &id, &o, 1, with_danger).unwrap(), 2);
        assert_eq!(
            fine_state(&contexts, &id, &o, MOTION_CLASSES - 1, with_danger).unwrap(),
            with_danger - 1
        );
        // Without danger states (or another layout), or a class out of range: the unit.
        assert_eq!(fine_state(&contexts, &id, &o, 3, 2).unwrap(), unit);
        assert_eq!(fine_state(&contexts, &id, &o, 3, 10).unwrap(), unit);
        assert_eq!(
            fine_state(&contexts, &id, &o, MOTION_CLASSES, with_danger).unwrap(),
            unit
        );
    }

    #[test]
    fn the_canonical_class_turns_with_the_symmetry() {
        let group = square_ring(32).unwrap();
        let identity = group.find("identity").unwrap();
        let rot90 = group.find("rot90").unwrap();
        // Ray 0 (East) is octant 0; a quarter turn makes it North (octant 2); ray 4 is North-East.
        assert_eq!(canonical_class(&group, identity, 0), Some(0));
        assert_eq!(canonical_class(&group, rot90, 0), Some(2));
        assert_eq!(canonical_class(&group, identity, 4), Some(1));
        assert_eq!(canonical_class(&group, identity, 31), Some(0));
        assert_eq!(canonical_class(&group, 99, 0), None);
    }
}
