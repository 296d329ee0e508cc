//! Discrete state inference.
