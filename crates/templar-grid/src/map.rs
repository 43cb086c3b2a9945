//! Grid maps of rooms joined by corridors: the static walls of a world.
//!
//! A map starts as solid wall. Rectangular rooms are placed at random, each at least one wall
//! cell apart from the others; room `i > 0` is joined to a random earlier room by an L-shaped
//! corridor one cell wide (a random spanning tree, so the free space is connected), and a few
//! extra corridors close loops. A door is where a corridor breaks through a room's wall. The
//! outer border is always wall, and cells outside the map read as wall.

use rand::Rng;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::spec::MapSpec;

/// A cell `(x, y)`: x grows East, y grows North.
pub type Cell = (i32, i32);

/// The four unit moves in predicate order: East, North, West, South (index x 90 degrees).
pub const DIRECTIONS: [Cell; 4] = [(1, 0), (0, 1), (-1, 0), (0, -1)];

/// Placement attempts per wanted room before the map settles for fewer.
const ROOM_ATTEMPTS: usize = 40;

/// Why a map could not be generated.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum MapError {
    /// No room fitted (only for specs whose rooms barely fit the map).
    #[error("no room fitted into a {width}x{height} map after {attempts} attempts")]
    NoRoom {
        /// Map width.
        width: usize,
        /// Map height.
        height: usize,
        /// Placement attempts made.
        attempts: usize,
    },
}

/// A rectangle of free cells: `x0..x0 + width`, `y0..y0 + height`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Room {
    /// West-most column.
    pub x0: i32,
    /// South-most row.
    pub y0: i32,
    /// Columns.
    pub width: i32,
    /// Rows.
    pub height: i32,
}

impl Room {
    /// Whether the two rooms, each grown by one wall cell, overlap (then no wall separates them).
    fn touches(&self, other: &Room) -> bool {
        self.x0 - 1 < other.x0 + other.width
            && other.x0 - 1 < self.x0 + self.width
            && self.y0 - 1 < other.y0 + other.height
            && other.y0 - 1 < self.y0 + self.height
    }

    /// The room's central cell.
    pub fn centre(&self) -> Cell {
        (self.x0 + self.width / 2, self.y0 + self.height / 2)
    }
}

/// The static walls of a world, row-major from the South-West corner.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Map {
    width: usize,
    height: usize,
    walls: Vec<bool>,
    rooms: Vec<Room>,
}

impl Map {
    /// A map of `width x height` cells, wall where `walls[y * width + x]`; `None` when the
    /// lengths disagree.
    pub fn from_walls(width: usize, height: usize, walls: Vec<bool>) -> Option<Self> {
        (walls.len() == width * height).then_some(Self {
            width,
            height,
            walls,
            rooms: Vec::new(),
        })
    }

    /// A random map of rooms and corridors drawn from `rng` (the world's GEOMETRY stream);
    /// `spec` must be valid.
    pub fn generate(spec: &MapSpec, rng: &mut impl Rng) -> Result<Self, MapError> {
        let width = rng.random_range(spec.size_min..=spec.size_max);
        let height = rng.random_range(spec.size_min..=spec.size_max);
        let mut map = Self {
            width,
            height,
            walls: vec![true; width * height],
            rooms: Vec::new(),
        };
        let wanted = rng.random_range(spec.rooms_min..=spec.rooms_max);
        let attempts = wanted * ROOM_ATTEMPTS;
        for _ in 0..attempts {
            if map.rooms.len() == wanted {
                break;
            }
            let room_width =
                rng.random_range(spec.room_side_min..=spec.room_side_max.min(width - 2));
            let room_height =
                rng.random_range(spec.room_side_min..=spec.room_side_max.min(height - 2));
            let room = Room {
                x0: rng.random_range(1..=width - 1 - room_width) as i32,
                y0: rng.random_range(1..=height - 1 - room_height) as i32,
                width: room_width as i32,
                height: room_height as i32,
            };
            if map.rooms.iter().all(|r| !r.touches(&room)) {
                map.rooms.push(room);
            }
        }
        if map.rooms.is_empty() {
            return Err(MapError::NoRoom {
                width,
                height,
                attempts,
            });
        }
        for room in map.rooms.clone() {
            for y in room.y0..room.y0 + room.height {
                for x in room.x0..room.x0 + room.width {
                    map.set_free((x, y));
                }
            }
        }
        for i in 1..map.rooms.len() {
            let j = rng.random_range(0..i);
            map.carve_corridor(map.rooms[i].centre(), map.rooms[j].centre(), rng);
        }
        if map.rooms.len() >= 2 {
            for _ in 0..spec.extra_corridors {
                let i = rng.random_range(0..map.rooms.len());
                let j = rng.random_range(0..map.rooms.len());
                map.carve_corridor(map.rooms[i].centre(), map.rooms[j].centre(), rng);
            }
        }
        Ok(map)
    }

    /// Carves an L-shaped corridor from `a` to `b`, horizontal leg first or last at random.
    fn carve_corridor(&mut self, a: Cell, b: Cell, rng: &mut impl Rng) {
        let corner = if rng.random::<bool>() {
            (b.0, a.1)
        } else {
            (a.0, b.1)
        };
        for (from, to) in [(a, corner), (corner, b)] {
            let (dx, dy) = ((to.0 - from.0).signum(), (to.1 - from.1).signum());
            let mut c = from;
            self.set_free(c);
            while c != to {
                c = (c.0 + dx, c.1 + dy);
                self.set_free(c);
            }
        }
    }

    fn index(&self, (x, y): Cell) -> Option<usize> {
        let inside = x >= 0 && y >= 0 && (x as usize) < self.width && (y as usize) < self.height;
        inside.then(|| y as usize * self.width + x as usize)
    }

    fn set_free(&mut self, c: Cell) {
        if let Some(i) = self.index(c) {
            self.walls[i] = false;
        }
    }

    /// Width in cells.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Height in cells.
    pub fn height(&self) -> usize {
        self.height
    }

    /// The rooms placed (empty for a map made from walls).
    pub fn rooms(&self) -> &[Room] {
        &self.rooms
    }

    /// Whether `c` is wall; cells outside the map are.
    pub fn is_wall(&self, c: Cell) -> bool {
        self.index(c).is_none_or(|i| self.walls[i])
    }

    /// Every free cell, row-major.
    pub fn free_cells(&self) -> Vec<Cell> {
        (0..self.height as i32)
            .flat_map(|y| (0..self.width as i32).map(move |x| (x, y)))
            .filter(|&c| !self.is_wall(c))
            .collect()
    }

    /// The walls as one byte per cell (for determinism checks and files).
    pub fn to_bytes(&self) -> Vec<u8> {
        self.walls.iter().map(|&w| u8::from(w)).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn outside_cells_are_walls() {
        let map = Map::from_walls(2, 1, vec![false, false]).unwrap();
        assert!(!map.is_wall((1, 0)));
        assert!(map.is_wall((2, 0)));
        assert!(map.is_wall((-1, 0)));
        assert!(map.is_wall((0, 1)));
        assert!(Map::from_walls(2, 2, vec![false]).is_none());
    }

    #[test]
    fn rooms_one_wall_apart_do_not_touch_but_adjacent_ones_do() {
        let a = Room {
            x0: 1,
            y0: 1,
            width: 3,
            height: 3,
        };
        let apart = Room { x0: 5, ..a };
        let adjacent = Room { x0: 4, ..a };
        assert!(!a.touches(&apart));
        assert!(a.touches(&adjacent));
    }
}
