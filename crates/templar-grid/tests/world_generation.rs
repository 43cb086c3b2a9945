//! World generation invariants over many seeds: sizes in range, border walls, connected free
//! space, obstacles on distinct free cells, start and goal connected and far enough apart.

use std::collections::HashSet;

use templar_grid::map::{Cell, DIRECTIONS, Map};
use templar_grid::spec::{GridSpec, MapSpec};
use templar_grid::streams::{Population, world_seed};
use templar_grid::world::World;

/// Free cells reachable from `start` through free cells (walls only), by flood fill.
fn flood(map: &Map, start: Cell) -> HashSet<Cell> {
    let mut seen = HashSet::from([start]);
    let mut stack = vec![start];
    while let Some(c) = stack.pop() {
        for d in DIRECTIONS {
            let n = (c.0 + d.0, c.1 + d.1);
            if !map.is_wall(n) && seen.insert(n) {
                stack.push(n);
            }
        }
    }
    seen
}

fn worlds(spec: &MapSpec, count: u64) -> impl Iterator<Item = World> + '_ {
    (0..count).map(|i| World::generate(spec, world_seed(11, Population::Training, i)).unwrap())
}

#[test]
fn sizes_lie_in_range_and_the_border_is_wall() {
    let spec = GridSpec::default().map;
    let mut sizes = HashSet::new();
    for w in worlds(&spec, 200) {
        let (width, height) = (w.map.width(), w.map.height());
        assert!((spec.size_min..=spec.size_max).contains(&width));
        assert!((spec.size_min..=spec.size_max).contains(&height));
        sizes.insert(width);
        for x in 0..width as i32 {
            assert!(w.map.is_wall((x, 0)) && w.map.is_wall((x, height as i32 - 1)));
        }
        for y in 0..height as i32 {
            assert!(w.map.is_wall((0, y)) && w.map.is_wall((width as i32 - 1, y)));
        }
    }
    // The sizes vary over the range, not one size.
    assert!(sizes.len() > 20, "{sizes:?}");
}

#[test]
fn free_space_is_connected_and_rooms_are_free() {
    let spec = GridSpec::default().map;
    for w in worlds(&spec, 200) {
        let free: HashSet<Cell> = w.map.free_cells().into_iter().collect();
        assert_eq!(flood(&w.map, w.start), free, "world {}", w.seed);
        assert!(!w.map.rooms().is_empty());
        for r in w.map.rooms() {
            assert!(!w.map.is_wall(r.centre()));
        }
    }
}

#[test]
fn obstacles_start_and_goal_are_distinct_free_cells_connected_in_the_snapshot() {
    let spec = GridSpec::default().map;
    for w in worlds(&spec, 200) {
        let obstacles: HashSet<Cell> = w.obstacles.iter().copied().collect();
        assert_eq!(obstacles.len(), w.obstacles.len());
        assert!(w.obstacles.len() <= spec.obstacles_max);
        for &c in &w.obstacles {
            assert!(!w.map.is_wall(c));
        }
        for c in [w.start, w.goal] {
            assert!(!w.map.is_wall(c) && !obstacles.contains(&c));
        }
        let length = w.optimal_length().expect("start and goal connected");
        assert!(length >= spec.start_goal_min_distance, "world {}", w.seed);
        // The Manhattan distance bounds any 4-connected path from below.
        let manhattan = (w.start.0 - w.goal.0).abs() + (w.start.1 - w.goal.1).abs();
        assert!(length >= manhattan as usize);
    }
}

#[test]
fn obstacles_walk_on_distinct_free_cells() {
    let spec = GridSpec::default().map;
    let mut moved = 0;
    for w in worlds(&spec, 20) {
        let mut obstacles = w.obstacles();
        for _ in 0..300 {
            let before = obstacles.cells().to_vec();
            obstacles.step(&w.map);
            let cells = obstacles.cells();
            let distinct: HashSet<&Cell> = cells.iter().collect();
            assert_eq!(distinct.len(), cells.len());
            for (a, b) in before.iter().zip(cells) {
                assert!(!w.map.is_wall(*b));
                let step = (a.0 - b.0).abs() + (a.1 - b.1).abs();
                assert!(step <= 1);
                moved += step;
            }
        }
    }
    assert!(moved > 1000, "obstacles barely moved: {moved}");
}

#[test]
fn a_spec_whose_rooms_cannot_fit_is_refused_not_looped() {
    let mut spec = GridSpec::default();
    spec.map.room_side_max = 30;
    assert!(spec.validate().is_err());
}
