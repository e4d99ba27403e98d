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
