//! Planning: expected free energy, policy posteriors, action selection.

pub mod discrete;
