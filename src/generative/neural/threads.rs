//! Thread control for the neural ops.
//!
//! Our custom ops and candle's matmul run on rayon's global pool. Its size is fixed by
//! `RAYON_NUM_THREADS` or, once, by [`set_num_threads`] before any parallel work. Results are
//! deterministic for a given thread count (reductions use fixed partitions).

use crate::{Error, Result};

/// Sets the number of worker threads (rayon's global pool and the ops' work split).
///
/// Must be called before the first parallel operation; calling it again with the same count
/// is a no-op.
///
/// # Errors
/// [`Error::Config`] for `n == 0`, or when the global pool already runs with another size.
pub fn set_num_threads(n: usize) -> Result<()> {
    if n == 0 {
        return Err(Error::Config(
            "set_num_threads: thread count must be positive".into(),
        ));
    }
    if rayon::ThreadPoolBuilder::new()
        .num_threads(n)
        .build_global()
        .is_err()
        && rayon::current_num_threads() != n
    {
        return Err(Error::Config(format!(
            "set_num_threads({n}): rayon's global pool already runs {} threads (set RAYON_NUM_THREADS or call earlier)",
            rayon::current_num_threads()
        )));
    }
    crate::generative::neural::ops::kernels::store_num_threads(n);
    Ok(())
}

/// The number of threads the ops split work over.
pub fn num_threads() -> usize {
    crate::generative::neural::ops::num_threads()
}
