//! `lure bench`: named, repeatable benchmarks.
//!
//! `lure bench sim` steps N robots running the scripted pattern (the same as `lure sim`, see
//! `sim::pattern`) for S simulated seconds on T threads and reports robot-steps per second.

use super::SetupArgs;
use crate::config::JointModel;
use crate::sim::{BatchSim, Layout, PhysicalParams, scripted};
use serde_json::json;
use std::process::ExitCode;
use std::time::Instant;

#[derive(Debug, clap::Subcommand)]
pub enum Bench {
    /// Simulator throughput: robot-steps per second for N robots on T threads.
    Sim(SimArgs),
    /// Log throughput: write a stand-in session (120 Hz keypoints, 10 Hz state), then read and
    /// reconstruct it.
    Log(LogArgs),
    /// Text encoders: how well each tells the commands' paraphrases apart, and how fast it embeds.
    Text(super::bench_text::TextArgs),
    /// The deploy state estimator against the simulator's true state: velocity and position errors, the
    /// drift during a mocap dropout.
    Estimator(super::bench_estimator::EstimatorArgs),
    /// The deploy runtime: each stage's latency (p50 / p99 / max) and a mocap datagram's to the joint targets.
    Deploy(super::bench_deploy::DeployBenchArgs),
    /// Speech in: espeak-ng recordings of every command's paraphrases, clean and in noise, through Silero
    /// VAD and Whisper: segments, word error rate, commands understood, latency, real-time factor.
    Speech(super::bench_speech::SpeechBenchArgs),
}

#[derive(Debug, clap::Args)]
pub struct LogArgs {
    /// Length of the session in minutes.
    #[arg(long, default_value_t = 60.0)]
    pub minutes: f64,
    /// Keep the log here [default: a temporary file, removed afterwards].
    #[arg(long, value_name = "FILE.mcap")]
    pub out: Option<std::path::PathBuf>,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, clap::Args)]
pub struct SimArgs {
    #[command(flatten)]
    pub setup: SetupArgs,
    /// Number of robots.
    #[arg(long, default_value_t = 16)]
    pub robots: usize,
    /// Simulated seconds per robot.
    #[arg(long, default_value_t = 10.0, value_parser = super::sim::parse_sim_seconds)]
    pub seconds: f32,
    /// Worker threads [default: all cores].
    #[arg(long)]
    pub threads: Option<usize>,
    /// Robots per world: one world per thread holding its share (shared, the faster: joint constraints of
    /// 16+ robots are solved 4 at a time with SIMD) or one world per robot (separate).
    #[arg(long, value_enum, default_value_t = Layout::Shared)]
    pub layout: Layout,
    /// Joint formulation [default: the sim config's].
    #[arg(long, value_enum)]
    pub joint_model: Option<JointModel>,
    /// Solver iterations [default: the sim config's].
    #[arg(long)]
    pub solver_iterations: Option<usize>,
    /// Also measure the joint separation and standing height (slower: samples state at 50 Hz).
    #[arg(long)]
    pub check: bool,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

pub fn run(b: Bench) -> anyhow::Result<ExitCode> {
    match b {
        Bench::Sim(a) => sim(a),
        Bench::Log(a) => log(a),
        Bench::Text(a) => super::bench_text::run(a),
        Bench::Estimator(a) => super::bench_estimator::run(a),
        Bench::Deploy(a) => super::bench_deploy::run(a),
        Bench::Speech(a) => super::bench_speech::run(a),
    }
}

fn log(a: LogArgs) -> anyhow::Result<ExitCode> {
    anyhow::ensure!(
        a.minutes > 0.0 && a.minutes <= 10_080.0,
        "--minutes: expected a number of minutes in (0, 10080] (a week)"
    );
    let seconds = (a.minutes * 60.0).round().max(1.0) as u64;
    let keep = a.out.is_some();
    let path =
        a.out.clone().unwrap_or_else(|| std::env::temp_dir().join(format!("lure-bench-{}.mcap", std::process::id())));
    let t0 = Instant::now();
    let messages = crate::log::demo::write(&path, seconds, "bench")?;
    let write_s = t0.elapsed().as_secs_f64();
    let bytes = std::fs::metadata(&path).map(|m| m.len()).unwrap_or(0);
    let t1 = Instant::now();
    let session = crate::log::read_session(&path)?;
    let read_s = t1.elapsed().as_secs_f64();
    let t2 = Instant::now();
    let scene = crate::scene::reconstruct(&session)?;
    let reconstruct_s = t2.elapsed().as_secs_f64();
    if !keep {
        let _ = std::fs::remove_file(&path);
    }
    let out = json!({
        "session_s": seconds, "messages": messages, "bytes": bytes,
        "write_s": write_s, "write_realtime_factor": seconds as f64 / write_s,
        "read_s": read_s, "reconstruct_s": reconstruct_s, "read_and_reconstruct_s": read_s + reconstruct_s,
        "episodes": scene.episodes.len(),
        "human_hz": crate::log::demo::HUMAN_HZ, "state_hz": crate::log::demo::STATE_HZ,
    });
    if a.json {
        outln!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        outln!(
            "{} s session, {} messages, {:.1} MB: written in {:.2} s ({:.0}x real time); read {:.3} s + reconstructed {:.3} s ({} episodes)",
            seconds,
            messages,
            bytes as f64 / 1e6,
            write_s,
            seconds as f64 / write_s,
            read_s,
            reconstruct_s,
            scene.episodes.len()
        );
    }
    Ok(ExitCode::SUCCESS)
}

fn sim(a: SimArgs) -> anyhow::Result<ExitCode> {
    anyhow::ensure!(a.robots > 0, "--robots must be at least 1");
    anyhow::ensure!(a.seconds > 0.0 && a.seconds.is_finite(), "--seconds must be a positive number");
    let mut setup = a.setup.load(&a.setup.overrides(&["robot", "sim", "scene"])?)?;
    if let Some(j) = a.joint_model {
        setup.sim_cfg.joint_model = j;
    }
    if let Some(n) = a.solver_iterations {
        anyhow::ensure!(n > 0, "--solver-iterations must be at least 1");
        setup.sim_cfg.solver_iterations = n;
    }
    let threads = a.threads.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    anyhow::ensure!(threads > 0, "--threads must be at least 1");
    let nominal = PhysicalParams::nominal(&setup.robot_cfg);
    let mut batch = BatchSim::new(
        &setup.sim_cfg,
        &setup.robot_cfg,
        setup.model.clone(),
        &setup.scene,
        a.robots,
        a.layout,
        threads,
        |_| nominal,
    )?;
    let t0 = Instant::now();
    let stats = scripted::run(&mut batch, a.seconds, a.check, None);
    let wall_s = t0.elapsed().as_secs_f64();
    let steps_per_robot = (a.seconds / setup.sim_cfg.dt_s).round() as f64;
    let robot_steps_per_sec = steps_per_robot * a.robots as f64 / wall_s;
    let realtime_factor = robot_steps_per_sec * setup.sim_cfg.dt_s as f64;
    let mut out = json!({
        "robot_steps_per_sec": robot_steps_per_sec,
        "realtime_factor": realtime_factor,
        "robots": a.robots,
        "threads": threads,
        "dt_s": setup.sim_cfg.dt_s,
        "seconds": a.seconds,
        "wall_s": wall_s,
        "layout": a.layout,
        "joint_model": setup.sim_cfg.joint_model,
        "solver_iterations": setup.sim_cfg.solver_iterations,
        "scene": setup.scene.name,
    });
    if a.check {
        let sep = stats.iter().map(|s| s.max_joint_separation_m).fold(0.0, f32::max);
        let fell = stats.iter().filter(|s| s.max_tilt_deg > 60.0 || s.min_base_height_m < 0.12).count();
        out["max_joint_separation_m"] = json!(sep);
        out["mean_base_height_m"] = json!(stats.iter().map(|s| s.mean_base_height_m).sum::<f32>() / stats.len() as f32);
        out["fallen_robots"] = json!(fell);
    }
    if a.json {
        outln!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        outln!(
            "{} robots x {} s on {} threads ({:?}, {:?} joints, {} solver iterations): {:.0} robot-steps/s, {:.1}x real time, wall {:.2} s",
            a.robots,
            a.seconds,
            threads,
            a.layout,
            setup.sim_cfg.joint_model,
            setup.sim_cfg.solver_iterations,
            robot_steps_per_sec,
            realtime_factor,
            wall_s
        );
        if a.check {
            outln!(
                "max joint separation {:.3} mm, mean base height {:.3} m, fallen {}",
                out["max_joint_separation_m"].as_f64().unwrap_or(0.0) * 1e3,
                out["mean_base_height_m"].as_f64().unwrap_or(0.0),
                out["fallen_robots"]
            );
        }
    }
    Ok(ExitCode::SUCCESS)
}
