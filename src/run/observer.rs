//! Observers of a run and when they are called.

/// When an observer sees the records of a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ObserverMode {
    /// Every step.
    Always,
    /// Every `n`-th step (steps `n − 1`, `2n − 1`, …); `Every(0)` never.
    Every(usize),
    /// Only the end of the run ([`Observer::observe_final`]).
    Final,
}

impl ObserverMode {
    /// Whether step `t` (0-based) is observed.
    pub fn observes(self, t: usize) -> bool {
        match self {
            ObserverMode::Always => true,
            ObserverMode::Every(n) => n > 0 && (t + 1) % n == 0,
            ObserverMode::Final => false,
        }
    }
}

/// Sees the records of a run. Default methods do nothing, so an observer implements only
/// what it needs; a failing observer stops the run with its error.
pub trait Observer<R> {
    /// Called once before the first step.
    fn observe_init(&mut self) -> crate::Result<()> {
        Ok(())
    }
    /// Called after step `t` with its record (as the observer's mode allows).
    fn observe_step(&mut self, _t: usize, _record: &R) -> crate::Result<()> {
        Ok(())
    }
    /// Called once when the run ends, with the number of steps taken.
    fn observe_final(&mut self, _steps: usize) -> crate::Result<()> {
        Ok(())
    }
}

/// Keeps a clone of every record it sees (for plots and tests).
#[derive(Debug, Clone, PartialEq)]
pub struct Recorder<R> {
    /// The records, in order.
    pub records: Vec<R>,
}

impl<R> Default for Recorder<R> {
    fn default() -> Self {
        Self {
            records: Vec::new(),
        }
    }
}

impl<R: Clone> Observer<R> for Recorder<R> {
    fn observe_step(&mut self, _t: usize, record: &R) -> crate::Result<()> {
        self.records.push(record.clone());
        Ok(())
    }
}
