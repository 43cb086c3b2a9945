//! Controllers: the paper's agents and the baselines (to be written).
