//! The optimal reference: BFS shortest paths on the static snapshot (walls plus the obstacles
//! frozen at t = 0), 4-connected, one cell per step.

use std::collections::HashSet;

use crate::map::{Cell, DIRECTIONS, Map};

/// Cells an agent may not enter in a snapshot: the walls and a set of occupied cells.
#[derive(Debug, Clone, Copy)]
pub struct Snapshot<'a> {
    /// The static walls.
    pub map: &'a Map,
    /// Cells occupied by frozen obstacles.
    pub occupied: &'a HashSet<Cell>,
}

impl Snapshot<'_> {
    /// Whether `c` is free of walls and obstacles.
    pub fn is_free(&self, c: Cell) -> bool {
        !self.map.is_wall(c) && !self.occupied.contains(&c)
    }

    /// The free 4-neighbours of `c`, East, North, West, South.
    pub fn neighbours(&self, c: Cell) -> impl Iterator<Item = Cell> + '_ {
        DIRECTIONS
            .iter()
            .map(move |d| (c.0 + d.0, c.1 + d.1))
            .filter(|&n| self.is_free(n))
    }

    /// A shortest path from `start` to `goal` (both ends included); `None` when they are not
    /// connected or either is blocked.
    pub fn shortest_path(&self, start: Cell, goal: Cell) -> Option<Vec<Cell>> {
        if !self.is_free(start) || !self.is_free(goal) {
            return None;
        }
        pathfinding::prelude::bfs(&start, |&c| self.neighbours(c), |&c| c == goal)
    }

    /// The length `L*` of a shortest path in moves.
    pub fn distance(&self, start: Cell, goal: Cell) -> Option<usize> {
        self.shortest_path(start, goal).map(|p| p.len() - 1)
    }

    /// Every free cell reachable from `start` with its BFS distance, in BFS order.
    pub fn distances_from(&self, start: Cell) -> Vec<(Cell, usize)> {
        if !self.is_free(start) {
            return Vec::new();
        }
        let mut seen = HashSet::from([start]);
        let mut order = vec![(start, 0)];
        let mut head = 0;
        while let Some(&(c, d)) = order.get(head) {
            head += 1;
            for n in self.neighbours(c) {
                if seen.insert(n) {
                    order.push((n, d + 1));
                }
            }
        }
        order
    }
}
