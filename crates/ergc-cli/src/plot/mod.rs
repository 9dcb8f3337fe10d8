//! The plots of a run, a comparison, a sweep and a tuning session (SVG, drawn with plotters).
//! The library computes every number; this module only draws them.

pub mod compare;
pub mod run;
pub mod sweep;
pub mod tune;
pub mod vehicle;
