//! # templar: reusable local policy templates
//!
//! The domain-agnostic capability model of Rosman & Ramamoorthy (2012). A *capability*
//! `C = <chi, mu, p, delta>` couples a perceptual **context** `chi` (a landmark learned from
//! random experience), a **policy** `mu` learned for it, the **predicate** `p` it achieves, and
//! its **robustness** `delta`, the estimated probability that running `mu` in `chi` fails to make
//! `p` true (eq. 4). Contexts are identified from observations by nearest landmark under a
//! **symmetry group** (eq. 2), capabilities applicable in a context are those built on it (eq. 3),
//! and the **capability complex** organises capabilities that can be held together for planning
//! (section 6).
//!
//! Nothing here knows about navigation: a domain supplies observations as `f32` vectors, a
//! finite action set and predicate set, and the permutations its symmetries induce on them.
#![warn(missing_docs)]

pub mod agent;
pub mod capability;
pub mod complex;
pub mod context;
pub mod library;
pub mod perception;
pub mod policy;
pub mod progress;
pub mod robustness;
pub mod seed;
pub mod symmetry;
pub mod train;
