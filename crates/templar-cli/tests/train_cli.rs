//! `templar train` then `templar show` in fresh processes: the library round-trips, the table
//! names every (landmark, predicate) and the learned contact predicate; a library without the
//! predicate (an older file) still loads, and the agent that needs it says to retrain.

use std::process::Command;

/// The smallest whole pipeline (see `tiny.toml`): the same stages as `--quick`, less CPU.
const TINY: &str = include_str!("tiny.toml");

fn templar(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_templar"))
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn train_then_show_round_trips_the_library() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("library.json");
    let out_str = out.to_str().unwrap();
    let config = dir.path().join("tiny.toml");
    std::fs::write(&config, TINY).unwrap();
    let config = config.to_str().unwrap();
    let trained = templar(&[
        "--config", config, "train", "--quiet", "--seed", "3", "--out", out_str,
    ]);
    assert!(
        trained.status.success(),
        "{}",
        String::from_utf8_lossy(&trained.stderr)
    );
    let library = templar::library::CapabilityLibrary::load(&out).unwrap();
    assert_eq!(library.provenance["seed"], 3);

    let shown = templar(&["show", out_str]);
    assert!(
        shown.status.success(),
        "{}",
        String::from_utf8_lossy(&shown.stderr)
    );
    let table = String::from_utf8(shown.stdout).unwrap();
    let rows = table
        .lines()
        .filter(|l| {
            ["East", "North", "West", "South"]
                .iter()
                .any(|p| l.contains(p))
        })
        .count();
    assert_eq!(rows, library.contexts.len() * 4, "{table}");
    let f_vector = format!("{:?}", library.complex.f_vector());
    assert!(table.contains(&format!("f-vector {f_vector}")), "{table}");
    let contact = templar_nav::contact::ContactPredictor::from_library(&library)
        .unwrap()
        .expect("training learns the contact predicate");
    for table_name in ["moving", "waiting"] {
        let line = format!("contact predicate, {table_name}: 288 cells");
        assert!(table.contains(&line), "{table}");
    }
    assert!(contact.assessment.samples > 0);

    // The same library as an older templar wrote it: no contact predicate.
    let old = dir.path().join("old.json");
    let mut without = library.clone();
    without.extensions.clear();
    without.save(&old, false).unwrap();
    let old_str = old.to_str().unwrap();
    let shown = templar(&["show", old_str]);
    assert!(shown.status.success());
    assert!(
        !String::from_utf8(shown.stdout)
            .unwrap()
            .contains("contact predicate")
    );
    let eval = templar(&[
        "--config",
        config,
        "eval",
        "--quiet",
        "--library",
        old_str,
        "--agents",
        "complex+contact",
        "--worlds",
        "1",
        "--out",
        dir.path().join("eval").to_str().unwrap(),
    ]);
    assert!(!eval.status.success());
    let stderr = String::from_utf8_lossy(&eval.stderr);
    assert!(
        stderr.contains("complex+contact") && stderr.contains("retrain"),
        "{stderr}"
    );

    // A second run refuses to overwrite, and leaves the file as it was.
    let before = std::fs::read(&out).unwrap();
    let again = templar(&[
        "--config", config, "train", "--quiet", "--seed", "3", "--out", out_str,
    ]);
    assert!(!again.status.success());
    assert!(String::from_utf8_lossy(&again.stderr).contains("--force"));
    assert_eq!(std::fs::read(&out).unwrap(), before);
}
