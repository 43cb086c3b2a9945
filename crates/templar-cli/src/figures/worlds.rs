//! Fig. 4: a grid of sample test worlds, each drawn by [`super::world::draw_world`] (walls,
//! obstacles with their motion traces, the agent's trajectory, start and goal).

use glam::Vec2;
use templar_nav::episode::EpisodeRecord;
use templar_nav::world::World;

use super::svg::escape;
use super::world::{WorldLayers, draw_world};

/// Panels per row.
pub const COLUMNS: usize = 3;
/// Each panel is the single-world figure scaled by this.
const PANEL_SCALE: f32 = 0.6;
/// Height of the grid's title band.
const TITLE: f32 = 36.0;

/// One panel: a world and the episode drawn in it.
#[derive(Debug, Clone)]
pub struct Panel {
    /// The world.
    pub world: World,
    /// The episode, with trajectory and obstacle traces recorded.
    pub record: EpisodeRecord,
}

/// The inner markup of an SVG document (between the root element's tags).
fn inner(document: &str) -> &str {
    let body = document
        .find("<svg")
        .and_then(|i| document[i..].find('>').map(|j| i + j + 1))
        .map_or(document, |start| &document[start..]);
    body.rfind("</svg>").map_or(body, |end| &body[..end])
}

fn panel_svg(panel: &Panel) -> (String, f32, f32) {
    let r = &panel.record;
    let traces = r.obstacle_traces.clone().unwrap_or_default();
    let now: Vec<Vec2> = traces.iter().filter_map(|t| t.last().copied()).collect();
    let error = r.path_error.map_or_else(
        || "failed".to_owned(),
        |e| format!("error {:.1}%", 100.0 * e),
    );
    let layers = WorldLayers {
        obstacle_traces: &traces,
        obstacles_now: (now.len() == panel.world.obstacles.len()).then_some(now.as_slice()),
        trajectory: r.trajectory.as_deref(),
        title: format!("{} in world {}", r.agent, panel.world.seed),
        subtitle: format!(
            "{} steps, L {:.2} m, L* {}, {}, {} collisions",
            r.steps,
            r.path_length,
            r.optimal_length
                .map_or_else(|| "n/a".to_owned(), |l| format!("{l:.2} m")),
            error,
            r.collisions
        ),
    };
    let figure = draw_world(&panel.world, &layers);
    (
        inner(&figure.finish()).to_owned(),
        figure.width(),
        figure.height(),
    )
}

/// The grid as one SVG document: each panel a nested `<svg>` with its own coordinates.
pub fn draw_worlds(panels: &[Panel], title: &str) -> String {
    let drawn: Vec<(String, f32, f32)> = panels.iter().map(panel_svg).collect();
    let (w, h) = drawn.first().map_or((640.0, 560.0), |(_, w, h)| (*w, *h));
    let (pw, ph) = (w * PANEL_SCALE, h * PANEL_SCALE);
    let rows = panels.len().div_ceil(COLUMNS).max(1);
    let columns = panels.len().clamp(1, COLUMNS);
    let width = pw * columns as f32;
    let height = TITLE + ph * rows as f32;
    let mut out = format!(
        concat!(
            r#"<?xml version="1.0" encoding="UTF-8"?>"#,
            "\n",
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w:.0}" height="{h:.0}" viewBox="0 0 {w:.0} {h:.0}">"#,
            "\n",
            r#"<rect x="0" y="0" width="{w:.0}" height="{h:.0}" fill="white"/>"#,
            "\n",
            r#"<text x="{cx:.0}" y="24" font-family="DejaVu Sans" font-size="16" text-anchor="middle" fill="black">{title}</text>"#,
            "\n"
        ),
        w = width,
        h = height,
        cx = width / 2.0,
        title = escape(title)
    );
    for (i, (body, w, h)) in drawn.iter().enumerate() {
        let x = pw * (i % COLUMNS) as f32;
        let y = TITLE + ph * (i / COLUMNS) as f32;
        out.push_str(&format!(
            "<svg x=\"{x:.1}\" y=\"{y:.1}\" width=\"{pw:.1}\" height=\"{ph:.1}\" viewBox=\"0 0 {w:.1} {h:.1}\">\n{body}</svg>\n"
        ));
    }
    out.push_str("</svg>\n");
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inner_strips_the_root_element() {
        let doc = "<?xml version=\"1.0\"?>\n<svg a=\"1\">\n<rect/>\n</svg>\n";
        assert_eq!(inner(doc), "\n<rect/>\n");
    }

    #[test]
    fn an_empty_grid_is_still_a_document() {
        let doc = draw_worlds(&[], "none");
        assert!(doc.starts_with("<?xml") && doc.trim_end().ends_with("</svg>"));
        assert!(doc.contains(">none</text>"));
    }
}
