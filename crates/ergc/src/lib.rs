#![doc = include_str!("../../../docs/ARCHITECTURE.md")]
#![deny(unsafe_code)]

pub mod check;
pub mod compile;
pub mod diagnostics;
pub mod exact;
pub mod geometry;
pub mod jet;
pub mod limits;
pub mod monitor;
pub mod number;
pub mod pipeline;
pub mod plan;
pub mod report;
pub mod sim;
pub mod smooth;
pub mod spatial;
pub mod time;
pub mod tune;

pub use ergc_linalg as linalg;
pub use ergc_syntax as syntax;
pub use ergc_syntax::{fmt, span};
