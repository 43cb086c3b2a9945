//! Planners on the static map and the stationary snapshot (to be written).
