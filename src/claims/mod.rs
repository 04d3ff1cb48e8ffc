//! Claims, evidence and prose written from the typed outcomes of [`crate::analyses`].

pub mod periodic;
