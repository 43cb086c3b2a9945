//! The whole pipeline fit -> skeleton -> landmarks on data with a known number of modes.

use gng::landmarks::{LandmarkParams, Landmarks, persistence_diagram};
use gng::skeleton::Skeleton;
use gng::{GngParams, Samples};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

const DIM: usize = 8;

/// Blobs of 2000 samples with standard deviation `sd` around the given centres.
fn blobs(centres: &[[f32; DIM]], sd: f32, seed: u64) -> Vec<f32> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let normal = Normal::new(0.0f32, sd).unwrap();
    let mut out = Vec::new();
    for _ in 0..2000 {
        for c in centres {
            out.extend(c.iter().map(|&x| x + normal.sample(&mut rng)));
        }
    }
    out
}

fn pipeline(data: &[f32], seed: u64) -> (gng::GngModel, Skeleton, Samples<'_>) {
    let samples = Samples::new(data, DIM).unwrap();
    let params = GngParams::new()
        .max_nodes(90)
        .eps_b(0.1)
        .eps_n(0.002)
        .max_epochs(8);
    let model = params
        .check()
        .unwrap()
        .fit(&samples, &mut ChaCha8Rng::seed_from_u64(seed))
        .unwrap();
    let skeleton = Skeleton::from_model(&model);
    (model, skeleton, samples)
}

#[test]
fn three_separated_blobs_give_three_landmarks() {
    let mut centres = [[0.0f32; DIM]; 3];
    centres[1][0] = 1.0;
    centres[2][1] = 1.0;
    let data = blobs(&centres, 0.05, 1);
    let (model, skeleton, samples) = pipeline(&data, 2);
    let landmarks =
        Landmarks::find(&model, &skeleton, &samples, &LandmarkParams::default()).unwrap();
    assert_eq!(
        landmarks.len(),
        3,
        "diagram {:?}",
        persistence_diagram(&model, &skeleton, &samples, &LandmarkParams::default())
    );
    assert_eq!(landmarks.samples_per_landmark.iter().sum::<usize>(), 6000);
    // Each prototype sits near one distinct centre.
    let mut matched = [false; 3];
    for p in &landmarks.prototypes {
        let (c, d2) = centres
            .iter()
            .enumerate()
            .map(|(k, c)| {
                (
                    k,
                    c.iter().zip(p).map(|(a, b)| (a - b) * (a - b)).sum::<f32>(),
                )
            })
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap();
        assert!(d2 < 0.01, "prototype {p:?} is {d2} from centre {c}");
        matched[c] = true;
    }
    assert_eq!(matched, [true; 3]);
}
