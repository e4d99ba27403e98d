//! `lure train tracker` (PPO, [`crate::locomotion::train`]) and `lure train nav`.

use super::SetupArgs;
use crate::config::{self, TrackerTrainConfig};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Debug, clap::Subcommand)]
pub enum Train {
    /// Train the velocity tracker (PPO).
    Tracker(TrackerArgs),
    /// Train the navigation policy (LURE, DAgger, BC or GAIL) on luring sessions.
    Nav(super::train_nav::NavArgs),
}

#[derive(Debug, clap::Args)]
pub struct TrackerArgs {
    #[command(flatten)]
    pub setup: SetupArgs,
    /// Training config [default: configs/tracker.toml, else the embedded copy]; override keys with
    /// `--set tracker.KEY=VALUE` (e.g. `tracker.envs=16`).
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// The policy file (safetensors); `FILE.json` and `FILE.adam.safetensors` are written beside it. With
    /// `stages` in the config, the earlier stages' policies go beside it as `NAME.stage1.safetensors`, ...
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
    /// Continue from the checkpoints: finished stages are kept, the unfinished one continues.
    #[arg(long)]
    pub resume: bool,
    /// Start (the first stage) from this policy's weights (fine-tuning, e.g. with other reward weights)
    /// instead of seeded ones; the optimiser starts afresh and the record names the file.
    #[arg(long, value_name = "FILE", conflicts_with = "resume")]
    pub init: Option<PathBuf>,
}

pub fn run(t: Train) -> anyhow::Result<ExitCode> {
    let a = match t {
        Train::Tracker(a) => a,
        Train::Nav(a) => return super::train_nav::run(a),
    };
    let sets = a.setup.overrides(&["robot", "sim", "scene", "tracker"])?;
    let setup = a.setup.load(&sets)?;
    let cfg = config::load::<TrackerTrainConfig>(a.config.as_deref(), &sets.of("tracker"))?.value;
    crate::locomotion::train::train_tracker(&setup, &cfg, &a.out, a.init.as_deref(), a.resume)?;
    Ok(ExitCode::SUCCESS)
}
