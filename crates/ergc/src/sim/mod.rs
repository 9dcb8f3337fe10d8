//! The `sim` stage: a compiled [`crate::compile::Program`] → a [`Trace`]: the ERG-guided CBF
//! closed loop ([`erg`]), its QP layer ([`qp`]), the rigid-body quadrotor on that loop ([`quadrotor`], [`se3`]) and the recorded run ([`trace`]).

pub mod erg;
pub mod hocbf;
pub mod qp;
pub mod quadrotor;
pub mod se3;
pub mod trace;

pub use trace::{Event, EventKind, Trace};
