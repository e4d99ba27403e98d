//! The learned tracker at run time: loads a policy written by `lure train tracker` (weights, and beside
//! them the training record with the network layout, gait prior and action scale) and acts with the
//! policy's mean action.

use super::integral::YawRateIntegral;
use super::obs::{obs_dim, observe};
use super::tracker::{TrackerInput, VelocityTracker};
use super::trot::{TrotController, TrotParams};
use crate::config::{SimConfig, TrackerTrainConfig};
use crate::nn::ActorCritic;
use crate::robot::RobotModel;
use crate::sim::NUM_JOINTS;
use anyhow::Context;
use candle_core::{Device, Tensor};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// A trained policy behind [`VelocityTracker`].
#[derive(Clone)]
pub struct PolicyTracker {
    net: Arc<ActorCritic>,
    cfg: TrackerTrainConfig,
    prior: Option<TrotController>,
    last_action: [f32; NUM_JOINTS],
    buf: Vec<f32>,
    name: String,
    /// Integral action on the yaw-rate command (`yaw_rate_integral_per_s`), at run time only.
    yaw_integral: YawRateIntegral,
}

// The network is only read; candle tensors on the CPU are safe to share.
unsafe impl Send for PolicyTracker {}
unsafe impl Sync for PolicyTracker {}

/// The training record beside the weights: `FILE.json`.
pub fn record_path(policy: &Path) -> PathBuf {
    crate::nn::sidecar(policy, ".json")
}

/// The keys of a trained tracker's config that may be changed when it runs (`--set tracker.KEY=VALUE` where a learned tracker runs): they act around
/// the network, not inside it. The others shape its network or only its training.
pub const RUN_TIME_KEYS: [&str; 5] = [
    "prior_terrain_margin_m",
    "prior_follow_terrain",
    "prior_gap_narrowing_m",
    "yaw_rate_integral_per_s",
    "yaw_rate_integral_max_radps",
];

/// `cfg` with the run-time overrides `sets` (`key=value`, keys from [`RUN_TIME_KEYS`]) applied.
pub fn with_run_time_sets(
    cfg: &TrackerTrainConfig,
    origin: &str,
    sets: &[String],
) -> anyhow::Result<TrackerTrainConfig> {
    if sets.is_empty() {
        return Ok(cfg.clone());
    }
    for set in sets {
        let key = set.split_once('=').map_or(set.as_str(), |(k, _)| k).trim();
        anyhow::ensure!(
            RUN_TIME_KEYS.contains(&key),
            "--set `tracker.{set}`: `{key}` is not a run-time option of a trained tracker; those are {}",
            RUN_TIME_KEYS.join(", ")
        );
    }
    Ok(crate::config::overlay(cfg, origin, sets)?)
}

impl PolicyTracker {
    /// Loads `policy` and its record, with the run-time overrides `sets` (see [`RUN_TIME_KEYS`]) applied to the
    /// record's config; the observation layout must match this simulator config.
    pub fn load(policy: &Path, sim: &SimConfig, model: &RobotModel, sets: &[String]) -> anyhow::Result<Self> {
        let rec_path = record_path(policy);
        let text =
            std::fs::read_to_string(&rec_path).with_context(|| format!("policy record {}", rec_path.display()))?;
        let rec: super::train::TrainRecord = serde_json::from_str(&text)
            .with_context(|| format!("{} is not a tracker training record", rec_path.display()))?;
        let cfg = with_run_time_sets(&rec.config, &format!("{} `config`", rec_path.display()), sets)?;
        let trained_dim = rec.obs_dim;
        let dim = obs_dim(sim.heightmap.nx * sim.heightmap.ny);
        anyhow::ensure!(
            trained_dim == dim,
            "policy {} was trained on {trained_dim} observations; this simulator config gives {dim} (heightmap grid?)",
            policy.display()
        );
        let mut net =
            ActorCritic::new(dim, NUM_JOINTS, &cfg.hidden, cfg.init_std).map_err(|e| anyhow::anyhow!("{e}"))?;
        net.varmap.load(policy).map_err(|e| {
            anyhow::anyhow!(
                "loading policy {}: {}",
                policy.display(),
                e.to_string().lines().next().unwrap_or("").trim()
            )
        })?;
        let prior = TrotController::prior_for(&cfg, sim, model);
        let yaw_integral = YawRateIntegral::new(
            cfg.yaw_rate_integral_per_s,
            cfg.yaw_rate_integral_max_radps,
            sim.dt_s * super::rollout::DECIMATION as f32,
        );
        Ok(Self {
            net: Arc::new(net),
            cfg,
            prior,
            last_action: [0.0; NUM_JOINTS],
            buf: Vec::new(),
            name: if sets.is_empty() {
                format!("learned ({})", policy.display())
            } else {
                format!("learned ({}; {})", policy.display(), sets.join(", "))
            },
            yaw_integral,
        })
    }
}

impl VelocityTracker for PolicyTracker {
    fn name(&self) -> String {
        self.name.clone()
    }

    fn reset(&mut self) {
        self.last_action = [0.0; NUM_JOINTS];
        self.yaw_integral.reset();
        if let Some(p) = self.prior.as_mut() {
            p.reset();
        }
    }

    fn act(&mut self, input: &TrackerInput) -> [f32; NUM_JOINTS] {
        let cmd = self.yaw_integral.command(input.command, input.state.base_angvel_world.z);
        let input = &TrackerInput { command: cmd, ..*input };
        let base = match self.prior.as_mut() {
            Some(p) => p.act(input),
            None => *input.default_joint_pos_rad,
        };
        observe(input, &self.last_action, &base, &mut self.buf);
        let action = Tensor::from_slice(&self.buf, (1, self.buf.len()), &Device::Cpu)
            .and_then(|x| self.net.actor.forward(&x))
            .and_then(|y| y.flatten_all())
            .and_then(|y| y.to_vec1::<f32>())
            .unwrap_or_else(|_| vec![0.0; NUM_JOINTS]);
        let mut targets = base;
        for (j, (last, target)) in self.last_action.iter_mut().zip(targets.iter_mut()).enumerate() {
            let a = action.get(j).copied().unwrap_or(0.0).clamp(-10.0, 10.0);
            *last = a;
            *target += self.cfg.action_scale * a;
        }
        targets
    }
}

/// The shipped learned tracker, relative to the working directory (the repository).
pub const SHIPPED_TRACKER: &str = "assets/policies/tracker.safetensors";

/// Where the shipped tracker is: in the working directory (a checkout), else in the checkout this binary was
/// built from, so a run started elsewhere walks with the same robots; `None` (with a warning naming both
/// places) where neither has it.
pub fn shipped_tracker() -> Option<std::path::PathBuf> {
    crate::config::shipped(SHIPPED_TRACKER)
        .map_err(|e| {
            eprintln!(
                "warning: the shipped tracker: {e}; robots walk with the trot controller (--tracker FILE names a \
                 learned one)"
            )
        })
        .ok()
}

/// Which tracker simulated robots walk with (the spelling of `--tracker` / `--policy`: `trot`, `shipped`, or a
/// file).
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub enum TrackerChoice {
    /// The shipped learned tracker if present (here or in the checkout the binary was built from), else the
    /// trot controller.
    #[default]
    Shipped,
    /// The model-based trot controller.
    Trot,
    /// A learned tracker from `lure train tracker`.
    File(std::path::PathBuf),
}

impl std::str::FromStr for TrackerChoice {
    type Err = std::convert::Infallible;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Ok(match s {
            "trot" => Self::Trot,
            "shipped" => Self::Shipped,
            f => Self::File(f.into()),
        })
    }
}

/// Makes robots' trackers as `choice` says.
pub fn tracker_factory(
    choice: &TrackerChoice,
    sets: &[String],
    sim: &SimConfig,
    model: &Arc<RobotModel>,
) -> impl Fn() -> anyhow::Result<Box<dyn VelocityTracker>> + Send + Sync + use<> {
    let policy = match choice {
        TrackerChoice::Trot => None,
        TrackerChoice::File(p) => Some(p.clone()),
        TrackerChoice::Shipped => shipped_tracker(),
    };
    // Loaded once: every robot gets a copy sharing the weights (a load per robot re-read the file).
    let learned = match policy {
        Some(p) => Some(PolicyTracker::load(&p, sim, model, sets).map_err(|e| format!("{e:#}"))),
        None if !sets.is_empty() => {
            Some(Err(format!("--set tracker.{}: only a learned tracker has run-time options", sets.join(" tracker."))))
        }
        None => None,
    };
    let trot = TrotController::new(model, TrotParams::for_sim(sim));
    move || -> anyhow::Result<Box<dyn VelocityTracker>> {
        Ok(match &learned {
            Some(Ok(t)) => {
                let mut t = t.clone();
                t.reset();
                Box::new(t)
            }
            Some(Err(e)) => anyhow::bail!("{e}"),
            None => Box::new(trot.clone()),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn run_time_sets_change_only_run_time_keys() {
        let cfg = TrackerTrainConfig::default();
        let sets = ["yaw_rate_integral_per_s=0.5".to_string(), "prior_terrain_margin_m=0.05".to_string()];
        let c = with_run_time_sets(&cfg, "rec.json", &sets).unwrap();
        assert_eq!(c.yaw_rate_integral_per_s, 0.5);
        assert_eq!(c.prior_terrain_margin_m, 0.05);
        assert_eq!((c.hidden.clone(), c.action_scale), (cfg.hidden.clone(), cfg.action_scale));

        let e = with_run_time_sets(&cfg, "rec.json", &["hidden=[8]".into()]).unwrap_err().to_string();
        assert!(e.contains("`hidden`") && e.contains("yaw_rate_integral_per_s"), "{e}");
        let e =
            format!("{:#}", with_run_time_sets(&cfg, "rec.json", &["prior_terrain_margin_m=2".into()]).unwrap_err());
        assert!(e.contains("rec.json") && e.contains("prior_terrain_margin_m"), "{e}");
        let e =
            format!("{:#}", with_run_time_sets(&cfg, "rec.json", &["yaw_rate_integral_per_s=x".into()]).unwrap_err());
        assert!(e.contains("yaw_rate_integral_per_s"), "{e}");
    }
}
