//! `lure config`: print resolved configs.

use crate::config;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Debug, clap::Subcommand)]
pub enum ConfigCmd {
    /// Print a config resolved: defaults, the file, then `--set` overrides.
    Show(ShowArgs),
}

#[derive(Debug, clap::Args)]
pub struct ShowArgs {
    /// Which config: robot, sim, scene, planner, tracker, mocap, nav or synthetic. Without it, all of them.
    pub name: Option<String>,
    /// Read this file instead of the default one.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Override a value, the config named first as everywhere: `robot.pd.kp_nm_per_rad=30`.
    #[arg(long = "set", value_name = "CONFIG.KEY=VALUE")]
    pub sets: Vec<String>,
}

pub fn run(c: ConfigCmd) -> anyhow::Result<ExitCode> {
    let ConfigCmd::Show(a) = c;
    let names: Vec<String> = match &a.name {
        Some(n) => vec![n.clone()],
        None => {
            anyhow::ensure!(a.config.is_none() && a.sets.is_empty(), "--config and --set need a config NAME");
            config::KNOWN.iter().map(|(n, _)| n.to_string()).collect()
        }
    };
    for name in names {
        let known = config::KNOWN.iter().map(|(n, _)| *n).find(|n| *n == name);
        let sets = match known {
            Some(n) => config::Overrides::parse(&a.sets, &[n])?.of(n),
            None => a.sets.clone(),
        };
        let (source, text) = config::show(&name, a.config.as_deref(), &sets)?;
        outln!("# {name}: {source}\n{text}");
    }
    Ok(ExitCode::SUCCESS)
}
