//! `templar explore`, `templar contexts` and `templar show` end to end, in a temp directory.

use std::path::Path;
use std::process::{Command, Output};

const SMALL: &str = "[explore]\nworlds = 8\nsteps = 150\n[gng]\nmax_nodes = 80\nlambda = 100\n\
eps_b = 0.05\neps_n = 0.0006\nmax_edge_age = 50\nalpha = 0.5\nerror_decay = 0.995\nmax_epochs = 10\n";

fn templar(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_templar"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("the templar binary runs")
}

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

#[test]
fn contexts_file_is_shown_back_identically_and_not_overwritten() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("small.toml"), SMALL).unwrap();
    let args = [
        "contexts",
        "--config",
        "small.toml",
        "--seed",
        "3",
        "--out",
        "c.json",
    ];
    let made = templar(dir.path(), &args);
    assert!(made.status.success(), "{}", text(&made.stderr));
    let summary = text(&made.stdout);
    assert!(summary.contains("1200 observations"), "{summary}");
    assert!(summary.contains("gng: 80 nodes"), "{summary}");
    assert!(
        summary.contains("landmark 1:"),
        "at least two landmarks: {summary}"
    );
    for figure in ["landmarks.svg", "landmarks.png"] {
        assert!(dir.path().join(figure).exists(), "{figure}");
    }
    let shown = templar(dir.path(), &["show", "c.json"]);
    assert!(shown.status.success(), "{}", text(&shown.stderr));
    assert_eq!(text(&shown.stdout), summary);

    let before = std::fs::read(dir.path().join("c.json")).unwrap();
    let again = templar(dir.path(), &args);
    assert_eq!(again.status.code(), Some(1));
    assert!(
        text(&again.stderr).contains("--force"),
        "{}",
        text(&again.stderr)
    );
    assert_eq!(std::fs::read(dir.path().join("c.json")).unwrap(), before);
    let mut forced = args.to_vec();
    forced.push("--force");
    assert!(templar(dir.path(), &forced).status.success());
    // Same seed, same file, byte for byte.
    assert_eq!(std::fs::read(dir.path().join("c.json")).unwrap(), before);
}

#[test]
fn show_rejects_unknown_kinds_and_versions() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("a.json"),
        r#"{"kind": "frob", "schema_version": 1}"#,
    )
    .unwrap();
    std::fs::write(
        dir.path().join("b.json"),
        r#"{"kind": "contexts", "schema_version": 7}"#,
    )
    .unwrap();
    let out = templar(dir.path(), &["show", "a.json"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(
        text(&out.stderr).contains("unknown kind \"frob\""),
        "{}",
        text(&out.stderr)
    );
    let out = templar(dir.path(), &["show", "b.json"]);
    assert!(
        text(&out.stderr).contains("schema version 7"),
        "{}",
        text(&out.stderr)
    );
}

#[test]
fn explore_writes_a_numpy_file() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("small.toml"), SMALL).unwrap();
    let out = templar(
        dir.path(),
        &["explore", "--config", "small.toml", "--out", "o.npy"],
    );
    assert!(out.status.success(), "{}", text(&out.stderr));
    let bytes = std::fs::read(dir.path().join("o.npy")).unwrap();
    assert_eq!(&bytes[..8], b"\x93NUMPY\x01\x00");
    assert!(text(&bytes[..128]).contains("'shape': (1200, 32)"));
    let out = templar(
        dir.path(),
        &["explore", "--config", "small.toml", "--out", "o.txt"],
    );
    assert_eq!(out.status.code(), Some(2));
}
