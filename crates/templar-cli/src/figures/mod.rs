//! Figures as SVG (a small builder) and PNG (resvg with an embedded font).

pub mod bins_page;
pub mod complex;
pub mod histogram;
pub mod landmarks;
pub mod png;
pub mod policies;
pub mod svg;
pub mod world;
pub mod worlds;
