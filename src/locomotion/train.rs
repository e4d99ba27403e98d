//! Training the learned velocity tracker (`lure train tracker`): PPO in the simulator, stage after stage
//! when the config lists `stages`, with progress, checkpoints (weights, optimiser state, history) and
//! resumption. The training record written beside the weights ([`TrainRecord`]) is what a learned tracker
//! is loaded by.

use super::env::TrackerEnv;
use super::ppo::{Adam, IterStats, iterate};
use crate::config::TrackerTrainConfig;
use crate::nn::ActorCritic;
use crate::rng::Rng;
use crate::sim::Setup;
use anyhow::Context;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// What is written beside the weights (`FILE.json`).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct TrainRecord {
    pub config: TrackerTrainConfig,
    pub iterations_done: usize,
    pub adam_step: u64,
    pub wall_s: f64,
    pub cores: usize,
    pub obs_dim: usize,
    pub history: Vec<IterStats>,
    /// The policy a fine-tuning run started from (`--init`, or the stage before): its file, config,
    /// iterations, wall time and, under its own `init`, what it started from, so a staged policy's record holds
    /// every stage's config.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub init: Option<serde_json::Value>,
    /// Which stage of how many this was, when the config has further stages.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stage: Option<[usize; 2]>,
    /// Every robot's box level of the obstacle curriculum at the checkpoint, so that `--resume` goes on from
    /// them.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub curriculum_levels: Vec<usize>,
}

/// A candle error as one line (candle appends a backtrace to some messages).
fn brief(e: candle_core::Error) -> anyhow::Error {
    anyhow::anyhow!("{}", e.to_string().lines().next().unwrap_or("candle error").trim())
}

use crate::nn::sidecar as side;

fn save(path: &Path, ac: &ActorCritic, adam: &Adam, record: &TrainRecord) -> anyhow::Result<()> {
    ac.varmap.save(path).map_err(brief).with_context(|| format!("writing {}", path.display()))?;
    let adam_path = side(path, ".adam.safetensors");
    adam.save(&adam_path).map_err(brief).with_context(|| format!("writing {}", adam_path.display()))?;
    let json = side(path, ".json");
    std::fs::write(&json, serde_json::to_string_pretty(record)?)
        .with_context(|| format!("writing {}", json.display()))?;
    Ok(())
}

/// Loads `path`'s weights into `ac` and returns its training record, refusing another observation layout;
/// errors start with `flag`.
fn load_trained(ac: &mut ActorCritic, path: &Path, obs_dim: usize, flag: &str) -> anyhow::Result<TrainRecord> {
    let record = read_record(path, flag)?;
    anyhow::ensure!(
        record.obs_dim == obs_dim,
        "{flag}: {} was trained with {} observations, this setup has {obs_dim}",
        path.display(),
        record.obs_dim,
    );
    ac.varmap
        .load(path)
        .map_err(brief)
        .with_context(|| format!("{flag}: loading weights {} (other hidden layers?)", path.display()))?;
    Ok(record)
}

/// Trains the tracker by `cfg` into `out`, stage after stage when the config lists `stages` (the earlier
/// stages' policies beside `out` as `NAME.stage1.safetensors`, ...), from `init`'s weights (fine-tuning)
/// or seeded ones; with `resume`, finished stages are kept and the unfinished one continues.
pub fn train_tracker(
    setup: &Setup,
    cfg: &TrackerTrainConfig,
    out: &Path,
    init: Option<&Path>,
    resume: bool,
) -> anyhow::Result<()> {
    let stages = cfg.stage_configs()?;
    let n = stages.len();
    let mut previous: Option<PathBuf> = init.map(Path::to_path_buf);
    for (k, stage_cfg) in stages.iter().enumerate() {
        // The last stage writes `out`; the earlier ones `<out>.stage<k>.safetensors` beside it.
        let stage_out = if k + 1 == n { out.to_path_buf() } else { stage_path(out, k + 1) };
        let exists = side(&stage_out, ".json").is_file();
        // Resuming: a finished stage is kept, an unfinished one continues, a later one starts afresh.
        let resume = resume && (k == 0 || exists);
        if resume && exists {
            let done = read_record(&stage_out, "--resume")?.iterations_done;
            if done >= stage_cfg.iterations && k + 1 < n {
                eprintln!("stage {}/{n}: {} is done ({done} iterations)", k + 1, stage_out.display());
                previous = Some(stage_out);
                continue;
            }
        }
        if n > 1 {
            eprintln!("stage {}/{n}: {} iterations into {}", k + 1, stage_cfg.iterations, stage_out.display());
        }
        let init = if resume { None } else { previous.as_deref() };
        train_stage(setup, stage_cfg, &stage_out, init, resume, (n > 1).then_some([k + 1, n]))?;
        previous = Some(stage_out);
    }
    Ok(())
}

/// Where stage `k` (1-based) of a run writing `out` puts its policy: `p.safetensors` -> `p.stage1.safetensors`.
fn stage_path(out: &Path, k: usize) -> PathBuf {
    let name = out.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let stem = name.strip_suffix(".safetensors").unwrap_or(&name);
    out.with_file_name(format!("{stem}.stage{k}.safetensors"))
}

/// The training record beside `path`; errors start with `flag`.
pub fn read_record(path: &Path, flag: &str) -> anyhow::Result<TrainRecord> {
    let json = side(path, ".json");
    let text = std::fs::read_to_string(&json).with_context(|| format!("{flag}: reading {}", json.display()))?;
    serde_json::from_str(&text).with_context(|| format!("{flag}: {} is not a training record", json.display()))
}

/// One stage: PPO with `cfg` into `out`, from `init`'s weights (or seeded ones), or resuming `out`.
fn train_stage(
    setup: &Setup,
    cfg: &TrackerTrainConfig,
    out: &Path,
    init: Option<&Path>,
    resume: bool,
    stage: Option<[usize; 2]>,
) -> anyhow::Result<()> {
    let mut env = TrackerEnv::new(cfg, &setup.sim_cfg, &setup.robot_cfg, setup.model.clone())?;
    let mut ac = ActorCritic::new(env.obs_dim, 12, &cfg.hidden, cfg.init_std).map_err(brief)?;
    crate::nn::seeded_init(&ac.varmap, cfg.seed).map_err(brief)?;
    if cfg.gait_prior != crate::config::GaitPrior::None {
        // Start as the prior: corrections begin at zero.
        ac.zero_actor_output().map_err(brief)?;
    }
    let mut adam = Adam::new(cfg.ppo.learning_rate);
    let mut record = TrainRecord {
        config: cfg.clone(),
        iterations_done: 0,
        adam_step: 0,
        wall_s: 0.0,
        cores: std::thread::available_parallelism().map_or(1, |n| n.get()),
        obs_dim: env.obs_dim,
        history: Vec::new(),
        init: None,
        stage,
        curriculum_levels: Vec::new(),
    };
    if let Some(init) = init {
        let theirs = load_trained(&mut ac, init, env.obs_dim, "--init")?;
        let mut theirs_json = serde_json::json!({
            "file": init,
            "config": theirs.config,
            "iterations": theirs.iterations_done,
            "wall_s": theirs.wall_s,
        });
        if let Some(before) = theirs.init {
            theirs_json["init"] = before;
        }
        record.init = Some(theirs_json);
        eprintln!("starting from {} ({} iterations)", init.display(), theirs.iterations_done);
    }
    if resume {
        record = load_trained(&mut ac, out, env.obs_dim, "--resume")?;
        // The config is this run's (a longer run may resume a shorter one).
        record.config = cfg.clone();
        let adam_path = side(out, ".adam.safetensors");
        adam = Adam::load(&adam_path, cfg.ppo.learning_rate, record.adam_step)
            .map_err(brief)
            .with_context(|| format!("--resume: {}", adam_path.display()))?;
        if !record.curriculum_levels.is_empty() {
            env.set_levels(&record.curriculum_levels)
                .with_context(|| format!("--resume: {} (another envs?)", side(out, ".json").display()))?;
        }
        eprintln!("resuming {} at iteration {}", out.display(), record.iterations_done);
    }
    let hm = &setup.sim_cfg.heightmap;
    let mirror = if cfg.ppo.symmetry_coef > 0.0 {
        anyhow::ensure!(
            (hm.y_range_m[0] + hm.y_range_m[1]).abs() < 1e-6,
            "ppo.symmetry_coef needs a heightmap symmetric about y = 0; sim.heightmap.y_range_m is {:?}",
            hm.y_range_m
        );
        Some(crate::locomotion::obs::Mirror::new(hm.nx, hm.ny))
    } else {
        None
    };
    let mut rng = Rng::fork(cfg.seed, 1_000_000 + record.iterations_done as u64);
    let t0 = Instant::now();
    let wall_before = record.wall_s;
    let start = record.iterations_done;
    for it in start..cfg.iterations {
        let ti = Instant::now();
        let stats = iterate(&ac, &mut adam, &mut env, cfg.steps_per_iteration, &cfg.ppo, mirror.as_ref(), &mut rng, it)
            .map_err(|e| brief(e).context("training stopped"))?;
        let dt = ti.elapsed().as_secs_f64();
        let steps_per_s = (cfg.envs * cfg.steps_per_iteration) as f64 / dt;
        let done = it + 1 - start;
        let eta = t0.elapsed().as_secs_f64() / done as f64 * (cfg.iterations - it - 1) as f64;
        eprintln!(
            "iter {:>5}/{} reward/step {:+.4} episode return {} value loss {:.4} std {:.3} level {:.2}{} | {:.0} control steps/s ({:.0} physics; rollout {:.2} s, update {:.2} s) ETA {:.0} s",
            it + 1,
            cfg.iterations,
            stats.mean_reward,
            stats.mean_episode_return.map_or("   -   ".into(), |r| format!("{r:+.3}")),
            stats.value_loss,
            stats.action_std,
            stats.curriculum_level,
            if mirror.is_some() { format!(" symmetry {:.4}", stats.symmetry) } else { String::new() },
            steps_per_s,
            steps_per_s * 4.0,
            stats.rollout_s,
            stats.update_s,
            eta
        );
        record.history.push(stats);
        record.iterations_done = it + 1;
        record.adam_step = adam.step;
        record.wall_s = wall_before + t0.elapsed().as_secs_f64();
        if record.iterations_done.is_multiple_of(cfg.checkpoint_every.max(1))
            || record.iterations_done == cfg.iterations
        {
            record.curriculum_levels =
                if cfg.curriculum.obstacle_probability > 0.0 { env.levels() } else { Vec::new() };
            save(out, &ac, &adam, &record)?;
        }
    }
    Ok(())
}
