//! `lure bench deploy`: the runtime's stages timed one by one over many ticks on this machine, and end to
//! end from a mocap datagram's arrival (its bytes) to the joint targets it causes. The inputs are a
//! synthetic person gesturing in front of a simulated robot walking among boxes; the simulator's stepping is
//! not timed.

use super::estimator::{Estimator, LegKinematics};
use super::safety::Safety;
use super::sim_sensors::SimSensors;
use crate::config::{DeployConfig, MocapConfig, ObstacleConfig, PlannerConfig, SceneConfig};
use crate::geom::{Vec3, yaw_frame};
use crate::interaction::gesture_command;
use crate::interaction::text::CachedEncoder;
use crate::locomotion::VelocityTracker;
use crate::locomotion::planner::{VelocityCommand, plan};
use crate::locomotion::rollout::DECIMATION;
use crate::locomotion::tracker::TrackerInput;
use crate::log::ObstacleMsg;
use crate::mocap::natnet;
use crate::mocap::server::Scene;
use crate::nav::obs::NavObs;
use crate::nav::policy::NavPolicy;
use crate::sim::{PhysicalParams, RobotState, Setup, SimWorld};
use std::collections::BTreeMap;
use std::time::Instant;

/// p50, p99 and max of `samples` (s) in microseconds, under `name_p50_us`, ... in `out`.
fn percentiles(name: &str, samples: &mut [f64], out: &mut BTreeMap<String, f64>) {
    samples.sort_by(|a, b| a.total_cmp(b));
    let at = |q: f64| samples.get(((samples.len() as f64 - 1.0) * q).round() as usize).copied().unwrap_or(f64::NAN);
    out.insert(format!("{name}_p50_us"), at(0.5) * 1e6);
    out.insert(format!("{name}_p99_us"), at(0.99) * 1e6);
    out.insert(format!("{name}_max_us"), samples.last().copied().unwrap_or(f64::NAN) * 1e6);
}

fn time<T>(samples: &mut Vec<f64>, f: impl FnOnce() -> T) -> T {
    let t = Instant::now();
    let out = f();
    samples.push(t.elapsed().as_secs_f64());
    out
}

/// Everything the bench runs with.
pub struct BenchInputs<'a> {
    pub setup: &'a Setup,
    pub cfg: &'a DeployConfig,
    pub planner: &'a PlannerConfig,
    pub policy: &'a NavPolicy,
    pub encoder: &'a mut CachedEncoder,
    pub tracker: &'a mut dyn VelocityTracker,
}

/// Runs `ticks` control periods (and a navigation period every `control_hz / nav_hz`); the latencies by
/// stage, and the counts.
pub fn bench(b: &mut BenchInputs, ticks: usize) -> anyhow::Result<BTreeMap<String, f64>> {
    let sim_cfg = &b.setup.sim_cfg;
    let boxes = [[1.5, 0.8], [2.5, -0.6], [3.2, 0.5]].map(|p| ObstacleConfig::Box {
        position_m: p,
        size_m: [0.3, 0.6, 0.2],
        yaw_rad: 0.3,
    });
    let scene = SceneConfig { obstacles: boxes.to_vec(), ..b.setup.scene.clone() };
    let obstacles: Vec<ObstacleMsg> = boxes
        .iter()
        .enumerate()
        .map(|(i, o)| ObstacleMsg { id: i as u32, distractor: false, shape: o.clone() })
        .collect();
    let mut world = SimWorld::new(sim_cfg, &b.setup.robot_cfg, b.setup.model.clone(), &scene);
    let start = world.spawn_pose([0.0, 0.0]);
    world.add_robot(start, PhysicalParams::nominal(&b.setup.robot_cfg));
    let mut sensors = SimSensors::new(&b.cfg.sim_sensors, 7);
    let mut est = Estimator::new(&b.cfg.estimator, LegKinematics::new(b.setup.model.clone()), start);
    let standing = b.setup.robot_cfg.standing_rad();
    let safety = Safety::new(b.cfg, &b.setup.model, standing, standing, 0.0);
    let layout = b.policy.meta.layout.clone();
    let mocap_cfg = MocapConfig::default();
    let mut streamed = crate::human::NatNetPerson {
        position: Vec3::new(3.5, 0.2, 0.0),
        yaw: std::f32::consts::PI,
        gesture: crate::human::Gesture::Point(Vec3::new(2.0, 1.0, 0.0)),
        style: crate::human::Style::for_subject("1"),
        stream_s: f32::MAX,
        robot_at: Vec3::ZERO,
    };
    let mapper = crate::mocap::Mapper::new(&streamed.model(), &mocap_cfg);
    let nav_every = b.cfg.control_periods_per_nav() as usize;
    let texts = ["come here", "go there", "jump over", "stop"];
    for t in texts {
        b.encoder.embed(Some(t))?;
    }
    let mut s: BTreeMap<&str, Vec<f64>> = BTreeMap::new();
    let mut goal: Option<Vec3> = None;
    let mut row = Vec::new();
    let mut miss = 0usize;
    for k in 0..ticks {
        // The world moves on (not timed): the robot walks toward the goal with the tracker on the truth.
        let truth = world.state(0);
        let c = goal.map_or(VelocityCommand { stand: true, ..VelocityCommand::default() }, |g| {
            plan(b.planner, &truth.world_from_base, g)
        });
        let sensed = crate::locomotion::tracker::Sensed::read(&world, 0);
        let tt = b.tracker.act(&sensed.input(c));
        world.set_targets(0, &tt);
        for _ in 0..DECIMATION {
            world.step();
            sensors.after_physics_step(&world, 0);
        }
        let t_s = world.time_s() as f32;
        // The datagram as Motive sends it, then decoded and mapped: the start of the end-to-end path.
        let sent = streamed.frame(k as i32 + 1, t_s).ok_or_else(|| anyhow::anyhow!("the bench's person stopped"))?;
        let datagram = natnet::encode::frame(&sent, natnet::Version::V4_1);
        let t0 = Instant::now();
        let frame = time(s.entry("natnet_decode").or_default(), || natnet::decode(&datagram, natnet::Version::V4_1))?;
        let natnet::Packet::Frame(frame) = frame else { anyhow::bail!("the bench's datagram is not a frame") };
        let roles =
            time(s.entry("mocap_roles").or_default(), || crate::mocap::roles(&mapper.frame(&frame), &mocap_cfg));
        let proprio = sensors.proprioception(&world, 0);
        let arrived = sensors.mocap_arrived(world.time_s());
        time(s.entry("estimator").or_default(), || {
            est.step(0.02, &proprio);
            for m in &arrived {
                est.mocap(&m.world_from_base, 0.008);
            }
        });
        let e = est.estimate();
        let pose = e.world_from_base;
        if k % nav_every == 0 {
            let tn = Instant::now();
            let Some(h) = roles.human.clone() else { anyhow::bail!("the bench's person is not in its own frames") };
            time(s.entry("gesture_features").or_default(), || gesture_command(&h, &pose));
            let text = texts[(k / nav_every / 50) % texts.len()];
            let emb = time(s.entry("text_embedding_cached").or_default(), || b.encoder.embed(Some(text)))?;
            if k % (nav_every * 200) == 0 {
                // A command never heard before: the encoder runs.
                let new = format!("please come over here number {miss}");
                miss += 1;
                time(s.entry("text_embedding_miss").or_default(), || b.encoder.embed(Some(&new)))?;
            }
            let map = time(s.entry("obstacle_map").or_default(), || {
                crate::scene::heightmap::heightmap(&obstacles, &sim_cfg.obstacle_map, &pose)
                    .obstacle_map(sim_cfg.obstacle_threshold_m)
            });
            let obs = NavObs {
                human: Some(&h),
                text: &emb,
                obstacle_map: &map,
                world_from_base: pose,
                linvel_world: e.linvel_world,
                yaw_rate: e.angvel_world.z,
                command_age_s: 2.0,
                previous_goal_world: goal,
            };
            layout.row(&obs, None, &mut row);
            let g = time(s.entry("nav_forward").or_default(), || b.policy.predict(&row, 1))?[0];
            goal = Some(yaw_frame(&pose).transform_point(Vec3::new(g[0], g[1], 0.0)));
            s.entry("nav_period").or_default().push(tn.elapsed().as_secs_f64());
        }
        let tc = Instant::now();
        let command =
            time(s.entry("planner").or_default(), || {
                safety.clamp_command(goal.map_or(VelocityCommand { stand: true, ..VelocityCommand::default() }, |g| {
                    plan(b.planner, &pose, g)
                }))
            });
        let heightmap = time(s.entry("heightmap").or_default(), || {
            crate::scene::heightmap::heightmap(&obstacles, &sim_cfg.heightmap, &pose)
        });
        let state = RobotState {
            world_from_base: pose,
            base_linvel_world: e.linvel_world,
            base_angvel_world: e.angvel_world,
            joint_pos_rad: proprio.joint_pos_rad,
            joint_vel_radps: proprio.joint_vel_radps,
        };
        let input = TrackerInput {
            state: &state,
            command,
            heightmap: &heightmap,
            foot_contacts: proprio.foot_contacts,
            default_joint_pos_rad: &standing,
        };
        let targets = time(s.entry("tracker_forward").or_default(), || b.tracker.act(&input));
        let _ = safety.clamp_targets(&targets);
        let done = Instant::now();
        s.entry("control_tick").or_default().push((done - tc).as_secs_f64());
        s.entry("datagram_to_targets").or_default().push((done - t0).as_secs_f64());
    }
    let mut out = BTreeMap::new();
    for (name, mut v) in s {
        percentiles(name, &mut v, &mut out);
    }
    out.insert("ticks".into(), ticks as f64);
    out.insert("text_embedding_misses".into(), miss as f64);
    Ok(out)
}
