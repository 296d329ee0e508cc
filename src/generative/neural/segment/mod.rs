//! Semantic segmentation, paper 001 §3.1 and §4.1.1: every pixel of an RGB-D frame
//! classified, so that the labels can be fused into the metric map
//! ([`map::SemanticOctree`](crate::generative::map::SemanticOctree)). The paper's network
//! (an MBConv encoder–decoder trained on SUN RGB-D, 81.4 % pixel accuracy, mIoU 0.479)
//! is replaced by a CPU-sized U-Net (Ronneberger et al. 2015): per level two
//! `3×3 conv → group norm → ReLU` units, stride-2 convolutions down, nearest-neighbour
//! upsampling ([`ops::upsample_nearest`](crate::generative::neural::ops::upsample_nearest))
//! up, skip connections by channel concatenation, a `1×1` convolution to the `K` class
//! scores. It is trained with the per-pixel cross-entropy (class weights
//! [`ClassWeighting`]: inverse square-root frequency by default) and scored by a
//! [`ConfusionMatrix`] (pixel accuracy, per-class IoU, mIoU over the classes in the
//! truth).
//!
//! ```
//! use actinf::generative::neural::segment::{SegNet, SegNetConfig};
//! use actinf::generative::neural::ssm::SsmImage;
//! let cfg = SegNetConfig::tiny();
//! let net = SegNet::new(cfg.clone(), 0)?;
//! let view = SsmImage::new(cfg.channels, cfg.height, cfg.width, vec![0.5; cfg.values()])?;
//! let labels = net.predict(&[view])?;
//! assert_eq!(labels[0].len(), cfg.height * cfg.width);
//! assert!(labels[0].iter().all(|&l| (l as usize) < cfg.classes));
//! # Ok::<(), actinf::Error>(())
//! ```

mod bundle;
mod loss;
mod metrics;
mod net;
pub mod shipped;
mod train;

pub use bundle::SEG_CONFIG_TENSOR;
pub use loss::{ClassWeighting, class_weights, cross_entropy};
pub use metrics::ConfusionMatrix;
pub use net::{SegNet, SegNetConfig};
pub use train::{SegSample, SegTrainConfig, evaluate_segmentation, train_segmentation};
