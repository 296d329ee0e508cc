//! `F_vo`, paper 000's visual odometry (§III-B-2, §III-D): the relative pose of the robot
//! between two consecutive RGB-D frames, regressed by a network trained with the L2 loss on
//! the true relative pose. The network is `F_sim`'s ResNet body
//! ([`PlaceEncoder`](crate::generative::neural::place::PlaceEncoder)) on the two frames
//! stacked channel-wise (8 channels), with a 3-value head `(Δx, Δy, Δθ)` in the first
//! frame's body axes, each divided by a scale (a forward step, a turn) so the three errors
//! weigh alike.
//!
//! ```
//! use actinf::generative::neural::odometry::{VisualOdometry, VoConfig};
//! use actinf::generative::neural::ssm::SsmImage;
//! let cfg = VoConfig::tiny();
//! let vo = VisualOdometry::new(cfg.clone(), 0)?;
//! let e = &cfg.encoder;
//! let pair = SsmImage::new(e.channels, e.height, e.width, vec![0.5; e.pixels()])?;
//! let d = vo.predict(&[pair])?;
//! assert_eq!(d.len(), 1);
//! # Ok::<(), actinf::Error>(())
//! ```

mod bundle;
mod net;
pub mod shipped;
mod train;

pub use net::{VisualOdometry, VoConfig};
pub use train::{VoSample, VoTrainConfig, train_visual_odometry};
