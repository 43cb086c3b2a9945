//! The range sensor against an independent brute-force ray caster on thousands of random rays.

use glam::Vec2;
use rand::Rng;
use templar_nav::sensors::RangeSensor;
use templar_nav::spec::NavSpec;
use templar_nav::world::{Disc, World};

/// Distance along the unit ray to a segment, solved as a 2x2 linear system in f64.
fn brute_segment(o: Vec2, d: Vec2, a: Vec2, b: Vec2) -> Option<f64> {
    let (ox, oy, dx, dy) = (o.x as f64, o.y as f64, d.x as f64, d.y as f64);
    let (ex, ey) = ((b.x - a.x) as f64, (b.y - a.y) as f64);
    // o + t d = a + u e  ->  t d - u e = a - o
    let det = dx * (-ey) - dy * (-ex);
    if det.abs() < 1e-12 {
        return None;
    }
    let (rx, ry) = (a.x as f64 - ox, a.y as f64 - oy);
    let t = (rx * (-ey) - ry * (-ex)) / det;
    let u = (dx * ry - dy * rx) / det;
    (t >= 0.0 && (0.0..=1.0).contains(&u)).then_some(t)
}

/// Distance along the unit ray to a circle by the quadratic formula in f64.
fn brute_circle(o: Vec2, d: Vec2, disc: &Disc) -> Option<f64> {
    let (mx, my) = ((o.x - disc.center.x) as f64, (o.y - disc.center.y) as f64);
    let r = disc.radius as f64;
    if mx * mx + my * my <= r * r {
        return Some(0.0);
    }
    let b = mx * d.x as f64 + my * d.y as f64;
    let c = mx * mx + my * my - r * r;
    let disc2 = b * b - c;
    if disc2 < 0.0 {
        return None;
    }
    let t = -b - disc2.sqrt();
    (t >= 0.0).then_some(t)
}

#[test]
fn scan_matches_brute_force_on_random_rays() {
    let spec = NavSpec::default();
    let mut rng = templar::seed::stream(99, 0, 0);
    let mut checked = 0;
    for seed in 0..20u64 {
        let world = World::generate(&spec, seed).unwrap();
        let sensor = RangeSensor::new(&world, &spec);
        let range = spec.sensors.max_range as f64;
        let mut out = vec![0.0; sensor.rays()];
        for _ in 0..200 {
            // Random agent positions inside the world, and obstacles moved randomly too.
            let position = loop {
                let p = Vec2::new(rng.random_range(-10.0..10.0), rng.random_range(-10.0..10.0));
                // Where the agent's centre can be: a ray grazing a wall from a point on it is
                // ill-conditioned for any caster.
                if templar_nav::geometry::disc_inside_polygon(
                    p,
                    spec.agent.radius,
                    &world.boundary,
                    0.0,
                ) {
                    break p;
                }
            };
            let obstacles: Vec<Disc> = world
                .obstacles
                .iter()
                .map(|o| Disc {
                    center: o.center
                        + Vec2::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)),
                    radius: o.radius,
                })
                .collect();
            sensor.scan(position, &obstacles, &mut out);
            for (i, &reading) in out.iter().enumerate() {
                let angle = std::f64::consts::TAU * i as f64 / sensor.rays() as f64;
                let d = Vec2::new(angle.cos() as f32, angle.sin() as f32);
                let n = world.boundary.len();
                let mut best = range;
                for k in 0..n {
                    if let Some(t) =
                        brute_segment(position, d, world.boundary[k], world.boundary[(k + 1) % n])
                    {
                        best = best.min(t);
                    }
                }
                for o in &obstacles {
                    if let Some(t) = brute_circle(position, d, o) {
                        best = best.min(t);
                    }
                }
                let expected = (best / range) as f32;
                assert!(
                    (reading - expected).abs() < 2e-4,
                    "world {seed} ray {i} at {position}: {reading} vs {expected}"
                );
                checked += 1;
            }
        }
    }
    assert_eq!(checked, 20 * 200 * 32);
}
