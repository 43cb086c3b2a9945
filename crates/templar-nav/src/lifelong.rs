//! Lifelong learning of new contexts (`--lifelong`, off by default; DESIGN step 3, paper
//! sections 2-4: policies are learnt "whenever a new context is identified").
//!
//! An observation that stays unfamiliar (`d >= tau`) for `consecutive` steps in a row is
//! buffered (the first `consecutive - 1` of a run are treated as transient noise, e.g. an
//! obstacle passing by). When the buffer holds `min_samples` observations, a small Growing
//! Neural Gas is fitted on them: its units become the new landmark's fine state space and the
//! buffer's mean its prototype, in the world frame (its canonical frame, operator identity).
//!
//! # Learning the new context's capabilities
//!
//! With a [`LifelongTrainer`] ([`LifelongLearner::trained`]) the new landmark's capabilities
//! are learned for real, offline, by the training stage's own [`templar::train::train_pairs`]
//! (so pair `(l, p)` draws from the streams full training gives it): start pools of the *training* worlds
//! ([`WorldKind::Training`]) identified with the extended context set, model-based policy
//! learning and feasibility from those starts, robustness from rollouts in robustness worlds
//! ([`WorldKind::Robustness`]); never in the test world the agent is in. The budgets are
//! [`LifelongParams`]' (smaller than the training stage's, so that learning fits inside an
//! episode). A predicate with no start identified as the new landmark, or below the feasibility
//! bound, is recorded infeasible. Everything draws from streams of the spec's seed, so a run is
//! deterministic for a seed.
//!
//! Without a trainer ([`LifelongLearner::new`]) the capabilities are *transferred* instead: the
//! new landmark inherits those of the landmark its prototype is identified with (`L`, `g`),
//! action values mapped through `g`, `L`'s robustness counts kept as a prior.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, OnceLock};

use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use templar::capability::Capability;
use templar::context::{ContextSet, Identification, Landmark};
use templar::library::CapabilityLibrary;
use templar::policy::TabularPolicy;
use templar::train::{Domain, LandmarkCapabilities, instances};
use thiserror::Error;

use crate::experiment::ExperimentSpec;
use crate::sim::RecordedWorld;
use crate::streams::{self, WorldKind};
use crate::training::{Navigation, StartPools, TrainingError};

/// When and how much to learn.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LifelongParams {
    /// Unfamiliar steps in a row before observations are buffered.
    pub consecutive: usize,
    /// Buffered observations that trigger learning a new context.
    pub min_samples: usize,
    /// Most GNG units (fine states) of a new landmark.
    pub fine_units: usize,
    /// Seed of the GNG's stream.
    pub seed: u64,
    /// Most new contexts one learner (one episode) adds; beyond it nothing is buffered.
    pub max_new_contexts: usize,
    /// Training worlds ([`WorldKind::Training`], indices `0..`) the new capabilities learn in.
    pub training_worlds: usize,
    /// Robustness worlds ([`WorldKind::Robustness`], indices `0..`) their robustness is
    /// measured in.
    pub robustness_worlds: usize,
    /// Candidate starts sampled per world (only those identified as the new landmark are kept,
    /// so this is larger than the training stage's share per landmark).
    pub starts_per_world: usize,
    /// Episodes of the model-based learner per capability.
    pub learner_episodes: u64,
    /// Rollouts of the feasibility and robustness estimates per capability.
    pub rollouts: usize,
}

impl Default for LifelongParams {
    fn default() -> Self {
        Self {
            consecutive: 5,
            min_samples: 40,
            fine_units: 12,
            seed: 0x11fe,
            max_new_contexts: 2,
            training_worlds: 20,
            robustness_worlds: 5,
            starts_per_world: 200,
            learner_episodes: 400,
            rollouts: 40,
        }
    }
}

/// Why a [`LifelongTrainer`] cannot be built.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum LifelongParamsError {
    /// `training_worlds` is 0.
    #[error("lifelong.training_worlds must be >= 1")]
    TrainingWorlds,
    /// `robustness_worlds` is 0.
    #[error("lifelong.robustness_worlds must be >= 1")]
    RobustnessWorlds,
    /// `starts_per_world` is 0.
    #[error("lifelong.starts_per_world must be >= 1")]
    StartsPerWorld,
    /// `learner_episodes` is 0.
    #[error("lifelong.learner_episodes must be >= 1")]
    LearnerEpisodes,
    /// `rollouts` is 0.
    #[error("lifelong.rollouts must be >= 1")]
    Rollouts,
    /// The scaled-down training spec is out of range.
    #[error("lifelong training spec: {0}")]
    Spec(String),
}

/// Why training a new context failed.
#[derive(Debug, Error)]
pub enum LifelongError {
    /// The training or robustness worlds could not be generated.
    #[error("lifelong worlds: {0}")]
    Worlds(String),
    /// Training failed.
    #[error(transparent)]
    Training(#[from] TrainingError),
}

/// What lifelong learning added in one run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct LifelongReport {
    /// New landmark contexts.
    pub new_contexts: usize,
    /// Capabilities added for them.
    pub capabilities_added: usize,
    /// Learning attempts that failed (GNG, validation or training error) and were dropped.
    pub failures: usize,
}

impl LifelongReport {
    fn add(&mut self, other: &Self) {
        self.new_contexts += other.new_contexts;
        self.capabilities_added += other.capabilities_added;
        self.failures += other.failures;
    }
}

/// The training and the robustness worlds.
type SimulatedWorlds = (Vec<RecordedWorld>, Vec<RecordedWorld>);

#[derive(Debug, Default)]
struct Tally {
    new_contexts: AtomicU64,
    capabilities_added: AtomicU64,
    failures: AtomicU64,
}

/// The offline simulator new contexts are trained in, shared (behind an `Arc`) by every learner
/// of a run: the worlds are generated once, on first use, and every learner's additions are
/// tallied here (sums, so the tally does not depend on the order episodes finish in).
#[derive(Debug)]
pub struct LifelongTrainer {
    spec: ExperimentSpec,
    params: LifelongParams,
    worlds: OnceLock<Result<SimulatedWorlds, String>>,
    tally: Tally,
}

impl LifelongTrainer {
    /// A trainer for the domain and seed of `spec`, with the budgets of `params`.
    pub fn new(spec: &ExperimentSpec, params: LifelongParams) -> Result<Self, LifelongParamsError> {
        let checks = [
            (
                params.training_worlds == 0,
                LifelongParamsError::TrainingWorlds,
            ),
            (
                params.robustness_worlds == 0,
                LifelongParamsError::RobustnessWorlds,
            ),
            (
                params.starts_per_world == 0,
                LifelongParamsError::StartsPerWorld,
            ),
            (
                params.learner_episodes == 0,
                LifelongParamsError::LearnerEpisodes,
            ),
            (params.rollouts == 0, LifelongParamsError::Rollouts),
        ];
        if let Some((_, e)) = checks.into_iter().find(|(bad, _)| *bad) {
            return Err(e);
        }
        let mut spec = spec.clone();
        spec.training.starts_per_world = params.starts_per_world;
        spec.training.model_based = spec.training.model_based.episodes(params.learner_episodes);
        spec.training.robustness_rollouts = params.rollouts;
        spec.training.robustness_worlds = params.robustness_worlds;
        spec.validate()
            .map_err(|e| LifelongParamsError::Spec(e.to_string()))?;
        Ok(Self {
            spec,
            params,
            worlds: OnceLock::new(),
            tally: Tally::default(),
        })
    }

    /// The scaled-down spec the capabilities are trained with.
    pub fn spec(&self) -> &ExperimentSpec {
        &self.spec
    }

    /// The budgets.
    pub fn params(&self) -> LifelongParams {
        self.params
    }

    /// A learner that trains its new contexts here.
    pub fn learner(self: &Arc<Self>) -> LifelongLearner {
        LifelongLearner::trained(Arc::clone(self))
    }

    /// Everything every learner of this trainer added so far.
    pub fn tally(&self) -> LifelongReport {
        let get = |a: &AtomicU64| a.load(Ordering::Relaxed) as usize;
        LifelongReport {
            new_contexts: get(&self.tally.new_contexts),
            capabilities_added: get(&self.tally.capabilities_added),
            failures: get(&self.tally.failures),
        }
    }

    fn record(&self, report: &LifelongReport) {
        let add = |a: &AtomicU64, v: usize| a.fetch_add(v as u64, Ordering::Relaxed);
        add(&self.tally.new_contexts, report.new_contexts);
        add(&self.tally.capabilities_added, report.capabilities_added);
        add(&self.tally.failures, report.failures);
    }

    fn worlds(&self) -> Result<&SimulatedWorlds, LifelongError> {
        let worlds = self.worlds.get_or_init(|| {
            let domain = Navigation::new(&self.spec).map_err(|e| e.to_string())?;
            let count = |kind, n| instances(&domain, kind, n).map_err(|e| e.to_string());
            Ok((
                count(WorldKind::Training, self.params.training_worlds)?,
                count(WorldKind::Robustness, self.params.robustness_worlds)?,
            ))
        });
        worlds
            .as_ref()
            .map_err(|e| LifelongError::Worlds(e.clone()))
    }

    /// Trains the capabilities of `landmarks` of `contexts` in the training worlds (start pools
    /// sampled with `contexts`), robustness in the robustness worlds.
    pub fn train(
        &self,
        contexts: &ContextSet,
        landmarks: &[usize],
    ) -> Result<LandmarkCapabilities, LifelongError> {
        let (training_worlds, robustness_worlds) = self.worlds()?;
        let domain = Navigation::new(&self.spec).map_err(TrainingError::Spec)?;
        let params = domain.params();
        let per_world = self.params.starts_per_world;
        let sample = |worlds: &[RecordedWorld]| {
            StartPools::sample(&domain, contexts, worlds.to_vec(), per_world, &())
                .map_err(TrainingError::from)
        };
        let train_pools = sample(training_worlds)?;
        let fresh_pools = sample(robustness_worlds)?;
        Ok(templar::train::train_pairs(
            &domain,
            &params,
            contexts,
            landmarks,
            &train_pools,
            &fresh_pools,
            &(),
            &mut templar::train::TrainingTimes::default(),
        )
        .map_err(TrainingError::from)?)
    }
}

/// Buffers persistently unfamiliar observations and turns them into new contexts.
#[derive(Debug, Clone)]
pub struct LifelongLearner {
    params: LifelongParams,
    run: usize,
    buffer: Vec<f32>,
    dim: usize,
    report: LifelongReport,
    rng: ChaCha8Rng,
    trainer: Option<Arc<LifelongTrainer>>,
}

/// A new landmark before its capabilities: the grown context set, its index and the landmark
/// its prototype was identified with before.
struct Grown {
    contexts: ContextSet,
    index: usize,
    fine: Vec<Vec<f32>>,
    parent: Identification,
}

impl LifelongLearner {
    /// A learner with `params` that *transfers* capabilities from the nearest landmark (no
    /// simulator: see the module docs).
    pub fn new(params: LifelongParams) -> Self {
        Self {
            params,
            run: 0,
            buffer: Vec::new(),
            dim: 0,
            report: LifelongReport::default(),
            rng: templar::seed::stream(params.seed, 0, streams::LIFELONG_GNG),
            trainer: None,
        }
    }

    /// A learner that trains the capabilities of its new contexts with `trainer` (its params).
    pub fn trained(trainer: Arc<LifelongTrainer>) -> Self {
        Self {
            trainer: Some(trainer.clone()),
            ..Self::new(trainer.params)
        }
    }

    /// What was added so far.
    pub fn report(&self) -> LifelongReport {
        self.report
    }

    /// Observations buffered now.
    pub fn buffered(&self) -> usize {
        self.buffer.len().checked_div(self.dim).unwrap_or(0)
    }

    /// Records one observation and its identification; true when the buffer is full enough for
    /// [`LifelongLearner::learn`]. Nothing is buffered once `max_new_contexts` were added.
    pub fn wants_to_learn(&mut self, o: &[f32], id: &Identification) -> bool {
        if id.familiar || self.report.new_contexts >= self.params.max_new_contexts {
            self.run = 0;
            return false;
        }
        self.run += 1;
        if self.run >= self.params.consecutive.max(1) && !o.is_empty() {
            if self.dim != o.len() {
                self.buffer.clear();
                self.dim = o.len();
            }
            self.buffer.extend_from_slice(o);
        }
        self.buffered() >= self.params.min_samples.max(2)
    }

    /// Learns a new landmark from the buffer into `library` and its capabilities (trained, or
    /// transferred without a trainer); returns the new landmark's index, or `None` if learning
    /// failed (counted in the report).
    pub fn learn(&mut self, library: &mut CapabilityLibrary) -> Option<usize> {
        let result = self.try_learn(library);
        self.buffer.clear();
        self.run = 0;
        let delta = match result {
            Some((_, added)) => LifelongReport {
                new_contexts: 1,
                capabilities_added: added,
                failures: 0,
            },
            None => LifelongReport {
                failures: 1,
                ..LifelongReport::default()
            },
        };
        self.report.add(&delta);
        if let Some(trainer) = &self.trainer {
            trainer.record(&delta);
        }
        result.map(|(landmark, _)| landmark)
    }

    fn try_learn(&mut self, library: &mut CapabilityLibrary) -> Option<(usize, usize)> {
        let grown = self.grow(&library.contexts)?;
        match self.trainer.clone() {
            Some(trainer) => {
                let learned = trainer.train(&grown.contexts, &[grown.index]).ok()?;
                library.contexts = grown.contexts;
                let added = learned.capabilities.len();
                for capability in learned.capabilities {
                    library.capabilities.insert(capability).ok()?;
                }
                for infeasible in learned.infeasible {
                    library.capabilities.mark_infeasible(infeasible);
                }
                Some((grown.index, added))
            }
            None => transfer(library, grown),
        }
    }

    /// The context set with the buffer's new landmark appended.
    fn grow(&mut self, contexts: &ContextSet) -> Option<Grown> {
        if self.dim != contexts.group().observation_dim() {
            return None;
        }
        let samples = gng::Samples::new(&self.buffer, self.dim).ok()?;
        let params = gng::GngParams::new()
            .max_nodes(self.params.fine_units.max(2))
            .lambda(10)
            .max_epochs(20)
            .check()
            .ok()?;
        let model = params.fit(&samples, &mut self.rng).ok()?;
        let fine: Vec<Vec<f32>> = (0..model.len())
            .map(|u| model.weights(u).to_vec())
            .collect();
        let count = self.buffered();
        let mut prototype = vec![0.0f32; self.dim];
        for o in self.buffer.chunks_exact(self.dim) {
            for (p, v) in prototype.iter_mut().zip(o) {
                *p += v / count as f32;
            }
        }
        let parent = contexts.identify(&prototype).ok()?;
        let mut landmarks: Vec<Landmark> = contexts.landmarks().to_vec();
        let index = landmarks.len();
        landmarks.push(Landmark::unmerged(
            prototype,
            fine.clone(),
            (0..model.len()).collect(),
            count,
        ));
        let contexts = ContextSet::from_parts(
            contexts.group().clone(),
            landmarks,
            contexts.merge_distance(),
            contexts.tau(),
            contexts.percentile(),
        )
        .ok()?;
        Some(Grown {
            contexts,
            index,
            fine,
            parent,
        })
    }
}

/// The transfer without a simulator: each new fine unit takes the action values of the parent
/// landmark `L`'s fine state for it, actions and predicates mapped through `g` (new canonical
/// predicate `g^-1.q~` for `L`'s canonical `q~`), `L`'s robustness counts as a prior.
fn transfer(library: &mut CapabilityLibrary, grown: Grown) -> Option<(usize, usize)> {
    let old_contexts = &library.contexts;
    let parent = grown.parent;
    let parent_states: Vec<usize> = grown
        .fine
        .iter()
        .map(|u| old_contexts.fine_state(&parent, u))
        .collect::<Result<_, _>>()
        .ok()?;
    let group = grown.contexts.group();
    let inverse = group.inverse(parent.element)?;
    let mut added = Vec::new();
    for &c in library.capabilities.applicable(parent.landmark) {
        let old = library.capabilities.get(c)?;
        let actions = old.policy.actions();
        let mut q = Vec::with_capacity(parent_states.len() * actions);
        for &s in &parent_states {
            for a in 0..actions {
                // New canonical = world frame; the parent's canonical action for world action
                // `a` is `g.a`.
                let mapped = group.act_action(parent.element, a)?;
                q.push(old.policy.q(s, mapped));
            }
        }
        let policy = TabularPolicy::from_table(parent_states.len(), actions, q).ok()?;
        let predicate = group.act_predicate(inverse, old.predicate)?;
        added.push(Capability::new(
            grown.index,
            predicate,
            policy,
            old.robustness,
        ));
    }
    library.contexts = grown.contexts;
    let count = added.len();
    for capability in added {
        library.capabilities.insert(capability).ok()?;
    }
    Some((grown.index, count))
}
