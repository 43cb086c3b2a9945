//! The real `templar` binary, run in a fresh temporary directory.

use std::path::Path;
use std::process::{Command, Output};

fn templar(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_templar"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("the templar binary runs")
}

fn stdout(out: &Output) -> String {
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

fn assert_ok(out: &Output) {
    assert!(
        out.status.success(),
        "exit {:?}\nstdout: {}\nstderr: {}",
        out.status.code(),
        stdout(out),
        stderr(out)
    );
}

#[test]
fn world_writes_svg_and_png() {
    let dir = tempfile::tempdir().unwrap();
    let out = templar(
        dir.path(),
        &["world", "--seed", "4", "--svg", "w.svg", "--png", "w.png"],
    );
    assert_ok(&out);
    let line = stdout(&out);
    assert!(line.starts_with("world "), "{line}");
    assert!(line.contains("obstacles") && line.contains("L*"), "{line}");

    let svg = std::fs::read_to_string(dir.path().join("w.svg")).unwrap();
    assert!(svg.starts_with("<?xml") || svg.starts_with("<svg"));
    assert!(svg.contains("<polygon"), "the walls are drawn");
    assert!(svg.trim_end().ends_with("</svg>"));

    let png = std::fs::read(dir.path().join("w.png")).unwrap();
    assert!(png.len() > 1000, "PNG of {} bytes", png.len());
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
}

#[test]
fn world_writes_valid_geojson() {
    let dir = tempfile::tempdir().unwrap();
    let out = templar(
        dir.path(),
        &["world", "--seed", "9", "--geojson", "w.geojson"],
    );
    assert_ok(&out);
    let text = std::fs::read_to_string(dir.path().join("w.geojson")).unwrap();
    let doc: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(doc["type"], "FeatureCollection");
    let features = doc["features"].as_array().unwrap();
    let polygons: Vec<_> = features
        .iter()
        .filter(|f| f["geometry"]["type"] == "Polygon")
        .collect();
    assert_eq!(polygons.len(), 1, "one boundary polygon");
    let ring = polygons[0]["geometry"]["coordinates"][0]
        .as_array()
        .unwrap();
    // RFC 7946: a closed ring repeats its first position last.
    assert_eq!(ring.first(), ring.last());
    let vertices = ring.len() - 1;
    assert!((4..=12).contains(&vertices), "{vertices} boundary vertices");
    let obstacles = features
        .iter()
        .filter(|f| f["properties"]["kind"] == "obstacle")
        .count();
    assert!((10..=15).contains(&obstacles), "{obstacles} obstacles");
    for kind in ["start", "goal"] {
        assert_eq!(
            features
                .iter()
                .filter(|f| f["properties"]["kind"] == kind)
                .count(),
            1,
            "one {kind}"
        );
    }
}

#[test]
fn world_json_is_in_the_paper_ranges_and_deterministic() {
    let dir = tempfile::tempdir().unwrap();
    let first = templar(dir.path(), &["world", "--seed", "11", "--json"]);
    assert_ok(&first);
    let second = templar(dir.path(), &["--json", "world", "--seed", "11"]);
    assert_ok(&second);
    assert_eq!(stdout(&first), stdout(&second), "same seed, same world");

    let summary: serde_json::Value = serde_json::from_str(&stdout(&first)).unwrap();
    let sides = summary["sides"].as_u64().unwrap();
    assert!((4..=12).contains(&sides), "{summary}");
    let obstacles = summary["obstacles"].as_u64().unwrap();
    assert!((10..=15).contains(&obstacles), "{summary}");
    let straight = summary["straight_distance"].as_f64().unwrap();
    let optimal = summary["optimal_length"].as_f64().unwrap();
    assert!(
        optimal >= straight - 1e-3,
        "L* {optimal} < straight {straight}"
    );
}

#[test]
fn out_of_range_config_field_is_a_usage_error_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("bad.toml"), "[sensors]\nrays = 30\n").unwrap();
    let out = templar(dir.path(), &["world", "--config", "bad.toml"]);
    assert_eq!(out.status.code(), Some(2), "stderr: {}", stderr(&out));
    let err = stderr(&out);
    assert!(err.starts_with("templar: error: "), "{err}");
    assert!(
        err.contains("bad.toml") && err.contains("sensors.rays"),
        "{err}"
    );
    assert_eq!(err.trim_end().lines().count(), 1, "one line: {err}");
}

#[test]
fn unknown_config_field_names_it_and_its_line() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("c.toml"), "[world]\nsidez = 3\n").unwrap();
    let out = templar(dir.path(), &["world", "--config", "c.toml"]);
    assert_eq!(out.status.code(), Some(2));
    let err = stderr(&out);
    assert!(err.contains("sidez") && err.contains("line 2"), "{err}");
}

#[test]
fn missing_config_file_is_a_usage_error() {
    let dir = tempfile::tempdir().unwrap();
    let out = templar(dir.path(), &["world", "--config", "nope.toml"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("nope.toml"), "{}", stderr(&out));
}

#[test]
fn unwritable_output_is_a_runtime_error() {
    let dir = tempfile::tempdir().unwrap();
    let out = templar(dir.path(), &["world", "--svg", "no/such/dir/w.svg"]);
    assert_eq!(out.status.code(), Some(1), "stderr: {}", stderr(&out));
    assert!(stderr(&out).contains("no/such/dir"), "{}", stderr(&out));
}

#[test]
fn quiet_prints_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out = templar(dir.path(), &["world", "--quiet"]);
    assert_ok(&out);
    assert_eq!(stdout(&out), "");
}

#[test]
fn episode_replan_succeeds_and_draws() {
    let dir = tempfile::tempdir().unwrap();
    let out = templar(
        dir.path(),
        &[
            "episode", "--agent", "replan", "--seed", "3", "--png", "e.png", "--json",
        ],
    );
    assert_ok(&out);
    let summary: serde_json::Value = serde_json::from_str(&stdout(&out)).unwrap();
    assert_eq!(summary["agent"], "replan");
    assert_eq!(summary["success"], true, "{summary}");
    let length = summary["length"].as_f64().unwrap();
    let optimal = summary["optimal_length"].as_f64().unwrap();
    assert!(length >= optimal * 0.98, "L {length} below L* {optimal}");
    let png = std::fs::read(dir.path().join("e.png")).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
}

#[test]
fn episode_text_output_says_success() {
    let dir = tempfile::tempdir().unwrap();
    let out = templar(dir.path(), &["episode", "--agent", "replan", "--seed", "3"]);
    assert_ok(&out);
    assert!(stdout(&out).contains("success true"), "{}", stdout(&out));
}

#[test]
fn unknown_agent_lists_known_agents() {
    let dir = tempfile::tempdir().unwrap();
    let out = templar(dir.path(), &["episode", "--agent", "teleport"]);
    assert_eq!(out.status.code(), Some(2));
    let err = stderr(&out);
    assert!(err.contains("teleport") && err.contains("replan"), "{err}");
}

#[test]
fn exported_world_runs_again_from_its_file() {
    let dir = tempfile::tempdir().unwrap();
    assert_ok(&templar(
        dir.path(),
        &["world", "--seed", "3", "--geojson", "w.geojson"],
    ));
    let generated = templar(dir.path(), &["episode", "--agent", "replan", "--seed", "3"]);
    let loaded = templar(
        dir.path(),
        &["episode", "--agent", "replan", "--world", "w.geojson"],
    );
    assert_ok(&loaded);
    // Same world, same seed (from the file): the same episode, to the printed digit.
    assert_eq!(stdout(&generated), stdout(&loaded));
}

#[test]
fn self_intersecting_world_file_is_rejected_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    assert_ok(&templar(
        dir.path(),
        &["world", "--seed", "3", "--geojson", "w.geojson"],
    ));
    let path = dir.path().join("w.geojson");
    let mut doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    // Swap two consecutive vertices of the boundary: the ring then crosses itself (bow tie).
    let ring = doc["features"][0]["geometry"]["coordinates"][0]
        .as_array_mut()
        .unwrap();
    ring.swap(1, 2);
    std::fs::write(&path, doc.to_string()).unwrap();
    let out = templar(
        dir.path(),
        &["episode", "--agent", "replan", "--world", "w.geojson"],
    );
    assert_eq!(out.status.code(), Some(2), "stderr: {}", stderr(&out));
    let err = stderr(&out);
    assert!(err.contains("w.geojson"), "{err}");
    assert!(
        err.contains("self-intersecting") || err.contains("clockwise"),
        "{err}"
    );
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
}

#[test]
fn command_line_mistake_is_one_usage_line() {
    let dir = tempfile::tempdir().unwrap();
    let out = templar(dir.path(), &["world", "--seed", "minus-one"]);
    assert_eq!(out.status.code(), Some(2));
    let err = stderr(&out);
    assert!(
        err.starts_with("templar: error: ") && err.contains("--seed"),
        "{err}"
    );
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
}

#[test]
fn help_succeeds_and_lists_the_subcommands() {
    let dir = tempfile::tempdir().unwrap();
    let out = templar(dir.path(), &["--help"]);
    assert_ok(&out);
    let help = stdout(&out);
    assert!(help.contains("world") && help.contains("episode"), "{help}");
}
