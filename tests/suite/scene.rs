//! Scene reconstruction: episodes split at "stop", their timelines, replay in the simulator, and the
//! log-side heightmap agreeing with the simulator's ray casts.

use super::util::{defaults, world_with_robot};
use lure::geom::{Pose, Quat, Vec3};
use lure::log::{self, demo};
use lure::scene;

#[test]
fn episodes_split_at_stop_with_their_timelines() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("demo.mcap");
    demo::write(&path, 60, "s1").unwrap();
    let s = log::read_session(&path).unwrap();
    let sc = scene::reconstruct(&s).unwrap();
    // 60 s, an episode every 20 s closed by "stop".
    assert_eq!(sc.episodes.len(), 3);
    assert_eq!(sc.episodes.iter().map(|e| e.scenario).collect::<Vec<_>>(), demo::SCENARIOS);
    for e in &sc.episodes {
        assert_eq!(e.commands.iter().map(|(_, c)| c.as_str()).collect::<Vec<_>>(), ["go there", "stop"]);
        assert!((e.duration_s() - 20.0).abs() < 0.05, "{}", e.duration_s());
        assert!(e.gestures.len() > 2000 && e.goals.len() > 190 && e.trajectory.len() > 190);
        assert!(e.start_joints_rad.is_some());
    }
    assert_eq!(sc.terrain.obstacles.len(), 4);
    assert!(scene::is_stop("Stop!") && scene::is_stop("stop there") && !scene::is_stop("don't stop"));
}

#[test]
fn replay_resets_the_robot_to_the_recorded_start() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("demo.mcap");
    demo::write(&path, 45, "s1").unwrap();
    let sc = scene::reconstruct(&log::read_session(&path).unwrap()).unwrap();
    let d = defaults(&[], &[]);
    let e = &sc.episodes[1];
    let mut w = sc.replay_world(1, &d.sim, &d.robot, d.model.clone()).unwrap();
    let s = w.state(0);
    assert!((s.world_from_base.translation - e.start_pose.translation).length() < 1e-4);
    assert!(s.world_from_base.rotation.angle_between(e.start_pose.rotation) < 1e-3);
    let q = e.start_joints_rad.unwrap();
    assert!(s.joint_pos_rad.iter().zip(q).all(|(a, b)| (a - b).abs() < 1e-3), "{:?} vs {q:?}", s.joint_pos_rad);
    // The terrain is there: the box of the stand-in session stands 0.2 m tall at (3, 0).
    w.step();
    w.reset_robot(0, Pose::from_parts(Vec3::new(2.0, 0.0, 0.3), Quat::IDENTITY));
    w.step();
    assert!(w.obstacle_map(0).contains(&1));
}

/// The heightmap computed from a log's obstacle list equals the simulator's ray-cast one.
#[test]
fn log_heightmap_matches_the_simulator() {
    let obstacles = demo::obstacles().obstacles;
    let scene_cfg = lure::config::SceneConfig {
        obstacles: obstacles.iter().map(|o| o.shape.clone()).collect(),
        ..Default::default()
    };
    let d = defaults(&[], &[]);
    let mut w = world_with_robot(&d, &scene_cfg);
    for (x, y, yaw) in [(2.2, 0.1, 0.0), (0.3, 2.4, 1.2), (-2.0, -1.5, -2.5)] {
        let pose = Pose::from_parts(Vec3::new(x, y, 0.3), Quat::from_rotation_z(yaw));
        w.reset_robot(0, pose);
        w.step();
        let pose = w.state(0).world_from_base;
        let grid = &w.config().obstacle_map;
        let sim = w.heightmap(0, Some(grid));
        let from_log = scene::heightmap::heightmap(&obstacles, grid, &pose);
        let differ = sim.heights_m.iter().zip(&from_log.heights_m).filter(|(a, b)| (*a - *b).abs() > 1e-3).count();
        // Tires are a ring of boxes in the simulator: a few cells at their edge may differ.
        assert!(differ <= 6, "{differ} of {} cells differ at ({x}, {y})", sim.heights_m.len());
        let (a, b) = (sim.obstacle_map(0.05), from_log.obstacle_map(0.05));
        assert!(a.iter().zip(&b).filter(|(p, q)| p != q).count() <= 6);
    }
}
