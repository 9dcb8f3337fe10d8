//! The plots of a run, a comparison, a sweep and a tuning session (SVG, drawn with plotters).
//! The library computes every number; this module only draws them, in one palette
//! ([`palette`]) and with the legend beside the data ([`figure`]).

pub mod compare;
pub mod conjuncts;
pub mod figure;
pub mod html;
pub mod palette;
pub mod run;
pub mod sweep;
pub mod tune;
pub mod vehicle;
