//! Turning typed outcomes into claims, evidence and prose (one module per area).

pub mod flat;
