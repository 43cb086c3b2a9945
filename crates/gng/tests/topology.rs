//! Fits on data of known topology and checks what the network learned.

use gng::{GngModel, GngParams, Samples};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn ring(rng: &mut impl Rng, n: usize, cx: f32, cy: f32, r: f32, width: f32, out: &mut Vec<f32>) {
    for _ in 0..n {
        let t = rng.random_range(0.0..std::f32::consts::TAU);
        let rr = r + rng.random_range(-width..width);
        out.push(cx + rr * t.cos());
        out.push(cy + rr * t.sin());
    }
}

fn two_rings(seed: u64) -> Vec<f32> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut data = Vec::new();
    ring(&mut rng, 2000, 0.0, 0.0, 1.0, 0.05, &mut data);
    ring(&mut rng, 2000, 4.0, 0.0, 1.0, 0.05, &mut data);
    data
}

fn fit_2d(data: &[f32], max_nodes: usize, epochs: usize, seed: u64) -> GngModel {
    let samples = Samples::new(data, 2).unwrap();
    let params = GngParams::new()
        .max_nodes(max_nodes)
        .eps_b(0.2)
        .eps_n(0.006)
        .max_epochs(epochs)
        .check()
        .unwrap();
    params
        .fit(&samples, &mut ChaCha8Rng::seed_from_u64(seed))
        .unwrap()
}

#[test]
fn two_rings_give_two_components_and_low_topographic_error() {
    let data = two_rings(1);
    let model = fit_2d(&data, 60, 10, 2);
    let samples = Samples::new(&data, 2).unwrap();
    assert_eq!(model.len(), 60);
    assert_eq!(model.component_count(), 2);
    let te = gng::metrics::topographic_error(&model, &samples);
    assert!(te < 0.05, "topographic error {te}");
    // Ring width 0.1 and 30 units per ring of circumference 6.3: residuals well under 0.1.
    let qe = gng::metrics::quantisation_error(&model, &samples);
    assert!(qe < 0.1, "quantisation error {qe}");
    // Every unit lies on one of the rings.
    for i in 0..model.len() {
        let w = model.weights(i);
        let r0 = w[0].hypot(w[1]);
        let r1 = (w[0] - 4.0).hypot(w[1]);
        assert!(
            (r0 - 1.0).abs() < 0.1 || (r1 - 1.0).abs() < 0.1,
            "unit {i} at {w:?}"
        );
    }
}

#[test]
fn a_line_gives_a_chain() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let data: Vec<f32> = (0..3000)
        .flat_map(|_| {
            [
                rng.random_range(0.0..10.0f32),
                rng.random_range(-0.01..0.01f32),
            ]
        })
        .collect();
    let model = fit_2d(&data, 20, 10, 4);
    assert_eq!(model.component_count(), 1);
    // A chain of n units has n - 1 edges and no unit has more than two neighbours.
    assert_eq!(model.edge_count(), model.len() - 1);
    assert!((0..model.len()).all(|i| model.neighbours(i).len() <= 2));
}

#[test]
fn a_filled_square_is_one_component() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let data: Vec<f32> = (0..8000).map(|_| rng.random_range(0.0..1.0f32)).collect();
    let model = fit_2d(&data, 100, 5, 6);
    assert_eq!(model.component_count(), 1);
    // A 2-D triangulation-like graph has more edges than a tree.
    assert!(
        model.edge_count() > model.len() + model.len() / 2,
        "{} edges",
        model.edge_count()
    );
}

#[test]
fn same_seed_gives_identical_model() {
    let data = two_rings(7);
    let a = serde_json::to_vec(&fit_2d(&data, 40, 3, 9)).unwrap();
    let b = serde_json::to_vec(&fit_2d(&data, 40, 3, 9)).unwrap();
    let c = serde_json::to_vec(&fit_2d(&data, 40, 3, 10)).unwrap();
    assert_eq!(a, b);
    assert_ne!(a, c);
}

#[test]
fn model_round_trips_through_json() {
    let data = two_rings(11);
    let model = fit_2d(&data, 30, 2, 12);
    let back: GngModel = serde_json::from_slice(&serde_json::to_vec(&model).unwrap()).unwrap();
    // serde_json parses f64 to within one ulp (no `float_roundtrip` feature): errors approx.
    assert_eq!(back.all_weights(), model.all_weights());
    assert_eq!(back.edges_with_age(), model.edges_with_age());
    assert_eq!(back.samples_seen(), model.samples_seen());
    for i in 0..model.len() {
        assert_eq!(back.neighbours(i), model.neighbours(i));
        assert!((back.error(i) - model.error(i)).abs() <= 1e-12 * model.error(i).abs());
    }
}

#[test]
fn partial_fit_grows_and_adapts_an_existing_model() {
    let data = two_rings(13);
    let samples = Samples::new(&data, 2).unwrap();
    let small = GngParams::new()
        .max_nodes(10)
        .eps_b(0.2)
        .eps_n(0.006)
        .max_epochs(1);
    let mut rng = ChaCha8Rng::seed_from_u64(14);
    let mut model = small
        .clone()
        .check()
        .unwrap()
        .fit(&samples, &mut rng)
        .unwrap();
    assert_eq!(model.len(), 10);
    let qe_before = gng::metrics::quantisation_error(&model, &samples);
    let seen = model.samples_seen();
    let grown = small.max_nodes(60).max_epochs(5).check().unwrap();
    model.partial_fit(&grown, &samples, &mut rng).unwrap();
    assert_eq!(model.len(), 60);
    assert_eq!(model.samples_seen(), seen + 5 * 4000);
    let qe_after = gng::metrics::quantisation_error(&model, &samples);
    assert!(qe_after < 0.5 * qe_before, "{qe_before} -> {qe_after}");

    let wrong = Samples::new(&[0.0; 3], 3).unwrap();
    assert!(matches!(
        model.partial_fit(&grown, &wrong, &mut rng),
        Err(gng::GngError::DimensionMismatch { model: 2, data: 3 })
    ));
}

#[test]
fn target_quantisation_error_stops_early() {
    let data = two_rings(15);
    let samples = Samples::new(&data, 2).unwrap();
    let params = GngParams::new()
        .max_nodes(60)
        .eps_b(0.2)
        .max_epochs(50)
        .target_quantisation_error(Some(0.2));
    let model = params
        .check()
        .unwrap()
        .fit(&samples, &mut ChaCha8Rng::seed_from_u64(16))
        .unwrap();
    assert!(
        model.samples_seen() < 50 * 4000,
        "ran all {} samples",
        model.samples_seen()
    );
}
