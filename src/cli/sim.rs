//! `lure sim`: run a scene headless with the scripted stand-then-trot pattern and print a summary.
//! It is how a user checks a new URDF: does it stand at the right height, do its feet touch, does it
//! hold together. With `--tracker`, a velocity tracker walks the robot with a constant command instead
//! (and `--out` records it): how one sees what a tracker does at a box.

use super::SetupArgs;
use crate::locomotion::VelocityCommand;
use crate::locomotion::policy::{TrackerChoice, tracker_factory};
use crate::log::{
    LogError, LogWriter, ObstacleMsg, ObstaclesMsg, RobotStateMsg, SessionInfo, SessionSource, WriterOptions,
};
use crate::sim::{BatchSim, Layout, PhysicalParams, SimWorld, scripted};
use serde_json::json;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Mutex;
use std::time::Instant;

#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(flatten)]
    pub setup: SetupArgs,
    /// Simulated time in s.
    #[arg(long, default_value_t = 5.0, value_parser = parse_sim_seconds)]
    pub seconds: f32,
    /// Print the summary as JSON.
    #[arg(long)]
    pub json: bool,
    /// Record the run as a lure log (MCAP): robot state and /tf at 50 Hz, the obstacles, /scene.
    #[arg(long, value_name = "FILE.mcap")]
    pub out: Option<PathBuf>,
    /// Walk the robot with a velocity tracker instead of the scripted pattern: a learned one's file, `trot`
    /// (the trot controller) or `shipped` (the shipped learned tracker).
    #[arg(long, value_name = "FILE|trot|shipped")]
    pub tracker: Option<TrackerChoice>,
    /// The tracker's command, held for the whole run: forward speed in m/s, then optionally the yaw rate in
    /// rad/s (`0.8` or `0.8,0.3`); `stand` stands still.
    #[arg(long, value_name = "V[,W]|stand", default_value = "0.5", requires = "tracker")]
    pub command: CommandArg,
}

/// Simulated seconds: a finite number in (0, a day].
pub fn parse_sim_seconds(s: &str) -> Result<f32, String> {
    let v = crate::config::parse_seconds(s)?;
    if v > 86_400.0 {
        return Err(format!("expected simulated seconds in (0, 86400], got {s}"));
    }
    Ok(v as f32)
}

/// A velocity command spelled on the command line.
#[derive(Debug, Clone, Copy)]
pub struct CommandArg(VelocityCommand);

impl std::str::FromStr for CommandArg {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        if s.trim() == "stand" {
            return Ok(Self(VelocityCommand { stand: true, ..VelocityCommand::default() }));
        }
        let parts: Vec<&str> = s.split(',').map(str::trim).collect();
        let num = |p: &str, what: &str| -> Result<f32, String> {
            p.parse::<f32>().ok().filter(|x| x.is_finite()).ok_or_else(|| format!("{what} `{p}` is not a number"))
        };
        let (v, w) = match parts.as_slice() {
            [v] => (num(v, "the forward speed")?, 0.0),
            [v, w] => (num(v, "the forward speed")?, num(w, "the yaw rate")?),
            _ => return Err(format!("`{s}`: expected V (m/s), V,W (m/s, rad/s) or `stand`")),
        };
        Ok(Self(VelocityCommand { forward_mps: v, yaw_rate_radps: w, stand: false }))
    }
}

/// Logs a simulated run: what `lure sim --out` writes.
struct Recorder {
    writer: Mutex<Option<LogWriter>>,
    error: Mutex<Option<LogError>>,
}

impl Recorder {
    fn create(path: &Path, setup: &crate::sim::Setup) -> anyhow::Result<Self> {
        let info = SessionInfo::new(
            SessionSource::Sim,
            "sim",
            Vec::new(),
            &setup.model.name,
            &setup.robot_cfg.joint_names,
            format!("lure sim, scene {}", setup.scene.name),
        );
        let mut w = LogWriter::create(path, &info, 0, WriterOptions::default())?;
        let obstacles = setup
            .scene
            .obstacles
            .iter()
            .enumerate()
            .map(|(i, o)| ObstacleMsg { id: i as u32, distractor: false, shape: o.clone() })
            .collect();
        w.obstacles(0, &ObstaclesMsg { obstacles })?;
        Ok(Self { writer: Mutex::new(Some(w)), error: Mutex::new(None) })
    }

    fn observe(&self, w: &SimWorld) {
        let t_ns = (w.time_s() * 1e9).round() as u64;
        let msg = RobotStateMsg::from(&w.state(0));
        let Ok(mut guard) = self.writer.lock() else { return };
        if let Some(writer) = guard.as_mut()
            && let Err(e) = writer.robot_state(t_ns, &msg)
        {
            // Keep the first error; stop writing, keep what is on disk.
            *guard = None;
            if let Ok(mut slot) = self.error.lock() {
                slot.get_or_insert(e);
            }
        }
    }

    fn finish(self) -> anyhow::Result<u64> {
        if let Some(e) = self.error.into_inner().ok().flatten() {
            return Err(e.into());
        }
        match self.writer.into_inner().ok().flatten() {
            Some(w) => Ok(w.finish()?),
            None => Ok(0),
        }
    }
}

pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    anyhow::ensure!(args.seconds > 0.0 && args.seconds.is_finite(), "--seconds must be a positive number");
    let sets = args.setup.overrides(&["robot", "sim", "scene", "tracker"])?;
    anyhow::ensure!(
        args.tracker.is_some() || sets.of("tracker").is_empty(),
        "--set tracker.*: the scripted pattern has no tracker (give --tracker)"
    );
    let setup = args.setup.load(&sets)?;
    let nominal = PhysicalParams::nominal(&setup.robot_cfg);
    let mut batch = BatchSim::new(
        &setup.sim_cfg,
        &setup.robot_cfg,
        setup.model.clone(),
        &setup.scene,
        1,
        Layout::Separate,
        1,
        |_| nominal,
    )?;
    let recorder = args.out.as_deref().map(|p| Recorder::create(p, &setup)).transpose()?;
    let observe = |w: &SimWorld| {
        if let Some(r) = &recorder {
            r.observe(w);
        }
    };
    let t0 = Instant::now();
    let (stats, driver) = match &args.tracker {
        None => (scripted::run(&mut batch, args.seconds, true, Some(&observe)), "the scripted pattern".to_string()),
        Some(choice) => {
            let mut tracker = tracker_factory(choice, &sets.of("tracker"), &setup.sim_cfg, &setup.model)()?;
            let command = args.command.0;
            let name = tracker.name();
            let mut drive = |w: &mut SimWorld, i: usize, _t: f32| {
                crate::locomotion::rollout::act(w, i, tracker.as_mut(), command);
            };
            let stats = scripted::run_world(&mut batch.worlds[0], args.seconds, true, Some(&observe), &mut drive);
            let said = if command.stand {
                "standing".to_string()
            } else {
                format!("at {} m/s, {} rad/s", command.forward_mps, command.yaw_rate_radps)
            };
            (stats, format!("{name} {said}"))
        }
    };
    let wall_s = t0.elapsed().as_secs_f64();
    if let (Some(r), Some(path)) = (recorder, &args.out) {
        let n = r.finish()?;
        eprintln!("wrote {n} messages to {}", path.display());
    }
    let s = &stats[0];
    let m = &setup.model;
    let steps = batch.worlds[0].steps();
    if args.json {
        let out = json!({
            "robot": m.name, "urdf": setup.robot_cfg.urdf, "mass_kg": m.total_mass_kg(), "bodies": m.bodies.len(),
            "joints": m.joints.len(), "scene": setup.scene.name, "seconds": args.seconds, "dt_s": setup.sim_cfg.dt_s,
            "joint_model": setup.sim_cfg.joint_model, "driver": driver, "wall_s": wall_s, "steps": steps, "stats": s,
        });
        outln!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        outln!(
            "robot      {} ({} bodies, {} joints, {:.2} kg) from {}",
            m.name,
            m.bodies.len(),
            m.joints.len(),
            m.total_mass_kg(),
            setup.robot_cfg.urdf.display()
        );
        outln!(
            "scene      {}, {:.1} s at dt {} s ({} steps, {:?} joints)",
            setup.scene.name,
            args.seconds,
            setup.sim_cfg.dt_s,
            steps,
            setup.sim_cfg.joint_model
        );
        outln!("driven by  {driver}");
        outln!(
            "base z     final {:.3} m, mean {:.3} m, min {:.3} m; tilt final {:.1} deg, max {:.1} deg",
            s.final_base_height_m,
            s.mean_base_height_m,
            s.min_base_height_m,
            s.final_tilt_deg,
            s.max_tilt_deg
        );
        outln!(
            "moved      {:.3} m from ({:.2}, {:.2}) to ({:.2}, {:.2})",
            s.distance_moved_m,
            s.start_xy_m[0],
            s.start_xy_m[1],
            s.final_xy_m[0],
            s.final_xy_m[1]
        );
        let fc = s.foot_contact_share.map(|c| format!("{:.0}%", c * 100.0));
        outln!(
            "contacts   feet FL {} FR {} RL {} RR {}; body-terrain contact in {} of {} samples",
            fc[0],
            fc[1],
            fc[2],
            fc[3],
            s.body_contact_samples,
            s.samples
        );
        outln!(
            "joints     max beyond limits {:.4} rad; max joint separation {:.2} mm",
            s.max_limit_excess_rad,
            s.max_joint_separation_m * 1e3
        );
        outln!(
            "wall       {:.3} s ({:.0} steps/s, {:.0}x real time)",
            wall_s,
            steps as f64 / wall_s,
            args.seconds as f64 / wall_s
        );
    }
    if !s.all_finite {
        anyhow::bail!(
            "the simulation produced non-finite values (NaN or infinity): check the URDF's masses and inertias"
        );
    }
    Ok(ExitCode::SUCCESS)
}
