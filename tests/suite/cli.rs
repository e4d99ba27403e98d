//! The `lure` binary: commands run, print what they promise, and fail clearly.

use super::util::repo;
use std::process::{Command, Output};

fn lure(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_lure")).args(args).current_dir(repo()).output().unwrap()
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn sim_prints_a_summary_and_json() {
    let o = lure(&["sim", "--seconds", "2"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    for word in ["base z", "moved", "contacts", "wall"] {
        assert!(out.contains(word), "{out}");
    }
    let o = lure(&["sim", "--seconds", "2", "--scene", "obstacles", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["scene"], "obstacles");
    let z = v["stats"]["final_base_height_m"].as_f64().unwrap();
    assert!(z > 0.15 && z < 0.35, "{z}");
}

#[test]
fn the_shipped_tracker_is_found_outside_the_checkout() {
    // Started in another directory, the robots still walk with the shipped learned tracker (from the checkout
    // the binary was built from), not silently with the trot controller.
    let dir = tempfile::tempdir().unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_lure"))
        .args(["sim", "--seconds", "0.2", "--tracker", "shipped", "--json"])
        .current_dir(dir.path())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let driver = v["driver"].as_str().unwrap();
    assert!(driver.starts_with("learned (") && driver.contains("assets/policies/tracker.safetensors"), "{driver}");
    assert!(!stderr(&o).contains("warning"), "{}", stderr(&o));
}

#[test]
fn sim_walks_a_tracker_with_a_command() {
    let walk = |cmd: &str| {
        let o = lure(&["sim", "--seconds", "3", "--tracker", "trot", "--command", cmd, "--json"]);
        assert!(o.status.success(), "{}", stderr(&o));
        serde_json::from_slice::<serde_json::Value>(&o.stdout).unwrap()
    };
    let v = walk("0.5");
    assert!(v["driver"].as_str().unwrap().contains("trot"), "{v}");
    let moved = |v: &serde_json::Value| v["stats"]["final_xy_m"][0].as_f64().unwrap();
    // 3 s at 0.5 m/s from a stand (the trot controller: 1.0 m); standing: nowhere.
    assert!(moved(&v) > 0.6, "{v}");
    let stand = walk("stand");
    assert!(stand["stats"]["distance_moved_m"].as_f64().unwrap() < 0.1, "{stand}");
    for (args, says) in [
        (vec!["sim", "--tracker", "trot", "--command", "fast"], "forward speed"),
        (vec!["sim", "--tracker", "trot", "--command", "0.5,0,1"], "expected V"),
        (vec!["sim", "--command", "0.5"], "--tracker"),
        (vec!["sim", "--tracker", "missing.safetensors"], "missing.safetensors"),
    ] {
        let o = lure(&args);
        assert!(!o.status.success(), "{args:?}");
        let err = stderr(&o);
        assert!(err.contains(says) && !err.contains("panicked"), "{args:?}: {err}");
    }
}

#[test]
fn bench_sim_json_has_the_contract_keys() {
    let o = lure(&["bench", "sim", "--robots", "2", "--seconds", "0.5", "--threads", "1", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    for key in ["robot_steps_per_sec", "realtime_factor", "robots", "threads", "dt_s"] {
        assert!(v.get(key).is_some(), "missing {key}: {v}");
    }
    assert_eq!(v["robots"], 2);
    assert!(v["robot_steps_per_sec"].as_f64().unwrap() > 0.0);
}

#[test]
fn config_show_resolves_overrides() {
    let o = lure(&["config", "show", "robot", "--set", "robot.pd.kp_nm_per_rad=30"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("kp_nm_per_rad = 30"), "{}", stdout(&o));
    let o = lure(&["config", "show"]);
    assert!(o.status.success());
    for name in ["# robot", "# sim", "# scene"] {
        assert!(stdout(&o).contains(name));
    }
}

#[test]
fn bad_input_is_a_clear_error_not_a_panic() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("robot.toml");
    std::fs::write(&bad, "[pd]\nkp = 20\n").unwrap();
    let o = lure(&["sim", "--seconds", "1", "--robot", bad.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let err = stderr(&o);
    assert!(err.contains("robot.toml") && err.contains("pd.kp"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    for args in [
        vec!["sim", "--scene", "moon"],
        vec!["sim", "--set", "sim.dt_s=fast"],
        vec!["sim", "--set", "nonsense"],
        vec!["config", "show", "weather"],
        vec!["config", "show", "robot", "--set", "pd.kp_nm_per_rad=30"],
        vec!["sim", "--seconds", "-1"],
        vec!["sim", "--seconds", "1e30"],
        vec!["sim", "--seconds", "inf"],
        vec!["sim", "--set", "robot.pd.kp_nm_per_rad=inf"],
        vec!["sim", "--set", "robot.spawn.base_height_m=1e30"],
        vec!["sim", "--set", "sim.randomization.added_mass_kg=[0, 1e30]"],
        vec!["bench", "log", "--minutes", "1e30"],
        vec!["bench", "sim", "--robots", "0"],
    ] {
        let o = lure(&args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).starts_with("error:") && !stderr(&o).contains("panicked"), "{args:?}: {}", stderr(&o));
    }
}

/// `--set CONFIG.KEY=VALUE` is the one override flag: an unknown config, one the command does not read and an
/// unknown key are each an error naming it; the old per-config flags are gone.
#[test]
fn one_override_flag_names_what_is_wrong() {
    for (args, says) in [
        (vec!["sim", "--set", "navv.seed=2"], "unknown config `navv`"),
        (vec!["sim", "--set", "nav.seed=2"], "does not read the `nav` config"),
        (vec!["sim", "--set", "robot.pd.stiff=2"], "pd.stiff"),
        (vec!["sim", "--set", "tracker.prior_terrain_margin_m=0.05"], "has no tracker"),
        (vec!["collect", "--synthetic", "--out", "x.mcap", "--set", "synthetic.rod_lead_m.jumpover=1"], "jumpover"),
        (vec!["train", "nav", "--data", "/nonexistent", "--out", "x", "--nset", "seed=2"], "--nset"),
        (vec!["collect", "--synthetic", "--out", "x.mcap", "--scenario", "swim"], "swim"),
    ] {
        let o = lure(&args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(says) && !stderr(&o).contains("panicked"), "{args:?}: {}", stderr(&o));
    }
}

/// `lure inspect DIR | head -1`: a closed pipe ends the program quietly with success, as ripgrep does.
#[test]
fn a_closed_pipe_ends_quietly() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("run.mcap");
    assert!(lure(&["sim", "--seconds", "0.5", "--out", log.to_str().unwrap()]).status.success());
    for _ in 0..5 {
        let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_lure"))
            .args(["inspect", dir.path().to_str().unwrap()])
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        drop(child.stdout.take());
        let o = child.wait_with_output().unwrap();
        assert!(o.status.success(), "{:?}: {}", o.status, String::from_utf8_lossy(&o.stderr));
        assert!(!String::from_utf8_lossy(&o.stderr).contains("panicked"));
    }
}

#[test]
fn sim_out_then_inspect() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("run.mcap");
    let o = lure(&["sim", "--seconds", "1", "--scene", "obstacles", "--out", log.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = lure(&["inspect", dir.path().to_str().unwrap(), "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let s = &v["sessions"][0];
    assert_eq!(s["source"], "sim");
    assert_eq!(s["topics"]["/lure/robot_state"]["count"], 50);
    assert_eq!(s["topics"]["/tf"]["count"], 50);
    assert!((s["topics"]["/lure/robot_state"]["rate_hz"].as_f64().unwrap() - 50.0).abs() < 0.5);
    // A damaged file among good ones: reported, exit code 2, the good one still listed.
    std::fs::write(dir.path().join("bad.mcap"), b"\x89MCAP0\r\nbroken").unwrap();
    let o = lure(&["inspect", dir.path().to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stdout(&o).contains("run.mcap") && stderr(&o).contains("bad.mcap"), "{}", stderr(&o));
}

#[test]
fn eval_tracker_json_has_the_contract_keys() {
    let o = lure(&["eval", "tracker", "--robots", "1", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    // Without --tracker, the shipped tracker is evaluated, as every other command walks with it.
    let tracker = v["tracker"].as_str().unwrap_or_default();
    assert!(tracker.contains("assets/policies/tracker.safetensors"), "{tracker}");
    for key in ["lin_vel_error_mps", "yaw_rate_error_radps", "fall_rate", "stand_drift_m", "box_clear_rate"] {
        assert!(v.get(key).is_some(), "missing {key}: {v}");
    }
    for h in ["0.10", "0.15", "0.20", "0.25"] {
        assert!(v["box_clear_rate"].get(h).is_some(), "box {h}: {v}");
    }
    for speed in ["0.4", "0.6", "0.8", "1"] {
        assert!(v["box_clear_rate_by_speed"][speed].is_number(), "box at {speed} m/s: {v}");
    }
    for key in ["0.20@0.4", "0.20@0.6", "0.25@0.4", "0.25@0.6"] {
        let o = &v["box_outcomes_walking"][key];
        assert!(o["passed"].is_number() && o["offset_at_centre_m"].is_number(), "box {key}: {v}");
    }
    // The 0.15 m box at 0.8 m/s is the same test under both keys.
    assert_eq!(v["box_clear_rate_by_speed"]["0.8"], v["box_clear_rate"]["0.15"]);
    let grid = v["grid"].as_array().unwrap();
    assert_eq!(grid.len(), 15);
    // The error of the mean velocity cannot exceed the mean error.
    for c in grid {
        let (e, b) = (c["yaw_rate_error_radps"].as_f64().unwrap(), c["yaw_rate_bias_radps"].as_f64().unwrap());
        assert!(b <= e + 1e-6, "{c}");
    }
}

/// A policy written by `lure train tracker` (two stages) loads in `lure eval tracker --policy`, and resumes.
#[test]
fn train_then_eval_a_policy() {
    let dir = tempfile::tempdir().unwrap();
    let policy = dir.path().join("p.safetensors");
    let p = policy.to_str().unwrap();
    let small = ["--set", "tracker.envs=4", "--set", "tracker.hidden=[32]", "--set", "tracker.checkpoint_every=1"];
    let record = |name: &str| -> serde_json::Value {
        serde_json::from_slice(&std::fs::read(dir.path().join(name)).unwrap()).unwrap()
    };
    let stages = "tracker.stages=[{iterations=1, set=[\"ppo.learning_rate=0.0001\", \"curriculum.obstacle_probability=0.5\"]}, \
                  {iterations=1, set=[\"ppo.learning_rate=0.0001\", \"curriculum.obstacle_probability=0.5\"]}]";
    let mut args = vec!["train", "tracker", "--out", p, "--set", "tracker.iterations=2", "--set", stages];
    args.extend(small);
    let o = lure(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("iter     2/2") && stderr(&o).contains("stage 3/3"), "{}", stderr(&o));
    // Stages 1 and 2 beside the policy; each later stage started from the one before with its override, and
    // the last one's record holds the whole chain.
    let first = record("p.stage1.safetensors.json");
    assert_eq!((first["iterations_done"].as_u64(), first["stage"][0].as_u64()), (Some(2), Some(1)));
    let second = record("p.stage2.safetensors.json");
    assert_eq!(second["iterations_done"], 1);
    assert_eq!(second["config"]["ppo"]["learning_rate"], 0.0001);
    assert!(second["init"]["file"].as_str().unwrap().ends_with("p.stage1.safetensors"), "{second}");
    let third = record("p.safetensors.json");
    assert!(third["init"]["file"].as_str().unwrap().ends_with("p.stage2.safetensors"), "{third}");
    assert!(third["init"]["init"]["file"].as_str().unwrap().ends_with("p.stage1.safetensors"), "{third}");
    assert_eq!(third["init"]["init"]["iterations"], 2);
    // With the obstacle curriculum on, the checkpoint keeps every robot's level (stage 1 had it off).
    assert_eq!(third["curriculum_levels"].as_array().map(Vec::len), Some(4), "{third}");
    assert!(first.get("curriculum_levels").is_none(), "{first}");
    // Resuming a longer run of two stages: stage 1 goes on to 3 iterations, the last stage (the policy) to 2.
    let stages =
        "tracker.stages=[{iterations=2, set=[\"ppo.learning_rate=0.0001\", \"curriculum.obstacle_probability=0.5\"]}]";
    let mut args = vec!["train", "tracker", "--out", p, "--set", "tracker.iterations=3", "--set", stages, "--resume"];
    args.extend(small);
    let o = lure(&args);
    assert!(o.status.success() && stderr(&o).contains("iter     3/3"), "{}", stderr(&o));
    assert!(stderr(&o).contains("resuming") && stderr(&o).contains("iter     2/2"), "{}", stderr(&o));
    assert_eq!(record("p.stage1.safetensors.json")["iterations_done"], 3);
    let record = record("p.safetensors.json");
    assert_eq!(record["iterations_done"], 2);
    assert_eq!(record["history"].as_array().unwrap().len(), 2);
    let o = lure(&["eval", "tracker", "--policy", p, "--robots", "1", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(v["tracker"].as_str().unwrap().starts_with("learned"));
    assert!(v["lin_vel_error_mps"].as_f64().unwrap().is_finite());
    // A missing policy and a wrong layout are clear errors.
    let o = lure(&["eval", "tracker", "--policy", dir.path().join("none.safetensors").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("none.safetensors"), "{}", stderr(&o));
    let o = lure(&["eval", "tracker", "--policy", p, "--set", "sim.heightmap.nx=5"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("observations"), "{}", stderr(&o));
}
