//! `templar reproduce` end to end in a fresh folder: every artefact, every summary key.
//!
//! The run is the smallest whole pipeline (`tiny.toml`), not `--quick`: the same stages and
//! artefacts at about a quarter of the CPU.

use std::process::Command;

/// The spec of the run, and its number of test worlds.
const TINY: &str = include_str!("tiny.toml");
const WORLDS: u64 = 12;

const ARTEFACTS: &[&str] = &[
    "contexts.json",
    "library.json",
    "episodes.jsonl",
    "timings.json",
    "summary.json",
    "fig1-landmarks.svg",
    "fig1-landmarks.png",
    "fig4-worlds.svg",
    "fig4-worlds.png",
    "fig5-histogram.svg",
    "fig5-histogram.png",
    "report.html",
];

const AGENT_KEYS: &[&str] = &[
    "episodes",
    "success_rate",
    "success_rate_ci",
    "collision_free_rate",
    "no_blocked_move_rate",
    "no_blocked_move_rate_ci",
    "mean_struck_steps",
    "mean_wall_steps",
    "mean_obstacle_steps",
    "collision_free_rate_avoidable",
    "collision_free_rate_avoidable_ci",
    "mean_contacts",
    "mean_contacts_ci",
    "mean_min_clearance",
    "mean_min_clearance_ci",
    "mean_time_to_goal",
    "mean_time_to_goal_ci",
    "median_path_error",
    "mean_path_error",
    "p90_path_error",
    "mean_steps",
    "mean_decision_us",
    "unfamiliar_rate",
];

#[test]
fn reproduce_writes_every_artefact_and_summary_key() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let config = dir.path().join("tiny.toml");
    std::fs::write(&config, TINY).unwrap();
    let output = Command::new(env!("CARGO_BIN_EXE_templar"))
        .arg("--config")
        .arg(&config)
        .args(["reproduce", "--quiet", "--seed", "3", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    for name in ARTEFACTS {
        let path = out.join(name);
        let len = std::fs::metadata(&path).map(|m| m.len()).unwrap_or(0);
        assert!(len > 0, "{name} missing or empty");
    }
    let png = std::fs::read(out.join("fig5-histogram.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");

    let text = std::fs::read_to_string(out.join("summary.json")).unwrap();
    let summary: serde_json::Value = serde_json::from_str(&text).unwrap();
    for key in [
        "agents",
        "gng",
        "landmarks",
        "capabilities",
        "stage_seconds",
        "spec",
        "seed",
        "version",
        "paper",
    ] {
        assert!(summary.get(key).is_some(), "summary.json lacks {key}");
    }
    for key in ["nodes", "edges", "quantisation_error"] {
        assert!(summary["gng"][key].is_number(), "gng.{key}");
    }
    assert_eq!(summary["seed"], 3);
    assert!(
        summary["avoidable_worlds"].is_number(),
        "the oracle* reports avoidable worlds"
    );
    assert_eq!(summary["paper"]["landmarks"], 9);
    let agents = summary["agents"].as_object().unwrap();
    for name in [
        "optimal",
        "oracle",
        "capability",
        "dwa",
        "potential-field",
        "orca",
        "replan",
    ] {
        let row = agents.get(name).unwrap_or_else(|| panic!("no row {name}"));
        for key in AGENT_KEYS {
            assert!(row.get(*key).is_some(), "agents.{name}.{key}");
        }
        assert_eq!(row["episodes"], WORLDS, "{name}");
    }
    // Each agent with the learned contact predicate, a learned row next to its agent.
    let order: Vec<&str> = summary["agent_order"]
        .as_array()
        .unwrap()
        .iter()
        .map(|n| n.as_str().unwrap())
        .collect();
    for inner in ["capability", "complex"] {
        let variant = format!("{inner}+contact");
        let at = order.iter().position(|&n| n == inner).unwrap();
        assert_eq!(order.get(at + 1), Some(&variant.as_str()), "{order:?}");
        assert_eq!(agents[&variant]["episodes"], WORLDS);
        assert_eq!(agents[&variant]["privileged"], false);
    }
    let library: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("library.json")).unwrap()).unwrap();
    assert!(library["extensions"]["contact"]["moving"]["trials"].is_array());
    assert!(summary["stage_seconds"]["contact"].is_number());
    for stage in [
        "explore",
        "gng",
        "capabilities",
        "robustness",
        "evaluate",
        "total",
    ] {
        assert!(summary["stage_seconds"][stage].is_number(), "stage {stage}");
    }
    // One line per (world, agent), nothing machine-dependent in it.
    let episodes = std::fs::read_to_string(out.join("episodes.jsonl")).unwrap();
    assert_eq!(episodes.lines().count(), WORLDS as usize * agents.len());
    assert!(!episodes.contains("_us"));
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(html.contains("<svg") && html.contains("fig5-histogram.svg"));
    assert!(
        !html.contains("src=\"http"),
        "report must not load anything"
    );
    // The report links a viewer of every agent in each Fig. 4 world, and each agent's 10 worst
    // episodes; every link points at a written page.
    let viewers: Vec<String> = std::fs::read_dir(out.join("viewer"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert!(
        viewers.iter().any(|n| n.starts_with("world-")),
        "{viewers:?}"
    );
    let worst = |agent: &str| {
        viewers
            .iter()
            .filter(|n| n.starts_with(&format!("worst-{agent}-")))
            .count()
    };
    assert_eq!(worst("complex"), 10, "{viewers:?}");
    assert_eq!(worst("orca"), 10, "{viewers:?}");
    for name in &viewers {
        assert!(
            html.contains(&format!("href=\"viewer/{name}\"")),
            "{name} not linked"
        );
    }
    // Fig. 5's bins link to the list of their episodes, one section per non-empty bin, and
    // every bin reaches at least one viewer that exists.
    let svg = std::fs::read_to_string(out.join("fig5-histogram.svg")).unwrap();
    let bins = std::fs::read_to_string(out.join("fig5-bins.html")).unwrap();
    let link = "href=\"fig5-bins.html#";
    let anchors: Vec<&str> = svg
        .match_indices(link)
        .map(|(i, _)| {
            let rest = &svg[i + link.len()..];
            &rest[..rest.find('"').unwrap()]
        })
        .collect();
    assert!(anchors.len() >= 7, "{} bin links", anchors.len());
    for anchor in &anchors {
        assert!(
            bins.contains(&format!("<section id=\"{anchor}\">")),
            "no section {anchor}"
        );
    }
    let sections: Vec<&str> = bins.split("<section id=").skip(1).collect();
    assert_eq!(sections.len(), anchors.len());
    for section in sections {
        let page = section
            .split("href=\"viewer/")
            .nth(1)
            .unwrap_or_else(|| panic!("a bin without a viewer: {section:.200}"));
        let page = &page[..page.find('"').unwrap()];
        assert!(viewers.iter().any(|v| v == page), "{page} not written");
    }
    assert!(html.contains("href=\"fig5-bins.html\""));

    // A second run refuses to overwrite the library without --force.
    let again = Command::new(env!("CARGO_BIN_EXE_templar"))
        .args(["reproduce", "--quick", "--quiet", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(!again.status.success());
    assert!(String::from_utf8_lossy(&again.stderr).contains("--force"));
}

/// The files of `dir` (name, bytes), sorted.
fn snapshot(dir: &std::path::Path) -> Vec<(String, Vec<u8>)> {
    let mut files: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .map(|e| {
            (
                e.file_name().to_string_lossy().into_owned(),
                std::fs::read(e.path()).unwrap(),
            )
        })
        .collect();
    files.sort();
    files
}

/// A `reproduce --force` killed mid-run leaves the previous run's folder exactly as it was:
/// the new run writes into a staging folder beside it, swapped in only at the end (the swap
/// itself is one atomic exchange, tested in `output.rs`).
#[test]
fn a_killed_reproduce_leaves_the_old_folder_whole() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    std::fs::create_dir(&out).unwrap();
    for name in [
        "summary.json",
        "library.json",
        "report.html",
        "fig5-histogram.svg",
    ] {
        std::fs::write(out.join(name), format!("the old {name}")).unwrap();
    }
    let old = snapshot(&out);
    let mut child = Command::new(env!("CARGO_BIN_EXE_templar"))
        .args(["reproduce", "--quick", "--quiet", "--force", "--out"])
        .arg(&out)
        .spawn()
        .unwrap();
    let staging = dir
        .path()
        .join(format!(".run.templar-staging-{}", child.id()));
    let clock = std::time::Instant::now();
    while !staging.is_dir() && clock.elapsed().as_secs() < 20 {
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    assert!(
        staging.is_dir(),
        "the run writes into {}",
        staging.display()
    );
    child.kill().unwrap();
    child.wait().unwrap();
    assert_eq!(snapshot(&out), old, "the old folder changed");
}
