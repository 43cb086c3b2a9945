//! The probability that a move meets a wall of the static map, under the agent's own noise.
//!
//! A nominal test (the disc swept along the commanded heading over a reach) passes a move
//! that grazes a wall, and the heading noise (0.1 rad) and the step noise then push it in: the
//! static map and the noise model ([`crate::dynamics`]) are both known to every agent, so the
//! probability of the contact can be computed, not guessed with a margin. The commanded move
//! of heading `h` and length `l` becomes heading `h + e`, `e ~ N(0, heading_noise)`, and length
//! `l (1 + step_noise z)`; it meets a wall when that length exceeds the free distance `d(h + e)`
//! the disc can travel along the actual heading before it touches one. So
//!
//! `P(wall | h) = E_e[ 1 - Phi((d(h + e) / l - 1) / step_noise) ]`,
//!
//! the expectation over `e` taken at [`HEADING_NODES`] equally likely quantiles of the heading
//! noise, the step noise exactly. The free distance is a disc cast against the boundary's
//! edges (each a capsule of the agent's radius).

use glam::Vec2;

use crate::actions::{HEADINGS, heading_vector};
use crate::geometry;
use crate::spec::AgentSpec;

/// Equally likely quantiles of the heading noise the expectation is taken at.
pub const HEADING_NODES: usize = 16;

/// The wall risk of the moves of one agent (its radius, step and noise).
#[derive(Debug, Clone, PartialEq)]
pub struct WallRisk {
    radius: f32,
    step_length: f32,
    step_noise: f32,
    /// Heading offsets (radians), one per node, equally weighted.
    offsets: Vec<f32>,
    /// The least ratio of free distance to step length at which [`WallRisk::beyond`] is
    /// exactly 0: a wall farther than that from the disc adds nothing to the risk.
    negligible: f32,
}

/// Metres a wall's distance must exceed the negligible reach by before its casts are skipped:
/// far above the rounding of a cast (the cast's travel is at least that distance less the radius).
const CULL_SLACK: f32 = 1e-3;

impl WallRisk {
    /// The risk of the moves of `agent` under its heading and step noise.
    pub fn new(agent: &AgentSpec) -> Self {
        let offsets = if agent.heading_noise > 0.0 {
            (0..HEADING_NODES)
                .map(|i| {
                    let p = (i as f64 + 0.5) / HEADING_NODES as f64;
                    (normal_quantile(p) * f64::from(agent.heading_noise)) as f32
                })
                .collect()
        } else {
            vec![0.0]
        };
        let mut risk = Self {
            radius: agent.radius,
            step_length: agent.step_length,
            step_noise: agent.step_noise.max(0.0),
            offsets,
            negligible: f32::INFINITY,
        };
        risk.negligible = risk.negligible_ratio();
        risk
    }

    /// The least `ratio` with `beyond(ratio) == 0` exactly (`beyond` falls with the ratio, and
    /// once the normal tail rounds away it stays 0), by bisection on the floats; infinite if
    /// no ratio below 1e6 reaches it.
    fn negligible_ratio(&self) -> f32 {
        let mut hi = 2.0_f32;
        while self.beyond(hi) != 0.0 {
            hi *= 2.0;
            if hi > 1e6 {
                return f32::INFINITY;
            }
        }
        let mut lo = 0.0_f32;
        // Positive floats order as their bits, so bisecting the bits finds the exact boundary.
        while hi.to_bits() - lo.to_bits() > 1 {
            let mid = f32::from_bits(lo.to_bits() + (hi.to_bits() - lo.to_bits()) / 2);
            if self.beyond(mid) == 0.0 {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        hi
    }

    /// The probability that a full-speed move along world heading `heading` from `position`
    /// touches a wall of `boundary` this step (0 for waiting, and for a world without walls).
    pub fn probability(&self, position: Vec2, heading: usize, boundary: &[Vec2]) -> f32 {
        if heading >= HEADINGS {
            return 0.0;
        }
        let u = heading_vector(heading);
        self.probability_along(position, u.y.atan2(u.x), 1.0, boundary)
    }

    /// The same for a command of `heading` (radians) and `speed` (a fraction of the step).
    pub fn probability_along(
        &self,
        position: Vec2,
        heading: f32,
        speed: f32,
        boundary: &[Vec2],
    ) -> f32 {
        let length = speed.clamp(0.0, 1.0) * self.step_length;
        if !(heading.is_finite() && length > 0.0) || boundary.len() < 3 {
            return 0.0;
        }
        // Beyond the longest step the noise makes (6 standard deviations), nothing is reached.
        let longest = length * (1.0 + 6.0 * self.step_noise);
        if geometry::distance_to_boundary(position, boundary) - self.radius > longest {
            return 0.0;
        }
        // Walls the disc cannot reach within the negligible ratio cast nothing that counts: the
        // cast's travel is at least their distance less the radius, and if only such walls are
        // left the free distance is beyond the ratio either way, so `beyond` is 0 both ways.
        let cull = self.negligible * length + self.radius + CULL_SLACK;
        let near: Vec<(Vec2, Vec2)> = geometry::edges(boundary)
            .filter(|&(a, b)| geometry::distance_to_segment(position, a, b) <= cull)
            .collect();
        let total: f64 = self
            .offsets
            .iter()
            .map(|&e| {
                let direction = Vec2::from_angle(heading + e);
                let free = near
                    .iter()
                    .map(|&(a, b)| cast_capsule(position, direction, a, b, self.radius))
                    .fold(f32::INFINITY, f32::min);
                self.beyond(free / length)
            })
            .sum();
        (total / self.offsets.len() as f64) as f32
    }

    /// The world headings the wall filter passes at `position`: those whose disc swept over
    /// `reach` (metres) clears the walls and whose probability of a wall this step is at most
    /// `threshold`; where none is, those of least probability (or at most `threshold`): the
    /// least risky moves, not every move.
    pub fn open_headings(
        &self,
        position: Vec2,
        reach: f32,
        threshold: f32,
        boundary: &[Vec2],
    ) -> [bool; HEADINGS] {
        let risk: [f32; HEADINGS] =
            std::array::from_fn(|h| self.probability(position, h, boundary));
        let open: [bool; HEADINGS] = std::array::from_fn(|h| {
            risk[h] <= threshold
                && crate::agents::capability::clear_of_walls(
                    position,
                    h,
                    reach,
                    self.radius,
                    boundary,
                )
        });
        if open.iter().any(|&ok| ok) {
            return open;
        }
        let least = risk.iter().copied().fold(f32::INFINITY, f32::min);
        std::array::from_fn(|h| risk[h] <= least.max(threshold))
    }

    /// The probability that a step's noisy length exceeds `ratio` times its nominal length.
    fn beyond(&self, ratio: f32) -> f64 {
        let ratio = f64::from(ratio);
        if self.step_noise == 0.0 {
            return if ratio < 1.0 { 1.0 } else { 0.0 };
        }
        1.0 - normal_cdf((ratio - 1.0) / f64::from(self.step_noise))
    }
}

/// How far a disc of `radius` at `from` travels along the unit `direction` before it touches
/// an edge of `polygon` (0 if it touches one already; infinite if it never does).
pub fn cast_disc(from: Vec2, direction: Vec2, radius: f32, polygon: &[Vec2]) -> f32 {
    let n = polygon.len();
    (0..n)
        .map(|i| cast_capsule(from, direction, polygon[i], polygon[(i + 1) % n], radius))
        .fold(f32::INFINITY, f32::min)
}

/// Where the ray `from + t direction`, `t >= 0`, first comes within `radius` of segment `ab`.
fn cast_capsule(from: Vec2, direction: Vec2, a: Vec2, b: Vec2, radius: f32) -> f32 {
    let ab = b - a;
    let length = ab.length();
    let mut best = f32::INFINITY;
    if length > 0.0 {
        let along = ab / length;
        let normal = along.perp();
        let side = (from - a).dot(normal);
        let rate = direction.dot(normal);
        let within = |t: f32| {
            let s = (from + direction * t - a).dot(along);
            (0.0..=length).contains(&s)
        };
        if side.abs() < radius {
            if within(0.0) {
                return 0.0;
            }
        } else if side * rate < 0.0 {
            let t = (side.abs() - radius) / rate.abs();
            if within(t) {
                best = t;
            }
        }
    }
    for c in [a, b] {
        let m = from - c;
        let (half_b, cc) = (m.dot(direction), m.length_squared() - radius * radius);
        if cc < 0.0 {
            return 0.0;
        }
        let disc = half_b * half_b - cc;
        if half_b < 0.0 && disc >= 0.0 {
            best = best.min(-half_b - disc.sqrt());
        }
    }
    best
}

/// The standard normal distribution function (Abramowitz & Stegun 26.2.17, error < 7.5e-8).
fn normal_cdf(x: f64) -> f64 {
    let t = 1.0 / (1.0 + 0.231_641_9 * x.abs());
    let poly = t
        * (0.319_381_530
            + t * (-0.356_563_782
                + t * (1.781_477_937 + t * (-1.821_255_978 + t * 1.330_274_429))));
    let tail = (-0.5 * x * x).exp() / (2.0 * std::f64::consts::PI).sqrt() * poly;
    if x >= 0.0 { 1.0 - tail } else { tail }
}

/// The standard normal quantile of `p` in (0, 1), by bisection on [`normal_cdf`].
fn normal_quantile(p: f64) -> f64 {
    let (mut lo, mut hi) = (-10.0_f64, 10.0_f64);
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if normal_cdf(mid) < p {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::Dynamics;
    use crate::spec::NavSpec;
    use crate::world::World;

    fn square() -> Vec<Vec2> {
        geometry::square_room(4.0)
    }

    #[test]
    fn the_cast_stops_where_the_disc_touches_an_edge_or_a_corner() {
        let walls = square();
        let at = Vec2::new(2.0, 2.0);
        // East: the wall at x = 4, less the radius.
        assert!((cast_disc(at, Vec2::X, 0.15, &walls) - 1.85).abs() < 1e-5);
        // Into the corner (4, 4) along the diagonal: the disc meets both walls at once.
        let diagonal = Vec2::new(1.0, 1.0).normalize();
        let t = cast_disc(at, diagonal, 0.15, &walls);
        assert!((t - 1.85 * 2f32.sqrt()).abs() < 1e-4, "{t}");
        // Touching already: no travel.
        assert_eq!(cast_disc(Vec2::new(0.1, 2.0), Vec2::X, 0.15, &walls), 0.0);
        // The cast agrees with the swept test of the collision rule either side of it.
        for k in 0..HEADINGS {
            let u = heading_vector(k);
            let from = Vec2::new(0.7, 3.5);
            let t = cast_disc(from, u, 0.15, &walls);
            let clear =
                |d: f32| geometry::swept_disc_clear_of_walls(from, from + u * d, 0.15, &walls);
            assert!(clear(t * 0.999), "heading {k}");
            assert!(!clear(t + 1e-3), "heading {k}");
        }
    }

    /// The risk with every wall cast, as before the cull.
    fn probability_all_walls(
        risk: &WallRisk,
        position: Vec2,
        heading: f32,
        boundary: &[Vec2],
    ) -> f32 {
        let length = risk.step_length;
        let longest = length * (1.0 + 6.0 * risk.step_noise);
        if geometry::distance_to_boundary(position, boundary) - risk.radius > longest {
            return 0.0;
        }
        let total: f64 = risk
            .offsets
            .iter()
            .map(|&e| {
                let free = cast_disc(
                    position,
                    Vec2::from_angle(heading + e),
                    risk.radius,
                    boundary,
                );
                risk.beyond(free / length)
            })
            .sum();
        (total / risk.offsets.len() as f64) as f32
    }

    #[test]
    fn the_walls_out_of_reach_are_skipped_without_changing_a_bit() {
        use rand::{Rng, SeedableRng};
        use rand_chacha::ChaCha8Rng;

        let spec = NavSpec::default();
        let risk = WallRisk::new(&spec.agent);
        // The negligible ratio is where the tail first rounds to 0, and it stays 0 beyond.
        let r = risk.negligible;
        assert!(r.is_finite() && r > 1.0, "ratio {r}");
        assert!(risk.beyond(f32::from_bits(r.to_bits() - 1)) > 0.0);
        for k in 0..1000 {
            assert_eq!(risk.beyond(r + k as f32 * 0.01), 0.0);
        }
        // Positions near and far from the walls of generated worlds, every heading.
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let (mut risky, mut checked) = (0, 0);
        for seed in 0..20 {
            let world = World::generate(&spec, seed).unwrap();
            let b = &world.boundary;
            let (lo, hi) = b
                .iter()
                .fold((b[0], b[0]), |(lo, hi), &p| (lo.min(p), hi.max(p)));
            for _ in 0..200 {
                let at = Vec2::new(rng.random_range(lo.x..hi.x), rng.random_range(lo.y..hi.y));
                if !geometry::point_in_polygon(at, b) {
                    continue;
                }
                for h in 0..HEADINGS {
                    let u = heading_vector(h);
                    let heading = u.y.atan2(u.x);
                    let culled = risk.probability_along(at, heading, 1.0, b);
                    let all = probability_all_walls(&risk, at, heading, b);
                    assert_eq!(
                        culled.to_bits(),
                        all.to_bits(),
                        "world {seed} at {at} heading {h}"
                    );
                    risky += usize::from(all > 0.0);
                    checked += 1;
                }
            }
        }
        // The comparison covered moves with a risk, not only the open space.
        assert!(risky > 500 && checked > 20_000, "{risky} of {checked}");
    }

    #[test]
    fn a_grazing_move_the_nominal_sweep_passes_is_risky_and_matches_the_dynamics() {
        let spec = NavSpec::default();
        let agent = &spec.agent;
        let risk = WallRisk::new(agent);
        let walls = square();
        // Along a wall 0.01 m off it: the nominal sweep over 1.5 steps keeps the gap, but a
        // heading error of -0.067 rad (a quarter of the draws) takes the step into the wall.
        let gap = 0.01;
        let at = Vec2::new(2.0, agent.radius + gap);
        let heading = 0;
        let u = heading_vector(heading);
        let nominal = at + u * 1.5 * agent.step_length;
        assert!(geometry::swept_disc_clear_of_walls(
            at,
            nominal,
            agent.radius,
            &walls
        ));
        let p = risk.probability(at, heading, &walls);
        // The same probability by the real dynamics' own draws.
        let world = World {
            seed: 7,
            boundary: walls.clone(),
            obstacles: vec![],
            start: at,
            goal: at,
        };
        let mut dynamics = Dynamics::new(&world, &spec);
        let trials = 20_000;
        let hits = (0..trials)
            .filter(|_| {
                let action = crate::actions::command(heading);
                dynamics.step(at, action, &walls, &[]).collision
            })
            .count();
        let rate = hits as f32 / trials as f32;
        assert!(p > 0.2, "risk {p}");
        assert!((p - rate).abs() < 0.02, "risk {p} vs sampled {rate}");
        // Away from the wall: safe; straight at it from 0.01 m: certain.
        assert_eq!(risk.probability(at, 2, &walls), 0.0);
        assert_eq!(risk.probability(at, HEADINGS / 4, &walls), 0.0);
        assert!(risk.probability(at, 3 * HEADINGS / 4, &walls) > 0.999);
        assert_eq!(risk.probability(at, HEADINGS, &walls), 0.0);
    }

    #[test]
    fn agents_walking_a_wall_at_a_graze_keep_off_it_with_the_noise_aware_filter() {
        use std::sync::Arc;

        use crate::agents::capability::{CapabilityAgent, CapabilityParams};
        use crate::agents::complex::{ComplexAgent, ComplexParams, open_space_library};
        use crate::episode::{Controller, EpisodeOptions, run_episode};
        use crate::experiment::ExperimentSpec;

        let spec = ExperimentSpec::default();
        let nav = spec.nav();
        let library = Arc::new(open_space_library(&spec));
        // A corridor; start and goal 0.01 m off its South wall, so the guidance grazes it.
        let y = nav.agent.radius + 0.01;
        let corner = Vec2::new;
        let world = World {
            seed: 3,
            boundary: vec![
                corner(0.0, 0.0),
                corner(10.0, 0.0),
                corner(10.0, 1.2),
                corner(0.0, 1.2),
            ],
            obstacles: vec![],
            start: corner(0.5, y),
            goal: corner(9.5, y),
        };
        let walk = |agent: &mut dyn Controller| {
            let record = run_episode(&nav, &world, agent, &EpisodeOptions::default()).unwrap();
            assert!(record.success, "{}", agent.name());
            record.wall_steps
        };
        let complex = |params: ComplexParams| {
            walk(&mut ComplexAgent::new(Arc::clone(&library), &spec, params).unwrap())
        };
        let capability = |params: CapabilityParams| {
            walk(&mut CapabilityAgent::new(Arc::clone(&library), &spec, params).unwrap())
        };
        // The nominal sweep passes the move along the wall and the noise pushes it in, again
        // and again; the noise-aware filter leaves a contact of at most a few percent a step.
        let aware = ComplexParams {
            wall_risk: Some(0.05),
            wall_risk_everywhere: true,
            ..ComplexParams::default()
        };
        let (nominal, heeded) = (complex(ComplexParams::default()), complex(aware));
        assert!(nominal >= 5 && heeded <= 1, "complex {nominal} -> {heeded}");
        let aware = CapabilityParams {
            wall_risk: Some(0.05),
            wall_risk_everywhere: true,
            ..CapabilityParams::default()
        };
        let (nominal, heeded) = (capability(CapabilityParams::default()), capability(aware));
        assert!(
            nominal >= 5 && heeded <= 1,
            "capability {nominal} -> {heeded}"
        );
    }

    #[test]
    fn where_no_move_passes_the_least_risky_ones_do() {
        let agent = NavSpec::default().agent;
        let risk = WallRisk::new(&agent);
        // A pocket the disc barely fits: 0.02 m to spare North and South, 0.14 m East and
        // West, so every move likely meets a wall this step, East and West least.
        let (w, h) = (2.0 * agent.radius + 0.28, 2.0 * agent.radius + 0.04);
        let walls = vec![
            Vec2::new(0.0, 0.0),
            Vec2::new(w, 0.0),
            Vec2::new(w, h),
            Vec2::new(0.0, h),
        ];
        let at = Vec2::new(w, h) / 2.0;
        let reach = 1.5 * agent.step_length;
        let open = risk.open_headings(at, reach, 0.05, &walls);
        let p: Vec<f32> = (0..HEADINGS)
            .map(|h| risk.probability(at, h, &walls))
            .collect();
        let least = p.iter().copied().fold(f32::INFINITY, f32::min);
        assert!(least > 0.05, "{p:?}");
        for h in 0..HEADINGS {
            assert_eq!(open[h], p[h] <= least, "heading {h}: {p:?}");
        }
        assert!(open[0] || open[HEADINGS / 2], "{p:?}");
        assert!(!open[HEADINGS / 4] && !open[3 * HEADINGS / 4], "{p:?}");
    }

    #[test]
    fn the_normal_distribution_function_and_its_quantiles_agree() {
        assert!((normal_cdf(0.0) - 0.5).abs() < 1e-7);
        assert!((normal_cdf(1.96) - 0.975).abs() < 1e-4);
        for p in [0.01, 0.3, 0.5, 0.9] {
            assert!((normal_cdf(normal_quantile(p)) - p).abs() < 1e-7);
        }
    }
}
