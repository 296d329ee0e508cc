//! Image-goal policies learned by behaviour cloning (paper 000 §III-C, §III-D): the
//! topology multi-factor transformer (**TMFT**) over the topological map, and the
//! memoryless (Reactive) and recurrent (LSTM) baselines of Table I, all on `F_sim`
//! embeddings of the current view, the goal image and the map's nodes.
//!
//! * [`config`]: sizes ([`GoalNetConfig`], [`MemoryKind`]);
//! * [`step`]: one step's inputs ([`GoalStep`]), demonstrations ([`GoalDemo`]) and padded
//!   batches ([`GoalBatch`]);
//! * [`net`]: the network ([`GoalNet`]);
//! * [`train`]: behaviour cloning (cross-entropy + auxiliary distance score) and imitation
//!   metrics;
//! * [`bundle`](self::GoalNet::save_bundle): weights + configuration in one file.
//!
//! ```
//! use actinf::generative::neural::goal_net::*;
//! let cfg = GoalNetConfig::tiny(MemoryKind::Tmft, 8);
//! let net = GoalNet::new(cfg.clone(), 0)?;
//! let step = GoalStep {
//!     embedding: vec![0.1; 8],
//!     depth: vec![1.0; cfg.depth_bins],
//!     prev_action: 0,
//!     bumped: false,
//!     nodes: vec![0.2; 2 * 8],
//!     edges: vec![(0, 1)],
//! };
//! let goal = vec![0.3f32; 8];
//! let steps = [step];
//! let batch = GoalBatch::new(&cfg, &[(&goal[..], &steps[..])])?;
//! let out = net.forward(&batch, None).unwrap();
//! assert_eq!(out.logits.dims(), &[1, 1, 3]);
//! # Ok::<(), actinf::Error>(())
//! ```

mod bundle;
pub mod config;
pub mod net;
pub mod shipped;
pub mod step;
#[cfg(test)]
mod tests;
pub mod train;

pub use config::{GoalNetConfig, MemoryKind};
pub use net::{GoalNet, GoalOutput};
pub use step::{GoalBatch, GoalDemo, GoalStep};
pub use train::{GoalTrainConfig, ImitationReport, evaluate_goal_net, train_goal_net};
