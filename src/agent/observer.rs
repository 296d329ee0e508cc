//! Observers of the perception–action loop (see [`crate::run::Observer`]).

use super::StepRecord;
use crate::run::Observer;
use std::fmt::Debug;

/// Writes one line per observed step (t, F, chosen policy, action) to a writer, e.g.
/// `std::io::stderr()`; write errors are ignored (logging must not stop a run). How
/// often it is called is the [`ObserverMode`](crate::run::ObserverMode) it is added with.
pub struct LogObserver<W: std::io::Write> {
    /// Destination.
    pub out: W,
}

impl<B, A: Debug, W: std::io::Write> Observer<StepRecord<B, A>> for LogObserver<W> {
    fn observe_step(&mut self, _t: usize, s: &StepRecord<B, A>) -> crate::Result<()> {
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
        Ok(())
    }
    fn observe_final(&mut self, n: usize) -> crate::Result<()> {
        let _ = writeln!(self.out, "run finished after {n} steps");
        Ok(())
    }
}
