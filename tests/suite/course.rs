//! The multi-obstacle course, end to end: `lure eval course` runs `lure deploy --robot sim` in the course's
//! scene, fed live by the project's NatNet server (the synthetic person, the tires and the box as rigid
//! bodies) and verbal UDP, the person watching the robot through `--telemetry`.

use super::util::repo;
use serde_json::Value;

/// One lap, the way back straight to the start: the person's commands reach the robot and it zigzags along
/// the tires and stops when told; the run's log, report and picture are written.
#[test]
fn a_course_lap_runs_through_deploy_with_the_person_in_the_loop() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("course");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_lure"))
        .args(["eval", "course", "--out", out.to_str().unwrap(), "--laps", "1", "--json"])
        .args(["--set", "course.return_via_m=[]", "--set", "course.timeout_s=20"])
        .current_dir(repo())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    let log = std::fs::read_to_string(out.join("course.mcap.log")).unwrap_or_default();
    assert!(o.status.success(), "{err}\n{log}");
    let r: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(r, serde_json::from_str::<Value>(&std::fs::read_to_string(out.join("course.json")).unwrap()).unwrap());
    let segs = r["per_lap"][0]["segments"].as_array().unwrap();
    let names: Vec<&str> = segs.iter().map(|s| s["scenario"].as_str().unwrap()).collect();
    assert!(names.len() >= 3 && names[..3] == ["zigzag", "stop", "jump-over"], "{names:?}: {err}");
    // Told "zigzag" at the start, the robot went down the row of tires (the last at 6.4 m) before "stop" ...
    assert!(segs[0]["said_at_s"].as_f64().unwrap() > 0.0);
    assert!(err.contains("\"stop\" (stop), the robot at ("), "{err}");
    let stop_at: f64 =
        err.split("\"stop\" (stop), the robot at (").nth(1).unwrap().split(',').next().unwrap().parse().unwrap();
    assert!(stop_at > 5.5, "the robot was at x = {stop_at} when told to stop: {err}");
    // ... and stopped within the criterion's 0.5 m.
    assert_eq!(segs[1]["success"], true, "{:?}", segs[1]);
    assert!(std::fs::read_to_string(out.join("course.svg")).unwrap().starts_with("<svg"));
    let s = lure::log::read_session(&out.join("course.mcap")).unwrap();
    assert!(s.verbal.len() >= 3, "{} verbal messages", s.verbal.len());
    assert_eq!(s.obstacles.last().map(|(_, o)| o.obstacles.len()), Some(4));
}
