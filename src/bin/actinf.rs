//! Command-line front end of actinf.
use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(
    name = "actinf",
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
}

#[derive(Subcommand)]
enum PomdpCommand {
    /// Replay observations and actions through a pymdp-style model; prints JSON.
    Replay {
        /// Replay file: {"model", "params", "observations", "actions"}.
        file: std::path::PathBuf,
    },
}

fn main() {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Pomdp {
            command: PomdpCommand::Replay { file },
        } => {
            actinf::planning::discrete::replay::run_replay(&file).map(|v| {
                use std::io::Write;
                // a closed pipe (e.g. `| head`) is not an error worth a panic
                let _ = writeln!(std::io::stdout().lock(), "{v}");
            })
        }
    };
    if let Err(e) = result {
        eprintln!("error: {e}");
        std::process::exit(1);
    }
}
