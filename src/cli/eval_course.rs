//! `lure eval course`: the multi-obstacle course (paper V-F), five laps in a row through `lure deploy --robot
//! sim`, a synthetic person commanding in real time over NatNet and verbal UDP; the laps judged, drawn and
//! reported (`DIR/course.json`, `course.svg`, the run's MCAP `course.mcap`).

use crate::config::{self, CourseConfig};
use crate::eval::course::{RunSpec, run as run_course};
use anyhow::Context;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Debug, clap::Args)]
pub struct CourseArgs {
    /// Where the run goes: its log, the scene and mapping deploy read, course.json and course.svg.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// The course [default: configs/course.toml, else the embedded copy]; `--set course.KEY=VALUE`.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Laps in a row [default: the config's, 5].
    #[arg(long)]
    pub laps: Option<u32>,
    /// The navigation policy deploy runs.
    #[arg(long, value_name = "FILE|shipped", default_value = "shipped")]
    pub policy: String,
    /// The velocity tracker deploy runs.
    #[arg(long, value_name = "FILE|trot|shipped", default_value = "shipped")]
    pub tracker: String,
    /// `course.KEY=VALUE` for the course; anything else (`deploy.`, `tracker.`, `robot.` ...) is passed to
    /// `lure deploy`.
    #[arg(long = "set", value_name = "CONFIG.KEY=VALUE")]
    pub sets: Vec<String>,
    /// The person's keypoint jitter.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Print the report as JSON.
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: CourseArgs) -> anyhow::Result<ExitCode> {
    let (ours, theirs): (Vec<String>, Vec<String>) = a.sets.iter().cloned().partition(|s| s.starts_with("course."));
    let ours: Vec<String> = ours.iter().map(|s| s.trim_start_matches("course.").to_string()).collect();
    let mut cfg = config::load::<CourseConfig>(a.config.as_deref(), &ours)?.value;
    if let Some(l) = a.laps {
        anyhow::ensure!((1..=100).contains(&l), "--laps: expected 1 to 100, got {l}");
        cfg.laps = l;
    }
    let exe = std::env::current_exe().context("finding the lure executable")?;
    let mut deploy_args = vec!["--policy".to_string(), a.policy.clone(), "--tracker".into(), a.tracker.clone()];
    deploy_args.extend(theirs.iter().flat_map(|s| ["--set".to_string(), s.clone()]));
    let r = run_course(&RunSpec { exe: &exe, cfg: &cfg, out: &a.out, deploy_args, seed: a.seed })?;
    if a.json {
        outln!("{}", serde_json::to_string_pretty(&r)?);
    } else {
        outln!("laps in a row: {} of {} ({} done)", r.laps_in_a_row, r.laps, r.laps_completed);
        for (sc, ok, n) in &r.segments {
            outln!("  {sc:<10} {ok}/{n}");
        }
        for l in &r.per_lap {
            outln!("lap {}: {}", l.lap, if l.success { "done" } else { "not done" });
            for s in &l.segments {
                outln!(
                    "  {:7.1} s {:<10} {}{}: {}",
                    s.said_at_s,
                    s.scenario,
                    if s.success { "ok" } else { "FAILED" },
                    if s.timed_out { " (timed out)" } else { "" },
                    s.detail
                );
            }
        }
        outln!(
            "{:.0} s; {} control overruns; {} (log), {} (plot)",
            r.wall_s,
            r.overruns.map_or("?".into(), |o| o.to_string()),
            r.log.display(),
            a.out.join("course.svg").display()
        );
    }
    Ok(ExitCode::SUCCESS)
}
