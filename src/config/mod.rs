//! Typed TOML configuration: loading, overlays (`--config FILE`, `--set key=value`) and clear errors.
//!
//! Every config is a plain serde struct with `deny_unknown_fields` and per-field defaults, so a file only
//! names what differs from the default. A file is read into a TOML table, `--set` overlays are applied to
//! that table, and only then is it turned into the typed struct, so an unknown key or a wrong type in
//! either place is reported with the file, the dotted key and what was expected.
//!
//! When no file is given, `configs/<name>.toml` in the current directory is used if present, otherwise the
//! copy embedded in the binary, so `lure` runs from anywhere with no set-up.

mod course;
mod deploy;
mod mocap;
mod nav;
mod planner;
mod robot;
mod scene;
mod sim;
mod speech;
mod synthetic;
mod tracker;

pub use course::CourseConfig;
pub use deploy::{
    DeployConfig, EstimatorConfig, Go2Config, GroundingConfig, LimitsConfig, SimSensorsConfig, WatchdogConfig,
};
pub use mocap::{
    BodyMapping, BoneCoordinates, HumanMapping, MocapConfig, ObstacleMapping, ObstacleShape, UpAxis, VerbalLimits,
};
pub use nav::NavConfig;
pub use planner::PlannerConfig;
pub use robot::{Actuation, CollisionConfig, PdConfig, RobotConfig, SpawnConfig};
pub use scene::{GroundConfig, HeightfieldConfig, ObstacleConfig, SceneConfig};
pub use sim::{GridConfig, JointModel, PatternConfig, RandomizationConfig, SimConfig};
pub use speech::{AsrConfig, SpeechConfig, VadConfig};
pub use synthetic::{RodLead, SyntheticConfig};
pub use tracker::{CurriculumConfig, GaitPrior, PpoConfig, RewardScales, TrackerTrainConfig, TrainStage};

use serde::Serialize;
use serde::de::DeserializeOwned;
use std::path::{Path, PathBuf};

/// A config failure, naming the file and, where there is one, the key.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    #[error("cannot read config file {path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("config file {path} is not valid TOML: {message}")]
    Syntax { path: String, message: String },
    #[error("config file {path}: key `{key}`: {message}")]
    Invalid { path: String, key: String, message: String },
    #[error("bad --set `{arg}`: {message}")]
    Set { arg: String, message: String },
    #[error("unknown config `{name}`; known configs: {known}")]
    UnknownName { name: String, known: String },
}

/// A typed config with a name, a default file under `configs/` and an embedded copy of it.
pub trait ConfigFile: DeserializeOwned + Serialize + Default {
    /// The name used by `lure config show NAME`.
    const NAME: &'static str;
    /// The default file, relative to the repository root.
    const DEFAULT_PATH: &'static str;
    /// The text of the default file, embedded at build time.
    const EMBEDDED: &'static str;
    /// Turns relative paths inside the config into paths relative to `base_dir` (the file's directory).
    fn resolve_paths(&mut self, _base_dir: &Path) {}
    /// Checks what types cannot (ranges, lengths); returns `(key, message)` on the first problem.
    fn validate(&self) -> Result<(), (String, String)> {
        Ok(())
    }
}

/// Where a config came from, for messages and for resolving relative paths.
#[derive(Debug, Clone)]
pub enum ConfigSource {
    File(PathBuf),
    Embedded(&'static str),
}

impl ConfigSource {
    pub fn describe(&self) -> String {
        match self {
            ConfigSource::File(p) => p.display().to_string(),
            ConfigSource::Embedded(p) => format!("{p} (embedded default)"),
        }
    }

    /// The directory relative paths in the config are resolved against.
    pub fn base_dir(&self) -> PathBuf {
        match self {
            ConfigSource::File(p) => p.parent().map(Path::to_path_buf).unwrap_or_default(),
            // The embedded copy refers to files of the source tree it was built from.
            ConfigSource::Embedded(p) => in_source_tree(p).parent().map(Path::to_path_buf).unwrap_or_default(),
        }
    }
}

/// `rel` (a repository path) in the source tree this binary was built from: where the files an embedded
/// default refers to are, when the working directory is not a checkout.
pub fn in_source_tree(rel: impl AsRef<Path>) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(rel)
}

/// A shipped file (a repository path such as `assets/policies/tracker.safetensors`): in the working directory
/// (a checkout), else in the source tree this binary was built from; the error names both places.
pub fn shipped(rel: &str) -> Result<PathBuf, String> {
    let here = PathBuf::from(rel);
    let built = in_source_tree(rel);
    [&here, &built]
        .into_iter()
        .find(|p| p.is_file())
        .cloned()
        .ok_or_else(|| format!("neither {} nor {} exists", here.display(), built.display()))
}

/// A resolved config and where it came from.
#[derive(Debug, Clone)]
pub struct Loaded<T> {
    pub value: T,
    pub source: ConfigSource,
}

/// Loads config `T` from `path` (or the default file, or the embedded copy), then applies `sets`.
pub fn load<T: ConfigFile>(path: Option<&Path>, sets: &[String]) -> Result<Loaded<T>, ConfigError> {
    let (text, source) = match path {
        Some(p) => (read(p)?, ConfigSource::File(p.to_path_buf())),
        None => {
            let local = Path::new(T::DEFAULT_PATH);
            if local.is_file() {
                (read(local)?, ConfigSource::File(local.to_path_buf()))
            } else {
                (T::EMBEDDED.to_string(), ConfigSource::Embedded(T::DEFAULT_PATH))
            }
        }
    };
    let mut value = parse_str::<T>(&text, &source.describe(), sets)?;
    value.resolve_paths(&source.base_dir());
    Ok(Loaded { value, source })
}

fn read(path: &Path) -> Result<String, ConfigError> {
    std::fs::read_to_string(path).map_err(|source| ConfigError::Io { path: path.to_path_buf(), source })
}

/// Parses config text (named `origin` in errors), applies `sets`, validates.
pub fn parse_str<T: ConfigFile>(text: &str, origin: &str, sets: &[String]) -> Result<T, ConfigError> {
    let mut table: toml::Table = text
        .parse()
        .map_err(|e: toml::de::Error| ConfigError::Syntax { path: origin.to_string(), message: e.to_string() })?;
    for arg in sets {
        apply_set(&mut table, arg)?;
    }
    let value: T = serde_path_to_error::deserialize(toml::Value::Table(table)).map_err(|e| {
        let key = e.path().to_string();
        ConfigError::Invalid { path: origin.to_string(), key, message: e.into_inner().to_string() }
    })?;
    value.validate().map_err(|(key, message)| ConfigError::Invalid { path: origin.to_string(), key, message })?;
    Ok(value)
}

/// Applies one `key.sub=value` overlay; the value is TOML (`0.3`, `true`, `[1, 2]`) or else a bare string.
fn apply_set(table: &mut toml::Table, arg: &str) -> Result<(), ConfigError> {
    let err = |message: &str| ConfigError::Set { arg: arg.to_string(), message: message.to_string() };
    let Some((key, raw)) = arg.split_once('=') else {
        return Err(err("expected key=value"));
    };
    let key = key.trim();
    if key.is_empty() || key.split('.').any(str::is_empty) {
        return Err(err("empty key"));
    }
    let value = match format!("v = {raw}").parse::<toml::Table>() {
        Ok(mut t) => t.remove("v").unwrap_or_else(|| toml::Value::String(raw.to_string())),
        Err(_) => toml::Value::String(raw.trim().to_string()),
    };
    let parts: Vec<&str> = key.split('.').collect();
    let (last, parents) = parts.split_last().ok_or_else(|| err("empty key"))?;
    let mut cur = table;
    for part in parents {
        let entry = cur.entry(part.to_string()).or_insert_with(|| toml::Value::Table(toml::Table::new()));
        cur = match entry {
            toml::Value::Table(t) => t,
            _ => return Err(err(&format!("`{part}` is not a table"))),
        };
    }
    cur.insert(last.to_string(), value);
    Ok(())
}

/// Applies `sets` (`key.sub=value`, as `--set`) to an already loaded config `value`, named `origin` in errors,
/// and validates the result.
pub fn overlay<T: ConfigFile>(value: &T, origin: &str, sets: &[String]) -> Result<T, ConfigError> {
    let text = toml::to_string(value).map_err(|e| ConfigError::Invalid {
        path: origin.to_string(),
        key: String::new(),
        message: e.to_string(),
    })?;
    parse_str(&text, origin, sets)
}

/// Renders a resolved config as TOML.
pub fn to_toml<T: Serialize>(value: &T) -> anyhow::Result<String> {
    Ok(toml::to_string_pretty(value)?)
}

/// Resolves a path that may be relative to `base_dir`.
pub(crate) fn resolve(base_dir: &Path, p: &Path) -> PathBuf {
    if p.is_absolute() { p.to_path_buf() } else { base_dir.join(p) }
}

/// Checks a number a user or a config gives against the range that fits it: finite, within `[min, max]`
/// (`unit` names what it is). Every duration, rate, gain, mass and height goes through it, so nothing
/// infinite, negative or too large for a `Duration` or the physics reaches the code; the error is the
/// `(key, message)` a config's `validate` returns.
pub fn in_range(key: &str, v: f64, min: f64, max: f64, unit: &str) -> Result<(), (String, String)> {
    if v.is_finite() && v >= min && v <= max {
        Ok(())
    } else {
        Err((key.to_string(), format!("expected {unit} in [{min}, {max}], got {v}")))
    }
}

/// A number of seconds checked by [`in_range`], as a `Duration`.
pub fn seconds(key: &str, v: f64, min_s: f64, max_s: f64) -> Result<std::time::Duration, (String, String)> {
    in_range(key, v, min_s, max_s, "seconds")?;
    Ok(std::time::Duration::from_secs_f64(v))
}

/// The longest a session or run may be asked to last: a week.
pub const MAX_SESSION_S: f64 = 7.0 * 24.0 * 3600.0;

/// A command-line duration in seconds: `--duration`, `--seconds` (clap's value parser): a finite number
/// in (0, a week].
pub fn parse_seconds(s: &str) -> Result<f64, String> {
    let v: f64 = s.trim().parse().map_err(|_| format!("`{s}` is not a number of seconds"))?;
    if v.is_finite() && v > 0.0 && v <= MAX_SESSION_S {
        Ok(v)
    } else {
        Err(format!("expected seconds in (0, {MAX_SESSION_S}], got {s}"))
    }
}

/// The one override flag, `--set CONFIG.KEY=VALUE`, split by config: `robot.pd.kp_nm_per_rad=30` is
/// `pd.kp_nm_per_rad=30` for the robot config. A command reads only some configs ([`Overrides::parse`]'s
/// `reads`); an override of any other is an error naming it, so nothing is silently ignored.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Overrides {
    by_config: Vec<(&'static str, String)>,
}

impl Overrides {
    /// Splits `sets` by config; each must name a config in `reads` (the command's) and a key.
    pub fn parse(sets: &[String], reads: &[&'static str]) -> Result<Self, ConfigError> {
        let mut by_config = Vec::new();
        for s in sets {
            let bad = |message: String| ConfigError::Set { arg: s.clone(), message };
            let Some((prefix, rest)) = s.split_once('.').filter(|(_, r)| r.contains('=')) else {
                return Err(bad(format!("expected CONFIG.KEY=VALUE with CONFIG one of {}", reads.join(", "))));
            };
            let Some(name) = reads.iter().find(|n| **n == prefix) else {
                let message = if KNOWN.iter().any(|(n, _)| *n == prefix) {
                    format!("this command does not read the `{prefix}` config (it reads {})", reads.join(", "))
                } else {
                    format!("unknown config `{prefix}` (this command reads {})", reads.join(", "))
                };
                return Err(bad(message));
            };
            by_config.push((*name, rest.to_string()));
        }
        Ok(Self { by_config })
    }

    /// The overrides of config `name`, prefix removed, in the order given.
    pub fn of(&self, name: &str) -> Vec<String> {
        self.by_config.iter().filter(|(n, _)| *n == name).map(|(_, s)| s.clone()).collect()
    }
}

/// The names `lure config show` knows, with their default files.
pub const KNOWN: &[(&str, &str)] = &[
    (RobotConfig::NAME, RobotConfig::DEFAULT_PATH),
    (SimConfig::NAME, SimConfig::DEFAULT_PATH),
    (SceneConfig::NAME, SceneConfig::DEFAULT_PATH),
    (PlannerConfig::NAME, PlannerConfig::DEFAULT_PATH),
    (TrackerTrainConfig::NAME, TrackerTrainConfig::DEFAULT_PATH),
    (MocapConfig::NAME, MocapConfig::DEFAULT_PATH),
    (NavConfig::NAME, NavConfig::DEFAULT_PATH),
    (SyntheticConfig::NAME, SyntheticConfig::DEFAULT_PATH),
    (DeployConfig::NAME, DeployConfig::DEFAULT_PATH),
    (SpeechConfig::NAME, SpeechConfig::DEFAULT_PATH),
    (CourseConfig::NAME, CourseConfig::DEFAULT_PATH),
];

/// Loads config `name` and renders it resolved, for `lure config show`.
pub fn show(name: &str, path: Option<&Path>, sets: &[String]) -> Result<(String, String), anyhow::Error> {
    fn render<T: ConfigFile>(path: Option<&Path>, sets: &[String]) -> anyhow::Result<(String, String)> {
        let loaded = load::<T>(path, sets)?;
        Ok((loaded.source.describe(), to_toml(&loaded.value)?))
    }
    match name {
        RobotConfig::NAME => render::<RobotConfig>(path, sets),
        SimConfig::NAME => render::<SimConfig>(path, sets),
        SceneConfig::NAME => render::<SceneConfig>(path, sets),
        PlannerConfig::NAME => render::<PlannerConfig>(path, sets),
        TrackerTrainConfig::NAME => render::<TrackerTrainConfig>(path, sets),
        MocapConfig::NAME => render::<MocapConfig>(path, sets),
        NavConfig::NAME => render::<NavConfig>(path, sets),
        SyntheticConfig::NAME => render::<SyntheticConfig>(path, sets),
        DeployConfig::NAME => render::<DeployConfig>(path, sets),
        SpeechConfig::NAME => render::<SpeechConfig>(path, sets),
        CourseConfig::NAME => render::<CourseConfig>(path, sets),
        _ => Err(ConfigError::UnknownName {
            name: name.to_string(),
            known: KNOWN.iter().map(|(n, _)| *n).collect::<Vec<_>>().join(", "),
        }
        .into()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn set_overlays_nested_keys_and_types() {
        let mut t: toml::Table = "[pd]\nkp_nm_per_rad = 20.0\n".parse().unwrap();
        apply_set(&mut t, "pd.kp_nm_per_rad=30").unwrap();
        apply_set(&mut t, "name=go1").unwrap();
        assert_eq!(t["pd"]["kp_nm_per_rad"].as_integer(), Some(30));
        assert_eq!(t["name"].as_str(), Some("go1"));
        assert!(apply_set(&mut t, "novalue").is_err());
        assert!(apply_set(&mut t, "name.sub=1").is_err());
    }

    #[test]
    fn unknown_key_names_file_and_key() {
        let e = parse_str::<SimConfig>("[heightmap]\nnx = 3\nbogus = 1\n", "x.toml", &[]).unwrap_err();
        let msg = e.to_string();
        assert!(msg.contains("x.toml") && msg.contains("bogus"), "{msg}");
    }

    #[test]
    fn wrong_type_names_key_and_expectation() {
        let e = parse_str::<RobotConfig>("[pd]\nkp_nm_per_rad = \"stiff\"\n", "r.toml", &[]).unwrap_err();
        let msg = e.to_string();
        assert!(msg.contains("pd.kp_nm_per_rad") && msg.contains("expected"), "{msg}");
    }

    #[test]
    fn overrides_go_to_their_config_and_unknown_ones_are_named() {
        let sets = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
        let o =
            Overrides::parse(&sets(&["robot.pd.kp_nm_per_rad=30", "nav.seed=2", "robot.name=go1"]), &["robot", "nav"])
                .unwrap();
        assert_eq!(o.of("robot"), ["pd.kp_nm_per_rad=30", "name=go1"]);
        assert_eq!(o.of("nav"), ["seed=2"]);
        assert!(o.of("sim").is_empty());
        let e = Overrides::parse(&sets(&["navv.seed=2"]), &["nav"]).unwrap_err().to_string();
        assert!(e.contains("unknown config `navv`"), "{e}");
        let e = Overrides::parse(&sets(&["mocap.up_axis=\"y\""]), &["robot", "nav"]).unwrap_err().to_string();
        assert!(e.contains("does not read the `mocap` config"), "{e}");
        assert!(Overrides::parse(&sets(&["seed=2"]), &["nav"]).is_err());
        // A bad key is named when the config is loaded.
        let e = load::<NavConfig>(None, &o.of("robot")[..1]).unwrap_err().to_string();
        assert!(e.contains("nav.toml") && e.contains("`pd`"), "{e}");
    }

    #[test]
    fn ranges_refuse_what_does_not_fit() {
        assert!(in_range("k", 1.0, 0.0, 2.0, "m").is_ok());
        for v in [f64::NAN, f64::INFINITY, -1.0, 3.0, 1e300] {
            let (key, msg) = in_range("k", v, 0.0, 2.0, "m").unwrap_err();
            assert!(key == "k" && msg.contains("[0, 2]"), "{v}: {msg}");
        }
        assert_eq!(seconds("t", 0.5, 0.0, 10.0).unwrap(), std::time::Duration::from_millis(500));
        assert!(seconds("t", 1e30, 0.0, 10.0).is_err());
        for bad in ["inf", "nan", "-5", "0", "1e300", "fast"] {
            assert!(parse_seconds(bad).is_err(), "{bad}");
        }
        assert_eq!(parse_seconds("2.5"), Ok(2.5));
    }

    #[test]
    fn missing_file_is_named() {
        let e = load::<SimConfig>(Some(Path::new("/nonexistent/sim.toml")), &[]).unwrap_err();
        assert!(e.to_string().contains("/nonexistent/sim.toml"));
    }
}
