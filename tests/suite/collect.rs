//! Synthetic luring sessions: every scenario's rod-led robot meets its own success criterion, and the
//! recorded episode reconstructs as one episode of that scenario.

use super::util::repo;
use std::process::Command;

#[test]
fn synthetic_episodes_meet_their_scenarios_criteria() {
    let dir = tempfile::tempdir().unwrap();
    // The robot is driven by the shipped learned tracker; a failed demonstration is re-done with a new layout,
    // up to the default 6 tries (`--tries`), as when the default data set is collected (the shipped tracker
    // needed 3 tries for this subject's first jump-over when the rod led the robot over the box at a walk).
    for scenario in ["stop", "go-there", "come-here", "follow-me", "come-around", "jump-over", "zigzag"] {
        let out = dir.path().join(format!("{scenario}.mcap"));
        let o = Command::new(env!("CARGO_BIN_EXE_lure"))
            .args(["collect", "--synthetic", "--scenario", scenario, "--episodes", "1", "--subject", "1"])
            .arg("--out")
            .arg(&out)
            .current_dir(repo())
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(o.status.success(), "{scenario}: {err}");
        assert!(err.contains("1/1 meet"), "{scenario}: {err}");
        let s = lure::log::read_session(&out).unwrap();
        let scene = lure::scene::reconstruct(&s).unwrap();
        assert_eq!(scene.episodes.len(), 1, "{scenario}");
        let e = &scene.episodes[0];
        assert_eq!(e.scenario.name(), scenario);
        assert!(e.commands.last().is_some_and(|(_, t)| lure::scene::is_stop(t)), "{scenario}: {:?}", e.commands);
        // 10 Hz keypoints and goals.
        let hz = e.gestures.len() as f64 / e.duration_s();
        assert!((9.0..=11.5).contains(&hz), "{scenario}: {hz} Hz");
        assert!(!e.goals.is_empty());
    }
}
