//! `templar view` in a real browser: Debian's headless chromium loads the page, the slider and
//! play are driven through the page's `#t=K` / `#play` fragment (which dispatch the slider's
//! input event and press the play button), and the DOM shows the trace's step.
//!
//! Needs `chromium` on the PATH (`.ci/run` installs it). Without it the test says so and
//! passes, unless `TEMPLAR_BROWSER_TESTS=1` (set by `.ci/run`), where a missing browser fails.

use std::path::{Path, PathBuf};
use std::process::Command;

use serde_json::Value;

fn templar(args: &[&str]) {
    let out = Command::new(env!("CARGO_BIN_EXE_templar"))
        .args(args)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "templar {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

fn chromium() -> Option<PathBuf> {
    let found = ["chromium", "chromium-browser"].iter().find_map(|name| {
        Command::new("which")
            .arg(name)
            .output()
            .ok()
            .filter(|o| o.status.success())
            .map(|o| PathBuf::from(String::from_utf8_lossy(&o.stdout).trim()))
    });
    if found.is_none() {
        assert!(
            std::env::var_os("TEMPLAR_BROWSER_TESTS").is_none(),
            "TEMPLAR_BROWSER_TESTS is set but chromium is not installed"
        );
        eprintln!("viewer_browser: SKIPPED, chromium is not installed (apt-get install chromium)");
    }
    found
}

/// The DOM after `budget_ms` of virtual time, and chromium's log.
fn dump_dom(browser: &Path, page: &Path, fragment: &str, budget_ms: u32) -> (String, String) {
    let profile = tempfile::tempdir().unwrap();
    let url = format!("file://{}#{fragment}", page.display());
    let out = Command::new(browser)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--no-first-run",
            "--enable-logging=stderr",
            "--v=0",
            "--window-size=1280,800",
        ])
        .arg(format!("--user-data-dir={}", profile.path().display()))
        .arg(format!("--virtual-time-budget={budget_ms}"))
        .arg("--dump-dom")
        .arg(&url)
        .output()
        .unwrap();
    assert!(out.status.success(), "chromium failed on {url}");
    (
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// The value of attribute `name` in the first tag holding `marker`.
fn attribute(dom: &str, marker: &str, name: &str) -> String {
    let at = dom
        .find(marker)
        .unwrap_or_else(|| panic!("{marker} not in the DOM"));
    let tag_start = dom[..=at].rfind('<').unwrap();
    let tag = &dom[tag_start..tag_start + dom[tag_start..].find('>').unwrap()];
    let key = format!("{name}=\"");
    let from = tag
        .find(&key)
        .unwrap_or_else(|| panic!("no {name} in {tag}"))
        + key.len();
    tag[from..from + tag[from..].find('"').unwrap()].to_owned()
}

/// The page's embedded trace data.
fn trace_data(html: &str) -> Value {
    let open = r#"<script id="trace-data" type="application/json">"#;
    let from = html.find(open).unwrap() + open.len();
    let to = from + html[from..].find("</script>").unwrap();
    serde_json::from_str(&html[from..to]).unwrap()
}

fn no_errors(dom: &str, log: &str) {
    assert!(!dom.contains("data-errors"), "uncaught errors: {dom:.2000}");
    for line in log.lines() {
        assert!(
            !(line.contains("CONSOLE") || line.contains("Uncaught")),
            "console: {line}"
        );
    }
}

/// A real library, small and committed: the fuzzing seed of the library loader (4 training
/// worlds, 30 GNG nodes; trained by `templar train`, see fuzz/corpus). Training one here took
/// 8-14 s; loading this one takes milliseconds, and its complex agent identifies landmarks and
/// chooses capabilities as a full library's does (checked below).
fn tiny_library() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fuzz/corpus/library/seed-tiny-library.json")
}

#[test]
fn the_viewer_shows_the_trace_in_chromium() {
    let Some(browser) = chromium() else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let library = tiny_library();
    let page = dir.path().join("view.html");
    let (library_s, page_s) = (library.to_str().unwrap(), page.to_str().unwrap());
    templar(&[
        "view",
        "--quiet",
        "--library",
        library_s,
        "--world-seed",
        "5",
        "--agents",
        "complex,dwa,orca",
        "--out",
        page_s,
    ]);
    let html = std::fs::read_to_string(&page).unwrap();
    assert!(html.len() < 2_000_000, "{} bytes", html.len());
    // Nothing is loaded: no external source, link or request (the glyphs' SVG namespace is
    // an identifier, not a load).
    for load in [
        "src=\"http",
        "href=\"http",
        "fetch(",
        "XMLHttpRequest",
        "<link",
    ] {
        assert!(!html.contains(load), "the page loads something: {load}");
    }
    let data = trace_data(&html);
    let complex = &data["agents"][0];
    assert_eq!(complex["name"], "complex");
    // A step where the complex agent identified a landmark and executed capabilities.
    let decisions = complex["decision"].as_array().unwrap();
    let k = decisions
        .iter()
        .position(|d| d["l"].is_u64() && !d["c"].as_array().unwrap().is_empty())
        .expect("the complex agent chose a capability at some step")
        .max(3.min(decisions.len() - 1));
    let d = &decisions[k];

    // The two page loads are independent: run both browsers at once.
    let fragment = format!("t={k}");
    let ((dom, log), (play_dom, play_log)) = std::thread::scope(|scope| {
        let play = scope.spawn(|| dump_dom(&browser, &page, "play", 1500));
        let step = dump_dom(&browser, &page, &fragment, 200);
        (step, play.join().expect("the play run does not panic"))
    });
    no_errors(&dom, &log);
    let panel = r#"data-agent="complex""#;
    assert_eq!(attribute(&dom, panel, "data-step"), k.to_string());
    let x: f64 = attribute(&dom, panel, "data-x").parse().unwrap();
    let y: f64 = attribute(&dom, panel, "data-y").parse().unwrap();
    let pos = &complex["pos"][k];
    assert!(
        (x - pos[0].as_f64().unwrap()).abs() < 1e-9,
        "x {x} vs {pos}"
    );
    assert!(
        (y - pos[1].as_f64().unwrap()).abs() < 1e-9,
        "y {y} vs {pos}"
    );
    assert_eq!(attribute(&dom, panel, "data-landmark"), d["l"].to_string());
    let chosen: Vec<String> = d["c"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c.to_string())
        .collect();
    assert_eq!(attribute(&dom, panel, "data-chosen"), chosen.join(","));
    // The text shown, not only the attribute.
    assert!(
        dom.contains(&format!(r#"<b class="landmark">{}</b>"#, d["l"])),
        "landmark {} not shown",
        d["l"]
    );
    // Baselines explain nothing, and say so.
    assert_eq!(attribute(&dom, r#"data-agent="dwa""#, "data-landmark"), "");

    // Play from step 0 advances time (10 steps per second of virtual time at 1x).
    no_errors(&play_dom, &play_log);
    let step: usize = attribute(&play_dom, "<body", "data-step").parse().unwrap();
    assert!(step >= 5, "play advanced to step {step} only");
}
