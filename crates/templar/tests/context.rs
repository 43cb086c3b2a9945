//! Contexts: symmetry reduction, identification (eq. 2), fine states, tau, validation.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use templar::context::{ContextError, ContextSet, Identification, Landmark, Member, RawLandmark};
use templar::symmetry::{GroupElement, Permutation, SymmetryGroup};

const DIM: usize = 32;

/// The square's group on a 32-ray ring, written out here independently of templar-nav:
/// a quarter turn shifts rays by 8, the mirror maps ray i to -i.
fn square() -> SymmetryGroup {
    let turn = |m: usize| Permutation::new((0..m).map(|i| (i + m / 4) % m).collect()).unwrap();
    let flip = |m: usize| Permutation::new((0..m).map(|i| (m - i) % m).collect()).unwrap();
    SymmetryGroup::from_generators(
        vec![
            GroupElement::new("rot90", turn(DIM), turn(4), turn(4)),
            GroupElement::new("mirror", flip(DIM), flip(4), flip(4)),
        ],
        16,
    )
    .unwrap()
}

fn act(group: &SymmetryGroup, g: usize, o: &[f32]) -> Vec<f32> {
    let mut out = vec![0.0; o.len()];
    group.act_observation(g, o, &mut out).unwrap();
    out
}

fn random_vector(rng: &mut ChaCha8Rng) -> Vec<f32> {
    (0..DIM).map(|_| rng.random::<f32>()).collect()
}

fn raw(prototype: Vec<f32>, samples: usize, unit: usize) -> RawLandmark {
    RawLandmark {
        fine: vec![prototype.clone()],
        prototype,
        units: vec![unit],
        samples,
    }
}

/// Nine random (so asymmetric) landmarks, one raw landmark each, most samples first.
fn nine(seed: u64) -> (ContextSet, Vec<Vec<f32>>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let prototypes: Vec<Vec<f32>> = (0..9).map(|_| random_vector(&mut rng)).collect();
    let raws = prototypes
        .iter()
        .enumerate()
        .map(|(i, p)| raw(p.clone(), 100 - i, i))
        .collect();
    (ContextSet::build(raws, square(), 0.05).unwrap(), prototypes)
}

#[test]
fn own_prototypes_are_identified_as_themselves_at_distance_zero() {
    let (set, prototypes) = nine(1);
    assert_eq!(set.len(), 9);
    for (l, p) in prototypes.iter().enumerate() {
        let id = set.identify(p).unwrap();
        assert_eq!((id.landmark, id.element), (l, 0));
        assert_eq!(id.distance, 0.0);
        assert!(id.familiar);
    }
}

#[test]
fn a_rotated_observation_is_the_same_landmark_with_the_matching_element() {
    let (set, prototypes) = nine(2);
    let group = set.group().clone();
    for (l, p) in prototypes.iter().enumerate() {
        for h in 0..group.len() {
            // The world shows the landmark transformed by h; g = h^-1 maps it back.
            let o = act(&group, h, p);
            let id = set.identify(&o).unwrap();
            assert_eq!(id.landmark, l);
            assert_eq!(Some(id.element), group.inverse(h), "landmark {l}, h {h}");
            assert!(id.distance < 1e-6);
            assert_eq!(act(&group, id.element, &o), *p);
        }
    }
}

#[test]
fn identification_is_the_brute_force_argmin() {
    let (set, _) = nine(3);
    let mut rng = ChaCha8Rng::seed_from_u64(33);
    let group = set.group().clone();
    for _ in 0..200 {
        let o = random_vector(&mut rng);
        let id = set.identify(&o).unwrap();
        let mut best = (0, 0, f32::INFINITY);
        for (l, landmark) in set.landmarks().iter().enumerate() {
            for g in 0..group.len() {
                let d = act(&group, g, &o)
                    .iter()
                    .zip(&landmark.prototype)
                    .map(|(a, b)| (a - b) * (a - b))
                    .sum::<f32>()
                    .sqrt();
                if d < best.2 {
                    best = (l, g, d);
                }
            }
        }
        assert_eq!((id.landmark, id.element), (best.0, best.1));
        assert!((id.distance - best.2).abs() < 1e-5);
    }
}

#[test]
fn symmetry_reduction_merges_a_rotated_copy_and_keeps_a_different_landmark_apart() {
    let group = square();
    let rot90 = group.find("rot90").unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let a = random_vector(&mut rng);
    let b = random_vector(&mut rng);
    let mut rotated = act(&group, rot90, &a);
    rotated[5] += 0.01; // a noisy copy, not an exact one
    let fine_of_copy = act(
        &group,
        rot90,
        &a.iter().map(|x| x * 0.9).collect::<Vec<_>>(),
    );
    let raws = vec![
        raw(a.clone(), 10, 0),
        RawLandmark {
            prototype: rotated,
            fine: vec![fine_of_copy],
            units: vec![1, 2],
            samples: 5,
        },
        raw(b.clone(), 7, 3),
    ];
    let set = ContextSet::build(raws.clone(), group.clone(), 0.1).unwrap();
    assert_eq!(set.len(), 2);
    let merged = &set.landmarks()[0];
    assert_eq!(merged.prototype, a);
    assert_eq!(merged.samples, 15);
    assert_eq!(merged.members.len(), 2);
    assert_eq!(
        merged.members[0],
        Member {
            units: vec![0],
            operator: 0,
            samples: 10
        }
    );
    // canonical ≈ g.member with member = rot90.a, so g = rot270 = rot90^-1.
    assert_eq!(merged.members[1].operator, group.inverse(rot90).unwrap());
    assert_eq!(
        group.name(merged.members[1].operator),
        Some("rot90*rot90*rot90")
    );
    assert_eq!(merged.members[1].units, vec![1, 2]);
    // The copy's fine unit comes back in the canonical frame.
    assert_eq!(merged.fine.len(), 2);
    for (x, y) in merged.fine[1].iter().zip(&a) {
        assert!((x - 0.9 * y).abs() < 1e-6);
    }
    let other = &set.landmarks()[1];
    assert_eq!(other.prototype, b);
    assert_eq!(other.members.len(), 1);
    // Without symmetry reduction, all three stay apart.
    let trivial = ContextSet::build(raws, SymmetryGroup::trivial(DIM, 4, 4), 0.1).unwrap();
    assert_eq!(trivial.len(), 3);
}

#[test]
fn the_canonical_member_is_the_one_with_most_samples() {
    let group = square();
    let mirror = group.find("mirror").unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let a = random_vector(&mut rng);
    let mirrored = act(&group, mirror, &a);
    let set =
        ContextSet::build(vec![raw(a, 3, 0), raw(mirrored.clone(), 9, 1)], group, 0.1).unwrap();
    assert_eq!(set.len(), 1);
    assert_eq!(set.landmarks()[0].prototype, mirrored);
    assert_eq!(set.landmarks()[0].members[0].units, vec![1]);
    assert_eq!(set.landmarks()[0].members[1].operator, mirror);
}

#[test]
fn stabilisers_are_detected() {
    let group = square();
    let mut rng = ChaCha8Rng::seed_from_u64(6);
    let asymmetric = random_vector(&mut rng);
    // Constant ranges: an open field, fixed by every element.
    let open = vec![1.0; DIM];
    // A N-S corridor: short East and West, long North and South; fixed by rot180 and mirrors.
    let corridor: Vec<f32> = (0..DIM)
        .map(|i| {
            (std::f32::consts::TAU * i as f32 / DIM as f32)
                .cos()
                .abs()
                .max(0.2)
                .recip()
                * 0.2
        })
        .collect();
    let set = ContextSet::build(
        vec![raw(asymmetric, 3, 0), raw(open, 2, 1), raw(corridor, 1, 2)],
        group.clone(),
        0.05,
    )
    .unwrap();
    assert_eq!(set.landmarks()[0].stabiliser, vec![0]);
    assert_eq!(set.landmarks()[1].stabiliser, (0..8).collect::<Vec<_>>());
    let corridor_stabiliser = &set.landmarks()[2].stabiliser;
    assert_eq!(corridor_stabiliser.len(), 4);
    assert!(corridor_stabiliser.contains(&group.find("rot90*rot90").unwrap()));
    assert!(corridor_stabiliser.contains(&group.find("mirror").unwrap()));
    assert!(!corridor_stabiliser.contains(&group.find("rot90").unwrap()));
}

#[test]
fn fine_state_is_the_nearest_fine_unit_in_the_canonical_frame() {
    let group = square();
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let prototype = random_vector(&mut rng);
    let fine: Vec<Vec<f32>> = (0..5)
        .map(|k| {
            prototype
                .iter()
                .map(|x| x + 0.02 * k as f32 * rng.random::<f32>())
                .collect()
        })
        .collect();
    let set = ContextSet::build(
        vec![RawLandmark {
            prototype,
            fine: fine.clone(),
            units: (0..5).collect(),
            samples: 1,
        }],
        group.clone(),
        0.05,
    )
    .unwrap();
    for h in 0..group.len() {
        for (k, f) in fine.iter().enumerate() {
            let o = act(&group, h, f);
            let id = set.identify(&o).unwrap();
            assert_eq!(Some(id.element), group.inverse(h));
            assert_eq!(set.fine_state(&id, &o).unwrap(), k, "h {h}");
        }
    }
    let bad = Identification {
        landmark: 3,
        element: 0,
        distance: 0.0,
        familiar: true,
    };
    assert!(matches!(
        set.fine_state(&bad, &fine[0]),
        Err(ContextError::LandmarkOutOfRange {
            landmark: 3,
            landmarks: 1
        })
    ));
    let bad = Identification {
        landmark: 0,
        element: 8,
        ..bad
    };
    assert!(matches!(
        set.fine_state(&bad, &fine[0]),
        Err(ContextError::ElementOutOfRange { .. })
    ));
}

#[test]
fn tau_is_the_requested_percentile_of_training_distances() {
    let (mut set, prototypes) = nine(8);
    assert_eq!(set.tau(), None);
    // Ten observations at distances 0.01, 0.02, ..., 0.10 from landmark 0 (one entry moved).
    let mut rows = Vec::new();
    for k in 1..=10 {
        let mut o = prototypes[0].clone();
        o[0] += 0.01 * k as f32;
        rows.extend(o);
    }
    let tau = set.calibrate_tau(&rows, 50.0).unwrap();
    assert!((tau - 0.05).abs() < 1e-5, "{tau}");
    assert_eq!(set.tau(), Some(tau));
    assert_eq!(set.percentile(), Some(50.0));
    let mut near = prototypes[0].clone();
    near[0] += 0.04;
    assert!(set.identify(&near).unwrap().familiar);
    near[0] += 0.02;
    assert!(!set.identify(&near).unwrap().familiar);
    assert!(matches!(
        set.calibrate_tau(&rows, 101.0),
        Err(ContextError::Percentile(_))
    ));
    assert!(matches!(
        set.calibrate_tau(&rows[1..], 50.0),
        Err(ContextError::ObservationRows { .. })
    ));
    assert!(matches!(
        set.calibrate_tau(&[], 50.0),
        Err(ContextError::ObservationRows { .. })
    ));
}

#[test]
fn raw_units_make_hundreds_of_landmarks_under_the_trivial_group() {
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let units: Vec<Vec<f32>> = (0..300).map(|_| random_vector(&mut rng)).collect();
    let samples: Vec<usize> = (0..300).map(|i| 1000 - i).collect();
    let set =
        ContextSet::raw_units(&units, &samples, SymmetryGroup::trivial(DIM, 17, 4), 0.0).unwrap();
    assert_eq!(set.len(), 300);
    for (i, u) in units.iter().enumerate().step_by(17) {
        let id = set.identify(u).unwrap();
        assert_eq!(set.landmarks()[id.landmark].members[0].units, vec![i]);
        assert_eq!(id.distance, 0.0);
    }
}

#[test]
fn bad_input_to_build_is_rejected() {
    let group = square();
    assert!(matches!(
        ContextSet::build(vec![], group.clone(), 0.1),
        Err(ContextError::NoLandmarks)
    ));
    let ok = raw(vec![0.5; DIM], 1, 0);
    assert!(matches!(
        ContextSet::build(vec![ok.clone()], group.clone(), -1.0),
        Err(ContextError::MergeDistance(_))
    ));
    assert!(matches!(
        ContextSet::build(
            vec![ok.clone(), raw(vec![0.5; 3], 1, 1)],
            group.clone(),
            0.1
        ),
        Err(ContextError::PrototypeDimension {
            landmark: 1,
            expected: 32,
            found: 3
        })
    ));
    let mut nan = ok.clone();
    nan.prototype[4] = f32::NAN;
    assert!(matches!(
        ContextSet::build(vec![nan], group.clone(), 0.1),
        Err(ContextError::NonFinite { landmark: 0 })
    ));
    let mut no_fine = ok.clone();
    no_fine.fine.clear();
    assert!(matches!(
        ContextSet::build(vec![no_fine], group.clone(), 0.1),
        Err(ContextError::NoFineUnits { landmark: 0 })
    ));
    let set = ContextSet::build(vec![ok], group, 0.1).unwrap();
    assert!(matches!(
        set.identify(&[0.0; 31]),
        Err(ContextError::ObservationDimension {
            expected: 32,
            found: 31
        })
    ));
}

fn parts(set: &ContextSet) -> Vec<Landmark> {
    set.landmarks().to_vec()
}

#[test]
fn validate_catches_a_corrupted_index() {
    let (set, _) = nine(10);
    assert!(set.validate().is_ok());
    let group = set.group().clone();
    let rebuilt = ContextSet::from_parts(
        group.clone(),
        parts(&set),
        0.05,
        set.tau(),
        set.percentile(),
    )
    .unwrap();
    assert_eq!(rebuilt, set);

    let mut landmarks = parts(&set);
    landmarks[4].members[0].operator = 8;
    assert!(matches!(
        ContextSet::from_parts(group.clone(), landmarks, 0.05, None, None),
        Err(ContextError::Operator {
            landmark: 4,
            member: 0,
            operator: 8,
            elements: 8
        })
    ));
    let mut landmarks = parts(&set);
    landmarks[2].stabiliser.push(11);
    assert!(matches!(
        ContextSet::from_parts(group.clone(), landmarks, 0.05, None, None),
        Err(ContextError::Stabiliser {
            landmark: 2,
            element: 11,
            ..
        })
    ));
    let mut landmarks = parts(&set);
    landmarks[1].fine[0].pop();
    assert!(matches!(
        ContextSet::from_parts(group.clone(), landmarks, 0.05, None, None),
        Err(ContextError::FineDimension {
            landmark: 1,
            unit: 0,
            ..
        })
    ));
    let mut landmarks = parts(&set);
    landmarks[0].members.clear();
    assert!(matches!(
        ContextSet::from_parts(group.clone(), landmarks, 0.05, None, None),
        Err(ContextError::NoMembers { landmark: 0 })
    ));
    assert!(matches!(
        ContextSet::from_parts(group.clone(), parts(&set), 0.05, Some(-1.0), None),
        Err(ContextError::Tau(_))
    ));
    assert!(matches!(
        ContextSet::from_parts(group, vec![], 0.05, None, None),
        Err(ContextError::NoLandmarks)
    ));
}

#[test]
fn serde_round_trip_keeps_identification_and_rejects_corruption() {
    let (mut set, prototypes) = nine(11);
    let rows: Vec<f32> = prototypes.iter().flatten().map(|x| x * 0.95).collect();
    set.calibrate_tau(&rows, 90.0).unwrap();
    let json = serde_json::to_string(&set).unwrap();
    let back: ContextSet = serde_json::from_str(&json).unwrap();
    assert_eq!(back, set);
    let o: Vec<f32> = prototypes[3].iter().rev().copied().collect();
    assert_eq!(back.identify(&o).unwrap(), set.identify(&o).unwrap());

    let mut value: serde_json::Value = serde_json::from_str(&json).unwrap();
    value["landmarks"][2]["members"][0]["operator"] = serde_json::json!(42);
    let err = serde_json::from_value::<ContextSet>(value)
        .unwrap_err()
        .to_string();
    assert!(err.contains("operator 42"), "{err}");
    let mut value: serde_json::Value = serde_json::from_str(&json).unwrap();
    value["landmarks"][0]["prototype"]
        .as_array_mut()
        .unwrap()
        .pop();
    assert!(serde_json::from_value::<ContextSet>(value).is_err());
}
