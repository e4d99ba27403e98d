//! The real-time session loop (DESIGN `live/`): on the wall clock, the mocap source polled for frames, the
//! verbal source for commands, an optional simulated robot lured by the live rod stepped in real time, the
//! session logged at the mapping's record rate, and a status line each second. `lure collect --mocap` runs
//! it; `lure deploy` will run the same loop with the policy as the goal source.

use crate::config::{MocapConfig, ObstacleConfig};
use crate::geom::{Pose, Vec3};
use crate::interaction::verbal::{Refusal, VerbalEvent};
use crate::locomotion::VelocityTracker;
use crate::locomotion::closed_loop::{ClosedLoop, Held};
use crate::log::*;
use crate::mocap::{MocapSource, Roles, roles, setup_problems};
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
    /// A set-up the first frames contradict ([`setup_problems`]) is an error, not a warning.
    pub strict: bool,
}

/// Frames looked at before the set-up check gives its verdict (it waits for the roles to be tracked).
const SETUP_CHECK_FRAMES: u32 = 30;

/// What stands in for the status line.
#[derive(Default)]
struct Status {
    frames_in_window: u32,
    window_start: Option<Instant>,
    rate_hz: f32,
    last_command: Option<(Instant, String)>,
    verbal_malformed: u64,
    /// Verbal commands refused: from a sender not allowed, too long, too fast.
    refused: [u64; 3],
    stale: bool,
    tracked: Vec<String>,
    lost: Vec<String>,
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
    let stale_after = Duration::from_secs_f64(f64::from(cfg.stale_after_s));
    let stream_timeout = Duration::from_secs_f64(f64::from(cfg.stream_timeout_s));
    let mut next_record = start;
    let mut next_status = start + Duration::from_secs(1);
    let mut next_sim = start;
    let mut latest: Option<Roles> = None;
    // The latest frame's number, Motive timestamp and arrival.
    let mut latest_frame: Option<(i32, f64, Instant)> = None;
    let mut setup_checked = 0u32;
    let mut last_frame_at = Instant::now();
    let mut stream_stopped = false;
    let mut last_robot: Option<(u64, Pose)> = None;
    let mut logged_obstacles: Option<ObstaclesMsg> = None;
    let mut status = Status::default();
    let tty = std::io::stderr().is_terminal();
    let mut verbal_open = opt.verbal_open;
    let deadline = opt.duration_s.map(|d| start + Duration::from_secs_f64(d.clamp(0.0, crate::config::MAX_SESSION_S)));
    while !stop.load(Ordering::Relaxed) && deadline.is_none_or(|d| Instant::now() < d) {
        if let Some(frame) = mocap.next_frame(Duration::from_millis(5))? {
            let now = Instant::now();
            if stream_stopped {
                let msg = format!("mocap stream resumed after {:.2} s", (now - last_frame_at).as_secs_f32());
                eprintln!("\n{msg}");
                writer.event(since(now), 2, "mocap", &msg)?;
                stream_stopped = false;
            }
            if status.stale {
                writer.event(since(now), 2, "mocap", "fresh frames again: tracked as streamed")?;
                status.stale = false;
            }
            last_frame_at = now;
            latest_frame = Some((frame.frame_number, frame.timestamp_s, now));
            let ws = *status.window_start.get_or_insert(now);
            status.frames_in_window += 1;
            if now - ws >= Duration::from_secs(1) {
                status.rate_hz = status.frames_in_window as f32 / (now - ws).as_secs_f32();
                status.frames_in_window = 0;
                status.window_start = Some(now);
            }
            let r = roles(&frame, cfg);
            status.tracked = r.tracked.clone();
            status.lost = r.lost.clone();
            // The set-up check: on the first frame that shows a problem, or once enough frames looked right.
            if setup_checked < SETUP_CHECK_FRAMES {
                setup_checked += 1;
                let problems = setup_problems(&r, cfg);
                if !problems.is_empty() {
                    setup_checked = SETUP_CHECK_FRAMES;
                    let text = problems.join("; ");
                    if opt.strict {
                        writer.event(since(now), 4, "mocap/setup", &text)?;
                        anyhow::bail!("mocap set-up (--strict): {text}");
                    }
                    eprintln!("\nwarning: mocap set-up: {text}");
                    writer.event(since(now), 3, "mocap/setup", &text)?;
                }
            }
            latest = Some(r);
        } else if !stream_stopped && last_frame_at.elapsed() > stream_timeout {
            stream_stopped = true;
            status.rate_hz = 0.0;
            let msg = format!("mocap stream stopped (no frame for {:.1} s)", cfg.stream_timeout_s);
            eprintln!("\nwarning: {msg}");
            writer.event(since(Instant::now()), 3, "mocap", &msg)?;
        }
        // No fresh frame for `stale_after_s`: what was last seen is not presented as tracked.
        if latest.is_some() && !status.stale && last_frame_at.elapsed() > stale_after {
            status.stale = true;
            let msg = format!("no fresh mocap frame for {:.3} s: logging the roles as not tracked", cfg.stale_after_s);
            writer.event(since(Instant::now()), 3, "mocap", &msg)?;
        }
        while verbal_open {
            match verbal.try_recv() {
                Ok(VerbalEvent::Line(at, text)) => {
                    log_typed(writer, since(at), &text)?;
                    status.last_command = Some((at, text));
                }
                Ok(VerbalEvent::Malformed) => status.verbal_malformed += 1,
                Ok(VerbalEvent::Refused(why)) => {
                    status.refused[match why {
                        Refusal::Sender => 0,
                        Refusal::TooLong => 1,
                        Refusal::TooFast => 2,
                    }] += 1;
                }
                Ok(VerbalEvent::Ended) | Err(std::sync::mpsc::TryRecvError::Disconnected) => {
                    eprintln!("\nverbal input ended; recording goes on (Ctrl-C to finish)");
                    verbal_open = false;
                }
                Err(std::sync::mpsc::TryRecvError::Empty) => break,
            }
        }
        let now = Instant::now();
        if let Some(loop_) = robot.as_mut() {
            // A stale rod leads nowhere: the robot stands.
            let goal = latest
                .as_ref()
                .and_then(|r| r.rod.as_ref())
                .filter(|r| r.tracked && !status.stale)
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
            let fresh = !status.stale;
            if let Some(r) = &latest {
                if let Some((frame_number, motive_timestamp_s, at)) = latest_frame.filter(|_| fresh) {
                    writer.mocap_frame(
                        t_ns,
                        &MocapFrameMsg { frame_number, motive_timestamp_s, received_ns: since(at) },
                    )?;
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
                    if let Some((pose, true)) = latest.as_ref().and_then(|r| r.robot) {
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
            let s = mocap.stats();
            let last = status
                .last_command
                .as_ref()
                .map_or("-".to_string(), |(at, t)| format!("\"{t}\" ({:.1} s ago)", at.elapsed().as_secs_f32()));
            let [refused_sender, refused_long, refused_fast] = status.refused;
            let line = format!(
                "{:6.1} s | mocap {:5.1} Hz{} | tracked {} | lost {} | last command {} | malformed {} stale {} missed {} \
                 unconfirmed {} resyncs {} foreign {} | verbal bad {} refused {}/{}/{} (sender/long/fast)",
                (now - start).as_secs_f32(),
                status.rate_hz,
                if status.stale { " STALE" } else { "" },
                if status.tracked.is_empty() { "-".into() } else { status.tracked.join(",") },
                if status.lost.is_empty() { "-".into() } else { status.lost.join(",") },
                last,
                s.malformed,
                s.stale,
                s.missed,
                s.unconfirmed,
                s.resyncs,
                s.foreign,
                status.verbal_malformed,
                refused_sender,
                refused_long,
                refused_fast,
            );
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
