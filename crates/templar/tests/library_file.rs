//! The library file: lossless round trip, the specific error for each kind of damage, `force`
//! semantics and no temporary file left behind.

use std::fs;
use std::path::Path;

use templar::capability::{Capability, Infeasible};
use templar::complex::JointRule;
use templar::context::{ContextSet, RawLandmark};
use templar::library::{CapabilityLibrary, LibraryError, SCHEMA_VERSION, write_atomic};
use templar::policy::TabularPolicy;
use templar::robustness::Robustness;
use templar::symmetry::SymmetryGroup;

/// Two landmarks over 4-entry observations (3 and 2 fine states), 5 actions, 4 predicates.
fn library() -> CapabilityLibrary {
    let raw = vec![
        RawLandmark {
            prototype: vec![1.0, 0.2, 1.0, 0.2],
            fine: vec![
                vec![1.0, 0.2, 1.0, 0.2],
                vec![0.9, 0.3, 0.9, 0.1],
                vec![0.8, 0.2, 1.0, 0.3],
            ],
            units: vec![0, 1, 2],
            samples: 30,
        },
        RawLandmark {
            prototype: vec![1.0, 1.0, 1.0, 1.0],
            fine: vec![vec![1.0, 1.0, 1.0, 1.0], vec![0.7, 0.9, 1.0, 0.8]],
            units: vec![3, 4],
            samples: 20,
        },
    ];
    let contexts = ContextSet::build(raw, SymmetryGroup::trivial(4, 5, 4), 0.05).unwrap();
    let predicates = ["east", "north", "west", "south"]
        .map(String::from)
        .to_vec();
    let mut lib = CapabilityLibrary::new(
        serde_json::json!({"seed": 7, "spec": {"worlds": 100, "noise": 0.1}}),
        contexts,
        predicates,
    );
    let fine = |l: usize| lib.contexts.landmarks()[l].fine.len();
    let (f0, f1) = (fine(0), fine(1));
    let table = |states: usize, bias: f32| {
        let q = (0..states * 5).map(|i| bias + i as f32 * 0.137).collect();
        TabularPolicy::from_table(states, 5, q).unwrap()
    };
    let mut east = Capability::new(0, 0, table(f0, -0.3), Robustness::new(45, 50));
    east.evaluation.random = Robustness::new(5, 50);
    lib.capabilities.insert(east).unwrap();
    lib.capabilities
        .insert(Capability::new(
            0,
            2,
            table(f0, 0.1),
            Robustness::new(40, 50),
        ))
        .unwrap();
    lib.capabilities
        .insert(Capability::new(
            1,
            1,
            table(f1, 0.7),
            Robustness::new(49, 50),
        ))
        .unwrap();
    lib.capabilities.mark_infeasible(Infeasible {
        context: 0,
        predicate: 1,
        success: Robustness::new(0, 50),
    });
    for k in 0..30 {
        lib.joint.record(&[0, 2], k % 10 != 0);
    }
    lib.complex = lib.joint.complex(0..3, &JointRule::default()).unwrap();
    lib.transitions.record(0, &[0], 1);
    lib.transitions.record(0, &[0, 2], 2);
    lib
}

fn dir() -> tempfile::TempDir {
    tempfile::tempdir().unwrap()
}

fn entries(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

#[test]
fn save_load_save_is_lossless_to_the_byte() {
    let d = dir();
    let (a, b) = (d.path().join("a.json"), d.path().join("b.json"));
    let lib = library();
    assert!(lib.complex.contains(&[0, 2]), "fixture must have an edge");
    lib.save(&a, false).unwrap();
    let loaded = CapabilityLibrary::load(&a).unwrap();
    assert_eq!(loaded, lib);
    loaded.save(&b, false).unwrap();
    assert_eq!(fs::read(&a).unwrap(), fs::read(&b).unwrap());
    assert_eq!(loaded.capabilities.applicable(0), &[0, 1]);
    assert_eq!(loaded.schema_version, SCHEMA_VERSION);
    assert_eq!(entries(d.path()), vec!["a.json", "b.json"]);
}

#[test]
fn a_domain_extension_round_trips_and_a_file_without_one_has_no_such_field() {
    let d = dir();
    let (plain, extended) = (d.path().join("plain.json"), d.path().join("extended.json"));
    let lib = library();
    lib.save(&plain, false).unwrap();
    let text = fs::read_to_string(&plain).unwrap();
    assert!(!text.contains("extensions"), "an empty map is left out");
    let mut with = lib.clone();
    with.extensions.insert(
        "predictor".into(),
        serde_json::json!({"cells": [1, 2.5, 0.07500000298023224]}),
    );
    with.save(&extended, false).unwrap();
    let loaded = CapabilityLibrary::load(&extended).unwrap();
    assert_eq!(loaded, with);
    assert_ne!(loaded.checksum().unwrap(), lib.checksum().unwrap());
    // Without the extension the file is the plain one again, byte for byte (its checksum too).
    let mut without = loaded;
    without.extensions.clear();
    let again = d.path().join("again.json");
    without.save(&again, false).unwrap();
    assert_eq!(fs::read(&again).unwrap(), text.as_bytes());
}

#[test]
fn an_existing_file_is_kept_without_force_and_replaced_with_it() {
    let d = dir();
    let path = d.path().join("lib.json");
    fs::write(&path, b"old").unwrap();
    let lib = library();
    assert!(matches!(
        lib.save(&path, false),
        Err(LibraryError::Exists { .. })
    ));
    assert_eq!(fs::read(&path).unwrap(), b"old");
    lib.save(&path, true).unwrap();
    assert_eq!(CapabilityLibrary::load(&path).unwrap(), lib);
    assert_eq!(entries(d.path()), vec!["lib.json"]);
}

#[test]
fn a_failed_write_leaves_no_temporary_file() {
    let d = dir();
    // Renaming a file over a non-empty directory fails, even with force.
    let target = d.path().join("occupied");
    fs::create_dir(&target).unwrap();
    fs::write(target.join("keep"), b"x").unwrap();
    let res = write_atomic(&target, b"data", true);
    assert!(matches!(res, Err(LibraryError::Io { .. })), "{res:?}");
    assert_eq!(entries(d.path()), vec!["occupied"]);
    // A missing directory: an I/O error naming the file.
    let missing = d.path().join("no/such/dir/lib.json");
    let err = write_atomic(&missing, b"data", false).unwrap_err();
    assert!(err.to_string().contains("lib.json"), "{err}");
}

fn saved_bytes() -> (tempfile::TempDir, std::path::PathBuf, String) {
    let d = dir();
    let path = d.path().join("lib.json");
    library().save(&path, false).unwrap();
    let text = fs::read_to_string(&path).unwrap();
    (d, path, text)
}

#[test]
fn a_truncated_file_is_reported_as_truncated() {
    let (_d, path, text) = saved_bytes();
    fs::write(&path, &text[..text.len() / 2]).unwrap();
    let err = CapabilityLibrary::load(&path).unwrap_err();
    assert!(
        matches!(err, LibraryError::Truncated { line, .. } if line > 1),
        "{err:?}"
    );
    assert!(err.to_string().contains("lib.json"));
    fs::write(&path, b"").unwrap();
    assert!(matches!(
        CapabilityLibrary::load(&path),
        Err(LibraryError::Truncated { .. })
    ));
}

#[test]
fn a_corrupted_file_is_a_parse_error_with_its_position() {
    let (_d, path, text) = saved_bytes();
    let broken = text.replacen("\"successes\": 45", "\"successes\": 4#5", 1);
    assert_ne!(broken, text);
    fs::write(&path, &broken).unwrap();
    let expected_line = broken.lines().position(|l| l.contains("4#5")).unwrap() + 1;
    match CapabilityLibrary::load(&path).unwrap_err() {
        LibraryError::Parse { line, .. } => assert_eq!(line, expected_line),
        other => panic!("expected Parse, got {other:?}"),
    }
    // A wrong type is a parse error too.
    let wrong_type = text.replacen("\"actions\": 5", "\"actions\": \"five\"", 1);
    fs::write(&path, &wrong_type).unwrap();
    assert!(matches!(
        CapabilityLibrary::load(&path),
        Err(LibraryError::Parse { .. })
    ));
}

#[test]
fn another_schema_version_is_reported_as_such_even_if_the_rest_does_not_parse() {
    let (_d, path, text) = saved_bytes();
    let v3 = text.replacen("\"schema_version\": 2", "\"schema_version\": 3", 1);
    assert_ne!(v3, text);
    // Valid JSON, version 3, a field renamed as a new schema might.
    fs::write(&path, v3.replacen("\"capabilities\"", "\"skills\"", 1)).unwrap();
    assert!(matches!(
        CapabilityLibrary::load(&path),
        Err(LibraryError::WrongVersion {
            found: 3,
            expected: 2,
            ..
        })
    ));
    // Version 3 and not even valid JSON any more.
    fs::write(&path, &v3[..v3.len() / 3]).unwrap();
    assert!(matches!(
        CapabilityLibrary::load(&path),
        Err(LibraryError::WrongVersion { found: 3, .. })
    ));
    fs::write(&path, b"{\"contexts\": {}}").unwrap();
    assert!(matches!(
        CapabilityLibrary::load(&path),
        Err(LibraryError::MissingVersion { .. })
    ));
}

type Edit = Box<dyn FnOnce(&mut serde_json::Value)>;

fn edited(text: &str, edit: impl FnOnce(&mut serde_json::Value)) -> Vec<u8> {
    let mut value: serde_json::Value = serde_json::from_str(text).unwrap();
    edit(&mut value);
    serde_json::to_vec_pretty(&value).unwrap()
}

#[test]
fn indices_that_do_not_fit_together_are_inconsistent() {
    let (_d, path, text) = saved_bytes();
    let cases: Vec<(&str, Edit)> = vec![
        (
            "context 7",
            Box::new(|v| v["capabilities"]["entries"][0]["context"] = 7.into()),
        ),
        (
            "predicate 9",
            Box::new(|v| v["capabilities"]["entries"][0]["predicate"] = 9.into()),
        ),
        (
            "fine states",
            Box::new(|v| {
                // Landmark 1's policy moved onto landmark 0 (3 fine states, policy has 2).
                v["capabilities"]["entries"][2]["context"] = 0.into();
            }),
        ),
        (
            "complex vertex 5",
            Box::new(|v| v["complex"]["maximal"][0] = serde_json::json!([0, 5])),
        ),
        (
            "joint evidence",
            Box::new(|v| v["joint"]["entries"][0]["simplex"] = serde_json::json!([0, 3])),
        ),
        (
            "predicate names",
            Box::new(|v| v["predicates"] = serde_json::json!(["east"])),
        ),
        ("actions", Box::new(|v| v["actions"] = 4.into())),
        (
            "duplicate",
            Box::new(|v| v["capabilities"]["entries"][1]["predicate"] = 0.into()),
        ),
    ];
    for (needle, edit) in cases {
        fs::write(&path, edited(&text, edit)).unwrap();
        match CapabilityLibrary::load(&path) {
            Err(LibraryError::Inconsistent { what, .. }) => {
                assert!(what.contains(needle), "{needle}: {what}")
            }
            other => panic!("{needle}: expected Inconsistent, got {other:?}"),
        }
    }
    // Saving an inconsistent library is refused before anything is written.
    let mut lib = library();
    lib.actions = 3;
    let fresh = path.with_file_name("fresh.json");
    assert!(matches!(
        lib.save(&fresh, false),
        Err(LibraryError::Inconsistent { .. })
    ));
    assert!(!fresh.exists());
}

#[test]
fn a_bit_flip_that_still_parses_is_a_checksum_mismatch() {
    let (_d, path, text) = saved_bytes();
    // '0' (0x30) -> '1' (0x31) in a landmark's sample count: valid JSON, consistent indices.
    let flipped = text.replacen("\"samples\": 30", "\"samples\": 31", 1);
    assert_ne!(flipped, text);
    fs::write(&path, &flipped).unwrap();
    let err = CapabilityLibrary::load(&path).unwrap_err();
    assert!(matches!(err, LibraryError::Checksum { .. }), "{err}");
    assert!(err.to_string().contains("checksum mismatch"), "{err}");
    // Without a checksum the file is refused too.
    let value: serde_json::Value = serde_json::from_str(&text).unwrap();
    let mut map = value.as_object().unwrap().clone();
    map.remove("checksum");
    fs::write(&path, serde_json::to_vec(&map).unwrap()).unwrap();
    let err = CapabilityLibrary::load(&path).unwrap_err();
    assert!(
        matches!(err, LibraryError::Checksum { ref stored, .. } if stored == "none"),
        "{err}"
    );
}

#[test]
fn the_file_says_its_kind_and_another_kind_is_refused_by_name() {
    let (_d, path, text) = saved_bytes();
    let value: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(value["kind"], "library");
    assert_eq!(
        value["checksum"].as_str().unwrap(),
        library().checksum().unwrap(),
        "the stored checksum is the library's"
    );
    fs::write(
        &path,
        br#"{"schema_version": 2, "kind": "contexts", "spec": {}}"#,
    )
    .unwrap();
    let err = CapabilityLibrary::load(&path).unwrap_err();
    assert!(matches!(err, LibraryError::WrongKind { ref found, .. } if found == "contexts"));
    assert!(
        err.to_string()
            .contains("a contexts file, not a capability library"),
        "{err}"
    );
}

#[test]
fn impossible_counts_are_refused_naming_the_field_path() {
    let (_d, path, text) = saved_bytes();
    let cases: Vec<(&str, Edit)> = vec![
        (
            "capabilities.entries[0].robustness: 60 successes > 50 trials",
            Box::new(|v| v["capabilities"]["entries"][0]["robustness"]["successes"] = 60.into()),
        ),
        (
            "capabilities.entries[1].evaluation.learned.trials: 0 trials",
            Box::new(|v| {
                v["capabilities"]["entries"][1]["robustness"] =
                    serde_json::json!({"successes": 0, "trials": 0});
            }),
        ),
        (
            "capabilities.entries[0].evaluation.random: 51 successes > 50 trials",
            Box::new(|v| {
                v["capabilities"]["entries"][0]["evaluation"]["random"]["successes"] = 51.into();
            }),
        ),
    ];
    for (expected, edit) in cases {
        fs::write(&path, edited(&text, edit)).unwrap();
        let err = CapabilityLibrary::load(&path).unwrap_err();
        assert!(matches!(err, LibraryError::Inconsistent { .. }), "{err}");
        assert!(err.to_string().contains(expected), "{expected}: {err}");
    }
}
