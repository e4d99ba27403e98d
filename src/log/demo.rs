//! A deterministic stand-in session for benchmarks, interop checks and tests: a robot walking a loop,
//! the rod ahead of it, a person gesturing at 120 Hz (the mocap rate), obstacles, and verbal commands
//! with a "stop" closing each episode. It exercises every topic of the format; it is not a model of a
//! luring session (that is the synthetic human's job).

use super::LogError;
use super::messages::*;
use super::writer::{LogWriter, WriterOptions};
use crate::config::ObstacleConfig;
use crate::scenario::Scenario;
use std::path::Path;

/// Rates of the stand-in session.
pub const HUMAN_HZ: u64 = 120;
pub const STATE_HZ: u64 = 10;
/// Each episode lasts this long, s, and ends with "stop".
pub const EPISODE_S: u64 = 20;
/// Scenarios cycled through, one per episode.
pub const SCENARIOS: [Scenario; 3] = [Scenario::GoThere, Scenario::ComeAround, Scenario::Zigzag];

/// The obstacles of the stand-in session.
pub fn obstacles() -> ObstaclesMsg {
    let o = |id, distractor, shape| ObstacleMsg { id, distractor, shape };
    ObstaclesMsg {
        obstacles: vec![
            o(0, false, ObstacleConfig::Box { position_m: [3.0, 0.0], size_m: [0.3, 1.2, 0.2], yaw_rad: 0.0 }),
            o(
                1,
                false,
                ObstacleConfig::Tire { position_m: [0.0, 3.0], outer_radius_m: 0.3, width_m: 0.12, height_m: 0.2 },
            ),
            o(
                2,
                false,
                ObstacleConfig::Tire { position_m: [-1.0, 3.5], outer_radius_m: 0.3, width_m: 0.12, height_m: 0.2 },
            ),
            o(3, true, ObstacleConfig::Cylinder { position_m: [-3.0, -2.0], radius_m: 0.2, height_m: 0.3 }),
        ],
    }
}

fn robot_at(t: f64) -> RobotStateMsg {
    let w = 0.1; // rad/s around a 2 m circle
    let a = w * t;
    let yaw = a + std::f64::consts::FRAC_PI_2;
    let q = |x: f64| x as f32;
    RobotStateMsg {
        position_m: [q(2.0 * a.cos()), q(2.0 * a.sin()), 0.27],
        orientation_xyzw: [0.0, 0.0, q((yaw * 0.5).sin()), q((yaw * 0.5).cos())],
        linear_velocity_mps: [q(-0.2 * a.sin()), q(0.2 * a.cos()), 0.0],
        angular_velocity_radps: [0.0, 0.0, q(w)],
        joint_positions_rad: (0..12).map(|j| [0.0, 0.9, -1.8][j % 3] + q(0.1 * (8.0 * t + j as f64).sin())).collect(),
        joint_velocities_radps: (0..12).map(|j| q(0.8 * (8.0 * t + j as f64).cos())).collect(),
    }
}

fn human_at(t: f64) -> HumanMsg {
    let s = |x: f64| x as f32;
    let lift = 0.5 + 0.5 * (0.7 * t).sin(); // right arm raising and lowering
    HumanMsg {
        left_shoulder_m: [0.0, -0.2, 1.45],
        left_elbow_m: [0.0, -0.22, 1.15],
        left_wrist_m: [0.02, -0.22, 0.9],
        right_shoulder_m: [0.0, 0.2, 1.45],
        right_elbow_m: [s(0.3 * lift), 0.25, s(1.15 + 0.3 * lift)],
        right_wrist_m: [s(0.55 * lift), 0.28, s(0.9 + 0.55 * lift)],
        pelvis_m: [0.0, 0.0, 0.95],
        yaw_rad: s(0.2 * (0.3 * t).sin()),
        tracked: true,
    }
}

/// Writes a stand-in session of `seconds` to `path`; returns the number of messages.
pub fn write(path: &Path, seconds: u64, subject: &str) -> Result<u64, LogError> {
    let info = SessionInfo {
        schema_version: SCHEMA_VERSION,
        source: SessionSource::Synthetic,
        subject: subject.into(),
        scenarios: SCENARIOS.iter().map(|s| s.name().to_string()).collect(),
        robot_model: "go2_lure".into(),
        joint_names: (0..12).map(|j| format!("joint_{j}")).collect(),
        software_version: env!("CARGO_PKG_VERSION").into(),
        notes: "lure stand-in session (log::demo)".into(),
    };
    let mut w = LogWriter::create(path, &info, 0, WriterOptions::default())?;
    w.obstacles(0, &obstacles())?;
    let ns = 1_000_000_000u64;
    let ticks = seconds * HUMAN_HZ;
    for k in 0..=ticks {
        let t_ns = k * ns / HUMAN_HZ;
        let t = t_ns as f64 * 1e-9;
        if k % (EPISODE_S * HUMAN_HZ) == 0 {
            let episode = (k / (EPISODE_S * HUMAN_HZ)) as usize;
            let scenario = SCENARIOS[episode % SCENARIOS.len()].name().to_string();
            w.marker(t_ns, &MarkerMsg { kind: MarkerKind::ScenarioStart, scenario, episode: episode as u32 })?;
        }
        w.human(t_ns, &human_at(t))?;
        if k % (HUMAN_HZ / STATE_HZ) == 0 {
            let s = robot_at(t);
            let ahead = robot_at(t + 3.0).position_m;
            w.robot_state(t_ns, &s)?;
            w.rod(
                t_ns,
                &RodMsg { tip_m: [ahead[0], ahead[1], 0.4], goal_m: [ahead[0], ahead[1], 0.0], tracked: true },
            )?;
        }
        // A command 2 s into each episode, "stop" at its last tick.
        let in_episode = k % (EPISODE_S * HUMAN_HZ);
        let text = if in_episode == 2 * HUMAN_HZ {
            Some("go there")
        } else if in_episode == EPISODE_S * HUMAN_HZ - 1 {
            Some("stop")
        } else {
            None
        };
        if let Some(text) = text {
            let v = VerbalMsg {
                text: text.into(),
                start_ns: t_ns.saturating_sub(ns / 2),
                end_ns: t_ns,
                source: VerbalSource::Synthetic,
                confidence: 1.0,
            };
            w.verbal(t_ns, &v)?;
        }
    }
    w.finish()
}
