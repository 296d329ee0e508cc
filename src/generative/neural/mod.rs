//! Neural building blocks on candle (CPU): fast differentiable ops, layers, training
//! utilities.
//!
//! candle 0.11's CPU backend is slow or wrong in the places the papers' models need:
//! convolution backward (a direct loop; errors for stride 2 on mixed-parity sizes), layer
//! norm and fused softmax (no gradient), max-pool backward (scaled by `1/k²`), CPU `randn`
//! (not reproducible). [`ops`] replaces those pieces with custom ops checked against finite
//! differences.
//!
//! ```
//! use actinf::generative::neural::ops::{conv2d, Conv2dParams};
//! use candle_core::{Device, Tensor, Var};
//! let x = Var::ones((2, 3, 15, 20), candle_core::DType::F64, &Device::Cpu)?;
//! let w = Var::ones((4, 3, 3, 3), candle_core::DType::F64, &Device::Cpu)?;
//! let p = Conv2dParams { stride: (2, 2), padding: (1, 1), groups: 1 };
//! let y = conv2d(x.as_tensor(), w.as_tensor(), p)?;
//! assert_eq!(y.dims(), &[2, 4, 8, 10]);
//! let grads = y.sum_all()?.backward()?;
//! assert_eq!(grads.get(&x).unwrap().dims(), &[2, 3, 15, 20]);
//! # Ok::<(), candle_core::Error>(())
//! ```

pub mod ans;
pub mod bundle;
pub mod goal_net;
pub mod gradcheck;
pub mod layers;
pub mod odometry;
pub mod ops;
pub mod params;
pub mod place;
pub mod segment;
pub mod ssm;
pub mod threads;
pub mod train;
pub mod velocity;

pub use threads::set_num_threads;
