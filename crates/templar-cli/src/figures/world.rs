//! One world in the style of the paper's Fig. 4: walls, obstacles with their motion traces,
//! start, goal and (optionally) the agent's trajectory.

use glam::Vec2;
use templar_nav::world::World;

use super::svg::{Anchor, Frame, Style, Svg};

/// Picture width in SVG units (pixels at scale 1).
const WIDTH: f32 = 640.0;
/// Picture height, including the caption band.
const HEIGHT: f32 = 560.0;
/// Height of the caption band above the world.
const CAPTION: f32 = 40.0;
/// Margin around the world.
const MARGIN: f32 = 16.0;

/// What to draw besides the world itself.
#[derive(Debug, Clone, Default)]
pub struct WorldLayers<'a> {
    /// One position sequence per obstacle, from t = 0 (same order as `world.obstacles`).
    pub obstacle_traces: &'a [Vec<Vec2>],
    /// Where the obstacles are drawn as discs; `None` draws them at t = 0.
    pub obstacles_now: Option<&'a [Vec2]>,
    /// The agent's positions, from the start.
    pub trajectory: Option<&'a [Vec2]>,
    /// The caption's first line.
    pub title: String,
    /// The caption's second line (smaller).
    pub subtitle: String,
}

fn bounds(world: &World, layers: &WorldLayers<'_>) -> (Vec2, Vec2) {
    let mut min = Vec2::splat(f32::INFINITY);
    let mut max = Vec2::splat(f32::NEG_INFINITY);
    let mut add = |p: Vec2| {
        if p.is_finite() {
            min = min.min(p);
            max = max.max(p);
        }
    };
    world.boundary.iter().copied().for_each(&mut add);
    add(world.start);
    add(world.goal);
    for trace in layers.obstacle_traces {
        trace.iter().copied().for_each(&mut add);
    }
    if let Some(trajectory) = layers.trajectory {
        trajectory.iter().copied().for_each(&mut add);
    }
    if !min.is_finite() || !max.is_finite() {
        return (Vec2::ZERO, Vec2::ONE);
    }
    (min, max)
}

/// A disc colour per obstacle: 16 distinct colours (up to 15 obstacles each get their own),
/// none of them the trajectory's blue or the start's green.
pub(crate) fn obstacle_colour(i: usize) -> &'static str {
    const PALETTE: [&str; 16] = [
        "#d62728", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#bcbd22", "#17becf", "#7f7f7f",
        "#ff9896", "#ffbb78", "#c5b0d5", "#c49c94", "#f7b6d2", "#dbdb8d", "#9edae5", "#393b79",
    ];
    PALETTE[i % PALETTE.len()]
}

/// Draws `world` with its layers.
pub fn draw_world(world: &World, layers: &WorldLayers<'_>) -> Svg {
    let mut svg = Svg::new(WIDTH, HEIGHT);
    let (min, max) = bounds(world, layers);
    let frame = Frame::fit(
        (min.x, min.y),
        (max.x, max.y),
        MARGIN,
        CAPTION + MARGIN,
        WIDTH - 2.0 * MARGIN,
        HEIGHT - CAPTION - 2.0 * MARGIN,
    );
    let p = |v: Vec2| frame.point(v.x, v.y);

    svg.text(MARGIN, 20.0, 15.0, Anchor::Start, "black", &layers.title);
    svg.text(
        MARGIN,
        36.0,
        11.0,
        Anchor::Start,
        "#444444",
        &layers.subtitle,
    );

    // Free space light, walls thick: the polygon is the world.
    let walls: Vec<(f32, f32)> = world.boundary.iter().map(|&v| p(v)).collect();
    svg.polygon(&walls, &Style::fill("#f4f1ea").with_stroke("#222222", 3.0));

    for (i, trace) in layers.obstacle_traces.iter().enumerate() {
        let pts: Vec<(f32, f32)> = trace.iter().map(|&v| p(v)).collect();
        svg.polyline(
            &pts,
            &Style::stroke(obstacle_colour(i), 1.2).with_dash("3 2"),
        );
    }
    for (i, disc) in world.obstacles.iter().enumerate() {
        let centre = layers
            .obstacles_now
            .and_then(|now| now.get(i).copied())
            .unwrap_or(disc.center);
        let (x, y) = p(centre);
        svg.circle(
            x,
            y,
            frame.length(disc.radius),
            &Style::fill(obstacle_colour(i))
                .with_fill_opacity(0.55)
                .with_stroke(obstacle_colour(i), 1.0),
        );
    }

    if let Some(trajectory) = layers.trajectory {
        let pts: Vec<(f32, f32)> = trajectory.iter().map(|&v| p(v)).collect();
        svg.polyline(&pts, &Style::stroke("#1f5fbf", 2.2));
    }

    let (sx, sy) = p(world.start);
    draw_start_mark(&mut svg, (sx, sy));
    svg.text(sx + 9.0, sy + 4.0, 12.0, Anchor::Start, "black", "start");
    let (gx, gy) = p(world.goal);
    draw_goal_mark(&mut svg, (gx, gy));
    svg.circle(gx, gy, 9.0, &Style::stroke("black", 1.5));
    svg.text(gx + 11.0, gy + 4.0, 12.0, Anchor::Start, "black", "goal");

    // A scale bar, so worlds of different size can be compared.
    let bar = nice_length((max.x - min.x).max(max.y - min.y) / 5.0);
    let (bx, by) = (WIDTH - MARGIN - frame.length(bar), HEIGHT - 8.0);
    svg.line((bx, by), (WIDTH - MARGIN, by), &Style::stroke("black", 2.0));
    svg.text(
        bx,
        by - 4.0,
        10.0,
        Anchor::Start,
        "black",
        &format!("{bar} m"),
    );
    svg
}

/// The largest of 1, 2, 5 x 10^k not above `x` (at least 0.1).
fn nice_length(x: f32) -> f32 {
    if !x.is_finite() || x <= 0.1 {
        return 0.1;
    }
    let magnitude = 10f32.powf(x.log10().floor());
    [5.0, 2.0, 1.0]
        .into_iter()
        .map(|m| m * magnitude)
        .find(|&v| v <= x)
        .unwrap_or(magnitude)
}

/// The start: a green dot.
pub(crate) fn draw_start_mark(svg: &mut Svg, (sx, sy): (f32, f32)) {
    svg.circle(
        sx,
        sy,
        6.0,
        &Style::fill("#2ca02c").with_stroke("black", 1.0),
    );
}

/// The goal: a bold cross, so it stands out from the obstacle discs.
pub(crate) fn draw_goal_mark(svg: &mut Svg, (gx, gy): (f32, f32)) {
    svg.line(
        (gx - 7.0, gy - 7.0),
        (gx + 7.0, gy + 7.0),
        &Style::stroke("black", 3.0),
    );
    svg.line(
        (gx - 7.0, gy + 7.0),
        (gx + 7.0, gy - 7.0),
        &Style::stroke("black", 3.0),
    );
}

#[cfg(test)]
mod tests {
    use super::*;
    use templar_nav::world::Disc;

    fn square_world() -> World {
        World {
            seed: 0,
            boundary: vec![
                Vec2::new(0.0, 0.0),
                Vec2::new(4.0, 0.0),
                Vec2::new(4.0, 4.0),
                Vec2::new(0.0, 4.0),
            ],
            obstacles: vec![Disc {
                center: Vec2::new(2.0, 2.0),
                radius: 0.3,
            }],
            start: Vec2::new(0.5, 0.5),
            goal: Vec2::new(3.5, 3.5),
        }
    }

    #[test]
    fn drawing_contains_every_layer() {
        let world = square_world();
        let traces = vec![vec![Vec2::new(2.0, 2.0), Vec2::new(2.5, 2.2)]];
        let trajectory = vec![Vec2::new(0.5, 0.5), Vec2::new(1.0, 1.5)];
        let layers = WorldLayers {
            obstacle_traces: &traces,
            trajectory: Some(&trajectory),
            title: "world 7".into(),
            ..WorldLayers::default()
        };
        let doc = draw_world(&world, &layers).finish();
        assert_eq!(doc.matches("<polygon").count(), 1);
        // One obstacle trace (dashed) and one trajectory polyline.
        assert_eq!(doc.matches("<polyline").count(), 2);
        assert!(doc.contains("stroke-dasharray"));
        assert!(doc.contains(">world 7<"));
        assert!(doc.contains(">goal<") && doc.contains(">start<"));
    }

    #[test]
    fn north_is_up() {
        let world = square_world();
        let doc = draw_world(&world, &WorldLayers::default()).finish();
        // The goal (north-east) is drawn above the start: smaller picture y.
        let start_y = world_y(&doc, "start");
        let goal_y = world_y(&doc, "goal");
        assert!(goal_y < start_y, "goal y {goal_y} start y {start_y}");
    }

    fn world_y(doc: &str, label: &str) -> f32 {
        let line = doc
            .lines()
            .find(|l| l.contains(&format!(">{label}<")))
            .unwrap();
        let y = line.split("y=\"").nth(1).unwrap();
        y[..y.find('"').unwrap()].parse().unwrap()
    }

    #[test]
    fn fifteen_obstacles_get_fifteen_colours() {
        let colours: std::collections::HashSet<_> = (0..15).map(obstacle_colour).collect();
        assert_eq!(colours.len(), 15);
    }

    #[test]
    fn nice_lengths() {
        assert_eq!(nice_length(1.3), 1.0);
        assert_eq!(nice_length(2.7), 2.0);
        assert_eq!(nice_length(7.0), 5.0);
        assert_eq!(nice_length(0.0), 0.1);
    }
}
