//! Gradient mode: inside a [`no_grad`] scope our ops record no backward graph and the
//! convolution uses its cache-friendly inference path (PyTorch's `torch.no_grad()`).
//!
//! ```
//! use actinf::generative::neural::ops::{grad_enabled, no_grad};
//! assert!(grad_enabled());
//! {
//!     let _g = no_grad();
//!     assert!(!grad_enabled());
//! }
//! assert!(grad_enabled());
//! ```

use std::cell::Cell;

thread_local! {
    static NO_GRAD_DEPTH: Cell<usize> = const { Cell::new(0) };
}

/// Guard returned by [`no_grad`]; gradients are re-enabled when the last guard drops.
#[derive(Debug)]
#[must_use = "gradients are disabled only while the guard lives"]
pub struct NoGradGuard {
    _not_send: std::marker::PhantomData<*const ()>,
}

/// Disables graph recording for our ops on this thread until the guard drops (nestable).
pub fn no_grad() -> NoGradGuard {
    NO_GRAD_DEPTH.with(|d| d.set(d.get() + 1));
    NoGradGuard {
        _not_send: std::marker::PhantomData,
    }
}

impl Drop for NoGradGuard {
    fn drop(&mut self) {
        NO_GRAD_DEPTH.with(|d| d.set(d.get().saturating_sub(1)));
    }
}

/// Whether our ops record a backward graph on this thread.
pub fn grad_enabled() -> bool {
    NO_GRAD_DEPTH.with(|d| d.get() == 0)
}
