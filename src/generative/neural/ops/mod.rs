//! Differentiable CPU ops that candle 0.11 lacks or gets wrong, as candle custom ops
//! (convolution and transposed convolution, nearest upsampling, max pooling, LeakyReLU, the
//! fused LSTM and GRU cell updates) or as compositions of candle
//! primitives whose gradients are correct (softmax, layer norm).

mod conv;
mod conv_transpose;
mod depthwise;
mod grad_mode;
mod gru;
pub(crate) mod kernels;
mod lstm;
mod lstm_seq;
mod norm;
mod pointwise;
mod pool;
mod upsample;
pub(crate) mod util;

pub use conv::{Conv2dParams, conv2d, conv2d_bias};
pub use conv_transpose::{ConvTranspose2dParams, conv_transpose2d};
pub use grad_mode::{NoGradGuard, grad_enabled, no_grad};
pub use gru::gru_pointwise;
pub use kernels::num_threads;
pub use lstm::lstm_pointwise;
pub use lstm_seq::lstm_sequence;
pub use norm::{batch_moments, batch_norm, group_norm, layer_norm, log_softmax, softmax};
pub use pointwise::leaky_relu;
pub use pool::max_pool2d;
pub use upsample::upsample_nearest;
