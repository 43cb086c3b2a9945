//! Bad input, end to end: the real binary on every case of issue 9 (sizes, libraries, contexts,
//! GeoJSON worlds, config, outputs). Each case checks the exit code, a message naming the file
//! or field, no panic, and that an output already there is left intact. Fixtures are the small
//! real files of the fuzz corpora (`fuzz/corpus/*/seed-*`), so nothing is trained here.

use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use serde_json::{Value, json};
use templar::library::CapabilityLibrary;

const FUZZ: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../fuzz/corpus");

fn fixture(name: &str) -> Vec<u8> {
    fs::read(Path::new(FUZZ).join(name)).unwrap()
}

fn library_bytes() -> Vec<u8> {
    fixture("library/seed-tiny-library.json")
}

fn contexts_bytes() -> Vec<u8> {
    fixture("contexts/seed-tiny-contexts.json")
}

fn world_value() -> Value {
    serde_json::from_slice(&fixture("world_geojson/seed-world-3.geojson")).unwrap()
}

struct Run {
    code: i32,
    stderr: String,
}

fn templar(dir: &Path, args: &[&str]) -> Run {
    let Output { status, stderr, .. } = Command::new(env!("CARGO_BIN_EXE_templar"))
        .args(args)
        .current_dir(dir)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&stderr).into_owned();
    assert!(
        !stderr.contains("panicked at"),
        "{args:?} panicked: {stderr}"
    );
    Run {
        code: status.code().unwrap_or(-1),
        stderr,
    }
}

/// Runs `args` in `dir`, expecting exit `code` and every one of `needles` in stderr.
fn expect(dir: &Path, args: &[&str], code: i32, needles: &[&str]) -> Run {
    let run = templar(dir, args);
    assert_eq!(run.code, code, "{args:?}: {}", run.stderr);
    for needle in needles {
        assert!(
            run.stderr.contains(needle),
            "{args:?}: no {needle:?} in {}",
            run.stderr
        );
    }
    run
}

/// A folder with an existing output in it, to check a failed run leaves it alone.
struct Outputs {
    dir: PathBuf,
    sentinel: PathBuf,
}

impl Outputs {
    fn new(root: &Path, name: &str) -> Self {
        let dir = root.join(name);
        fs::create_dir_all(&dir).unwrap();
        let sentinel = dir.join("summary.json");
        fs::write(&sentinel, b"{\"old\": true}\n").unwrap();
        Self { dir, sentinel }
    }

    fn arg(&self) -> &str {
        self.dir.to_str().unwrap()
    }

    fn assert_intact(&self) {
        assert_eq!(fs::read(&self.sentinel).unwrap(), b"{\"old\": true}\n");
        let names: Vec<_> = fs::read_dir(&self.dir)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names.len(), 1, "{names:?}");
    }
}

fn write(dir: &Path, name: &str, bytes: impl AsRef<[u8]>) -> String {
    fs::write(dir.join(name), bytes).unwrap();
    name.to_owned()
}

/// The fixture library with `edit` applied to its JSON and a valid checksum again: what a
/// buggy writer would produce, which only the field checks can catch.
fn rechecksummed(edit: impl FnOnce(&mut Value)) -> Vec<u8> {
    let mut value: Value = serde_json::from_slice(&library_bytes()).unwrap();
    edit(&mut value);
    let library: CapabilityLibrary = serde_json::from_value(value).unwrap();
    library.to_bytes().unwrap()
}

/// Writes `bytes` as `name`, then expects `command` (which reads it) to fail with exit code 1
/// and a message naming the file and every needle; `show` too, for a damaged file (it reads a
/// valid file of either kind).
fn refused(dir: &Path, name: &str, bytes: &[u8], needles: &[&str], command: &[&str]) {
    write(dir, name, bytes);
    let mut with_file = needles.to_vec();
    with_file.push(name);
    expect(dir, command, 1, &with_file);
    if !matches!(name, "contexts.json" | "library.json") {
        expect(dir, &["show", name], 1, &with_file);
    }
}

fn first_robustness(v: &mut Value) -> &mut Value {
    &mut v["capabilities"]["entries"][0]["robustness"]
}

fn edited(bytes: &[u8], edit: impl FnOnce(&mut Value)) -> Vec<u8> {
    let mut value: Value = serde_json::from_slice(bytes).unwrap();
    edit(&mut value);
    serde_json::to_vec_pretty(&value).unwrap()
}

#[test]
fn size_fields_are_refused_before_any_allocation_with_their_range() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let out = Outputs::new(dir, "out");
    let big = write(dir, "big.toml", "[explore]\nsteps = 1000000000000\n");
    expect(
        dir,
        &["--config", &big, "explore", "--out", "out/obs.npy"],
        2,
        &["big.toml", "explore.steps", "1..=1000000"],
    );
    let floats = write(
        dir,
        "floats.toml",
        "[explore]\nworlds = 100000\nsteps = 100000\n",
    );
    expect(
        dir,
        &["--config", &floats, "contexts", "--out", "out/c.json"],
        2,
        &["explore.steps", "1 GiB"],
    );
    let rollouts = write(
        dir,
        "r.toml",
        "[training]\nrobustness_rollouts = 100000000\n",
    );
    expect(
        dir,
        &["--config", &rollouts, "world"],
        2,
        &["training.robustness_rollouts"],
    );
    let scale = write(dir, "s.toml", "[world]\nscale_max = 1e9\n");
    expect(
        dir,
        &["--config", &scale, "world"],
        2,
        &["world.scale_max", "<= 1000"],
    );
    expect(
        dir,
        &[
            "world",
            "--trace-steps",
            "1000000000000",
            "--svg",
            "out/w.svg",
        ],
        2,
        &["--trace-steps", "0..=100000"],
    );
    expect(
        dir,
        &[
            "reproduce",
            "--quick",
            "--threads",
            "100000",
            "--out",
            out.arg(),
        ],
        2,
        &["--threads", "0..=1024"],
    );
    expect(
        dir,
        &["eval", "--worlds", "0", "--out", out.arg()],
        2,
        &["--worlds", "1..=1000000"],
    );
    out.assert_intact();
}

#[test]
fn config_mistakes_exit_two_and_say_it_once() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let agents = write(dir, "a.toml", "[eval]\nagents = [\"optimal\", \"bogus\"]\n");
    expect(
        dir,
        &["--config", &agents, "world"],
        2,
        &["a.toml", "eval.agents", "bogus"],
    );
    expect(
        dir,
        &["eval", "--agents", "bogus", "--out", "o"],
        2,
        &["bogus"],
    );
    let gng = write(dir, "g.toml", "[gng]\nmax_nodes = 1\n");
    let run = expect(
        dir,
        &["--config", &gng, "world"],
        2,
        &["g.toml", "max_nodes"],
    );
    assert_eq!(
        run.stderr.matches("max_nodes must be >= 2").count(),
        1,
        "{}",
        run.stderr
    );
}

#[test]
fn damaged_libraries_are_refused_naming_the_field() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let out = Outputs::new(dir, "out");
    let cases: Vec<(&str, Vec<u8>, &[&str])> = vec![
        (
            "successes.json",
            edited(&library_bytes(), |v| {
                first_robustness(v)["successes"] = 1_000_000.into()
            }),
            &["capabilities.entries[0].robustness", "successes >"],
        ),
        (
            "trials.json",
            edited(&library_bytes(), |v| {
                let none = json!({"successes": 0, "trials": 0});
                *first_robustness(v) = none.clone();
                v["capabilities"]["entries"][0]["evaluation"]["learned"] = none;
            }),
            &[
                "capabilities.entries[0].evaluation.learned.trials",
                "feasible",
            ],
        ),
        (
            "prototype.json",
            rechecksummed(|v| v["contexts"]["landmarks"][0]["prototype"][0] = 1e30.into()),
            &["contexts.landmarks[0].prototype[0]", "0..=1"],
        ),
        (
            "rays.json",
            rechecksummed(|v| v["provenance"]["spec"]["sensors"]["rays"] = 64.into()),
            &["provenance.spec.sensors.rays = 64", "32 entries"],
        ),
        (
            "flipped.json",
            String::from_utf8(library_bytes())
                .unwrap()
                .replacen("\"samples\": 359", "\"samples\": 358", 1)
                .into_bytes(),
            &["checksum mismatch"],
        ),
        (
            "contexts.json",
            contexts_bytes(),
            &["a contexts file, not a capability library"],
        ),
    ];
    for (name, bytes, needles) in cases {
        let eval = [
            "eval",
            "--library",
            name,
            "--agents",
            "capability",
            "--worlds",
            "1",
        ];
        let command = [&eval[..], &["--quick", "--out", out.arg()]].concat();
        refused(dir, name, &bytes, needles, &command);
    }
    out.assert_intact();
}

#[test]
fn damaged_contexts_are_refused_by_train_as_by_show() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let out = Outputs::new(dir, "out");
    let library_out = "out/summary.json"; // exists: must survive every refusal below
    let cases: Vec<(&str, Vec<u8>, &[&str])> = vec![
        (
            "v99.json",
            edited(&contexts_bytes(), |v| v["schema_version"] = 99.into()),
            &["schema version 99"],
        ),
        (
            "library.json",
            library_bytes(),
            &["a library file, not a contexts file"],
        ),
        (
            "flipped.json",
            edited(&contexts_bytes(), |v| {
                v["stats"]["observations"] = 401.into()
            }),
            &["checksum mismatch"],
        ),
        (
            "nokind.json",
            edited(&contexts_bytes(), |v| {
                v.as_object_mut().unwrap().remove("kind");
            }),
            &["no \"kind\" field"],
        ),
    ];
    for (name, bytes, needles) in cases {
        let train = [
            "train",
            "--quick",
            "--contexts",
            name,
            "--out",
            library_out,
            "--force",
        ];
        refused(dir, name, &bytes, needles, &train);
    }
    out.assert_intact();
}

#[test]
fn show_prints_the_checksum_of_both_kinds() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    for (name, bytes) in [("l.json", library_bytes()), ("c.json", contexts_bytes())] {
        write(dir, name, &bytes);
        let output = Command::new(env!("CARGO_BIN_EXE_templar"))
            .args(["show", name])
            .current_dir(dir)
            .output()
            .unwrap();
        assert!(output.status.success());
        let stored: Value = serde_json::from_slice(&bytes).unwrap();
        let checksum = stored["checksum"].as_str().unwrap();
        assert!(checksum.starts_with("sha256:") && checksum.len() == 71);
        let stdout = String::from_utf8(output.stdout).unwrap();
        assert!(stdout.contains(&format!("checksum {checksum}")), "{stdout}");
    }
}

/// `show` prints a library of either domain; a grid library given to the navigation `eval` is
/// refused with a message that names its domain, not as a malformed navigation spec.
#[test]
fn a_grid_library_is_shown_and_refused_by_the_navigation_eval() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let run = |args: &[&str]| {
        let output = Command::new(env!("CARGO_BIN_EXE_templar"))
            .args(args)
            .current_dir(dir)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&output.stderr).into_owned();
        assert!(!stderr.contains("panicked at"), "{stderr}");
        (
            output.status.code(),
            String::from_utf8(output.stdout).unwrap(),
            stderr,
        )
    };
    let (code, _, stderr) = run(&[
        "--quiet",
        "reproduce",
        "--domain",
        "grid",
        "--quick",
        "--out",
        "grid",
    ]);
    assert_eq!(code, Some(0), "{stderr}");
    let stored: Value =
        serde_json::from_slice(&std::fs::read(dir.join("grid/library.json")).unwrap()).unwrap();
    let checksum = stored["checksum"].as_str().unwrap();

    let (code, stdout, stderr) = run(&["show", "grid/library.json"]);
    assert_eq!(code, Some(0), "{stderr}");
    assert!(stdout.contains(&format!("checksum {checksum}")), "{stdout}");
    assert!(stdout.contains("predicate"), "{stdout}");

    let (code, _, stderr) = run(&[
        "eval",
        "--library",
        "grid/library.json",
        "--worlds",
        "1",
        "--out",
        "ev",
    ]);
    assert_eq!(code, Some(1), "{stderr}");
    assert!(stderr.contains("a grid library"), "{stderr}");
    assert!(
        !dir.join("ev").exists(),
        "a refused eval left an output folder"
    );
}

#[test]
fn malformed_worlds_are_refused_naming_the_feature() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let out = Outputs::new(dir, "out");
    let features = |v: &mut Value| v["features"].as_array_mut().unwrap().clone();
    let kind_index = |v: &Value, kind: &str| {
        v["features"]
            .as_array()
            .unwrap()
            .iter()
            .position(|f| f["properties"]["kind"] == kind)
            .unwrap()
    };
    type Edit = Box<dyn Fn(&mut Value)>;
    let cases: Vec<(&str, Edit, &[&str])> = vec![
        (
            "unclosed",
            Box::new(|v| {
                v["features"][0]["geometry"]["coordinates"][0]
                    .as_array_mut()
                    .unwrap()
                    .pop();
            }),
            &["features[0].geometry.coordinates[0]", "closed ring"],
        ),
        (
            "two-starts",
            Box::new(move |v| {
                let start = features(v)[kind_index(v, "start")].clone();
                v["features"].as_array_mut().unwrap().push(start);
            }),
            &["a second start feature"],
        ),
        (
            "two-goals",
            Box::new(move |v| {
                let goal = features(v)[kind_index(v, "goal")].clone();
                v["features"].as_array_mut().unwrap().push(goal);
            }),
            &["a second goal feature"],
        ),
        (
            "duplicate-index",
            Box::new(|v| v["features"][2]["properties"]["index"] = 0.into()),
            &["features[2].properties.index", "index 0 appears twice"],
        ),
        (
            "sides",
            Box::new(|v| v["features"][0]["properties"]["sides"] = 7.into()),
            &["features[0].properties.sides", "is 7"],
        ),
        (
            "spec",
            Box::new(|v| v["properties"]["spec"]["sensors"]["rays"] = 30.into()),
            &["properties.spec", "sensors.rays"],
        ),
    ];
    for (name, edit, needles) in cases {
        let mut world = world_value();
        edit(&mut world);
        let file = write(dir, &format!("{name}.geojson"), world.to_string());
        let mut with_file = needles.to_vec();
        with_file.push(&file);
        expect(
            dir,
            &["world", "--world", &file, "--svg", "out/w.svg"],
            2,
            &with_file,
        );
    }
    // The file's seed against --seed: refused as a conflict; the same seed is fine.
    let file = write(dir, "w.geojson", world_value().to_string());
    expect(
        dir,
        &[
            "--seed",
            "4",
            "world",
            "--world",
            &file,
            "--svg",
            "out/w.svg",
        ],
        2,
        &["properties.seed", "conflicts with --seed 4"],
    );
    out.assert_intact();
    expect(dir, &["--seed", "3", "world", "--world", &file], 0, &[]);
}

#[test]
fn a_world_without_seed_or_with_another_spec_runs_with_a_warning() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let mut world = world_value();
    world["properties"].as_object_mut().unwrap().remove("seed");
    let file = write(dir, "noseed.geojson", world.to_string());
    expect(
        dir,
        &["world", "--world", &file],
        0,
        &["noseed.geojson", "no properties.seed", "seed 0"],
    );
    let run = templar(dir, &["--seed", "9", "world", "--world", &file]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    assert!(!run.stderr.contains("warning"), "{}", run.stderr);
    let mut world = world_value();
    world["properties"]["spec"]["agent"]["radius"] = 0.2.into();
    let file = write(dir, "radius.geojson", world.to_string());
    expect(
        dir,
        &["world", "--world", &file],
        0,
        &["radius.geojson", "agent.radius"],
    );
}

#[test]
fn eval_names_a_library_spec_mismatch_and_records_the_library() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    write(dir, "library.json", library_bytes());
    let args = [
        "eval",
        "--library",
        "library.json",
        "--agents",
        "capability",
        "--worlds",
        "1",
    ];
    expect(
        dir,
        &[&args[..], &["--quick", "--out", "out"]].concat(),
        0,
        &[
            "library.json",
            "another spec",
            "explore.worlds",
            "gng.max_nodes",
        ],
    );
    let summary: Value =
        serde_json::from_slice(&fs::read(dir.join("out/summary.json")).unwrap()).unwrap();
    let stored: Value = serde_json::from_slice(&library_bytes()).unwrap();
    assert_eq!(summary["library"]["checksum"], stored["checksum"]);
    let recorded = summary["library"]["path"].as_str().unwrap();
    assert!(
        recorded.ends_with("library.json") && Path::new(recorded).is_absolute(),
        "{recorded}"
    );
}

#[test]
fn an_unwritable_out_fails_before_the_work() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    write(dir, "file", b"not a folder");
    // 100000 worlds would take hours: failing at all means failing first.
    let started = std::time::Instant::now();
    expect(
        dir,
        &["eval", "--worlds", "100000", "--out", "file/out"],
        1,
        &["cannot create file/out"],
    );
    expect(
        dir,
        &["contexts", "--out", "file/c.json"],
        1,
        &["cannot create file:"],
    );
    expect(
        dir,
        &["explore", "--out", "file/o.npy"],
        1,
        &["cannot create file:"],
    );
    expect(
        dir,
        &["train", "--contexts", "c.json", "--out", "file/l.json"],
        1,
        &["file"],
    );
    expect(
        dir,
        &["reproduce", "--out", "file/r"],
        1,
        &["cannot create file/r"],
    );
    assert!(started.elapsed().as_secs() < 20, "{:?}", started.elapsed());
}

#[test]
fn temporaries_of_a_killed_run_are_removed_by_the_next() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    fs::create_dir_all(dir.join("out")).unwrap();
    // pid 4294967295 cannot be running (Linux caps pids at 2^22).
    let stale = dir.join("out/.templar-4294967295-abc123.tmp");
    fs::write(&stale, b"half a library").unwrap();
    let other = dir.join("out/notes.tmp");
    fs::write(&other, b"mine").unwrap();
    expect(
        dir,
        &[
            "eval", "--agents", "dwa", "--worlds", "1", "--quick", "--out", "out",
        ],
        0,
        &[],
    );
    assert!(!stale.exists());
    assert!(other.exists(), "only templar's own temporaries are removed");
}
