//! Building blocks as candle `Module`s, each created as `X::new(&cfg, vb.pp("name"))`.

mod attention;
mod cbam;
mod conv;
mod decoder;
mod encoder;
mod gaussian;
mod graph;
mod lstm;
mod mbconv;
mod norm;

pub use attention::{AttentionConfig, MultiHeadAttention};
pub use cbam::{Cbam, CbamConfig, ChannelAttention, SpatialAttention};
pub use conv::{Activation, Conv2d, Conv2dConfig, ConvBlock, ConvBlockConfig, sigmoid};
pub use decoder::{DecoderLayer, UpsampleDecoder, UpsampleDecoderConfig};
pub use encoder::{ConvEncoder, ConvEncoderConfig};
pub use gaussian::{GaussianHead, GaussianHeadConfig, GaussianParams, standard_normal};
pub use graph::{GraphConv, normalized_adjacency};
pub use lstm::{LstmCell, LstmConfig, LstmState};
pub use mbconv::{MbConv, MbConvConfig};
pub use norm::LayerNorm;
