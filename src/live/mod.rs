//! The real-time session loop (DESIGN `live/`): on the wall clock, the live inputs ([`Feed`]: mocap frames,
//! verbal commands) polled, an optional simulated robot lured by the live rod stepped in real time, the
//! session logged at the mapping's record rate, and a status line each second. `lure collect --mocap` runs
//! it; `lure deploy` takes its inputs through the same [`Feed`].

pub mod feed;

pub use feed::{Feed, Frame};

use crate::config::{MocapConfig, ObstacleConfig};
use crate::geom::{Pose, Vec3};
use crate::interaction::verbal::VerbalEvent;
use crate::locomotion::VelocityTracker;
use crate::locomotion::closed_loop::{ClosedLoop, Held};
use crate::log::*;
use crate::mocap::MocapSource;
use std::io::IsTerminal;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::Receiver;
use std::time::{Duration, Instant};

/// A simulated robot lured by the live rod.
pub type SimRobot = ClosedLoop<Box<dyn VelocityTracker>>;

/// How a session runs.
#[derive(Debug, Clone, Copy)]
pub struct SessionOptions {
    /// Stop after this many seconds (else when `stop` is set); checked by `config::parse_seconds`.
    pub duration_s: Option<f64>,
    /// Whether a verbal source is there to be polled.
    pub verbal_open: bool,
    /// A set-up the first frames contradict ([`crate::mocap::setup_problems`]) is an error, not a warning.
    pub strict: bool,
}

/// Runs a live session into `writer` until `stop` is set or the duration is over; returns the log time of
/// its end (ns since the session started). `robot`: a simulated robot lured by the rod (its state is
/// logged), else the robot's state comes from its rigid body in the mocap scene.
pub fn run_session(
    mocap: &mut dyn MocapSource,
    cfg: &MocapConfig,
    verbal: &Receiver<VerbalEvent>,
    writer: &mut LogWriter,
    mut robot: Option<SimRobot>,
    stop: &AtomicBool,
    opt: SessionOptions,
) -> anyhow::Result<u64> {
    let start = Instant::now();
    let since = |t: Instant| t.saturating_duration_since(start).as_nanos() as u64;
    let record_period = crate::config::seconds("mocap.record_hz", 1.0 / f64::from(cfg.record_hz), 1e-3, 10.0)
        .map_err(|(k, m)| anyhow::anyhow!("{k}: {m}"))?;
    let mut feed = Feed::new(mocap, verbal, cfg, start, opt.strict, opt.verbal_open);
    let mut next_record = start;
    let mut next_status = start + Duration::from_secs(1);
    let mut next_sim = start;
    let mut last_robot: Option<(u64, Pose)> = None;
    let mut logged_obstacles: Option<ObstaclesMsg> = None;
    let tty = std::io::stderr().is_terminal();
    let deadline = opt.duration_s.map(|d| start + Duration::from_secs_f64(d.clamp(0.0, crate::config::MAX_SESSION_S)));
    while !stop.load(Ordering::Relaxed) && deadline.is_none_or(|d| Instant::now() < d) {
        feed.poll_mocap(Duration::from_millis(5), writer)?;
        feed.poll_verbal(writer)?;
        let now = Instant::now();
        if let Some(loop_) = robot.as_mut() {
            // A stale rod leads nowhere: the robot stands.
            let goal = feed
                .fresh()
                .and_then(|f| f.roles.rod.as_ref())
                .filter(|r| r.tracked)
                .map(|r| Vec3::from_array(r.goal_m));
            let mut rod = Held(goal);
            // Real time: one navigation period per 0.1 s of wall clock.
            while next_sim <= now {
                loop_.nav_step(&mut rod)?;
                next_sim += Duration::from_millis(100);
            }
        }
        if now >= next_record {
            next_record += record_period;
            if next_record < now {
                next_record = now + record_period;
            }
            let t_ns = since(now);
            let fresh = !feed.stale();
            if let Some(f) = &feed.latest {
                let r = &f.roles;
                if let Some(m) = feed.frame_msg() {
                    writer.mocap_frame(t_ns, &m)?;
                }
                if let Some(h) = &r.human {
                    writer.human(t_ns, &HumanMsg { tracked: h.tracked && fresh, ..h.clone() })?;
                }
                if let Some(rod) = &r.rod {
                    writer.rod(t_ns, &RodMsg { tracked: rod.tracked && fresh, ..rod.clone() })?;
                }
                let msg = ObstaclesMsg { obstacles: r.obstacles.clone() };
                if !msg.obstacles.is_empty()
                    && logged_obstacles.as_ref().is_none_or(|o| moved(o, &msg, cfg.obstacle_move_m))
                {
                    writer.obstacles(t_ns, &msg)?;
                    logged_obstacles = Some(msg);
                }
            }
            match robot.as_ref() {
                Some(l) => writer.robot_state(t_ns, &RobotStateMsg::from(&l.world.state(0)))?,
                // A stale pose is not logged as the robot's state: the gap shows in `lure inspect`.
                None if !fresh => {}
                None => {
                    if let Some((pose, true)) = feed.latest.as_ref().and_then(|f| f.roles.robot) {
                        let (lin, ang) = match last_robot {
                            Some((t0, p0)) if t_ns > t0 => {
                                let dt = (t_ns - t0) as f32 * 1e-9;
                                let dq = pose.rotation * p0.rotation.inverse();
                                let (axis, angle) = dq.to_axis_angle();
                                ((pose.translation - p0.translation) / dt, axis * (crate::geom::wrap_angle(angle) / dt))
                            }
                            _ => (Vec3::ZERO, Vec3::ZERO),
                        };
                        last_robot = Some((t_ns, pose));
                        let msg = RobotStateMsg {
                            position_m: pose.translation.to_array(),
                            orientation_xyzw: pose.rotation.to_array(),
                            linear_velocity_mps: lin.to_array(),
                            angular_velocity_radps: ang.to_array(),
                            joint_positions_rad: Vec::new(),
                            joint_velocities_radps: Vec::new(),
                        };
                        writer.robot_state(t_ns, &msg)?;
                    }
                }
            }
        }
        if now >= next_status {
            next_status += Duration::from_secs(1);
            let line = format!("{:6.1} s | {}", (now - start).as_secs_f32(), feed.status());
            if tty { eprint!("\r{line}\x1b[K") } else { eprintln!("{line}") }
        }
    }
    Ok(since(Instant::now()))
}

/// A typed (or UDP) verbal command, logged at `t_ns` (when it arrived).
pub fn log_typed(writer: &mut LogWriter, t_ns: u64, text: &str) -> Result<(), LogError> {
    let v = VerbalMsg {
        text: text.to_string(),
        start_ns: t_ns,
        end_ns: t_ns,
        source: VerbalSource::Typed,
        confidence: 1.0,
    };
    writer.verbal(t_ns, &v)
}

/// Whether any obstacle moved more than `tol_m` (or turned 5 deg), or the set changed.
pub fn moved(old: &ObstaclesMsg, new: &ObstaclesMsg, tol_m: f32) -> bool {
    use ObstacleConfig as O;
    let pose = |o: &O| match o {
        O::Box { position_m, yaw_rad, .. } => (*position_m, *yaw_rad),
        O::Cylinder { position_m, .. } | O::Tire { position_m, .. } => (*position_m, 0.0),
    };
    old.obstacles.len() != new.obstacles.len()
        || old.obstacles.iter().zip(&new.obstacles).any(|(a, b)| {
            let ((pa, ya), (pb, yb)) = (pose(&a.shape), pose(&b.shape));
            a.id != b.id
                || (pa[0] - pb[0]).hypot(pa[1] - pb[1]) > tol_m
                || crate::geom::wrap_angle(ya - yb).abs() > 5f32.to_radians()
        })
}
