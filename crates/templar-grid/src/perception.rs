//! The grid's perception: the core pipeline ([`templar::perception`]) on 5x5 patches under D4,
//! and how its landmarks match the ground-truth classes of [`crate::truth`].
//!
//! [`measure`] learns the contexts from `explore.worlds` training worlds, then explores
//! `explore.truth_worlds` held-out test worlds the same way and identifies every patch: the
//! contingency table of (class, landmark) and the adjusted Rand index against the 7 classes and
//! against the 51 exact orbits say whether perception finds the contexts a person would name.

use serde::Serialize;
use templar::perception::{self as core, Perception};
use templar::symmetry::SymmetryError;
use thiserror::Error;

use crate::agreement::Contingency;
use crate::explore::{ExploreError, collect_observations};
use crate::patch::{self, DIM};
use crate::spec::{GridSpec, SpecError};
use crate::streams::{self, Population};
use crate::truth::{self, Class};

/// Why perception or its measurement failed.
#[derive(Debug, Error)]
pub enum PerceptionError {
    /// The spec is invalid.
    #[error(transparent)]
    Spec(#[from] SpecError),
    /// Exploration failed.
    #[error(transparent)]
    Explore(#[from] ExploreError),
    /// The patch group could not be built (a bug, reported rather than panicking).
    #[error("D4 on the patch: {0}")]
    Symmetry(#[from] SymmetryError),
    /// The core pipeline failed.
    #[error(transparent)]
    Pipeline(#[from] core::PerceptionError),
    /// Identifying a patch failed.
    #[error("identify: {0}")]
    Identify(#[from] templar::context::ContextError),
}

/// The contexts learned from `observations` (rows of [`DIM`] patches) under D4, the GNG on the
/// master seed's [`streams::GNG`] stream.
pub fn learn_contexts(
    spec: &GridSpec,
    observations: &[f32],
) -> Result<Perception, PerceptionError> {
    spec.validate()?;
    let gng = spec.gng.clone().check().map_err(SpecError::from)?;
    let mut rng = templar::seed::stream(spec.seed, 0, streams::GNG);
    Ok(core::learn_contexts_with(
        observations,
        &gng,
        &spec.contexts,
        patch::group()?,
        &mut rng,
        &(),
    )?)
}

/// How the landmarks match the ground truth on held-out worlds.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TruthMatch {
    /// Patches identified.
    pub observations: usize,
    /// Of them, unfamiliar (`d >= tau`; still counted under their nearest landmark).
    pub unfamiliar: usize,
    /// `counts[class][landmark]`, classes in [`Class::ALL`] order.
    pub classes: Contingency,
    /// Adjusted Rand index of landmarks against the 7 classes.
    pub ari_classes: f64,
    /// Adjusted Rand index of landmarks against the 51 orbits.
    pub ari_orbits: f64,
    /// Share of patches whose landmark's most common class is their class: high purity with a
    /// low ARI means landmarks split classes (by the outer ring of the patch) but rarely mix them.
    pub purity_classes: f64,
}

impl TruthMatch {
    /// The contingency table as Markdown: a row per class, a column per landmark, row totals.
    pub fn table(&self) -> String {
        let landmarks = self.classes.column_sums().len();
        let mut s = String::from("| class |");
        for l in 0..landmarks {
            s += &format!(" L{l} |");
        }
        s += " total |\n|---|";
        s += &"---:|".repeat(landmarks + 1);
        s.push('\n');
        for (class, row) in Class::ALL.iter().zip(&self.classes.counts) {
            s += &format!("| {} |", class.name());
            for n in row {
                s += &format!(" {n} |");
            }
            s += &format!(" {} |\n", row.iter().sum::<usize>());
        }
        s += "| total |";
        for n in self.classes.column_sums() {
            s += &format!(" {n} |");
        }
        s += &format!(" {} |\n", self.classes.total());
        s
    }
}

/// Identifies every patch of `observations` and compares the landmarks with the classes and
/// orbits of the patches' 3x3 neighbourhoods.
pub fn match_truth(
    perception: &Perception,
    observations: &[f32],
) -> Result<TruthMatch, PerceptionError> {
    let contexts = &perception.contexts;
    let orbits = truth::orbits();
    let mut classes = Vec::new();
    let mut orbit_pairs = Vec::new();
    let mut unfamiliar = 0;
    for o in observations.chunks_exact(DIM) {
        let id = contexts.identify(o)?;
        unfamiliar += usize::from(!id.familiar);
        let code = truth::code(o);
        classes.push((Class::of(code).index(), id.landmark));
        let orbit = orbits.binary_search(&truth::canonical(code)).unwrap_or(0);
        orbit_pairs.push((orbit, id.landmark));
    }
    let classes = Contingency::from_pairs(Class::ALL.len(), contexts.len(), classes);
    let orbits = Contingency::from_pairs(orbits.len(), contexts.len(), orbit_pairs);
    Ok(TruthMatch {
        observations: classes.total(),
        unfamiliar,
        ari_classes: classes.adjusted_rand_index(),
        ari_orbits: orbits.adjusted_rand_index(),
        purity_classes: classes.purity(),
        classes,
    })
}

/// The whole measurement: explore training worlds, learn the contexts, explore held-out test
/// worlds, match their patches against the ground truth.
pub fn measure(spec: &GridSpec) -> Result<(Perception, TruthMatch), PerceptionError> {
    let training = collect_observations(spec, Population::Training, spec.explore.worlds)?;
    let perception = learn_contexts(spec, &training)?;
    let held_out = collect_observations(spec, Population::Test, spec.explore.truth_worlds)?;
    let matched = match_truth(&perception, &held_out)?;
    Ok((perception, matched))
}
