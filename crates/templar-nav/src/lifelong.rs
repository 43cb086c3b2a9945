//! Lifelong learning of new contexts (`--lifelong`, off by default; DESIGN step 3).
//!
//! An observation that stays unfamiliar (`d >= tau`) for `consecutive` steps in a row is
//! buffered (the first `consecutive - 1` of a run are treated as transient noise, e.g. an
//! obstacle passing by). When the buffer holds `min_samples` observations, a small Growing
//! Neural Gas is fitted on them: its units become the new landmark's fine state space and the
//! buffer's mean its prototype, in the world frame (its canonical frame, operator identity).
//!
//! Capabilities for the new landmark are *transferred*, not trained: the agent has no simulator
//! of the test world, so instead of the training rollouts the new landmark inherits the
//! capabilities of the landmark its prototype is identified with (`L`, `g`): each new fine unit
//! takes the action values of `L`'s fine state for it, with actions and predicates mapped through
//! `g` (new canonical predicate `g^-1.q~` for `L`'s canonical `q~`), and `L`'s robustness counts
//! as a prior. This keeps the representation growing online; replacing the transfer by real
//! rollouts needs a simulator hook in the episode loop.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use templar::capability::Capability;
use templar::context::{ContextSet, Identification, Landmark, Member};
use templar::library::CapabilityLibrary;
use templar::policy::TabularPolicy;

/// When and how much to learn.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LifelongParams {
    /// Unfamiliar steps in a row before observations are buffered.
    pub consecutive: usize,
    /// Buffered observations that trigger learning a new context.
    pub min_samples: usize,
    /// Most GNG units (fine states) of a new landmark.
    pub fine_units: usize,
    /// Seed of the GNG's stream.
    pub seed: u64,
}

impl Default for LifelongParams {
    fn default() -> Self {
        Self {
            consecutive: 5,
            min_samples: 40,
            fine_units: 12,
            seed: 0x11fe,
        }
    }
}

/// What lifelong learning added in one run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct LifelongReport {
    /// New landmark contexts.
    pub new_contexts: usize,
    /// Capabilities added for them.
    pub capabilities_added: usize,
    /// Learning attempts that failed (GNG or validation error) and were dropped.
    pub failures: usize,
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
}

impl LifelongLearner {
    /// A learner with `params`.
    pub fn new(params: LifelongParams) -> Self {
        Self {
            params,
            run: 0,
            buffer: Vec::new(),
            dim: 0,
            report: LifelongReport::default(),
            rng: ChaCha8Rng::seed_from_u64(params.seed),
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
    /// [`LifelongLearner::learn`].
    pub fn wants_to_learn(&mut self, o: &[f32], id: &Identification) -> bool {
        if id.familiar {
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

    /// Learns a new landmark from the buffer into `library` and transfers capabilities to it;
    /// returns the new landmark's index, or `None` if learning failed (counted in the report).
    pub fn learn(&mut self, library: &mut CapabilityLibrary) -> Option<usize> {
        let result = self.try_learn(library);
        self.buffer.clear();
        self.run = 0;
        match result {
            Some((landmark, added)) => {
                self.report.new_contexts += 1;
                self.report.capabilities_added += added;
                Some(landmark)
            }
            None => {
                self.report.failures += 1;
                None
            }
        }
    }

    fn try_learn(&mut self, library: &mut CapabilityLibrary) -> Option<(usize, usize)> {
        let contexts = &library.contexts;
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
        // The landmark whose capabilities transfer: the nearest one to the new prototype.
        let parent = contexts.identify(&prototype).ok()?;
        let parent_states: Vec<usize> = fine
            .iter()
            .map(|u| contexts.fine_state(&parent, u))
            .collect::<Result<_, _>>()
            .ok()?;
        let mut landmarks: Vec<Landmark> = contexts.landmarks().to_vec();
        let new_index = landmarks.len();
        landmarks.push(Landmark {
            prototype,
            fine,
            members: vec![Member {
                units: (0..model.len()).collect(),
                operator: 0,
                samples: count,
            }],
            stabiliser: vec![0],
            samples: count,
        });
        let grown = ContextSet::from_parts(
            contexts.group().clone(),
            landmarks,
            contexts.merge_distance(),
            contexts.tau(),
            contexts.percentile(),
        )
        .ok()?;
        let group = grown.group();
        let inverse = group.inverse(parent.element)?;
        let mut added = Vec::new();
        for &c in library.capabilities.applicable(parent.landmark) {
            let old = library.capabilities.get(c)?;
            let actions = old.policy.actions();
            let mut q = Vec::with_capacity(parent_states.len() * actions);
            for &s in &parent_states {
                for a in 0..actions {
                    // New canonical = world frame; the parent's canonical action for world
                    // action `a` is `g.a`.
                    let mapped = group.act_action(parent.element, a)?;
                    q.push(old.policy.q(s, mapped));
                }
            }
            let policy = TabularPolicy::from_table(parent_states.len(), actions, q).ok()?;
            let predicate = group.act_predicate(inverse, old.predicate)?;
            added.push(Capability::new(
                new_index,
                predicate,
                policy,
                old.robustness,
            ));
        }
        library.contexts = grown;
        let count = added.len();
        for capability in added {
            library.capabilities.insert(capability).ok()?;
        }
        Some((new_index, count))
    }
}
