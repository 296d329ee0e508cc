//! The neural mapper (module docs of [`ans`](super)).

use super::config::{AnsMapperConfig, Attention};
use crate::generative::neural::layers::{
    BasicBlock, BasicBlockConfig, BlockNorm, ChannelAttention, Conv2d, Conv2dConfig,
    ConvTranspose2d, ConvTranspose2dConfig, GroupNorm, SpatialAttention, dropout, norm_groups_for,
    sigmoid,
};
use crate::generative::neural::ops;
use crate::generative::neural::params::ParamStore;
use crate::generative::neural::ssm::SsmImage;
use crate::{Error, Result};
use candle_core::{DType, Module, ModuleT, Tensor};
use candle_nn::{Linear, VarBuilder};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// One CBAM place of the trunk with the parts [`Attention`] switches on (paper 002 §4.3;
/// CBAM's order: channel, then spatial). With [`Attention::None`] it holds nothing and is
/// the identity.
#[derive(Clone, Debug)]
struct AttentionBlock {
    channel: Option<ChannelAttention>,
    spatial: Option<SpatialAttention>,
}

impl AttentionBlock {
    fn new(cfg: &AnsMapperConfig, channels: usize, vb: VarBuilder) -> candle_core::Result<Self> {
        let a = cfg.attention;
        Ok(Self {
            channel: a
                .channel()
                .then(|| ChannelAttention::new(channels, cfg.cbam_reduction, vb.pp("channel")))
                .transpose()?,
            spatial: a
                .spatial()
                .then(|| SpatialAttention::new(cfg.spatial_kernel, vb.pp("spatial")))
                .transpose()?,
        })
    }
}

impl Module for AttentionBlock {
    fn forward(&self, x: &Tensor) -> candle_core::Result<Tensor> {
        let h = match &self.channel {
            Some(c) => c.forward(x)?,
            None => x.clone(),
        };
        match &self.spatial {
            Some(s) => s.forward(&h),
            None => Ok(h),
        }
    }
}

/// Active Neural SLAM's mapper with paper 002's switchable CBAM (module docs).
#[derive(Clone, Debug)]
pub struct AnsMapper {
    cfg: AnsMapperConfig,
    store: ParamStore,
    stem: Conv2d,
    stem_norm: GroupNorm,
    att_first: AttentionBlock,
    stages: Vec<BasicBlock>,
    att_last: AttentionBlock,
    fc1: Linear,
    fc2: Linear,
    deconv: [ConvTranspose2d; 3],
}

pub(super) fn terr(what: &'static str) -> impl Fn(candle_core::Error) -> Error {
    move |e| Error::Numerical(format!("neural mapper {what}: {e}"))
}

/// The stem convolution: `7×7`, stride 2, padding 3, no bias (ResNet-18's `conv1`).
fn stem_conv(c_out: usize) -> Conv2dConfig {
    Conv2dConfig {
        bias: false,
        padding: 3,
        ..Conv2dConfig::new(3, c_out, 7, 2)
    }
}

impl AnsMapperConfig {
    /// The trunk's output `(C, h, w)`: stem (stride 2), `2×2` max pool, stages 2–4 at
    /// stride 2 (3×3, padding 1).
    pub fn trunk_shape(&self) -> (usize, usize, usize) {
        let (mut h, mut w) = stem_conv(self.widths[0]).output_hw(self.height, self.width);
        (h, w) = (h / 2, w / 2);
        let down = Conv2dConfig::new(1, 1, 3, 2);
        for _ in 1..4 {
            (h, w) = down.output_hw(h, w);
        }
        (self.widths[3], h, w)
    }
}

impl AnsMapper {
    /// A mapper with parameters drawn from `seed` (He-uniform convolutions as PyTorch).
    ///
    /// # Errors
    /// An invalid configuration ([`AnsMapperConfig::check`]).
    pub fn new(cfg: AnsMapperConfig, seed: u64) -> Result<Self> {
        cfg.check()?;
        let store = ParamStore::new(seed);
        let vb = store.var_builder(DType::F32);
        Self::build(cfg, store, vb).map_err(terr("construction"))
    }

    fn build(cfg: AnsMapperConfig, store: ParamStore, vb: VarBuilder) -> candle_core::Result<Self> {
        let w0 = cfg.widths[0];
        let stem = Conv2d::new(&stem_conv(w0), vb.pp("stem"))?;
        let g0 = norm_groups_for(w0, cfg.norm_groups);
        let stem_norm = GroupNorm::new(w0, g0, 1e-5, vb.pp("stem_norm"))?;
        let att_first = AttentionBlock::new(&cfg, w0, vb.pp("cbam_first"))?;
        let mut stages = Vec::new();
        let mut c_in = w0;
        for (s, (&w, &n)) in cfg.widths.iter().zip(&cfg.blocks).enumerate() {
            for k in 0..n {
                let block = BasicBlockConfig {
                    in_channels: c_in,
                    out_channels: w,
                    stride: if k == 0 && s > 0 { 2 } else { 1 },
                    norm: BlockNorm::Group(cfg.norm_groups),
                };
                stages.push(BasicBlock::new(&block, vb.pp(format!("stage{s}.{k}")))?);
                c_in = w;
            }
        }
        let att_last = AttentionBlock::new(&cfg, c_in, vb.pp("cbam_last"))?;
        let (c, h, w) = cfg.trunk_shape();
        let side = cfg.code_side();
        let [d0, d1, d2] = cfg.deconv;
        let fc1 = candle_nn::linear(c * h * w, cfg.fc, vb.pp("fc1"))?;
        let fc2 = candle_nn::linear(cfg.fc, d0 * side * side, vb.pp("fc2"))?;
        let up = |ci, co, name: &str| {
            ConvTranspose2d::new(&ConvTranspose2dConfig::new(ci, co, 4, 2), vb.pp(name))
        };
        let deconv = [
            up(d0, d1, "deconv1")?,
            up(d1, d2, "deconv2")?,
            up(d2, 2, "deconv3")?,
        ];
        Ok(Self {
            cfg,
            store,
            stem,
            stem_norm,
            att_first,
            stages,
            att_last,
            fc1,
            fc2,
            deconv,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &AnsMapperConfig {
        &self.cfg
    }

    /// The parameters (for training and saving).
    pub fn store(&self) -> &ParamStore {
        &self.store
    }

    /// The trunk features `(N, widths[3], h, w)`: stem → group norm → ReLU → first CBAM
    /// place → max pool → ResNet stages → last CBAM place.
    fn trunk(&self, x: &Tensor) -> candle_core::Result<Tensor> {
        let h = self.stem_norm.forward(&self.stem.forward(x)?)?.relu()?;
        let h = self.att_first.forward(&h)?;
        let mut h = ops::max_pool2d(&h, (2, 2), (2, 2))?;
        for b in &self.stages {
            h = b.forward_t(&h, false)?; // group norm: the mode has no effect
        }
        self.att_last.forward(&h)
    }

    /// Map logits `(N, 2, cells, cells)` (channel 0 obstacle, 1 explored) for a batch `x`
    /// `(N, 3, H, W)` (f32); `drop` draws the dropout masks of the two fully connected
    /// layers (training) or is `None` (inference: no dropout).
    fn logits(&self, x: &Tensor, mut drop: Option<&mut ChaCha8Rng>) -> candle_core::Result<Tensor> {
        let n = x.dim(0)?;
        let p = self.cfg.dropout;
        let mut h = self.trunk(x)?.flatten_from(1)?;
        for fc in [&self.fc1, &self.fc2] {
            h = fc.forward(&h)?.relu()?;
            if let Some(rng) = drop.as_deref_mut() {
                h = dropout(&h, p, rng)?;
            }
        }
        let side = self.cfg.code_side();
        let mut h = h.reshape((n, self.cfg.deconv[0], side, side))?;
        for (i, d) in self.deconv.iter().enumerate() {
            h = d.forward(&h)?;
            if i < 2 {
                h = h.relu()?;
            }
        }
        Ok(h)
    }

    /// Training-time logits `(N, 2, cells, cells)`, dropout masks drawn from `seed`.
    ///
    /// # Errors
    /// Candle errors (e.g. a wrong input shape).
    pub fn forward_train(&self, x: &Tensor, seed: u64) -> candle_core::Result<Tensor> {
        self.logits(x, Some(&mut ChaCha8Rng::seed_from_u64(seed)))
    }

    /// Inference logits `(N, 2, cells, cells)` (no dropout).
    ///
    /// # Errors
    /// Candle errors (e.g. a wrong input shape).
    pub fn forward(&self, x: &Tensor) -> candle_core::Result<Tensor> {
        self.logits(x, None)
    }

    /// Stacks `views` into an `(N, 3, H, W)` tensor after checking their shape.
    ///
    /// # Errors
    /// [`Error::Shape`] naming the first view whose shape differs from the configuration.
    pub fn batch(&self, views: &[&SsmImage]) -> Result<Tensor> {
        let c = &self.cfg;
        SsmImage::stack(views, (3, c.height, c.width), "neural mapper")
    }

    /// The predicted maps `σ(logits)` of `views` (per view `2·cells²` probabilities,
    /// obstacle plane then explored plane, row-major), without gradients, in chunks of 32.
    ///
    /// # Errors
    /// [`Error::Shape`] for a view of another shape; [`Error::Numerical`] for a non-finite
    /// probability (corrupt weights).
    pub fn predict(&self, views: &[SsmImage]) -> Result<Vec<Vec<f32>>> {
        let _g = ops::no_grad();
        let m = self.cfg.map_values();
        let mut out = Vec::with_capacity(views.len());
        for chunk in views.chunks(32) {
            let refs: Vec<&SsmImage> = chunk.iter().collect();
            let p = self
                .forward(&self.batch(&refs)?)
                .and_then(|t| sigmoid(&t)?.flatten_all()?.to_vec1::<f32>())
                .map_err(terr("forward"))?;
            if let Some(i) = p.iter().position(|v| !v.is_finite()) {
                return Err(Error::Numerical(format!(
                    "neural mapper output {i} is not finite"
                )));
            }
            out.extend(p.chunks_exact(m).map(<[f32]>::to_vec));
        }
        Ok(out)
    }

    /// Whether the network holds CBAM parameters (none for [`Attention::None`]).
    pub fn has_attention_params(&self) -> bool {
        self.store.names().iter().any(|n| n.starts_with("cbam_"))
    }

    /// The attention this mapper was built with.
    pub fn attention(&self) -> Attention {
        self.cfg.attention
    }
}
