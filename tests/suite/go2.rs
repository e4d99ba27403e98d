//! The Go2 bridge over DDS against a fake robot built on Unitree's own SDK over CycloneDDS 0.10
//! (`tests/interop/go2_fake.py`, which `.ci/run` installs the SDK and CycloneDDS for): the motion switcher
//! released before the first LowCmd, LowCmd at 500 Hz with the CRCs the SDK computes, and the fake's
//! LowState read back into the estimator's inputs.

use super::util::repo;
use lure::config::Go2Config;
use lure::deploy::go2_dds::Go2Dds;
use lure::deploy::robot::{JointCommand, Robot};
use lure::deploy::{Estimator, LegKinematics};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// The fake robot on DDS domain `domain` (each test its own: they run side by side).
fn fake_robot(seconds: f32, domain: u16) -> Option<std::process::Child> {
    let child = Command::new("python3")
        .arg(repo().join("tests/interop/go2_fake.py"))
        .args(["--seconds", &seconds.to_string(), "--mode", "normal", "--domain", &domain.to_string()])
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn();
    let required = std::env::var_os("LURE_REQUIRE_CYCLONEDDS").is_some();
    let mut child = match child {
        Ok(c) => c,
        Err(e) => {
            assert!(!required, "python3: {e}");
            return None;
        }
    };
    // The fake exits at once with status 3 where the SDK or CycloneDDS is missing.
    std::thread::sleep(Duration::from_millis(1500));
    if let Ok(Some(status)) = child.try_wait() {
        let mut out = String::new();
        std::io::Read::read_to_string(child.stdout.as_mut().unwrap(), &mut out).ok();
        assert!(!required, "the fake Go2 could not start ({status}): {out}");
        eprintln!("skipped: {out}");
        return None;
    }
    Some(child)
}

#[test]
fn go2_over_dds_releases_sport_mode_streams_lowcmd_at_500_hz_and_reads_lowstate() {
    let Some(child) = fake_robot(30.0, 41) else { return };
    let setup = lure::sim::Setup::load(
        Some(&repo().join("configs/robot.toml")),
        Some(&repo().join("configs/sim.toml")),
        "flat",
        &Default::default(),
    )
    .unwrap();
    let cfg = Go2Config { domain_id: 41, ..Go2Config::default() };
    let mut robot = Go2Dds::connect("", &cfg).expect("the fake robot");
    // The fake's state, in our order: its joints start folded (hip 0, thigh 1.2, calf -2.7), the IMU's gyro
    // (0.01, 0.02, 0.03), feet FR 10, FL 40, RR 60, RL 5 over the threshold 20.
    let start = Instant::now();
    robot.advance(0.0, 1).unwrap();
    let r = robot.read().unwrap();
    assert_eq!(r.proprio.joint_pos_rad[1], 1.2, "{:?}", r.proprio.joint_pos_rad);
    assert_eq!(r.proprio.joint_pos_rad[2], -2.7);
    assert!((r.proprio.gyro_radps.y - 0.02).abs() < 1e-6 && (r.proprio.accel_mps2.z - 9.81).abs() < 1e-6);
    assert_eq!(r.proprio.foot_contacts, [true, false, false, true]);
    // Standing targets for 3 s: the fake's joints follow them, and its LowState carries them back into the
    // estimator at the control rate.
    let standing = setup.robot_cfg.standing_rad();
    let mut est = Estimator::new(
        &lure::config::DeployConfig::default().estimator,
        LegKinematics::new(setup.model.clone()),
        lure::geom::Pose::from_parts(lure::geom::Vec3::new(0.0, 0.0, 0.3), lure::geom::Quat::IDENTITY),
    );
    let mut worst_age = 0.0f64;
    let mut followed = false;
    while start.elapsed() < Duration::from_secs(3) {
        let t = start.elapsed().as_secs_f64();
        robot.advance(t, 1).unwrap();
        robot.send(&JointCommand::Targets(standing)).unwrap();
        let r = robot.read().unwrap();
        if t > 1.0 {
            worst_age = worst_age.max(t - r.t_s);
        }
        est.step(0.02, &r.proprio);
        followed |= r.proprio.joint_pos_rad.iter().zip(&standing).all(|(q, s)| (q - s).abs() < 1e-6);
        std::thread::sleep(Duration::from_millis(20));
    }
    assert!(followed, "the fake's joints never reached the targets sent");
    assert!(est.is_finite());
    // LowState keeps arriving (the Python fake on two busy cores publishes at 400-500 Hz, with pauses of
    // a few tens of ms alone and up to 0.13 s seen beside the rest of the suite: the bound here is the
    // fake's scheduling, not the robot's 2 ms; the count below is the rate).
    assert!(worst_age < 0.3, "LowState {worst_age} s old");
    let (states, refused) = robot.states_read();
    // (The fake publishes at 400-500 Hz alone, slower beside the rest of the suite.)
    assert!(states > 200 && refused == 0, "{states} read, {refused} refused");
    robot.send(&JointCommand::Damp).unwrap();
    std::thread::sleep(Duration::from_millis(100));
    drop(robot);
    // The fake reports what it received when told to stop.
    Command::new("kill").args(["-TERM", &child.id().to_string()]).status().unwrap();
    let out = child.wait_with_output().unwrap();
    let line = String::from_utf8_lossy(&out.stdout);
    let report: serde_json::Value =
        serde_json::from_str(line.lines().last().unwrap_or("")).unwrap_or_else(|e| panic!("{e}: {line}"));
    // Released before the first command; every command's CRC right by the SDK; 500 Hz.
    assert!(report["releases"].as_u64().unwrap() >= 1, "{report}");
    assert_eq!(report["mode_at_end"], "", "{report}");
    assert_eq!(report["before_release"], 0, "{report}");
    assert_eq!(report["crc_bad"], 0, "{report}");
    assert!(report["lowcmd"].as_u64().unwrap() > 1000, "{report}");
    eprintln!("the fake Go2 received: {report}");
    let rate = report["rate_hz"].as_f64().unwrap();
    assert!((450.0..=550.0).contains(&rate), "LowCmd at {rate} Hz: {report}");
    assert_eq!(report["head"], serde_json::json!([0xFE, 0xEF, 0xFF]));
    // The last command damps: zero stiffness, the configured damping, servo mode, on the 12 motors.
    for k in 0..12 {
        assert_eq!(report["kp"][k].as_f64(), Some(0.0), "{report}");
        assert_eq!(report["kd"][k].as_f64(), Some(f64::from(cfg.damping_kd_nm_s_per_rad)), "{report}");
        assert_eq!(report["mode"][k], 1);
    }
}

/// `lure deploy --robot go2` against the fake robot, the robot's pose from its rigid body in the project's
/// NatNet stream: the run releases sport mode, ramps from the fake's folded joints to standing, stands, and
/// ends damped; every LowCmd's CRC is right and they come at 500 Hz.
#[test]
fn deploy_go2_runs_the_start_sequence_on_the_fake_robot() {
    let Some(child) = fake_robot(60.0, 42) else { return };
    let server = super::deploy::person_ahead(3.0);
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("go2.mcap");
    // The Python fake on two busy cores publishes its state with pauses of up to a few tens of ms: the
    // watchdog's state age is widened for it (the robot's own is 2 ms).
    let o = super::deploy::deploy_cmd("go2", &server, "none", 5.0, &out)
        .args(["--set", "deploy.watchdog.state_max_age_s=0.2", "--set", "deploy.go2.domain_id=42"])
        .output()
        .unwrap();
    Command::new("kill").args(["-TERM", &child.id().to_string()]).status().unwrap();
    let fake = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    assert!(o.status.success(), "{err}");
    let line = String::from_utf8_lossy(&fake.stdout);
    let report: serde_json::Value =
        serde_json::from_str(line.lines().last().unwrap_or("")).unwrap_or_else(|e| panic!("{e}: {line}"));
    eprintln!("the fake Go2 received: {report}");
    let t = super::deploy::ticks(&out);
    let modes: Vec<&str> = t.iter().map(|(_, m)| m.mode.as_str()).collect();
    for m in ["ramp", "settle"] {
        assert!(modes.contains(&m), "{m} missing ({:?}): {err}", modes.last());
    }
    assert!(!modes.iter().any(|m| *m == "damp"), "damped during the run: {err}");
    // The ramp starts at the fake's folded joints (our FL thigh 1.2 rad) and ends standing (0.9).
    let first = t.iter().find(|(_, m)| m.mode == "ramp").unwrap();
    assert!((first.1.targets_rad[1] - 1.2).abs() < 0.05, "{:?}", first.1.targets_rad);
    let settle = t.iter().find(|(_, m)| m.mode == "settle").unwrap();
    assert!((settle.1.targets_rad[1] - 0.9).abs() < 1e-3, "{:?}", settle.1.targets_rad);
    assert_eq!(report["before_release"], 0, "{report}");
    assert_eq!(report["crc_bad"], 0, "{report}");
    let rate = report["rate_hz"].as_f64().unwrap();
    assert!((450.0..=550.0).contains(&rate), "LowCmd at {rate} Hz: {report}");
    // The run ended damped.
    assert_eq!(report["kp"][0].as_f64(), Some(0.0), "{report}");
    assert!(report["kd"][0].as_f64().unwrap() > 0.0, "{report}");
}
