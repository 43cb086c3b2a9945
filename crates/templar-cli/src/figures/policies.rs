//! The learned policies: one row per landmark, its prototype's polar shape, then per predicate
//! the greedy canonical action of each fine state as an arrow (a dot for wait) in a grid of the
//! landmark's fine units, North up; infeasible predicates are greyed.

use std::f32::consts::TAU;

use templar::library::CapabilityLibrary;

use super::landmarks::draw_free_space;
use super::svg::{Anchor, Style, Svg};

/// Side of one square panel.
const PANEL: f32 = 170.0;
/// Height of the title band.
const TITLE: f32 = 40.0;
/// Height of a panel's caption line.
const CAPTION: f32 = 18.0;
/// Headings of the action set (actions at or beyond it wait).
const HEADINGS: usize = 16;

/// The policy figure of `library`, captioned `title`.
pub fn draw_policies(library: &CapabilityLibrary, title: &str) -> Svg {
    let predicates = library.predicates.len();
    let rows = library.contexts.len().max(1);
    let width = (predicates + 1) as f32 * PANEL;
    let height = TITLE + rows as f32 * (PANEL + CAPTION);
    let mut svg = Svg::new(width, height);
    svg.rect(0.0, 0.0, width, height, &Style::fill("#ffffff"));
    svg.text(12.0, 26.0, 17.0, Anchor::Start, "#111111", title);
    let set = &library.capabilities;
    for (l, landmark) in library.contexts.landmarks().iter().enumerate() {
        let y0 = TITLE + l as f32 * (PANEL + CAPTION);
        // The prototype's polar shape.
        let (cx, cy, radius) = (PANEL / 2.0, y0 + CAPTION + PANEL / 2.0, PANEL * 0.4);
        svg.text(
            8.0,
            y0 + 14.0,
            12.0,
            Anchor::Start,
            "#111111",
            &format!("landmark {l}"),
        );
        svg.circle(
            cx,
            cy,
            radius,
            &Style::stroke("#bbbbbb", 0.8).with_dash("3 3"),
        );
        draw_free_space(&mut svg, &landmark.prototype, (cx, cy), radius, 1.2, 3.0);
        let units = landmark.fine.len().max(1);
        let side = (units as f32).sqrt().ceil() as usize;
        let cell = (PANEL - 16.0) / side as f32;
        for (p, name) in library.predicates.iter().enumerate() {
            let x0 = (p + 1) as f32 * PANEL;
            let capability = set.find(l, p).and_then(|id| set.get(id));
            let caption = match capability {
                Some(c) => format!("{name}: learned {:.2}", c.evaluation.learned.success_rate()),
                None => format!("{name}: infeasible"),
            };
            svg.text(
                x0 + 8.0,
                y0 + 14.0,
                11.0,
                Anchor::Start,
                "#222222",
                &caption,
            );
            let background = if capability.is_some() {
                "#f7f7f7"
            } else {
                "#dddddd"
            };
            svg.rect(
                x0 + 4.0,
                y0 + CAPTION,
                PANEL - 8.0,
                PANEL - 8.0,
                &Style::fill(background).with_stroke("#cccccc", 0.8),
            );
            let Some(c) = capability else { continue };
            for u in 0..landmark.fine.len() {
                let (gx, gy) = ((u % side) as f32, (u / side) as f32);
                let (ux, uy) = (
                    x0 + 8.0 + (gx + 0.5) * cell,
                    y0 + CAPTION + 4.0 + (gy + 0.5) * cell,
                );
                let action = c.policy.greedy(u);
                if action >= HEADINGS {
                    svg.circle(ux, uy, (cell * 0.12).max(1.0), &Style::fill("#555555"));
                    continue;
                }
                let angle = TAU * action as f32 / HEADINGS as f32;
                let half = cell * 0.38;
                let (dx, dy) = (half * angle.cos(), -half * angle.sin());
                let tip = (ux + dx, uy + dy);
                svg.line((ux - dx, uy - dy), tip, &Style::stroke("#1f5fa8", 1.2));
                // The arrow head: two short strokes back from the tip.
                for turn in [0.5f32, -0.5] {
                    let back = angle + std::f32::consts::PI + turn;
                    let h = half * 0.45;
                    svg.line(
                        tip,
                        (tip.0 + h * back.cos(), tip.1 - h * back.sin()),
                        &Style::stroke("#1f5fa8", 1.2),
                    );
                }
            }
        }
    }
    svg
}
