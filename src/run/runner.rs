//! The run loop.

use super::{Observer, ObserverMode};
use crate::Result;
use std::path::{Path, PathBuf};

/// An iterative process: one step at a time.
pub trait Iterate {
    /// What one step produces (for observers).
    type Record;
    /// Performs step `t` (0-based, counted by the runner from its start); `Ok(None)` when
    /// the process has finished and no step was taken.
    ///
    /// # Errors
    /// Whatever stops the process; the runner returns it.
    fn iterate(&mut self, t: usize) -> Result<Option<Self::Record>>;
}

/// A process that can save its state, for periodic checkpoints.
pub trait Checkpoint {
    /// Writes the state to `path` (atomically).
    ///
    /// # Errors
    /// I/O errors.
    fn save_checkpoint(&self, path: &Path) -> Result<()>;
}

/// A periodic checkpoint: path, period and the save function of the process.
struct Checkpointing<P> {
    path: PathBuf,
    every: usize,
    save: fn(&P, &Path) -> Result<()>,
}

/// What a run returns: the process (in its final state) and the steps taken.
#[derive(Debug)]
pub struct RunOutcome<P> {
    /// The process after the run.
    pub process: P,
    /// Steps taken in this run.
    pub steps: usize,
}

/// Drives an [`Iterate`] process with observers and checkpoints (module docs).
pub struct Runner<'o, P: Iterate> {
    process: P,
    observers: Vec<(&'o mut dyn Observer<P::Record>, ObserverMode)>,
    max_steps: Option<usize>,
    start: usize,
    checkpoint: Option<Checkpointing<P>>,
}

impl<'o, P: Iterate> Runner<'o, P> {
    /// A runner with no observers and no step limit.
    pub fn new(process: P) -> Self {
        Self {
            process,
            observers: Vec::new(),
            max_steps: None,
            start: 0,
            checkpoint: None,
        }
    }

    /// Adds an observer called as `mode` says.
    pub fn observe(
        mut self,
        observer: &'o mut dyn Observer<P::Record>,
        mode: ObserverMode,
    ) -> Self {
        self.observers.push((observer, mode));
        self
    }

    /// Stops after `n` steps even if the process has not finished.
    pub fn max_steps(mut self, n: usize) -> Self {
        self.max_steps = Some(n);
        self
    }

    /// Numbers the steps from `t0` (a resumed process continues its count).
    pub fn start_at(mut self, t0: usize) -> Self {
        self.start = t0;
        self
    }

    /// Saves the process to `path` after every `every`-th step (by the step number) and
    /// at the end of a run that finished.
    pub fn checkpoint_every(mut self, path: impl Into<PathBuf>, every: usize) -> Self
    where
        P: Checkpoint,
    {
        self.checkpoint = Some(Checkpointing {
            path: path.into(),
            every,
            save: |p, path| p.save_checkpoint(path),
        });
        self
    }

    /// Runs until the process finishes or the step limit is reached.
    ///
    /// # Errors
    /// The first error of the process, an observer or a checkpoint; the run stops there.
    pub fn run(mut self) -> Result<RunOutcome<P>> {
        for (o, _) in &mut self.observers {
            o.observe_init()?;
        }
        let mut steps = 0;
        let mut t = self.start;
        while self.max_steps.is_none_or(|m| steps < m) {
            let Some(record) = self.process.iterate(t)? else {
                break;
            };
            for (o, mode) in &mut self.observers {
                if mode.observes(t) {
                    o.observe_step(t, &record)?;
                }
            }
            steps += 1;
            t += 1;
            if let Some(c) = &self.checkpoint
                && c.every > 0
                && t % c.every == 0
            {
                (c.save)(&self.process, &c.path)?;
            }
        }
        if let Some(c) = &self.checkpoint
            && (c.every == 0 || t % c.every != 0)
            && steps > 0
        {
            (c.save)(&self.process, &c.path)?;
        }
        for (o, _) in &mut self.observers {
            o.observe_final(steps)?;
        }
        Ok(RunOutcome {
            process: self.process,
            steps,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::run::Recorder;
    use std::cell::RefCell;

    struct Count {
        n: usize,
        end: usize,
        saved: RefCell<Vec<usize>>,
    }
    impl Iterate for Count {
        type Record = usize;
        fn iterate(&mut self, t: usize) -> Result<Option<usize>> {
            if self.n == self.end {
                return Ok(None);
            }
            self.n += 1;
            Ok(Some(t))
        }
    }
    impl Checkpoint for Count {
        fn save_checkpoint(&self, _: &Path) -> Result<()> {
            self.saved.borrow_mut().push(self.n);
            Ok(())
        }
    }
    fn count(end: usize) -> Count {
        Count {
            n: 0,
            end,
            saved: RefCell::new(Vec::new()),
        }
    }

    #[test]
    fn modes_limits_and_checkpoints() {
        let (mut all, mut third) = (Recorder::default(), Recorder::default());
        let out = Runner::new(count(7))
            .observe(&mut all, ObserverMode::Always)
            .observe(&mut third, ObserverMode::Every(3))
            .checkpoint_every("unused", 3)
            .run()
            .unwrap();
        assert_eq!(out.steps, 7);
        assert_eq!(all.records, (0..7).collect::<Vec<_>>());
        assert_eq!(third.records, vec![2, 5]);
        // every third step, and once more at the end
        assert_eq!(*out.process.saved.borrow(), vec![3, 6, 7]);
        let out = Runner::new(count(7))
            .max_steps(2)
            .start_at(10)
            .run()
            .unwrap();
        assert_eq!((out.steps, out.process.n), (2, 2));
    }
}
