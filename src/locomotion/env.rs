//! The training environment of the learned tracker: many robots on flat ground (one world per thread),
//! random velocity commands, legged_gym rewards, domain randomisation, resets on falls and time-outs.

use super::obs::{obs_dim, observe};
use super::planner::VelocityCommand;
use super::rollout::DECIMATION;
use super::tracker::{Sensed, VelocityTracker};
use super::trot::TrotController;
use crate::config::{RobotConfig, SceneConfig, SimConfig, TrackerTrainConfig};
use crate::geom::{Pose, Quat, Vec3, tilt, yaw};
use crate::rng::Rng;
use crate::robot::RobotModel;
use crate::sim::{NUM_FEET, NUM_JOINTS, PhysicalParams, PushSchedule, SimWorld, sample_params};
use rayon::prelude::*;
use std::sync::Arc;

/// What an episode is about.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Course {
    /// Random commands on flat ground.
    Flat,
    /// Straight ahead over the box of this level.
    Box(usize),
    /// Straight ahead through the gap between two tires.
    Tires,
}

/// Where the obstacle stations are: a row away from the flat field (x 0..16 m, y 0..28 m) and on the
/// 200 m ground, one per box level and one tire gap; robots do not collide with each other, so all robots at
/// a level share its station.
const STATIONS_X_M: f32 = -60.0;
const STATIONS_Y_M: f32 = -30.0;
const STATION_SPACING_M: f32 = 10.0;
/// The obstacle stands this far ahead of the station's start.
const OBSTACLE_AHEAD_M: f32 = 1.5;
/// Past the obstacle: the start plus this.
const PASSED_M: f32 = 2.3;

fn box_station(level: usize) -> f32 {
    STATIONS_X_M + STATION_SPACING_M * level as f32
}

fn tire_station(levels: usize) -> f32 {
    STATIONS_X_M + STATION_SPACING_M * levels as f32
}

/// The obstacle stations of the curriculum, as scene obstacles.
fn stations(cfg: &TrackerTrainConfig) -> Vec<crate::config::ObstacleConfig> {
    use crate::config::ObstacleConfig;
    let c = &cfg.curriculum;
    if c.obstacle_probability <= 0.0 {
        return Vec::new();
    }
    let mut out: Vec<ObstacleConfig> = c
        .box_heights_m
        .iter()
        .enumerate()
        .map(|(k, h)| ObstacleConfig::Box {
            position_m: [box_station(k) + OBSTACLE_AHEAD_M, STATIONS_Y_M],
            size_m: [0.3, 3.0, *h],
            yaw_rad: 0.0,
        })
        .collect();
    let (r, x) = (0.3, tire_station(c.box_heights_m.len()) + OBSTACLE_AHEAD_M);
    for side in [-1.0, 1.0] {
        out.push(ObstacleConfig::Tire {
            position_m: [x, STATIONS_Y_M + side * (r + 0.5 * c.tire_gap_m)],
            outer_radius_m: r,
            width_m: 0.12,
            height_m: 0.2,
        });
    }
    out
}

struct EnvRobot {
    rng: Rng,
    course: Course,
    /// Box level of the curriculum.
    level: usize,
    /// Where the episode started.
    start: Pose,
    episode_s: f32,
    spawn: Pose,
    command: VelocityCommand,
    t_s: f32,
    next_command_s: f32,
    last_action: [f32; NUM_JOINTS],
    air_time_s: [f32; NUM_FEET],
    pushes: PushSchedule,
    episode_return: f32,
    prior: Option<TrotController>,
    /// The prior's targets for the coming control period.
    prior_targets: [f32; NUM_JOINTS],
}

struct EnvWorld {
    world: SimWorld,
    robots: Vec<EnvRobot>,
}

/// What one step returned, per robot (in robot order).
pub struct StepOut {
    pub rewards: Vec<f32>,
    pub dones: Vec<bool>,
    /// Returns of the episodes that ended this step.
    pub finished_returns: Vec<f32>,
}

pub struct TrackerEnv {
    worlds: Vec<EnvWorld>,
    cfg: TrackerTrainConfig,
    sim: SimConfig,
    pool: rayon::ThreadPool,
    pub obs_dim: usize,
    /// Observations of every robot, row-major (robots x obs_dim).
    pub obs: Vec<f32>,
}

fn sample_command(cfg: &TrackerTrainConfig, rng: &mut Rng) -> VelocityCommand {
    if rng.unit() < cfg.stand_probability {
        return VelocityCommand { forward_mps: 0.0, yaw_rate_radps: 0.0, stand: true };
    }
    VelocityCommand {
        forward_mps: rng.uniform(0.0, 1.0),
        yaw_rate_radps: rng.uniform(-std::f32::consts::FRAC_PI_3, std::f32::consts::FRAC_PI_3),
        stand: false,
    }
}

impl TrackerEnv {
    pub fn new(
        cfg: &TrackerTrainConfig,
        sim: &SimConfig,
        robot: &RobotConfig,
        model: Arc<RobotModel>,
    ) -> anyhow::Result<Self> {
        let threads =
            if cfg.threads == 0 { std::thread::available_parallelism().map_or(1, |n| n.get()) } else { cfg.threads };
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build()?;
        let n_worlds = threads.min(cfg.envs).max(1);
        let scene = SceneConfig { name: "tracker training".into(), obstacles: stations(cfg), ..SceneConfig::default() };
        let mut worlds: Vec<EnvWorld> = (0..n_worlds)
            .map(|_| EnvWorld { world: SimWorld::new(sim, robot, model.clone(), &scene), robots: Vec::new() })
            .collect();
        let nominal = PhysicalParams::nominal(robot);
        for i in 0..cfg.envs {
            let w = &mut worlds[i % n_worlds];
            let slot = w.robots.len();
            let spawn = w.world.spawn_pose([(slot / 8) as f32 * 4.0, (slot % 8) as f32 * 4.0]);
            let mut rng = Rng::fork(cfg.seed, i as u64);
            let params = if cfg.randomize { sample_params(&sim.randomization, &nominal, &mut rng) } else { nominal };
            w.world.add_robot(spawn, params);
            let command = sample_command(cfg, &mut rng);
            let pushes = PushSchedule::new(&sim.randomization, 0.0, &mut rng);
            w.robots.push(EnvRobot {
                rng,
                course: Course::Flat,
                level: 0,
                start: spawn,
                episode_s: cfg.episode_s,
                spawn,
                command,
                t_s: 0.0,
                next_command_s: cfg.command_resample_s,
                last_action: [0.0; NUM_JOINTS],
                air_time_s: [0.0; NUM_FEET],
                pushes,
                episode_return: 0.0,
                prior: TrotController::prior_for(cfg, sim, &model),
                prior_targets: *w.world.robots[slot].default_joint_pos(),
            });
        }
        let cells = sim.heightmap.nx * sim.heightmap.ny;
        let mut env =
            Self { worlds, cfg: cfg.clone(), sim: sim.clone(), pool, obs_dim: obs_dim(cells), obs: Vec::new() };
        env.obs = env.observe_all();
        Ok(env)
    }

    pub fn envs(&self) -> usize {
        self.cfg.envs
    }

    /// The mean box level of the curriculum (0 when it is off).
    pub fn mean_level(&self) -> f32 {
        let levels = self.levels();
        levels.iter().sum::<usize>() as f32 / levels.len().max(1) as f32
    }

    /// Every robot's box level of the curriculum, in order (what a checkpoint keeps).
    pub fn levels(&self) -> Vec<usize> {
        self.worlds.iter().flat_map(|w| w.robots.iter().map(|r| r.level)).collect()
    }

    /// Restores the robots' levels from [`Self::levels`] of an environment of as many robots, clipped to this
    /// curriculum's levels; they take effect at each robot's next episode.
    pub fn set_levels(&mut self, levels: &[usize]) -> anyhow::Result<()> {
        let n: usize = self.worlds.iter().map(|w| w.robots.len()).sum();
        anyhow::ensure!(levels.len() == n, "{} curriculum levels for {n} robots", levels.len());
        let top = self.cfg.curriculum.box_heights_m.len().saturating_sub(1);
        for (r, l) in self.worlds.iter_mut().flat_map(|w| w.robots.iter_mut()).zip(levels) {
            r.level = (*l).min(top);
        }
        Ok(())
    }

    fn observe_all(&mut self) -> Vec<f32> {
        let d = self.obs_dim;
        let n_worlds = self.worlds.len();
        // Per world, in parallel: the prior's next targets and the observations of its robots.
        let per_world: Vec<Vec<f32>> = self.pool.install(|| {
            self.worlds
                .par_iter_mut()
                .map(|ew| {
                    let mut out = Vec::with_capacity(ew.robots.len() * d);
                    let mut buf = Vec::with_capacity(d);
                    for (r, er) in ew.robots.iter_mut().enumerate() {
                        let sensed = Sensed::read(&ew.world, r);
                        let input = sensed.input(er.command);
                        let default_q = sensed.default_joint_pos_rad;
                        er.prior_targets = match er.prior.as_mut() {
                            Some(p) => p.act(&input),
                            None => default_q,
                        };
                        observe(&input, &er.last_action, &er.prior_targets, &mut buf);
                        out.extend_from_slice(&buf);
                    }
                    out
                })
                .collect()
        });
        let mut out = vec![0.0; self.cfg.envs * d];
        for (wi, obs) in per_world.iter().enumerate() {
            for (r, o) in obs.chunks(d).enumerate() {
                let i = r * n_worlds + wi;
                out[i * d..(i + 1) * d].copy_from_slice(o);
            }
        }
        out
    }

    /// Applies `actions` (robots x 12), steps one control period, computes rewards, resets finished robots.
    pub fn step(&mut self, actions: &[f32]) -> StepOut {
        let n_worlds = self.worlds.len();
        let cfg = &self.cfg;
        let sim = &self.sim;
        let dt = sim.dt_s * DECIMATION as f32;
        let results: Vec<Vec<(f32, bool, Option<f32>)>> = self.pool.install(|| {
            self.worlds
                .par_iter_mut()
                .enumerate()
                .map(|(wi, ew)| {
                    let n = ew.robots.len();
                    for r in 0..n {
                        let i = r * n_worlds + wi;
                        let a = &actions[i * NUM_JOINTS..(i + 1) * NUM_JOINTS];
                        let base = ew.robots[r].prior_targets;
                        let targets: [f32; NUM_JOINTS] =
                            std::array::from_fn(|j| base[j] + cfg.action_scale * a[j].clamp(-10.0, 10.0));
                        ew.world.set_targets(r, &targets);
                        let now = ew.world.time_s();
                        let er = &mut ew.robots[r];
                        if cfg.randomize
                            && let Some(dv) = er.pushes.poll(now, &mut er.rng)
                        {
                            ew.world.push(r, dv);
                        }
                    }
                    let mut torque_sq = vec![0.0f32; n];
                    for _ in 0..DECIMATION {
                        ew.world.step();
                        for (r, t) in torque_sq.iter_mut().enumerate() {
                            let s = ew.world.state(r);
                            *t += ew.world.robots[r].pd_torques(&s).iter().map(|x| x * x).sum::<f32>()
                                / DECIMATION as f32;
                        }
                    }
                    (0..n)
                        .map(|r| {
                            let i = r * n_worlds + wi;
                            let a: [f32; NUM_JOINTS] = std::array::from_fn(|j| actions[i * NUM_JOINTS + j]);
                            reward_and_reset(ew, r, &a, torque_sq[r], cfg, dt)
                        })
                        .collect()
                })
                .collect()
        });
        let mut out =
            StepOut { rewards: vec![0.0; cfg.envs], dones: vec![false; cfg.envs], finished_returns: Vec::new() };
        for (wi, rs) in results.into_iter().enumerate() {
            for (r, (rew, done, ret)) in rs.into_iter().enumerate() {
                let i = r * n_worlds + wi;
                out.rewards[i] = rew;
                out.dones[i] = done;
                out.finished_returns.extend(ret);
            }
        }
        self.obs = self.observe_all();
        out
    }
}

/// The reward rate (per s) for a robot of an obstacle episode, commanded straight ahead from `start`, at `pose`:
/// its heading error and its distance from the start line, squared and weighted.
fn off_line(k: &crate::config::RewardScales, start: &Pose, pose: &Pose) -> f32 {
    let heading = crate::geom::wrap_angle(yaw(pose.rotation) - yaw(start.rotation));
    let off = start.rotation.inverse() * (pose.translation - start.translation);
    k.obstacle_heading * heading * heading + k.obstacle_line * off.y * off.y
}

/// The reward of robot `r` for the last control period; resets it when its episode ends.
fn reward_and_reset(
    ew: &mut EnvWorld,
    r: usize,
    action: &[f32; NUM_JOINTS],
    torque_sq: f32,
    cfg: &TrackerTrainConfig,
    dt: f32,
) -> (f32, bool, Option<f32>) {
    let k = &cfg.rewards;
    let s = ew.world.state(r);
    let contacts = ew.world.foot_contacts(r);
    let collisions = ew.world.body_collisions(r) as f32;
    let touching = ew.world.touches_obstacle(r);
    let model = ew.world.robots[r].model();
    let mut limit_excess = 0.0;
    for (j, q) in model.joints.iter().zip(s.joint_pos_rad) {
        let mid = 0.5 * (j.lower_rad + j.upper_rad);
        let half = 0.45 * (j.upper_rad - j.lower_rad);
        limit_excess += ((q - mid).abs() - half).max(0.0);
    }
    let er = &mut ew.robots[r];
    let cmd = er.command;
    let (v_cmd, w_cmd) = if cmd.stand { (0.0, 0.0) } else { (cmd.forward_mps, cmd.yaw_rate_radps) };
    let v = s.base_linvel_in_base();
    let w = s.base_angvel_in_base();
    let lin_err = (v.x - v_cmd).powi(2) + v.y.powi(2);
    let ang_err = (w.z - w_cmd).powi(2);
    let action_rate: f32 = action.iter().zip(&er.last_action).map(|(a, b)| (a - b).powi(2)).sum();
    let mut air = 0.0;
    for (in_contact, air_s) in contacts.iter().zip(er.air_time_s.iter_mut()) {
        if *in_contact {
            if *air_s > 0.0 {
                air += *air_s - k.feet_air_time_target_s;
            }
            *air_s = 0.0;
        } else {
            *air_s += dt;
        }
    }
    if cmd.stand || v_cmd < 0.1 {
        air = 0.0;
    }
    let mut rew = k.tracking_lin_vel * (-lin_err / k.tracking_sigma).exp()
        + k.tracking_ang_vel * (-ang_err / k.tracking_sigma).exp()
        + k.lin_vel_z * v.z * v.z
        + k.ang_vel_xy * (w.x * w.x + w.y * w.y)
        + k.torques * torque_sq
        + k.action_rate * action_rate
        + k.collision * collisions
        + k.dof_pos_limits * limit_excess;
    // Clipped, so that a robot the simulator threw cannot poison the value function.
    rew = (rew * dt + k.feet_air_time * air).clamp(-1.0, 1.0);
    er.last_action = *action;
    er.t_s += dt;
    if er.t_s >= er.next_command_s {
        er.command = sample_command(cfg, &mut er.rng);
        er.next_command_s += cfg.command_resample_s;
    }
    // A robot moving faster than any gait can (the simulator misbehaving under wild actions) ends its
    // episode like a fall, so one broken robot cannot swamp the batch.
    let unphysical = !(v.length() < 10.0 && w.length() < 50.0 && s.world_from_base.translation.is_finite());
    let fell = tilt(s.world_from_base.rotation) > 1.0 || s.world_from_base.translation.z < 0.15 || unphysical;
    if er.course == Course::Tires && touching {
        rew += k.tire_contact * dt;
    }
    if er.course != Course::Flat {
        rew += off_line(k, &er.start, &s.world_from_base) * dt;
    }
    if fell {
        rew += k.termination;
    }
    er.episode_return += rew;
    let timeout = er.t_s >= er.episode_s;
    if fell || timeout {
        let ret = er.episode_return;
        // The curriculum: up a level past the box, down on a fall or a stall.
        if let Course::Box(level) = er.course {
            let progress = s.world_from_base.translation.x - er.start.translation.x;
            if !fell && progress > PASSED_M {
                er.level = (level + 1).min(cfg.curriculum.box_heights_m.len() - 1);
            } else if fell || progress < 1.0 {
                er.level = level.saturating_sub(1);
            }
        }
        let c = &cfg.curriculum;
        er.course = if er.rng.unit() < c.obstacle_probability {
            if er.rng.unit() < c.tire_probability { Course::Tires } else { Course::Box(er.level) }
        } else {
            Course::Flat
        };
        let pose = match er.course {
            Course::Flat => {
                let yaw = er.rng.uniform(-std::f32::consts::PI, std::f32::consts::PI);
                Pose::from_parts(er.spawn.translation, Quat::from_rotation_z(yaw))
            }
            Course::Box(level) => {
                let y = er.rng.uniform(-0.5, 0.5);
                let at = Vec3::new(box_station(level), STATIONS_Y_M + y, er.spawn.translation.z);
                Pose::from_parts(at, Quat::from_rotation_z(er.rng.uniform(-0.15, 0.15)))
            }
            Course::Tires => {
                let y = er.rng.uniform(-0.05, 0.05);
                let at = Vec3::new(tire_station(c.box_heights_m.len()), STATIONS_Y_M + y, er.spawn.translation.z);
                Pose::from_parts(at, Quat::from_rotation_z(er.rng.uniform(-0.05, 0.05)))
            }
        };
        er.t_s = 0.0;
        er.start = pose;
        if er.course == Course::Flat {
            er.episode_s = cfg.episode_s;
            er.next_command_s = cfg.command_resample_s;
            er.command = sample_command(cfg, &mut er.rng);
        } else {
            er.episode_s = c.episode_s;
            er.next_command_s = f32::INFINITY;
            er.command =
                VelocityCommand { forward_mps: er.rng.in_range(c.speed_mps), yaw_rate_radps: 0.0, stand: false };
        }
        er.last_action = [0.0; NUM_JOINTS];
        er.air_time_s = [0.0; NUM_FEET];
        er.episode_return = 0.0;
        if let Some(p) = er.prior.as_mut() {
            p.reset();
        }
        ew.world.reset_robot(r, pose);
        return (rew, true, Some(ret));
    }
    (rew, false, None)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::ObstacleConfig;

    #[test]
    fn leaving_the_start_line_or_heading_costs_in_proportion_to_its_square() {
        let k = crate::config::RewardScales { obstacle_heading: -2.0, obstacle_line: -4.0, ..Default::default() };
        let start = Pose::from_parts(Vec3::new(1.0, 2.0, 0.3), Quat::from_rotation_z(0.5));
        let at = |along: f32, across: f32, turned: f32| {
            let p = start.translation + start.rotation * Vec3::new(along, across, 0.0);
            Pose::from_parts(p, Quat::from_rotation_z(0.5 + turned))
        };
        // Straight along the line, however far: nothing.
        assert!(off_line(&k, &start, &at(2.0, 0.0, 0.0)).abs() < 1e-6);
        // 0.1 m to either side: -4 x 0.01; turned 0.2 rad: -2 x 0.04; both add.
        for side in [-1.0, 1.0] {
            assert!((off_line(&k, &start, &at(1.0, 0.1 * side, 0.0)) + 0.04).abs() < 1e-5);
            assert!((off_line(&k, &start, &at(1.0, 0.0, 0.2 * side)) + 0.08).abs() < 1e-5);
        }
        assert!((off_line(&k, &start, &at(1.0, 0.1, 0.2)) + 0.12).abs() < 1e-5);
        // Off by default.
        let off = crate::config::RewardScales::default();
        assert_eq!(off_line(&off, &start, &at(1.0, 0.3, 0.4)), 0.0);
    }

    #[test]
    fn curriculum_stations_stand_on_the_ground_apart_from_the_flat_field() {
        let mut cfg = TrackerTrainConfig::default();
        assert!(stations(&cfg).is_empty(), "off by default");
        cfg.curriculum.obstacle_probability = 0.5;
        let obstacles = stations(&cfg);
        assert_eq!(obstacles.len(), cfg.curriculum.box_heights_m.len() + 2);
        let half = SceneConfig::default().ground.size_m * 0.5;
        for o in &obstacles {
            let p = o.position();
            // On the ground with room for the run past it, and away from the flat field (x 0..16, y 0..28).
            assert!(p[0].abs() + 3.0 < half && p[1].abs() + 3.0 < half, "{p:?}");
            assert!(p[1] < -10.0, "{p:?}");
        }
        // The tire gap is the configured one.
        let ys: Vec<f32> = obstacles
            .iter()
            .filter_map(|o| match o {
                ObstacleConfig::Tire { position_m, .. } => Some(position_m[1] - STATIONS_Y_M),
                _ => None,
            })
            .collect();
        assert!(((ys[1] - ys[0]) - (0.6 + cfg.curriculum.tire_gap_m)).abs() < 1e-5);
    }
}
