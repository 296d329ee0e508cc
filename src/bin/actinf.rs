//! Command-line front end of actinf.
use clap::{Parser, Subcommand};

#[path = "cli/bench.rs"]
mod bench;

/// actinf: active-inference models, inference and planning.
#[derive(Parser)]
#[command(name = "actinf", version, about)]
struct Cli {
    #[command(subcommand)]
    cmd: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a benchmark (e.g. `actinf bench neural`).
    Bench(bench::BenchArgs),
}

fn main() -> std::process::ExitCode {
    match Cli::parse().cmd {
        Command::Bench(a) => bench::run(a),
    }
}
