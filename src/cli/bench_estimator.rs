//! `lure bench estimator`: the deploy state estimator against the simulator's true state (mocap late,
//! noisy and with a dropout; IMU, encoders, contacts), the robot walked by a tracker.

use super::SetupArgs;
use crate::config::{self, DeployConfig};
use crate::deploy::{TrialSpec, estimator_trial};
use crate::locomotion::policy::{TrackerChoice, tracker_factory};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Debug, clap::Args)]
pub struct EstimatorArgs {
    #[command(flatten)]
    pub setup: SetupArgs,
    /// The deploy config [default: configs/deploy.toml, else the embedded copy]; `--set deploy.KEY=VALUE`.
    #[arg(long = "deploy-config", value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// The tracker that walks the robot.
    #[arg(long, value_name = "FILE|trot|shipped", default_value = "shipped")]
    pub tracker: TrackerChoice,
    /// Simulated seconds per trial.
    #[arg(long, default_value_t = 10.0, value_parser = super::sim::parse_sim_seconds)]
    pub seconds: f32,
    /// Forward speeds commanded, m/s (one trial each).
    #[arg(long, value_delimiter = ',', default_values_t = vec![1.0f32, 0.5])]
    pub speeds: Vec<f32>,
    /// The mocap loses the robot for this long, s, from the middle of the trial.
    #[arg(long, default_value_t = 0.5)]
    pub dropout_s: f32,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: EstimatorArgs) -> anyhow::Result<ExitCode> {
    let sets = a.setup.overrides(&["robot", "sim", "scene", "deploy", "tracker"])?;
    let setup = a.setup.load(&sets)?;
    let cfg = config::load::<DeployConfig>(a.config.as_deref(), &sets.of("deploy"))?.value;
    anyhow::ensure!(
        a.speeds.iter().all(|v| (0.0..=1.0).contains(v)),
        "--speeds: expected forward speeds in [0, 1] m/s, got {:?}",
        a.speeds
    );
    anyhow::ensure!(
        a.dropout_s >= 0.0 && a.dropout_s < 0.5 * a.seconds,
        "--dropout-s: expected seconds in [0, half of --seconds)"
    );
    let make = tracker_factory(&a.tracker, &sets.of("tracker"), &setup.sim_cfg, &setup.model);
    let mut reports = Vec::new();
    for &v in &a.speeds {
        let spec = TrialSpec {
            seconds: a.seconds,
            forward_mps: v,
            yaw_rate_radps: 0.0,
            dropout_at_s: 0.5 * a.seconds,
            dropout_s: a.dropout_s,
            seed: 1,
        };
        let mut tracker = make()?;
        reports.push(estimator_trial(&setup, &cfg, tracker.as_mut(), &spec)?);
    }
    if a.json {
        outln!("{}", serde_json::to_string_pretty(&serde_json::json!({ "trials": reports }))?);
        return Ok(ExitCode::SUCCESS);
    }
    outln!(
        "{:>8} {:>14} {:>16} {:>12} {:>15} {:>14} {:>10} {:>14} {:>10} {:>13}",
        "v m/s",
        "vel RMS m/s",
        "in dropout m/s",
        "pos RMS m",
        "drift at end m",
        "max drift m",
        "rot deg",
        "legs RMS m/s",
        "slip m/s",
        "legs refused"
    );
    for r in &reports {
        outln!(
            "{:>8.2} {:>14.4} {:>16.4} {:>12.4} {:>15.4} {:>14.4} {:>10.2} {:>14.4} {:>10.3} {:>12.0}%",
            r.forward_mps,
            r.velocity_rms_error_mps,
            r.velocity_rms_error_in_dropout_mps,
            r.position_rms_error_m,
            r.drift_at_dropout_end_m,
            r.max_drift_in_dropout_m,
            r.max_orientation_error_deg,
            r.leg_velocity_rms_error_mps,
            r.foot_slip_mps,
            100.0 * r.leg_refused_share
        );
    }
    Ok(ExitCode::SUCCESS)
}
