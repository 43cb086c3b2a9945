//! The ring of world-aligned range sensors.
//!
//! Ray `i` of `n` leaves the agent's centre at angle `2 pi i / n` counter-clockwise from East; its
//! reading is the distance to the first wall or obstacle disc it meets, capped at the max range
//! `R` and divided by `R`, so `1` means nothing within range.
//!
//! # Implementation choice
//!
//! The walls never change during an episode, so they are built once into a
//! `parry2d::shape::Polyline` (a closed loop of segments with its own BVH) and every ray is cast
//! against it with parry. The obstacle discs move every step; rebuilding parry shapes for them
//! every scan, or casting through parry's `Ball` one by one, pays a per-call dispatch and
//! transform for a test that is a few multiplications. They are tested instead with the closed
//! form ray-circle intersection in a tight loop over plain `f32` arrays that the compiler can
//! vectorise, after the wall hit has already shortened the ray. The cost per scan is measured by
//! `benches/scan.rs`.

use glam::Vec2;
use parry2d::query::{Ray, RayCast};
use parry2d::shape::Polyline;

use crate::spec::NavSpec;
use crate::world::{Disc, World};

/// A range sensor ring built for one world's walls.
#[derive(Clone)]
pub struct RangeSensor {
    walls: Polyline,
    directions: Vec<Vec2>,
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
        let directions = (0..rays)
            .map(|i| Vec2::from_angle(std::f32::consts::TAU * i as f32 / rays as f32))
            .collect();
        Self {
            walls,
            directions,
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
        let range = self.max_range;
        for (direction, reading) in self.directions.iter().zip(out.iter_mut()) {
            let ray = Ray::new(position, *direction);
            let mut best = self
                .walls
                .cast_local_ray(&ray, range, false)
                .unwrap_or(range);
            for disc in obstacles {
                let m = position - disc.center;
                let b = m.dot(*direction);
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
}
