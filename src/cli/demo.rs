//! `lure demo`: the whole pipeline at small scale on the embedded default, in minutes: synthetic luring
//! sessions, the navigation policy trained by BC, GAIL, DAgger and LURE, the paper's evaluation of each, the
//! table printed and the report (markdown, JSON, bar chart) written.

use super::{Cli, run_with};
use clap::Parser;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Where everything goes: sessions/, policies/, report/.
    #[arg(long, default_value = "target/demo")]
    pub out: PathBuf,
    /// Synthetic episodes per scenario.
    #[arg(long, default_value_t = 6)]
    pub episodes: usize,
    /// DAgger rounds.
    #[arg(long, default_value_t = 3)]
    pub rounds: usize,
    /// Robots per training episode in a DAgger round (configs/nav.toml: 6).
    #[arg(long, default_value_t = 2)]
    pub train_robots: usize,
    /// Robots per episode and scale in the evaluation.
    #[arg(long, default_value_t = 2)]
    pub robots: usize,
    /// The robots' tracker: a file, or `trot` [default: the shipped learned tracker].
    #[arg(long)]
    pub tracker: Option<String>,
}

fn step(args: &[&str]) -> anyhow::Result<()> {
    eprintln!("\n$ lure {}", args.join(" "));
    let cli = Cli::try_parse_from(std::iter::once("lure").chain(args.iter().copied()))?;
    let code = run_with(cli)?;
    anyhow::ensure!(code == ExitCode::SUCCESS, "`lure {}` failed", args.join(" "));
    Ok(())
}

pub fn run(a: Args) -> anyhow::Result<ExitCode> {
    let t0 = Instant::now();
    let out = a.out.display().to_string();
    let sessions = format!("{out}/sessions");
    let episodes = a.episodes.to_string();
    step(&[
        "collect",
        "--synthetic",
        "--scenario",
        "all",
        "--subject",
        "1",
        "--episodes",
        &episodes,
        "--quiet",
        "--out",
        &sessions,
    ])?;
    let rounds = format!("nav.dagger_iterations={}", a.rounds);
    let train_robots = format!("nav.robots_per_episode={}", a.train_robots);
    let robots = a.robots.to_string();
    let mut tracker: Vec<&str> = Vec::new();
    if let Some(t) = &a.tracker {
        tracker = vec!["--tracker", t];
    }
    for method in ["bc", "gail", "dagger", "lure"] {
        let policy = format!("{out}/policies/{method}.safetensors");
        let mut args = vec![
            "train",
            "nav",
            "--method",
            method,
            "--data",
            &sessions,
            "--out",
            &policy,
            "--set",
            &rounds,
            "--set",
            &train_robots,
        ];
        args.extend(&tracker);
        step(&args)?;
        let report = format!("{out}/report");
        let mut args = vec![
            "eval",
            "nav",
            "--policy",
            &policy,
            "--data",
            &sessions,
            "--robots",
            &robots,
            "--report",
            &report,
            "--set",
            "nav.eval_scales=[0.9, 1.0, 1.1]",
        ];
        args.extend(&tracker);
        step(&args)?;
    }
    eprintln!(
        "\ndemo done in {:.0} s: sessions in {sessions}, policies in {out}/policies, report in {out}/report/report.md",
        t0.elapsed().as_secs_f64()
    );
    if let Ok(md) = std::fs::read_to_string(format!("{out}/report/report.md")) {
        outln!("{md}");
    }
    Ok(ExitCode::SUCCESS)
}
