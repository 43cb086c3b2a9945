//! The capability complex (section 6) and a sample plan over a world.
//!
//! [`draw_complex`]: vertices (capabilities) in a grid, one column per landmark and one row per
//! canonical predicate, labelled with `delta`; 1-simplices as lines, 2-simplices as shaded
//! triangles. [`draw_plan`]: the complex agent's places coloured by the direction planned
//! backwards from the goal, with a small arrow each, and the executed trajectory.

use glam::Vec2;
use templar::library::CapabilityLibrary;
use templar_nav::agents::complex::{PlaceModel, direction_vector};
use templar_nav::world::World;

use super::svg::{Anchor, Frame, Style, Svg};
use super::world::{draw_goal_mark, draw_start_mark};

const WIDTH: f32 = 640.0;
const HEIGHT: f32 = 560.0;
const CAPTION: f32 = 40.0;
const MARGIN: f32 = 16.0;

/// One colour per planned direction (0 East, 1 North-East, ... 7 South-East).
const DIRECTION_COLOURS: [&str; 8] = [
    "#e41a1c", "#ff7f00", "#e6c619", "#4daf4a", "#17becf", "#377eb8", "#984ea3", "#f781bf",
];

/// Draws the complex of `library`.
pub fn draw_complex(library: &CapabilityLibrary, title: &str) -> Svg {
    let mut svg = Svg::new(WIDTH, HEIGHT);
    let landmarks = library.contexts.len().max(1);
    let predicates = library.predicates.len().max(1);
    let f = library.complex.f_vector();
    svg.text(MARGIN, 20.0, 15.0, Anchor::Start, "black", title);
    svg.text(
        MARGIN,
        36.0,
        11.0,
        Anchor::Start,
        "#444444",
        &format!(
            "f-vector {f:?}: per landmark, each capability at its canonical predicate's direction"
        ),
    );
    // Landmarks in a grid of cells; inside its cell a landmark's capabilities sit on a small
    // compass rose, canonical predicate p at its own direction (East right, North up), so that
    // the 1-simplex {East, North} is drawn as the North-East diagonal it stands for.
    let per_row = (landmarks as f32).sqrt().ceil().max(1.0) as usize;
    let grid_rows = landmarks.div_ceil(per_row);
    let top = CAPTION + MARGIN;
    let dx = (WIDTH - 2.0 * MARGIN) / per_row as f32;
    let dy = (HEIGHT - top - MARGIN) / grid_rows as f32;
    let rose = 0.3 * dx.min(dy);
    let centre = |l: usize| {
        (
            MARGIN + ((l % per_row) as f32 + 0.5) * dx,
            top + ((l / per_row) as f32 + 0.5) * dy,
        )
    };
    let position = |id: usize| -> Option<(f32, f32)> {
        let c = library.capabilities.get(id)?;
        let (x, y) = centre(c.context);
        let angle = std::f32::consts::TAU * c.predicate as f32 / predicates as f32;
        Some((x + rose * angle.cos(), y - rose * angle.sin()))
    };
    for l in 0..library.contexts.len() {
        let (x, y) = centre(l);
        svg.text(
            x - rose,
            y - rose - 8.0,
            12.0,
            Anchor::Middle,
            "black",
            &format!("L{l}"),
        );
        svg.circle(x, y, rose, &Style::stroke("#dddddd", 1.0).with_dash("2 3"));
    }
    for simplex in library.complex.simplices() {
        let points: Vec<(f32, f32)> = simplex.iter().filter_map(|&v| position(v)).collect();
        match points.len() {
            2 => {
                svg.line(points[0], points[1], &Style::stroke("#1f5fbf", 2.5));
            }
            n if n >= 3 => {
                svg.polygon(
                    &points,
                    &Style::fill("#1f5fbf")
                        .with_fill_opacity(0.2)
                        .with_stroke("#1f5fbf", 1.0),
                );
            }
            _ => {}
        }
    }
    for (id, capability) in library.capabilities.capabilities().iter().enumerate() {
        let Some((x, y)) = position(id) else {
            continue;
        };
        svg.circle(x, y, 9.0, &Style::fill("#ffd27f").with_stroke("black", 1.2));
        let name = library
            .predicates
            .get(capability.predicate)
            .map_or("?", String::as_str);
        svg.text(
            x,
            y + 22.0,
            10.0,
            Anchor::Middle,
            "#333333",
            &format!("{name} δ {:.2}", capability.delta()),
        );
    }
    svg
}

/// Draws `world`, the places of `model` coloured by planned direction, and `trajectory`.
pub fn draw_plan(world: &World, model: &PlaceModel, trajectory: &[Vec2], title: &str) -> Svg {
    let mut svg = Svg::new(WIDTH, HEIGHT);
    let (mut min, mut max) = (Vec2::splat(f32::INFINITY), Vec2::splat(f32::NEG_INFINITY));
    for &p in world.boundary.iter().chain(trajectory) {
        if p.is_finite() {
            min = min.min(p);
            max = max.max(p);
        }
    }
    if !min.is_finite() || !max.is_finite() {
        (min, max) = (Vec2::ZERO, Vec2::ONE);
    }
    let frame = Frame::fit(
        (min.x, min.y),
        (max.x, max.y),
        MARGIN,
        CAPTION + MARGIN,
        WIDTH - 2.0 * MARGIN,
        HEIGHT - CAPTION - 2.0 * MARGIN,
    );
    let p = |v: Vec2| frame.point(v.x, v.y);
    svg.text(MARGIN, 20.0, 15.0, Anchor::Start, "black", title);
    svg.text(
        MARGIN,
        36.0,
        11.0,
        Anchor::Start,
        "#444444",
        "places coloured by the direction planned backwards from the goal; blue: trajectory",
    );
    let walls: Vec<(f32, f32)> = world.boundary.iter().map(|&v| p(v)).collect();
    svg.polygon(&walls, &Style::fill("#f4f1ea").with_stroke("#222222", 3.0));
    let half = model.cell() / 2.0;
    for (node, place) in model.places().iter().enumerate() {
        let (x, y) = p(place.centre + Vec2::new(-half, half));
        let side = frame.length(model.cell());
        let Some(d) = model.planned_direction(node) else {
            svg.rect(
                x,
                y,
                side,
                side,
                &Style::fill("#cccccc").with_fill_opacity(0.5),
            );
            continue;
        };
        svg.rect(
            x,
            y,
            side,
            side,
            &Style::fill(DIRECTION_COLOURS[d % 8]).with_fill_opacity(0.35),
        );
        let from = p(place.centre);
        let to = p(place.centre + direction_vector(d) * half * 0.8);
        svg.line(from, to, &Style::stroke("#555555", 0.8));
    }
    let pts: Vec<(f32, f32)> = trajectory.iter().map(|&v| p(v)).collect();
    svg.polyline(&pts, &Style::stroke("#1f5fbf", 2.2));
    let (sx, sy) = p(world.start);
    draw_start_mark(&mut svg, (sx, sy));
    let (gx, gy) = p(world.goal);
    draw_goal_mark(&mut svg, (gx, gy));
    svg
}

#[cfg(test)]
mod tests {
    use std::sync::Arc;

    use templar::capability::Capability;
    use templar::context::{ContextSet, Landmark};
    use templar::policy::TabularPolicy;
    use templar::robustness::Robustness;
    use templar::symmetry::SymmetryGroup;
    use templar_nav::agents::complex::{ComplexAgent, ComplexParams};
    use templar_nav::episode::{EpisodeOptions, run_episode};
    use templar_nav::experiment::ExperimentSpec;
    use templar_nav::ring::{
        ACTIONS, PREDICATE_NAMES, PREDICATES, heading_vector, predicate_vector,
    };

    use super::*;

    /// Open space only, one capability per predicate (values = cosine to the predicate), a
    /// 1-simplex between adjacent predicates and one triangle.
    fn library() -> CapabilityLibrary {
        let group = SymmetryGroup::trivial(32, ACTIONS, PREDICATES);
        let landmark = Landmark::unmerged(vec![1.0; 32], vec![vec![1.0; 32]], vec![0], 1);
        let contexts = ContextSet::from_parts(group, vec![landmark], 0.6, None, None).unwrap();
        let names = PREDICATE_NAMES.iter().map(|s| s.to_string()).collect();
        let mut library = CapabilityLibrary::new(serde_json::Value::Null, contexts, names);
        for p in 0..PREDICATES {
            let q = (0..ACTIONS)
                .map(|a| heading_vector(a).dot(predicate_vector(p)))
                .collect();
            let policy = TabularPolicy::from_table(1, ACTIONS, q).unwrap();
            let robustness = Robustness::new(90, 100);
            library
                .capabilities
                .insert(Capability::new(0, p, policy, robustness))
                .unwrap();
        }
        for pair in [[0, 1], [1, 2], [2, 3], [0, 3]] {
            library.complex.insert(&pair).unwrap();
        }
        library.complex.insert(&[0, 1, 2]).unwrap();
        library
    }

    #[test]
    fn complex_figure_draws_every_vertex_edge_and_triangle() {
        let svg = draw_complex(&library(), "complex").finish();
        // 4 vertices and the landmark's rose.
        assert_eq!(svg.matches("<circle").count(), 5);
        // 4 edges given + the triangle's third edge [0, 2].
        assert_eq!(svg.matches("<line").count(), 5);
        assert_eq!(svg.matches("<polygon").count(), 1);
        assert!(svg.contains("f-vector [4, 5, 1]"));
        assert!(!super::super::png::to_png(&svg, 1.0).unwrap().is_empty());
    }

    #[test]
    fn plan_figure_colours_places_and_draws_the_trajectory() {
        let spec = ExperimentSpec::default();
        let v = Vec2::new;
        let world = World {
            seed: 3,
            boundary: vec![
                v(0.0, 0.0),
                v(6.0, 0.0),
                v(6.0, 2.0),
                v(2.0, 2.0),
                v(2.0, 6.0),
                v(0.0, 6.0),
            ],
            obstacles: Vec::new(),
            start: v(5.0, 1.0),
            goal: v(1.0, 5.0),
        };
        let shared = Arc::new(library());
        let mut agent = ComplexAgent::new(shared, &spec, ComplexParams::default()).unwrap();
        let options = EpisodeOptions {
            record_trajectory: true,
            ..EpisodeOptions::default()
        };
        let record = run_episode(&spec.nav(), &world, &mut agent, &options).unwrap();
        assert!(record.success);
        let model = agent.model().unwrap();
        let trajectory = record.trajectory.unwrap();
        let svg = draw_plan(&world, model, &trajectory, "plan").finish();
        // One rectangle per place, beyond what an empty picture has (its background).
        let base = Svg::new(WIDTH, HEIGHT).finish().matches("<rect").count();
        assert_eq!(svg.matches("<rect").count(), base + model.places().len());
        assert!(svg.contains("<polyline"));
        let png = super::super::png::to_png(&svg, 1.0).unwrap();
        if let Some(dir) = std::env::var_os("TEMPLAR_FIGURE_DIR") {
            let dir = std::path::PathBuf::from(dir);
            std::fs::write(dir.join("plan.svg"), &svg).unwrap();
            std::fs::write(dir.join("plan.png"), &png).unwrap();
            let complex = draw_complex(&library(), "complex").finish();
            let complex_png = super::super::png::to_png(&complex, 1.0).unwrap();
            std::fs::write(dir.join("complex.png"), complex_png).unwrap();
        }
    }
}
