//! The `sim` stage: plants, governor, QP and integration → `Trace` (only the QP layer so far).

pub mod qp;
