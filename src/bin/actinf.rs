//! Command-line front end of actinf.

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// actinf: active inference from tabular POMDPs to robot navigation.
#[derive(Parser)]
#[command(
    name = "actinf",
    version,
    about = "Active inference: generative models, free energy, planning"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Discrete (categorical POMDP) models.
    Pomdp {
        #[command(subcommand)]
        command: PomdpCommand,
    },
    /// Benchmarks (ours against the reference implementation, side by side).
    Bench {
        #[command(subcommand)]
        which: BenchCommand,
    },
}

#[derive(Subcommand)]
enum PomdpCommand {
    /// Replay observations and actions through a pymdp-style model; prints JSON.
    Replay {
        /// Replay file: {"model", "params", "observations", "actions"}.
        file: std::path::PathBuf,
    },
}

#[derive(Subcommand)]
enum BenchCommand {
    /// infer_states / infer_policies on the T-maze, a 5x5 grid (64 policies) and a
    /// 2x20-state model (729 policies), against jitted pymdp 1.0.4 where importable.
    Pomdp {
        /// Timed calls per model and call.
        #[arg(long, default_value_t = 200)]
        runs: usize,
        /// Directory of the bench models (default: the crate's tests/fixtures/bench).
        #[arg(long)]
        dir: Option<std::path::PathBuf>,
        /// pymdp bench script (default: the crate's scripts/bench_pymdp.py).
        #[arg(long)]
        script: Option<std::path::PathBuf>,
        /// Comma-separated subset of tmaze,grid5x5,random_2x20.
        #[arg(long, value_delimiter = ',')]
        models: Option<Vec<String>>,
        /// Do not run pymdp.
        #[arg(long)]
        no_pymdp: bool,
    },
}

fn run(cli: Cli) -> actinf::Result<()> {
    match cli.command {
        Command::Pomdp {
            command: PomdpCommand::Replay { file },
        } => {
            let v = actinf::planning::discrete::replay::run_replay(&file)?;
            use std::io::Write;
            // a closed pipe (e.g. `| head`) is not an error worth a panic
            let _ = writeln!(std::io::stdout().lock(), "{v}");
            Ok(())
        }
        Command::Bench { which } => match which {
            BenchCommand::Pomdp {
                runs,
                dir,
                script,
                models,
                no_pymdp,
            } => {
                use actinf::planning::discrete::bench::{BenchOptions, run_bench};
                let mut opts = BenchOptions {
                    runs,
                    with_pymdp: !no_pymdp,
                    ..BenchOptions::default()
                };
                if let Some(d) = dir {
                    opts.dir = d;
                }
                if let Some(s) = script {
                    opts.script = s;
                }
                if let Some(m) = models {
                    opts.models = m;
                }
                print!("{}", run_bench(&opts)?);
                Ok(())
            }
        },
    }
}

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
