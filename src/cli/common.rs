//! What several commands share: choosing and overriding the robot, simulator and scene configs.

use crate::config::{self, RobotConfig, SceneConfig, SimConfig};
use crate::robot::{self, RobotModel};
use anyhow::Context;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Embedded copies of the named scenes under `configs/scenes/`.
const EMBEDDED_SCENES: &[(&str, &str)] = &[
    ("flat", include_str!("../../configs/scenes/flat.toml")),
    ("obstacles", include_str!("../../configs/scenes/obstacles.toml")),
    ("box", include_str!("../../configs/scenes/box.toml")),
];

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
    /// Override a config value: `robot.pd.kp_nm_per_rad=30`, `sim.solver_iterations=2`, `scene.ground.friction=0.8`.
    #[arg(long = "set", value_name = "CONFIG.KEY=VALUE")]
    pub sets: Vec<String>,
}

/// Resolved configs and the robot model they name.
#[derive(Debug, Clone)]
pub struct Setup {
    pub robot_cfg: RobotConfig,
    pub sim_cfg: SimConfig,
    pub scene: SceneConfig,
    pub model: Arc<RobotModel>,
}

impl SetupArgs {
    /// The `--set` values meant for config `name`, with the prefix removed.
    fn sets_for(&self, name: &str) -> anyhow::Result<Vec<String>> {
        let mut out = Vec::new();
        for s in &self.sets {
            let Some((prefix, rest)) = s.split_once('.') else {
                anyhow::bail!("--set `{s}`: expected CONFIG.KEY=VALUE with CONFIG one of robot, sim, scene");
            };
            if !["robot", "sim", "scene"].contains(&prefix) {
                anyhow::bail!("--set `{s}`: unknown config `{prefix}` (robot, sim, scene)");
            }
            if prefix == name {
                out.push(rest.to_string());
            }
        }
        Ok(out)
    }

    pub fn load(&self) -> anyhow::Result<Setup> {
        let robot_cfg = config::load::<RobotConfig>(self.robot.as_deref(), &self.sets_for("robot")?)?.value;
        let sim_cfg = config::load::<SimConfig>(self.sim.as_deref(), &self.sets_for("sim")?)?.value;
        let scene = load_scene(&self.scene, &self.sets_for("scene")?)?;
        let model = robot::load(&robot_cfg).with_context(|| format!("loading robot {}", robot_cfg.urdf.display()))?;
        for w in &model.warnings {
            eprintln!("warning: {w}");
        }
        Ok(Setup { robot_cfg, sim_cfg, scene, model: Arc::new(model) })
    }
}

/// Loads a scene by name (configs/scenes/NAME.toml, else the embedded copy) or by file path.
pub fn load_scene(name_or_path: &str, sets: &[String]) -> anyhow::Result<SceneConfig> {
    let as_path = Path::new(name_or_path);
    if as_path.extension().is_some_and(|e| e == "toml") || as_path.is_file() {
        return Ok(config::load::<SceneConfig>(Some(as_path), sets)?.value);
    }
    let local = PathBuf::from(format!("configs/scenes/{name_or_path}.toml"));
    if local.is_file() {
        return Ok(config::load::<SceneConfig>(Some(&local), sets)?.value);
    }
    let Some((_, text)) = EMBEDDED_SCENES.iter().find(|(n, _)| *n == name_or_path) else {
        let known: Vec<&str> = EMBEDDED_SCENES.iter().map(|(n, _)| *n).collect();
        anyhow::bail!("unknown scene `{name_or_path}`: give a TOML file or one of {}", known.join(", "));
    };
    let origin = format!("configs/scenes/{name_or_path}.toml (embedded default)");
    Ok(config::parse_str::<SceneConfig>(text, &origin, sets)?)
}
