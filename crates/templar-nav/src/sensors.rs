//! The ring of world-aligned range sensors.
//!
//! Ray `i` of `n` leaves the agent's centre at angle `2 pi i / n` counter-clockwise from East; its
//! reading is the distance to the first wall or obstacle disc it meets, capped at the max range
//! `R` and divided by `R`, so `1` means nothing within range.
//!
//! # Implementation choice
//!
//! Measured with `cargo bench -p templar-nav --bench scan` (32 rays, 12-gon, 15 discs, shared
//! 2-core machine under load): casting the walls through a `parry2d::shape::Polyline` (closed
//! loop of segments with its BVH) costs 5-8 us per scan, over the 2 us target, because a BVH
//! walk and its dispatch per ray cost more than testing 12 segments outright. So [`RangeSensor::scan`]
//! tests every wall segment and every disc in closed form, with the direction-independent part
//! of each test (the segment's `t` numerator, the disc's `|m|^2 - r^2`) computed once per scan,
//! then all the rays of one wall or disc in a branch-free loop over the directions' x and y
//! (it vectorises). Walls and discs out of the sensor's range (most of them: the range is 2 m)
//! are dropped first, since they cannot lower a reading. The parry path is kept as [`RangeSensor::scan_parry`], the
//! reference the fast path is tested against (and both against an independent brute force in
//! `tests/sensors_brute_force.rs`).

use glam::Vec2;
use parry2d::query::{Ray, RayCast};
use parry2d::shape::Polyline;

use crate::spec::NavSpec;

use crate::geometry;
use crate::world::{Disc, World};

/// A wall or disc is out of range when it is farther than `range x SLACK + SLACK_ABSOLUTE`:
/// the slack is far above the rounding of the distances (a few ulps), so a skipped one could
/// only have produced hits beyond the range.
const SLACK: f32 = 1.0 + 1e-4;
const SLACK_ABSOLUTE: f32 = 1e-4;

/// A range sensor ring built for one world's walls.
#[derive(Clone)]
pub struct RangeSensor {
    walls: Polyline,
    wall_starts: Vec<Vec2>,
    wall_edges: Vec<Vec2>,
    directions: Vec<Vec2>,
    /// The directions' x and y apart, so that the loops over the rays vectorise.
    xs: Vec<f32>,
    ys: Vec<f32>,
    max_range: f32,
}

impl std::fmt::Debug for RangeSensor {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RangeSensor")
            .field("rays", &self.directions.len())
            .field("max_range", &self.max_range)
            .finish()
    }
}

impl RangeSensor {
    /// The sensor for `world`'s walls with `spec.sensors` rays and range.
    pub fn new(world: &World, spec: &NavSpec) -> Self {
        Self::with_rays(&world.boundary, spec.sensors.rays, spec.sensors.max_range)
    }

    /// The sensor for a closed boundary, `rays` rays, max range `max_range`.
    pub fn with_rays(boundary: &[Vec2], rays: usize, max_range: f32) -> Self {
        let n = boundary.len() as u32;
        let indices = (0..n).map(|i| [i, (i + 1) % n]).collect();
        let walls = Polyline::new(boundary.to_vec(), Some(indices));
        let directions: Vec<Vec2> = (0..rays)
            .map(|i| Vec2::from_angle(std::f32::consts::TAU * i as f32 / rays as f32))
            .collect();
        let xs = directions.iter().map(|d| d.x).collect();
        let ys = directions.iter().map(|d| d.y).collect();
        let wall_starts = boundary.to_vec();
        let wall_edges = (0..boundary.len())
            .map(|i| boundary[(i + 1) % boundary.len()] - boundary[i])
            .collect();
        Self {
            walls,
            wall_starts,
            wall_edges,
            directions,
            xs,
            ys,
            max_range,
        }
    }

    /// Number of rays.
    pub fn rays(&self) -> usize {
        self.directions.len()
    }

    /// The unit direction of each ray.
    pub fn directions(&self) -> &[Vec2] {
        &self.directions
    }

    /// Fills `out` (length [`RangeSensor::rays`]; extra entries are left alone, missing ones
    /// skipped) with the normalised readings from `position` among the walls and `obstacles`.
    /// A ray starting inside an obstacle reads 0.
    pub fn scan(&self, position: Vec2, obstacles: &[Disc], out: &mut [f32]) {
        let rays = self.directions.len().min(out.len());
        let out = &mut out[..rays];
        out.fill(self.max_range);
        self.cast_walls(position, out);
        if self.cast_discs(position, obstacles, out) {
            out.fill(0.0);
            return;
        }
        self.normalise(out);
    }

    /// [`RangeSensor::scan`] into `out` and the walls-alone scan (`scan` with no obstacles)
    /// into `walls`, from one pass over the walls: the same readings bit for bit as the two
    /// scans (the walls' minimum is taken first either way), for motion perception.
    pub fn scan_with_walls(
        &self,
        position: Vec2,
        obstacles: &[Disc],
        out: &mut [f32],
        walls: &mut [f32],
    ) {
        let rays = self.directions.len().min(out.len()).min(walls.len());
        let (out, walls) = (&mut out[..rays], &mut walls[..rays]);
        out.fill(self.max_range);
        self.cast_walls(position, out);
        walls.copy_from_slice(out);
        self.normalise(walls);
        if self.cast_discs(position, obstacles, out) {
            out.fill(0.0);
            return;
        }
        self.normalise(out);
    }

    /// Lowers each of `out`'s distances (one per ray, from the first ray) to the nearest wall
    /// hit along its ray.
    fn cast_walls(&self, position: Vec2, out: &mut [f32]) {
        let range = self.max_range;
        let (xs, ys) = (&self.xs[..out.len()], &self.ys[..out.len()]);
        let reach = range * SLACK + SLACK_ABSOLUTE;
        let reach_squared = reach * reach;
        for (&start, &along) in self.wall_starts.iter().zip(&self.wall_edges) {
            // A wall out of range cannot lower any reading (its hits are farther than the
            // range every reading starts at): skipped, the same readings bit for bit.
            let q = geometry::closest_point_on_segment(position, start, start + along);
            if q.distance_squared(position) > reach_squared {
                continue;
            }
            // Per wall, the part of the test that does not depend on the direction; then every
            // ray in one branch-free loop (the minimum does not depend on the walls' order).
            let to_start = start - position;
            let t_numerator = to_start.perp_dot(along);
            for ((&x, &y), best) in xs.iter().zip(ys).zip(out.iter_mut()) {
                let denominator = x * along.y - y * along.x;
                let t = t_numerator / denominator;
                let u = (to_start.x * y - to_start.y * x) / denominator;
                // A parallel edge gives a non-finite or NaN t or u: the test fails.
                let hit = t >= 0.0 && (0.0..=1.0).contains(&u);
                *best = if hit { best.min(t) } else { *best };
            }
        }
    }

    /// Lowers `out`'s distances to the nearest disc hit; `true` (and `out` unfinished) when
    /// `position` is inside an obstacle, where every ray reads 0.
    fn cast_discs(&self, position: Vec2, obstacles: &[Disc], out: &mut [f32]) -> bool {
        let range = self.max_range;
        let (xs, ys) = (&self.xs[..out.len()], &self.ys[..out.len()]);
        for disc in obstacles {
            let offset = position - disc.center;
            let square = offset.length_squared();
            let c = square - disc.radius * disc.radius;
            if c <= 0.0 {
                // Every ray starts inside an obstacle: all read 0.
                return true;
            }
            // Out of range, as for the walls.
            let reach = (range + disc.radius) * SLACK + SLACK_ABSOLUTE;
            if square > reach * reach {
                continue;
            }
            for ((&x, &y), best) in xs.iter().zip(ys).zip(out.iter_mut()) {
                let b = offset.x * x + offset.y * y;
                let discriminant = b * b - c;
                // c / (-b + sqrt) is -b - sqrt without the cancellation when c << b^2; a miss
                // computes a NaN or a value it does not keep.
                let t = c / (discriminant.sqrt() - b);
                let hit = b < 0.0 && discriminant >= 0.0;
                *best = if hit { best.min(t) } else { *best };
            }
        }
        false
    }

    /// Distances to readings in [0, 1].
    fn normalise(&self, out: &mut [f32]) {
        let inverse = 1.0 / self.max_range;
        for reading in out.iter_mut() {
            *reading = (*reading * inverse).clamp(0.0, 1.0);
        }
    }

    /// [`RangeSensor::scan`] with the walls cast through parry's `Polyline` (BVH) instead of the
    /// plain segment loop: the reference the fast path is checked against, and the slower one
    /// in `benches/scan.rs`.
    pub fn scan_parry(&self, position: Vec2, obstacles: &[Disc], out: &mut [f32]) {
        let range = self.max_range;
        for (direction, reading) in self.directions.iter().zip(out.iter_mut()) {
            let ray = Ray::new(position, *direction);
            let wall = self
                .walls
                .cast_local_ray(&ray, range, false)
                .unwrap_or(range);
            let best = wall.min(nearest_disc_hit(position, *direction, obstacles));
            *reading = (best / range).clamp(0.0, 1.0);
        }
    }

    /// [`RangeSensor::scan`] into a new vector.
    pub fn scan_vec(&self, position: Vec2, obstacles: &[Disc]) -> Vec<f32> {
        let mut out = vec![0.0; self.rays()];
        self.scan(position, obstacles, &mut out);
        out
    }
}

/// Distance along the unit ray to the first disc; 0 from inside one; infinite on a miss.
#[inline]
fn nearest_disc_hit(origin: Vec2, direction: Vec2, obstacles: &[Disc]) -> f32 {
    let mut best = f32::INFINITY;
    for disc in obstacles {
        let m = origin - disc.center;
        let b = m.dot(direction);
        let c = m.length_squared() - disc.radius * disc.radius;
        let discriminant = b * b - c;
        // Inside the disc (c <= 0) the hit is at 0; otherwise a hit ahead needs b < 0.
        let t = if c <= 0.0 {
            0.0
        } else if b < 0.0 && discriminant >= 0.0 {
            // c / (-b + sqrt) is -b - sqrt without the cancellation when c << b^2.
            c / (discriminant.sqrt() - b)
        } else {
            f32::INFINITY
        };
        best = best.min(t);
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn square_room_readings() {
        let boundary = [
            Vec2::new(0.0, 0.0),
            Vec2::new(4.0, 0.0),
            Vec2::new(4.0, 4.0),
            Vec2::new(0.0, 4.0),
        ];
        let sensor = RangeSensor::with_rays(&boundary, 8, 2.0);
        let at = Vec2::new(1.0, 1.0);
        let r = sensor.scan_vec(at, &[]);
        // East: 3 m away, capped at 2 -> 1. West: 1 m -> 0.5. South: 1 m -> 0.5.
        assert!((r[0] - 1.0).abs() < 1e-6);
        assert!((r[4] - 0.5).abs() < 1e-5, "{r:?}");
        assert!((r[6] - 0.5).abs() < 1e-5, "{r:?}");
        // South-west diagonal: sqrt(2) m.
        assert!((r[5] - 2f32.sqrt() / 2.0).abs() < 1e-5, "{r:?}");
        let disc = Disc {
            center: Vec2::new(2.0, 1.0),
            radius: 0.5,
        };
        let r = sensor.scan_vec(at, &[disc]);
        assert!((r[0] - 0.25).abs() < 1e-5, "{r:?}");
        let r = sensor.scan_vec(Vec2::new(2.1, 1.0), &[disc]);
        assert!(r.iter().all(|&x| x == 0.0));
    }

    #[test]
    fn one_pass_gives_both_scans_bit_for_bit() {
        let boundary = [
            Vec2::new(0.0, 0.0),
            Vec2::new(6.0, 0.0),
            Vec2::new(6.0, 3.0),
            Vec2::new(3.0, 3.0),
            Vec2::new(3.0, 6.0),
            Vec2::new(0.0, 6.0),
        ];
        let sensor = RangeSensor::with_rays(&boundary, 32, 2.0);
        let discs = [
            Disc {
                center: Vec2::new(2.0, 1.0),
                radius: 0.5,
            },
            Disc {
                center: Vec2::new(1.0, 4.0),
                radius: 0.3,
            },
        ];
        let (mut inside, mut near) = (0, 0);
        // Positions on a grid over the room: some inside a disc (all zeros with obstacles),
        // most with a disc or a wall in range.
        for i in 0..25 {
            for j in 0..25 {
                let at = Vec2::new(0.1 + 0.23 * i as f32, 0.1 + 0.23 * j as f32);
                let (mut both, mut walls) = ([0.0f32; 32], [0.0f32; 32]);
                sensor.scan_with_walls(at, &discs, &mut both, &mut walls);
                let full = sensor.scan_vec(at, &discs);
                let bare = sensor.scan_vec(at, &[]);
                assert_eq!(full.map_bits(), both.map_bits(), "at {at}");
                assert_eq!(bare.map_bits(), walls.map_bits(), "at {at}");
                inside += usize::from(full.iter().all(|&r| r == 0.0));
                near += usize::from(full != bare);
            }
        }
        assert!(
            inside > 0 && near > inside,
            "{inside} inside, {near} seeing a disc"
        );
    }

    /// The scan ray by ray over every wall and disc, with no range cut: the reference for the
    /// bits of the loops over the rays.
    fn scan_ray_by_ray(sensor: &RangeSensor, position: Vec2, obstacles: &[Disc]) -> Vec<f32> {
        let rays = sensor.directions.len();
        if obstacles
            .iter()
            .any(|o| (position - o.center).length_squared() - o.radius * o.radius <= 0.0)
        {
            return vec![0.0; rays];
        }
        let inverse = 1.0 / sensor.max_range;
        sensor
            .directions
            .iter()
            .map(|&direction| {
                let mut best = sensor.max_range;
                for (&start, &along) in sensor.wall_starts.iter().zip(&sensor.wall_edges) {
                    let to_start = start - position;
                    let denominator = direction.perp_dot(along);
                    let t = to_start.perp_dot(along) / denominator;
                    let u = to_start.perp_dot(direction) / denominator;
                    if t >= 0.0 && (0.0..=1.0).contains(&u) {
                        best = best.min(t);
                    }
                }
                for o in obstacles {
                    let m = position - o.center;
                    let c = m.length_squared() - o.radius * o.radius;
                    let b = m.dot(direction);
                    let discriminant = b * b - c;
                    if b < 0.0 && discriminant >= 0.0 {
                        best = best.min(c / (discriminant.sqrt() - b));
                    }
                }
                (best * inverse).clamp(0.0, 1.0)
            })
            .collect()
    }

    /// The scans are the ray-by-ray readings bit for bit: 2000 random positions in each of 10
    /// generated worlds, walls and obstacles (many of them in range, some positions inside one).
    #[test]
    fn scans_are_the_ray_by_ray_readings_bit_for_bit() {
        use rand::Rng;
        let spec = NavSpec::default();
        let mut rng = crate::streams::world_stream(15, crate::streams::SWEEP);
        let (mut seen, mut inside) = (0, 0);
        for seed in 0..10 {
            let world = World::generate(&spec, seed).unwrap();
            let sensor = RangeSensor::new(&world, &spec);
            let (lo, hi) = world
                .boundary
                .iter()
                .fold((Vec2::INFINITY, Vec2::NEG_INFINITY), |(lo, hi), &v| {
                    (lo.min(v), hi.max(v))
                });
            for _ in 0..2000 {
                let at = Vec2::new(rng.random_range(lo.x..hi.x), rng.random_range(lo.y..hi.y));
                let expected = scan_ray_by_ray(&sensor, at, &world.obstacles);
                let (mut both, mut walls) = ([0.0f32; 32], [0.0f32; 32]);
                sensor.scan_with_walls(at, &world.obstacles, &mut both, &mut walls);
                assert_eq!(both.map_bits(), expected.map_bits(), "seed {seed} at {at}");
                let bare = scan_ray_by_ray(&sensor, at, &[]);
                assert_eq!(walls.map_bits(), bare.map_bits(), "seed {seed} at {at}");
                inside += usize::from(expected.iter().all(|&r| r == 0.0));
                seen += usize::from(expected != bare);
            }
        }
        assert!(
            inside > 20 && seen > 5000,
            "{inside} inside, {seen} seeing a disc"
        );
    }

    trait Bits {
        fn map_bits(&self) -> Vec<u32>;
    }

    impl Bits for [f32] {
        fn map_bits(&self) -> Vec<u32> {
            self.iter().map(|r| r.to_bits()).collect()
        }
    }

    #[test]
    fn fast_path_agrees_with_parry() {
        let spec = NavSpec::default();
        for seed in 0..10 {
            let world = World::generate(&spec, seed).unwrap();
            let sensor = RangeSensor::new(&world, &spec);
            let (mut fast, mut parry) = (vec![0.0; 32], vec![0.0; 32]);
            sensor.scan(world.start, &world.obstacles, &mut fast);
            sensor.scan_parry(world.start, &world.obstacles, &mut parry);
            for (a, b) in fast.iter().zip(&parry) {
                assert!((a - b).abs() < 1e-4, "seed {seed}: {fast:?} vs {parry:?}");
            }
            assert!(fast.iter().any(|&x| x < 1.0));
        }
    }
}
