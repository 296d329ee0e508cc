//! Paper 001's end-to-end velocity regressor (§3.4, Fig. 9, Table 1): an RGB-D frame and the
//! robot's pose relative to its goal in, the twist `(v, ω)` out, trained with eq. 5's mean
//! squared error on expert drives.
//!
//! The image branch is EfficientNet-B2's layout: a CBS stem (3×3 convolution, stride 2,
//! normalisation, SiLU), seven MBConv stages (MBConv1, then MBConv6 with kernels 3/5 and
//! squeeze-excitation) and a CBSA head (1×1 convolution, normalisation, SiLU, global
//! average pooling). The pose branch is the paper's RESB: a linear layer and residual
//! fully connected blocks. A fully connected layer fuses both and predicts `(v/s_v, ω/s_ω)`.
//!
//! Differences from the paper, by design: group normalisation stands where the paper has
//! batch normalisation (batches of 32 on CPU); [`VelocityConfig::cpu`] is B2 scaled to
//! width 0.5 and depth 0.5 on 64×80 frames so that it trains on two cores (the paper's
//! Table 1 is [`VelocityConfig::paper_b2`]); and the pose branch takes the goal in the
//! robot's body frame `(x, y)` with its bearing, where the paper feeds the robot's pose in
//! the room's frame (which only names a goal implicitly, through the routes driven in
//! training) — with the goal as input one network serves any point goal.
//!
//! ```
//! use actinf::generative::neural::velocity::{VelocityConfig, VelocityRegressor};
//! use actinf::generative::neural::ssm::SsmImage;
//! let cfg = VelocityConfig::tiny();
//! let net = VelocityRegressor::new(cfg.clone(), 0)?;
//! let view = SsmImage::new(4, cfg.height, cfg.width, vec![0.5; cfg.pixels()])?;
//! let twist = net.predict(&[view], &[[2.0, -1.0]])?;
//! assert_eq!(twist.len(), 1);
//! # Ok::<(), actinf::Error>(())
//! ```

mod bundle;
mod net;
pub mod shipped;
mod train;

pub use net::{MbStage, VelocityConfig, VelocityRegressor, goal_features};
pub use train::{
    CurvePoint, VelocityErrors, VelocitySample, VelocityTrainConfig, VelocityTrainReport,
    train_velocity, velocity_errors,
};
