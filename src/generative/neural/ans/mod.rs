//! Paper 002's neural mapper: Active Neural SLAM's mapper (Chaplot et al. 2020, §3.1) with
//! NAVS's switchable CBAM (paper 002 §4.1, §4.3, Table 1 and Fig. 7: "2 CBAM modules,
//! 1 ResNet18 convolutional layer, 2 fully connected layers with a dropout of 0.5, and
//! 3 deconvolutional layers").
//!
//! An RGB frame `3×H×W` → ResNet-18's trunk at CPU width (a `7×7/2` stem convolution,
//! group norm, ReLU, `2×2` max pool, four stages of [`BasicBlock`](super::layers::BasicBlock)s
//! with group normalisation) with a CBAM place after the stem convolution and one after the
//! last stage — each applying channel attention, spatial attention, both or neither
//! ([`Attention`]: ANS, NAVSca, NAVSsa, NAVS) — → flatten → two fully connected layers
//! (ReLU, dropout 0.5 in training, seeded) → reshape to a `C×s×s` code → three `4×4`
//! stride-2 transposed convolutions (ReLU between) → 2 channels of logits, `σ` of which are
//! the egocentric obstacle map and explored map on an [`EgoGrid`] (the CPU mapper: 32×32
//! cells of 0.1 m, 3.2 m ahead × 3.2 m across, ANS's vision range). Training is the per-cell
//! binary cross-entropy of both channels ([`map_bce`]; [`map_bce_weighted`] with a weight on
//! the sparse obstacle cells) against the geometric projection of
//! the frame's depth (`agent::ans_data`), scored by per-channel IoU and F1 and cell accuracy
//! ([`MapScores`]).
//!
//! ```
//! use actinf::generative::neural::ans::{AnsMapper, AnsMapperConfig, Attention};
//! use actinf::generative::neural::ssm::SsmImage;
//! let cfg = AnsMapperConfig::tiny(Attention::Both);
//! let net = AnsMapper::new(cfg.clone(), 0)?;
//! let view = SsmImage::new(3, cfg.height, cfg.width, vec![0.5; cfg.values()])?;
//! let maps = net.predict(&[view])?;
//! assert_eq!(maps[0].len(), 2 * cfg.grid.cells * cfg.grid.cells);
//! assert!(maps[0].iter().all(|&p| (0.0..=1.0).contains(&p)));
//! # Ok::<(), actinf::Error>(())
//! ```

mod bundle;
mod config;
mod loss;
mod metrics;
mod net;
mod train;

pub use bundle::ANS_MAPPER_CONFIG_TENSOR;
pub use config::{AnsMapperConfig, Attention, EgoGrid};
pub use loss::{map_bce, map_bce_weighted};
pub use metrics::{BinaryCounts, MapScores};
pub use net::AnsMapper;
pub use train::{AnsSample, AnsTrainConfig, evaluate_ans_mapper, mapper_loss, train_ans_mapper};
