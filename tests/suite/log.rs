//! Interaction logs: round trip, crash tolerance, bad files, duplicates and order, required topics.

use super::util::repo;
use lure::log::{
    self, HumanMsg, LogError, LogWriter, MarkerKind, MarkerMsg, ObstaclesMsg, RobotStateMsg, RodMsg, SCHEMA_VERSION,
    SessionInfo, SessionSource, VerbalMsg, VerbalSource, WriterOptions, topics,
};
use std::path::Path;

fn info(source: SessionSource) -> SessionInfo {
    SessionInfo {
        schema_version: SCHEMA_VERSION,
        source,
        subject: "t".into(),
        scenarios: vec!["go-there".into()],
        robot_model: "go2_lure".into(),
        joint_names: (0..12).map(|i| format!("j{i}")).collect(),
        software_version: "test".into(),
        notes: String::new(),
    }
}

fn state(x: f32) -> RobotStateMsg {
    RobotStateMsg {
        position_m: [x, 0.0, 0.27],
        orientation_xyzw: [0.0, 0.0, 0.0, 1.0],
        linear_velocity_mps: [0.5, 0.0, 0.0],
        angular_velocity_radps: [0.0; 3],
        joint_positions_rad: vec![0.1; 12],
        joint_velocities_radps: vec![0.0; 12],
    }
}

fn human(x: f32) -> HumanMsg {
    HumanMsg {
        left_shoulder_m: [x, 0.2, 1.4],
        left_elbow_m: [x, 0.2, 1.1],
        left_wrist_m: [x, 0.2, 0.8],
        right_shoulder_m: [x, -0.2, 1.4],
        right_elbow_m: [x + 0.3, -0.2, 1.4],
        right_wrist_m: [x + 0.6, -0.2, 1.4],
        pelvis_m: [x, 0.0, 0.9],
        yaw_rad: 0.5,
        tracked: true,
    }
}

fn verbal(text: &str, t: u64) -> VerbalMsg {
    VerbalMsg { text: text.into(), start_ns: t - 100, end_ns: t, source: VerbalSource::Typed, confidence: 1.0 }
}

const S: u64 = 1_000_000_000;

/// Writes `seconds` of a full session at 10 Hz, with "go there" at 1 s and "stop" at 3 s.
fn write_session(path: &Path, seconds: u64) -> LogWriter {
    let mut w = LogWriter::create(path, &info(SessionSource::Live), 0, WriterOptions::default()).unwrap();
    w.obstacles(0, &lure::log::demo::obstacles()).unwrap();
    w.marker(0, &MarkerMsg { kind: MarkerKind::ScenarioStart, scenario: "go-there".into(), episode: 0 }).unwrap();
    for k in 0..seconds * 10 {
        let t = k * S / 10;
        let x = k as f32 * 0.01;
        w.robot_state(t, &state(x)).unwrap();
        w.rod(t, &RodMsg { tip_m: [x + 1.0, 0.0, 0.4], goal_m: [x + 1.0, 0.0, 0.0], tracked: true }).unwrap();
        w.human(t, &human(x)).unwrap();
        if k == 10 {
            w.verbal(t, &verbal("go there", t)).unwrap();
        }
        if k == 30 {
            w.verbal(t, &verbal("Stop.", t)).unwrap();
        }
    }
    w
}

#[test]
fn round_trip_keeps_every_message() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("s.mcap");
    write_session(&path, 5).finish().unwrap();
    let s = log::read_session(&path).unwrap();
    assert!(!s.report.truncated && s.report.warnings.is_empty(), "{:?}", s.report.warnings);
    assert_eq!(s.info, info(SessionSource::Live));
    assert_eq!(s.robot.len(), 50);
    assert_eq!(s.robot[7], (7 * S / 10, state(0.07)));
    assert_eq!(s.human[49].1, human(49.0 * 0.01));
    assert_eq!(s.verbal.iter().map(|(_, v)| v.text.as_str()).collect::<Vec<_>>(), ["go there", "Stop."]);
    assert_eq!(s.obstacles[0].1, lure::log::demo::obstacles());
    // Foxglove channels are there for the viewer.
    assert_eq!(s.report.topics[topics::TF].count, 50);
    assert!(s.report.topics[topics::SCENE].count >= 40);
    assert_eq!(s.report.topics[topics::VERBAL_LOG].count, 2);
    assert!((s.report.topics[topics::ROBOT_STATE].rate_hz() - 10.0).abs() < 0.01);
}

/// A writer that dies without finishing (no summary, nothing after the last flush) leaves a file
/// readable up to about a second before the end; a file cut mid-chunk reads up to the cut.
#[test]
fn killed_writer_loses_at_most_a_second() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("killed.mcap");
    let w = write_session(&path, 10);
    // As if the process were killed: no finish, no drop.
    std::mem::forget(w);
    let s = log::read_session(&path).unwrap();
    assert!(s.report.truncated);
    assert!(s.report.warnings.iter().any(|w| w.contains("summary")), "{:?}", s.report.warnings);
    let last = s.robot.last().unwrap().0;
    assert!(last >= 8 * S, "only {last} ns survived of 9.9 s");

    // Cut a finished file in the middle of its data.
    let full = dir.path().join("full.mcap");
    write_session(&full, 10).finish().unwrap();
    let bytes = std::fs::read(&full).unwrap();
    let cut = dir.path().join("cut.mcap");
    // The data section is the first part of the file; the summary (schemas, indexes) follows.
    std::fs::write(&cut, &bytes[..bytes.len() * 3 / 10]).unwrap();
    let s = log::read_session(&cut).unwrap();
    assert!(s.report.truncated);
    assert!(!s.robot.is_empty() && s.robot.len() < 100, "{} states", s.robot.len());
}

#[test]
fn bad_files_are_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    let garbage = dir.path().join("garbage.mcap");
    std::fs::write(&garbage, b"this is not a log").unwrap();
    let e = log::read_session(&garbage).unwrap_err();
    assert!(matches!(e, LogError::NotMcap { .. }) && e.to_string().contains("garbage.mcap"), "{e}");
    let e = log::read_session(&dir.path().join("none.mcap")).unwrap_err();
    assert!(e.to_string().contains("none.mcap"), "{e}");
    // A directory that does not exist, and a full disk.
    let e = LogWriter::create(
        &dir.path().join("no/such/dir/x.mcap"),
        &info(SessionSource::Sim),
        0,
        WriterOptions::default(),
    )
    .err()
    .unwrap();
    assert!(e.to_string().contains("no/such/dir/x.mcap"), "{e}");
    if Path::new("/dev/full").exists() {
        let e = LogWriter::create(Path::new("/dev/full"), &info(SessionSource::Sim), 0, WriterOptions::default())
            .err()
            .expect("writing to a full disk fails");
        assert!(e.to_string().contains("/dev/full"), "{e}");
    }
}

#[test]
fn missing_required_topic_is_named_and_newer_schema_refused() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("nohuman.mcap");
    let mut w = LogWriter::create(&path, &info(SessionSource::Synthetic), 0, WriterOptions::default()).unwrap();
    w.obstacles(0, &ObstaclesMsg { obstacles: vec![] }).unwrap();
    w.robot_state(0, &state(0.0)).unwrap();
    w.rod(0, &RodMsg { tip_m: [0.0; 3], goal_m: [0.0; 3], tracked: true }).unwrap();
    w.verbal(1, &verbal("stop", 1000)).unwrap();
    w.finish().unwrap();
    let e = log::read_session(&path).unwrap_err().to_string();
    assert!(e.contains(topics::HUMAN) && e.contains("nohuman.mcap"), "{e}");

    let path = dir.path().join("future.mcap");
    let mut future = info(SessionSource::Sim);
    future.schema_version = SCHEMA_VERSION + 1;
    let mut w = LogWriter::create(&path, &future, 0, WriterOptions::default()).unwrap();
    w.robot_state(0, &state(0.0)).unwrap();
    w.finish().unwrap();
    let e = log::read_session(&path).unwrap_err();
    assert!(matches!(e, LogError::NewerSchema { found, .. } if found == SCHEMA_VERSION + 1), "{e}");
}

#[test]
fn duplicates_and_out_of_order_are_handled_and_counted() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("messy.mcap");
    let mut w = LogWriter::create(&path, &info(SessionSource::Sim), 0, WriterOptions::default()).unwrap();
    for t in [0, S / 10, S / 10, 3 * S / 10, 2 * S / 10, 4 * S / 10] {
        w.robot_state(t, &state(t as f32 * 1e-9)).unwrap();
    }
    w.finish().unwrap();
    let s = log::read_session(&path).unwrap();
    let st = &s.report.topics[topics::ROBOT_STATE];
    assert_eq!((st.count, st.duplicates, st.out_of_order), (5, 1, 1));
    let times: Vec<u64> = s.robot.iter().map(|(t, _)| *t).collect();
    assert_eq!(times, [0, S / 10, 2 * S / 10, 3 * S / 10, 4 * S / 10]);
}

/// A log written by the official Python writer (tests/interop/write_fixture.py) reads in full.
#[test]
fn reads_the_python_written_fixture() {
    let s = log::read_session(&repo().join("tests/fixtures/python_session.mcap")).unwrap();
    assert_eq!(s.info.subject, "py");
    assert_eq!(s.info.source, SessionSource::Live);
    assert_eq!((s.robot.len(), s.rod.len(), s.human.len(), s.verbal.len()), (50, 50, 50, 2));
    assert_eq!(s.obstacles[0].1.obstacles.len(), 2);
    assert!(s.obstacles[0].1.obstacles[1].distractor);
    assert_eq!(s.verbal[1].1.source, VerbalSource::Typed);
    assert!((s.robot[10].1.position_m[0] - 1.0).abs() < 1e-6);
    let scene = lure::scene::reconstruct(&s).unwrap();
    assert_eq!(scene.episodes.len(), 1);
    assert_eq!(scene.episodes[0].scenario.name(), "come-here");
}

/// When every message of a required topic is undecodable, the error says how many there were, not that
/// there are none.
#[test]
fn undecodable_messages_are_counted_in_the_error() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("garbled.mcap");
    let mut w = mcap::Writer::new(std::io::BufWriter::new(std::fs::File::create(&path).unwrap())).unwrap();
    let mut channel = |topic: &str| {
        let schema = w.add_schema("x", "jsonschema", b"{}").unwrap();
        w.add_channel(schema, topic, "json", &Default::default()).unwrap()
    };
    let ids: Vec<(u16, &str)> = [topics::SESSION, topics::ROBOT_STATE, topics::ROD, topics::HUMAN, topics::OBSTACLES]
        .iter()
        .map(|t| (channel(t), *t))
        .collect();
    let mut put = |id: u16, t: u64, data: &[u8]| {
        let header = mcap::records::MessageHeader { channel_id: id, sequence: 0, log_time: t, publish_time: t };
        w.write_to_known_channel(&header, data).unwrap();
    };
    put(ids[0].0, 0, &serde_json::to_vec(&info(SessionSource::Synthetic)).unwrap());
    put(ids[1].0, 0, &serde_json::to_vec(&state(0.0)).unwrap());
    put(ids[2].0, 0, &serde_json::to_vec(&RodMsg { tip_m: [0.0; 3], goal_m: [0.0; 3], tracked: true }).unwrap());
    for k in 0..68 {
        put(ids[3].0, k, b"{\"left_shoulder_m\": \"garbled\"}");
    }
    put(ids[4].0, 0, &serde_json::to_vec(&ObstaclesMsg { obstacles: vec![] }).unwrap());
    w.finish().unwrap();
    drop(w);
    let e = log::read_session(&path).unwrap_err().to_string();
    assert!(e.contains("68") && e.contains(topics::HUMAN) && e.contains("garbled.mcap"), "{e}");
}
