//! The `rgb_array` frame: the world, the obstacles where they are now, the trajectory so far,
//! the start, the goal and the agent, drawn with tiny-skia (the rasteriser behind the CLI's
//! PNG figures).

use glam::Vec2;
use templar_nav::world::{Disc, World};
use tiny_skia::{Color, FillRule, Paint, PathBuilder, Pixmap, Stroke, Transform};

/// What one frame shows.
#[derive(Debug, Clone, Copy)]
pub struct Scene<'a> {
    /// Walls, start and goal.
    pub world: &'a World,
    /// The obstacles now.
    pub obstacles: &'a [Disc],
    /// The agent's positions so far; the last one is the agent.
    pub trajectory: &'a [Vec2],
    /// The agent's radius.
    pub agent_radius: f32,
}

fn paint(r: u8, g: u8, b: u8) -> Paint<'static> {
    let mut paint = Paint::default();
    paint.set_color(Color::from_rgba8(r, g, b, 255));
    paint.anti_alias = true;
    paint
}

fn disc(pixmap: &mut Pixmap, center: Vec2, radius: f32, paint: &Paint<'_>, t: Transform) {
    if let Some(path) = PathBuilder::from_circle(center.x, center.y, radius) {
        pixmap.fill_path(&path, paint, FillRule::Winding, t, None);
    }
}

/// Draws `scene` into a `size` x `size` RGB image, row-major, top row first (North up).
pub fn frame(scene: &Scene<'_>, size: u32) -> Vec<u8> {
    let size = size.max(16);
    let Some(mut pixmap) = Pixmap::new(size, size) else {
        return vec![255; (size * size * 3) as usize];
    };
    pixmap.fill(Color::from_rgba8(255, 255, 255, 255));
    let (lo, hi) = scene.world.boundary.iter().fold(
        (Vec2::splat(f32::INFINITY), Vec2::splat(f32::NEG_INFINITY)),
        |(lo, hi), &p| (lo.min(p), hi.max(p)),
    );
    let extent = (hi - lo).max_element().max(1e-3);
    let margin = 0.04 * size as f32;
    let scale = (size as f32 - 2.0 * margin) / extent;
    // World to pixels: y flipped so that North is up.
    let t = Transform::from_row(
        scale,
        0.0,
        0.0,
        -scale,
        margin - lo.x * scale,
        margin + hi.y * scale,
    );

    let mut walls = PathBuilder::new();
    for (i, p) in scene.world.boundary.iter().enumerate() {
        if i == 0 {
            walls.move_to(p.x, p.y);
        } else {
            walls.line_to(p.x, p.y);
        }
    }
    walls.close();
    if let Some(walls) = walls.finish() {
        pixmap.fill_path(&walls, &paint(238, 238, 232), FillRule::EvenOdd, t, None);
        let stroke = Stroke {
            width: 2.0 / scale,
            ..Stroke::default()
        };
        pixmap.stroke_path(&walls, &paint(40, 40, 40), &stroke, t, None);
    }
    for o in scene.obstacles {
        disc(&mut pixmap, o.center, o.radius, &paint(200, 60, 50), t);
    }
    if scene.trajectory.len() > 1 {
        let mut line = PathBuilder::new();
        line.move_to(scene.trajectory[0].x, scene.trajectory[0].y);
        for p in &scene.trajectory[1..] {
            line.line_to(p.x, p.y);
        }
        if let Some(line) = line.finish() {
            let stroke = Stroke {
                width: 3.0 / scale,
                ..Stroke::default()
            };
            pixmap.stroke_path(&line, &paint(40, 90, 200), &stroke, t, None);
        }
    }
    let r = scene.agent_radius;
    disc(&mut pixmap, scene.world.start, r, &paint(60, 160, 80), t);
    disc(
        &mut pixmap,
        scene.world.goal,
        r.max(0.1),
        &paint(230, 170, 20),
        t,
    );
    if let Some(agent) = scene.trajectory.last() {
        disc(&mut pixmap, *agent, r, &paint(30, 60, 160), t);
    }
    // Opaque pixels: dropping alpha from premultiplied RGBA leaves the colour.
    pixmap
        .data()
        .chunks_exact(4)
        .flat_map(|px| [px[0], px[1], px[2]])
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use templar_nav::spec::NavSpec;

    #[test]
    fn the_frame_shows_walls_obstacles_and_the_agent() {
        let world = World::generate(&NavSpec::default(), 4).unwrap();
        let trajectory = [world.start, world.start + Vec2::new(0.1, 0.0)];
        let scene = Scene {
            world: &world,
            obstacles: &world.obstacles,
            trajectory: &trajectory,
            agent_radius: 0.15,
        };
        let image = frame(&scene, 128);
        assert_eq!(image.len(), 128 * 128 * 3);
        let has = |rgb: [u8; 3]| image.chunks_exact(3).any(|px| px == rgb);
        assert!(has([200, 60, 50]), "an obstacle");
        assert!(has([238, 238, 232]), "free space");
        assert!(has([30, 60, 160]), "the agent");
        assert!(has([255, 255, 255]), "outside");
    }
}
