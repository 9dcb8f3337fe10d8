//! The `sim` stage: a compiled [`crate::compile::Program`] → a [`Trace`]: the ERG-guided CBF
//! closed loop ([`erg`]), its QP layer ([`qp`]) and the recorded run ([`trace`]).

pub mod erg;
pub mod hocbf;
pub mod qp;
pub mod trace;

pub use trace::{Event, EventKind, Trace};
