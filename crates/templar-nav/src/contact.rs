//! The learned contact predicate: the probability that moving along a heading meets an obstacle
//! within the next few steps, estimated from rollouts among moving obstacles.
//!
//! A capability promises its predicate "without a collision" with probability `1 - delta`; the
//! danger states of [`crate::motion`] carry that promise coarsely (an octant of the nearest
//! danger). This predictor is finer and shared by every heading: for heading `a` the scan is
//! read in `a`'s frame (32 rays, 16 headings: ray `2a` becomes ray 0, exactly), and the
//! features ([`ContactFeatures`]) depend on the lateral offset only through its magnitude, so
//! the mirror image reads the same. That is the symmetry reduction of the paper applied to the
//! predicate: one table serves all 16 headings and both senses.
//!
//! The table ([`ContactModel`]) counts, per feature cell, the steps moving along a held heading
//! and how many of them met a collision within the horizon; its probability is the Laplace
//! estimate. It is learned from outcomes ([`ContactModel::estimate`]: random headings held from
//! starts that are half in an obstacle's path, as in training), not from a geometric rule; its
//! error on held-out rollouts ([`ContactModel::assess`]) is its delta.
//!
//! Only obstacle returns count (a reading shorter than the static map's scan along the same
//! ray): the walls are the map's, which the agents already keep clear of.

use glam::Vec2;
use rand::Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::actions::{HEADINGS, command, heading_vector};
use crate::dynamics::CollisionCause;
use crate::rollout;
use crate::sim::RecordedWorld;
use crate::spec::NavSpec;
use crate::streams;

/// How far (metres) a reading must fall short of the static map's to be an obstacle return.
const OBSTACLE_MARGIN: f32 = 0.02;

/// What the agent sees along one heading: where the corridor its disc sweeps is blocked, how
/// fast that came nearer over the last step, and the same for a corridor one step wider.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactFeatures {
    /// Free travel (metres) along the heading before the disc touches an obstacle return
    /// (infinite: none in the corridor; 0 when touching already).
    pub gap: f32,
    /// How much nearer (metres) the corridor's obstacle came since the last scan, the agent's
    /// own displacement taken out (infinite: it entered the corridor; 0 without a history).
    pub closing: f32,
    /// [`ContactFeatures::gap`] for a disc one step wider: what may step into the path.
    pub side_gap: f32,
    /// [`ContactFeatures::closing`] of the wider corridor: whether what is beside the path
    /// comes nearer or recedes.
    pub side_closing: f32,
}

/// Free travel along `heading` before a disc of `radius` at the origin touches one of `points`.
fn corridor_gap(points: &[Vec2], heading: Vec2, radius: f32) -> f32 {
    points
        .iter()
        .filter_map(|p| {
            let along = p.dot(heading);
            let lateral = p.perp_dot(heading).abs();
            // Behind the disc's centre a point only recedes as the disc moves on.
            (lateral < radius && along > 0.0)
                .then(|| (along - (radius * radius - lateral * lateral).sqrt()).max(0.0))
        })
        .fold(f32::INFINITY, f32::min)
}

/// One agent's obstacle returns, now and one step before, for [`ContactFeatures`].
#[derive(Debug, Clone, Default)]
pub struct ContactTracker {
    /// Obstacle returns of the last scan, relative to the agent.
    now: Vec<Vec2>,
    /// Obstacle returns of the scan before, relative to the agent's current position.
    before: Vec<Vec2>,
    position: Option<Vec2>,
    history: bool,
}

impl ContactTracker {
    /// Forgets the history (a new episode or rollout).
    pub fn reset(&mut self) {
        self.now.clear();
        self.before.clear();
        self.position = None;
        self.history = false;
    }

    /// Takes the scan `ranges` (normalised by `max_range`) made at `position` and the static
    /// map's scan `walls_only` there.
    pub fn observe(&mut self, ranges: &[f32], walls_only: &[f32], position: Vec2, max_range: f32) {
        std::mem::swap(&mut self.now, &mut self.before);
        let shift = self.position.map_or(Vec2::ZERO, |p| p - position);
        self.history = self.position.is_some();
        for p in &mut self.before {
            *p += shift;
        }
        self.now.clear();
        let rays = ranges.len().max(1);
        for (i, (&r, &w)) in ranges.iter().zip(walls_only).enumerate() {
            if (w - r) * max_range > OBSTACLE_MARGIN {
                let angle = std::f32::consts::TAU * i as f32 / rays as f32;
                self.now.push(Vec2::from_angle(angle) * r * max_range);
            }
        }
        self.position = Some(position);
    }

    /// The features of moving along heading `a` (of [`HEADINGS`]) for a disc of `radius`
    /// making steps of `step`; for waiting (`a >= HEADINGS`) those of the ring around the
    /// disc: the nearest obstacle return's gap and how much it closed (both corridors alike).
    pub fn features(&self, a: usize, radius: f32, step: f32) -> ContactFeatures {
        if a >= HEADINGS {
            let ring = |points: &[Vec2]| {
                points
                    .iter()
                    .map(|p| (p.length() - radius).max(0.0))
                    .fold(f32::INFINITY, f32::min)
            };
            let gap = ring(&self.now);
            let closing = if !self.history || gap.is_infinite() {
                0.0
            } else {
                ring(&self.before) - gap
            };
            return ContactFeatures {
                gap,
                closing,
                side_gap: gap,
                side_closing: closing,
            };
        }
        let h = heading_vector(a);
        let gap = corridor_gap(&self.now, h, radius);
        let closing = |gap: f32, radius: f32| {
            if !self.history || gap.is_infinite() {
                0.0
            } else {
                corridor_gap(&self.before, h, radius) - gap
            }
        };
        let side_gap = corridor_gap(&self.now, h, radius + step);
        ContactFeatures {
            gap,
            closing: closing(gap, radius),
            side_gap,
            side_closing: closing(side_gap, radius + step),
        }
    }
}

/// How the contact predictor is estimated.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ContactParams {
    /// Steps after a decision within which a collision counts as its contact.
    pub horizon: usize,
    /// Steps a random heading is held (each, after the first, one sample).
    pub hold: usize,
    /// Rollout starts per world ([`rollout::sample_starts`]).
    pub starts: usize,
}

impl Default for ContactParams {
    fn default() -> Self {
        Self {
            horizon: 2,
            hold: 8,
            starts: 60,
        }
    }
}

/// A contact model that does not fit its cells.
#[derive(Debug, Error, PartialEq)]
pub enum ContactError {
    /// The counts do not have one entry per cell.
    #[error("contact model: {found} counts for {cells} cells")]
    Cells {
        /// Cells of the bins.
        cells: usize,
        /// Entries found.
        found: usize,
    },
    /// A cell counts more contacts than trials.
    #[error("contact model: cell {0} has more contacts than trials")]
    Counts(usize),
}

/// The learned contact predicate (see the module docs): per cell of binned
/// [`ContactFeatures`] (bin edges in metres, ascending), the trials and contacts seen.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ContactModel {
    /// The parameters it was estimated with.
    pub params: ContactParams,
    /// Upper edges of the gap bins (beyond the last: one more bin).
    pub gap_edges: Vec<f32>,
    /// Upper edges of the closing bins.
    pub closing_edges: Vec<f32>,
    /// Upper edges of the side-gap bins.
    pub side_edges: Vec<f32>,
    /// Upper edges of the side-closing bins.
    pub side_closing_edges: Vec<f32>,
    /// Steps moving along a heading, per cell.
    pub trials: Vec<u32>,
    /// Of those, the ones with a collision within the horizon.
    pub contacts: Vec<u32>,
    /// Whether the table is of waiting (the features of the ring around the agent).
    #[serde(default)]
    pub wait: bool,
    /// How the rollouts acted after each rated move: `None`, the move was held for the
    /// horizon; otherwise as the agent would ([`ContactModel::refined`]).
    #[serde(default)]
    pub following: Option<Following>,
}

/// What a refined predictor's rollouts do after the rated move, within the horizon: the agent's
/// next decisions as a predictor rates them (the heading nearest the rollout's desired
/// direction among those rated at most `threshold`; the least risky if none is).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Following {
    /// The contact probability up to which the followed decisions take a heading as safe.
    pub threshold: f32,
    /// How many predictors the rollouts followed in turn (1: the held-heading one's).
    pub iterations: usize,
}

fn bin(edges: &[f32], x: f32) -> usize {
    edges.iter().take_while(|&&e| x >= e).count()
}

/// One sample: the cell of a decision and whether it met a contact.
type Sample = (usize, bool);

impl ContactModel {
    /// An empty model with the default bins for steps of `step` metres.
    pub fn empty(params: ContactParams, step: f32) -> Self {
        let gap_edges = [0.5, 1.0, 1.5, 2.0, 3.0].map(|k| k * step).to_vec();
        let closing_edges = vec![0.02, 0.06, 0.1];
        let side_edges = [1.0, 2.0, 3.0].map(|k| k * step).to_vec();
        let side_closing_edges = vec![0.02, 0.06];
        let mut model = Self {
            params,
            gap_edges,
            closing_edges,
            side_edges,
            side_closing_edges,
            trials: Vec::new(),
            contacts: Vec::new(),
            wait: false,
            following: None,
        };
        model.trials = vec![0; model.cells()];
        model.contacts = vec![0; model.cells()];
        model
    }

    /// Number of cells of the bins.
    pub fn cells(&self) -> usize {
        [
            &self.gap_edges,
            &self.closing_edges,
            &self.side_edges,
            &self.side_closing_edges,
        ]
        .iter()
        .map(|e| e.len() + 1)
        .product()
    }

    /// Checks that the counts fit the bins (a loaded model).
    pub fn check(&self) -> Result<(), ContactError> {
        let cells = self.cells();
        for found in [self.trials.len(), self.contacts.len()] {
            if found != cells {
                return Err(ContactError::Cells { cells, found });
            }
        }
        match (self.trials.iter().zip(&self.contacts)).position(|(t, c)| c > t) {
            Some(cell) => Err(ContactError::Counts(cell)),
            None => Ok(()),
        }
    }

    /// The cell of `f`.
    pub fn cell(&self, f: &ContactFeatures) -> usize {
        [
            (&self.gap_edges, f.gap),
            (&self.closing_edges, f.closing),
            (&self.side_edges, f.side_gap),
            (&self.side_closing_edges, f.side_closing),
        ]
        .iter()
        .fold(0, |cell, (edges, x)| {
            cell * (edges.len() + 1) + bin(edges, *x)
        })
    }

    /// `P(contact within the horizon | f)`: the Laplace estimate of `f`'s cell.
    pub fn probability(&self, f: &ContactFeatures) -> f32 {
        let cell = self.cell(f);
        let (t, c) = (self.trials[cell], self.contacts[cell]);
        (c as f32 + 1.0) / (t as f32 + 2.0)
    }

    /// Estimated from random headings (or waiting, [`Self::wait`]) held in `worlds` (a share of the starts in an obstacle's
    /// path, [`rollout::sample_starts`]); each world's rollouts draw from its own stream, so
    /// the model does not depend on the thread count.
    pub fn estimate(nav: &NavSpec, worlds: &[RecordedWorld], params: ContactParams) -> Self {
        Self::empty(params, nav.agent.step_length).estimated(nav, worlds)
    }

    /// This model's counts plus those of the rollouts in `worlds` (waiting if [`Self::wait`]).
    pub fn estimated(self, nav: &NavSpec, worlds: &[RecordedWorld]) -> Self {
        let mut model = self;
        let samples = model.samples(nav, worlds);
        model.count(samples);
        model
    }

    /// Adds each `(cell, contact)` outcome to the counts.
    fn count(&mut self, samples: impl IntoIterator<Item = Sample>) {
        for (cell, contact) in samples {
            self.trials[cell] += 1;
            self.contacts[cell] += u32::from(contact);
        }
    }

    /// `P(contact within the horizon | this move now, then the agent's next decisions)`,
    /// estimated afresh in `worlds`: a table of this one's kind (moves or [`Self::wait`]) and
    /// bins, whose rollouts rate a random move (or waiting) every `horizon` steps and between
    /// them decide as `policy` rates the headings ([`Following`]; each rollout keeps one
    /// random desired direction). Held headings rate following or passing an obstacle as
    /// risky though the next decision would turn; this rates the move by what comes after it.
    /// Iterated (each model's rollouts following the previous one) it converges on the
    /// agent's own use of it.
    pub fn refined(
        &self,
        policy: &ContactModel,
        nav: &NavSpec,
        worlds: &[RecordedWorld],
        threshold: f32,
    ) -> Self {
        let mut model = Self {
            trials: vec![0; self.cells()],
            contacts: vec![0; self.cells()],
            following: Some(Following {
                threshold,
                iterations: policy.following.map_or(1, |f| f.iterations + 1),
            }),
            ..self.clone()
        };
        let per_world: Vec<Vec<Sample>> = worlds
            .par_iter()
            .map(|w| model.following_samples(policy, nav, w, threshold))
            .collect();
        model.count(per_world.concat());
        model
    }

    /// The heading nearest `desired` (of [`HEADINGS`]) among those this model rates at most
    /// `threshold` from `tracker`'s scans, or the least risky one if none is.
    pub fn decide(
        &self,
        tracker: &ContactTracker,
        desired: Vec2,
        threshold: f32,
        radius: f32,
        step: f32,
    ) -> usize {
        let risk: [f32; HEADINGS] =
            std::array::from_fn(|a| self.probability(&tracker.features(a, radius, step)));
        let nearest = (0..HEADINGS)
            .filter(|&a| risk[a] <= threshold)
            .max_by(|&a, &b| {
                let (ca, cb) = (
                    heading_vector(a).dot(desired),
                    heading_vector(b).dot(desired),
                );
                // Ties to the lower heading.
                ca.total_cmp(&cb).then(b.cmp(&a))
            });
        nearest.unwrap_or_else(|| {
            (0..HEADINGS)
                .min_by(|&a, &b| risk[a].total_cmp(&risk[b]).then(a.cmp(&b)))
                .unwrap_or(0)
        })
    }

    fn following_samples(
        &self,
        policy: &ContactModel,
        nav: &NavSpec,
        world: &RecordedWorld,
        threshold: f32,
    ) -> Vec<Sample> {
        let ContactParams {
            horizon,
            hold,
            starts,
        } = self.params;
        let horizon = horizon.max(1);
        let mut rng = streams::world_stream(world.world.seed, streams::CONTACT);
        let (radius, step) = (nav.agent.radius, nav.agent.step_length);
        let max_range = nav.sensors.max_range;
        let mut out = Vec::new();
        let mut tracker = ContactTracker::default();
        for start in rollout::sample_starts(&world.world, nav, starts) {
            let desired = heading_vector(rng.random_range(0..HEADINGS));
            let noise = rng.random::<u64>();
            let mut sim = world.simulation(nav, start.start.position, start.start.time, noise);
            let (mut ranges, mut walls) = (vec![0.0; sim.rays()], vec![0.0; sim.rays()]);
            tracker.reset();
            // The rated moves' (step, cell); per step taken, whether it met an obstacle.
            let mut rated: Vec<(usize, usize)> = Vec::with_capacity(hold);
            let mut collided = Vec::with_capacity(1 + hold * horizon);
            // One decision first, so that every rated move has a scan history.
            'rollout: for t in 0..1 + hold * horizon {
                sim.observe_with_walls(&mut ranges, &mut walls);
                tracker.observe(&ranges, &walls, sim.position(), max_range);
                let a = if t % horizon == 1 % horizon && t > 0 {
                    let a = if self.wait {
                        crate::actions::WAIT
                    } else {
                        rng.random_range(0..HEADINGS)
                    };
                    rated.push((t, self.cell(&tracker.features(a, radius, step))));
                    a
                } else {
                    policy.decide(&tracker, desired, threshold, radius, step)
                };
                match sim.step(command(a)).cause {
                    Some(CollisionCause::Wall) => break 'rollout,
                    Some(_) => {
                        collided.push(true);
                        break 'rollout;
                    }
                    None => collided.push(false),
                }
            }
            for (t, cell) in rated {
                let ahead = &collided[t.min(collided.len())..(t + horizon).min(collided.len())];
                let contact = ahead.iter().any(|&c| c);
                if !contact && ahead.len() < horizon {
                    break;
                }
                out.push((cell, contact));
            }
        }
        out
    }

    /// The cells and outcomes of the rollouts in `worlds` (in world order).
    fn samples(&self, nav: &NavSpec, worlds: &[RecordedWorld]) -> Vec<Sample> {
        let per_world: Vec<Vec<Sample>> = worlds
            .par_iter()
            .map(|w| self.world_samples(nav, w))
            .collect();
        per_world.concat()
    }

    fn world_samples(&self, nav: &NavSpec, world: &RecordedWorld) -> Vec<Sample> {
        let ContactParams {
            horizon,
            hold,
            starts,
        } = self.params;
        let mut rng = streams::world_stream(world.world.seed, streams::CONTACT);
        let (radius, step) = (nav.agent.radius, nav.agent.step_length);
        let max_range = nav.sensors.max_range;
        let mut out = Vec::new();
        let mut tracker = ContactTracker::default();
        for start in rollout::sample_starts(&world.world, nav, starts) {
            let a = if self.wait {
                crate::actions::WAIT
            } else {
                rng.random_range(0..HEADINGS)
            };
            let noise = rng.random::<u64>();
            let mut sim = world.simulation(nav, start.start.position, start.start.time, noise);
            let (mut ranges, mut walls) = (vec![0.0; sim.rays()], vec![0.0; sim.rays()]);
            tracker.reset();
            let mut cells = Vec::with_capacity(hold);
            // Per step taken: whether it met an obstacle (own move or struck).
            let mut collided = Vec::with_capacity(hold + horizon);
            for t in 0..hold + horizon - 1 {
                if t < hold {
                    sim.observe_with_walls(&mut ranges, &mut walls);
                    tracker.observe(&ranges, &walls, sim.position(), max_range);
                    cells.push(self.cell(&tracker.features(a, radius, step)));
                }
                // A wall ends the rollout unlabelled: the walls are the map's, not this model's.
                match sim.step(command(a)).cause {
                    Some(CollisionCause::Wall) => break,
                    Some(_) => {
                        collided.push(true);
                        break;
                    }
                    None => collided.push(false),
                }
            }
            // The first scan has no history: its closing is unknown.
            for (t, &cell) in cells.iter().enumerate().skip(1) {
                let Some(ahead) = collided.get(t..(t + horizon).min(collided.len())) else {
                    break;
                };
                let contact = ahead.iter().any(|&c| c);
                if !contact && ahead.len() < horizon {
                    break;
                }
                out.push((cell, contact));
                if contact && ahead[0] {
                    break;
                }
            }
        }
        out
    }

    /// The model's errors on fresh rollouts in `worlds` (held out from its estimate), a
    /// heading counting as safe where its probability is at most `threshold`.
    pub fn assess(&self, nav: &NavSpec, worlds: &[RecordedWorld], threshold: f32) -> Assessment {
        let mut a = Assessment::default();
        for (cell, contact) in self.samples(nav, worlds) {
            let (t, c) = (self.trials[cell], self.contacts[cell]);
            let p = (c as f32 + 1.0) / (t as f32 + 2.0);
            let y = f32::from(u8::from(contact));
            a.samples += 1;
            a.contacts += usize::from(contact);
            a.brier += f64::from((p - y) * (p - y));
            if p <= threshold {
                a.safe += 1;
                a.safe_contacts += usize::from(contact);
            }
        }
        a.brier /= a.samples.max(1) as f64;
        a
    }
}

/// The contact predictor's errors on held-out rollouts ([`ContactModel::assess`]).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Assessment {
    /// Held-out steps.
    pub samples: usize,
    /// Of those, with a contact within the horizon.
    pub contacts: usize,
    /// Mean squared error of the probability.
    pub brier: f64,
    /// Steps rated safe (probability at most the threshold).
    pub safe: usize,
    /// Of those, with a contact: `safe_contacts / safe` is the safe predicate's delta.
    pub safe_contacts: usize,
}

impl Assessment {
    /// The contact rate among the moves rated safe: the predicate's delta.
    pub fn delta(&self) -> f64 {
        self.safe_contacts as f64 / self.safe.max(1) as f64
    }

    /// The share of the contacts the model rated unsafe.
    pub fn recall(&self) -> f64 {
        1.0 - self.safe_contacts as f64 / self.contacts.max(1) as f64
    }
}

/// The learned contact predicate as training stores it with the capability library (under
/// [`ContactPredictor::KEY`] of its `extensions`): the moving and the waiting table, and their
/// errors on rollouts held out from the estimate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ContactPredictor {
    /// `P(contact | moving along a heading)`.
    pub moving: ContactModel,
    /// `P(contact | waiting)` ([`ContactModel::wait`]).
    pub waiting: ContactModel,
    /// The probability at most which the assessment counts a move as safe.
    pub threshold: f32,
    /// The moving table's errors on the held-out rollouts.
    pub assessment: Assessment,
    /// The waiting table's.
    pub wait_assessment: Assessment,
}

/// A stored contact predictor that cannot be used; the message names the field.
#[derive(Debug, Error)]
pub enum StoredContactError {
    /// The entry does not parse as a predictor.
    #[error("extensions.contact: {0}")]
    Format(#[source] serde_json::Error),
    /// A table does not fit its cells, or is of the wrong kind.
    #[error("extensions.contact.{table}: {what}")]
    Table {
        /// `moving` or `waiting`.
        table: &'static str,
        /// Why.
        what: String,
    },
    /// The threshold or an assessment's counts are impossible.
    #[error("extensions.contact.{field}: {what}")]
    Assessment {
        /// The field.
        field: &'static str,
        /// Why.
        what: String,
    },
}

impl ContactPredictor {
    /// Its key in the library's `extensions` (the errors' field paths name it).
    pub const KEY: &'static str = "contact";

    /// The predictor stored in `library`, `None` if it was trained without one; checked.
    pub fn from_library(
        library: &templar::library::CapabilityLibrary,
    ) -> Result<Option<Self>, StoredContactError> {
        let Some(value) = library.extensions.get(Self::KEY) else {
            return Ok(None);
        };
        let predictor = Self::deserialize(value).map_err(StoredContactError::Format)?;
        predictor.check()?;
        Ok(Some(predictor))
    }

    /// Stores the predictor in `library` (replacing any).
    pub fn attach(&self, library: &mut templar::library::CapabilityLibrary) {
        // Structs of numbers only: no map key that JSON cannot hold, so this cannot fail.
        let value = serde_json::to_value(self).expect("a contact predictor serialises");
        library.extensions.insert(Self::KEY.to_owned(), value);
    }

    /// Checks the tables' counts and kinds, the threshold and the assessments' counts.
    pub fn check(&self) -> Result<(), StoredContactError> {
        for (table, model, wait) in [
            ("moving", &self.moving, false),
            ("waiting", &self.waiting, true),
        ] {
            let fail = |what: String| StoredContactError::Table { table, what };
            model.check().map_err(|e| fail(e.to_string()))?;
            if model.wait != wait {
                return Err(fail(format!("wait = {}, expected {wait}", model.wait)));
            }
        }
        if !(0.0..=1.0).contains(&self.threshold) {
            return Err(StoredContactError::Assessment {
                field: "threshold",
                what: format!("{} is not a probability", self.threshold),
            });
        }
        for (field, a) in [
            ("assessment", &self.assessment),
            ("wait_assessment", &self.wait_assessment),
        ] {
            let consistent = a.contacts <= a.samples
                && a.safe <= a.samples
                && a.safe_contacts <= a.safe.min(a.contacts)
                && (0.0..=1.0).contains(&a.brier);
            if !consistent {
                return Err(StoredContactError::Assessment {
                    field,
                    what: format!("impossible counts {a:?}"),
                });
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experiment::ExperimentSpec;
    use crate::world::World;

    /// The quick spec's first `count` training worlds, recorded as training records them.
    fn training_worlds(count: u64) -> (NavSpec, Vec<RecordedWorld>) {
        let spec = ExperimentSpec::default().quick();
        let nav = spec.nav();
        let worlds = (0..count)
            .map(|i| {
                let seed = streams::world_seed(spec.seed, streams::WorldKind::Training, i);
                let world = World::generate(&nav, seed).unwrap();
                RecordedWorld::new(world, &nav, rollout::MAX_TIME_OFFSET)
            })
            .collect();
        (nav, worlds)
    }

    /// A scan of `rays` rays (normalised by `max_range`) of a disc at `centre` of `radius`,
    /// in open space (the walls read the full range).
    fn scan_of_disc(rays: usize, centre: Vec2, radius: f32, max_range: f32) -> Vec<f32> {
        (0..rays)
            .map(|i| {
                let u = Vec2::from_angle(std::f32::consts::TAU * i as f32 / rays as f32);
                let along = u.dot(centre);
                let d2 = radius * radius - (centre.length_squared() - along * along);
                if along > 0.0 && d2 >= 0.0 {
                    ((along - d2.sqrt()) / max_range).min(1.0)
                } else {
                    1.0
                }
            })
            .collect()
    }

    #[test]
    fn the_corridor_ahead_reads_the_disc_and_mirrored_headings_read_alike() {
        let (rays, max_range, radius, step) = (32, 2.0, 0.15, 0.15);
        let walls = vec![1.0; rays];
        let mut tracker = ContactTracker::default();
        // A disc of radius 0.2 centred 0.6 m East: its surface 0.4 m away on ray 0.
        let disc = Vec2::new(0.6, 0.0);
        tracker.observe(
            &scan_of_disc(rays, disc, 0.2, max_range),
            &walls,
            Vec2::ZERO,
            2.0,
        );
        let east = tracker.features(0, radius, step);
        assert!(east.gap > 0.25 && east.gap < 0.4, "{east:?}");
        assert_eq!(east.closing, 0.0, "no history yet");
        let west = tracker.features(8, radius, step);
        assert!(west.gap.is_infinite() && west.side_gap.is_infinite());
        // North-East and South-East see the disc in mirror image.
        let (ne, se) = (
            tracker.features(2, radius, step),
            tracker.features(14, radius, step),
        );
        assert!(ne.gap.is_infinite() && se.gap.is_infinite());
        assert!(ne.side_gap.is_finite() && (ne.side_gap - se.side_gap).abs() < 1e-5);
        // The disc comes 0.1 m nearer while the agent moves 0.05 m North: it closes by 0.1 m
        // along the East corridor (the agent's own motion taken out).
        let agent = Vec2::new(0.0, 0.05);
        let scan = scan_of_disc(rays, disc - Vec2::new(0.1, 0.0) - agent, 0.2, max_range);
        tracker.observe(&scan, &walls, agent, max_range);
        let closing = tracker.features(0, radius, step).closing;
        assert!((closing - 0.1).abs() < 0.03, "{closing}");
    }

    #[test]
    fn estimated_among_moving_obstacles_a_head_on_approach_is_dangerous_and_a_receding_one_safe() {
        let (nav, worlds) = training_worlds(12);
        let params = ContactParams::default();
        let model = ContactModel::estimate(&nav, &worlds, params);
        model.check().unwrap();
        let trials: u32 = model.trials.iter().sum();
        let contacts: u32 = model.contacts.iter().sum();
        assert!(
            trials > 2000 && contacts > 100,
            "{trials} steps, {contacts} contacts"
        );
        let step = nav.agent.step_length;
        // A disc of radius 0.25 m whose surface is two steps ahead (East), seen on two scans:
        // it came 0.08 m nearer (head-on, about its full speed) or went as far away.
        let (rays, max_range) = (nav.sensors.rays, nav.sensors.max_range);
        let seen = |moved: f32| {
            let mut tracker = ContactTracker::default();
            let walls = vec![1.0; rays];
            let centre = Vec2::new(2.0 * step + 0.25, 0.0);
            for c in [centre + Vec2::new(moved, 0.0), centre] {
                tracker.observe(
                    &scan_of_disc(rays, c, 0.25, max_range),
                    &walls,
                    Vec2::ZERO,
                    max_range,
                );
            }
            tracker.features(0, nav.agent.radius, step)
        };
        let (towards, away) = (seen(0.08), seen(-0.08));
        assert!(
            towards.closing > 0.06 && away.closing < -0.06,
            "{towards:?} {away:?}"
        );
        let (head_on, receding) = (model.probability(&towards), model.probability(&away));
        assert!(head_on > 0.3, "head-on {head_on}");
        assert!(
            receding < 0.5 * head_on,
            "receding {receding}, head-on {head_on}"
        );
        let open = ContactFeatures {
            gap: f32::INFINITY,
            closing: 0.0,
            side_gap: f32::INFINITY,
            side_closing: 0.0,
        };
        assert!(model.probability(&open) < 0.02);
        // Its delta on held-out worlds: few contacts among the moves it rates safe.
        let (_, held_out) = training_worlds(16);
        let assessment = model.assess(&nav, &held_out[12..], 0.1);
        assert!(assessment.samples > 500);
        assert!(assessment.delta() < 0.02, "{assessment:?}");
        assert!(assessment.recall() > 0.8, "{assessment:?}");
    }

    #[test]
    fn a_waiting_agent_rates_an_obstacle_closing_in_above_one_moving_off() {
        let (nav, worlds) = training_worlds(12);
        let mut empty = ContactModel::empty(ContactParams::default(), nav.agent.step_length);
        empty.wait = true;
        let model = empty.estimated(&nav, &worlds);
        assert!(model.contacts.iter().sum::<u32>() > 20);
        let (rays, max_range) = (nav.sensors.rays, nav.sensors.max_range);
        let seen = |moved: f32| {
            let mut tracker = ContactTracker::default();
            let walls = vec![1.0; rays];
            let centre = Vec2::new(0.4, 0.1);
            for c in [centre + Vec2::new(moved, 0.0), centre] {
                let scan = scan_of_disc(rays, c, 0.2, max_range);
                tracker.observe(&scan, &walls, Vec2::ZERO, max_range);
            }
            tracker.features(
                crate::actions::WAIT,
                nav.agent.radius,
                nav.agent.step_length,
            )
        };
        let (closing, leaving) = (seen(0.08), seen(-0.08));
        assert!(closing.gap < 0.1 && closing.closing > 0.05, "{closing:?}");
        let (towards, away) = (model.probability(&closing), model.probability(&leaving));
        assert!(
            towards > 2.0 * away,
            "closing in {towards}, moving off {away}"
        );
    }

    #[test]
    fn rated_by_the_next_decisions_a_move_meets_fewer_contacts_than_held_and_it_repeats() {
        let (nav, worlds) = training_worlds(12);
        let held = ContactModel::estimate(&nav, &worlds, ContactParams::default());
        let refined = held.refined(&held, &nav, &worlds, 0.1);
        refined.check().unwrap();
        assert_eq!(
            refined.following,
            Some(Following {
                threshold: 0.1,
                iterations: 1
            })
        );
        let again = refined.refined(&refined, &nav, &worlds, 0.1);
        assert_eq!(again.following.map(|f| f.iterations), Some(2));
        let rate = |m: &ContactModel| {
            let trials: u32 = m.trials.iter().sum();
            assert!(trials > 2000, "{trials} rated moves");
            f64::from(m.contacts.iter().sum::<u32>()) / f64::from(trials)
        };
        // After a random move the followed decisions turn from what they rate risky.
        assert!(
            rate(&refined) < 0.8 * rate(&held),
            "{} vs {}",
            rate(&refined),
            rate(&held)
        );
        let one = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        let alone = one.install(|| held.refined(&held, &nav, &worlds, 0.1));
        assert_eq!(alone, refined);
    }

    #[test]
    fn the_followed_decision_is_the_safe_heading_nearest_the_desired_direction() {
        let (rays, max_range, radius, step) = (32, 2.0, 0.15, 0.15);
        let mut tracker = ContactTracker::default();
        let scan = scan_of_disc(rays, Vec2::new(0.8, 0.0), 0.2, max_range);
        tracker.observe(&scan, &vec![1.0; rays], Vec2::ZERO, max_range);
        // Everything with an obstacle return in its corridor is risky, the rest safe.
        let mut model = ContactModel::empty(ContactParams::default(), step);
        for a in 0..HEADINGS {
            let f = tracker.features(a, radius, step);
            let cell = model.cell(&f);
            model.trials[cell] = 100;
            model.contacts[cell] = if f.gap.is_finite() || f.side_gap.is_finite() {
                90
            } else {
                0
            };
        }
        let east = Vec2::X;
        let chosen = model.decide(&tracker, east, 0.1, radius, step);
        let f = tracker.features(chosen, radius, step);
        assert!(
            f.gap.is_infinite() && f.side_gap.is_infinite(),
            "{chosen} {f:?}"
        );
        // The nearest of the safe ones (North-East or its mirror image, South-East): no safe
        // heading is nearer East.
        assert!(chosen == 2 || chosen == 14, "{chosen}");
        let cos = heading_vector(chosen).dot(east);
        assert!((0..HEADINGS).all(|a| {
            let f = tracker.features(a, radius, step);
            f.gap.is_finite() || f.side_gap.is_finite() || heading_vector(a).dot(east) <= cos
        }));
        // West is open: it is taken as it is.
        assert_eq!(model.decide(&tracker, -east, 0.1, radius, step), 8);
    }

    #[test]
    fn the_estimate_does_not_depend_on_the_thread_count() {
        let (nav, worlds) = training_worlds(4);
        let params = ContactParams::default();
        let one = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        let alone = one.install(|| ContactModel::estimate(&nav, &worlds, params));
        assert_eq!(alone, ContactModel::estimate(&nav, &worlds, params));
    }

    #[test]
    fn counts_that_do_not_fit_the_cells_are_refused() {
        let mut model = ContactModel::empty(ContactParams::default(), 0.15);
        assert_eq!(model.check(), Ok(()));
        model.contacts[3] = 1;
        assert_eq!(model.check(), Err(ContactError::Counts(3)));
        model.trials.pop();
        let cells = model.cells();
        assert_eq!(
            model.check(),
            Err(ContactError::Cells {
                cells,
                found: cells - 1
            })
        );
    }
}
