//! `lure deploy`'s loop (DESIGN "Deploy"): on deadlines, not sleeps, at two rates over the robot's own:
//! navigation at `nav_hz` (the gesture command from the latest keypoints in the gravity-aligned robot frame,
//! the cached embedding of the command in force, the obstacle map from the mocap-tracked obstacles, the
//! estimated state, the command clock -> the policy -> a goal; "stop" stands the robot), planner and tracker
//! at `control_hz` (the estimated state, the heightmap of the same obstacles -> joint targets), the robot
//! advanced in real time between. Each stage reads the latest output of the one before; the watchdog
//! ([`Safety`]) stands or damps the robot on stale inputs, a tilt or a value that is not finite. Every
//! control period is logged (`/lure/deploy`) beside the session's usual topics. The inputs come through
//! the live session's [`Feed`] (as in `lure collect`: the stream's stop, resumption and staleness logged,
//! bad datagrams and refused commands counted), the goal from the navigation module's [`LivePolicy`].

use super::estimator::{Estimator, LegKinematics};
use super::robot::{JointCommand, Robot};
use super::safety::{Health, Mode, Safety};
use crate::config::{DeployConfig, MocapConfig, PlannerConfig};
use crate::geom::Vec3;
use crate::interaction::grounding::Grounding;
use crate::interaction::paraphrase::Paraphrases;
use crate::interaction::text::CachedEncoder;
use crate::interaction::verbal::VerbalEvent;
use crate::live::Feed;
use crate::locomotion::VelocityTracker;
use crate::locomotion::planner::{VelocityCommand, plan};
use crate::locomotion::tracker::TrackerInput;
use crate::log::*;
use crate::mocap::MocapSource;
use crate::nav::obs::NavObs;
use crate::nav::policy::NavPolicy;
use crate::nav::source::LivePolicy;
use crate::sim::{RobotState, Setup};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::Receiver;
use std::time::{Duration, Instant};

/// Everything a deployment runs with.
pub struct Deployment<'a> {
    pub setup: &'a Setup,
    pub cfg: &'a DeployConfig,
    pub planner: &'a PlannerConfig,
    pub mocap_cfg: &'a MocapConfig,
    pub policy: &'a NavPolicy,
    pub encoder: &'a mut CachedEncoder,
    pub tracker: &'a mut dyn VelocityTracker,
    pub robot: &'a mut dyn Robot,
    /// `--telemetry`: the state, once per navigation period.
    pub telemetry: Option<&'a mut super::telemetry::Telemetry>,
}

/// The live inputs.
pub struct Inputs<'a> {
    pub mocap: &'a mut dyn MocapSource,
    pub verbal: &'a Receiver<VerbalEvent>,
}

/// What a run did.
#[derive(Debug, Clone, Default)]
pub struct Summary {
    pub control_ticks: u64,
    pub nav_ticks: u64,
    pub overruns: u64,
    pub commands: u64,
    pub end_ns: u64,
    pub final_mode: String,
}

/// What the status line counts over its second.
#[derive(Debug)]
struct Status {
    next_at: Instant,
    worst_compute_s: f32,
}

/// Runs until `stop` is set, the duration is over, or the robot is damped after a fault (then a second
/// passes so the log shows it).
pub fn run(
    d: &mut Deployment,
    inputs: &mut Inputs,
    writer: &mut LogWriter,
    stop: &AtomicBool,
    duration_s: Option<f64>,
) -> anyhow::Result<Summary> {
    let cfg = d.cfg;
    let sim = &d.setup.sim_cfg;
    let standing = d.setup.robot_cfg.standing_rad();
    // Every paraphrase embedded once, before the session's clock starts (a second or so).
    let grounding = Grounding::new(d.encoder.encoder(), &Paraphrases::load(None)?)?;
    let start = Instant::now();
    let since = |t: Instant| t.saturating_duration_since(start).as_nanos() as u64;
    let control_dt = Duration::from_secs_f64(1.0 / f64::from(cfg.control_hz));
    let nav_every = cfg.control_periods_per_nav();
    let deadline_end = duration_s.map(|s| start + Duration::from_secs_f64(s.clamp(0.0, crate::config::MAX_SESSION_S)));
    let mut feed = Feed::new(&mut *inputs.mocap, inputs.verbal, d.mocap_cfg, start, false, true);
    // The robot's start pose: its own mocap (sim) or its rigid body in the stream, waited for up to 2 s.
    let start_pose = if d.robot.own_mocap() {
        d.robot.advance(0.05, 100)?;
        let r = d.robot.read()?;
        r.mocap.last().map(|m| m.world_from_base).or(d.robot.true_pose())
    } else {
        let wait = Instant::now() + Duration::from_secs(2);
        let mut pose = None;
        while pose.is_none() && Instant::now() < wait {
            if feed.poll_mocap(Duration::from_millis(20), writer)? {
                pose = feed.latest.as_ref().and_then(|f| f.roles.robot).filter(|(_, tracked)| *tracked).map(|(p, _)| p);
            }
        }
        pose
    };
    let Some(start_pose) = start_pose else {
        anyhow::bail!(
            "no pose of the robot: its rigid body `{}` is not tracked in the mocap stream",
            d.mocap_cfg.robot.rigid_body
        );
    };
    let mut est = Estimator::new(&cfg.estimator, LegKinematics::new(d.setup.model.clone()), start_pose);
    // The start sequence runs from the robot's joints as they are now, from now (the wait for the robot's
    // pose may have taken a while).
    let first = d.robot.read()?;
    let mut safety =
        Safety::new(cfg, &d.setup.model, standing, first.proprio.joint_pos_rad, start.elapsed().as_secs_f64());
    d.tracker.reset();
    let mut summary = Summary::default();
    let mut next_tick = start;
    let mut command_in_force: Option<(String, Instant)> = None;
    let mut goal: Option<Vec3> = None;
    let mut navigator = LivePolicy::new(d.policy);
    let mut last_targets_at = Instant::now();
    let mut damped_at: Option<Instant> = None;
    let mut logged_obstacles: Option<ObstaclesMsg> = None;
    let mut status = Status { next_at: start + Duration::from_secs(1), worst_compute_s: 0.0 };
    let tty = std::io::IsTerminal::is_terminal(&std::io::stderr());
    while !stop.load(Ordering::Relaxed) && deadline_end.is_none_or(|e| Instant::now() < e) {
        if damped_at.is_some_and(|t| t.elapsed() > Duration::from_secs(1)) {
            break;
        }
        // Inputs, until the next deadline.
        let wait = next_tick.saturating_duration_since(Instant::now());
        feed.poll_mocap(wait.min(Duration::from_millis(5)), writer)?;
        for (at, text) in feed.poll_verbal(writer)? {
            // What the input means: its nearest command, or not understood (the command in force stays).
            let u = grounding.understand_embedded(&text, &d.encoder.embed(Some(&text))?, &cfg.grounding);
            match u.command {
                Some(c) => {
                    if c != text {
                        let msg = format!("\"{text}\" understood as \"{c}\" (similarity {:.2})", u.similarity);
                        writer.event(since(at), 1, "deploy/understood", &msg)?;
                    }
                    command_in_force = Some((c, at));
                }
                None => {
                    let msg = format!(
                        "\"{text}\" not understood (nearest \"{}\", similarity {:.2} < {}); {} stays in force",
                        u.nearest,
                        u.similarity,
                        cfg.grounding.floor,
                        command_in_force.as_ref().map_or("no command".to_string(), |(c, _)| format!("\"{c}\""))
                    );
                    eprintln!("\n{msg}");
                    writer.event(since(at), 3, "deploy/not-understood", &msg)?;
                }
            }
        }
        let now = Instant::now();
        if now < next_tick {
            continue;
        }
        // One control period, on its deadline.
        let late = now - next_tick;
        next_tick += control_dt;
        if next_tick < now {
            summary.overruns += 1;
            next_tick = now + control_dt;
        }
        let t_s = (now - start).as_secs_f64();
        let t_ns = since(now);
        let tick_start = Instant::now();
        // The robot: advanced to now, read.
        // At most a second of physics per tick: a stalled process does not make the simulator race, and a
        // robot that fell behind the session clock shows as a stale state.
        let max_steps = (1.0 / f64::from(sim.dt_s)).ceil() as usize;
        d.robot.advance(t_s, max_steps)?;
        let reading = d.robot.read()?;
        let state_age_s = (t_s - reading.t_s).max(0.0);
        est.step(control_dt.as_secs_f32(), &reading.proprio);
        for m in &reading.mocap {
            est.mocap(&m.world_from_base, (reading.t_s - m.captured_s).max(0.0) as f32);
        }
        if !d.robot.own_mocap()
            && let Some(f) = &feed.latest
            && let Some((pose, true)) = f.roles.robot
        {
            est.mocap(&pose, f.arrived.elapsed().as_secs_f32() + cfg.estimator.mocap_latency_s);
        }
        let e = est.estimate();
        let pose = e.world_from_base;
        let person =
            feed.latest.as_ref().and_then(|f| f.roles.human.as_ref().filter(|h| h.tracked).map(|h| (h, f.arrived)));
        let person_age = person.map_or(f64::INFINITY, |(_, at)| at.elapsed().as_secs_f64());
        let obstacles: &[ObstacleMsg] = feed.latest.as_ref().map_or(&[], |f| f.roles.obstacles.as_slice());
        if feed.latest.is_some() {
            let msg = ObstaclesMsg { obstacles: obstacles.to_vec() };
            if logged_obstacles.as_ref().is_none_or(|o| crate::live::moved(o, &msg, d.mocap_cfg.obstacle_move_m)) {
                writer.obstacles(t_ns, &msg)?;
                logged_obstacles = Some(msg);
            }
        }
        // Navigation, every `nav_every` control periods.
        let nav_period = summary.control_ticks % nav_every == 0;
        if nav_period {
            summary.nav_ticks += 1;
            goal = match &command_in_force {
                None => None,
                Some((text, _)) if crate::scene::is_stop(text) => None,
                Some((text, at)) => Some({
                    let emb = d.encoder.embed(Some(text))?;
                    let map = crate::scene::heightmap::heightmap(obstacles, &sim.obstacle_map, &pose)
                        .obstacle_map(sim.obstacle_threshold_m);
                    let obs = NavObs {
                        human: person.filter(|_| person_age <= f64::from(cfg.watchdog.mocap_max_age_s)).map(|(h, _)| h),
                        text: &emb,
                        obstacle_map: &map,
                        world_from_base: pose,
                        linvel_world: e.linvel_world,
                        yaw_rate: e.angvel_world.z,
                        command_age_s: at.elapsed().as_secs_f32(),
                        previous_goal_world: None,
                    };
                    navigator.goal(obs)?
                }),
            };
            if goal.is_none() {
                navigator.stand();
            }
            if let Some(f) = &feed.latest {
                let r = &f.roles;
                if let Some(h) = &r.human {
                    writer.human(
                        t_ns,
                        &HumanMsg {
                            tracked: h.tracked && person_age <= f64::from(cfg.watchdog.mocap_max_age_s),
                            ..h.clone()
                        },
                    )?;
                }
                if let Some(rod) = &r.rod {
                    writer.rod(t_ns, rod)?;
                }
            }
        }
        // The watchdog, then the joints.
        let (roll, pitch) = crate::geom::roll_pitch(pose.rotation);
        let tilt = (roll.cos() * pitch.cos()).clamp(-1.0, 1.0).acos();
        let health = Health {
            person_age_s: person_age,
            state_age_s,
            targets_age_s: last_targets_at.elapsed().as_secs_f64(),
            tilt_rad: tilt,
            finite: est.is_finite(),
        };
        if let Some(change) = safety.update(t_s, &health) {
            let level = if matches!(safety.mode, Mode::Damp(_)) {
                4
            } else if matches!(safety.mode, Mode::Hold(_)) {
                3
            } else {
                2
            };
            writer.event(t_ns, level, "deploy/watchdog", &change)?;
            if matches!(safety.mode, Mode::Damp(_)) {
                damped_at = Some(Instant::now());
                eprintln!("\nwatchdog: {change}");
            }
        }
        let mut command = VelocityCommand { stand: true, ..VelocityCommand::default() };
        let sent = match &safety.mode {
            Mode::Damp(_) => JointCommand::Damp,
            Mode::Ramp { .. } | Mode::Settle { .. } => {
                JointCommand::Targets(safety.scripted_targets(t_s).unwrap_or(standing))
            }
            Mode::Drive | Mode::Hold(_) => {
                let driving = matches!(safety.mode, Mode::Drive);
                if let Some(g) = goal.filter(|_| driving) {
                    command = safety.clamp_command(plan(d.planner, &pose, Vec3::new(g.x, g.y, pose.translation.z)));
                }
                let state = RobotState {
                    world_from_base: pose,
                    base_linvel_world: e.linvel_world,
                    base_angvel_world: e.angvel_world,
                    joint_pos_rad: reading.proprio.joint_pos_rad,
                    joint_vel_radps: reading.proprio.joint_vel_radps,
                };
                let heightmap = crate::scene::heightmap::heightmap(obstacles, &sim.heightmap, &pose);
                let input = TrackerInput {
                    state: &state,
                    command,
                    heightmap: &heightmap,
                    foot_contacts: reading.proprio.foot_contacts,
                    default_joint_pos_rad: &standing,
                };
                let t = d.tracker.act(&input);
                if t.iter().all(|v| v.is_finite()) {
                    JointCommand::Targets(safety.clamp_targets(&t))
                } else {
                    safety.mode = Mode::Damp("the tracker's targets are not finite".into());
                    JointCommand::Damp
                }
            }
        };
        d.robot.send(&sent)?;
        last_targets_at = Instant::now();
        summary.control_ticks += 1;
        writer.robot_state(
            t_ns,
            &RobotStateMsg {
                position_m: pose.translation.to_array(),
                orientation_xyzw: pose.rotation.to_array(),
                linear_velocity_mps: e.linvel_world.to_array(),
                angular_velocity_radps: e.angvel_world.to_array(),
                joint_positions_rad: reading.proprio.joint_pos_rad.to_vec(),
                joint_velocities_radps: reading.proprio.joint_vel_radps.to_vec(),
            },
        )?;
        status.worst_compute_s = status.worst_compute_s.max(tick_start.elapsed().as_secs_f32());
        if now >= status.next_at {
            let line = format!(
                "{:6.1} s | {} | person {} | in force {} | goal {} | command {:.2} m/s {:+.2} rad/s{} | \
                 estimate v {:.2} m/s | ticks {} nav {} overruns {} worst {:.1} ms{} | {}",
                t_s,
                safety.mode.name(),
                if person_age < f64::from(cfg.watchdog.mocap_max_age_s) { "tracked" } else { "LOST" },
                command_in_force
                    .as_ref()
                    .map_or("-".to_string(), |(c, at)| format!("\"{c}\" ({:.1} s ago)", at.elapsed().as_secs_f32())),
                goal.map_or("-".to_string(), |g| format!("({:.2}, {:.2})", g.x, g.y)),
                command.forward_mps,
                command.yaw_rate_radps,
                if command.stand { " stand" } else { "" },
                e.linvel_world.truncate().length(),
                summary.control_ticks,
                summary.nav_ticks,
                summary.overruns,
                status.worst_compute_s * 1e3,
                d.robot.status().map_or(String::new(), |s| format!(" | {s}")),
                feed.status(),
            );
            if tty {
                eprint!("\r{line}\x1b[K")
            } else {
                eprintln!("{line}")
            }
            status.worst_compute_s = 0.0;
            status.next_at += Duration::from_secs(1);
        }
        if nav_period && let Some(tel) = d.telemetry.as_deref_mut() {
            tel.send(&super::telemetry::TelemetryMsg {
                t_s,
                mode: safety.mode.name().into(),
                command: command_in_force.as_ref().map(|(c, _)| c.clone()),
                goal_m: goal.map(|g| g.to_array()),
                position_m: pose.translation.to_array(),
                yaw_rad: crate::geom::yaw(pose.rotation),
                velocity_mps: e.linvel_world.to_array(),
                true_position_m: d.robot.true_pose().map(|p| p.translation.to_array()),
                touching_obstacle: d.robot.touches_obstacle(),
            });
        }
        writer.deploy_tick(
            t_ns,
            &DeployTickMsg {
                mode: safety.mode.name().into(),
                goal_m: goal.map(|g| g.to_array()),
                forward_mps: command.forward_mps,
                yaw_rate_radps: command.yaw_rate_radps,
                stand: command.stand,
                targets_rad: match sent {
                    JointCommand::Targets(t) => t.to_vec(),
                    JointCommand::Damp => Vec::new(),
                },
                estimate_position_m: pose.translation.to_array(),
                estimate_velocity_mps: e.linvel_world.to_array(),
                true_position_m: d.robot.true_pose().map(|p| p.translation.to_array()),
                touching_obstacle: d.robot.touches_obstacle(),
                late_s: late.as_secs_f32(),
                compute_s: tick_start.elapsed().as_secs_f32(),
                person_age_s: person_age.min(1e6) as f32,
            },
        )?;
    }
    // Whatever ended the run, the robot is left damped.
    d.robot.send(&JointCommand::Damp)?;
    summary.commands = feed.commands;
    summary.end_ns = since(Instant::now());
    summary.final_mode = safety.mode.name().into();
    Ok(summary)
}
