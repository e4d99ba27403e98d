//! The command line: one file per subcommand, each an `Args` struct (its doc comments are `--help`)
//! and a `run()`.

/// `println!` that returns a closed pipe as an error (`lure inspect DIR | head`), which `main` ends quietly
/// with success, as ripgrep does, instead of panicking.
macro_rules! outln {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        writeln!(std::io::stdout(), $($arg)*)?
    }};
}

mod bench;
mod bench_deploy;
mod bench_estimator;
mod bench_speech;
mod bench_text;
mod collect;
mod common;
mod config;
mod demo;
mod deploy;
mod eval;
mod eval_course;
mod eval_nav;
mod inspect;
mod nav_common;
mod report;
mod sim;
mod train;
mod train_nav;
mod transcribe;

pub use common::SetupArgs;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// lure: teach a quadruped agile navigation by luring, then command it by gesture and speech.
#[derive(Debug, Parser)]
#[command(name = "lure", version, about, propagate_version = true)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// The whole pipeline at small scale: synthetic sessions, BC / GAIL / DAgger / LURE training, evaluation, report;
    /// the shipped policy beside them, and a live `deploy --robot sim` run.
    Demo(demo::Args),
    /// Run a scene headless with a scripted stand-then-trot pattern and print a summary (checks a URDF).
    Sim(sim::Args),
    /// Benchmarks.
    #[command(subcommand)]
    Bench(bench::Bench),
    /// Training.
    #[command(subcommand)]
    Train(train::Train),
    /// Evaluation protocols.
    #[command(subcommand)]
    Eval(eval::Eval),
    /// Record a luring session: live from NatNet motion capture and verbal commands, or synthetic.
    Collect(collect::Args),
    /// What is in a log or a directory of logs: topics, rates, gaps, time and episodes per scenario.
    Inspect(inspect::Args),
    /// The runtime next to the robot: live mocap and verbal commands in, goals, velocity commands and joint
    /// targets out (to the real-time simulator, or a dry run).
    Deploy(deploy::Args),
    /// A recording through the speech path (Silero VAD, Whisper): what was said, when, how surely.
    Transcribe(transcribe::Args),
    /// The paper's experiments regenerated, ours beside its figures.
    #[command(subcommand)]
    Report(report::Report),
    /// Show resolved configs.
    #[command(subcommand)]
    Config(config::ConfigCmd),
}

/// Parses the process arguments and runs the command.
pub fn run() -> anyhow::Result<ExitCode> {
    crate::nn::set_thread_counts_unless_set();
    run_with(Cli::parse())
}

/// Runs a parsed command line.
pub fn run_with(cli: Cli) -> anyhow::Result<ExitCode> {
    match cli.command {
        Command::Demo(a) => demo::run(a),
        Command::Sim(a) => sim::run(a),
        Command::Bench(b) => bench::run(b),
        Command::Config(c) => config::run(c),
        Command::Inspect(a) => inspect::run(a),
        Command::Collect(a) => collect::run(a),
        Command::Deploy(a) => deploy::run(a),
        Command::Eval(e) => eval::run(e),
        Command::Train(t) => train::run(t),
        Command::Transcribe(a) => transcribe::run(a),
        Command::Report(r) => report::run(r),
    }
}
