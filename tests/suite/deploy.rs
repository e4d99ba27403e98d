//! The deploy runtime's pieces: the state estimator against the simulator's truth, the robot seen only
//! through its sensors (mocap at 120 Hz, 5-10 ms late, 1 mm noise, a 0.5 s dropout).

use super::util::repo;
use lure::config::{self, DeployConfig, Overrides};
use lure::deploy::{TrialSpec, estimator_trial};
use lure::locomotion::policy::{TrackerChoice, tracker_factory};
use lure::sim::Setup;

#[test]
fn the_estimator_tracks_the_true_state_through_a_mocap_dropout() {
    let sets = Overrides::default();
    let setup =
        Setup::load(Some(&repo().join("configs/robot.toml")), Some(&repo().join("configs/sim.toml")), "flat", &sets)
            .unwrap();
    let cfg = config::load::<DeployConfig>(Some(&repo().join("configs/deploy.toml")), &[]).unwrap().value;
    let shipped = TrackerChoice::File(repo().join("assets/policies/tracker.safetensors"));
    let mut tracker = tracker_factory(&shipped, &[], &setup.sim_cfg, &setup.model)().unwrap();
    let spec =
        TrialSpec { seconds: 6.0, forward_mps: 1.0, yaw_rate_radps: 0.0, dropout_at_s: 3.0, dropout_s: 0.5, seed: 1 };
    let r = estimator_trial(&setup, &cfg, tracker.as_mut(), &spec).unwrap();
    assert!(r.mocap_frames > 500, "{r:?}");
    assert!(r.velocity_rms_error_mps < 0.05, "{r:?}");
    assert!(r.max_drift_in_dropout_m < 0.1, "{r:?}");
    assert!(r.position_rms_error_m < 0.01, "{r:?}");
    // Without the mocap's correction the estimate drifts: the filter is what holds it.
    let blind = TrialSpec { dropout_at_s: 1.0, dropout_s: 2.9, ..spec };
    let b = estimator_trial(&setup, &cfg, tracker.as_mut(), &blind).unwrap();
    assert!(b.max_drift_in_dropout_m > r.max_drift_in_dropout_m, "{b:?}");
}

/// The project's NatNet server playing a synthetic person (subject 1's style) for `stream_for`, the robot's
/// rigid body at Motive (0, 0.3, 0), i.e. ours (0, 0, 0.3).
pub(super) struct Person(lure::mocap::server::Server);

impl Person {
    pub(super) fn start(
        at: lure::geom::Vec3,
        yaw: f32,
        gesture: lure::human::Gesture,
        stream_for: std::time::Duration,
    ) -> Self {
        let person = lure::human::NatNetPerson {
            position: at,
            yaw,
            gesture,
            style: lure::human::Style::for_subject("1"),
            stream_s: stream_for.as_secs_f32().min(1e6),
            robot_at: lure::geom::Vec3::new(0.0, 0.0, 0.3),
        };
        Self(lure::mocap::server::Server::start(person, 120.0, lure::mocap::natnet::Version::V4_1).unwrap())
    }

    pub(super) fn url(&self) -> String {
        self.0.url()
    }
}

/// The `/lure/deploy` messages of a run's log, with their times, s.
pub(super) fn ticks(path: &std::path::Path) -> Vec<(f64, lure::log::DeployTickMsg)> {
    let bytes = std::fs::read(path).unwrap();
    let mut out = Vec::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        if m.channel.topic == lure::log::topics::DEPLOY {
            out.push((m.log_time as f64 * 1e-9, serde_json::from_slice(&m.data).unwrap()));
        }
    }
    out
}

/// `lure deploy --robot ROBOT` against `server` in unicast, with `--verbal VERBAL`, for `seconds`, into `out`.
pub(super) fn deploy_cmd(
    robot: &str,
    server: &Person,
    verbal: &str,
    seconds: f32,
    out: &std::path::Path,
) -> std::process::Command {
    let mut c = std::process::Command::new(env!("CARGO_BIN_EXE_lure"));
    c.args(["deploy", "--robot", robot, "--mocap", &server.url(), "--natnet-mode", "unicast"])
        .args(["--verbal", verbal, "--duration", &seconds.to_string(), "--out", out.to_str().unwrap()])
        .current_dir(repo());
    c
}

/// A person `x` m ahead of the robot, facing it, arms down, streamed until the test ends.
pub(super) fn person_ahead(x: f32) -> Person {
    Person::start(
        lure::geom::Vec3::new(x, 0.0, 0.0),
        std::f32::consts::PI,
        lure::human::Gesture::Neutral,
        std::time::Duration::MAX,
    )
}

/// Runs `lure deploy --robot sim` against `server`, saying `command` over UDP at `say_at_s`.
fn deploy(server: &Person, command: &str, say_at_s: f32, seconds: f32, out: &std::path::Path) -> std::process::Output {
    let verbal = std::net::UdpSocket::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port();
    let child = deploy_cmd("sim", server, &format!("udp://127.0.0.1:{verbal}"), seconds, out)
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_secs_f32(say_at_s));
    let talk = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
    talk.send_to(format!("{command}\n").as_bytes(), ("127.0.0.1", verbal)).unwrap();
    child.wait_with_output().unwrap()
}

/// The synthetic person says "come here" with arms down; `lure deploy --robot sim` (the shipped policy, the
/// robot seen through its sensors, the estimator in the loop) ramps, stands, then walks the robot to them,
/// meeting come-here's criterion (within 1 m of the point 0.7 m before the person).
#[test]
fn deploy_sim_comes_here_when_told() {
    let person = lure::geom::Vec3::new(3.5, 0.3, 0.0);
    let yaw = (-person.y).atan2(-person.x);
    let server = Person::start(person, yaw, lure::human::Gesture::Neutral, std::time::Duration::MAX);
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("come-here.mcap");
    let o = deploy(&server, "come here", 3.5, 11.0, &out);
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    assert!(o.status.success(), "{err}");
    let t = ticks(&out);
    let modes: Vec<&str> = t.iter().map(|(_, m)| m.mode.as_str()).collect();
    for m in ["ramp", "settle", "drive"] {
        assert!(modes.contains(&m), "{m} missing: {err}");
    }
    let target = person * ((person.length() - 0.7) / person.length());
    let last = t.last().unwrap().1.true_position_m.unwrap();
    let d = (lure::geom::Vec3::new(last[0], last[1], 0.0) - target).length();
    eprintln!("come here: ended at {last:?}, {d:.2} m from the come-here point {target:?}");
    assert!(d <= 1.0, "ended at {last:?}, {d:.2} m from the come-here point {target:?}: {err}");
    // The estimate stayed with the truth.
    let (_, m) = &t[t.len() / 2];
    let (e, tr) = (m.estimate_position_m, m.true_position_m.unwrap());
    assert!(((e[0] - tr[0]).powi(2) + (e[1] - tr[1]).powi(2)).sqrt() < 0.05, "{e:?} vs {tr:?}");
    // The session reads as one, and `lure inspect` lists it (a run, not a demonstration: no episodes).
    let s = lure::log::read_session(&out).unwrap();
    assert_eq!(s.verbal.len(), 1);
    assert!(s.robot.len() > 300);
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_lure"))
        .args(["inspect", out.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains("a run, not a demonstration"));
}

/// The mocap stream is cut while the robot walks: within one control period of the person's frames turning
/// stale (0.2 s), the robot is commanded to stand.
#[test]
fn deploy_sim_stands_when_the_stream_is_cut() {
    let person = lure::geom::Vec3::new(4.0, 0.0, 0.0);
    let server = Person::start(
        person,
        std::f32::consts::PI,
        lure::human::Gesture::Neutral,
        std::time::Duration::from_secs_f32(7.5),
    );
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("cut.mcap");
    let o = deploy(&server, "come here", 3.5, 10.0, &out);
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    assert!(o.status.success(), "{err}");
    let t = ticks(&out);
    let driving: Vec<&(f64, lure::log::DeployTickMsg)> =
        t.iter().filter(|(_, m)| m.mode == "drive" && !m.stand).collect();
    assert!(!driving.is_empty(), "the robot never walked: {err}");
    // The cut: the first tick after the last fresh one (a stand-in starved of the CPU for a moment makes
    // the person stale earlier too, and the robot holds, then drives on: what the watchdog is for).
    let last_fresh = t.iter().rposition(|(_, m)| m.person_age_s <= 0.2).expect("a fresh person");
    let stale = t.get(last_fresh + 1).expect("the stream was cut");
    let held = t[last_fresh + 1..].iter().find(|(_, m)| m.mode == "hold" && m.stand).expect("the robot was stood");
    assert!(held.0 - stale.0 <= 0.1 + 1e-6, "stood {:.3} s after the person went stale", held.0 - stale.0);
    // No walking command after that.
    assert!(t.iter().filter(|(at, _)| *at > held.0).all(|(_, m)| m.stand), "walked after the cut");
}

/// `--robot dry-run`: no robot; the robot's pose comes from its rigid body in the stream, the loop runs
/// and logs the joint targets it would send. `--robot go2` on an interface that does not exist is refused
/// with an error naming it.
#[test]
fn deploy_dry_run_logs_what_it_would_send_and_go2_names_a_missing_interface() {
    let server = person_ahead(3.0);
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("dry.mcap");
    let o = deploy_cmd("dry-run", &server, "none", 3.0, &out).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let t = ticks(&out);
    assert!(t.len() > 100, "{} ticks", t.len());
    assert!(t.iter().all(|(_, m)| m.targets_rad.len() == 12 && m.true_position_m.is_none()));
    // The robot's rigid body (Motive (0, 0.3, 0)) is where the estimate starts and stays.
    let p = t.last().unwrap().1.estimate_position_m;
    assert!(p[0].abs() < 0.05 && p[1].abs() < 0.05 && (p[2] - 0.3).abs() < 0.05, "{p:?}");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_lure"))
        .args(["deploy", "--robot", "go2:nosuch0", "--mocap", "natnet://127.0.0.1:9", "--out", out.to_str().unwrap()])
        .current_dir(repo())
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("go2:nosuch0: no such network interface"), "{err}");
}

/// `lure bench deploy --json`: per stage and end to end, p50 / p99 / max in the key names.
#[test]
fn bench_deploy_reports_every_stage() {
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_lure"))
        .args(["bench", "deploy", "--ticks", "300", "--json"])
        .current_dir(repo())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    for stage in [
        "datagram_to_targets",
        "control_tick",
        "nav_period",
        "nav_forward",
        "tracker_forward",
        "estimator",
        "obstacle_map",
        "gesture_features",
        "text_embedding_cached",
        "text_embedding_miss",
        "planner",
    ] {
        for q in ["p50", "p99", "max"] {
            assert!(
                v[format!("{stage}_{q}_us")].as_f64().is_some_and(|x| x.is_finite() && x >= 0.0),
                "{stage}_{q}: {v}"
            );
        }
    }
}

/// The person points at a spot and says "go there": the robot goes there (go-there's criterion: within 1 m).
#[test]
fn deploy_sim_goes_where_pointed() {
    let spot = lure::geom::Vec3::new(3.0, 1.0, 0.0);
    let person = lure::geom::Vec3::new(1.2, -1.6, 0.0);
    // As the demonstrations were given: the person faces the robot and points with the dominant hand.
    let yaw = (-person.y).atan2(-person.x);
    let server = Person::start(person, yaw, lure::human::Gesture::Point(spot), std::time::Duration::MAX);
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("go-there.mcap");
    let o = deploy(&server, "go there", 3.5, 11.0, &out);
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    assert!(o.status.success(), "{err}");
    let t = ticks(&out);
    let last = t.last().unwrap().1.true_position_m.unwrap();
    let d = (lure::geom::Vec3::new(last[0], last[1], 0.0) - spot).length();
    eprintln!("go there: ended at {last:?}, {d:.2} m from the spot {spot:?}");
    assert!(d <= 1.0, "ended at {last:?}, {d:.2} m from the spot {spot:?}");
}

/// The Go2's LowCmd as lure packs it, checked by Unitree's own SDK (PyPI `unitree-sdk2`, which `.ci/run`
/// installs): its pack format reads the bytes, its CRC routine gives lure's CRC.
#[test]
fn go2_low_cmd_bytes_and_crc_match_unitree_s_sdk() {
    use lure::deploy::go2::LowCmd;
    let mut lines = String::new();
    for k in 0..20 {
        let targets: [f32; 12] = std::array::from_fn(|i| 0.05 * (i as f32) - 0.3 * k as f32);
        let c = if k % 5 == 4 {
            LowCmd::damping(1.0)
        } else {
            LowCmd::from_targets(&targets, &lure::deploy::go2::Gains::per_kind([40.0; 3], [1.0 + k as f32 * 0.1; 3]))
        };
        lines.push_str(&c.to_bytes().iter().map(|b| format!("{b:02x}")).collect::<String>());
        lines.push('\n');
    }
    let mut child = match std::process::Command::new("python3")
        .arg(repo().join("tests/interop/unitree_crc.py"))
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .spawn()
    {
        Ok(c) => c,
        Err(e) => {
            assert!(std::env::var_os("LURE_REQUIRE_UNITREE_SDK").is_none(), "python3: {e}");
            return;
        }
    };
    use std::io::Write;
    child.stdin.take().unwrap().write_all(lines.as_bytes()).unwrap();
    let o = child.wait_with_output().unwrap();
    let out = String::from_utf8_lossy(&o.stdout).to_string();
    if o.status.code() == Some(3) {
        assert!(std::env::var_os("LURE_REQUIRE_UNITREE_SDK").is_none(), "the SDK is required here: {out}");
        eprintln!("skipped: {out}");
        return;
    }
    assert!(o.status.success(), "{out}");
    let verdicts: Vec<&str> = out.lines().collect();
    assert_eq!(verdicts.len(), 20, "{out}");
    assert!(verdicts.iter().all(|v| *v == "ok"), "{out}");
}

/// A LowState packed by Unitree's SDK (its format, its CRC) reads back in lure with the values it holds, in our
/// joint and foot order; a damaged one is refused.
#[test]
fn go2_low_state_packed_by_unitree_s_sdk_reads_back() {
    let o = match std::process::Command::new("python3")
        .arg(repo().join("tests/interop/unitree_crc.py"))
        .arg("lowstate")
        .output()
    {
        Ok(o) => o,
        Err(e) => {
            assert!(std::env::var_os("LURE_REQUIRE_UNITREE_SDK").is_none(), "python3: {e}");
            return;
        }
    };
    if o.status.code() == Some(3) {
        assert!(std::env::var_os("LURE_REQUIRE_UNITREE_SDK").is_none(), "the SDK is required here");
        return;
    }
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let hex = String::from_utf8_lossy(&o.stdout).trim().to_string();
    let bytes: Vec<u8> = (0..hex.len()).step_by(2).map(|i| u8::from_str_radix(&hex[i..i + 2], 16).unwrap()).collect();
    let s = lure::deploy::go2::LowState::from_bytes(&bytes).unwrap();
    assert_eq!(s.tick, 777);
    assert_eq!(s.foot_force, [10, 40, 60, 5]);
    assert!((s.accelerometer_mps2[2] - 9.81).abs() < 1e-6 && (s.gyroscope_radps[1] - 0.2).abs() < 1e-6);
    assert_eq!(s.quaternion_wxyz, [1.0, 0.0, 0.0, 0.0]);
    let p = s.proprioception(20);
    // Our FL hip is the robot's motor 3 (q 0.03); our RR calf its motor 8 (q 0.08).
    assert!(
        (p.joint_pos_rad[0] - 0.03).abs() < 1e-6 && (p.joint_pos_rad[11] - 0.08).abs() < 1e-6,
        "{:?}",
        p.joint_pos_rad
    );
    assert!((p.joint_vel_radps[0] + 0.06).abs() < 1e-6);
    // Feet FR 10, FL 40, RR 60, RL 5 over 20: ours FL, FR, RL, RR.
    assert_eq!(p.foot_contacts, [true, false, false, true]);
    let mut bad = bytes.clone();
    bad[100] ^= 1;
    assert!(matches!(lure::deploy::go2::LowState::from_bytes(&bad), Err(lure::deploy::go2::Go2Error::Crc { .. })));
    assert!(lure::deploy::go2::LowState::from_bytes(&bytes[..100]).is_err());
}

/// Speech in: a recording (3.5 s of silence, "come here" as espeak-ng says it, silence) played in real time
/// through Silero VAD and Whisper as the verbal source; the robot comes, and the log holds the command
/// as the recogniser heard it (`source: asr`, its start and end).
#[test]
fn deploy_sim_comes_here_when_told_aloud() {
    use lure::interaction::speech::audio;
    if lure::interaction::speech::Models::resolve(&lure::config::SpeechConfig::default()).is_err() {
        assert!(std::env::var_os("LURE_REQUIRE_SPEECH_MODELS").is_none(), "the speech models are required here");
        return;
    }
    let person = lure::geom::Vec3::new(3.0, 0.5, 0.0);
    let yaw = (-person.y).atan2(-person.x);
    let server = Person::start(person, yaw, lure::human::Gesture::Neutral, std::time::Duration::MAX);
    let dir = tempfile::tempdir().unwrap();
    let said = audio::read_wav_16k(&repo().join("tests/fixtures/speech/come_here.wav")).unwrap();
    let mut x = vec![0.0f32; 16000 * 7 / 2];
    x.extend(&said);
    x.extend(vec![0.0f32; 16000 * 8]);
    let wav = dir.path().join("said.wav");
    audio::write_wav(&wav, &x, 16000).unwrap();
    let out = dir.path().join("spoken.mcap");
    let o = deploy_cmd("sim", &server, &format!("wav:{}", wav.display()), 11.0, &out).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    assert!(o.status.success(), "{err}");
    let s = lure::log::read_session(&out).unwrap();
    assert_eq!(s.verbal.len(), 1, "{:?}: {err}", s.verbal);
    let (_, v) = &s.verbal[0];
    assert_eq!(v.source, lure::log::VerbalSource::Asr);
    assert!(v.text.to_lowercase().contains("come"), "{v:?}");
    // Said from 3.5 s to about 4.4 s of the recording, which starts playing when the verbal source starts,
    // up to a second or so before the session's clock (the set-up between).
    let (start, end) = (v.start_ns as f64 * 1e-9, v.end_ns as f64 * 1e-9);
    assert!((2.0..4.0).contains(&start) && (0.5..1.5).contains(&(end - start)), "{start} - {end}");
    let t = ticks(&out);
    let target = person * ((person.length() - 0.7) / person.length());
    let last = t.last().unwrap().1.true_position_m.unwrap();
    let d = (lure::geom::Vec3::new(last[0], last[1], 0.0) - target).length();
    eprintln!("come here (spoken): ended {d:.2} m from the come-here point");
    assert!(d <= 1.0, "ended at {last:?}, {d:.2} m from {target:?}: {err}");
}

/// A recogniser's slip ("come hear") is understood as the command it means; nonsense is not understood
/// (logged in `/lure/events`), and the command in force stays.
#[test]
fn deploy_understands_a_slip_and_logs_what_it_cannot() {
    let server = person_ahead(3.0);
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("slip.mcap");
    let verbal = std::net::UdpSocket::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port();
    let child = deploy_cmd("dry-run", &server, &format!("udp://127.0.0.1:{verbal}"), 4.0, &out)
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(2000));
    let talk = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
    talk.send_to(b"come hear\n", ("127.0.0.1", verbal)).unwrap();
    std::thread::sleep(std::time::Duration::from_millis(600));
    talk.send_to(b"the weather is nice today\n", ("127.0.0.1", verbal)).unwrap();
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    assert!(o.status.success(), "{err}");
    let bytes = std::fs::read(&out).unwrap();
    let mut events = Vec::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        if m.channel.topic == lure::log::topics::EVENTS {
            let v: serde_json::Value = serde_json::from_slice(&m.data).unwrap();
            events.push(format!("{} {}", v["name"].as_str().unwrap_or(""), v["message"].as_str().unwrap_or("")));
        }
    }
    assert!(
        events
            .iter()
            .any(|e| e.starts_with("deploy/understood") && e.contains("\"come hear\" understood as \"come here\"")),
        "{events:?}"
    );
    assert!(
        events.iter().any(|e| e.starts_with("deploy/not-understood") && e.contains("\"come here\" stays in force")),
        "{events:?}"
    );
}
