//! `actinf bench <what>`: ours against the reference implementation, side by side.
use clap::Subcommand;

#[cfg(feature = "neural")]
mod imagegoal;
#[cfg(feature = "neural")]
mod neural;
#[cfg(feature = "neural")]
mod ssm;
use std::path::PathBuf;

mod explore;
mod octree;
mod pointgoal;
mod pomdp;

/// What to benchmark.
#[derive(Subcommand, Debug)]
pub enum BenchCommand {
    /// Paper 000's image-goal benchmark (Table I protocol) on unseen test apartments, with
    /// the map quality (wrong edges) of each map variant.
    #[cfg(feature = "neural")]
    Imagegoal(imagegoal::ImageGoalArgs),
    /// Paper 002's exploration: random, nearest-frontier and active-inference (information
    /// gain minus path cost) global policies on unseen apartments, coverage with 95 %
    /// intervals, large/small scenes, map IoU.
    Explore(explore::ExploreArgs),
    /// Octree scan insertion (paper 001's semantic map) against OctoMap's C++
    /// insertPointCloud on the same clouds (scripts/octomap/build.sh builds the reference).
    Octree(octree::OctreeArgs),
    /// Paper 001's point-goal navigation: A* on the semantic octree built online from depth
    /// against the shortest-path expert (success within 0.5 m, SPL, collisions).
    Pointgoal(pointgoal::PointGoalArgs),
    /// infer_states / infer_policies on the T-maze, a 5x5 grid (64 policies) and a
    /// 2x20-state model (729 policies), against jitted pymdp 1.0.4 where importable.
    Pomdp {
        /// Timed calls per model and call.
        #[arg(long, default_value_t = 200)]
        runs: usize,
        /// Directory of the bench models.
        #[arg(long, default_value = "tests/fixtures/bench")]
        dir: PathBuf,
        /// pymdp bench script.
        #[arg(long, default_value = "scripts/bench_pymdp.py")]
        script: PathBuf,
        /// Comma-separated subset of tmaze,grid5x5,random_2x20.
        #[arg(long, value_delimiter = ',')]
        models: Option<Vec<String>>,
        /// Do not run pymdp.
        #[arg(long)]
        no_pymdp: bool,
    },
    /// Neural substrate (conv encoder/decoder, LSTM, transposed-conv decoder, GRU) against
    /// PyTorch where importable.
    Neural {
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
    },
    /// Deep state-space model (shipped warehouse configuration): training frames/s against
    /// PyTorch where importable, posterior-step and G_low latency.
    Ssm {
        /// Timed training steps per round.
        #[arg(long, default_value_t = 5)]
        steps: usize,
        /// Rounds (ours then PyTorch's; best of the rounds is reported).
        #[arg(long, default_value_t = 2)]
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
    },
}

/// Runs the benchmark and returns its report (one line per workload).
pub fn run(cmd: BenchCommand) -> actinf::Result<String> {
    match cmd {
        BenchCommand::Pomdp {
            runs,
            dir,
            script,
            models,
            no_pymdp,
        } => {
            use pomdp::{BenchOptions, run_bench};
            let mut opts = BenchOptions {
                dir,
                runs,
                with_pymdp: !no_pymdp,
                script,
                ..BenchOptions::default()
            };
            if let Some(m) = models {
                opts.models = m;
            }
            run_bench(&opts).map(|r| r.to_string())
        }
        BenchCommand::Neural {
            reps,
            rounds,
            threads,
            no_torch,
            python,
        } => neural(reps, rounds, threads, no_torch, python),
        BenchCommand::Ssm {
            steps,
            rounds,
            threads,
            no_torch,
            python,
        } => ssm(steps, rounds, threads, no_torch, python),
        #[cfg(feature = "neural")]
        BenchCommand::Imagegoal(a) => imagegoal::run(&a),
        BenchCommand::Explore(a) => explore::run(&a),
        BenchCommand::Octree(a) => octree::run(&a),
        BenchCommand::Pointgoal(a) => pointgoal::run(&a),
    }
}

#[cfg(feature = "neural")]
fn neural(
    reps: usize,
    rounds: usize,
    threads: usize,
    no_torch: bool,
    python: String,
) -> actinf::Result<String> {
    use self::neural::{BenchOptions, bench_neural};
    let opts = BenchOptions {
        reps,
        rounds,
        threads,
        python: (!no_torch).then_some(python),
        ..BenchOptions::default()
    };
    let r = bench_neural(&opts)?;
    let mut out = format!(
        "# actinf bench neural ({threads} threads; {})\n",
        r.torch_note
    );
    for l in &r.lines {
        out.push_str(&format!("{l}\n"));
    }
    Ok(out)
}

#[cfg(not(feature = "neural"))]
fn neural(_: usize, _: usize, _: usize, _: bool, _: String) -> actinf::Result<String> {
    Err(actinf::Error::Config(
        "built without the `neural` feature".into(),
    ))
}

#[cfg(feature = "neural")]
fn ssm(
    steps: usize,
    rounds: usize,
    threads: usize,
    no_torch: bool,
    python: String,
) -> actinf::Result<String> {
    use self::ssm::{SsmBenchOptions, bench_ssm};
    bench_ssm(&SsmBenchOptions {
        steps,
        rounds,
        threads,
        python: (!no_torch).then_some(python),
        ..SsmBenchOptions::default()
    })
}

#[cfg(not(feature = "neural"))]
fn ssm(_: usize, _: usize, _: usize, _: bool, _: String) -> actinf::Result<String> {
    Err(actinf::Error::Config(
        "built without the `neural` feature".into(),
    ))
}
