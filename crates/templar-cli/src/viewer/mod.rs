//! The episode viewer: one self-contained HTML page (data as JSON in a `<script>` tag, drawn
//! on canvases by inlined vanilla JS) that replays several agents' traced episodes in the same
//! world side by side. No server, no network.
//!
//! Colours are the static figures': walls, free space, obstacle palette, the trajectory's blue,
//! the green start and black goal cross; landmark glyphs are Fig. 1's free-space polygons.

use serde_json::{Value, json};
use templar::context::ContextSet;
use templar_nav::episode::EpisodeRecord;
use templar_nav::trace::{Collision, Decision, Mode};
use templar_nav::world::World;
use thiserror::Error;

use crate::figures::landmarks::draw_free_space;
use crate::figures::svg::Svg;
use crate::figures::world::obstacle_colour;

/// The page template; `/*DATA*/` is replaced by the payload, `/*SCRIPT*/` by the script.
const TEMPLATE: &str = include_str!("view.html");
/// The replay script.
const SCRIPT: &str = include_str!("view.js");
/// Side of a landmark glyph, in pixels.
const GLYPH: f32 = 72.0;

/// Why a page cannot be built.
#[derive(Debug, Error)]
pub enum ViewError {
    /// An episode was run without a trace.
    #[error("episode of {agent} has no trace (run it with record_trace)")]
    NoTrace {
        /// The agent.
        agent: String,
    },
    /// No episode to show.
    #[error("no episode to view")]
    Empty,
}

/// What the page shows besides the episodes.
#[derive(Debug, Clone, Copy)]
pub struct PageInfo<'a> {
    /// The heading.
    pub title: &'a str,
    /// The agent's disc radius.
    pub agent_radius: f32,
    /// The sensor's range (ray length at range 1).
    pub max_range: f32,
}

/// One agent's traced episode, with the contexts its landmark indices refer to.
#[derive(Debug, Clone, Copy)]
pub struct Replay<'a> {
    /// The episode, run with a trace.
    pub record: &'a EpisodeRecord,
    /// The agent's library's contexts, for landmark glyphs (`None`: no library).
    pub contexts: Option<&'a ContextSet>,
}

/// Rounds to millimetres, so the page stays small.
fn r(x: f32) -> Value {
    if x.is_finite() {
        json!(((f64::from(x)) * 1000.0).round() / 1000.0)
    } else {
        Value::Null
    }
}

fn point(v: glam::Vec2) -> Value {
    json!([r(v.x), r(v.y)])
}

fn collision_code(c: Option<Collision>) -> u8 {
    match c {
        None => 0,
        Some(Collision::Wall) => 1,
        Some(Collision::OwnMove) => 2,
        Some(Collision::Struck) => 3,
    }
}

fn decision(d: &Decision) -> Value {
    let mode = match d.mode {
        Mode::Final => "final",
        Mode::Fallback => "fallback",
        Mode::Capability => "capability",
        Mode::Simplex => "simplex",
    };
    let id = d.identification.as_ref();
    json!({
        "m": mode,
        "l": id.map(|i| i.landmark),
        "d": id.map_or(Value::Null, |i| r(i.distance)),
        "f": id.map(|i| i.familiar),
        "a": d.applicable.iter().map(|a| json!([a.capability, a.predicate,
            (a.delta * 1000.0).round() / 1000.0])).collect::<Vec<_>>(),
        "c": d.chosen,
    })
}

fn episode(replay: &Replay<'_>) -> Result<Value, ViewError> {
    let record = replay.record;
    let trace = record.trace.as_ref().ok_or_else(|| ViewError::NoTrace {
        agent: record.agent.clone(),
    })?;
    let mut positions: Vec<Value> = trace.steps.iter().map(|s| point(s.position)).collect();
    positions.push(point(trace.end));
    Ok(json!({
        "name": record.agent,
        "privileged": record.privileged,
        "success": record.success,
        "steps": record.steps,
        "cap": record.step_cap,
        "optimal": record.optimal_length.map_or(Value::Null, r),
        "length": r(record.path_length),
        "error": record.path_error.map_or(Value::Null, r),
        "blocked": record.blocked_steps,
        "struck": record.struck_steps,
        "glyphs": replay.contexts.map(glyphs).unwrap_or_default(),
        "pos": positions,
        // Ranges in thousandths: integers keep 3 agents x 400 steps well under 2 MB.
        "ranges": trace.steps.iter().map(|s| s.ranges.iter()
            .map(|&x| (x.clamp(0.0, 1.0) * 1000.0).round() as u16).collect::<Vec<_>>())
            .collect::<Vec<_>>(),
        "action": trace.steps.iter().map(|s| json!([r(s.action.heading), r(s.action.speed)]))
            .collect::<Vec<_>>(),
        "hit": trace.steps.iter().map(|s| collision_code(s.collision)).collect::<Vec<_>>(),
        "decision": trace.steps.iter()
            .map(|s| s.decision.as_ref().map_or(Value::Null, decision))
            .collect::<Vec<_>>(),
    }))
}

/// Fig. 1's glyph of every landmark, as inline SVG.
fn glyphs(contexts: &ContextSet) -> Vec<String> {
    contexts
        .landmarks()
        .iter()
        .map(|landmark| {
            let mut svg = Svg::new(GLYPH, GLYPH);
            let c = GLYPH / 2.0;
            draw_free_space(&mut svg, &landmark.prototype, (c, c), c - 3.0, 1.0, 2.5);
            let doc = svg.finish();
            // Inline SVG in HTML takes no XML declaration.
            doc.find("<svg")
                .map_or(doc.clone(), |i| doc[i..].to_owned())
        })
        .collect()
}

/// The page replaying `replays` in `world`.
pub fn page(
    world: &World,
    replays: &[Replay<'_>],
    info: &PageInfo<'_>,
) -> Result<String, ViewError> {
    let agents = replays.iter().map(episode).collect::<Result<Vec<_>, _>>()?;
    // The obstacles move alike whatever the agents do (the world's own stream): the longest
    // episode's steps cover every agent's.
    let longest = replays
        .iter()
        .filter_map(|r| r.record.trace.as_ref())
        .max_by_key(|t| t.steps.len())
        .ok_or(ViewError::Empty)?;
    let mut obstacles: Vec<Value> = longest
        .steps
        .iter()
        .map(|s| Value::Array(s.obstacles.iter().map(|&c| point(c)).collect()))
        .collect();
    obstacles.push(Value::Array(
        longest.end_obstacles.iter().map(|&c| point(c)).collect(),
    ));
    let data = json!({
        "title": info.title,
        "seed": world.seed,
        "boundary": world.boundary.iter().map(|&v| point(v)).collect::<Vec<_>>(),
        "start": point(world.start),
        "goal": point(world.goal),
        "radii": world.obstacles.iter().map(|d| r(d.radius)).collect::<Vec<_>>(),
        "colours": (0..world.obstacles.len()).map(obstacle_colour).collect::<Vec<_>>(),
        "agentRadius": r(info.agent_radius),
        "maxRange": r(info.max_range),
        "obstacles": obstacles,
        "agents": agents,
    });
    // `</` inside a script element would end it; `<\/` is the same JSON string.
    let json = data.to_string().replace("</", "<\\/");
    Ok(TEMPLATE
        .replace("/*TITLE*/", &crate::figures::svg::escape(info.title))
        .replace("/*DATA*/", &json)
        .replace("/*SCRIPT*/", SCRIPT))
}
