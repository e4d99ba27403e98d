//! What several commands share: choosing the robot, simulator and scene configs, and the one override flag.

use crate::config::Overrides;
use crate::sim::Setup;
use std::path::PathBuf;

/// Config selection shared by simulation commands.
#[derive(Debug, Clone, clap::Args)]
pub struct SetupArgs {
    /// Robot config file [default: configs/robot.toml, else the embedded copy].
    #[arg(long, value_name = "FILE")]
    pub robot: Option<PathBuf>,
    /// Simulator config file [default: configs/sim.toml, else the embedded copy].
    #[arg(long = "sim-config", value_name = "FILE")]
    pub sim: Option<PathBuf>,
    /// Scene: a name under configs/scenes/ (flat, obstacles, box) or a TOML file.
    #[arg(long, value_name = "NAME|FILE", default_value = "flat")]
    pub scene: String,
    /// Override a config value (repeatable), the config named first: `robot.pd.kp_nm_per_rad=30`,
    /// `sim.solver_iterations=2`, `scene.ground.friction=0.8`, `nav.seed=2`, `tracker.envs=16` (training) or
    /// a learned tracker's run-time option (`tracker.prior_terrain_margin_m=0.05`), `mocap.up_axis="y"`,
    /// `synthetic.rod_lead_m.jump-over=0.9`. `lure config show NAME` lists a config's keys.
    #[arg(long = "set", value_name = "CONFIG.KEY=VALUE")]
    pub sets: Vec<String>,
}

impl SetupArgs {
    /// The `--set` values split by config, for a command that reads the configs `reads`.
    pub fn overrides(&self, reads: &[&'static str]) -> anyhow::Result<Overrides> {
        Ok(Overrides::parse(&self.sets, reads)?)
    }

    /// The robot, simulator and scene set-up, with `sets`' overrides.
    pub fn load(&self, sets: &Overrides) -> anyhow::Result<Setup> {
        Setup::load(self.robot.as_deref(), self.sim.as_deref(), &self.scene, sets)
    }
}

/// This process's command line (after the program) without `flags` (each with whether it takes a value, as
/// `--flag VALUE` or `--flag=VALUE`): what a `--ray` driver passes on to the jobs it submits.
pub fn args_without(flags: &[(&str, bool)]) -> Vec<String> {
    let mut rest = Vec::new();
    let mut args = std::env::args().skip(1);
    while let Some(x) = args.next() {
        let flag = x.split('=').next().unwrap_or("");
        match flags.iter().find(|(f, _)| *f == flag) {
            Some((_, true)) if !x.contains('=') => {
                args.next();
            }
            Some(_) => {}
            None => rest.push(x),
        }
    }
    rest
}

/// A `--ray` job's shell command: in `cwd`, with `threads` threads, `exe` and `args`.
pub fn ray_entrypoint(cwd: &std::path::Path, threads: usize, exe: &std::path::Path, args: &[String]) -> String {
    let mut cmd = vec![exe.display().to_string()];
    cmd.extend(args.iter().cloned());
    format!(
        "cd {} && RAYON_NUM_THREADS={threads} {}",
        crate::cluster::shell_words(&[cwd.display().to_string()]),
        crate::cluster::shell_words(&cmd)
    )
}

/// How a `--ray` run splits its work (`lure eval nav`, `lure train nav`).
#[derive(Debug, Clone, clap::Args)]
pub struct RayJobs {
    /// Shards (jobs; per round when training) for `--ray`.
    #[arg(long, default_value_t = 2, requires = "ray")]
    pub shards: usize,
    /// CPUs each shard reserves on the cluster (and its threads).
    #[arg(long, default_value_t = 1, requires = "ray")]
    pub shard_cpus: usize,
    /// Resubmissions of a failed shard before giving up.
    #[arg(long, default_value_t = 2, requires = "ray")]
    pub retries: u32,
}

impl RayJobs {
    /// Their flags, each with whether it takes a value: the driver's own, not passed on to the jobs.
    pub const FLAGS: [(&'static str, bool); 4] =
        [("--ray", true), ("--shards", true), ("--shard-cpus", true), ("--retries", true)];

    pub fn check(&self) -> anyhow::Result<()> {
        anyhow::ensure!((1..=10_000).contains(&self.shards), "--shards: expected 1 to 10000, got {}", self.shards);
        anyhow::ensure!(
            (1..=1024).contains(&self.shard_cpus),
            "--shard-cpus: expected 1 to 1024, got {}",
            self.shard_cpus
        );
        Ok(())
    }
}
