//! What a goal policy sees at one step, demonstrations, and their batching into padded
//! tensors (sequences of different lengths, maps of different sizes).

use super::config::{GoalNetConfig, MemoryKind};
use crate::{Error, Result};
use candle_core::{Device, Tensor};

fn shape(what: &str, expected: impl std::fmt::Display, found: impl std::fmt::Display) -> Error {
    Error::Shape {
        what: what.to_string(),
        expected: expected.to_string(),
        found: found.to_string(),
    }
}

/// The inputs of one step.
#[derive(Clone, Debug, PartialEq)]
pub struct GoalStep {
    /// `F_sim` embedding `e_t` of the current view.
    pub embedding: Vec<f32>,
    /// Depth profile: free range per bin, left to right, scaled to `[0, 1]`.
    pub depth: Vec<f32>,
    /// The previous action: 0 none, `1 + a` for action `a`.
    pub prev_action: usize,
    /// The previous action bumped into something.
    pub bumped: bool,
    /// Node embeddings `H` of the topological map, row-major `N × D` (TMFT only).
    pub nodes: Vec<f32>,
    /// The map's edges `(i, j)`, each once (TMFT only).
    pub edges: Vec<(u32, u32)>,
}

impl GoalStep {
    /// Number of map nodes.
    pub fn node_count(&self, embedding_dim: usize) -> usize {
        self.nodes.len() / embedding_dim.max(1)
    }

    /// Checks the sizes against `cfg` and that every value is finite.
    ///
    /// # Errors
    /// [`Error::Shape`] or [`Error::Numerical`] naming the field.
    pub fn check(&self, cfg: &GoalNetConfig) -> Result<()> {
        let d = cfg.embedding_dim;
        if self.embedding.len() != d {
            return Err(shape("goal-policy step embedding", d, self.embedding.len()));
        }
        if self.depth.len() != cfg.depth_bins {
            return Err(shape(
                "goal-policy step depth bins",
                cfg.depth_bins,
                self.depth.len(),
            ));
        }
        if self.prev_action > cfg.actions.min(3) {
            return Err(shape(
                "goal-policy step previous action",
                format!("0..={}", cfg.actions.min(3)),
                self.prev_action,
            ));
        }
        if cfg.kind == MemoryKind::Tmft {
            let n = self.node_count(d);
            if n == 0 || self.nodes.len() != n * d {
                return Err(shape(
                    "goal-policy step nodes (TMFT needs a map)",
                    format!("N ≥ 1 rows of {d}"),
                    format!("{} values", self.nodes.len()),
                ));
            }
            if let Some(e) = self
                .edges
                .iter()
                .find(|(i, j)| *i as usize >= n || *j as usize >= n)
            {
                return Err(shape(
                    "goal-policy step edge",
                    format!("nodes < {n}"),
                    format!("{e:?}"),
                ));
            }
        }
        let finite = |v: &[f32]| v.iter().all(|x| x.is_finite());
        if !finite(&self.embedding) || !finite(&self.depth) || !finite(&self.nodes) {
            return Err(Error::Numerical(
                "goal-policy step holds a non-finite value".into(),
            ));
        }
        Ok(())
    }

    /// The observation vector `[e_t, depth, onehot(prev_action), bumped]`.
    pub fn observation(&self) -> Vec<f32> {
        let mut v = Vec::with_capacity(self.embedding.len() + self.depth.len() + 5);
        v.extend_from_slice(&self.embedding);
        v.extend_from_slice(&self.depth);
        let mut onehot = [0f32; 4];
        onehot[self.prev_action.min(3)] = 1.0;
        v.extend_from_slice(&onehot);
        v.push(if self.bumped { 1.0 } else { 0.0 });
        v
    }
}

/// One demonstrated episode: the goal embedding, the steps, the expert's actions and the
/// distance scores `s* = max(1 − dis/3 m, 0)` (paper 000, eq. 11).
#[derive(Clone, Debug, PartialEq)]
pub struct GoalDemo {
    /// `F_sim` embedding of the goal image.
    pub goal: Vec<f32>,
    /// The steps.
    pub steps: Vec<GoalStep>,
    /// The expert's action at each step.
    pub actions: Vec<usize>,
    /// The distance score at each step.
    pub scores: Vec<f32>,
}

impl GoalDemo {
    /// Checks lengths, sizes and labels.
    ///
    /// # Errors
    /// As [`GoalStep::check`]; [`Error::Shape`] for mismatched lengths or an action label
    /// out of range.
    pub fn check(&self, cfg: &GoalNetConfig) -> Result<()> {
        let n = self.steps.len();
        if n == 0 || self.actions.len() != n || self.scores.len() != n {
            return Err(shape(
                "demo actions and scores",
                format!("{n} ≥ 1 of each"),
                format!(
                    "{} actions, {} scores",
                    self.actions.len(),
                    self.scores.len()
                ),
            ));
        }
        if self.goal.len() != cfg.embedding_dim {
            return Err(shape(
                "demo goal embedding",
                cfg.embedding_dim,
                self.goal.len(),
            ));
        }
        if let Some(a) = self.actions.iter().find(|&&a| a >= cfg.actions) {
            return Err(shape("demo action label", format!("< {}", cfg.actions), a));
        }
        for (t, s) in self.steps.iter().enumerate() {
            s.check(cfg).map_err(|e| match e {
                Error::Shape {
                    what,
                    expected,
                    found,
                } => shape(&format!("demo step {t}: {what}"), expected, found),
                other => other,
            })?;
        }
        Ok(())
    }
}

/// A padded batch of `B` sequences of up to `T` steps.
#[derive(Clone, Debug)]
pub struct GoalBatch {
    /// Sequences `B`.
    pub batch: usize,
    /// Steps `T`.
    pub steps: usize,
    /// Observation vectors `(B, T, O)`.
    pub observations: Tensor,
    /// Goal embeddings `(B, D)`.
    pub goals: Tensor,
    /// Real steps: `(B, T)`, 1 real, 0 padding.
    pub valid: Tensor,
    /// Node embeddings `(B·T, N, D)` (TMFT only).
    pub nodes: Option<Tensor>,
    /// Normalised adjacency `D̃^{-1/2}(A + I)D̃^{-1/2}` over the real nodes, zero rows for
    /// padding, `(B·T, N, N)` (TMFT only).
    pub adjacency: Option<Tensor>,
    /// Additive attention mask, 0 real and −10⁹ padded nodes, `(B·T, 1, 1, N)` (TMFT only).
    pub node_mask: Option<Tensor>,
}

fn normalised_adjacency(n: usize, pad: usize, edges: &[(u32, u32)], out: &mut [f32]) {
    let mut deg = vec![1f32; n];
    for &(i, j) in edges {
        if i != j {
            deg[i as usize] += 1.0;
            deg[j as usize] += 1.0;
        }
    }
    for i in 0..n {
        out[i * pad + i] = 1.0 / deg[i];
    }
    for &(i, j) in edges {
        let (i, j) = (i as usize, j as usize);
        if i != j {
            let w = 1.0 / (deg[i] * deg[j]).sqrt();
            out[i * pad + j] = w;
            out[j * pad + i] = w;
        }
    }
}

impl GoalBatch {
    /// Pads `seqs` (goal embedding and steps) into one batch for `cfg`.
    ///
    /// # Errors
    /// An empty batch or an empty sequence; sizes are checked by [`GoalStep::check`]
    /// beforehand (here only the lengths).
    pub fn new(cfg: &GoalNetConfig, seqs: &[(&[f32], &[GoalStep])]) -> Result<Self> {
        let b = seqs.len();
        let t = seqs.iter().map(|(_, s)| s.len()).max().unwrap_or(0);
        if b == 0 || seqs.iter().any(|(_, s)| s.is_empty()) {
            return Err(shape("goal batch", "≥ 1 sequence of ≥ 1 step", "none"));
        }
        let o = cfg.observation_dim();
        let d = cfg.embedding_dim;
        let mut obs = vec![0f32; b * t * o];
        let mut valid = vec![0f32; b * t];
        let mut goals = Vec::with_capacity(b * d);
        for (k, (g, steps)) in seqs.iter().enumerate() {
            goals.extend_from_slice(g);
            for (s, step) in steps.iter().enumerate() {
                let at = (k * t + s) * o;
                obs[at..at + o].copy_from_slice(&step.observation());
                valid[k * t + s] = 1.0;
            }
        }
        let dev = &Device::Cpu;
        let terr = |e: candle_core::Error| Error::Numerical(format!("goal batch: {e}"));
        let (nodes, adjacency, node_mask) = if cfg.kind == MemoryKind::Tmft {
            let n = seqs
                .iter()
                .flat_map(|(_, s)| s.iter().map(|x| x.node_count(d)))
                .max()
                .unwrap_or(1)
                .max(1);
            let mut h = vec![0f32; b * t * n * d];
            let mut a = vec![0f32; b * t * n * n];
            let mut m = vec![-1e9f32; b * t * n];
            for (k, (_, steps)) in seqs.iter().enumerate() {
                for (s, step) in steps.iter().enumerate() {
                    let item = k * t + s;
                    let nn = step.node_count(d);
                    h[item * n * d..item * n * d + nn * d].copy_from_slice(&step.nodes);
                    normalised_adjacency(nn, n, &step.edges, &mut a[item * n * n..]);
                    m[item * n..item * n + nn].iter_mut().for_each(|v| *v = 0.0);
                }
            }
            (
                Some(Tensor::from_vec(h, (b * t, n, d), dev).map_err(terr)?),
                Some(Tensor::from_vec(a, (b * t, n, n), dev).map_err(terr)?),
                Some(Tensor::from_vec(m, (b * t, 1, 1, n), dev).map_err(terr)?),
            )
        } else {
            (None, None, None)
        };
        Ok(Self {
            batch: b,
            steps: t,
            observations: Tensor::from_vec(obs, (b, t, o), dev).map_err(terr)?,
            goals: Tensor::from_vec(goals, (b, d), dev).map_err(terr)?,
            valid: Tensor::from_vec(valid, (b, t), dev).map_err(terr)?,
            nodes,
            adjacency,
            node_mask,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn adjacency_is_symmetric_normalised_with_self_loops() {
        // path 0 − 1 − 2 padded to 4: degrees (with self-loops) 2, 3, 2
        let mut a = vec![0f32; 16];
        normalised_adjacency(3, 4, &[(0, 1), (1, 2)], &mut a);
        let at = |i: usize, j: usize| a[i * 4 + j];
        assert!((at(0, 0) - 0.5).abs() < 1e-6);
        assert!((at(1, 1) - 1.0 / 3.0).abs() < 1e-6);
        assert!((at(0, 1) - 1.0 / 6f32.sqrt()).abs() < 1e-6);
        assert_eq!(at(0, 1), at(1, 0));
        assert_eq!(at(0, 2), 0.0);
        assert!((0..4).all(|j| at(3, j) == 0.0), "padding stays zero");
    }
}
