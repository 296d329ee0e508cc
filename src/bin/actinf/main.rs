//! Command-line front end of actinf.
use clap::{Parser, Subcommand};
use std::io::Write;
use std::process::ExitCode;

mod bench;
#[cfg(feature = "neural")]
mod demo;
mod map;
mod replay;
#[cfg(feature = "neural")]
mod train_ans;
#[cfg(feature = "neural")]
mod train_fsim;
#[cfg(feature = "neural")]
mod train_fvo;
#[cfg(feature = "neural")]
mod train_policy;
#[cfg(feature = "neural")]
mod train_seg;
#[cfg(feature = "neural")]
mod train_ssm;
#[cfg(feature = "neural")]
mod train_velocity;
mod world;

/// actinf: active inference, from tabular POMDPs to robot navigation.
///
/// With no subcommand, runs the hierarchical navigation demo (`actinf demo`).
#[derive(Parser, Debug)]
#[command(name = "actinf", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// The hierarchical active-inference demo of paper 003 in the warehouse
    /// (mapping drive, ablations, image-goal navigation, report).
    #[cfg(feature = "neural")]
    Demo(demo::DemoArgs),
    /// Map-building diagnostics on the demo's mapping drive: dead-reckoning drift, per-node
    /// error and the wrong re-localisations of the maps built without scan alignment.
    #[cfg(feature = "neural")]
    DemoLab {
        /// Frames of the mapping drive.
        #[arg(long, default_value_t = 9000)]
        frames: usize,
    },
    /// Discrete (categorical POMDP) models.
    Pomdp {
        #[command(subcommand)]
        command: PomdpCommand,
    },
    /// Simulated indoor worlds: record datasets, render views, export scenes.
    World(world::WorldArgs),
    /// Metric maps (paper 001): OctoMap-compatible semantic octrees from RGB-D sequences.
    Map {
        #[command(subcommand)]
        which: map::MapCommand,
    },
    /// Train learned models.
    #[cfg(feature = "neural")]
    Train {
        #[command(subcommand)]
        which: TrainCommand,
    },
    /// Benchmarks, side by side with the reference implementations.
    Bench {
        #[command(subcommand)]
        which: bench::BenchCommand,
    },
}

#[cfg(feature = "neural")]
#[derive(Subcommand, Debug)]
enum TrainCommand {
    /// The deep state-space model (paper 003, eq. 13) on TUM-layout sequences.
    Ssm(train_ssm::TrainSsmArgs),
    /// Paper 000's place embedding F_sim on view pairs of the training apartments, with a
    /// held-out report (same/different similarity, ROC AUC, precision at s_th).
    Fsim(train_fsim::TrainFsimArgs),
    /// Paper 000's visual odometry F_vo on consecutive frames of expert drives, with its
    /// drift on held-out drives beside the wheel odometry and the scan matcher.
    Fvo(train_fvo::TrainFvoArgs),
    /// Paper 000's learned image-goal policies (TMFT, LSTM, reactive) by behaviour cloning
    /// from the shortest-path expert, with a held-out imitation report.
    Policy(train_policy::TrainPolicyArgs),
    /// Paper 001's end-to-end velocity regressor (EfficientNet-B2 layout + RESB) on expert
    /// drives in the room, with MSE/MAE curves on held-out drives (PNG) and point-goal rows.
    Velocity(train_velocity::TrainVelocityArgs),
    /// Paper 001's semantic segmentation network on augmented frames of the training
    /// apartments and the 7×7 m room, with held-out pixel accuracy, mIoU and the voxel
    /// label accuracy of the map built from its labels.
    Seg(train_seg::TrainSegArgs),
    /// Paper 002's neural mapper (Active Neural SLAM's, with NAVS's switchable CBAM) on
    /// RGB frames of the training apartments against their depth's geometric projection,
    /// with held-out obstacle/explored IoU and F1.
    #[command(name = "ans-mapper")]
    AnsMapper(train_ans::TrainAnsArgs),
}

#[derive(Subcommand, Debug)]
enum PomdpCommand {
    /// Replay observations and actions through a pymdp-style model; prints JSON.
    Replay {
        /// Replay file: {"model", "params", "observations", "actions"}.
        file: std::path::PathBuf,
    },
}

fn run(cli: Cli) -> actinf::Result<String> {
    #[cfg(feature = "neural")]
    let command = cli
        .command
        .unwrap_or_else(|| Command::Demo(demo::DemoArgs::default()));
    #[cfg(not(feature = "neural"))]
    let Some(command) = cli.command else {
        return Err(actinf::Error::Config(
            "no subcommand: the demo needs the `neural` feature (see --help)".into(),
        ));
    };
    match command {
        #[cfg(feature = "neural")]
        Command::Demo(a) => demo::run(&a),
        #[cfg(feature = "neural")]
        Command::DemoLab { frames } => demo::lab::run(frames),
        Command::Pomdp {
            command: PomdpCommand::Replay { file },
        } => replay::run_replay(&file).map(|v| v.to_string()),
        Command::World(args) => world::run(&args).map(|r| r.to_string()),
        Command::Map { which } => map::run(&which),
        #[cfg(feature = "neural")]
        Command::Train {
            which: TrainCommand::Ssm(a),
        } => train_ssm::run(&a),
        #[cfg(feature = "neural")]
        Command::Train {
            which: TrainCommand::Fsim(a),
        } => train_fsim::run(&a),
        #[cfg(feature = "neural")]
        Command::Train {
            which: TrainCommand::Fvo(a),
        } => train_fvo::run(&a),
        #[cfg(feature = "neural")]
        Command::Train {
            which: TrainCommand::Policy(a),
        } => train_policy::run(&a),
        #[cfg(feature = "neural")]
        Command::Train {
            which: TrainCommand::Velocity(a),
        } => train_velocity::run(&a),
        #[cfg(feature = "neural")]
        Command::Train {
            which: TrainCommand::Seg(a),
        } => train_seg::run(&a),
        #[cfg(feature = "neural")]
        Command::Train {
            which: TrainCommand::AnsMapper(a),
        } => train_ans::run(&a),
        Command::Bench { which } => bench::run(which),
    }
}

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(report) => {
            // A closed pipe (e.g. `| head`) is not worth a panic.
            let _ = writeln!(std::io::stdout().lock(), "{}", report.trim_end());
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
