//! Generative models.

pub mod discrete;
