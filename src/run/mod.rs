//! One run loop for every iterative process of the framework — the agent's
//! perceive → infer → plan → act cycle, the hierarchical navigator, parameter training —
//! with observers and periodic checkpoints (after argmin's executor / observer /
//! checkpoint design).
//!
//! A process implements [`Iterate`]: one step at a time, returning a record or `None` when
//! it has finished. A [`Runner`] drives it for at most `max_steps` steps, hands every record
//! to its [`Observer`]s (each with an [`ObserverMode`]) and, for a process that can
//! [`Checkpoint`] itself, saves it every `n` steps and at the end. A leaf module: it imports
//! nothing of the crate but [`crate::error`].
//!
//! ```
//! use actinf::run::{Iterate, Recorder, Runner, ObserverMode};
//! /// Halves a number until it is below 1.
//! struct Halve(f64);
//! impl Iterate for Halve {
//!     type Record = f64;
//!     fn iterate(&mut self, _t: usize) -> actinf::Result<Option<f64>> {
//!         if self.0 < 1.0 { return Ok(None); }
//!         self.0 /= 2.0;
//!         Ok(Some(self.0))
//!     }
//! }
//! let mut seen = Recorder::default();
//! let out = Runner::new(Halve(10.0)).observe(&mut seen, ObserverMode::Always).run()?;
//! assert_eq!(out.steps, 4);
//! assert_eq!(seen.records, vec![5.0, 2.5, 1.25, 0.625]);
//! # Ok::<(), actinf::Error>(())
//! ```

mod observer;
#[cfg(feature = "progress")]
mod progress;
mod runner;

pub use observer::{Observer, ObserverMode, Recorder};
#[cfg(feature = "progress")]
pub use progress::ProgressBar;
pub use runner::{Checkpoint, Iterate, RunOutcome, Runner};
