//! `lure deploy`: the runtime next to the robot. Live mocap keypoints and verbal commands in; navigation
//! goals, velocity commands and joint targets out, to the simulated robot, a Unitree Go2 over DDS, or none
//! (`dry-run`).

use crate::config::{self, DeployConfig, MocapConfig, Overrides, PlannerConfig};
use crate::deploy::go2_dds::Go2Dds;
use crate::deploy::robot::{DryRun, JointCommand, Robot, SimRobotIo};
use crate::deploy::runtime::{Deployment, Inputs, run as run_loop};
use crate::interaction::text::{CachedEncoder, EncoderSpec};
use crate::interaction::verbal::{self, VerbalSpec};
use crate::locomotion::policy::{TrackerChoice, tracker_factory};
use crate::log::*;
use crate::mocap::client::{Mode, NatNetClient};
use crate::nav::policy::NavPolicy;
use anyhow::Context;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

/// The robot the runtime drives.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum RobotChoice {
    /// The rapier robot in real time, seen only through simulated sensors.
    Sim,
    /// No robot: the loop runs and logs what it would send.
    DryRun,
    /// A Unitree Go2 over DDS, on this network interface (a name or an address; empty: every one).
    Go2(String),
}

impl std::str::FromStr for RobotChoice {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "sim" => Ok(Self::Sim),
            "dry-run" => Ok(Self::DryRun),
            s if s == "go2" || s.starts_with("go2:") => {
                Ok(Self::Go2(s.trim_start_matches("go2").trim_start_matches(':').into()))
            }
            _ => Err(format!("`{s}`: expected sim, dry-run or go2[:IFACE]")),
        }
    }
}

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Robot config file [default: configs/robot.toml, else the embedded copy] (`--robot` names the robot
    /// driven here).
    #[arg(long = "robot-config", value_name = "FILE")]
    pub robot_config: Option<PathBuf>,
    /// Simulator config file [default: configs/sim.toml, else the embedded copy].
    #[arg(long = "sim-config", value_name = "FILE")]
    pub sim_config: Option<PathBuf>,
    /// The simulated robot's scene (`--robot sim`): a name under configs/scenes/ or a TOML file.
    #[arg(long, value_name = "NAME|FILE", default_value = "flat")]
    pub scene: String,
    /// Override a config value, the config named first: `deploy.watchdog.max_tilt_rad=0.8`,
    /// `mocap.up_axis="z"`, `robot.pd.kp_nm_per_rad=30`, `tracker.prior_terrain_margin_m=0.05`.
    #[arg(long = "set", value_name = "CONFIG.KEY=VALUE")]
    pub sets: Vec<String>,
    /// The navigation policy: a file from `lure train nav`, or `shipped` (assets/policies/nav.safetensors).
    #[arg(long, value_name = "FILE|shipped", default_value = "shipped")]
    pub policy: String,
    /// The NatNet server (Motive), natnet://HOST[:PORT].
    #[arg(long, value_name = "URL")]
    pub mocap: String,
    /// How Motive streams frames.
    #[arg(long, value_enum, default_value_t = Mode::Multicast)]
    pub natnet_mode: Mode,
    /// Verbal commands: `stdin`, `udp://ADDR:PORT` (text lines), `wav:FILE` (a recording played in real time
    /// through Silero VAD and Whisper; configs/speech.toml) or `none`.
    #[arg(long, default_value = "stdin")]
    pub verbal: VerbalSpec,
    /// The robot: `sim` (real-time simulator through simulated sensors), `dry-run`, or `go2[:IFACE]`.
    #[arg(long, value_name = "sim|dry-run|go2[:IFACE]")]
    pub robot: RobotChoice,
    /// The mocap mapping [default: configs/mocap.toml]; `--set mocap.KEY=VALUE`.
    #[arg(long, value_name = "FILE")]
    pub mocap_config: Option<PathBuf>,
    /// The runtime's config [default: configs/deploy.toml]; `--set deploy.KEY=VALUE`.
    #[arg(long = "deploy-config", value_name = "FILE")]
    pub deploy_config: Option<PathBuf>,
    /// The velocity tracker.
    #[arg(long, value_name = "FILE|trot|shipped", default_value = "shipped")]
    pub tracker: TrackerChoice,
    /// The text encoder (must be the policy's).
    #[arg(long, value_name = "SPEC", default_value = "minilm")]
    pub encoder: EncoderSpec,
    /// The run's log.
    #[arg(long, value_name = "RUN.mcap")]
    pub out: PathBuf,
    /// Send the runtime's state, one JSON datagram per navigation period, to udp://HOST:PORT (for a
    /// dashboard or an experiment's script; `lure eval course` watches the robot through it).
    #[arg(long, value_name = "udp://HOST:PORT")]
    pub telemetry: Option<String>,
    /// Stop after this many seconds (else at Ctrl-C).
    #[arg(long, value_parser = crate::config::parse_seconds)]
    pub duration: Option<f64>,
}

pub fn run(a: Args) -> anyhow::Result<ExitCode> {
    let sets = Overrides::parse(&a.sets, &["robot", "sim", "scene", "mocap", "deploy", "tracker", "speech"])?;
    let setup = crate::sim::Setup::load(a.robot_config.as_deref(), a.sim_config.as_deref(), &a.scene, &sets)?;
    let cfg = config::load::<DeployConfig>(a.deploy_config.as_deref(), &sets.of("deploy"))?.value;
    let mocap_cfg = config::load::<MocapConfig>(a.mocap_config.as_deref(), &sets.of("mocap"))?.value;
    let planner = config::load::<PlannerConfig>(None, &[])?.value;
    let policy_path = crate::nav::policy::policy_file(&a.policy)?;
    let meta = NavPolicy::read_meta(&policy_path)?;
    let policy = NavPolicy::load(&policy_path, &meta.layout)?;
    let mut encoder = CachedEncoder::new(a.encoder.load()?);
    anyhow::ensure!(
        encoder.identity() == meta.layout.encoder,
        "--encoder: {} embeds as `{}`, the policy {} was trained with `{}`",
        a.encoder,
        encoder.identity(),
        policy_path.display(),
        meta.layout.encoder
    );
    let mut tracker = tracker_factory(&a.tracker, &sets.of("tracker"), &setup.sim_cfg, &setup.model)()?;
    let standing = setup.robot_cfg.standing_rad();
    let mut robot: Box<dyn Robot> = match &a.robot {
        RobotChoice::Sim => Box::new(SimRobotIo::new(&setup, &cfg, 1)),
        RobotChoice::Go2(iface) => {
            eprintln!("joining the Go2's DDS domain {} ...", cfg.go2.domain_id);
            Box::new(Go2Dds::connect(iface, &cfg.go2).with_context(|| format!("--robot {:?}", a.robot))?)
        }
        RobotChoice::DryRun => Box::new(DryRun::new(standing)),
    };
    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = stop.clone();
        ctrlc::set_handler(move || stop.store(true, Ordering::Relaxed)).context("installing the Ctrl-C handler")?;
    }
    eprintln!("connecting to {} ({:?}) ...", a.mocap, a.natnet_mode);
    let mut mocap = NatNetClient::connect(&a.mocap, a.natnet_mode, &mocap_cfg)?;
    let speech = config::load::<crate::config::SpeechConfig>(None, &sets.of("speech"))?.value;
    let verbal =
        verbal::start(&a.verbal, &mocap_cfg.verbal, &speech).with_context(|| format!("--verbal {:?}", a.verbal))?;
    let info = SessionInfo::new(
        SessionSource::Live,
        "deploy",
        Vec::new(),
        &setup.model.name,
        &setup.robot_cfg.joint_names,
        format!("lure deploy --policy {} --robot {:?}, tracker {}", policy_path.display(), a.robot, tracker.name()),
    );
    let mut writer = LogWriter::create(&a.out, &info, 0, WriterOptions::default())?;
    eprintln!(
        "deploying {} (trained by {}) on {}; tracker {}{}",
        policy_path.display(),
        meta.method,
        robot.name(),
        tracker.name(),
        if robot.own_mocap() {
            format!(
                "; the mocap body `{}` is ignored (the simulator reports its robot's pose)",
                mocap_cfg.robot.rigid_body
            )
        } else {
            String::new()
        }
    );
    let mut telemetry = a.telemetry.as_deref().map(crate::deploy::telemetry::Telemetry::open).transpose()?;
    let mut deployment = Deployment {
        setup: &setup,
        cfg: &cfg,
        planner: &planner,
        mocap_cfg: &mocap_cfg,
        policy: &policy,
        encoder: &mut encoder,
        tracker: tracker.as_mut(),
        robot: robot.as_mut(),
        telemetry: telemetry.as_mut(),
    };
    let mut inputs = Inputs { mocap: &mut mocap, verbal: &verbal.rx };
    let result = run_loop(&mut deployment, &mut inputs, &mut writer, &stop, a.duration);
    // Whatever happened, the robot is damped before the program ends.
    let _ = robot.send(&JointCommand::Damp);
    let summary = result?;
    let messages = writer.finish()?;
    eprintln!(
        "wrote {} ({messages} messages, {:.1} s): {} control periods, {} navigation periods, {} overruns, {} commands; ended in {}",
        a.out.display(),
        summary.end_ns as f64 * 1e-9,
        summary.control_ticks,
        summary.nav_ticks,
        summary.overruns,
        summary.commands,
        summary.final_mode
    );
    Ok(ExitCode::SUCCESS)
}
