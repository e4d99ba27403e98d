//! The multi-obstacle course (paper V-F, Fig. 7), run live: `lure deploy --robot sim` in the course's scene,
//! fed by the project's NatNet server playing a synthetic person ([`person::CoursePerson`]) who commands by
//! voice over UDP and watches the robot through `--telemetry`; lap after lap with no reset. Each command is
//! then judged on the run's log by its scenario's criterion ([`judge`]) and the laps drawn from above
//! ([`plot`]). `lure eval course` runs it.

pub mod judge;
pub mod person;
pub mod plot;

use crate::config::{CourseConfig, MocapConfig, ObstacleConfig, ObstacleMapping, ObstacleShape, SceneConfig};
use crate::geom::Vec3;
use crate::scenario::Scenario;
use anyhow::Context;
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

/// The course in the world frame (the start at the origin, the course along +x).
#[derive(Debug, Clone)]
pub struct Layout {
    pub tires: Vec<ObstacleConfig>,
    pub the_box: ObstacleConfig,
    /// Where zigzag's path ends (past the last tire, as in the data set) and where jump over's does.
    pub zigzag_end: Vec3,
    pub jump_end: Vec3,
    /// The direction the box is jumped in.
    pub box_forward: Vec3,
    pub zigzag_station: Vec3,
    pub jump_station: Vec3,
    /// Where "go there" sends the robot, in turn: the way back, then the start.
    pub go_there_targets: Vec<Vec3>,
    pub laps: u32,
    pub subject: String,
    pub walk_mps: f32,
    pub arrived_m: f32,
    pub stop_hold_s: f32,
    pub start_wait_s: f32,
    pub timeout_s: f32,
    box_height_m: f32,
    tire_height_m: f32,
}

impl Layout {
    pub fn new(c: &CourseConfig) -> Self {
        let p = |v: [f32; 2]| Vec3::new(v[0], v[1], 0.0);
        let last = c.tires_along_m.last().copied().unwrap_or(0.0);
        Self {
            tires: c
                .tires_along_m
                .iter()
                .map(|x| ObstacleConfig::Tire {
                    position_m: [*x, 0.0],
                    outer_radius_m: c.tire_outer_radius_m,
                    width_m: c.tire_width_m,
                    height_m: c.tire_height_m,
                })
                .collect(),
            the_box: ObstacleConfig::Box { position_m: c.box_m, size_m: c.box_size_m, yaw_rad: c.box_yaw_rad },
            // The data set's paths: zigzag ends 0.9 m past the last tire, jump over 1.4 m past the box.
            zigzag_end: Vec3::new(last + 0.9, 0.0, 0.0),
            jump_end: p(c.box_m) + Vec3::new(c.box_yaw_rad.cos(), c.box_yaw_rad.sin(), 0.0) * 1.4,
            box_forward: Vec3::new(c.box_yaw_rad.cos(), c.box_yaw_rad.sin(), 0.0),
            zigzag_station: p(c.zigzag_station_m),
            jump_station: p(c.jump_station_m),
            go_there_targets: c.return_via_m.iter().map(|v| p(*v)).chain([Vec3::ZERO]).collect(),
            laps: c.laps,
            subject: c.subject.clone(),
            walk_mps: c.walk_mps,
            arrived_m: c.arrived_m,
            stop_hold_s: c.stop_hold_s,
            start_wait_s: c.start_wait_s,
            timeout_s: c.timeout_s,
            box_height_m: c.box_size_m[2],
            tire_height_m: c.tire_height_m,
        }
    }

    /// A lap's commands, in order: zigzag, stop, jump over, stop, go there to each target, stop (the data
    /// set's person, too, says stop after every command).
    pub fn lap(&self) -> Vec<Step> {
        let mut v = vec![Step::new(Scenario::Zigzag, None), Step::new(Scenario::Stop, None)];
        v.push(Step::new(Scenario::JumpOver, Some(self.jump_end)));
        v.push(Step::new(Scenario::Stop, None));
        v.extend(self.go_there_targets.iter().map(|t| Step::new(Scenario::GoThere, Some(*t))));
        v.push(Step::new(Scenario::Stop, None));
        v
    }

    /// Where the person stands to give `step` with the robot at `robot`: zigzag and jump over at their
    /// stations; go there beside the robot, 1 m toward the target and 1.6 m to its left (the data set's
    /// person: 0.8-1.8 m ahead, 1.2-2.0 m aside); stop wherever they are.
    pub fn station(&self, step: &Step, robot: Vec3) -> Option<Vec3> {
        match step.scenario {
            Scenario::Zigzag => Some(self.zigzag_station),
            Scenario::JumpOver => Some(self.jump_station),
            Scenario::GoThere => {
                let to = step.target? - robot;
                let dir = if to.length() > 1e-3 { to / to.length() } else { Vec3::X };
                Some(robot + dir * 1.0 + Vec3::new(-dir.y, dir.x, 0.0) * 1.6)
            }
            _ => None,
        }
    }

    pub fn obstacles(&self) -> Vec<ObstacleConfig> {
        self.tires.iter().cloned().chain([self.the_box.clone()]).collect()
    }

    /// The obstacles' rigid bodies in the mocap scene: `tire1` ... then `box`.
    pub fn rigid_body_names(&self) -> Vec<String> {
        (1..=self.tires.len()).map(|i| format!("tire{i}")).chain(["box".to_string()]).collect()
    }

    /// ... and where their bodies are (their centres, m) and their yaw (rad).
    pub fn rigid_body_poses(&self) -> Vec<([f32; 3], f32)> {
        let at = |o: &ObstacleConfig, h: f32| {
            let p = o.position();
            let yaw = if let ObstacleConfig::Box { yaw_rad, .. } = o { *yaw_rad } else { 0.0 };
            ([p[0], p[1], 0.5 * h], yaw)
        };
        self.tires.iter().map(|t| at(t, self.tire_height_m)).chain([at(&self.the_box, self.box_height_m)]).collect()
    }

    /// The simulator's scene: the course's obstacles on the default ground.
    pub fn scene(&self) -> SceneConfig {
        SceneConfig { name: "course".into(), obstacles: self.obstacles(), ..SceneConfig::default() }
    }

    /// The mocap mapping `lure deploy` reads the course with: the default one, the course's obstacles.
    pub fn mocap(&self) -> MocapConfig {
        let shape = |o: &ObstacleConfig| match o {
            ObstacleConfig::Box { size_m, .. } => ObstacleShape::Box { size_m: *size_m },
            ObstacleConfig::Tire { outer_radius_m, width_m, height_m, .. } => {
                ObstacleShape::Tire { outer_radius_m: *outer_radius_m, width_m: *width_m, height_m: *height_m }
            }
            ObstacleConfig::Cylinder { radius_m, height_m, .. } => {
                ObstacleShape::Cylinder { radius_m: *radius_m, height_m: *height_m }
            }
        };
        let obstacles = self
            .obstacles()
            .iter()
            .zip(self.rigid_body_names())
            .map(|(o, rigid_body)| ObstacleMapping { rigid_body, shape: shape(o), distractor: false })
            .collect();
        MocapConfig { obstacles, ..MocapConfig::default() }
    }
}

/// One command of a lap; go there with its target.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Step {
    pub scenario: Scenario,
    pub target: Option<Vec3>,
}

impl Step {
    fn new(scenario: Scenario, target: Option<Vec3>) -> Self {
        Self { scenario, target }
    }
}

/// How a course run is made.
pub struct RunSpec<'a> {
    /// The `lure` executable that runs `lure deploy`.
    pub exe: &'a Path,
    pub cfg: &'a CourseConfig,
    /// The run's directory: the scene and mapping deploy reads, its log (`course.mcap`), the report.
    pub out: &'a Path,
    /// Passed to `lure deploy` after the course's own arguments (`--policy`, `--tracker`, `--set`).
    pub deploy_args: Vec<String>,
    /// The person's keypoint jitter.
    pub seed: u64,
}

/// A run's results.
#[derive(Debug, Clone, Serialize)]
pub struct CourseReport {
    pub laps: u32,
    /// Laps with every segment a success, from the first, in a row (the paper: 5 of 5).
    pub laps_in_a_row: u32,
    pub laps_completed: u32,
    /// Per scenario: segments that met their criterion, of those commanded.
    pub segments: Vec<(Scenario, u32, u32)>,
    pub per_lap: Vec<judge::LapResult>,
    /// The deploy command, its log and the run's wall time.
    pub command: String,
    pub log: PathBuf,
    pub wall_s: f64,
    /// Deploy's control periods that overran their deadline (real time on this machine).
    pub overruns: Option<u64>,
    /// The mode deploy ended in: `damp` when the watchdog stopped the run (a fall), else where the person
    /// had finished (`drive`).
    pub ended_in: Option<String>,
}

/// Runs the course: writes the scene and the mapping, starts the person's NatNet server, runs `lure deploy
/// --robot sim` until the person has commanded every lap, then judges the log.
pub fn run(spec: &RunSpec) -> anyhow::Result<CourseReport> {
    let t0 = Instant::now();
    std::fs::create_dir_all(spec.out).with_context(|| format!("creating {}", spec.out.display()))?;
    let layout = Layout::new(spec.cfg);
    let write = |name: &str, text: String| -> anyhow::Result<PathBuf> {
        let p = spec.out.join(name);
        std::fs::write(&p, text).with_context(|| format!("writing {}", p.display()))?;
        Ok(p)
    };
    let scene = write("course-scene.toml", crate::config::to_toml(&layout.scene())?)?;
    let mapping = write("course-mocap.toml", crate::config::to_toml(&layout.mocap())?)?;
    let log = spec.out.join("course.mcap");
    let telemetry = std::net::UdpSocket::bind("127.0.0.1:0").context("binding the telemetry socket")?;
    let telemetry_port = telemetry.local_addr()?.port();
    // deploy binds the verbal port; the free one asked for here is let go just before.
    let verbal_port = std::net::UdpSocket::bind("127.0.0.1:0")?.local_addr()?.port();
    let shared = Arc::new(person::Shared::default());
    let verbal_to = std::net::SocketAddr::from(([127, 0, 0, 1], verbal_port));
    let person = person::CoursePerson::new(layout.clone(), telemetry, verbal_to, shared.clone(), spec.seed)?;
    let server = crate::mocap::server::Server::start(person, 120.0, crate::mocap::natnet::Version::V4_1)?;
    // Enough for every segment to time out.
    let bound_s = 60.0 + f64::from(spec.cfg.laps) * layout.lap().len() as f64 * f64::from(spec.cfg.timeout_s + 10.0);
    let mut args: Vec<String> = [
        "deploy",
        "--robot",
        "sim",
        "--scene",
        &scene.display().to_string(),
        "--mocap-config",
        &mapping.display().to_string(),
        "--mocap",
        &server.url(),
        "--natnet-mode",
        "unicast",
        "--verbal",
        &format!("udp://127.0.0.1:{verbal_port}"),
        "--telemetry",
        &format!("udp://127.0.0.1:{telemetry_port}"),
        "--out",
        &log.display().to_string(),
        "--duration",
        &format!("{bound_s:.0}"),
    ]
    .map(String::from)
    .to_vec();
    args.extend(spec.deploy_args.iter().cloned());
    let command = format!("lure {}", args.join(" "));
    let deploy_log = spec.out.join("course.mcap.log");
    let err = std::fs::File::create(&deploy_log).with_context(|| format!("writing {}", deploy_log.display()))?;
    eprintln!("running {command}");
    let mut child = Command::new(spec.exe)
        .args(&args)
        .stdout(Stdio::null())
        .stderr(err)
        .spawn()
        .with_context(|| format!("running {}", spec.exe.display()))?;
    let status = watch(&mut child, &shared, spec.cfg.laps)?;
    drop(server);
    anyhow::ensure!(status.success(), "{command} failed ({status}); its log: {}", deploy_log.display());
    if *shared.bad_telemetry.lock().unwrap_or_else(|e| e.into_inner()) > 0 {
        eprintln!("warning: some telemetry datagrams were not understood");
    }
    let segments = shared.segments.lock().unwrap_or_else(|e| e.into_inner()).clone();
    let track = judge::read_track(&log)?;
    let per_lap = judge::judge(&layout, &segments, &track);
    let laps_in_a_row = per_lap.iter().take_while(|l| l.success).count() as u32;
    let laps_completed = per_lap.iter().filter(|l| l.success).count() as u32;
    let mut by = Vec::new();
    for sc in [Scenario::Zigzag, Scenario::Stop, Scenario::JumpOver, Scenario::GoThere] {
        let all: Vec<&judge::SegmentResult> =
            per_lap.iter().flat_map(|l| &l.segments).filter(|s| s.scenario == sc).collect();
        by.push((sc, all.iter().filter(|s| s.success).count() as u32, all.len() as u32));
    }
    let deploy_said = std::fs::read_to_string(&deploy_log).unwrap_or_default();
    let overruns = overruns_of(&deploy_said);
    let ended_in = deploy_said
        .lines()
        .rev()
        .find(|l| l.starts_with("wrote "))
        .and_then(|l| l.rsplit("ended in ").next())
        .map(|m| m.trim().to_string());
    let report = CourseReport {
        laps: spec.cfg.laps,
        laps_in_a_row,
        laps_completed,
        segments: by,
        per_lap,
        command,
        log,
        wall_s: t0.elapsed().as_secs_f64(),
        overruns,
        ended_in,
    };
    let svg = plot::svg(&layout, &report, &track);
    write("course.svg", svg)?;
    write("course.json", serde_json::to_string_pretty(&report)? + "\n")?;
    Ok(report)
}

/// Waits for deploy, printing each command as the person gives it; once every lap is commanded, stops it
/// as Ctrl-C would (so it closes its log).
fn watch(child: &mut Child, shared: &person::Shared, laps: u32) -> anyhow::Result<std::process::ExitStatus> {
    let mut shown = 0;
    let mut done_at: Option<Instant> = None;
    loop {
        if let Some(status) = child.try_wait()? {
            return Ok(status);
        }
        {
            let segs = shared.segments.lock().unwrap_or_else(|e| e.into_inner());
            for s in &segs[shown..] {
                eprintln!(
                    "{:7.1} s  lap {}/{laps}: \"{}\" ({}), the robot at ({:.2}, {:.2})",
                    s.said_at_s, s.lap, s.words, s.scenario, s.robot_at_m[0], s.robot_at_m[1]
                );
            }
            shown = segs.len();
        }
        if shared.done.load(Ordering::Relaxed) {
            let at = *done_at.get_or_insert_with(Instant::now);
            if at.elapsed() > Duration::from_secs(1) {
                interrupt(child);
                if at.elapsed() > Duration::from_secs(20) {
                    let _ = child.kill();
                }
            }
        }
        std::thread::sleep(Duration::from_millis(200));
    }
}

/// Ctrl-C to the child (SIGINT), so that it ends its run and closes its log; elsewhere than Unix, killed.
fn interrupt(child: &mut Child) {
    #[cfg(unix)]
    {
        // SAFETY: kill(2) on our own child's pid with a valid signal number touches no memory of ours.
        let _ = unsafe { libc::kill(child.id() as libc::pid_t, libc::SIGINT) };
    }
    #[cfg(not(unix))]
    {
        let _ = child.kill();
    }
}

/// The control periods that overran, from deploy's last words ("... N overruns, ...").
fn overruns_of(log: &str) -> Option<u64> {
    let line = log.lines().rev().find(|l| l.starts_with("wrote "))?;
    let before = line.split(" overruns").next()?;
    before.rsplit(' ').next()?.parse().ok()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::ConfigFile;

    #[test]
    fn the_layout_is_the_config_and_its_mapping_names_every_obstacle() {
        let l = Layout::new(&CourseConfig::default());
        assert_eq!(l.obstacles().len(), 4);
        assert_eq!(l.rigid_body_names(), ["tire1", "tire2", "tire3", "box"]);
        assert_eq!(l.zigzag_end, Vec3::new(7.3, 0.0, 0.0));
        let m = l.mocap();
        assert!(m.validate().is_ok());
        assert_eq!(m.obstacles.len(), 4);
        // The files deploy reads parse back to the same.
        let back: MocapConfig = toml::from_str(&crate::config::to_toml(&m).unwrap()).unwrap();
        assert_eq!(back, m);
        let scene: SceneConfig = toml::from_str(&crate::config::to_toml(&l.scene()).unwrap()).unwrap();
        assert_eq!(scene.obstacles, l.obstacles());
        let lap = l.lap();
        assert_eq!(lap.len(), 7);
        assert_eq!(lap[5], Step::new(Scenario::GoThere, Some(Vec3::ZERO)));
        // The jump ends 1.4 m past the box, along its facing.
        assert!(l.jump_end.distance(Vec3::new(8.7 + 0.99, -1.5 - 0.99, 0.0)) < 0.01, "{:?}", l.jump_end);
        // For go there the person stands beside the robot, toward the target.
        let at = l.station(&lap[5], Vec3::new(-1.8, 1.4, 0.0)).unwrap();
        assert!((at.distance(Vec3::new(-1.8, 1.4, 0.0)) - 1.9).abs() < 0.05, "{at:?}");
        assert_eq!(l.station(&lap[1], Vec3::ZERO), None);
    }

    #[test]
    fn overruns_are_read_from_deploy_s_last_line() {
        let log = "x\nwrote /tmp/c.mcap (10 messages, 3.0 s): 150 control periods, 30 navigation periods, 7 overruns, 2 commands; ended in drive\n";
        assert_eq!(overruns_of(log), Some(7));
        assert_eq!(overruns_of("nothing"), None);
    }
}
