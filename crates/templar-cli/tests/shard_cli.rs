//! `templar eval --shard K/N` then `templar merge`: the merged folder is the unsharded run's,
//! and shards that do not make one evaluation are refused.

use std::path::Path;
use std::process::Output;

const AGENTS: &str = "optimal,dwa,orca";

fn templar(dir: &Path, args: &[&str]) -> Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_templar"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("the templar binary runs")
}

fn assert_ok(out: &Output) {
    assert!(
        out.status.success(),
        "exit {:?}\nstderr: {}",
        out.status.code(),
        String::from_utf8_lossy(&out.stderr)
    );
}

/// Test worlds of every evaluation here (a third of `--quick`'s 40: each of three shards still
/// gets four).
const WORLDS: &str = "12";

/// `eval --quick --worlds 12` of seed `seed` into `out`, sharded if `shard` is given.
fn eval(dir: &Path, seed: &str, shard: Option<&str>, out: &str) {
    let mut args = vec![
        "eval", "--quick", "--quiet", "--seed", seed, "--agents", AGENTS, "--worlds", WORLDS,
        "--out", out,
    ];
    if let Some(shard) = shard {
        args.extend(["--shard", shard]);
    }
    assert_ok(&templar(dir, &args));
}

/// A merge expected to fail with exit code 2 and `needle` in its message.
fn assert_refused(dir: &Path, shards: &[&str], needle: &str) {
    let mut args = vec!["merge", "--quiet", "--out", "merged"];
    args.extend(shards);
    let out = templar(dir, &args);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains(needle), "`{needle}` not in: {stderr}");
    assert!(!dir.join("merged/summary.json").exists(), "nothing merged");
}

/// summary.json without what depends on the machine's clock.
fn summary_without_times(path: &Path) -> serde_json::Value {
    let mut value: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    value.as_object_mut().unwrap().remove("stage_seconds");
    for row in value["agents"].as_object_mut().unwrap().values_mut() {
        row.as_object_mut().unwrap().remove("mean_decision_us");
    }
    value
}

#[test]
fn shards_merge_to_the_unsharded_run() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    eval(d, "5", None, "full");
    for k in ["1/3", "2/3", "3/3"] {
        eval(d, "5", Some(k), &format!("s{}", &k[..1]));
    }
    let sizes: Vec<usize> = ["s1", "s2", "s3"]
        .iter()
        .map(|s| {
            let text = std::fs::read_to_string(d.join(s).join("episodes.jsonl")).unwrap();
            text.lines().count()
        })
        .collect();
    assert!(
        sizes.iter().all(|&n| n > 0),
        "every shard ran worlds: {sizes:?}"
    );
    // Any order on the command line.
    assert_ok(&templar(
        d,
        &["merge", "--quiet", "s3", "s1", "s2", "--out", "merged"],
    ));
    let read = |p: &str| std::fs::read(d.join(p)).unwrap();
    assert_eq!(
        read("full/episodes.jsonl"),
        read("merged/episodes.jsonl"),
        "episodes.jsonl byte-identical"
    );
    assert_eq!(
        summary_without_times(&d.join("full/summary.json")),
        summary_without_times(&d.join("merged/summary.json")),
        "every metric and interval recomputed as unsharded"
    );
    for figure in ["fig5-histogram.svg", "fig4-worlds.svg"] {
        assert_eq!(
            read(&format!("full/{figure}")),
            read(&format!("merged/{figure}"))
        );
    }
    assert!(d.join("merged/report.html").is_file());
    assert!(
        !d.join("merged/shard.json").exists(),
        "the merge is no shard"
    );
}

#[test]
fn merge_refuses_shards_of_other_evaluations() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    eval(d, "5", Some("1/2"), "a1");
    eval(d, "5", Some("2/2"), "a2");
    eval(d, "6", Some("2/2"), "seed6");
    eval(d, "5", Some("2/3"), "thirds");

    assert_refused(d, &["a1"], "missing shard(s) 2/2");
    assert_refused(d, &["a1", "a1"], "shard 1/2 is given twice");
    assert_refused(d, &["a1", "seed6"], "different seeds (5 and 6)");
    assert_refused(d, &["a1", "thirds"], "split the test worlds differently");

    // Another spec: fewer test worlds.
    let out = templar(
        d,
        &[
            "eval", "--quick", "--quiet", "--seed", "5", "--agents", AGENTS, "--worlds", "6",
            "--shard", "2/2", "--out", "spec",
        ],
    );
    assert_ok(&out);
    assert_refused(d, &["a1", "spec"], "different specs");

    // Another library: the recorded hash differs.
    std::fs::create_dir(d.join("lib")).unwrap();
    for f in [
        "shard.json",
        "summary.json",
        "episodes.jsonl",
        "timings.json",
    ] {
        std::fs::copy(d.join("a2").join(f), d.join("lib").join(f)).unwrap();
    }
    let manifest = std::fs::read_to_string(d.join("lib/shard.json")).unwrap();
    let other = manifest.replace(
        "\"library\": null",
        "\"library\": {\"path\": \"/x.json\", \"checksum\": \"0123\"}",
    );
    assert_ne!(manifest, other);
    std::fs::write(d.join("lib/shard.json"), other).unwrap();
    assert_refused(d, &["a1", "lib"], "used different libraries");

    assert_refused(d, &["a1", "a2", "full"], "is not a shard folder");
    let out = templar(d, &["merge", "a1", "a2", "--out", "a2"]);
    assert_eq!(
        out.status.code(),
        Some(2),
        "merging into a shard is refused"
    );

    let out = templar(d, &["eval", "--quick", "--shard", "4/3", "--out", "x"]);
    assert_eq!(out.status.code(), Some(2), "K > N is a usage error");
    assert_ok(&templar(
        d,
        &["merge", "--quiet", "a2", "a1", "--out", "ok"],
    ));
}
