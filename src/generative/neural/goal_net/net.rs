//! The image-goal policy network (paper 000 §III-C, Fig. 2) and its memoryless and
//! recurrent baselines.
//!
//! With `q_t = F_enc(o_t)` and `q_g = F_enc,g(e_target)` (linear maps of the current
//! observation and of the goal's `F_sim` embedding to width `d`):
//!
//! * **TMFT**: `𝓗_t = FC_t([H, q_t])`, `𝓗_g = FC_g([H, q_g])` (each node's `h_i` joined
//!   with the query, eq. 2); `M = ReLU(Â 𝓗 W)` over `L` GCN layers (eq. 3, shared between
//!   the two); `x_t = MHA_t(q_t; M_g)`, `x_g = MHA_g(q_g; M_t)` (eqs. 4–5, the current view
//!   attends over the goal-conditioned memory and the mirror); `y = FC(LN(x + q))` (eq. 6);
//!   `[y_t, y_g] → MLP → LSTM → logits`, and the auxiliary head `[y_t, y_g] → FC → FC → ŝ`.
//! * **Recurrent**: `[q_t, q_g] → MLP → LSTM → logits`.
//! * **Reactive**: `[q_t, q_g] → MLP → logits`.
//!
//! No parameter depends on the number of nodes `N`, so the map may grow and change.

use super::config::{GoalNetConfig, MemoryKind};
use super::step::GoalBatch;
use crate::generative::neural::layers::{
    AttentionConfig, GraphConv, LayerNorm, LstmCell, LstmConfig, LstmState, MultiHeadAttention,
};
use crate::generative::neural::params::ParamStore;
use crate::{Error, Result};
use candle_core::{DType, Module, Tensor};
use candle_nn::{Linear, VarBuilder};

/// One of the two attention branches: `y = FC(LN(MHA(q; M) + q))`.
#[derive(Clone, Debug)]
struct Branch {
    fuse: Linear,
    attention: MultiHeadAttention,
    norm: LayerNorm,
    out: Linear,
}

/// The TMFT part.
#[derive(Clone, Debug)]
struct Tmft {
    gcn: Vec<GraphConv>,
    current: Branch,
    target: Branch,
    aux1: Linear,
    aux2: Linear,
}

/// Output of [`GoalNet::forward`].
#[derive(Clone, Debug)]
pub struct GoalOutput {
    /// Action logits `(B, T, A)`.
    pub logits: Tensor,
    /// Predicted distance score `ŝ` `(B, T)` (TMFT only).
    pub score: Option<Tensor>,
    /// The LSTM state after the last step (recurrent kinds).
    pub state: Option<LstmState>,
    /// Attention of `y_t` and `y_target` over the nodes, each `(B·T, heads, 1, N)` (TMFT).
    pub attention: Option<(Tensor, Tensor)>,
}

/// The policy network (module docs).
#[derive(Clone, Debug)]
pub struct GoalNet {
    cfg: GoalNetConfig,
    store: ParamStore,
    enc_obs: Linear,
    enc_goal: Linear,
    tmft: Option<Tmft>,
    mlp: Linear,
    lstm: Option<LstmCell>,
    head: Linear,
}

fn terr(what: &'static str) -> impl Fn(candle_core::Error) -> Error {
    move |e| Error::Numerical(format!("goal policy {what}: {e}"))
}

impl Branch {
    fn new(cfg: &GoalNetConfig, vb: VarBuilder) -> candle_core::Result<Self> {
        let d = cfg.width;
        Ok(Self {
            fuse: candle_nn::linear(cfg.embedding_dim + d, d, vb.pp("fuse"))?,
            attention: MultiHeadAttention::new(
                &AttentionConfig {
                    dim: d,
                    context_dim: d,
                    heads: cfg.heads,
                },
                vb.pp("attention"),
            )?,
            norm: LayerNorm::new(d, 1e-5, vb.pp("norm"))?,
            out: candle_nn::linear(d, d, vb.pp("out"))?,
        })
    }

    /// `𝓗 = FC([H, q])` for nodes `(BT, N, D)` and queries `(BT, d)`.
    fn fuse(&self, nodes: &Tensor, q: &Tensor) -> candle_core::Result<Tensor> {
        let (bt, n, _) = nodes.dims3()?;
        let d = q.dim(1)?;
        let qn = q.unsqueeze(1)?.broadcast_as((bt, n, d))?.contiguous()?;
        self.fuse.forward(&Tensor::cat(&[nodes, &qn], 2)?)
    }

    /// `(y, attention)` for queries `(BT, d)` over memory `(BT, N, d)`.
    fn read(
        &self,
        q: &Tensor,
        memory: &Tensor,
        mask: &Tensor,
    ) -> candle_core::Result<(Tensor, Tensor)> {
        let q3 = q.unsqueeze(1)?;
        let (x, a) = self.attention.attend(&q3, memory, Some(mask))?;
        let y = self.out.forward(&self.norm.forward(&(x + q3)?)?)?;
        Ok((y.squeeze(1)?, a))
    }
}

impl Tmft {
    fn new(cfg: &GoalNetConfig, vb: VarBuilder) -> candle_core::Result<Self> {
        let d = cfg.width;
        Ok(Self {
            gcn: (0..cfg.gcn_layers)
                .map(|l| GraphConv::new(d, d, vb.pp(format!("gcn{l}"))))
                .collect::<candle_core::Result<_>>()?,
            current: Branch::new(cfg, vb.pp("current"))?,
            target: Branch::new(cfg, vb.pp("target"))?,
            aux1: candle_nn::linear(2 * d, d, vb.pp("aux1"))?,
            aux2: candle_nn::linear(d, 1, vb.pp("aux2"))?,
        })
    }

    fn diffuse(&self, h: &Tensor, adj: &Tensor) -> candle_core::Result<Tensor> {
        let mut m = h.clone();
        for g in &self.gcn {
            m = g.forward(&m, adj)?.relu()?;
        }
        Ok(m)
    }

    /// `([y_t, y_g] (BT, 2d), ŝ (BT), attention)`.
    #[allow(clippy::type_complexity)]
    fn features(
        &self,
        batch: &GoalBatch,
        q_t: &Tensor,
        q_g: &Tensor,
    ) -> candle_core::Result<(Tensor, Tensor, (Tensor, Tensor))> {
        let missing = || candle_core::Error::Msg("TMFT batch without a map".into());
        let nodes = batch.nodes.as_ref().ok_or_else(missing)?;
        let adj = batch.adjacency.as_ref().ok_or_else(missing)?;
        let mask = batch.node_mask.as_ref().ok_or_else(missing)?;
        let m_t = self.diffuse(&self.current.fuse(nodes, q_t)?, adj)?;
        let m_g = self.diffuse(&self.target.fuse(nodes, q_g)?, adj)?;
        let (y_t, a_t) = self.current.read(q_t, &m_g, mask)?;
        let (y_g, a_g) = self.target.read(q_g, &m_t, mask)?;
        let y = Tensor::cat(&[&y_t, &y_g], 1)?;
        let s = self
            .aux2
            .forward(&self.aux1.forward(&y)?.relu()?)?
            .squeeze(1)?;
        Ok((y, s, (a_t, a_g)))
    }
}

impl GoalNet {
    /// A network with parameters drawn from `seed`.
    ///
    /// # Errors
    /// An invalid configuration.
    pub fn new(cfg: GoalNetConfig, seed: u64) -> Result<Self> {
        cfg.check()?;
        let store = ParamStore::new(seed);
        let vb = store.var_builder(DType::F32);
        let d = cfg.width;
        let build = || -> candle_core::Result<Self> {
            let tmft = match cfg.kind {
                MemoryKind::Tmft => Some(Tmft::new(&cfg, vb.pp("tmft"))?),
                _ => None,
            };
            let lstm = match cfg.kind {
                MemoryKind::Reactive => None,
                _ => Some(LstmCell::new(
                    &LstmConfig {
                        input: d,
                        hidden: cfg.hidden,
                    },
                    vb.pp("lstm"),
                )?),
            };
            let head_in = if lstm.is_some() { cfg.hidden } else { d };
            Ok(Self {
                enc_obs: candle_nn::linear(cfg.observation_dim(), d, vb.pp("enc_obs"))?,
                enc_goal: candle_nn::linear(cfg.embedding_dim, d, vb.pp("enc_goal"))?,
                tmft,
                mlp: candle_nn::linear(2 * d, d, vb.pp("mlp"))?,
                lstm,
                head: candle_nn::linear(head_in, cfg.actions, vb.pp("head"))?,
                cfg: cfg.clone(),
                store: store.clone(),
            })
        };
        build().map_err(terr("construction"))
    }

    /// The configuration.
    pub fn config(&self) -> &GoalNetConfig {
        &self.cfg
    }

    /// The parameters (for training and saving).
    pub fn store(&self) -> &ParamStore {
        &self.store
    }

    /// The all-zero recurrent state for `b` sequences (`None` for the reactive policy).
    ///
    /// # Errors
    /// Only allocation errors.
    pub fn zero_state(&self, b: usize) -> candle_core::Result<Option<LstmState>> {
        self.lstm
            .as_ref()
            .map(|l| l.zero_state(b, DType::F32))
            .transpose()
    }

    /// Runs the network over a batch from `state` (zero when `None`).
    ///
    /// # Errors
    /// Shape mismatches (a TMFT network on a batch without a map).
    pub fn forward(
        &self,
        batch: &GoalBatch,
        state: Option<&LstmState>,
    ) -> candle_core::Result<GoalOutput> {
        let (b, t) = (batch.batch, batch.steps);
        let d = self.cfg.width;
        let q_t = self
            .enc_obs
            .forward(&batch.observations.reshape((b * t, ()))?)?;
        let q_g = self.enc_goal.forward(&batch.goals)?;
        let q_g = q_g
            .unsqueeze(1)?
            .broadcast_as((b, t, d))?
            .contiguous()?
            .reshape((b * t, d))?;
        let (features, score, attention) = match &self.tmft {
            Some(tm) => {
                let (y, s, a) = tm.features(batch, &q_t, &q_g)?;
                (y, Some(s.reshape((b, t))?), Some(a))
            }
            None => (Tensor::cat(&[&q_t, &q_g], 1)?, None, None),
        };
        let f = self.mlp.forward(&features)?.relu()?;
        let (f, state) = match &self.lstm {
            Some(l) => {
                let s0 = match state {
                    Some(s) => s.clone(),
                    None => l.zero_state(b, DType::F32)?,
                };
                let xs = f.reshape((b, t, d))?.transpose(0, 1)?.contiguous()?;
                let (hs, last) = l.sequence(&xs, &s0)?;
                let hs = hs.transpose(0, 1)?.contiguous()?;
                (hs.reshape((b * t, self.cfg.hidden))?, Some(last))
            }
            None => (f, None),
        };
        let logits = self.head.forward(&f)?.reshape((b, t, self.cfg.actions))?;
        Ok(GoalOutput {
            logits,
            score,
            state,
            attention,
        })
    }
}
