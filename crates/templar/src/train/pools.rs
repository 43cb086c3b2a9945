//! Start pools: per landmark, the starts of local rollouts identified as it.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::{Domain, Progress, TrainError};
use crate::context::ContextSet;

/// One start of a local rollout: the domain's start, its instance, and how it was identified.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Start<S> {
    /// Index of the instance in the pool's instance list.
    pub instance: usize,
    /// Where (and when) in the instance, in the domain's terms.
    pub at: S,
    /// The identified landmark.
    pub landmark: usize,
    /// The group element of the identification (world frame -> canonical frame).
    pub element: usize,
}

/// Instances and, per landmark, the starts familiarly identified as it.
#[derive(Debug, Clone)]
pub struct StartPools<I, S> {
    /// The instances the starts live in.
    pub instances: Vec<I>,
    /// `pools[l]` = the starts identified as landmark `l`.
    pub pools: Vec<Vec<Start<S>>>,
}

impl<I: Send + Sync, S: Copy + Send + Sync> StartPools<I, S> {
    /// Samples `per_instance` candidate starts in each instance ([`Domain::sample_starts`]),
    /// identifies them, and keeps the familiar ones in the pool of their landmark (an
    /// unfamiliar start belongs to no landmark's local task). Deterministic whatever the thread
    /// count: each instance has its own stream and the pools are filled in instance order.
    /// `progress` ticks once per instance.
    pub fn sample<D>(
        domain: &D,
        contexts: &ContextSet,
        instances: Vec<I>,
        per_instance: usize,
        progress: &dyn Progress,
    ) -> Result<Self, TrainError>
    where
        D: Domain<Instance = I, Start = S>,
    {
        let per: Vec<Vec<Start<S>>> = instances
            .par_iter()
            .enumerate()
            .map(|(index, instance)| {
                let sampled = domain.sample_starts(instance, per_instance).map_err(|e| {
                    TrainError::Starts {
                        index,
                        source: Box::new(e),
                    }
                })?;
                let mut starts = Vec::with_capacity(sampled.len());
                for s in sampled {
                    let id = contexts.identify(&s.observation)?;
                    if id.familiar {
                        starts.push(Start {
                            instance: index,
                            at: s.start,
                            landmark: id.landmark,
                            element: id.element,
                        });
                    }
                }
                progress.tick();
                Ok(starts)
            })
            .collect::<Result<_, TrainError>>()?;
        let mut pools = vec![Vec::new(); contexts.len()];
        for start in per.into_iter().flatten() {
            // `identify` answers a landmark of `contexts`, so the pool exists.
            pools[start.landmark].push(start);
        }
        Ok(Self { instances, pools })
    }

    /// The starts of landmark `l` (empty beyond the landmarks).
    pub fn pool(&self, l: usize) -> &[Start<S>] {
        self.pools.get(l).map_or(&[], Vec::as_slice)
    }

    /// Total number of starts.
    pub fn len(&self) -> usize {
        self.pools.iter().map(Vec::len).sum()
    }

    /// Whether there are no starts at all.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Starts per landmark (for provenance).
    pub fn counts(&self) -> Vec<usize> {
        self.pools.iter().map(Vec::len).collect()
    }
}
