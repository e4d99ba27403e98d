//! Every file in configs/ parses and round-trips; broken configs are errors naming file and key.

use super::util::repo;
use lure::config::{self, ConfigFile, RobotConfig, SceneConfig, SimConfig};
use serde::Serialize;
use serde::de::DeserializeOwned;
use std::path::Path;

fn round_trip<T: ConfigFile + PartialEq + std::fmt::Debug + Serialize + DeserializeOwned>(path: &Path) {
    let text = std::fs::read_to_string(path).unwrap();
    let a: T = config::parse_str(&text, &path.display().to_string(), &[]).unwrap();
    let rendered = config::to_toml(&a).unwrap();
    let b: T = config::parse_str(&rendered, "rendered", &[]).unwrap();
    assert_eq!(a, b, "{} does not round-trip", path.display());
}

#[test]
fn every_config_file_parses_and_round_trips() {
    let mut seen = 0;
    let mut stack = vec![repo().join("configs")];
    while let Some(dir) = stack.pop() {
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                stack.push(path);
                continue;
            }
            // Beside the configs, not configs: the cluster job files (configs/cluster/).
            if path.extension().is_none_or(|e| e != "toml") {
                continue;
            }
            let rel = path.strip_prefix(repo()).unwrap().to_string_lossy().replace('\\', "/");
            match rel.as_str() {
                "configs/robot.toml" => round_trip::<RobotConfig>(&path),
                "configs/sim.toml" => round_trip::<SimConfig>(&path),
                "configs/tracker.toml" => round_trip::<lure::config::TrackerTrainConfig>(&path),
                "configs/planner.toml" => round_trip::<lure::config::PlannerConfig>(&path),
                "configs/mocap.toml" => round_trip::<lure::config::MocapConfig>(&path),
                "configs/nav.toml" => round_trip::<lure::config::NavConfig>(&path),
                "configs/synthetic.toml" => round_trip::<lure::config::SyntheticConfig>(&path),
                "configs/deploy.toml" => round_trip::<lure::config::DeployConfig>(&path),
                "configs/speech.toml" => round_trip::<lure::config::SpeechConfig>(&path),
                "configs/course.toml" => round_trip::<lure::config::CourseConfig>(&path),
                r if r.starts_with("configs/scenes/") => round_trip::<SceneConfig>(&path),
                other => panic!("{other}: no config type known for this file; add it to this test"),
            }
            seen += 1;
        }
    }
    assert!(seen >= 4, "{seen} config files");
}

#[test]
fn the_box_scene_is_the_tracker_protocols_box() {
    // `lure sim --scene box` is how one watches the protocol's 0.15 m box: it must be that box.
    let path = repo().join("configs/scenes/box.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    let scene: SceneConfig = config::parse_str(&text, &path.display().to_string(), &[]).unwrap();
    assert_eq!(scene.obstacles, lure::locomotion::eval::box_scene(0.15).obstacles);
}

/// The struct's `Default` (what its field docs state) is what the shipped file holds, but for what `lists`
/// copies from the file into the default: lists the file gives as examples (the tracker's training stages, the
/// mocap scene's obstacles), whose default is empty.
fn default_is_the_file<T: ConfigFile + PartialEq + std::fmt::Debug>(lists: impl Fn(&T, &mut T)) {
    let file: T = config::parse_str(T::EMBEDDED, T::DEFAULT_PATH, &[]).unwrap();
    let mut default = T::default();
    lists(&file, &mut default);
    assert_eq!(file, default, "{}: the file and the struct's Default differ", T::DEFAULT_PATH);
}

fn none<T>(_: &T, _: &mut T) {}

#[test]
fn defaults_equal_the_shipped_files() {
    use lure::config::{MocapConfig, NavConfig, PlannerConfig, SyntheticConfig, TrackerTrainConfig};
    default_is_the_file::<RobotConfig>(none);
    default_is_the_file::<SimConfig>(none);
    default_is_the_file::<PlannerConfig>(none);
    default_is_the_file::<TrackerTrainConfig>(|f, d| d.stages.clone_from(&f.stages));
    default_is_the_file::<MocapConfig>(|f, d| d.obstacles.clone_from(&f.obstacles));
    default_is_the_file::<NavConfig>(none);
    default_is_the_file::<SyntheticConfig>(none);
    default_is_the_file::<lure::config::DeployConfig>(none);
    default_is_the_file::<lure::config::SpeechConfig>(none);
    default_is_the_file::<lure::config::CourseConfig>(none);
    // The flat scene is the scene default.
    default_is_the_file::<SceneConfig>(none);
    // Every config is listed above.
    assert_eq!(config::KNOWN.len(), 11);
}

#[test]
fn broken_configs_name_file_key_and_expectation() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("sim.toml");
    for (text, key) in [
        ("solver_iterations = \"many\"\n", "solver_iterations"),
        ("[heightmap]\nnx = 3\nresolution = 0.1\n", "resolution"),
        ("[pattern]\nfreq_hz = [1]\n", "pattern.freq_hz"),
        ("dt_s = -1.0\n", "dt_s"),
    ] {
        std::fs::write(&path, text).unwrap();
        let err = config::load::<SimConfig>(Some(&path), &[]).unwrap_err().to_string();
        assert!(err.contains("sim.toml") && err.contains(key), "{text:?}: {err}");
    }
    std::fs::write(&path, "dt_s = = 1\n").unwrap();
    let err = config::load::<SimConfig>(Some(&path), &[]).unwrap_err().to_string();
    assert!(err.contains("sim.toml") && err.contains("TOML"), "{err}");
    let err = config::load::<SimConfig>(None, &["heightmap.nx=oops".into()]).unwrap_err().to_string();
    assert!(err.contains("heightmap.nx"), "{err}");
    let err = config::load::<SceneConfig>(None, &["obstacles=[{kind=\"pyramid\"}]".into()]).unwrap_err().to_string();
    assert!(err.contains("obstacles") && err.contains("pyramid"), "{err}");
}

/// configs/tracker.toml, stage by stage, is the config the shipped tracker's record says each of its stages
/// trained with: `lure train tracker` retrains it with one command.
#[test]
fn the_tracker_config_s_stages_are_the_shipped_tracker_s() {
    use lure::config::TrackerTrainConfig;
    let path = repo().join("configs/tracker.toml");
    let cfg: TrackerTrainConfig =
        config::parse_str(&std::fs::read_to_string(&path).unwrap(), "configs/tracker.toml", &[]).unwrap();
    let stages = cfg.stage_configs().unwrap();
    let record: serde_json::Value =
        serde_json::from_slice(&std::fs::read(repo().join("assets/policies/tracker.safetensors.json")).unwrap())
            .unwrap();
    // The last stage's record; under `init`, the stage before's, and so on down to stage 1.
    let mut chain = vec![&record];
    while let Some(before) = chain.last().unwrap().get("init") {
        chain.push(before);
    }
    chain.reverse();
    assert_eq!(stages.len(), chain.len(), "stages in the config, stages in the record");
    for (k, (stage, rec)) in stages.iter().zip(&chain).enumerate() {
        let trained: TrackerTrainConfig = serde_json::from_value(rec["config"].clone()).unwrap();
        assert_eq!(*stage, trained, "stage {}", k + 1);
        let iterations = rec.get("iterations_done").or(rec.get("iterations")).and_then(|v| v.as_u64());
        assert_eq!(iterations, Some(stage.iterations as u64), "stage {}", k + 1);
    }
    assert_eq!(stages.len(), 6);
}

#[test]
fn broken_tracker_stages_name_the_stage() {
    use lure::config::TrackerTrainConfig;
    for (set, key) in [
        ("stages=[{iterations=0}]", "stages[0].iterations"),
        ("stages=[{iterations=5, set=[\"ppo.lr=1\"]}]", "ppo.lr"),
        ("stages=[{iterations=5, set=[\"hidden=3\"]}]", "stage 2"),
        ("stages=[{iterations=5, set=[\"stages=[]\"]}]", "stages[0].set"),
        ("stages=[{iters=5}]", "iters"),
    ] {
        let err = config::load::<TrackerTrainConfig>(None, &[set.into()]).unwrap_err().to_string();
        assert!(err.contains(key), "{set}: {err}");
    }
    let two = config::load::<TrackerTrainConfig>(None, &["stages=[{iterations=7, set=[\"seed=9\"]}]".into()]).unwrap();
    let s = two.value.stage_configs().unwrap();
    assert_eq!((s[1].iterations, s[1].seed, s[0].seed), (7, 9, 1));
    assert!(s.iter().all(|c| c.stages.is_empty()));
}
