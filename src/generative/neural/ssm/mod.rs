//! The deep state-space model of paper 003 (§4.1, §5.2, Table 1): the lower level of the
//! hierarchical navigation model, learned from pixels.
//!
//! * posterior `q_φ(s_t | s_{t−1}, a_{t−1}, o_t)`: conv encoder (Table 1 filters, strides
//!   2/1, LeakyReLU) → concat(previous state, action) → linear 512 → Gaussian head `2d`;
//! * prior `p_θ(s_t | s_{t−1}, a_{t−1})`: LSTM cell 512 → linear Gaussian head;
//! * likelihood `p_ξ(o_t | s_t) = N(dec(s_t), σ² I)`: linear to the encoder's feature map,
//!   nearest-neighbour upsampling and shape-preserving convolutions back to the image.
//!
//! The model implements [`GenerativeModel`](crate::generative::GenerativeModel) and
//! [`SampleModel`](crate::generative::SampleModel) ([`dynamics`]) so the generic
//! Monte-Carlo evaluators run on it. Filtering and training (eq. 13) are inference:
//! [`crate::inference::ssm`]; eq. (12)'s lower-level planning is
//! [`crate::planning::g_low`].
//!
//! Trained models travel as parameters-only [`bundle`]s with the configuration embedded;
//! [`shipped::warehouse`] loads the pre-trained warehouse model compiled into the crate.
//!
//! ```
//! use actinf::generative::neural::ssm::{DeepSsm, SsmConfig, SsmImage};
//! let m = DeepSsm::new(SsmConfig::tiny(), 0)?;
//! let wrong = SsmImage::new(3, 8, 8, vec![0.5; 3 * 64])?;
//! assert!(m.check_image(&wrong, "goal").is_err());
//! # Ok::<(), actinf::Error>(())
//! ```

pub mod bundle;
mod config;
pub mod dynamics;
mod image;
mod model;
mod rollout;
pub mod shipped;
#[cfg(test)]
mod tests;

pub use config::SsmConfig;
pub use dynamics::{PredictedImage, SsmBelief, SsmState};
pub use image::SsmImage;
pub(crate) use model::terr;
pub use model::{DeepSsm, SequenceLoss};
