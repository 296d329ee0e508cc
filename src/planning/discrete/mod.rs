//! Discrete planning.
