//! Beliefs: probability distributions an agent holds over hidden quantities.
//!
//! Every belief validates at construction (`new -> Result`) and caches what its
//! hot paths need (`ln p` for [`Categorical`], `ψ(α)` sums for [`Dirichlet`]).
//! Capabilities are small traits so that models of very different kinds share
//! the same vocabulary:
//!
//! * [`Entropy`] — `H[q] = −E_q[ln q]`,
//! * [`KlDivergence`] — `KL[q ‖ p] = E_q[ln q − ln p] ≥ 0`,
//! * [`LogDensity`] — `ln q(x)`,
//! * sampling through [`rand::distr::Distribution`], with the RNG always passed in.
//!
//! ```
//! use actinf::belief::{Categorical, Entropy, KlDivergence};
//! let q = Categorical::new(vec![0.5, 0.25, 0.25])?;
//! let u = Categorical::uniform(3)?;
//! assert!((u.entropy() - 3f64.ln()).abs() < 1e-15);
//! // KL[q‖u] = ln 3 − H[q]
//! assert!((q.kl_divergence(&u)? - (3f64.ln() - q.entropy())).abs() < 1e-15);
//! # Ok::<(), actinf::Error>(())
//! ```

mod categorical;
mod dirichlet;
mod mean_field;

pub use categorical::Categorical;
pub use dirichlet::Dirichlet;
pub use mean_field::MeanField;

use crate::Result;

/// Tolerance used by constructors to check that probabilities sum to one.
pub const NORMALISATION_TOL: f64 = 1e-6;

/// Shannon / differential entropy `H[q] = −E_q[ln q]` in nats.
pub trait Entropy {
    /// The entropy in nats.
    fn entropy(&self) -> f64;
}

/// Kullback–Leibler divergence `KL[self ‖ other] = E_self[ln self − ln other]`.
pub trait KlDivergence<Rhs: ?Sized = Self> {
    /// The divergence in nats. Errors when the two distributions are defined over
    /// different spaces (e.g. different dimensions).
    fn kl_divergence(&self, other: &Rhs) -> Result<f64>;
}

/// Log density (or log mass) at a point.
pub trait LogDensity<X: ?Sized> {
    /// `ln q(x)`.
    fn ln_density(&self, x: &X) -> f64;
}
