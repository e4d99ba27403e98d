//! `lure bench deploy`: the deploy runtime's stages and its datagram -> joint targets path, timed.

use super::SetupArgs;
use crate::config::{self, DeployConfig, PlannerConfig};
use crate::deploy::bench::{BenchInputs, bench};
use crate::interaction::text::{CachedEncoder, EncoderSpec};
use crate::locomotion::policy::{TrackerChoice, tracker_factory};
use crate::nav::policy::NavPolicy;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Debug, clap::Args)]
pub struct DeployBenchArgs {
    #[command(flatten)]
    pub setup: SetupArgs,
    /// The navigation policy: a file or `shipped`.
    #[arg(long, value_name = "FILE|shipped", default_value = "shipped")]
    pub policy: String,
    /// The deploy config [default: configs/deploy.toml]; `--set deploy.KEY=VALUE`.
    #[arg(long = "deploy-config", value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// The tracker.
    #[arg(long, value_name = "FILE|trot|shipped", default_value = "shipped")]
    pub tracker: TrackerChoice,
    /// The text encoder (the policy's).
    #[arg(long, value_name = "SPEC", default_value = "minilm")]
    pub encoder: EncoderSpec,
    /// Control periods timed.
    #[arg(long, default_value_t = 10_000)]
    pub ticks: usize,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: DeployBenchArgs) -> anyhow::Result<ExitCode> {
    anyhow::ensure!((1..=10_000_000).contains(&a.ticks), "--ticks: expected 1 to 10000000");
    let sets = a.setup.overrides(&["robot", "sim", "scene", "deploy", "tracker"])?;
    let setup = a.setup.load(&sets)?;
    let cfg = config::load::<DeployConfig>(a.config.as_deref(), &sets.of("deploy"))?.value;
    let planner = config::load::<PlannerConfig>(None, &[])?.value;
    let path = crate::nav::policy::policy_file(&a.policy)?;
    let meta = NavPolicy::read_meta(&path)?;
    let policy = NavPolicy::load(&path, &meta.layout)?;
    let mut encoder = CachedEncoder::new(a.encoder.load()?);
    let mut tracker = tracker_factory(&a.tracker, &sets.of("tracker"), &setup.sim_cfg, &setup.model)()?;
    let mut inputs = BenchInputs {
        setup: &setup,
        cfg: &cfg,
        planner: &planner,
        policy: &policy,
        encoder: &mut encoder,
        tracker: tracker.as_mut(),
    };
    let report = bench(&mut inputs, a.ticks)?;
    if a.json {
        outln!("{}", serde_json::to_string_pretty(&report)?);
        return Ok(ExitCode::SUCCESS);
    }
    let stages: Vec<&str> = report.keys().filter_map(|k| k.strip_suffix("_p50_us")).collect();
    outln!("{:<24} {:>10} {:>10} {:>10}   ({} ticks, microseconds)", "stage", "p50", "p99", "max", a.ticks);
    for s in stages {
        let g = |q: &str| report.get(&format!("{s}_{q}_us")).copied().unwrap_or(f64::NAN);
        outln!("{s:<24} {:>10.1} {:>10.1} {:>10.1}", g("p50"), g("p99"), g("max"));
    }
    Ok(ExitCode::SUCCESS)
}
