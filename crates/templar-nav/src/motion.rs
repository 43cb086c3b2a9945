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
//! [`NEAR_RANGE`]. Class 0 is no danger; else `1 + (RANGES k + range) DRIFTS + drift` for the
//! canonical octant `k` ([`SECTORS`]) of the danger ray, its `range` bin (0 beyond
//! [`NEAR_RANGE`], 1 near: contact within about two steps, 2 within [`CONTACT_RANGE`]: contact
//! within a step), and the danger's [`Drift`]: whether it moves counter-clockwise or clockwise
//! around the agent, or neither (head-on, receding, or seen for the first time). An obstacle
//! approaching from the East and moving North calls for the opposite dodge of one moving South:
//! the octant alone averages both. The drift is the obstacle's own lateral speed (world frame:
//! the agent's displacement is taken out, so a static disc passed by does not drift), estimated
//! from the disc's centre in the previous and current scan ([`lateral_speed`]); a reflection of
//! the symmetry group swaps its two directions.
//!
//! A capability's fine state ([`fine_state`]) is its landmark's fine unit when there is no
//! danger, and one of its danger states after the units otherwise. A [`DangerLayout`] says how
//! finely the danger states resolve the class (range bins, drift or not); the number of danger
//! states of a policy tells its layout, so libraries of session 4 ([`DangerLayout::OCTANT`]:
//! octant x near, 16 states) keep their meaning.
//! The danger states are shared by all fine units of the landmark, so that what a capability
//! learns about getting out of an obstacle's way in one place holds in every place of its
//! context: the per-unit alternative (`class * units + unit`) split the same experience over
//! hundreds of units and did not learn to dodge within the budget (issue 11 note).

use std::cell::RefCell;

use glam::Vec2;
use templar::context::{ContextError, ContextSet, Identification};
use templar::symmetry::SymmetryGroup;

/// Canonical sectors a danger is placed in (octants, 0 centred on East, counter-clockwise).
pub const SECTORS: usize = 8;
/// Range bins of a danger: beyond [`NEAR_RANGE`], near, within [`CONTACT_RANGE`].
pub const RANGES: usize = 3;
/// Lateral drift classes of a danger ([`Drift`]).
pub const DRIFTS: usize = 3;
/// Motion classes: none, or one per (sector, range bin, drift).
pub const MOTION_CLASSES: usize = 1 + SECTORS * RANGES * DRIFTS;

/// Which parts of the motion class a policy's danger states resolve: `ranges` range bins (2:
/// near or not, 3: and within [`CONTACT_RANGE`]) and `drifts` (1: none, 3: [`Drift`]), for
/// each of the [`SECTORS`] octants.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DangerLayout {
    /// Range bins (2 or 3).
    pub ranges: usize,
    /// Drift classes (1 or 3).
    pub drifts: usize,
}

impl DangerLayout {
    /// Octant x near (session 4: 16 states).
    pub const OCTANT: Self = Self {
        ranges: 2,
        drifts: 1,
    };
    /// Octant x near x drift (48 states).
    pub const DRIFT: Self = Self {
        ranges: 2,
        drifts: DRIFTS,
    };
    /// Octant x range bin (24 states).
    pub const CONTACT: Self = Self {
        ranges: RANGES,
        drifts: 1,
    };
    /// Octant x range bin x drift (72 states).
    pub const FULL: Self = Self {
        ranges: RANGES,
        drifts: DRIFTS,
    };
    /// Every layout; their state counts differ, so a count names one.
    pub const ALL: [Self; 4] = [Self::OCTANT, Self::DRIFT, Self::CONTACT, Self::FULL];

    /// The danger states it adds to a landmark's units.
    pub const fn states(self) -> usize {
        SECTORS * self.ranges * self.drifts
    }

    /// The layout of `states` danger states, if any.
    pub fn of_states(states: usize) -> Option<Self> {
        Self::ALL.into_iter().find(|l| l.states() == states)
    }

    /// The layout named `octant`, `drift`, `contact` or `full`.
    pub fn named(name: &str) -> Option<Self> {
        let names = ["octant", "drift", "contact", "full"];
        names.iter().position(|&n| n == name).map(|i| Self::ALL[i])
    }

    /// The danger state (from 0) of motion class `class` (`None` for 0, no danger, or out of
    /// range): the contact bin folds into near, the drift into none, where not resolved.
    pub fn state(self, class: usize) -> Option<usize> {
        let c = class.checked_sub(1).filter(|&c| c < MOTION_CLASSES - 1)?;
        let drift = if self.drifts > 1 { c % DRIFTS } else { 0 };
        let range = ((c / DRIFTS) % RANGES).min(self.ranges.max(1) - 1);
        let sector = c / (DRIFTS * RANGES);
        Some((sector * self.ranges + range) * self.drifts + drift)
    }
}

/// The layout new libraries are trained with: octant x range bin. Measured on validation
/// worlds (BENCHMARKS.md, issue 11 session 5), the contact bin lifts the complex agent's
/// collision-free rate on three training seeds; the drift did not help either agent at this
/// training budget and stays a measurable layout.
pub const DEFAULT_LAYOUT: DangerLayout = DangerLayout::CONTACT;
/// Fine states a capability adds to its landmark's units for the danger classes.
pub const DANGER_STATES: usize = DEFAULT_LAYOUT.states();

/// How a danger moves across the agent's view between two scans.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Drift {
    /// Less lateral speed than [`MotionParams::drift_speed`], or not tracked.
    #[default]
    None = 0,
    /// Counter-clockwise around the agent (to the left, seen from the agent).
    CounterClockwise = 1,
    /// Clockwise around the agent.
    Clockwise = 2,
}

impl Drift {
    /// The drift of a lateral speed (positive = counter-clockwise) beyond `threshold`.
    pub fn of(lateral: f32, threshold: f32) -> Self {
        if lateral > threshold {
            Self::CounterClockwise
        } else if lateral < -threshold {
            Self::Clockwise
        } else {
            Self::None
        }
    }

    /// The drift seen in a mirror (a reflection reverses the sense of rotation).
    pub fn mirrored(self) -> Self {
        match self {
            Self::None => Self::None,
            Self::CounterClockwise => Self::Clockwise,
            Self::Clockwise => Self::CounterClockwise,
        }
    }
}
/// Largest reading (metres, from the agent's centre) at which an approaching obstacle is a
/// danger: about four steps of the fastest closing (agent and obstacle head-on).
pub const DANGER_RANGE: f32 = 1.0;
/// Largest reading at which any obstacle is a danger, and a danger counts as near: the gap to a
/// disc read there is at most 0.35 m, closed within about two steps head-on.
pub const NEAR_RANGE: f32 = 0.5;
/// Largest reading at which a danger is in the contact bin: a gap of at most 0.15 m, one step.
pub const CONTACT_RANGE: f32 = 0.3;

/// The tunables of [`estimate`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotionParams {
    /// Least gap (metres) between the walls-only range and the reading for a ray to see an
    /// obstacle (the agent's noisy motion makes both scans agree only to a few millimetres).
    pub obstacle_gap: f32,
    /// Least closing speed (metres per step) for an obstacle to count as approaching.
    pub approach_speed: f32,
    /// Least lateral speed (metres per step) of a danger's centre for it to drift (obstacles
    /// walk at up to 0.6 x the agent's 0.15 m per step).
    pub drift_speed: f32,
}

impl Default for MotionParams {
    fn default() -> Self {
        Self {
            obstacle_gap: 0.02,
            approach_speed: 0.02,
            drift_speed: 0.03,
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
    let mut scratch = Scratch::default();
    let approaching = scratch.approaching(
        previous,
        current,
        walls_only,
        displacement,
        max_range,
        params,
    );
    MotionEstimate {
        closing: scratch.closing,
        approaching,
        nearest: nearest_obstacle(current, walls_only, max_range, params),
    }
}

thread_local! {
    /// The ray directions of the ring last estimated on this thread: ray `i` of `n` at angle
    /// `2 pi i / n`, each computed once by the same `from_angle` call (the same bits) rather
    /// than on every scan.
    static RING: RefCell<Vec<Vec2>> = const { RefCell::new(Vec::new()) };
}

/// The buffers of [`estimate`], kept by a [`MotionTracker`] so that its scans allocate nothing.
#[derive(Debug, Clone, Default)]
struct Scratch {
    /// Per ray: its closing speed before the neighbours' minimum, if it tracks an obstacle.
    raw: Vec<Option<f32>>,
    /// [`MotionEstimate::closing`].
    closing: Vec<f32>,
}

impl Scratch {
    /// [`estimate`]'s closing speeds (into `self.closing`) and its approaching ray.
    fn approaching(
        &mut self,
        previous: &[f32],
        current: &[f32],
        walls_only: &[f32],
        displacement: Vec2,
        max_range: f32,
        params: &MotionParams,
    ) -> Option<usize> {
        let n = current.len();
        let raw = &mut self.raw;
        raw.clear();
        raw.resize(n, None);
        RING.with_borrow_mut(|ring| {
            if ring.len() != n {
                *ring = (0..n)
                    .map(|i| Vec2::from_angle(std::f32::consts::TAU * i as f32 / n as f32))
                    .collect();
            }
            let rays = previous
                .iter()
                .zip(current)
                .zip(walls_only)
                .zip(ring.iter());
            for (i, (((&before, &reading), &wall), &direction)) in rays.enumerate() {
                let now = reading * max_range;
                let sees_obstacle = (wall - reading) * max_range >= params.obstacle_gap;
                // A ray at its maximum range one step ago saw nothing that can be tracked.
                if !sees_obstacle || before >= 1.0 {
                    continue;
                }
                let expected = before * max_range - displacement.dot(direction);
                raw[i] = Some(expected - now);
            }
        });
        // A ray grazing a disc's edge hits a different point of it after a move, which reads as
        // a fast approach; the least closing speed among a ray and its neighbours on the same
        // obstacle is the central ray's, the one the static-point model holds for.
        let closing = &mut self.closing;
        closing.clear();
        closing.resize(n, 0.0);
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
            // The nearest approaching obstacle is the most imminent one; on a disc the oblique
            // rays close faster than the central one (the chord shortens), so speed would pick
            // an edge.
            if speed >= params.approach_speed && best.is_none_or(|(_, r)| now < r) {
                best = Some((i, now));
            }
        }
        best.map(|(i, _)| i)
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

/// Whether group element `g` reverses the sense of rotation of the ray ring (a reflection):
/// the image of the ray after ray 0 is the ray before the image of ray 0.
pub fn reflects(group: &SymmetryGroup, g: usize) -> bool {
    let Some(element) = group.element(g) else {
        return false;
    };
    let rays = element.observation.len();
    match (element.observation.map(0), element.observation.map(1)) {
        (Some(a), Some(b)) if rays > 2 => (a + rays - b) % rays == 1,
        _ => false,
    }
}

/// Whether ray `i` of `scan` reads an obstacle (shorter than `walls` by `gap` metres).
fn is_obstacle(scan: &[f32], walls: &[f32], i: usize, max_range: f32, gap: f32) -> bool {
    matches!((scan.get(i), walls.get(i)), (Some(r), Some(w)) if (w - r) * max_range >= gap)
}

/// The centre of the disc that ray `ray` of `scan` (taken at `position`, `walls` its walls-only
/// scan) reads, if it reads an obstacle: the ray of least reading reached from `ray` along the
/// obstacle, refined to the parabola through it and its neighbours (bearing and curvature;
/// a disc of radius `R` at centre distance `D` reads `r(phi) ~ D - R + D r / (2 R) phi^2`, so
/// `R = r^2 / (r'' - r)`), or its nearest point when a neighbour misses the obstacle.
pub fn disc_centre(
    scan: &[f32],
    walls: &[f32],
    position: Vec2,
    ray: usize,
    max_range: f32,
    params: &MotionParams,
) -> Option<Vec2> {
    let n = scan.len();
    let obstacle = |i: usize| is_obstacle(scan, walls, i, max_range, params.obstacle_gap);
    if n < 3 || !obstacle(ray) {
        return None;
    }
    let (before, after) = (|i: usize| (i + n - 1) % n, |i: usize| (i + 1) % n);
    let mut i = ray;
    for _ in 0..n {
        let next = [before(i), after(i)]
            .into_iter()
            .filter(|&j| obstacle(j) && scan[j] < scan[i])
            .min_by(|&a, &b| scan[a].total_cmp(&scan[b]));
        match next {
            Some(j) => i = j,
            None => break,
        }
    }
    let step = std::f32::consts::TAU / n as f32;
    let r0 = scan[i] * max_range;
    let (mut offset, mut radius) = (0.0, 0.0);
    if obstacle(before(i)) && obstacle(after(i)) {
        let (rm, rp) = (scan[before(i)] * max_range, scan[after(i)] * max_range);
        let curvature = rm - 2.0 * r0 + rp;
        if curvature > 1e-6 {
            offset = (0.5 * (rm - rp) / curvature).clamp(-0.5, 0.5);
            let second = curvature / (step * step);
            if second > r0 {
                radius = (r0 * r0 / (second - r0)).min(max_range);
            }
        }
    }
    let direction = Vec2::from_angle(step * (i as f32 + offset));
    Some(position + direction * (r0 + radius))
}

/// The lateral speed (metres per step, positive = counter-clockwise around the agent) of the
/// obstacle that ray `ray` of the `current` scan (at `position`) reads, from its centre
/// ([`disc_centre`]) now and in the `previous` scan (at `previous_position`, found from the
/// same ray or up to two rays either side), across the current bearing of the centre. `None`
/// if the ray reads no obstacle or the previous scan saw none there.
pub fn lateral_speed(
    previous: (&[f32], &[f32], Vec2),
    current: (&[f32], &[f32], Vec2),
    ray: usize,
    max_range: f32,
    params: &MotionParams,
) -> Option<f32> {
    let (scan, walls, position) = current;
    let now = disc_centre(scan, walls, position, ray, max_range, params)?;
    let (old_scan, old_walls, old_position) = previous;
    let n = old_scan.len();
    if n == 0 {
        return None;
    }
    let seen = [0, 1, n - 1, 2, n - 2]
        .into_iter()
        .map(|d| (ray + d) % n)
        .find(|&i| is_obstacle(old_scan, old_walls, i, max_range, params.obstacle_gap))?;
    let before = disc_centre(old_scan, old_walls, old_position, seen, max_range, params)?;
    let bearing = (now - position).normalize_or_zero();
    Some(bearing.perp_dot(now - before))
}

/// The fine state of observation `o` identified as `id`, with motion class `class`, in a policy
/// of `states` states: the nearest fine unit of `id`'s landmark (of `units`) without danger;
/// with one, `units` + its danger state in the [`DangerLayout`] of `states - units` danger
/// states; the unit when no layout has that many (a library learned without motion, or with
/// another layout, which then acts as without motion).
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
    let danger = states
        .checked_sub(units)
        .and_then(DangerLayout::of_states)
        .and_then(|layout| layout.state(class));
    Ok(danger.map_or(unit, |d| units + d))
}

/// One agent's scan history, for its motion class (see the module docs).
#[derive(Debug, Clone, Default)]
pub struct MotionTracker {
    params: MotionParams,
    previous: Vec<f32>,
    previous_walls: Vec<f32>,
    previous_position: Option<Vec2>,
    danger: Option<usize>,
    danger_range: f32,
    drift: Drift,
    scratch: Scratch,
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
        self.previous_walls.clear();
        self.previous_position = None;
        self.danger = None;
        self.danger_range = f32::INFINITY;
        self.drift = Drift::None;
    }

    /// Takes the scan `ranges` (normalised by `max_range`) made at `position`, with `walls_only`
    /// the walls-only scan there, and returns the danger ray (see the module docs): the nearer
    /// of the nearest obstacle approaching within [`DANGER_RANGE`] (none on the first scan) and
    /// the nearest obstacle within [`NEAR_RANGE`]; its [`Drift`] is tracked from the previous
    /// scan.
    pub fn observe(
        &mut self,
        ranges: &[f32],
        walls_only: &[f32],
        position: Vec2,
        max_range: f32,
    ) -> Option<usize> {
        let reading = |ray: usize| ranges[ray] * max_range;
        let approaching = self.previous_position.and_then(|before| {
            self.scratch
                .approaching(
                    &self.previous,
                    ranges,
                    walls_only,
                    position - before,
                    max_range,
                    &self.params,
                )
                .filter(|&ray| reading(ray) <= DANGER_RANGE)
        });
        let near = nearest_obstacle(ranges, walls_only, max_range, &self.params)
            .filter(|&ray| reading(ray) <= NEAR_RANGE);
        self.danger = match (approaching, near) {
            (Some(a), Some(n)) => Some(if reading(n) < reading(a) { n } else { a }),
            (a, n) => a.or(n),
        };
        self.danger_range = self.danger.map_or(f32::INFINITY, reading);
        let lateral = self
            .danger
            .zip(self.previous_position)
            .and_then(|(ray, before)| {
                lateral_speed(
                    (&self.previous, &self.previous_walls, before),
                    (ranges, walls_only, position),
                    ray,
                    max_range,
                    &self.params,
                )
            });
        self.drift = lateral.map_or(Drift::None, |v| Drift::of(v, self.params.drift_speed));
        self.previous.clear();
        self.previous.extend_from_slice(ranges);
        self.previous_walls.clear();
        self.previous_walls.extend_from_slice(walls_only);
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

    /// The last danger's drift, in the world's frame.
    pub fn drift(&self) -> Drift {
        self.drift
    }

    /// The motion class of the last scan read through group element `g`: 0, or
    /// `1 + (RANGES k + range) DRIFTS + drift` for the canonical octant `k` of the danger ray,
    /// its range bin and its drift, mirrored if `g` reflects (see the module docs).
    pub fn class(&self, group: &SymmetryGroup, g: usize) -> usize {
        let range = if self.danger_range <= CONTACT_RANGE {
            2
        } else {
            usize::from(self.danger_range <= NEAR_RANGE)
        };
        let drift = if reflects(group, g) {
            self.drift.mirrored()
        } else {
            self.drift
        };
        self.danger
            .and_then(|ray| canonical_sector(group, g, ray, SECTORS))
            .map_or(0, |k| 1 + (RANGES * k + range) * DRIFTS + drift as usize)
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

    /// [`estimate`] as it was before the scratch buffers and the cached ring: a direction
    /// computed per ray, per scan.
    fn plain_estimate(
        previous: &[f32],
        current: &[f32],
        walls_only: &[f32],
        displacement: Vec2,
        max_range: f32,
        params: &MotionParams,
    ) -> (Vec<f32>, Option<usize>) {
        let n = current.len();
        let mut raw = vec![None; n];
        for i in 0..n {
            let (Some(&before), Some(&wall)) = (previous.get(i), walls_only.get(i)) else {
                continue;
            };
            let now = current[i] * max_range;
            if (wall - current[i]) * max_range < params.obstacle_gap || before >= 1.0 {
                continue;
            }
            let direction = Vec2::from_angle(std::f32::consts::TAU * i as f32 / n as f32);
            raw[i] = Some(before * max_range - displacement.dot(direction) - now);
        }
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
            if speed >= params.approach_speed && best.is_none_or(|(_, r)| now < r) {
                best = Some((i, now));
            }
        }
        (closing, best.map(|(i, _)| i))
    }

    #[test]
    fn the_estimate_and_the_tracker_match_the_plain_estimate_bit_for_bit() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(12);
        let params = MotionParams::default();
        let max_range = 5.0;
        let mut tracker = MotionTracker::default();
        for case in 0..2000 {
            // Ring sizes change between cases (the cached ring is rebuilt), and some slices
            // are shorter than the current scan.
            let n = [32, 32, 16, 7, 32, 3][case % 6];
            let scan = |rng: &mut rand_chacha::ChaCha8Rng, len: usize| -> Vec<f32> {
                (0..len)
                    .map(|_| {
                        if rng.random_bool(0.2) {
                            1.0
                        } else {
                            rng.random::<f32>()
                        }
                    })
                    .collect()
            };
            let previous = scan(&mut rng, if case % 7 == 0 { n - 1 } else { n });
            let current = scan(&mut rng, n);
            let walls = scan(&mut rng, if case % 11 == 0 { n - 2 } else { n });
            let displacement = Vec2::new(rng.random_range(-0.2..0.2), rng.random_range(-0.2..0.2));
            let seen = estimate(
                &previous,
                &current,
                &walls,
                displacement,
                max_range,
                &params,
            );
            let (closing, approaching) = plain_estimate(
                &previous,
                &current,
                &walls,
                displacement,
                max_range,
                &params,
            );
            assert_eq!(seen.approaching, approaching, "case {case}");
            let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&seen.closing), bits(&closing), "case {case}");
            let tracked = tracker.scratch.approaching(
                &previous,
                &current,
                &walls,
                displacement,
                max_range,
                &params,
            );
            assert_eq!(tracked, approaching, "case {case}");
            assert_eq!(
                bits(&tracker.scratch.closing),
                bits(&closing),
                "case {case}"
            );
        }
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
        // No history and 0.7 m away: no danger. Then closing to 0.61 m head-on: approaching
        // East, not near, no drift (class 1 + (3 x 0 + 0) x 3 + 0); North (octant 2: class 19)
        // after a quarter turn.
        assert_eq!(tracker.observe(&scan(6.0), &walls, agent, max_range), None);
        assert_eq!(tracker.class(&group, 0), 0);
        assert_eq!(
            tracker.observe(&scan(5.91), &walls, agent, max_range),
            Some(0)
        );
        assert_eq!(tracker.class(&group, 0), 1);
        assert_eq!(tracker.class(&group, rot90), 19);
        assert_eq!(tracker.drift(), Drift::None);
        assert!(!tracker.near_danger());
        // Within the near range: near (class 4), even on a first scan and standing still.
        tracker.reset();
        assert_eq!(
            tracker.observe(&scan(5.75), &walls, agent, max_range),
            Some(0)
        );
        assert_eq!(tracker.class(&group, 0), 4);
        assert!(tracker.near_danger());
        assert_eq!(
            tracker.observe(&scan(5.75), &walls, agent, max_range),
            Some(0)
        );
        assert_eq!(tracker.class(&group, rot90), 22);
        // Within the contact range: range bin 2 (class 7).
        tracker.observe(&scan(5.55), &walls, agent, max_range);
        assert_eq!(tracker.class(&group, 0), 7);
        // The same approach beyond the danger range sets no class.
        tracker.reset();
        tracker.observe(&scan(6.5), &walls, agent, max_range);
        assert_eq!(tracker.observe(&scan(6.41), &walls, agent, max_range), None);
        assert_eq!(tracker.class(&group, 0), 0);
    }

    /// The scan of `discs` and the walls-only scan from `agent` in a room (walls 5 m away).
    fn scans_at(agent: Vec2, discs: &[Disc]) -> (Vec<f32>, Vec<f32>) {
        let spec = NavSpec::default();
        let world = World::test_room(3, vec![], Vec2::new(5.0, 5.0), Vec2::new(5.0, 5.0));
        let sensor = RangeSensor::new(&world, &spec);
        (sensor.scan_vec(agent, discs), sensor.scan_vec(agent, &[]))
    }

    /// The tracker after a disc of radius 0.3 m crossed 0.7 m East of a waiting agent from
    /// `y0` to `y1` (one step, m).
    fn crossing(y0: f32, y1: f32) -> MotionTracker {
        let max_range = NavSpec::default().sensors.max_range;
        let agent = Vec2::new(5.0, 5.0);
        let mut tracker = MotionTracker::default();
        for y in [y0, y1] {
            let disc = Disc {
                center: Vec2::new(5.7, y),
                radius: 0.3,
            };
            let (scan, walls) = scans_at(agent, &[disc]);
            tracker.observe(&scan, &walls, agent, max_range);
        }
        tracker
    }

    #[test]
    fn a_disc_crossing_either_way_drifts_either_way_and_a_mirror_swaps_them() {
        let group = square_ring(32).unwrap();
        let identity = group.find("identity").unwrap();
        let rot90 = group.find("rot90").unwrap();
        let mirror = (0..group.len())
            .find(|&g| reflects(&group, g) && canonical_class(&group, g, 0) == Some(0))
            .expect("the reflection that keeps East");
        assert!(!reflects(&group, identity) && !reflects(&group, rot90));
        // South to North (counter-clockwise seen from the agent) and back, 0.08 m per step.
        let north = crossing(4.96, 5.04);
        let south = crossing(5.04, 4.96);
        assert_eq!(north.drift(), Drift::CounterClockwise);
        assert_eq!(south.drift(), Drift::Clockwise);
        // Both East and near: the same octant state, drift apart (1 + (3 x 0 + 1) x 3 + d).
        assert_eq!(north.class(&group, identity), 5);
        assert_eq!(south.class(&group, identity), 6);
        // A quarter turn keeps the sense of rotation; the mirror that keeps East swaps it.
        assert_eq!(
            north.class(&group, rot90),
            1 + (RANGES * 2 + 1) * DRIFTS + 1
        );
        assert_eq!(north.class(&group, mirror), south.class(&group, identity));
        assert_eq!(south.class(&group, mirror), north.class(&group, identity));
        // Standing still, or passed by the agent while it stands still: no drift.
        assert_eq!(crossing(5.0, 5.0).drift(), Drift::None);
        assert_eq!(crossing(5.0, 5.0).class(&group, identity), 4);
    }

    #[test]
    fn a_static_disc_the_agent_walks_past_does_not_drift() {
        let max_range = NavSpec::default().sensors.max_range;
        let disc = Disc {
            center: Vec2::new(5.7, 5.1),
            radius: 0.3,
        };
        let mut tracker = MotionTracker::default();
        for y in [4.85, 5.0] {
            let agent = Vec2::new(5.0, y);
            let (scan, walls) = scans_at(agent, &[disc]);
            tracker.observe(&scan, &walls, agent, max_range);
        }
        assert!(tracker.near_danger());
        assert_eq!(tracker.drift(), Drift::None);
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
        let state = |class: usize, states: usize| fine_state(&contexts, &id, &o, class, states);
        let last = MOTION_CLASSES - 1;
        let with_danger = 2 + DangerLayout::DRIFT.states();
        assert_eq!(state(0, with_danger).unwrap(), unit);
        assert_eq!(state(1, with_danger).unwrap(), 2);
        assert_eq!(state(last, with_danger).unwrap(), with_danger - 1);
        // The layout without drift reads the class's octant and nearness: classes 1..=3 (East,
        // not near, any drift) are its first state, 4 its second.
        let octants = 2 + DangerLayout::OCTANT.states();
        assert_eq!(state(3, octants).unwrap(), 2);
        assert_eq!(state(4, octants).unwrap(), 3);
        assert_eq!(state(last, octants).unwrap(), octants - 1);
        // Class 7 (East, within contact range): its own state with range bins, near without.
        let contact = 2 + DangerLayout::CONTACT.states();
        assert_eq!(state(7, contact).unwrap(), 4);
        assert_eq!(state(7, octants).unwrap(), 3);
        let full = 2 + DangerLayout::FULL.states();
        assert_eq!(state(7, full).unwrap(), 8);
        assert_eq!(state(last, full).unwrap(), full - 1);
        // Without danger states (or another layout), or a class out of range: the unit.
        assert_eq!(state(3, 2).unwrap(), unit);
        assert_eq!(state(3, 10).unwrap(), unit);
        assert_eq!(state(MOTION_CLASSES, with_danger).unwrap(), unit);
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
