//! `lure collect`: record a luring session. Live, from an OptiTrack NatNet stream and verbal commands
//! typed or sent as UDP lines; or synthetic, played by the human model and rod handler in the simulator
//! (`human`), the embedded default. Both write the same MCAP schema.

use super::SetupArgs;
use crate::config::{self, MocapConfig, PlannerConfig, SyntheticConfig};
use crate::geom::{Pose, Vec3};
use crate::human::{self, SCENARIOS};
use crate::interaction::verbal::{self, VerbalEvent, VerbalSpec};
use crate::locomotion::closed_loop::{ClosedLoop, GoalSource};
use crate::locomotion::policy::{TrackerChoice, tracker_factory};
use crate::log::*;
use crate::mocap::client::{Mode, NatNetClient};
use crate::mocap::{MocapSource, Roles, roles};
use crate::sim::{PhysicalParams, SimWorld};
use anyhow::Context;
use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// Where the robot's state comes from in a live session.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum RobotSource {
    /// The robot's rigid body in the mocap scene (pose; velocities by differences).
    Mocap,
    /// A simulated robot lured by the live rod (planner and tracker in the simulator, in real time).
    Sim,
}

#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(flatten)]
    pub setup: SetupArgs,
    /// Live: the NatNet server (Motive), natnet://HOST[:PORT] (PORT: its command port, default 1510).
    #[arg(long, value_name = "URL", conflicts_with = "synthetic")]
    pub mocap: Option<String>,
    /// How Motive streams frames.
    #[arg(long, value_enum, default_value_t = Mode::Multicast)]
    pub natnet_mode: Mode,
    /// Live: verbal commands from `stdin` (one per line, stamped at Enter), `udp://ADDR:PORT` (text lines), or `none`.
    #[arg(long, default_value = "stdin")]
    pub verbal: VerbalSpec,
    /// Live: where the robot's state comes from.
    #[arg(long, value_enum, default_value_t = RobotSource::Mocap)]
    pub robot_source: RobotSource,
    /// The mocap mapping [default: configs/mocap.toml, else the embedded copy].
    #[arg(long, value_name = "FILE")]
    pub mocap_config: Option<PathBuf>,
    /// Override a mocap mapping value, e.g. `up_axis="z"`.
    #[arg(long = "mset", value_name = "KEY=VALUE")]
    pub mocap_sets: Vec<String>,
    /// Synthetic sessions: the human model, rod handler and robot in the simulator.
    #[arg(long)]
    pub synthetic: bool,
    /// Synthetic: the rod handler's config [default: configs/synthetic.toml, else the embedded copy].
    #[arg(long, value_name = "FILE", requires = "synthetic")]
    pub synthetic_config: Option<PathBuf>,
    /// Synthetic: override a rod-handler value, e.g. `rod_lead_m.jump-over=0.9`.
    #[arg(long = "sset", value_name = "KEY=VALUE", requires = "synthetic")]
    pub synthetic_sets: Vec<String>,
    /// Scenario: one of stop, go-there, come-here, follow-me, come-around, jump-over, zigzag (synthetic: or `all`).
    #[arg(long, default_value = "go-there")]
    pub scenario: String,
    /// Subject id (synthetic: 1, 2, 3 ... choose a style; 1 is the main demonstrator).
    #[arg(long, default_value = "1")]
    pub subject: String,
    /// Synthetic: episodes per scenario.
    #[arg(long, default_value_t = 4)]
    pub episodes: usize,
    /// Synthetic: write the default data set under --out (s1/: subject 1, 30 episodes per scenario;
    /// s2/, s3/: 3 each), ignoring --scenario, --subject and --episodes.
    #[arg(long)]
    pub dataset: bool,
    /// The simulated robot's tracker: a learned one's file from `lure train tracker`, `trot` (the model-based
    /// trot controller) or `shipped` (assets/policies/tracker.safetensors).
    #[arg(long, value_name = "FILE|trot|shipped", default_value = "shipped")]
    pub policy: TrackerChoice,
    /// Change a run-time option of a learned tracker's record for this run (repeatable):
    /// `prior_terrain_margin_m`, `prior_follow_terrain`, `yaw_rate_integral_per_s`, `yaw_rate_integral_max_radps`.
    #[arg(long = "tracker-set", value_name = "KEY=VALUE")]
    pub tracker_sets: Vec<String>,
    /// Synthetic: print only failed tries and the summary.
    #[arg(long)]
    pub quiet: bool,
    /// Synthetic: tries per episode; a failed demonstration is re-done with a new layout.
    #[arg(long, default_value_t = 6)]
    pub tries: usize,
    /// Synthetic: keep an episode's last try even when it failed its scenario's criterion.
    #[arg(long)]
    pub keep_failed: bool,
    /// Synthetic: seed of the layouts and the person's variability.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Output: live, FILE.mcap; synthetic, a directory (one file per episode) or FILE.mcap (one episode).
    #[arg(long)]
    pub out: PathBuf,
    /// Live: stop after this many seconds (else at Ctrl-C).
    #[arg(long)]
    pub duration: Option<f64>,
}

pub fn run(a: Args) -> anyhow::Result<ExitCode> {
    if a.synthetic {
        return synthetic(a);
    }
    let Some(url) = a.mocap.clone() else {
        anyhow::bail!("give --mocap natnet://HOST[:PORT] for a live session, or --synthetic");
    };
    anyhow::ensure!(
        SCENARIOS.contains(&a.scenario.as_str()),
        "--scenario `{}`: expected one of {}",
        a.scenario,
        SCENARIOS.join(", ")
    );
    live(a, &url)
}

/// The default data set (`--dataset`): subject 1 demonstrates every scenario for under an hour, subjects
/// 2 and 3 for about five minutes each (the paper's new-user experiment, V-D).
pub const DATASET: [(&str, usize); 3] = [("1", 30), ("2", 3), ("3", 3)];

fn synthetic(a: Args) -> anyhow::Result<ExitCode> {
    let setup = a.setup.load()?;
    let planner = config::load::<PlannerConfig>(None, &[])?.value;
    let synthetic_cfg = config::load::<SyntheticConfig>(a.synthetic_config.as_deref(), &a.synthetic_sets)?.value;
    let scenarios: Vec<&str> = if a.scenario == "all" || a.dataset {
        SCENARIOS.to_vec()
    } else {
        let s = SCENARIOS
            .iter()
            .find(|s| **s == a.scenario)
            .with_context(|| format!("--scenario `{}`: expected all or one of {}", a.scenario, SCENARIOS.join(", ")))?;
        vec![*s]
    };
    let single_file = a.out.extension().is_some_and(|e| e == "mcap");
    anyhow::ensure!(
        !single_file || (scenarios.len() == 1 && a.episodes == 1 && !a.dataset),
        "--out {} is one file: give a directory for several episodes or scenarios",
        a.out.display()
    );
    // (subject, episodes per scenario, directory)
    let jobs: Vec<(String, usize, PathBuf)> = if a.dataset {
        DATASET.iter().map(|(s, n)| (s.to_string(), *n, a.out.join(format!("s{s}")))).collect()
    } else {
        vec![(a.subject.clone(), a.episodes, a.out.clone())]
    };
    let make_tracker = tracker_factory(&a.policy, &a.tracker_sets, &setup.sim_cfg, &setup.model);
    eprintln!("robot tracker: {}", make_tracker()?.name());
    let t0 = Instant::now();
    let (mut total_s, mut ok, mut n, mut failed_tries, mut dropped) = (0.0, 0, 0, 0, 0);
    for (subject, episodes, dir) in &jobs {
        if !single_file {
            std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        }
        let style = human::Style::for_subject(subject);
        for scenario in &scenarios {
            for k in 0..*episodes {
                let path =
                    if single_file { dir.clone() } else { dir.join(format!("s{subject}-{scenario}-{k:03}.mcap")) };
                // As at a real session, a demonstration that went wrong is done again (a new layout), up to
                // `--tries` times; with --keep-failed the last try is kept whatever happened.
                for attempt in 0..a.tries.max(1) {
                    let seed = a
                        .seed
                        .wrapping_mul(1_000_003)
                        .wrapping_add(subject.bytes().map(u64::from).sum::<u64>() * 7_000_003)
                        .wrapping_add(
                            human::scenario_index(scenario) as u64 * 100_003 + k as u64 * 101 + attempt as u64,
                        );
                    let episode = human::EpisodeSetup {
                        setup: &setup,
                        planner: &planner,
                        synthetic: &synthetic_cfg,
                        scenario,
                        subject,
                        style: &style,
                        seed,
                        tracker: &make_tracker,
                    };
                    let report = human::record_episode(&episode, &path)
                        .with_context(|| format!("recording {}", path.display()))?;
                    let last = attempt + 1 == a.tries.max(1);
                    if !a.quiet || !report.success {
                        eprintln!(
                            "{} {scenario:<12} episode {k:>3} try {}: {:5.1} s, {} ({})",
                            path.display(),
                            attempt + 1,
                            report.duration_s,
                            if report.success { "success" } else { "failed" },
                            report.detail
                        );
                    }
                    if report.success || (last && a.keep_failed) {
                        total_s += report.duration_s;
                        n += 1;
                        ok += usize::from(report.success);
                        break;
                    }
                    failed_tries += 1;
                    if last {
                        std::fs::remove_file(&path).with_context(|| format!("removing failed {}", path.display()))?;
                        eprintln!("{} dropped: no successful demonstration in {} tries", path.display(), a.tries);
                        dropped += 1;
                    }
                }
            }
        }
    }
    eprintln!(
        "{n} episodes kept, {:.1} min of demonstrations, {ok}/{n} meet their scenario's success criterion ({failed_tries} failed tries re-done, {dropped} episodes dropped); {:.1} s",
        total_s / 60.0,
        t0.elapsed().as_secs_f64()
    );
    if a.dataset {
        eprintln!("see it with: lure inspect {}", a.out.display());
    }
    Ok(ExitCode::SUCCESS)
}

/// The live rod as a goal source for a simulated robot.
struct LiveRod(Option<Vec3>);

impl GoalSource for LiveRod {
    fn goal(&mut self, _world: &SimWorld, _robot: usize) -> Option<Vec3> {
        self.0
    }
}

/// What the status line shows.
#[derive(Default)]
struct Status {
    frames_in_window: u32,
    window_start: Option<Instant>,
    rate_hz: f32,
    last_command: Option<(Instant, String)>,
    verbal_malformed: u64,
    tracked: Vec<String>,
    lost: Vec<String>,
}

fn live(a: Args, url: &str) -> anyhow::Result<ExitCode> {
    let loaded = config::load::<MocapConfig>(a.mocap_config.as_deref(), &a.mocap_sets)?;
    let cfg = loaded.value;
    let setup = a.setup.load()?;
    let planner = config::load::<PlannerConfig>(None, &[])?.value;
    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = stop.clone();
        // A second Ctrl-C while finishing is ignored: the file is finalised either way.
        ctrlc::set_handler(move || stop.store(true, Ordering::Relaxed)).context("installing the Ctrl-C handler")?;
    }
    eprintln!("connecting to {url} ({:?}) ...", a.natnet_mode);
    let mut source = NatNetClient::connect(url, a.natnet_mode, &cfg)?;
    eprintln!(
        "connected: {} {} (NatNet {}), mapping {}",
        source.info.app_name,
        source.info.app_version,
        source.info.natnet_version,
        loaded.source.describe()
    );
    let verbal = verbal::start(&a.verbal).with_context(|| format!("--verbal {:?}", a.verbal))?;
    let info = SessionInfo::new(
        SessionSource::Live,
        &a.subject,
        vec![a.scenario.clone()],
        &setup.model.name,
        &setup.robot_cfg.joint_names,
        format!("lure collect --mocap {url}, robot from {:?}", a.robot_source),
    );
    let mut writer = LogWriter::create(&a.out, &info, 0, WriterOptions::default())?;
    writer.marker(0, &MarkerMsg { kind: MarkerKind::ScenarioStart, scenario: a.scenario.clone(), episode: 0 })?;

    // The simulated robot, when asked for: standing at the origin until the rod is seen.
    let mut sim = match a.robot_source {
        RobotSource::Sim => {
            let mut world = SimWorld::new(&setup.sim_cfg, &setup.robot_cfg, setup.model.clone(), &setup.scene);
            let start = world.spawn_pose([0.0, 0.0]);
            world.add_robot(start, PhysicalParams::nominal(&setup.robot_cfg));
            let tracker = tracker_factory(&a.policy, &a.tracker_sets, &setup.sim_cfg, &setup.model)()?;
            eprintln!("simulated robot, tracker: {}", tracker.name());
            Some(ClosedLoop::new(world, vec![tracker], planner))
        }
        RobotSource::Mocap => None,
    };
    let start = Instant::now();
    let since = |t: Instant| t.saturating_duration_since(start).as_nanos() as u64;
    let record_period = Duration::from_secs_f32(1.0 / cfg.record_hz);
    let mut next_record = start;
    let mut next_status = start + Duration::from_secs(1);
    let mut next_sim = start;
    let mut latest: Option<Roles> = None;
    let mut last_frame_at = Instant::now();
    let mut stream_stopped = false;
    let mut last_robot: Option<(u64, Pose)> = None;
    let mut logged_obstacles: Option<ObstaclesMsg> = None;
    let mut status = Status::default();
    let tty = std::io::stderr().is_terminal();
    let mut verbal_open = !matches!(a.verbal, VerbalSpec::None);
    let deadline = a.duration.map(|d| start + Duration::from_secs_f64(d.max(0.0)));
    while !stop.load(Ordering::Relaxed) && deadline.is_none_or(|d| Instant::now() < d) {
        if let Some(frame) = source.next_frame(Duration::from_millis(5))? {
            let now = Instant::now();
            if stream_stopped {
                eprintln!("\nmocap stream resumed after {:.2} s", (now - last_frame_at).as_secs_f32());
                stream_stopped = false;
            }
            last_frame_at = now;
            let ws = *status.window_start.get_or_insert(now);
            status.frames_in_window += 1;
            if now - ws >= Duration::from_secs(1) {
                status.rate_hz = status.frames_in_window as f32 / (now - ws).as_secs_f32();
                status.frames_in_window = 0;
                status.window_start = Some(now);
            }
            let r = roles(&frame, &cfg);
            status.tracked = r.tracked.clone();
            status.lost = r.lost.clone();
            latest = Some(r);
        } else if !stream_stopped && last_frame_at.elapsed().as_secs_f32() > cfg.stream_timeout_s {
            stream_stopped = true;
            status.rate_hz = 0.0;
            eprintln!("\nwarning: mocap stream stopped (no frame for {:.1} s)", cfg.stream_timeout_s);
        }
        while verbal_open {
            match verbal.rx.try_recv() {
                Ok(VerbalEvent::Line(at, text)) => {
                    let t_ns = since(at);
                    let v = VerbalMsg {
                        text: text.clone(),
                        start_ns: t_ns,
                        end_ns: t_ns,
                        source: VerbalSource::Typed,
                        confidence: 1.0,
                    };
                    writer.verbal(t_ns, &v)?;
                    status.last_command = Some((at, text));
                }
                Ok(VerbalEvent::Malformed) => status.verbal_malformed += 1,
                Ok(VerbalEvent::Ended) | Err(std::sync::mpsc::TryRecvError::Disconnected) => {
                    eprintln!("\nverbal input ended; recording goes on (Ctrl-C to finish)");
                    verbal_open = false;
                }
                Err(std::sync::mpsc::TryRecvError::Empty) => break,
            }
        }
        let now = Instant::now();
        if let Some(loop_) = sim.as_mut() {
            let goal =
                latest.as_ref().and_then(|r| r.rod.as_ref()).filter(|r| r.tracked).map(|r| Vec3::from_array(r.goal_m));
            let mut rod = LiveRod(goal);
            // Real time: one navigation period per 0.1 s of wall clock.
            while next_sim <= now {
                loop_.nav_step(&mut rod);
                next_sim += Duration::from_millis(100);
            }
        }
        if now >= next_record {
            next_record += record_period;
            if next_record < now {
                next_record = now + record_period;
            }
            let t_ns = since(now);
            if let Some(r) = &latest {
                if let Some(h) = &r.human {
                    writer.human(t_ns, h)?;
                }
                if let Some(rod) = &r.rod {
                    writer.rod(t_ns, rod)?;
                }
                let msg = ObstaclesMsg { obstacles: r.obstacles.clone() };
                if !msg.obstacles.is_empty()
                    && logged_obstacles.as_ref().is_none_or(|o| moved(o, &msg, cfg.obstacle_move_m))
                {
                    writer.obstacles(t_ns, &msg)?;
                    logged_obstacles = Some(msg);
                }
            }
            match sim.as_ref() {
                Some(l) => writer.robot_state(t_ns, &RobotStateMsg::from(&l.world.state(0)))?,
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
            let s = source.stats();
            let last = status
                .last_command
                .as_ref()
                .map_or("-".to_string(), |(at, t)| format!("\"{t}\" ({:.1} s ago)", at.elapsed().as_secs_f32()));
            let line = format!(
                "{:6.1} s | mocap {:5.1} Hz | tracked {} | lost {} | last command {} | malformed {} stale {} missed {} verbal-bad {}",
                (now - start).as_secs_f32(),
                status.rate_hz,
                if status.tracked.is_empty() { "-".into() } else { status.tracked.join(",") },
                if status.lost.is_empty() { "-".into() } else { status.lost.join(",") },
                last,
                s.malformed,
                s.stale,
                s.missed,
                status.verbal_malformed,
            );
            if tty { eprint!("\r{line}\x1b[K") } else { eprintln!("{line}") }
        }
    }
    let end_ns = since(Instant::now());
    writer.marker(end_ns, &MarkerMsg { kind: MarkerKind::ScenarioEnd, scenario: a.scenario.clone(), episode: 0 })?;
    let messages = writer.finish()?;
    let s = source.stats();
    eprintln!(
        "\nwrote {} ({messages} messages, {:.1} s; {} frames, {} malformed, {} stale, {} missed)",
        a.out.display(),
        end_ns as f64 * 1e-9,
        s.frames,
        s.malformed,
        s.stale,
        s.missed
    );
    Ok(ExitCode::SUCCESS)
}

/// Whether any obstacle moved more than `tol_m` (or turned 5 deg), or the set changed.
fn moved(old: &ObstaclesMsg, new: &ObstaclesMsg, tol_m: f32) -> bool {
    use crate::config::ObstacleConfig as O;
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
