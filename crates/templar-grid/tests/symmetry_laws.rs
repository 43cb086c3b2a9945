//! D4 on the patch, the actions and the predicates: group laws on random patches, and
//! equivariance with the world (observing a rotated world = rotating the observation; moving
//! in a rotated world = rotating the move; predicates follow).

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use templar::symmetry::square::{ELEMENTS, lattice_map};
use templar_grid::agent::{ACTIONS, MOVES, PREDICATES, WAIT, predicates_hold};
use templar_grid::map::{Cell, DIRECTIONS, Map};
use templar_grid::obstacles::Obstacles;
use templar_grid::patch::{self, DIM};

fn random_patch(rng: &mut ChaCha8Rng) -> Vec<f32> {
    (0..DIM)
        .map(|_| f32::from(u8::from(rng.random_bool(0.4))))
        .collect()
}

#[test]
fn composition_identity_and_inverse_hold_on_patches() {
    let group = patch::group().unwrap();
    assert_eq!(group.len(), 8);
    assert_eq!(group.observation_dim(), DIM);
    assert_eq!(group.actions(), ACTIONS);
    assert_eq!(group.predicates(), PREDICATES);
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let (mut a, mut b, mut c) = (vec![0.0; DIM], vec![0.0; DIM], vec![0.0; DIM]);
    for _ in 0..100 {
        let o = random_patch(&mut rng);
        for g in 0..8 {
            for h in 0..8 {
                // (g o h).o = g.(h.o)
                group.act_observation(h, &o, &mut a).unwrap();
                group.act_observation(g, &a, &mut b).unwrap();
                let gh = group.compose(g, h).unwrap();
                group.act_observation(gh, &o, &mut c).unwrap();
                assert_eq!(b, c);
            }
            let inv = group.inverse(g).unwrap();
            group.act_observation(g, &o, &mut a).unwrap();
            group.act_observation(inv, &a, &mut b).unwrap();
            assert_eq!(b, o);
        }
        group.act_observation(0, &o, &mut a).unwrap();
        assert_eq!(a, o);
    }
}

/// The image of `map` under element `(turns, mirrored)`, placed so that coordinates stay
/// non-negative, with the map of a cell.
fn transform_map(map: &Map, turns: usize, mirrored: bool) -> (Map, impl Fn(Cell) -> Cell) {
    let n = map.width() as i32; // square maps only
    let centre = move |c: Cell| (2 * c.0 - (n - 1), 2 * c.1 - (n - 1)); // doubled, centred
    let back = move |c: Cell| ((c.0 + n - 1) / 2, (c.1 + n - 1) / 2);
    let image = move |c: Cell| back(lattice_map(centre(c), turns, mirrored));
    let mut walls = vec![true; (n * n) as usize];
    for y in 0..n {
        for x in 0..n {
            let (ix, iy) = image((x, y));
            walls[(iy * n + ix) as usize] = map.is_wall((x, y));
        }
    }
    (
        Map::from_walls(n as usize, n as usize, walls).unwrap(),
        image,
    )
}

#[test]
fn observing_a_transformed_world_is_transforming_the_observation() {
    let group = patch::group().unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let none = Obstacles::new(Vec::new(), 0.0, 0);
    let (mut seen, mut rotated) = (vec![0.0; DIM], vec![0.0; DIM]);
    for _ in 0..50 {
        let n = 9;
        let walls = (0..n * n).map(|_| rng.random_bool(0.35)).collect();
        let map = Map::from_walls(n, n, walls).unwrap();
        for (g, &(name, turns, mirrored)) in ELEMENTS.iter().enumerate() {
            let (image_map, image) = transform_map(&map, turns, mirrored);
            for c in map.free_cells() {
                patch::observe(&map, &none, c, &mut seen);
                group.act_observation(g, &seen, &mut rotated).unwrap();
                let mut direct = vec![0.0; DIM];
                patch::observe(&image_map, &none, image(c), &mut direct);
                assert_eq!(rotated, direct, "{name} at {c:?}");
            }
        }
    }
}

#[test]
fn actions_and_predicates_transform_like_their_directions() {
    let group = patch::group().unwrap();
    for (g, &(name, turns, mirrored)) in ELEMENTS.iter().enumerate() {
        for (a, &d) in DIRECTIONS.iter().enumerate().take(MOVES) {
            let image = group.act_action(g, a).unwrap();
            assert_eq!(DIRECTIONS[image], lattice_map(d, turns, mirrored), "{name}");
        }
        assert_eq!(group.act_action(g, WAIT), Some(WAIT));
        for p in 0..PREDICATES {
            let gp = group.act_predicate(g, p).unwrap();
            for dx in -2..=2 {
                for dy in -2..=2 {
                    let gd = lattice_map((dx, dy), turns, mirrored);
                    assert_eq!(predicates_hold(&[p], (dx, dy)), predicates_hold(&[gp], gd));
                }
            }
        }
    }
}
