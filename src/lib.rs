#![doc = include_str!("../docs/ARCHITECTURE.md")]
#![deny(unsafe_code)]

pub mod check;
pub mod geometry;
pub mod monitor;
pub mod span;
