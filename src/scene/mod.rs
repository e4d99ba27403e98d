//! Scene reconstruction: a session log becomes a [`Scene`] (terrain and obstacles for the simulator, and
//! per episode the timeline of commands and gestures, the target goal g*(t) and the recorded robot
//! trajectory), split into episodes at each verbal "stop" (paper V-C), replayable in the simulator.

pub mod heightmap;
pub mod scaling;

use crate::config::{RobotConfig, SceneConfig, SimConfig};
use crate::geom::{Pose, Quat, Vec3};
use crate::log::{HumanMsg, MarkerKind, ObstacleMsg, Session};
use crate::robot::RobotModel;
use crate::scenario::Scenario;
use crate::sim::{NUM_JOINTS, PhysicalParams, SimWorld};
use anyhow::Context;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// One episode: from the session start or a "stop" to the next "stop" (included) or the end.
#[derive(Debug, Clone)]
pub struct Episode {
    pub index: usize,
    pub scenario: Scenario,
    pub start_ns: u64,
    pub end_ns: u64,
    /// The robot's recorded base pose and joints at the start.
    pub start_pose: Pose,
    pub start_joints_rad: Option<[f32; NUM_JOINTS]>,
    /// Verbal commands issued during the episode: (time, text).
    pub commands: Vec<(u64, String)>,
    /// Keypoints over time.
    pub gestures: Vec<(u64, HumanMsg)>,
    /// The target goal g*(t) from the teaching rod (tracked frames only), world frame.
    pub goals: Vec<(u64, Vec3)>,
    /// The recorded base position over time.
    pub trajectory: Vec<(u64, Vec3)>,
    /// The recorded robot states (pose, velocities, joints) over time.
    pub states: Vec<(u64, crate::log::RobotStateMsg)>,
}

impl Episode {
    pub fn duration_s(&self) -> f64 {
        self.end_ns.saturating_sub(self.start_ns) as f64 * 1e-9
    }
}

/// A reconstructed session.
#[derive(Debug, Clone)]
pub struct Scene {
    pub subject: String,
    /// The terrain: obstacles and distractors as simulator obstacles on flat ground.
    pub terrain: SceneConfig,
    pub obstacles: Vec<ObstacleMsg>,
    pub episodes: Vec<Episode>,
}

/// Whether a verbal command is a "stop": its first word, lower-cased and stripped of punctuation.
pub fn is_stop(text: &str) -> bool {
    text.split_whitespace()
        .next()
        .map(|w| w.trim_matches(|c: char| !c.is_alphanumeric()).eq_ignore_ascii_case("stop"))
        .unwrap_or(false)
}

fn slice<T: Clone>(v: &[(u64, T)], t0: u64, t1: u64) -> Vec<(u64, T)> {
    let a = v.partition_point(|(t, _)| *t < t0);
    let b = v.partition_point(|(t, _)| *t <= t1);
    v[a..b.max(a)].to_vec()
}

/// The scenario in force at `t` (an episode's first command): the latest scenario-start marker at or before
/// it, else the session's first. A name that is not a scenario, or none at all, is an error naming the log.
fn scenario_at(session: &Session, t: u64) -> anyhow::Result<Scenario> {
    let name = session
        .markers
        .iter()
        .take_while(|(mt, _)| *mt <= t)
        .filter(|(_, m)| m.kind == MarkerKind::ScenarioStart)
        .last()
        .map(|(_, m)| m.scenario.clone())
        .or_else(|| session.info.scenarios.first().cloned());
    let Some(name) = name else {
        anyhow::bail!(
            "{}: no scenario for the episode at {:.3} s (no /lure/markers scenario start and no scenario in the session info)",
            session.path.display(),
            t as f64 * 1e-9
        );
    };
    name.parse().map_err(|e| anyhow::anyhow!("{}: /lure/markers: {e}", session.path.display()))
}

/// Rebuilds a session's scene and splits it into episodes.
pub fn reconstruct(session: &Session) -> anyhow::Result<Scene> {
    let (first, last) = session.span_ns();
    let obstacles = session.obstacles.first().map(|(_, o)| o.obstacles.clone()).unwrap_or_default();
    let terrain = SceneConfig {
        name: format!("{} {}", session.info.subject, session.path.display()),
        obstacles: obstacles.iter().map(|o| o.shape.clone()).collect(),
        ..SceneConfig::default()
    };
    // A session that names no scenario at all (a `lure deploy` run) is not a demonstration: no episodes.
    let demonstrates =
        !session.info.scenarios.is_empty() || session.markers.iter().any(|(_, m)| m.kind == MarkerKind::ScenarioStart);
    if !demonstrates {
        return Ok(Scene { subject: session.info.subject.clone(), terrain, obstacles, episodes: Vec::new() });
    }
    let mut cuts = vec![first];
    cuts.extend(session.verbal.iter().filter(|(_, v)| is_stop(&v.text)).map(|(t, _)| *t));
    cuts.push(last);
    cuts.dedup();
    let mut episodes = Vec::new();
    for w in cuts.windows(2) {
        let (t0, t1) = (w[0], w[1]);
        // Each episode owns its closing "stop"; the next starts just after it.
        let start = if t0 == first { t0 } else { t0 + 1 };
        let robot = slice(&session.robot, start, t1);
        let Some((_, s0)) = robot.first() else { continue };
        // Nothing was said (the tail after the last "stop"): not an episode.
        if t1 <= start || !session.verbal.iter().any(|(t, _)| (start..=t1).contains(t)) {
            continue;
        }
        let [x, y, z, qw] =
            [s0.orientation_xyzw[0], s0.orientation_xyzw[1], s0.orientation_xyzw[2], s0.orientation_xyzw[3]];
        let start_pose = Pose::from_parts(Vec3::from_array(s0.position_m), Quat::from_xyzw(x, y, z, qw).normalize());
        let start_joints_rad = <[f32; NUM_JOINTS]>::try_from(s0.joint_positions_rad.as_slice()).ok();
        let first_command = session.verbal.iter().map(|(t, _)| *t).find(|t| *t >= start).unwrap_or(start);
        episodes.push(Episode {
            index: episodes.len(),
            scenario: scenario_at(session, first_command)?,
            start_ns: start,
            end_ns: t1,
            start_pose,
            start_joints_rad,
            commands: slice(&session.verbal, start, t1).into_iter().map(|(t, v)| (t, v.text)).collect(),
            gestures: slice(&session.human, start, t1),
            goals: slice(&session.rod, start, t1)
                .into_iter()
                .filter(|(_, r)| r.tracked)
                .map(|(t, r)| (t, Vec3::from_array(r.goal_m)))
                .collect(),
            trajectory: robot.iter().map(|(t, s)| (*t, Vec3::from_array(s.position_m))).collect(),
            states: robot,
        });
    }
    Ok(Scene { subject: session.info.subject.clone(), terrain, obstacles, episodes })
}

/// Every session under `dir` of the given subjects (all when empty), reconstructed, in path order.
pub fn load_dir(dir: &Path, subjects: &[String]) -> anyhow::Result<Vec<(PathBuf, Scene)>> {
    anyhow::ensure!(
        dir.is_dir(),
        "--data {}: no such directory (make the default data set with `lure collect --synthetic --dataset --out {}`)",
        dir.display(),
        dir.display()
    );
    let files = crate::log::find_logs(dir)?;
    let mut out = Vec::new();
    for f in files {
        let s = crate::log::read_session(&f).with_context(|| format!("reading {}", f.display()))?;
        if !subjects.is_empty() && !subjects.contains(&s.info.subject) {
            continue;
        }
        out.push((f.clone(), reconstruct(&s).with_context(|| format!("reconstructing {}", f.display()))?));
    }
    anyhow::ensure!(!out.is_empty(), "--data {}: no sessions of subjects {subjects:?}", dir.display());
    Ok(out)
}

impl Scene {
    /// A simulator world with this scene's terrain and the robot reset to `episode`'s recorded start.
    pub fn replay_world(
        &self,
        episode: usize,
        sim: &SimConfig,
        robot: &RobotConfig,
        model: Arc<RobotModel>,
    ) -> Option<SimWorld> {
        let e = self.episodes.get(episode)?;
        let mut world = SimWorld::new(sim, robot, model, &self.terrain);
        world.add_robot(e.start_pose, PhysicalParams::nominal(robot));
        world.reset_robot_with_joints(0, e.start_pose, e.start_joints_rad.as_ref());
        Some(world)
    }
}
