//! BFS shortest paths against a brute force on small random maps: the minimum length over
//! every simple path (depth-first enumeration).

use std::collections::HashSet;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use templar_grid::map::{Cell, DIRECTIONS, Map};
use templar_grid::plan::Snapshot;

/// The shortest simple path from `c` to `goal` avoiding `visited`, by trying them all.
fn brute(snapshot: &Snapshot, c: Cell, goal: Cell, visited: &mut HashSet<Cell>) -> Option<usize> {
    if c == goal {
        return Some(0);
    }
    let mut best = None;
    for d in DIRECTIONS {
        let n = (c.0 + d.0, c.1 + d.1);
        if snapshot.is_free(n) && visited.insert(n) {
            if let Some(rest) = brute(snapshot, n, goal, visited) {
                best = Some(best.map_or(rest + 1, |b: usize| b.min(rest + 1)));
            }
            visited.remove(&n);
        }
    }
    best
}

#[test]
fn bfs_matches_the_brute_force_minimum_on_small_maps() {
    let mut rng = ChaCha8Rng::seed_from_u64(21);
    let mut connected = 0;
    for _ in 0..300 {
        let (w, h) = (rng.random_range(2..=5), rng.random_range(2..=5));
        let walls = (0..w * h).map(|_| rng.random_bool(0.3)).collect();
        let map = Map::from_walls(w, h, walls).unwrap();
        let occupied: HashSet<Cell> = map
            .free_cells()
            .into_iter()
            .filter(|_| rng.random_bool(0.1))
            .collect();
        let snapshot = Snapshot {
            map: &map,
            occupied: &occupied,
        };
        let free: Vec<Cell> = map.free_cells();
        for &a in &free {
            for &b in &free {
                let expected = if snapshot.is_free(a) && snapshot.is_free(b) {
                    brute(&snapshot, a, b, &mut HashSet::from([a]))
                } else {
                    None
                };
                let path = snapshot.shortest_path(a, b);
                assert_eq!(
                    path.as_ref().map(|p| p.len() - 1),
                    expected,
                    "{a:?} -> {b:?}"
                );
                if let Some(p) = path {
                    connected += 1;
                    assert_eq!((p[0], p[p.len() - 1]), (a, b));
                    for s in p.windows(2) {
                        let step = (s[0].0 - s[1].0).abs() + (s[0].1 - s[1].1).abs();
                        assert!(step == 1 && snapshot.is_free(s[1]));
                    }
                }
            }
        }
    }
    assert!(
        connected > 1000,
        "too few connected pairs to mean anything: {connected}"
    );
}
