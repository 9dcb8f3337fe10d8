//! The `check` stage: names, kinds, dimensions and plant checks → a typed [`Mission`].

#![warn(missing_docs)]

pub mod typed;

pub use typed::Mission;
