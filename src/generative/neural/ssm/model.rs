//! The three networks of the deep state-space model (paper 003, §4.1, Table 1):
//! posterior `q_φ(s_t | s_{t−1}, a_{t−1}, o_t)`, prior `p_θ(s_t | s_{t−1}, a_{t−1})` and
//! likelihood `p_ξ(o_t | s_t)`, and the sequence loss of eq. (13).

use super::SsmConfig;
use super::image::SsmImage;
use crate::generative::neural::layers::{
    Activation, ConvEncoder, GaussianHead, GaussianHeadConfig, GaussianParams, LstmCell,
    LstmConfig, LstmState, UpsampleDecoder,
};
use crate::generative::neural::params::ParamStore;
use crate::generative::neural::train::{AdamW, AdamWConfig, load_checkpoint, save_checkpoint};
use crate::{Error, Result};
use candle_core::{DType, Device, Module, Tensor};
use candle_nn::Linear;
use rand::Rng;
use std::path::{Path, PathBuf};

/// Maps a candle error to a typed [`Error::Numerical`] naming the operation.
pub(crate) fn terr(what: &str) -> impl Fn(candle_core::Error) -> Error + '_ {
    move |e| Error::Numerical(format!("{what}: {e}"))
}

/// The deep state-space model. Parameters live in a [`ParamStore`] (f32, CPU).
#[derive(Debug)]
pub struct DeepSsm {
    cfg: SsmConfig,
    store: ParamStore,
    encoder: ConvEncoder,
    post_fc: Linear,
    post_head: GaussianHead,
    lstm: LstmCell,
    prior_head: GaussianHead,
    decoder: UpsampleDecoder,
}

/// One evaluation of eq. (13) on a minibatch: the differentiable loss (per frame) and its
/// ledger, averaged over frames.
#[derive(Debug)]
pub struct SequenceLoss {
    /// `(1/BT) Σ_{b,t} KL[q ‖ p] − ln p(o_t | s_t)` (scalar tensor, for backprop).
    pub loss: Tensor,
    /// Mean complexity per frame, `KL[q(s_t) ‖ p(s_t | s_{t−1}, a_{t−1})]` (nats).
    pub kl: f64,
    /// Mean negative log likelihood per frame, `−ln p(o_t | s_t)` at the sampled `s_t` (nats).
    pub nll: f64,
    /// Mean squared pixel error of the reconstruction per pixel.
    pub mse: f64,
}

fn config_path(ckpt: &Path) -> PathBuf {
    let mut s = ckpt.as_os_str().to_owned();
    s.push(".config.json");
    PathBuf::from(s)
}

impl DeepSsm {
    /// Builds the networks with parameters initialised from `seed`.
    ///
    /// # Errors
    /// [`Error::Config`] for an invalid configuration ([`SsmConfig::validate`]).
    pub fn new(cfg: SsmConfig, seed: u64) -> Result<Self> {
        cfg.validate()?;
        let store = ParamStore::new(seed);
        let vb = store.var_builder(DType::F32);
        let e = terr("building the SSM");
        let encoder = ConvEncoder::new(&cfg.encoder(), vb.pp("q.enc")).map_err(&e)?;
        let post_fc = candle_nn::linear(
            cfg.encoder_features() + cfg.state_dim + cfg.action_dim,
            cfg.hidden,
            vb.pp("q.fc"),
        )
        .map_err(&e)?;
        let head = |input| GaussianHeadConfig {
            input,
            dim: cfg.state_dim,
            log_var_bound: cfg.log_var_bound,
        };
        let post_head = GaussianHead::new(&head(cfg.hidden), vb.pp("q.head")).map_err(&e)?;
        let lstm = LstmCell::new(
            &LstmConfig {
                input: cfg.state_dim + cfg.action_dim,
                hidden: cfg.lstm,
            },
            vb.pp("p.lstm"),
        )
        .map_err(&e)?;
        let prior_head = GaussianHead::new(&head(cfg.lstm), vb.pp("p.head")).map_err(&e)?;
        let decoder = UpsampleDecoder::new(&cfg.decoder(), vb.pp("lik")).map_err(&e)?;
        Ok(Self {
            cfg,
            store,
            encoder,
            post_fc,
            post_head,
            lstm,
            prior_head,
            decoder,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &SsmConfig {
        &self.cfg
    }

    /// The parameters (for optimisers and checkpoints).
    pub fn store(&self) -> &ParamStore {
        &self.store
    }

    /// Checks an image against the configured size; `what` names it in errors.
    ///
    /// # Errors
    /// [`Error::Shape`] for a wrong channel count or size.
    pub fn check_image(&self, img: &SsmImage, what: &str) -> Result<()> {
        let c = &self.cfg;
        if (img.channels(), img.height(), img.width()) != (c.channels, c.height, c.width) {
            return Err(Error::Shape {
                what: format!("{what} (channels x height x width)"),
                expected: format!("{} x {} x {}", c.channels, c.height, c.width),
                found: format!("{} x {} x {}", img.channels(), img.height(), img.width()),
            });
        }
        Ok(())
    }

    /// Stacks validated images into an `(N, C, H, W)` tensor.
    ///
    /// # Errors
    /// As [`Self::check_image`].
    pub fn images_tensor(&self, imgs: &[&SsmImage]) -> Result<Tensor> {
        let mut data = Vec::with_capacity(imgs.len() * self.cfg.pixels());
        for (i, im) in imgs.iter().enumerate() {
            self.check_image(im, &format!("image {i}"))?;
            data.extend_from_slice(im.data());
        }
        let c = &self.cfg;
        Tensor::from_vec(
            data,
            (imgs.len(), c.channels, c.height, c.width),
            &Device::Cpu,
        )
        .map_err(terr("image tensor"))
    }

    /// Convolutional features of `(N, C, H, W)` images, flattened to `(N, F)`.
    pub fn encode(&self, obs: &Tensor) -> candle_core::Result<Tensor> {
        self.encoder.forward(obs)?.flatten_from(1)
    }

    /// `q_φ(s_t | s_{t−1}, a_{t−1}, o_t)` from encoder features `(N, F)`, previous states
    /// `(N, d)` and actions `(N, 2)`: concat → linear(hidden) → LeakyReLU → Gaussian head.
    pub fn posterior(
        &self,
        features: &Tensor,
        prev: &Tensor,
        action: &Tensor,
    ) -> candle_core::Result<GaussianParams> {
        let x = Tensor::cat(&[features, prev, action], 1)?;
        let h = Activation::LeakyRelu(0.01).forward(&self.post_fc.forward(&x)?)?;
        self.post_head.params(&h)
    }

    /// `p_θ(s_t | s_{t−1}, a_{t−1})`: LSTM cell on concat(state, action) with recurrent
    /// memory `mem`, then the Gaussian head. Returns the Gaussian and the new memory.
    pub fn transition(
        &self,
        prev: &Tensor,
        action: &Tensor,
        mem: &LstmState,
    ) -> candle_core::Result<(GaussianParams, LstmState)> {
        let x = Tensor::cat(&[prev, action], 1)?;
        let m = self.lstm.step(&x, mem)?;
        Ok((self.prior_head.params(&m.h)?, m))
    }

    /// A zero LSTM memory for `n` sequences.
    pub fn zero_memory(&self, n: usize) -> candle_core::Result<LstmState> {
        self.lstm.zero_state(n, DType::F32)
    }

    /// Mean image of `p_ξ(o | s)` for states `(N, d)`: `(N, C, H, W)` in `[0, 1]`.
    pub fn decode(&self, s: &Tensor) -> candle_core::Result<Tensor> {
        self.decoder.forward(s)
    }

    /// `−ln N(o; μ, σ² I)` per image, `(N,)`, for `(N, C, H, W)` tensors.
    pub fn nll(&self, obs: &Tensor, mean: &Tensor) -> candle_core::Result<Tensor> {
        let s = self.cfg.obs_sigma;
        let m = self.cfg.pixels() as f64;
        let sq = (obs - mean)?.sqr()?.flatten_from(1)?.sum(1)?;
        (sq * (0.5 / (s * s)))? + m * (s.ln() + 0.5 * (2.0 * std::f64::consts::PI).ln())
    }

    /// Entropy of the likelihood `H[p_ξ(o | s)] = (m/2) ln(2πe σ²)` (the same for every `s`
    /// since σ is fixed).
    pub fn likelihood_entropy(&self) -> f64 {
        let s = self.cfg.obs_sigma;
        0.5 * self.cfg.pixels() as f64
            * (2.0 * std::f64::consts::PI * std::f64::consts::E * s * s).ln()
    }

    /// Eq. (13) on a minibatch. `obs` is `(B, T, C, H, W)`; `actions` is `(B, T, A)` with
    /// `actions[:, t] = a_{t−1}` (zeros at `t = 0`, where also `s_{−1} = 0` and the LSTM
    /// memory is zero). States are drawn with the reparameterisation trick (noise from `rng`)
    /// and fed to both the next posterior and the next prior step.
    pub fn sequence_loss<R: Rng + ?Sized>(
        &self,
        obs: &Tensor,
        actions: &Tensor,
        rng: &mut R,
    ) -> candle_core::Result<SequenceLoss> {
        let (b, t, c, h, w) = obs.dims5()?;
        let feats = self
            .encode(&obs.reshape((b * t, c, h, w))?)?
            .reshape((b, t, ()))?;
        let mut prev = Tensor::zeros((b, self.cfg.state_dim), DType::F32, &Device::Cpu)?;
        let mut mem = self.zero_memory(b)?;
        let mut kls = Vec::with_capacity(t);
        let mut states = Vec::with_capacity(t);
        for k in 0..t {
            let a = actions.narrow(1, k, 1)?.squeeze(1)?;
            let (p, m) = self.transition(&prev, &a, &mem)?;
            let q = self.posterior(&feats.narrow(1, k, 1)?.squeeze(1)?, &prev, &a)?;
            kls.push(q.kl(&p)?);
            let s = q.rsample(rng)?;
            states.push(s.clone());
            prev = s;
            mem = m;
        }
        let kl = Tensor::stack(&kls, 1)?; // (B, T)
        let s = Tensor::stack(&states, 1)?.reshape((b * t, ()))?;
        let flat = obs.reshape((b * t, c, h, w))?;
        let rec = self.decode(&s)?;
        let nll = self.nll(&flat, &rec)?;
        let n = (b * t) as f64;
        let kl_sum = kl.sum_all()?;
        let nll_sum = nll.sum_all()?;
        let loss = ((&kl_sum + &nll_sum)? / n)?;
        let mse = (flat - rec)?.sqr()?.mean_all()?.to_scalar::<f32>()? as f64;
        Ok(SequenceLoss {
            loss,
            kl: kl_sum.to_scalar::<f32>()? as f64 / n,
            nll: nll_sum.to_scalar::<f32>()? as f64 / n,
            mse,
        })
    }

    /// Eq. (13)'s complexity term alone, as a loss for the prior `p_θ` only: with encoder
    /// features `(B, T, F)` ([`Self::encode`], computed once and cached) and actions
    /// `(B, T, A)` laid out as in [`Self::sequence_loss`], the posterior chain is run with
    /// its outputs detached, and the loss is `(1/BT) Σ_{b,t} KL[q_φ(s_t) ‖ p_θ(s_t | s_{t−1},
    /// a_{t−1})]` with gradients reaching only θ (LSTM and prior head). The likelihood term
    /// of eq. (13) does not depend on θ, so minimising this over θ with φ, ξ fixed is an exact
    /// block-coordinate step on eq. (13) (the latent space stays as it is).
    ///
    /// # Errors
    /// Shape mismatches and backend errors.
    pub fn prior_loss<R: Rng + ?Sized>(
        &self,
        feats: &Tensor,
        actions: &Tensor,
        rng: &mut R,
    ) -> candle_core::Result<Tensor> {
        let (b, t, _) = feats.dims3()?;
        let feats = feats.detach();
        let mut prev = Tensor::zeros((b, self.cfg.state_dim), DType::F32, &Device::Cpu)?;
        let mut mem = self.zero_memory(b)?;
        let mut kls = Vec::with_capacity(t);
        for k in 0..t {
            let a = actions.narrow(1, k, 1)?.squeeze(1)?;
            let (p, m) = self.transition(&prev, &a, &mem)?;
            let q = {
                let _g = crate::generative::neural::ops::no_grad();
                let q = self.posterior(&feats.narrow(1, k, 1)?.squeeze(1)?, &prev, &a)?;
                GaussianParams {
                    mean: q.mean.detach(),
                    log_var: q.log_var.detach(),
                }
            };
            kls.push(q.kl(&p)?);
            prev = q.rsample(rng)?.detach();
            mem = m;
        }
        Tensor::stack(&kls, 1)?.sum_all()? / (b * t) as f64
    }

    /// Errors if any parameter holds a NaN or infinity (naming the tensor).
    ///
    /// # Errors
    /// [`Error::Numerical`].
    pub fn check_weights(&self) -> Result<()> {
        crate::generative::neural::bundle::check_finite_weights(&self.store, "SSM")
    }

    /// Writes the parameters with an optimiser's state to `path` (safetensors, atomic) and
    /// the configuration to `path.config.json`.
    ///
    /// # Errors
    /// I/O or serialisation failures.
    pub fn save(&self, opt: &AdamW, path: &Path) -> Result<()> {
        let json = serde_json::to_vec_pretty(&self.cfg)
            .map_err(|e| Error::Config(format!("serialising SSM config: {e}")))?;
        crate::io::fsio::atomic_write(config_path(path), &json)?;
        save_checkpoint(opt, path)
    }

    /// Writes the parameters alone (fresh optimiser moments) to `path`.
    ///
    /// # Errors
    /// As [`Self::save`].
    pub fn save_params(&self, path: &Path) -> Result<()> {
        let opt = AdamW::new(self.store.named_vars(), AdamWConfig::default());
        self.save(&opt, path)
    }

    /// Loads a model saved by [`Self::save`]: configuration from `path.config.json`, then
    /// the parameters (shapes checked), then a finiteness check.
    ///
    /// # Errors
    /// Missing files ([`Error::Io`]), malformed files or mis-shaped tensors
    /// ([`Error::Parse`]), non-finite weights ([`Error::Numerical`]).
    pub fn load(path: &Path) -> Result<Self> {
        let cp = config_path(path);
        let text = std::fs::read_to_string(&cp).map_err(|e| Error::io(&cp, e))?;
        let cfg: SsmConfig = serde_json::from_str(&text).map_err(|e| Error::Parse {
            source_name: cp.display().to_string(),
            message: e.to_string(),
        })?;
        Self::load_with_config(cfg, path)
    }

    /// Loads parameters from `path` into a model built from `cfg`; the checkpoint's
    /// configuration (if its sidecar exists) must equal `cfg`.
    ///
    /// # Errors
    /// [`Error::Config`] when the checkpoint was written for another configuration; otherwise
    /// as [`Self::load`].
    pub fn load_with_config(cfg: SsmConfig, path: &Path) -> Result<Self> {
        let cp = config_path(path);
        if cp.exists() {
            let text = std::fs::read_to_string(&cp).map_err(|e| Error::io(&cp, e))?;
            let saved: SsmConfig = serde_json::from_str(&text).map_err(|e| Error::Parse {
                source_name: cp.display().to_string(),
                message: e.to_string(),
            })?;
            if saved != cfg {
                return Err(Error::Config(format!(
                    "checkpoint {} was written for another SSM configuration ({saved:?}), \
                     expected {cfg:?}",
                    path.display()
                )));
            }
        }
        let m = Self::new(cfg, 0)?;
        let mut opt = AdamW::new(m.store.named_vars(), AdamWConfig::default());
        load_checkpoint(&mut opt, path)?;
        m.check_weights()?;
        Ok(m)
    }
}
