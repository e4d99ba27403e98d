//! `lure collect`: record a luring session. Live, from an OptiTrack NatNet stream and verbal commands
//! typed or sent as UDP lines; or synthetic, played by the human model and rod handler in the simulator
//! (`human`), the embedded default. Both write the same MCAP schema.

use super::SetupArgs;
use crate::config::{self, MocapConfig, PlannerConfig, SyntheticConfig};
use crate::human;
use crate::interaction::verbal::{self, VerbalSpec};
use crate::live::{self, SessionOptions};
use crate::locomotion::closed_loop::ClosedLoop;
use crate::locomotion::policy::{TrackerChoice, tracker_factory};
use crate::log::*;
use crate::mocap::MocapSource;
use crate::mocap::client::{Mode, NatNetClient};
use crate::scenario::{Scenario, ScenarioChoice};
use crate::sim::{PhysicalParams, SimWorld};
use anyhow::Context;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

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
    /// Live: verbal commands from `stdin` (one per line, stamped at Enter), `udp://ADDR:PORT` (text lines),
    /// `wav:FILE` (a recording played in real time through Silero VAD and Whisper; configs/speech.toml), or `none`.
    #[arg(long, default_value = "stdin")]
    pub verbal: VerbalSpec,
    /// Live: where the robot's state comes from.
    #[arg(long, value_enum, default_value_t = RobotSource::Mocap)]
    pub robot_source: RobotSource,
    /// The mocap mapping [default: configs/mocap.toml, else the embedded copy]; override keys with
    /// `--set mocap.KEY=VALUE`, e.g. `mocap.up_axis="z"`.
    #[arg(long, value_name = "FILE")]
    pub mocap_config: Option<PathBuf>,
    /// Synthetic sessions: the human model, rod handler and robot in the simulator.
    #[arg(long)]
    pub synthetic: bool,
    /// Synthetic: the rod handler's config [default: configs/synthetic.toml, else the embedded copy];
    /// override keys with `--set synthetic.KEY=VALUE`, e.g. `synthetic.rod_lead_m.jump-over=0.9`.
    #[arg(long, value_name = "FILE", requires = "synthetic")]
    pub synthetic_config: Option<PathBuf>,
    /// Scenario: one of stop, go-there, come-here, follow-me, come-around, jump-over, zigzag (synthetic: or `all`).
    #[arg(long, value_name = "NAME|all", default_value = "go-there")]
    pub scenario: ScenarioChoice,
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
    /// trot controller) or `shipped` (assets/policies/tracker.safetensors); its run-time options with
    /// `--set tracker.KEY=VALUE`.
    #[arg(long, value_name = "FILE|trot|shipped", default_value = "shipped")]
    pub policy: TrackerChoice,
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
    #[arg(long, value_parser = crate::config::parse_seconds)]
    pub duration: Option<f64>,
    /// Live: a set-up the first frames contradict (the person's pelvis not about 1 m above the floor, the
    /// rod or robot far above it: the wrong `mocap.up_axis`, or centimetres) is an error, not a warning.
    #[arg(long)]
    pub strict: bool,
}

pub fn run(a: Args) -> anyhow::Result<ExitCode> {
    if a.synthetic {
        return synthetic(a);
    }
    let Some(url) = a.mocap.clone() else {
        anyhow::bail!("give --mocap natnet://HOST[:PORT] for a live session, or --synthetic");
    };
    let ScenarioChoice::One(scenario) = a.scenario else {
        anyhow::bail!("--scenario all: a live session records one scenario (one of {})", Scenario::names());
    };
    live(a, &url, scenario)
}

/// The default data set (`--dataset`): subject 1 demonstrates every scenario for under an hour, subjects
/// 2, 3 and 4 for about five minutes each (the new users of the paper's adaptation experiment, V-D).
pub const DATASET: [(&str, usize); 4] = [("1", 30), ("2", 3), ("3", 3), ("4", 3)];

fn synthetic(a: Args) -> anyhow::Result<ExitCode> {
    let sets = a.setup.overrides(&["robot", "sim", "scene", "synthetic", "tracker"])?;
    let setup = a.setup.load(&sets)?;
    let planner = config::load::<PlannerConfig>(None, &[])?.value;
    let synthetic_cfg = config::load::<SyntheticConfig>(a.synthetic_config.as_deref(), &sets.of("synthetic"))?.value;
    let scenarios = if a.dataset { Scenario::ALL.to_vec() } else { a.scenario.scenarios() };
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
    let make_tracker = tracker_factory(&a.policy, &sets.of("tracker"), &setup.sim_cfg, &setup.model);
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
                        .wrapping_add(scenario.index() as u64 * 100_003 + k as u64 * 101 + attempt as u64);
                    let episode = human::EpisodeSetup {
                        setup: &setup,
                        planner: &planner,
                        synthetic: &synthetic_cfg,
                        scenario: *scenario,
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

fn live(a: Args, url: &str, scenario: Scenario) -> anyhow::Result<ExitCode> {
    let sets = a.setup.overrides(&["robot", "sim", "scene", "mocap", "tracker", "speech"])?;
    let loaded = config::load::<MocapConfig>(a.mocap_config.as_deref(), &sets.of("mocap"))?;
    let cfg = loaded.value;
    let setup = a.setup.load(&sets)?;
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
    let speech = config::load::<crate::config::SpeechConfig>(None, &sets.of("speech"))?.value;
    let verbal = verbal::start(&a.verbal, &cfg.verbal, &speech).with_context(|| format!("--verbal {:?}", a.verbal))?;
    let info = SessionInfo::new(
        SessionSource::Live,
        &a.subject,
        vec![scenario.name().to_string()],
        &setup.model.name,
        &setup.robot_cfg.joint_names,
        format!("lure collect --mocap {url}, robot from {:?}", a.robot_source),
    );
    let mut writer = LogWriter::create(&a.out, &info, 0, WriterOptions::default())?;
    writer
        .marker(0, &MarkerMsg { kind: MarkerKind::ScenarioStart, scenario: scenario.name().to_string(), episode: 0 })?;

    // The simulated robot, when asked for: standing at the origin until the rod is seen.
    let sim = match a.robot_source {
        RobotSource::Sim => {
            let mut world = SimWorld::new(&setup.sim_cfg, &setup.robot_cfg, setup.model.clone(), &setup.scene);
            let start = world.spawn_pose([0.0, 0.0]);
            world.add_robot(start, PhysicalParams::nominal(&setup.robot_cfg));
            let tracker = tracker_factory(&a.policy, &sets.of("tracker"), &setup.sim_cfg, &setup.model)()?;
            eprintln!("simulated robot, tracker: {}", tracker.name());
            Some(ClosedLoop::new(world, vec![tracker], planner))
        }
        RobotSource::Mocap => None,
    };
    let session =
        SessionOptions { duration_s: a.duration, verbal_open: !matches!(a.verbal, VerbalSpec::None), strict: a.strict };
    let end_ns = live::run_session(&mut source, &cfg, &verbal.rx, &mut writer, sim, &stop, session)?;
    writer.marker(
        end_ns,
        &MarkerMsg { kind: MarkerKind::ScenarioEnd, scenario: scenario.name().to_string(), episode: 0 },
    )?;
    let messages = writer.finish()?;
    let s = source.stats();
    eprintln!(
        "\nwrote {} ({messages} messages, {:.1} s; {} frames, {} malformed, {} stale, {} missed, {} unconfirmed, \
         {} resyncs, {} from other senders)",
        a.out.display(),
        end_ns as f64 * 1e-9,
        s.frames,
        s.malformed,
        s.stale,
        s.missed,
        s.unconfirmed,
        s.resyncs,
        s.foreign
    );
    Ok(ExitCode::SUCCESS)
}
