//! `actinf bench <what>`.
use clap::{Args, ValueEnum};
use std::process::ExitCode;

/// What to benchmark.
#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum BenchWhat {
    /// Neural substrate (conv encoder/decoder, LSTM) vs PyTorch, side by side.
    Neural,
}

/// Arguments of `actinf bench`.
#[derive(Args, Debug)]
pub struct BenchArgs {
    /// Which benchmark.
    what: BenchWhat,
    /// Timed repetitions per workload.
    #[arg(long, default_value_t = 10)]
    reps: usize,
    /// Rounds (ours then PyTorch's, alternating; best of the rounds is reported).
    #[arg(long, default_value_t = 3)]
    rounds: usize,
    /// Threads for both sides.
    #[arg(long, default_value_t = 2)]
    threads: usize,
    /// Skip the PyTorch side.
    #[arg(long)]
    no_torch: bool,
    /// Python interpreter for the PyTorch side.
    #[arg(long, default_value = "python3")]
    python: String,
}

/// Runs the benchmark and prints one line per workload.
pub fn run(a: BenchArgs) -> ExitCode {
    match a.what {
        BenchWhat::Neural => neural(a),
    }
}

#[cfg(feature = "neural")]
fn neural(a: BenchArgs) -> ExitCode {
    use actinf::generative::neural::bench::{BenchOptions, bench_neural};
    let opts = BenchOptions {
        reps: a.reps,
        rounds: a.rounds,
        threads: a.threads,
        python: (!a.no_torch).then_some(a.python),
        ..BenchOptions::default()
    };
    match bench_neural(&opts) {
        Ok(r) => {
            println!(
                "# actinf bench neural ({} threads; {})",
                a.threads, r.torch_note
            );
            for l in &r.lines {
                println!("{l}");
            }
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

#[cfg(not(feature = "neural"))]
fn neural(_: BenchArgs) -> ExitCode {
    eprintln!("error: built without the `neural` feature");
    ExitCode::FAILURE
}
