//! A terminal progress bar as an observer (feature `progress`, indicatif).

use super::Observer;

/// Shows a bar on stderr with position, elapsed/remaining time and a message made from
/// each record.
pub struct ProgressBar<R> {
    bar: indicatif::ProgressBar,
    message: Box<dyn Fn(&R) -> String>,
}

impl<R> ProgressBar<R> {
    /// A bar for `total` steps starting at `position`; `message` describes a record
    /// (e.g. its loss).
    pub fn new(total: u64, position: u64, message: impl Fn(&R) -> String + 'static) -> Self {
        let bar = indicatif::ProgressBar::new(total);
        bar.set_style(
            indicatif::ProgressStyle::with_template(
                "{bar:30} {pos}/{len} [{elapsed_precise}<{eta_precise}] {msg}",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        bar.set_position(position);
        Self {
            bar,
            message: Box::new(message),
        }
    }
}

impl<R> Observer<R> for ProgressBar<R> {
    fn observe_step(&mut self, _t: usize, record: &R) -> crate::Result<()> {
        self.bar.set_message((self.message)(record));
        self.bar.inc(1);
        Ok(())
    }
    fn observe_final(&mut self, _steps: usize) -> crate::Result<()> {
        self.bar.finish();
        Ok(())
    }
}
