//! The velocity regressor (module docs of [`velocity`](super)).

use crate::generative::neural::layers::{Activation, Conv2dConfig, ConvNorm, MbConv, MbConvConfig};
use crate::generative::neural::params::ParamStore;
use crate::generative::neural::ssm::SsmImage;
use crate::{Error, Result};
use candle_core::{DType, Device, Module, Tensor};
use candle_nn::{Linear, VarBuilder};
use serde::{Deserialize, Serialize};

/// One MBConv stage of Table 1: `repeats` blocks of expansion `expand` and kernel `kernel`
/// to `channels` channels, the first with stride `stride`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct MbStage {
    /// Expansion ratio (MBConv1 or MBConv6).
    pub expand: usize,
    /// Depthwise kernel size.
    pub kernel: usize,
    /// Output channels.
    pub channels: usize,
    /// Blocks in the stage.
    pub repeats: usize,
    /// Stride of the first block.
    pub stride: usize,
}

/// Sizes of the velocity regressor and the scales of its inputs and outputs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct VelocityConfig {
    /// Input channels: 4 (RGB-D).
    pub channels: usize,
    /// Input height (pixels).
    pub height: usize,
    /// Input width (pixels).
    pub width: usize,
    /// Depth (m) that maps to 1 in the depth channel.
    pub max_depth: f64,
    /// Channels of the CBS stem (3×3 convolution, stride 2).
    pub stem: usize,
    /// The MBConv stages (Table 1, layers 1–7).
    pub stages: Vec<MbStage>,
    /// Channels of the CBSA head (1×1 convolution, then global average pooling).
    pub head: usize,
    /// Width of the RESB pose branch.
    pub pose_width: usize,
    /// Residual blocks of the RESB pose branch.
    pub pose_blocks: usize,
    /// Width of the fully connected layer that fuses both branches.
    pub fusion: usize,
    /// Groups of every group normalisation (batch normalisation's place; clamped to divide).
    pub norm_groups: usize,
    /// Squeeze-excitation ratio of the MBConv blocks (0.25 in EfficientNet).
    pub se_ratio: f64,
    /// Distance (m) that maps to 1 in the goal input.
    pub goal_scale: f64,
    /// Scales of `(v, ω)` (m/s, rad/s): the network predicts each divided by its scale.
    pub twist_scale: [f64; 2],
}

impl VelocityConfig {
    /// Table 1 of paper 001 (EfficientNet-B2): CBS 32 (stride 2); MBConv1 k3 16 ×2;
    /// MBConv6 k3 24 ×3 s2; MBConv6 k5 48 ×3 s2; MBConv6 k3 88 ×4 s2; MBConv6 k5 120 ×4;
    /// MBConv6 k3 208 ×5 s2; MBConv6 k3 352 ×2; CBSA 1408 — on RGB-D 64×80 frames, with a
    /// 64-wide RESB branch of two blocks and a 128-wide fusion layer.
    pub fn paper_b2() -> Self {
        let s = |expand, kernel, channels, repeats, stride| MbStage {
            expand,
            kernel,
            channels,
            repeats,
            stride,
        };
        Self {
            channels: 4,
            height: 64,
            width: 80,
            max_depth: 5.0,
            stem: 32,
            stages: vec![
                s(1, 3, 16, 2, 1),
                s(6, 3, 24, 3, 2),
                s(6, 5, 48, 3, 2),
                s(6, 3, 88, 4, 2),
                s(6, 5, 120, 4, 1),
                s(6, 3, 208, 5, 2),
                s(6, 3, 352, 2, 1),
            ],
            head: 1408,
            pose_width: 64,
            pose_blocks: 2,
            fusion: 128,
            norm_groups: 8,
            se_ratio: 0.25,
            goal_scale: 4.0,
            twist_scale: [0.25, 1.0],
        }
    }

    /// EfficientNet's compound scaling applied to [`Self::paper_b2`]: every channel count
    /// times `width` (rounded to a multiple of 4, at least 4), every stage's repeats times
    /// `depth` (rounded up, at least 1).
    pub fn scaled(&self, width: f64, depth: f64) -> Self {
        let c = |n: usize| (((n as f64 * width) / 4.0).round() as usize * 4).max(4);
        Self {
            stem: c(self.stem),
            stages: self
                .stages
                .iter()
                .map(|st| MbStage {
                    channels: c(st.channels),
                    repeats: ((st.repeats as f64 * depth).ceil() as usize).max(1),
                    ..*st
                })
                .collect(),
            head: c(self.head),
            ..self.clone()
        }
    }

    /// What trains on two CPU cores: B2 at width 0.5 and depth 0.5 (13 MBConv blocks,
    /// stem 16, head 704) on 64×80 RGB-D frames.
    pub fn cpu() -> Self {
        Self::paper_b2().scaled(0.5, 0.5)
    }

    /// A small network for tests on 16×20 frames (width 0.25, depth 0.25).
    pub fn tiny() -> Self {
        Self {
            height: 16,
            width: 20,
            pose_width: 16,
            pose_blocks: 1,
            fusion: 32,
            norm_groups: 4,
            ..Self::paper_b2().scaled(0.25, 0.25)
        }
    }

    /// Checks sizes and scales.
    ///
    /// # Errors
    /// [`Error::Config`] naming the problem.
    pub fn check(&self) -> Result<()> {
        let bad = |m: String| Err(Error::Config(format!("velocity regressor: {m}")));
        if self.channels != 4 {
            return bad(format!("takes RGB-D (4 channels), got {}", self.channels));
        }
        if self.height < 8 || self.width < 8 {
            return bad(format!("input {}x{} is too small", self.height, self.width));
        }
        if self.stages.is_empty()
            || self
                .stages
                .iter()
                .any(|s| s.expand == 0 || s.kernel % 2 == 0 || s.channels == 0 || s.repeats == 0)
            || self.stages.iter().any(|s| s.stride == 0 || s.stride > 2)
        {
            return bad(format!("invalid MBConv stages {:?}", self.stages));
        }
        if [
            self.stem,
            self.head,
            self.pose_width,
            self.fusion,
            self.norm_groups,
        ]
        .contains(&0)
        {
            return bad("zero width".into());
        }
        let positive = |v: f64| v.is_finite() && v > 0.0;
        if !(positive(self.max_depth)
            && positive(self.goal_scale)
            && self.twist_scale.iter().all(|s| positive(*s))
            && self.se_ratio.is_finite()
            && self.se_ratio >= 0.0)
        {
            return bad("scales must be > 0 and the SE ratio ≥ 0".into());
        }
        Ok(())
    }

    /// Values per input image.
    pub fn pixels(&self) -> usize {
        self.channels * self.height * self.width
    }
}

/// The network's pose input for a goal at `(x, y)` in the robot's body frame (x forward,
/// y left): `(x / s, y / s, ψ / π)` with `ψ = atan2(y, x)` the goal's bearing.
pub fn goal_features(goal_body: [f64; 2], goal_scale: f64) -> [f32; 3] {
    let [x, y] = goal_body;
    [
        (x / goal_scale) as f32,
        (y / goal_scale) as f32,
        (y.atan2(x) / std::f64::consts::PI) as f32,
    ]
}

/// The paper's CBS: convolution, normalisation (group norm for batch norm), SiLU.
fn cbs(cfg: &Conv2dConfig, groups: usize, vb: VarBuilder) -> candle_core::Result<ConvNorm> {
    ConvNorm::new(cfg, groups, Activation::Silu, vb)
}

/// The paper's RESB branch: a linear layer to `width`, then residual blocks
/// `h ↦ h + W₂ SiLU(W₁ h)`, each followed by SiLU.
#[derive(Clone, Debug)]
struct PoseBranch {
    input: Linear,
    blocks: Vec<(Linear, Linear)>,
}

impl PoseBranch {
    fn new(width: usize, blocks: usize, vb: VarBuilder) -> candle_core::Result<Self> {
        Ok(Self {
            input: candle_nn::linear(3, width, vb.pp("in"))?,
            blocks: (0..blocks)
                .map(|k| {
                    Ok((
                        candle_nn::linear(width, width, vb.pp(format!("res{k}.fc1")))?,
                        candle_nn::linear(width, width, vb.pp(format!("res{k}.fc2")))?,
                    ))
                })
                .collect::<candle_core::Result<_>>()?,
        })
    }
}

impl Module for PoseBranch {
    fn forward(&self, x: &Tensor) -> candle_core::Result<Tensor> {
        let mut h = self.input.forward(x)?.silu()?;
        for (a, b) in &self.blocks {
            h = (&h + b.forward(&a.forward(&h)?.silu()?)?)?.silu()?;
        }
        Ok(h)
    }
}

/// Paper 001's end-to-end velocity regressor: RGB-D frame and goal → `(v, ω)`.
#[derive(Clone, Debug)]
pub struct VelocityRegressor {
    cfg: VelocityConfig,
    store: ParamStore,
    stem: ConvNorm,
    blocks: Vec<MbConv>,
    head: ConvNorm,
    pose: PoseBranch,
    fuse: Linear,
    out: Linear,
}

impl VelocityRegressor {
    /// A network with parameters drawn from `seed`.
    ///
    /// # Errors
    /// An invalid configuration.
    pub fn new(cfg: VelocityConfig, seed: u64) -> Result<Self> {
        cfg.check()?;
        let store = ParamStore::new(seed);
        let vb = store.var_builder(DType::F32);
        let terr = |e: candle_core::Error| Error::Config(format!("velocity regressor: {e}"));
        let g = cfg.norm_groups;
        let stem = cbs(
            &Conv2dConfig::new(cfg.channels, cfg.stem, 3, 2),
            g,
            vb.pp("stem"),
        )
        .map_err(terr)?;
        let mut blocks = Vec::new();
        let mut c = cfg.stem;
        for (i, st) in cfg.stages.iter().enumerate() {
            for r in 0..st.repeats {
                let b = MbConvConfig {
                    in_channels: c,
                    out_channels: st.channels,
                    expand: st.expand,
                    kernel: st.kernel,
                    stride: if r == 0 { st.stride } else { 1 },
                    se_ratio: cfg.se_ratio,
                    norm_groups: g,
                };
                blocks.push(MbConv::new(&b, vb.pp(format!("stage{i}.{r}"))).map_err(terr)?);
                c = st.channels;
            }
        }
        let head = cbs(&Conv2dConfig::new(c, cfg.head, 1, 1), g, vb.pp("head")).map_err(terr)?;
        let pose = PoseBranch::new(cfg.pose_width, cfg.pose_blocks, vb.pp("resb")).map_err(terr)?;
        let fuse = candle_nn::linear(cfg.head + cfg.pose_width, cfg.fusion, vb.pp("fuse"))
            .map_err(terr)?;
        let out = candle_nn::linear(cfg.fusion, 2, vb.pp("out")).map_err(terr)?;
        Ok(Self {
            cfg,
            store,
            stem,
            blocks,
            head,
            pose,
            fuse,
            out,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &VelocityConfig {
        &self.cfg
    }

    /// The parameters (for training and saving).
    pub fn store(&self) -> &ParamStore {
        &self.store
    }

    /// Scaled predictions `(N, 2)` = `(v / s_v, ω / s_ω)` for images `(N, 4, H, W)` and pose
    /// inputs `(N, 3)` ([`goal_features`]). Group normalisation makes training and
    /// inference the same function.
    ///
    /// # Errors
    /// Candle errors (e.g. a wrong input shape).
    pub fn forward(&self, images: &Tensor, goals: &Tensor) -> candle_core::Result<Tensor> {
        let mut h = self.stem.forward(images)?;
        for b in &self.blocks {
            h = b.forward(&h)?;
        }
        let f = self.head.forward(&h)?.mean(3)?.mean(2)?;
        let p = self.pose.forward(goals)?;
        let z = self.fuse.forward(&Tensor::cat(&[&f, &p], 1)?)?.silu()?;
        self.out.forward(&z)
    }

    /// Stacks views and goals (body frame, m) into the two input tensors.
    ///
    /// # Errors
    /// [`Error::Shape`] naming the first view of another shape; [`Error::Numerical`] for a
    /// non-finite goal.
    pub fn batch(&self, views: &[&SsmImage], goals: &[[f64; 2]]) -> Result<(Tensor, Tensor)> {
        let c = &self.cfg;
        if views.len() != goals.len() {
            return Err(Error::Shape {
                what: "velocity regressor batch".into(),
                expected: format!("{} goals", views.len()),
                found: format!("{}", goals.len()),
            });
        }
        let mut g = Vec::with_capacity(3 * goals.len());
        for (i, goal) in goals.iter().enumerate() {
            if !goal.iter().all(|x| x.is_finite()) {
                return Err(Error::Numerical(format!(
                    "velocity regressor goal {i} is not finite: {goal:?}"
                )));
            }
            g.extend(goal_features(*goal, c.goal_scale));
        }
        let images = SsmImage::stack(views, (c.channels, c.height, c.width), "velocity regressor")?;
        let goals = Tensor::from_vec(g, (goals.len(), 3), &Device::Cpu)
            .map_err(|e| Error::Numerical(format!("velocity regressor batching: {e}")))?;
        Ok((images, goals))
    }

    /// The twists `(v, ω)` (m/s, rad/s) for views and goals (no gradient, batches of 64).
    ///
    /// # Errors
    /// As [`Self::batch`]; [`Error::Numerical`] for a non-finite prediction.
    pub fn predict(&self, views: &[SsmImage], goals: &[[f64; 2]]) -> Result<Vec<[f64; 2]>> {
        let _g = crate::generative::neural::ops::no_grad();
        let terr = |e: candle_core::Error| Error::Numerical(format!("velocity forward: {e}"));
        let s = self.cfg.twist_scale;
        let mut out = Vec::with_capacity(views.len());
        if views.len() != goals.len() {
            return Err(Error::Shape {
                what: "velocity regressor inputs".into(),
                expected: format!("{} goals", views.len()),
                found: format!("{}", goals.len()),
            });
        }
        for (vc, gc) in views.chunks(64).zip(goals.chunks(64)) {
            let refs: Vec<&SsmImage> = vc.iter().collect();
            let (x, g) = self.batch(&refs, gc)?;
            let y = self
                .forward(&x, &g)
                .and_then(|t| t.to_dtype(DType::F64)?.to_vec2::<f64>())
                .map_err(terr)?;
            for r in y {
                let t = [r[0] * s[0], r[1] * s[1]];
                if !t.iter().all(|v| v.is_finite()) {
                    return Err(Error::Numerical("velocity prediction is not finite".into()));
                }
                out.push(t);
            }
        }
        Ok(out)
    }
}
