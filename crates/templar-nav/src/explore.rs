//! Random exploration (paper sections 3 and 5): the observations the contexts are learned from.
//!
//! The controller keeps a uniformly random heading and draws a new one with probability
//! `turn_probability` per step and always after a blocked move, at full speed. Persistence makes
//! the walk cross rooms, follow corridors and reach corners instead of dithering in open space,
//! so the observations cover the structures the landmarks should describe.
//!
//! [`collect_observations`] explores `explore.worlds` training worlds for `explore.steps` steps
//! each, one observation (the ring of ranges) per step, worlds in parallel and concatenated in
//! world order: every world uses only its own streams, so the result is bit-identical whatever
//! the number of threads.

use std::path::{Path, PathBuf};

use rand::Rng;
use rayon::prelude::*;
use templar::progress::{Progress, Stage};
use thiserror::Error;

use crate::actions::Action;
use crate::experiment::{ExperimentError, ExperimentSpec};
use crate::sim::Simulation;
use crate::spec::NavSpec;
use crate::streams::{self, WorldKind};
use crate::world::{World, WorldError};

/// Why exploration, or reading or writing its observations, failed.
#[derive(Debug, Error)]
pub enum ExploreError {
    /// The spec is invalid.
    #[error(transparent)]
    Spec(#[from] ExperimentError),
    /// A training world could not be generated.
    #[error("training world {index} (seed {seed}): {source}")]
    World {
        /// Index of the world among the training worlds.
        index: usize,
        /// Its seed.
        seed: u64,
        /// Why.
        #[source]
        source: WorldError,
    },
    /// A file could not be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// The file is not an observation file this module writes.
    #[error("{}: {reason}", path.display())]
    Format {
        /// The file.
        path: PathBuf,
        /// What is wrong with it.
        reason: String,
    },
}

/// Observations from exploration, row-major: row `k` is the ring of ranges at one step.
#[derive(Debug, Clone, PartialEq)]
pub struct Observations {
    /// `rows() * dim` normalised ranges.
    pub data: Vec<f32>,
    /// Entries per observation (the number of rays).
    pub dim: usize,
    /// Worlds explored (rows are grouped by world, in world order).
    pub worlds: usize,
}

/// The random exploration controller's state: the persistent heading and its own stream.
#[derive(Debug, Clone)]
pub struct RandomWalk<R> {
    heading: f32,
    turn_probability: f32,
    rng: R,
}

impl<R: Rng> RandomWalk<R> {
    /// A walk that starts on a uniformly random heading.
    pub fn new(turn_probability: f32, mut rng: R) -> Self {
        let heading = rng.random_range(0.0..std::f32::consts::TAU);
        Self {
            heading,
            turn_probability,
            rng,
        }
    }

    /// The next action: full speed on the current heading, first redrawn with probability
    /// `turn_probability` or unconditionally when the previous move was `blocked`.
    pub fn act(&mut self, blocked: bool) -> Action {
        // Draw the coin every step so the stream does not depend on collisions.
        let turn = self.rng.random::<f32>() < self.turn_probability;
        if turn || blocked {
            self.heading = self.rng.random_range(0.0..std::f32::consts::TAU);
        }
        Action {
            heading: self.heading,
            speed: 1.0,
        }
    }
}

/// Explores one world for `steps` steps from its start and appends one observation per step
/// to `out`; the controller uses the world's CONTROLLER stream.
pub fn explore_world(
    spec: &NavSpec,
    world: &World,
    steps: usize,
    turn_probability: f32,
    out: &mut Vec<f32>,
) {
    let mut sim = Simulation::new(spec, world, world.start, world.seed);
    let mut walk = RandomWalk::new(
        turn_probability,
        streams::world_stream(world.seed, streams::CONTROLLER),
    );
    let dim = sim.rays();
    let mut blocked = false;
    out.reserve(steps * dim);
    for _ in 0..steps {
        let start = out.len();
        out.resize(start + dim, 0.0);
        sim.observe(&mut out[start..]);
        blocked = sim.step(walk.act(blocked)).blocked;
    }
}

/// Explores the spec's training worlds (`streams::world_seed(spec.seed, Training, i)`),
/// in parallel on the current rayon pool; `progress` gets the stage [`Stage::Explore`] and one
/// tick per finished world (from any thread).
pub fn collect_observations(
    spec: &ExperimentSpec,
    progress: &dyn Progress,
) -> Result<Observations, ExploreError> {
    spec.validate()?;
    progress.stage(Stage::Explore, spec.explore.worlds as u64);
    let nav = spec.nav();
    let explore = &spec.explore;
    let per_world: Vec<Vec<f32>> = (0..explore.worlds)
        .into_par_iter()
        .map(|index| {
            let seed = streams::world_seed(spec.seed, WorldKind::Training, index as u64);
            let world = World::generate(&nav, seed).map_err(|source| ExploreError::World {
                index,
                seed,
                source,
            })?;
            let mut rows = Vec::new();
            explore_world(
                &nav,
                &world,
                explore.steps,
                explore.turn_probability,
                &mut rows,
            );
            progress.tick();
            Ok(rows)
        })
        .collect::<Result<_, ExploreError>>()?;
    Ok(Observations {
        data: per_world.concat(),
        dim: nav.sensors.rays,
        worlds: explore.worlds,
    })
}

/// Magic of the `.bin` format: 8 bytes, then `u32` version, `u32` dim, `u64` rows, then the
/// values, all little-endian.
const BIN_MAGIC: &[u8; 8] = b"TMPLOBS\0";
const BIN_VERSION: u32 = 1;
const NPY_MAGIC: &[u8; 6] = b"\x93NUMPY";

impl Observations {
    /// Number of observations.
    pub fn rows(&self) -> usize {
        self.data.len().checked_div(self.dim).unwrap_or(0)
    }

    /// Observation `i`.
    pub fn row(&self, i: usize) -> Option<&[f32]> {
        self.data.get(i * self.dim..(i + 1) * self.dim)
    }

    /// The file as NumPy `.npy` 1.0: float32 little-endian (`<f4`), C order, shape
    /// `(rows, dim)`, header padded to a multiple of 64 bytes.
    pub fn to_npy_bytes(&self) -> Vec<u8> {
        let dict = format!(
            "{{'descr': '<f4', 'fortran_order': False, 'shape': ({}, {}), }}",
            self.rows(),
            self.dim
        );
        // Magic (6) + version (2) + header length (2) + dict + padding + '\n'.
        let unpadded = 10 + dict.len() + 1;
        let padding = (64 - unpadded % 64) % 64;
        let header_len = dict.len() + padding + 1;
        let mut bytes = Vec::with_capacity(10 + header_len + 4 * self.data.len());
        bytes.extend_from_slice(NPY_MAGIC);
        bytes.extend_from_slice(&[1, 0]);
        // Bounded: the dict is under 100 bytes.
        bytes.extend_from_slice(&(header_len as u16).to_le_bytes());
        bytes.extend_from_slice(dict.as_bytes());
        bytes.extend(std::iter::repeat_n(b' ', padding));
        bytes.push(b'\n');
        for x in &self.data {
            bytes.extend_from_slice(&x.to_le_bytes());
        }
        bytes
    }

    /// Parses what [`Observations::to_npy_bytes`] writes (any `.npy` 1.0/2.0 file of 2-D
    /// little-endian float32 in C order); `worlds` is unknown in the format and set to 0.
    pub fn from_npy_bytes(bytes: &[u8]) -> Result<Self, String> {
        if bytes.len() < 10 || &bytes[..6] != NPY_MAGIC {
            return Err("not a .npy file (bad magic)".into());
        }
        let (header_len, start) = match bytes[6] {
            1 => (u16::from_le_bytes([bytes[8], bytes[9]]) as usize, 10),
            2 | 3 if bytes.len() >= 12 => (
                u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize,
                12,
            ),
            v => return Err(format!("unsupported .npy version {v}")),
        };
        let header = bytes
            .get(start..start + header_len)
            .ok_or("truncated .npy header")?;
        let header = std::str::from_utf8(header).map_err(|_| "header is not text")?;
        let compact: String = header.chars().filter(|c| !c.is_whitespace()).collect();
        if !compact.contains("'descr':'<f4'") {
            return Err(format!("dtype must be '<f4', header is {}", header.trim()));
        }
        if !compact.contains("'fortran_order':False") {
            return Err("Fortran order is not supported".into());
        }
        let shape = compact
            .split("'shape':(")
            .nth(1)
            .and_then(|s| s.split(')').next())
            .ok_or("header has no shape")?;
        let dims: Vec<usize> = shape
            .split(',')
            .filter(|s| !s.is_empty())
            .map(|s| {
                s.parse::<usize>()
                    .map_err(|_| format!("bad shape ({shape})"))
            })
            .collect::<Result<_, _>>()?;
        let [rows, dim] = dims[..] else {
            return Err(format!("shape must be 2-D, got ({shape})"));
        };
        Ok(Self {
            data: rows_of_floats(&bytes[start + header_len..], rows, dim)?,
            dim,
            worlds: 0,
        })
    }

    /// The simple `.bin` format: magic `TMPLOBS\0`, `u32` version 1, `u32` dim, `u64` rows,
    /// `u64` worlds, then the values as little-endian f32.
    pub fn to_bin_bytes(&self) -> Vec<u8> {
        let mut bytes = Vec::with_capacity(32 + 4 * self.data.len());
        bytes.extend_from_slice(BIN_MAGIC);
        bytes.extend_from_slice(&BIN_VERSION.to_le_bytes());
        bytes.extend_from_slice(&(self.dim as u32).to_le_bytes());
        bytes.extend_from_slice(&(self.rows() as u64).to_le_bytes());
        bytes.extend_from_slice(&(self.worlds as u64).to_le_bytes());
        for x in &self.data {
            bytes.extend_from_slice(&x.to_le_bytes());
        }
        bytes
    }

    /// Parses what [`Observations::to_bin_bytes`] writes.
    pub fn from_bin_bytes(bytes: &[u8]) -> Result<Self, String> {
        if bytes.len() < 32 || &bytes[..8] != BIN_MAGIC {
            return Err("not a templar observation file (bad magic)".into());
        }
        let u32_at =
            |i: usize| u32::from_le_bytes([bytes[i], bytes[i + 1], bytes[i + 2], bytes[i + 3]]);
        let u64_at = |i: usize| {
            let mut b = [0u8; 8];
            b.copy_from_slice(&bytes[i..i + 8]);
            u64::from_le_bytes(b)
        };
        let version = u32_at(8);
        if version != BIN_VERSION {
            return Err(format!(
                "unsupported version {version} (accepted: {BIN_VERSION})"
            ));
        }
        let dim = u32_at(12) as usize;
        let rows = usize::try_from(u64_at(16)).map_err(|_| "row count too large")?;
        let worlds = usize::try_from(u64_at(24)).map_err(|_| "world count too large")?;
        Ok(Self {
            data: rows_of_floats(&bytes[32..], rows, dim)?,
            dim,
            worlds,
        })
    }

    /// Writes `.npy` atomically (temporary file in the same directory, then rename).
    pub fn write_npy(&self, path: &Path) -> Result<(), ExploreError> {
        write_atomic(path, &self.to_npy_bytes())
    }

    /// Writes `.bin` atomically.
    pub fn write_bin(&self, path: &Path) -> Result<(), ExploreError> {
        write_atomic(path, &self.to_bin_bytes())
    }

    /// Reads a `.npy` file.
    pub fn read_npy(path: &Path) -> Result<Self, ExploreError> {
        let bytes = read(path)?;
        Self::from_npy_bytes(&bytes).map_err(|reason| ExploreError::Format {
            path: path.to_owned(),
            reason,
        })
    }

    /// Reads a `.bin` file.
    pub fn read_bin(path: &Path) -> Result<Self, ExploreError> {
        let bytes = read(path)?;
        Self::from_bin_bytes(&bytes).map_err(|reason| ExploreError::Format {
            path: path.to_owned(),
            reason,
        })
    }
}

/// The `rows x dim` little-endian f32 values of a file's data section, which must hold exactly
/// that many bytes.
fn rows_of_floats(body: &[u8], rows: usize, dim: usize) -> Result<Vec<f32>, String> {
    let expected = rows
        .checked_mul(dim)
        .and_then(|n| n.checked_mul(4))
        .ok_or("shape too large")?;
    if body.len() != expected {
        return Err(format!(
            "shape ({rows}, {dim}) needs {expected} data bytes, file has {}",
            body.len()
        ));
    }
    Ok(floats(body))
}

fn floats(body: &[u8]) -> Vec<f32> {
    body.chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect()
}

fn read(path: &Path) -> Result<Vec<u8>, ExploreError> {
    std::fs::read(path).map_err(|source| ExploreError::Io {
        path: path.to_owned(),
        source,
    })
}

/// Atomic (temporary file, then rename), so a reader never sees half a file.
fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), ExploreError> {
    templar::library::write_atomic(path, bytes, true).map_err(|e| ExploreError::Io {
        path: path.to_owned(),
        source: std::io::Error::other(e.to_string()),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn walk_turns_after_a_block_and_keeps_its_heading_otherwise() {
        let mut walk = RandomWalk::new(0.0, rand_chacha::ChaCha8Rng::seed_from_u64(1));
        let a = walk.act(false);
        assert_eq!(walk.act(false), a);
        let b = walk.act(true);
        assert_ne!(b.heading, a.heading);
        assert_eq!(b.speed, 1.0);
    }

    #[test]
    fn turn_probability_is_respected() {
        let mut walk = RandomWalk::new(0.25, rand_chacha::ChaCha8Rng::seed_from_u64(2));
        let mut last = walk.act(false).heading;
        let mut turns = 0;
        for _ in 0..4000 {
            let h = walk.act(false).heading;
            turns += usize::from(h != last);
            last = h;
        }
        assert!((900..1100).contains(&turns), "{turns}");
    }

    #[test]
    fn npy_header_is_numpy_1_0_and_aligned() {
        let obs = Observations {
            data: vec![0.5; 3 * 32],
            dim: 32,
            worlds: 1,
        };
        let bytes = obs.to_npy_bytes();
        assert_eq!(&bytes[..8], b"\x93NUMPY\x01\x00");
        let header_len = u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
        assert_eq!((10 + header_len) % 64, 0);
        let header = std::str::from_utf8(&bytes[10..10 + header_len]).unwrap();
        assert!(header.starts_with("{'descr': '<f4', 'fortran_order': False, 'shape': (3, 32), }"));
        assert!(header.ends_with('\n'));
        assert_eq!(bytes.len(), 10 + header_len + 3 * 32 * 4);
        assert_eq!(
            &bytes[10 + header_len..14 + header_len],
            &0.5f32.to_le_bytes()
        );
    }

    #[test]
    fn corrupt_files_are_errors_not_panics() {
        let obs = Observations {
            data: vec![0.25; 2 * 4],
            dim: 4,
            worlds: 1,
        };
        let npy = obs.to_npy_bytes();
        let bin = obs.to_bin_bytes();
        for n in 0..npy.len() {
            assert!(Observations::from_npy_bytes(&npy[..n]).is_err());
        }
        for n in 0..bin.len() {
            assert!(Observations::from_bin_bytes(&bin[..n]).is_err());
        }
        assert!(Observations::from_npy_bytes(&bin).is_err());
        assert!(Observations::from_bin_bytes(&npy).is_err());
    }
}
