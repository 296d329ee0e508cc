//! Generative models: the `GenerativeModel` family of traits and its implementors.

#[cfg(feature = "neural")]
pub mod neural;
