//! The plots of a run, a comparison, a sweep and a tuning session (SVG, drawn with plotters).
//! The library computes every number; this module only draws them.

pub mod run;
pub mod tune;
pub mod vehicle;
