//! The `F_sim` network: ResNet-18's layout (He et al. 2016, Table 1) at CPU width.
//!
//! `7×7/2` stem convolution → group norm → ReLU → `2×2/2` max pool → four stages of
//! [`BasicBlock`]s (`blocks[i]` each, widths `widths[i]`, stride 2 at the first block of
//! stages 2–4) → global average pool → per-channel standardisation → linear layer (no
//! bias) to the embedding `h ∈ ℝ^D`. The standardisation is batch normalisation's (batch
//! statistics in training, population statistics from [`PlaceEncoder::calibrate`] at
//! inference) at this one place, where ResNet-18's batch norms would have centred the
//! features across images: without it (group norm only, a bias in the head) every view
//! started at cosine ≈ 0.96 to every other, and the cosine loss drove our first training
//! run into the constant embedding (held-out mean similarity 1.000 for same and different
//! places alike); a per-sample layer norm there did not help. ResNet-18 is
//! `widths = [64, 128, 256, 512]`, `blocks = [2, 2, 2, 2]`; the default here keeps the blocks
//! and divides the widths by four (0.7 M parameters, 2.8 MB) so that training fits 2 CPU
//! cores. Batch normalisation is replaced by group normalisation (see
//! [`layers::residual`](crate::generative::neural::layers::BasicBlock)); the stem's pool
//! is `2×2` without padding instead of `3×3/2` padded (our max-pool op has no padding).

use super::super::layers::{BasicBlock, BasicBlockConfig, BlockNorm, GroupNorm, norm_groups_for};
use super::super::ops::{self, Conv2dParams};
use super::super::params::ParamStore;
use super::super::ssm::SsmImage;
use crate::{Error, Result};
use candle_core::{DType, Module, ModuleT, Tensor};
use candle_nn::{Init, Linear, VarBuilder};
use serde::{Deserialize, Serialize};

/// Shape and width of a [`PlaceEncoder`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlaceEncoderConfig {
    /// Input channels: 3 (RGB) or 4 (RGB + depth / `max_depth`); 6 or 8 for two such views
    /// stacked (the body of `F_vo`).
    pub channels: usize,
    /// Input height (pixels).
    pub height: usize,
    /// Input width (pixels).
    pub width: usize,
    /// Channels of the four stages (ResNet-18: 64, 128, 256, 512; the stem has `widths[0]`).
    pub widths: [usize; 4],
    /// Basic blocks per stage (ResNet-18: 2, 2, 2, 2).
    pub blocks: [usize; 4],
    /// Embedding size `D`.
    pub embedding_dim: usize,
    /// Groups of the group normalisations (clamped to divide each width).
    pub norm_groups: usize,
    /// Depth (m) mapped to 1 in the depth channel; farther is clamped.
    pub max_depth: f64,
}

impl PlaceEncoderConfig {
    /// The default `F_sim`: RGB-D 64×80 (the worlds' default camera), ResNet-18 blocks at
    /// widths 16–128, `D = 128`, 8 norm groups, depth scaled by 10 m.
    pub fn cpu() -> Self {
        Self {
            channels: 4,
            height: 64,
            width: 80,
            widths: [16, 32, 64, 128],
            blocks: [2, 2, 2, 2],
            embedding_dim: 128,
            norm_groups: 8,
            max_depth: 10.0,
        }
    }

    /// A small network for tests: RGB-D 16×20, one block per stage, widths 4–8, `D = 16`.
    pub fn tiny() -> Self {
        Self {
            channels: 4,
            height: 16,
            width: 20,
            widths: [4, 8, 8, 8],
            blocks: [1, 1, 1, 1],
            embedding_dim: 16,
            norm_groups: 2,
            max_depth: 10.0,
        }
    }

    /// Values per input image, `C·H·W`.
    pub fn pixels(&self) -> usize {
        self.channels * self.height * self.width
    }

    /// Errors on a configuration no network can be built for.
    ///
    /// # Errors
    /// [`Error::Config`] naming the field.
    pub fn check(&self) -> Result<()> {
        let bad = |m: String| Err(Error::Config(format!("place encoder: {m}")));
        if ![3, 4, 6, 8].contains(&self.channels) {
            return bad(format!(
                "channels must be 3, 4, 6 or 8, got {}",
                self.channels
            ));
        }
        if self.height < 16 || self.width < 16 || self.height > 1024 || self.width > 1024 {
            return bad(format!(
                "input {}x{} outside 16..=1024 pixels per side",
                self.height, self.width
            ));
        }
        if self.widths.contains(&0) || self.blocks.contains(&0) || self.embedding_dim == 0 {
            return bad(format!(
                "zero width, block count or embedding size in {self:?}"
            ));
        }
        if self.norm_groups == 0 {
            return bad("norm_groups must be at least 1".into());
        }
        if !(self.max_depth.is_finite() && self.max_depth > 0.0) {
            return bad(format!("max_depth must be > 0, got {}", self.max_depth));
        }
        Ok(())
    }
}

/// `F_sim` (module docs): views → embeddings.
#[derive(Clone, Debug)]
pub struct PlaceEncoder {
    cfg: PlaceEncoderConfig,
    store: ParamStore,
    stem: Tensor,
    stem_norm: GroupNorm,
    stages: Vec<BasicBlock>,
    pool_mean: Tensor,
    pool_var: Tensor,
    head: Linear,
}

pub(super) fn terr(what: &'static str) -> impl Fn(candle_core::Error) -> Error {
    move |e| Error::Numerical(format!("place encoder {what}: {e}"))
}

impl PlaceEncoder {
    /// A network with parameters drawn from `seed` (He-uniform convolutions as PyTorch).
    ///
    /// # Errors
    /// An invalid configuration ([`PlaceEncoderConfig::check`]).
    pub fn new(cfg: PlaceEncoderConfig, seed: u64) -> Result<Self> {
        cfg.check()?;
        let store = ParamStore::new(seed);
        let vb = store.var_builder(DType::F32);
        Self::build(cfg, store.clone(), vb).map_err(terr("construction"))
    }

    fn build(
        cfg: PlaceEncoderConfig,
        store: ParamStore,
        vb: VarBuilder,
    ) -> candle_core::Result<Self> {
        let w0 = cfg.widths[0];
        let fan_in = (cfg.channels * 49) as f64;
        let b = 1.0 / fan_in.sqrt();
        let stem = vb.get_with_hints(
            (w0, cfg.channels, 7, 7),
            "stem.weight",
            Init::Uniform { lo: -b, up: b },
        )?;
        let stem_norm = GroupNorm::new(
            w0,
            norm_groups_for(w0, cfg.norm_groups),
            1e-5,
            vb.pp("stem_norm"),
        )?;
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
        let pool_mean = vb.get_with_hints(c_in, "pool_norm.mean", Init::Const(0.0))?;
        let pool_var = vb.get_with_hints(c_in, "pool_norm.var", Init::Const(1.0))?;
        let head = candle_nn::linear_no_bias(c_in, cfg.embedding_dim, vb.pp("head"))?;
        Ok(Self {
            cfg,
            store,
            stem,
            stem_norm,
            stages,
            pool_mean,
            pool_var,
            head,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &PlaceEncoderConfig {
        &self.cfg
    }

    /// The parameters (for training and saving).
    pub fn store(&self) -> &ParamStore {
        &self.store
    }

    /// The pooled features of a batch `x` `(N, C, H, W)`: `(N, widths[3])`.
    fn pooled(&self, x: &Tensor) -> candle_core::Result<Tensor> {
        let p = Conv2dParams {
            stride: (2, 2),
            padding: (3, 3),
            groups: 1,
        };
        let h = self
            .stem_norm
            .forward(&ops::conv2d(x, &self.stem, p)?)?
            .relu()?;
        let mut h = ops::max_pool2d(&h, (2, 2), (2, 2))?;
        for b in &self.stages {
            h = b.forward_t(&h, false)?; // group norm: the mode has no effect
        }
        h.mean(3)?.mean(2)
    }

    /// `h = F_sim(x)` for a batch `x` of shape `(N, C, H, W)` (f32): `(N, D)`, with the
    /// pooled features standardised by the stored population statistics (inference).
    ///
    /// # Errors
    /// Candle errors (e.g. a wrong input shape).
    pub fn forward(&self, x: &Tensor) -> candle_core::Result<Tensor> {
        let z = self
            .pooled(x)?
            .broadcast_sub(&self.pool_mean)?
            .broadcast_div(&(&self.pool_var + 1e-5)?.sqrt()?)?;
        self.head.forward(&z)
    }

    /// [`Self::forward`] in training: the pooled features are standardised by the batch's
    /// own per-channel mean and (biased) variance, as batch normalisation trains.
    ///
    /// # Errors
    /// Candle errors; a batch of one has no variance to standardise by.
    pub fn forward_train(&self, x: &Tensor) -> candle_core::Result<Tensor> {
        let f = self.pooled(x)?;
        if f.dim(0)? < 2 {
            candle_core::bail!("place encoder training needs batches of at least two views");
        }
        let mu = f.mean_keepdim(0)?;
        let c = f.broadcast_sub(&mu)?;
        let var = c.sqr()?.mean_keepdim(0)?;
        self.head.forward(&c.broadcast_div(&(var + 1e-5)?.sqrt()?)?)
    }

    /// Sets the population statistics of the pooled features (the inference half of batch
    /// normalisation) from `views`: per-channel mean and unbiased variance.
    ///
    /// # Errors
    /// Fewer than two views, or a view of the wrong shape.
    pub fn calibrate(&self, views: &[&SsmImage]) -> Result<()> {
        if views.len() < 2 {
            return Err(Error::Config("calibration needs at least two views".into()));
        }
        let _g = ops::no_grad();
        let mut feats = Vec::new();
        for chunk in views.chunks(64) {
            feats.push(
                self.pooled(&self.batch(chunk)?)
                    .map_err(terr("calibration"))?,
            );
        }
        let set = || -> candle_core::Result<()> {
            let f = Tensor::cat(&feats, 0)?;
            let n = f.dim(0)? as f64;
            let mu = f.mean(0)?;
            let var = (f.broadcast_sub(&mu)?.sqr()?.sum(0)? / (n - 1.0))?;
            for (name, v) in self.store.named_vars() {
                if name.ends_with("pool_norm.mean") {
                    v.set(&mu)?;
                } else if name.ends_with("pool_norm.var") {
                    v.set(&var)?;
                }
            }
            Ok(())
        };
        set().map_err(terr("calibration"))
    }

    /// Stacks `views` into an `(N, C, H, W)` tensor after checking their shape.
    ///
    /// # Errors
    /// [`Error::Shape`] naming the first view whose shape differs from the configuration.
    pub fn batch(&self, views: &[&SsmImage]) -> Result<Tensor> {
        let c = &self.cfg;
        SsmImage::stack(views, (c.channels, c.height, c.width), "place encoder")
    }

    /// The embeddings `h` of `views` (no gradient, batches of 64).
    ///
    /// # Errors
    /// [`Error::Shape`] for a view of another shape; [`Error::Numerical`] for a non-finite
    /// embedding (the network's weights are corrupt).
    pub fn embed(&self, views: &[SsmImage]) -> Result<Vec<Vec<f64>>> {
        let _g = ops::no_grad();
        let mut out = Vec::with_capacity(views.len());
        for chunk in views.chunks(64) {
            let refs: Vec<&SsmImage> = chunk.iter().collect();
            let h = self
                .forward(&self.batch(&refs)?)
                .and_then(|t| t.to_dtype(DType::F64)?.to_vec2::<f64>())
                .map_err(terr("forward"))?;
            out.extend(h);
        }
        if let Some(i) = out.iter().position(|h| h.iter().any(|v| !v.is_finite())) {
            return Err(Error::Numerical(format!(
                "place embedding of view {i} is not finite"
            )));
        }
        Ok(out)
    }
}
