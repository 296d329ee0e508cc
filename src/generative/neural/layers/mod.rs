//! Building blocks as candle `Module`s, each created as `X::new(&cfg, vb.pp("name"))`.
//!
//! The paper-003 pieces (Table 1): [`ConvEncoderConfig::paper_003`],
//! [`UpsampleDecoderConfig::paper_003`], [`LstmCell`] and [`GaussianHead`].
//!
//! ```
//! use actinf::generative::neural::layers::*;
//! use actinf::generative::neural::params::ParamStore;
//! use candle_core::{DType, Module, Tensor};
//! use rand::SeedableRng;
//! let store = ParamStore::new(0);
//! let vb = store.var_builder(DType::F32);
//! let enc_cfg = ConvEncoderConfig::paper_003(3);
//! let enc = ConvEncoder::new(&enc_cfg, vb.pp("enc"))?;
//! let (c, h, w) = enc_cfg.output_shape(64, 80);
//! let head = GaussianHead::new(&GaussianHeadConfig { input: c * h * w, dim: 32, log_var_bound: 10.0 }, vb.pp("q"))?;
//! let dec = UpsampleDecoder::new(&UpsampleDecoderConfig::paper_003(32, (4, 5), 3), vb.pp("dec"))?;
//! let x = Tensor::zeros((2, 3, 64, 80), DType::F32, &candle_core::Device::Cpu)?;
//! let q = head.params(&enc.forward(&x)?.flatten_from(1)?)?;
//! let z = q.rsample(&mut rand_chacha::ChaCha8Rng::seed_from_u64(1))?;
//! assert_eq!(dec.forward(&z)?.dims(), &[2, 3, 64, 80]);
//! # Ok::<(), candle_core::Error>(())
//! ```

mod attention;
mod batch_norm;
mod cbam;
mod conv;
mod conv_norm;
mod conv_transpose;
mod decoder;
mod dropout;
mod encoder;
mod gaussian;
mod graph;
mod gru;
mod lstm;
mod mbconv;
mod norm;
mod residual;

pub use attention::{AttentionConfig, MultiHeadAttention};
pub use batch_norm::{BATCH_NORM_EPS, BATCH_NORM_MOMENTUM, BatchNorm2d};
pub use cbam::{Cbam, CbamConfig, ChannelAttention, SpatialAttention};
pub use conv::{Activation, Conv2d, Conv2dConfig, ConvBlock, ConvBlockConfig, sigmoid};
pub use conv_norm::ConvNorm;
pub use conv_transpose::{ConvTranspose2d, ConvTranspose2dConfig};
pub use decoder::{DecoderLayer, UpsampleDecoder, UpsampleDecoderConfig};
pub use dropout::dropout;
pub use encoder::{ConvEncoder, ConvEncoderConfig};
pub use gaussian::{GaussianHead, GaussianHeadConfig, GaussianParams, standard_normal};
pub use graph::{GraphConv, normalized_adjacency};
pub use gru::{GruCell, GruConfig};
pub use lstm::{LstmCell, LstmConfig, LstmState};
pub use mbconv::{MbConv, MbConvConfig};
pub use norm::{GroupNorm, LayerNorm};
pub use residual::{BasicBlock, BasicBlockConfig, BlockNorm, norm_groups_for};
