//! Observers of the perception–action loop.

use super::StepRecord;
use std::fmt::Debug;

/// Sees every step of an agent's loop. Default methods do nothing, so an
/// observer implements only what it needs.
pub trait Observer<B, A> {
    /// Called after each step.
    fn observe_step(&mut self, _step: &StepRecord<B, A>) {}
    /// Called once when a run ends.
    fn observe_final(&mut self, _steps_taken: usize) {}
}

/// Keeps a clone of every step record (for plots and tests).
#[derive(Debug)]
pub struct Recorder<B, A> {
    /// The recorded steps, in order.
    pub steps: Vec<StepRecord<B, A>>,
}

impl<B, A> Default for Recorder<B, A> {
    fn default() -> Self {
        Self { steps: Vec::new() }
    }
}

impl<B: Clone, A: Clone> Observer<B, A> for Recorder<B, A> {
    fn observe_step(&mut self, step: &StepRecord<B, A>) {
        self.steps.push(step.clone());
    }
}

/// Writes one line per `every` steps (t, F, chosen policy, action) to a writer,
/// e.g. `std::io::stderr()`; write errors are ignored (logging must not stop a run).
pub struct LogObserver<W: std::io::Write> {
    /// Destination.
    pub out: W,
    /// Log every n-th step (1 = every step).
    pub every: usize,
}

impl<B, A: Debug, W: std::io::Write> Observer<B, A> for LogObserver<W> {
    fn observe_step(&mut self, s: &StepRecord<B, A>) {
        if self.every > 0 && s.t % self.every == 0 {
            let _ = writeln!(
                self.out,
                "t={:<4} F={:>9.4} (complexity {:.4}, accuracy {:.4}) policy={} action={:?}",
                s.t,
                s.free_energy.total(),
                s.free_energy.complexity,
                s.free_energy.accuracy,
                s.policy,
                s.action
            );
        }
    }
    fn observe_final(&mut self, n: usize) {
        let _ = writeln!(self.out, "run finished after {n} steps");
    }
}
