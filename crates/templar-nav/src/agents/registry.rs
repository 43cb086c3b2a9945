//! The agent factory: every controller the evaluation can run, by the name used in specs,
//! on the command line and in result files.
//!
//! `optimal` is not here: it is the reference row of the evaluation (`L = L*` by definition),
//! not a controller.

use std::sync::Arc;

use templar::library::CapabilityLibrary;
use thiserror::Error;

use crate::agents::capability::{AgentError, CapabilityAgent, CapabilityParams};
use crate::agents::complex::{ComplexAgent, ComplexParams};
use crate::agents::dwa::{Dwa, DwaParams, DwaParamsError};
use crate::agents::oracle::{Oracle, OracleParams, OracleParamsError};
use crate::agents::orca::{Orca, OrcaParams, OrcaParamsError};
use crate::agents::potential_field::{
    PotentialField, PotentialFieldParams, PotentialFieldParamsError,
};
use crate::agents::replan::Replan;
use crate::agents::shield::{Shield, ShieldParams};
use crate::contact::ContactPredictor;
use crate::episode::{Action, Controller, ControllerStats, Percept, Privileged};
use crate::experiment::ExperimentSpec;
use crate::lifelong::LifelongTrainer;
use crate::trace::Decision;
use crate::world::World;

/// Every name [`build`] knows.
pub const KNOWN: &[&str] = &[
    "oracle",
    "replan",
    "dwa",
    "potential-field",
    "orca",
    "capability",
    "capability-no-delta",
    "complex",
    "capability+shield",
    "complex+shield",
    "capability+contact",
    "complex+contact",
];

/// The agents that act from a capability library.
pub const NEEDS_LIBRARY: &[&str] = &[
    "capability",
    "capability-no-delta",
    "complex",
    "capability+shield",
    "complex+shield",
    "capability+contact",
    "complex+contact",
];

/// The agents whose `{name}+contact` variant also acts on the library's learned contact
/// predicate ([`ContactPredictor`]); `reproduce` shows each next to its agent.
pub const WITH_CONTACT: &[&str] = &["capability", "complex"];

/// Why an agent could not be built.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum RegistryError {
    /// The name is not one of [`KNOWN`].
    #[error("unknown agent `{name}`; known agents: {}", KNOWN.join(", "))]
    Unknown {
        /// The name asked for.
        name: String,
    },
    /// The agent acts from a capability library and none was given.
    #[error("agent `{name}` needs a capability library (--library)")]
    NeedsLibrary {
        /// The agent.
        name: String,
    },
    /// The agent is known but its controller is not built into this version.
    #[error("agent `{name}` is not available in this build")]
    NotAvailable {
        /// The agent.
        name: String,
    },
    /// The agent acts on the library's learned contact predicate and the library has none.
    #[error(
        "agent `{name}` needs the learned contact predicate, which this library was trained without (by an older templar): retrain it (`templar train`)"
    )]
    NoContactPredictor {
        /// The agent.
        name: String,
    },
    /// The library's contact predicate cannot be used.
    #[error("{name}: the library's contact predicate: {what}")]
    ContactPredictor {
        /// The agent.
        name: String,
        /// Why.
        what: String,
    },
    /// The library does not fit the domain of the spec.
    #[error("{name}: {source}")]
    Library {
        /// The agent.
        name: String,
        /// Why.
        source: AgentError,
    },
    /// The DWA defaults do not fit the spec.
    #[error("dwa: {0}")]
    Dwa(#[from] DwaParamsError),
    /// The potential-field defaults do not fit the spec.
    #[error("potential-field: {0}")]
    PotentialField(#[from] PotentialFieldParamsError),
    /// The ORCA defaults do not fit the spec.
    #[error("orca: {0}")]
    Orca(#[from] OrcaParamsError),
    /// The oracle's defaults do not fit the spec.
    #[error("oracle: {0}")]
    Oracle(#[from] OracleParamsError),
}

/// Whether the agent `name` is given the true obstacle states.
pub fn is_privileged(name: &str) -> bool {
    matches!(name, "oracle" | "orca" | "replan")
}

/// The controller `name` for `spec`, with its default parameters; the capability agents act
/// from `library`.
pub fn build(
    name: &str,
    spec: &ExperimentSpec,
    library: Option<&Arc<CapabilityLibrary>>,
) -> Result<Box<dyn Controller + Send>, RegistryError> {
    build_with_lifelong(name, spec, library, None)
}

/// [`build`], the capability agents (`capability`, `capability-no-delta`) learning new contexts
/// with a learner of `lifelong` when given (`--lifelong`); the other agents ignore it.
pub fn build_with_lifelong(
    name: &str,
    spec: &ExperimentSpec,
    library: Option<&Arc<CapabilityLibrary>>,
    lifelong: Option<&Arc<LifelongTrainer>>,
) -> Result<Box<dyn Controller + Send>, RegistryError> {
    let nav = spec.nav();
    if let Some(inner) = name.strip_suffix("+contact")
        && WITH_CONTACT.contains(&inner)
    {
        let Some(library) = library else {
            return Err(RegistryError::NeedsLibrary { name: name.into() });
        };
        let predictor = match ContactPredictor::from_library(library) {
            Ok(Some(predictor)) => predictor,
            Ok(None) => return Err(RegistryError::NoContactPredictor { name: name.into() }),
            Err(e) => {
                return Err(RegistryError::ContactPredictor {
                    name: name.into(),
                    what: e.to_string(),
                });
            }
        };
        let (moving, waiting) = (Arc::new(predictor.moving), Arc::new(predictor.waiting));
        let unfit = |source| RegistryError::Library {
            name: name.into(),
            source,
        };
        // One arm per agent of `WITH_CONTACT`.
        let agent: Box<dyn Controller + Send> = match inner {
            "complex" => Box::new(
                ComplexAgent::new(Arc::clone(library), spec, ComplexParams::contact(spec))
                    .map_err(unfit)?
                    .with_contact_model(moving)
                    .with_wait_contact_model(waiting),
            ),
            "capability" => Box::new(
                CapabilityAgent::new(Arc::clone(library), spec, CapabilityParams::with_contact())
                    .map_err(unfit)?
                    .with_contact_model(moving)
                    .with_wait_contact_model(waiting),
            ),
            _ => return Err(RegistryError::Unknown { name: name.into() }),
        };
        return Ok(Box::new(Named {
            name: name.to_owned(),
            inner: agent,
        }));
    }
    if let Some(inner) = name.strip_suffix("+shield")
        && matches!(inner, "capability" | "complex")
    {
        // The complex agent without its own rule filters and a tighter shield (see
        // `ComplexParams::shielded`, `ShieldParams::behind_complex`).
        let (agent, params) = match (inner, library) {
            ("complex", Some(library)) => (
                complex_agent(name, library, spec, ComplexParams::shielded(spec))?,
                ShieldParams::behind_complex(),
            ),
            _ => (
                build_with_lifelong(inner, spec, library, lifelong)?,
                ShieldParams::default(),
            ),
        };
        return Ok(Box::new(Shield::with_params(agent, &nav, params)?));
    }
    match name {
        "oracle" => Ok(Box::new(Oracle::new(&nav, OracleParams::default())?)),
        "replan" => Ok(Box::new(Replan::new(&nav.agent))),
        "dwa" => Ok(Box::new(Dwa::new(&nav, DwaParams::default())?)),
        "potential-field" => Ok(Box::new(PotentialField::new(
            &nav,
            PotentialFieldParams::default(),
        )?)),
        "orca" => Ok(Box::new(Orca::new(&nav, OrcaParams::default())?)),
        "capability" | "capability-no-delta" | "complex" => {
            let Some(library) = library else {
                return Err(RegistryError::NeedsLibrary { name: name.into() });
            };
            let params = CapabilityParams {
                without_delta: name == "capability-no-delta",
                ..CapabilityParams::default()
            };
            match name {
                "complex" => complex_agent(name, library, spec, ComplexParams::from_spec(spec)),
                _ => CapabilityAgent::new(Arc::clone(library), spec, params)
                    .map(|a| match lifelong {
                        Some(trainer) => a.with_lifelong(trainer.learner()),
                        None => a,
                    })
                    .map(|a| Box::new(a) as Box<dyn Controller + Send>)
                    .map_err(|source| RegistryError::Library {
                        name: name.into(),
                        source,
                    }),
            }
        }
        _ => Err(RegistryError::Unknown { name: name.into() }),
    }
}

/// The complex agent named `name` (for errors) with `params`.
fn complex_agent(
    name: &str,
    library: &Arc<CapabilityLibrary>,
    spec: &ExperimentSpec,
    params: ComplexParams,
) -> Result<Box<dyn Controller + Send>, RegistryError> {
    ComplexAgent::new(Arc::clone(library), spec, params)
        .map(|a| Box::new(a) as Box<dyn Controller + Send>)
        .map_err(|source| RegistryError::Library {
            name: name.into(),
            source,
        })
}

/// A controller under a variant's name (`complex+contact`, `capability+contact`).
struct Named {
    name: String,
    inner: Box<dyn Controller + Send>,
}

impl Controller for Named {
    fn name(&self) -> &str {
        &self.name
    }
    fn privileged(&self) -> bool {
        self.inner.privileged()
    }
    fn reset(&mut self, world: &World, seed: u64) {
        self.inner.reset(world, seed);
    }
    fn act(&mut self, percept: &Percept<'_>, privileged: Option<&Privileged<'_>>) -> Action {
        self.inner.act(percept, privileged)
    }
    fn stats(&self) -> ControllerStats {
        self.inner.stats()
    }
    fn explain(&self) -> Option<Decision> {
        self.inner.explain()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn baselines_are_built_under_their_own_names() {
        let spec = ExperimentSpec::default();
        for name in ["oracle", "replan", "dwa", "potential-field", "orca"] {
            let agent = build(name, &spec, None).unwrap();
            assert_eq!(agent.name(), name);
            assert_eq!(agent.privileged(), is_privileged(name), "{name}");
        }
    }

    #[test]
    fn unknown_name_lists_the_known_ones() {
        let err = build("teleport", &ExperimentSpec::default(), None)
            .err()
            .unwrap();
        assert!(matches!(err, RegistryError::Unknown { .. }));
        let message = err.to_string();
        assert!(message.contains("teleport") && message.contains("potential-field"));
    }

    /// A predictor of empty tables: the registry needs only its presence.
    fn empty_predictor() -> ContactPredictor {
        use crate::contact::{Assessment, ContactModel, ContactParams};
        let moving = ContactModel::empty(ContactParams::default(), 0.15);
        let waiting = ContactModel {
            wait: true,
            ..moving.clone()
        };
        ContactPredictor {
            moving,
            waiting,
            threshold: crate::training::CONTACT_THRESHOLD,
            assessment: Assessment::default(),
            wait_assessment: Assessment::default(),
        }
    }

    #[test]
    fn every_contact_variant_is_known_and_needs_a_library() {
        for inner in WITH_CONTACT {
            let variant = format!("{inner}+contact");
            assert!(KNOWN.contains(&variant.as_str()), "{variant}");
            assert!(NEEDS_LIBRARY.contains(&variant.as_str()), "{variant}");
            assert!(!is_privileged(&variant));
        }
    }

    #[test]
    fn a_contact_variant_names_the_fix_for_a_library_trained_without_the_predicate() {
        let spec = ExperimentSpec::default();
        let mut library = crate::agents::complex::open_space_library(&spec);
        let old = Arc::new(library.clone());
        let err = build("complex+contact", &spec, Some(&old)).err().unwrap();
        assert_eq!(
            err,
            RegistryError::NoContactPredictor {
                name: "complex+contact".into()
            }
        );
        assert!(err.to_string().contains("retrain"), "{err}");
        // With the predicate stored it builds under its own name, as a learned agent.
        empty_predictor().attach(&mut library);
        for variant in ["capability+contact", "complex+contact"] {
            let agent = build(variant, &spec, Some(&Arc::new(library.clone()))).unwrap();
            assert_eq!(agent.name(), variant);
            assert!(!agent.privileged());
            let err = build(variant, &spec, Some(&old)).err().unwrap();
            assert!(matches!(err, RegistryError::NoContactPredictor { .. }));
        }
        // A stored predicate that does not fit its cells is refused, naming the field.
        let mut damaged = empty_predictor();
        damaged.waiting.trials.pop();
        damaged.attach(&mut library);
        let err = build("complex+contact", &spec, Some(&Arc::new(library)))
            .err()
            .unwrap();
        assert!(
            matches!(err, RegistryError::ContactPredictor { .. })
                && err.to_string().contains("extensions.contact.waiting"),
            "{err}"
        );
    }

    #[test]
    fn capability_agents_need_a_library() {
        let err = build("complex", &ExperimentSpec::default(), None)
            .err()
            .unwrap();
        assert!(matches!(err, RegistryError::NeedsLibrary { .. }));
    }
}
