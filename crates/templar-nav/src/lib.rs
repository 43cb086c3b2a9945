//! # templar-nav: the navigation domain of the paper (section 5)
//!
//! Random simple-polygon worlds of 4 to 12 sides with 10 to 15 disc obstacles doing a random walk
//! at 0.6 of the agent's speed; a disc agent with noisy dynamics and a ring of 32 world-aligned
//! range sensors; the optimal reference `L*` in the stationary snapshot; the episode loop, the
//! agents and the baselines that run in it.
#![warn(missing_docs)]

pub mod actions;
pub mod agents;
pub mod contact;
pub mod dynamics;
pub mod episode;
pub mod eval;
pub mod experiment;
pub mod explore;
pub mod geojson;
pub mod geometry;
pub mod goals;
pub mod lifelong;
pub mod motion;
pub mod obstacles;
pub mod perception;
pub mod planning;
pub mod ring;
pub mod rollout;
pub mod scene;
pub mod sensors;
pub mod sim;
pub mod spec;
pub mod streams;
pub mod trace;
pub mod training;
pub mod wall_risk;
pub mod world;
