//! The resolved world set-up every simulating command starts from: the robot, simulator and scene configs
//! (files or the embedded defaults, with their `--set` overrides) and the robot model they name.

use crate::config::{self, Overrides, RobotConfig, SceneConfig, SimConfig};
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

/// Resolved configs and the robot model they name.
#[derive(Debug, Clone)]
pub struct Setup {
    pub robot_cfg: RobotConfig,
    pub sim_cfg: SimConfig,
    pub scene: SceneConfig,
    pub model: Arc<RobotModel>,
}

impl Setup {
    /// Loads the robot config (`robot`, else configs/robot.toml, else the embedded copy), the simulator's
    /// likewise, the scene by name or file, each with its overrides in `sets`, and the robot's URDF.
    pub fn load(robot: Option<&Path>, sim: Option<&Path>, scene: &str, sets: &Overrides) -> anyhow::Result<Setup> {
        let robot_cfg = config::load::<RobotConfig>(robot, &sets.of("robot"))?.value;
        let sim_cfg = config::load::<SimConfig>(sim, &sets.of("sim"))?.value;
        let scene = load_scene(scene, &sets.of("scene"))?;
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
