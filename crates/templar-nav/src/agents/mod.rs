//! Controllers: the paper's agents and the baselines, each a [`crate::episode::Controller`].

pub mod capability;
pub mod complex;
pub mod dwa;
pub mod oracle;
pub mod orca;
pub mod potential_field;
pub mod registry;
pub mod replan;
pub mod shield;
