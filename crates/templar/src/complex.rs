//! The capability simplicial complex (section 6) and planning over it.
//!
//! Vertices are capabilities (their ids in the [`crate::capability::CapabilitySet`]); a
//! k-simplex is a set of k + 1 capabilities whose predicates can be held *together* in the
//! intersection of their contexts (North and East together: moving diagonally). The complex is
//! learned from [`JointEvidence`]: how often the conjunction held when the member policies were
//! executed jointly. Transitions between contexts under a capability or simplex are counted in a
//! [`TransitionModel`], and [`planner`] reasons backwards from the goal over an abstract graph
//! whose edges carry a cost and a success probability.
//!
//! ```
//! use templar::complex::SimplicialComplex;
//! let mut complex = SimplicialComplex::default();
//! complex.insert(&[2, 0, 1]).unwrap();
//! assert!(complex.contains(&[0, 2]));
//! assert_eq!(complex.f_vector(), vec![3, 3, 1]);
//! complex.remove_vertex(1);
//! assert_eq!(complex.maximal_simplices(), vec![&[0, 2][..]]);
//! ```

mod joint;
mod options;
pub mod planner;
mod simplicial;
mod transitions;

pub use joint::{JointEvidence, JointRule};
pub use options::{OptionModel, TRANSITION_LAPLACE, TransitionWeighting, choose_simplex};
pub use simplicial::{ComplexError, MAX_SIMPLEX_VERTICES, SimplicialComplex};
pub use transitions::TransitionModel;

use std::borrow::Cow;

/// `simplex` as the sorted, duplicate-free vertex list the complex's maps are keyed by. Borrowed
/// when it already is one (every lookup of the complex agent's planner), so a lookup allocates
/// nothing.
fn sorted_key(simplex: &[usize]) -> Cow<'_, [usize]> {
    if simplex.windows(2).all(|w| w[0] < w[1]) {
        Cow::Borrowed(simplex)
    } else {
        let mut v = simplex.to_vec();
        v.sort_unstable();
        v.dedup();
        Cow::Owned(v)
    }
}
