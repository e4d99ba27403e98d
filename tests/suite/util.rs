//! Helpers: load the default configs, build a world with one robot.

use lure::config::{self, RobotConfig, SceneConfig, SimConfig};
use lure::robot::{self, RobotModel};
use lure::sim::{PhysicalParams, SimWorld};
use std::path::PathBuf;
use std::sync::Arc;

pub fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

pub struct Defaults {
    pub robot: RobotConfig,
    pub sim: SimConfig,
    pub model: Arc<RobotModel>,
}

pub fn defaults(robot_sets: &[&str], sim_sets: &[&str]) -> Defaults {
    let own = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
    let robot = config::load::<RobotConfig>(Some(&repo().join("configs/robot.toml")), &own(robot_sets)).unwrap().value;
    let sim = config::load::<SimConfig>(Some(&repo().join("configs/sim.toml")), &own(sim_sets)).unwrap().value;
    let model = Arc::new(robot::load(&robot).unwrap());
    Defaults { robot, sim, model }
}

pub fn world_with_robot(d: &Defaults, scene: &SceneConfig) -> SimWorld {
    let mut w = SimWorld::new(&d.sim, &d.robot, d.model.clone(), scene);
    let pose = w.spawn_pose([0.0, 0.0]);
    w.add_robot(pose, PhysicalParams::nominal(&d.robot));
    w
}

pub fn flat() -> SceneConfig {
    SceneConfig::default()
}

/// Steps `world` for `seconds`, holding the default pose, calling `f` after every step.
pub fn run(world: &mut SimWorld, seconds: f32, mut f: impl FnMut(&SimWorld)) {
    let steps = (seconds / world.dt_s()).round() as usize;
    for _ in 0..steps {
        world.step();
        f(world);
    }
}

/// `lure ARGS` run from the repository.
pub fn lure(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_lure")).args(args).current_dir(repo()).output().unwrap()
}

/// Its stderr, after checking it succeeded.
pub fn ok(o: &std::process::Output) -> String {
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(o.status.success(), "{err}");
    err
}
