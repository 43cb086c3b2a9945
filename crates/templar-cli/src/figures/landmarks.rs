//! The landmark gallery (paper Fig. 1d/e): one panel per landmark context with the polar plot
//! of its prototype ranges (the free space around the agent, North up), its size, and the
//! operators that map its merged members onto it, plus its stabiliser.

use std::f32::consts::TAU;

use templar::context::ContextSet;

use super::svg::{Anchor, Style, Svg};

/// Panels per row.
const COLUMNS: usize = 4;
/// Width of one panel.
const PANEL_WIDTH: f32 = 310.0;
/// Height of one panel (plot plus three text lines).
const PANEL_HEIGHT: f32 = 270.0;
/// Radius of the plot's outer circle (range 1 = nothing within the max range).
const PLOT_RADIUS: f32 = 80.0;
/// Height of the title band.
const TITLE: f32 = 40.0;
/// Longest operator list printed before it is cut with "...".
const MAX_LABEL: usize = 50;

/// The free space around the agent that a ring of normalised `ranges` describes, as a filled
/// polygon centred on `centre` (range 1 at `radius`), with the agent as a dot.
pub(crate) fn draw_free_space(
    svg: &mut Svg,
    ranges: &[f32],
    (cx, cy): (f32, f32),
    radius: f32,
    stroke: f32,
    dot: f32,
) {
    let n = ranges.len().max(1);
    // Ray i points at 2 pi i / n counter-clockwise from East; SVG's y axis points down.
    let outline: Vec<(f32, f32)> = ranges
        .iter()
        .enumerate()
        .map(|(k, &r)| {
            let angle = TAU * k as f32 / n as f32;
            let r = r.clamp(0.0, 1.0) * radius;
            (cx + r * angle.cos(), cy - r * angle.sin())
        })
        .collect();
    svg.polygon(
        &outline,
        &Style::fill("#4c9be8")
            .with_fill_opacity(0.35)
            .with_stroke("#1f5fa8", stroke),
    );
    svg.circle(cx, cy, dot, &Style::fill("#d62728"));
}

fn shorten(text: String) -> String {
    if text.chars().count() <= MAX_LABEL {
        return text;
    }
    let cut: String = text.chars().take(MAX_LABEL - 3).collect();
    format!("{cut}...")
}

/// The gallery of `contexts`, captioned `title`.
pub fn draw_landmarks(contexts: &ContextSet, title: &str) -> Svg {
    let count = contexts.len().max(1);
    let columns = count.min(COLUMNS);
    let rows = count.div_ceil(COLUMNS);
    let width = columns as f32 * PANEL_WIDTH;
    let height = TITLE + rows as f32 * PANEL_HEIGHT;
    let mut svg = Svg::new(width, height);
    svg.rect(0.0, 0.0, width, height, &Style::fill("#ffffff"));
    svg.text(12.0, 26.0, 17.0, Anchor::Start, "#111111", title);
    let group = contexts.group();
    let name = |g: usize| group.name(g).unwrap_or("?").to_owned();
    for (i, landmark) in contexts.landmarks().iter().enumerate() {
        let x0 = (i % COLUMNS) as f32 * PANEL_WIDTH;
        let y0 = TITLE + (i / COLUMNS) as f32 * PANEL_HEIGHT;
        let (cx, cy) = (x0 + PANEL_WIDTH / 2.0, y0 + 24.0 + PLOT_RADIUS + 10.0);
        svg.rect(
            x0 + 4.0,
            y0 + 4.0,
            PANEL_WIDTH - 8.0,
            PANEL_HEIGHT - 8.0,
            &Style::stroke("#cccccc", 1.0),
        );
        svg.text(
            x0 + 12.0,
            y0 + 22.0,
            14.0,
            Anchor::Start,
            "#111111",
            &format!("landmark {i}"),
        );
        // Range rings at half and full range, and the compass axes.
        for r in [0.5, 1.0] {
            svg.circle(
                cx,
                cy,
                r * PLOT_RADIUS,
                &Style::stroke("#bbbbbb", 0.8).with_dash("3 3"),
            );
        }
        svg.line(
            (cx - PLOT_RADIUS, cy),
            (cx + PLOT_RADIUS, cy),
            &Style::stroke("#dddddd", 0.8),
        );
        svg.line(
            (cx, cy - PLOT_RADIUS),
            (cx, cy + PLOT_RADIUS),
            &Style::stroke("#dddddd", 0.8),
        );
        svg.text(
            cx,
            cy - PLOT_RADIUS - 3.0,
            10.0,
            Anchor::Middle,
            "#777777",
            "N",
        );
        svg.text(
            cx + PLOT_RADIUS + 3.0,
            cy + 4.0,
            10.0,
            Anchor::Start,
            "#777777",
            "E",
        );
        draw_free_space(
            &mut svg,
            &landmark.prototype,
            (cx, cy),
            PLOT_RADIUS,
            1.5,
            4.0,
        );
        let units = landmark.fine.len();
        let text_y = cy + PLOT_RADIUS + 22.0;
        svg.text(
            x0 + 12.0,
            text_y,
            11.0,
            Anchor::Start,
            "#222222",
            &format!(
                "{units} units, {} observations, {} member(s)",
                landmark.samples,
                landmark.members.len()
            ),
        );
        let operators: Vec<String> = landmark.members.iter().map(|m| name(m.operator)).collect();
        svg.text(
            x0 + 12.0,
            text_y + 16.0,
            11.0,
            Anchor::Start,
            "#222222",
            &shorten(format!("operators: {}", operators.join(", "))),
        );
        let stabiliser: Vec<String> = landmark.stabiliser.iter().map(|&g| name(g)).collect();
        svg.text(
            x0 + 12.0,
            text_y + 32.0,
            11.0,
            Anchor::Start,
            "#222222",
            &shorten(format!("stabiliser: {}", stabiliser.join(", "))),
        );
    }
    svg
}

#[cfg(test)]
mod tests {
    use super::*;
    use templar::context::RawLandmark;
    use templar::symmetry::SymmetryGroup;

    #[test]
    fn one_panel_per_landmark_with_its_operators() {
        let raw = |x: f32, samples| RawLandmark {
            prototype: vec![x; 8],
            fine: vec![vec![x; 8]],
            units: vec![0],
            samples,
        };
        let contexts = ContextSet::build(
            vec![raw(0.2, 5), raw(0.9, 3)],
            SymmetryGroup::trivial(8, 1, 1),
            0.1,
        )
        .unwrap();
        let doc = draw_landmarks(&contexts, "gallery").finish();
        assert_eq!(doc.matches("landmark ").count(), 2);
        assert_eq!(doc.matches("<polygon").count(), 2);
        assert!(doc.contains("operators: "), "{doc}");
        assert!(doc.contains("5 observations"));
    }
}
