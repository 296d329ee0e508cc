//! Configuration of the image-goal policy networks ([`GoalNet`](super::GoalNet)).

use crate::{Error, Result};
use serde::{Deserialize, Serialize};

/// What memory the policy has (paper 000, Table I's rows).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum MemoryKind {
    /// No memory: an MLP on the current and goal features ("Reactive", Table I a).
    Reactive,
    /// An LSTM over the MLP features (the recurrent baseline, Table I b).
    Recurrent,
    /// TMFT over the topological map, then MLP + LSTM (paper 000 §III-C, Fig. 2).
    Tmft,
}

impl MemoryKind {
    /// Lower-case name used on the command line and in tables.
    pub fn name(self) -> &'static str {
        match self {
            Self::Reactive => "reactive",
            Self::Recurrent => "lstm",
            Self::Tmft => "tmft",
        }
    }

    /// Parses [`Self::name`].
    ///
    /// # Errors
    /// [`Error::Config`] for another name.
    pub fn parse(s: &str) -> Result<Self> {
        match s {
            "reactive" => Ok(Self::Reactive),
            "lstm" => Ok(Self::Recurrent),
            "tmft" => Ok(Self::Tmft),
            other => Err(Error::Config(format!(
                "unknown policy memory '{other}' (reactive, lstm or tmft)"
            ))),
        }
    }
}

/// Sizes of a [`GoalNet`](super::GoalNet). The paper leaves width, layers and heads open;
/// [`Self::cpu`] is sized for training on two CPU cores.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GoalNetConfig {
    /// The memory.
    pub kind: MemoryKind,
    /// Width of the place embeddings `h` and `e` (`F_sim`'s `D`).
    pub embedding_dim: usize,
    /// Bins of the depth profile in the observation features (0 for none).
    pub depth_bins: usize,
    /// Feature width `d` of `F_enc`, the GCN and the attention.
    pub width: usize,
    /// GCN layers `L`.
    pub gcn_layers: usize,
    /// Attention heads (`width % heads == 0`).
    pub heads: usize,
    /// LSTM hidden size.
    pub hidden: usize,
    /// Actions (forward, left, right).
    pub actions: usize,
}

impl GoalNetConfig {
    /// `d = 64`, `L = 2` GCN layers, 4 heads, LSTM 64, 8 depth bins, embeddings of width
    /// `embedding_dim`, three actions.
    pub fn cpu(kind: MemoryKind, embedding_dim: usize) -> Self {
        Self {
            kind,
            embedding_dim,
            depth_bins: 8,
            width: 64,
            gcn_layers: 2,
            heads: 4,
            hidden: 64,
            actions: 3,
        }
    }

    /// A small network for tests: `d = 16`, one GCN layer, 2 heads, LSTM 16.
    pub fn tiny(kind: MemoryKind, embedding_dim: usize) -> Self {
        Self {
            kind,
            embedding_dim,
            depth_bins: 4,
            width: 16,
            gcn_layers: 1,
            heads: 2,
            hidden: 16,
            actions: 3,
        }
    }

    /// Width of the observation vector: embedding, depth bins, previous action one-hot
    /// (none, forward, left, right) and the bump flag.
    pub fn observation_dim(&self) -> usize {
        self.embedding_dim + self.depth_bins + 4 + 1
    }

    /// Checks the sizes.
    ///
    /// # Errors
    /// [`Error::Config`] naming the bad field.
    pub fn check(&self) -> Result<()> {
        let bad = |m: &str| {
            Err(Error::Config(format!(
                "goal-policy config: {m} in {self:?}"
            )))
        };
        if self.embedding_dim == 0 || self.width == 0 || self.hidden == 0 {
            return bad("a zero width");
        }
        if self.actions < 2 {
            return bad("fewer than two actions");
        }
        if self.kind == MemoryKind::Tmft {
            if self.heads == 0 || self.width % self.heads != 0 {
                return bad("width not divisible by the heads");
            }
            if self.gcn_layers == 0 {
                return bad("no GCN layer");
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kinds_round_trip_and_bad_sizes_are_refused() {
        for k in [
            MemoryKind::Reactive,
            MemoryKind::Recurrent,
            MemoryKind::Tmft,
        ] {
            assert_eq!(MemoryKind::parse(k.name()).unwrap(), k);
            GoalNetConfig::cpu(k, 128).check().unwrap();
        }
        assert!(MemoryKind::parse("gru").is_err());
        let mut c = GoalNetConfig::cpu(MemoryKind::Tmft, 128);
        c.heads = 3;
        assert!(c.check().is_err());
        c.heads = 4;
        c.gcn_layers = 0;
        assert!(c.check().is_err());
        // a reactive policy has no graph: its graph sizes do not matter
        c.kind = MemoryKind::Reactive;
        c.check().unwrap();
    }
}
