#![doc = include_str!("../docs/ARCHITECTURE.md")]
#![deny(unsafe_code)]

pub mod check;
pub mod compile;
pub mod diagnostics;
pub mod fmt;
pub mod geometry;
pub mod linalg;
pub mod lsp;
pub mod monitor;
pub mod pipeline;
pub mod report;
pub mod sim;
pub mod span;
pub mod syntax;
pub mod tune;
