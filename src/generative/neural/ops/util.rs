//! Small helpers for writing candle custom ops on the CPU backend.

use candle_core::{CpuStorage, Layout, WithDType};

/// The contiguous slice of `s` described by `l`, or a `RequiresContiguous` error.
pub(crate) fn slice<'a, T: WithDType>(
    s: &'a CpuStorage,
    l: &Layout,
    op: &'static str,
) -> candle_core::Result<&'a [T]> {
    let (a, b) = l
        .contiguous_offsets()
        .ok_or(candle_core::Error::RequiresContiguous { op })?;
    Ok(&s.as_slice::<T>()?[a..b])
}

/// Dispatches a generic body over the f32 / f64 variants of a [`CpuStorage`],
/// erroring for any other dtype.
macro_rules! dispatch_float {
    ($storage:expr, $op:expr, |$t:ident| $body:expr) => {
        match $storage {
            candle_core::CpuStorage::F32(_) => {
                type $t = f32;
                $body
            }
            candle_core::CpuStorage::F64(_) => {
                type $t = f64;
                $body
            }
            other => Err(candle_core::Error::UnsupportedDTypeForOp(
                candle_core::backend::BackendStorage::dtype(other),
                $op,
            )),
        }
    };
}
pub(crate) use dispatch_float;
