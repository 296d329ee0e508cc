//! Inference: belief updates and free-energy ledgers.

pub mod discrete;
