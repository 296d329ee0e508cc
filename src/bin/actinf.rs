//! Command-line front end of actinf.
use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// actinf: active inference, from tabular POMDPs to robot navigation.
#[derive(Parser, Debug)]
#[command(name = "actinf", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Commands,
}

#[derive(Subcommand, Debug)]
enum Commands {
    /// Simulated indoor worlds: record datasets, render views, export scenes.
    World(actinf::world::cli::WorldArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match &cli.command {
        Commands::World(args) => actinf::world::cli::run(args),
    };
    match result {
        Ok(report) => {
            println!("{report}");
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
