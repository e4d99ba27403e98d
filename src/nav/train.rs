//! Training the navigation policy (paper IV-C to IV-E, V-B): `bc` fits the demonstrations alone;
//! `dagger` rolls the current policy out in the reconstructed scenes, labels every visited state with the
//! local expert's goal, aggregates and refits; `lure` is DAgger with progressive goal cueing.

use super::data::{Dataset, fit, loss};
use super::policy::NavPolicy;
use super::rollout::RolloutSetup;
use super::rounds::{EpisodeRef, OnPolicy, Round, Split, on_policy, split_demonstrations};
use crate::nn::Adam;
use crate::rng::Rng;
use anyhow::Context;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The training methods.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// DAgger with progressive goal cueing (the paper's method).
    Lure,
    /// DAgger without cueing.
    Dagger,
    /// Behaviour cloning on the demonstrations alone.
    Bc,
    /// Adversarial imitation: a discriminator on state-goal pairs, an adversarial policy update.
    Gail,
}

impl Method {
    pub fn name(self) -> &'static str {
        match self {
            Method::Lure => "lure",
            Method::Dagger => "dagger",
            Method::Bc => "bc",
            Method::Gail => "gail",
        }
    }
}

/// Where a run checkpoints after every round (the policy at `path`, the optimiser and the aggregated data
/// beside it), and whether it starts from that checkpoint.
#[derive(Debug, Clone, Copy)]
pub struct Checkpoint<'a> {
    pub path: &'a Path,
    pub resume: bool,
}

/// Where a run starts: a fresh policy, or (fine-tuning, the new-user adaptation of paper V-D) a trained one
/// whose rounds it continues on the episodes given.
#[derive(Default)]
pub enum Start {
    #[default]
    Fresh,
    /// The base policy (loaded with this run's layout): its weights and input standardisation; a fresh
    /// optimiser; the aggregated data starts from these episodes' demonstrations (the base's is not kept);
    /// DAgger's rounds, and so its mixture beta^k, continue from the base's count for `dagger_iterations` more.
    FineTune(Box<NavPolicy>),
}

fn adam_path(p: &Path) -> std::path::PathBuf {
    crate::nn::sidecar(p, ".adam.safetensors")
}

fn data_path(p: &Path) -> std::path::PathBuf {
    crate::nn::sidecar(p, ".data.safetensors")
}

/// What a checkpoint's record holds.
#[derive(Debug, Serialize, Deserialize)]
struct Progress {
    config: crate::config::NavConfig,
    rounds: Vec<Round>,
    adam_step: u64,
}

fn save_checkpoint(
    c: &Checkpoint,
    policy: &mut NavPolicy,
    adam: &Adam,
    data: &Dataset,
    p: Progress,
) -> anyhow::Result<()> {
    policy.meta.record = serde_json::to_value(&p)?;
    policy.save(c.path)?;
    let a = adam_path(c.path);
    adam.save(&a).map_err(|e| anyhow::anyhow!("{e}")).with_context(|| format!("writing {}", a.display()))?;
    data.save(&data_path(c.path))
}

/// The checkpoint at `c.path`: policy, optimiser, aggregated data and rounds done. Its config must be the
/// run's but for `dagger_iterations` (a run can be resumed with more rounds).
fn load_checkpoint(
    c: &Checkpoint,
    rs: &RolloutSetup,
    method: Method,
) -> anyhow::Result<(NavPolicy, Adam, Dataset, Vec<Round>)> {
    let policy = NavPolicy::load(c.path, rs.layout).context("--resume")?;
    anyhow::ensure!(
        policy.meta.method == method.name(),
        "--resume: {} was trained by `{}`, not `{}`",
        c.path.display(),
        policy.meta.method,
        method.name()
    );
    let p: Progress = serde_json::from_value(policy.meta.record.clone()).with_context(|| {
        format!("--resume: {} holds no training progress (a finished or foreign policy?)", c.path.display())
    })?;
    let mut theirs = p.config.clone();
    theirs.dagger_iterations = rs.cfg.dagger_iterations;
    anyhow::ensure!(
        &theirs == rs.cfg,
        "--resume: {} was trained with another navigation config (only dagger_iterations may change)",
        c.path.display()
    );
    let a = adam_path(c.path);
    let adam = Adam::load(&a, rs.cfg.learning_rate, p.adam_step)
        .map_err(|e| anyhow::anyhow!("{e}"))
        .with_context(|| format!("--resume: {}", a.display()))?;
    let data = Dataset::load(&data_path(c.path), rs.layout.input_dim()).context("--resume")?;
    Ok((policy, adam, data, p.rounds))
}

/// The rounds a trained policy's record lists (its untrained round 0 not counted).
pub fn rounds_done(policy: &NavPolicy) -> usize {
    let rounds = policy.meta.record["rounds"].as_array();
    rounds.map_or(0, |r| r.iter().filter_map(|x| x["round"].as_u64()).max().unwrap_or(0) as usize)
}

/// A DAgger round's rollouts: what they are given, and where they run.
pub struct RoundSpec<'a> {
    pub round: usize,
    pub beta: f32,
    pub cue: f32,
    pub seed: u64,
    /// The episodes rolled out (the training split's training share).
    pub episodes: &'a [&'a EpisodeRef<'a>],
}

/// Runs a round's rollouts: here ([`Local`]), or sharded elsewhere (`lure train nav --ray`), giving what
/// [`on_policy`] gives here.
pub trait RoundRollouts {
    fn rollouts(&self, rs: &RolloutSetup, policy: &NavPolicy, round: &RoundSpec) -> anyhow::Result<OnPolicy>;
}

/// The rollouts on this machine.
pub struct Local;

impl RoundRollouts for Local {
    fn rollouts(&self, rs: &RolloutSetup, policy: &NavPolicy, r: &RoundSpec) -> anyhow::Result<OnPolicy> {
        on_policy(rs, policy, r.beta, r.episodes, r.cue, true, r.seed)
    }
}

/// Round `round`'s rollout seed and DAgger's mixture (the expert drives with probability beta = beta0^round).
pub fn round_seed_and_beta(cfg: &crate::config::NavConfig, round: usize) -> (u64, f32) {
    (cfg.seed ^ ((round as u64) << 32), cfg.dagger_beta.powi(round as i32))
}

/// The cueing probability `method` rolls out with.
pub fn cue_of(cfg: &crate::config::NavConfig, method: Method) -> f32 {
    if method == Method::Lure { cfg.cue_probability } else { 0.0 }
}

/// Trains a policy by `method` on `episodes` (each with its scene); `progress` sees each round.
///
/// Every fifth episode (when there are five) is held out to validate on, two ways: the demonstration
/// loss (the policy on the recorded states) and the on-policy loss (the policy on the states it visits
/// itself there, against the local expert: what DAgger minimises).
pub fn train(
    rs: &RolloutSetup,
    episodes: &[EpisodeRef],
    method: Method,
    start: Start,
    checkpoint: Option<Checkpoint>,
    progress: impl FnMut(&Round),
) -> anyhow::Result<(NavPolicy, Vec<Round>)> {
    train_with(rs, episodes, method, start, checkpoint, &Local, progress)
}

/// [`train`] with each round's rollouts run by `rollouts`.
pub fn train_with(
    rs: &RolloutSetup,
    episodes: &[EpisodeRef],
    method: Method,
    start: Start,
    checkpoint: Option<Checkpoint>,
    rollouts: &dyn RoundRollouts,
    mut progress: impl FnMut(&Round),
) -> anyhow::Result<(NavPolicy, Vec<Round>)> {
    if method == Method::Gail {
        anyhow::ensure!(
            matches!(start, Start::Fresh),
            "--init: GAIL does not fine-tune (it has no rounds to continue)"
        );
        anyhow::ensure!(
            !checkpoint.is_some_and(|c| c.resume),
            "--resume: GAIL runs are not checkpointed (its rounds are minutes; rerun it)"
        );
        return super::gail::train_gail(rs, episodes, progress);
    }
    let cfg = rs.cfg;
    let Split { demos, val, train_eps, val_eps } = split_demonstrations(rs, episodes);
    let cue = cue_of(cfg, method);
    let on_policy_val = |p: &NavPolicy| -> anyhow::Result<f32> {
        if val_eps.is_empty() {
            return Ok(f32::NAN);
        }
        loss(p, &on_policy(rs, p, 0.0, &val_eps, cue, false, cfg.seed ^ 0xfeed)?.data)
    };
    let (mut policy, mut adam, mut data, mut rounds) = match (checkpoint, start) {
        (Some(c), _) if c.resume => load_checkpoint(&c, rs, method)?,
        (_, Start::FineTune(base)) => {
            let mut policy = *base;
            let base_rounds = rounds_done(&policy);
            policy.meta.method = method.name().to_string();
            let mut r0 = Round::untrained(loss(&policy, &val)?, on_policy_val(&policy)?);
            r0.round = base_rounds;
            (policy, Adam::new(cfg.learning_rate), demos.clone(), vec![r0])
        }
        _ => {
            let mut policy = NavPolicy::new(rs.layout.clone(), &cfg.hidden, method.name(), cfg.seed)?;
            if cfg.normalize_inputs && !demos.is_empty() {
                policy.fit_normalization(&demos.rows, cfg.min_input_std)?;
            }
            let r0 = Round::untrained(loss(&policy, &val)?, on_policy_val(&policy)?);
            (policy, Adam::new(cfg.learning_rate), demos.clone(), vec![r0])
        }
    };
    let done = rounds.last().map_or(0, |r| r.round);
    let wall_before = rounds.last().map_or(0.0, |r| r.wall_s);
    let t0 = std::time::Instant::now();
    // A fine-tuning run's first round is the base's count.
    let n_rounds = rounds.first().map_or(0, |r| r.round) + cfg.dagger_iterations.max(1);
    for round in done..n_rounds {
        let mut rng = Rng::fork(cfg.seed, 31 + round as u64);
        let (mut held_share, mut skipped_cues) = (f32::NAN, 0);
        let clock = std::time::Instant::now();
        if method != Method::Bc && round > 0 {
            // Roll out the current policy, label what it visits, aggregate.
            let (seed, beta) = round_seed_and_beta(cfg, round);
            let spec = RoundSpec { round, beta, cue, seed, episodes: &train_eps };
            let got = rollouts.rollouts(rs, &policy, &spec)?;
            (held_share, skipped_cues) = (got.held_share, got.skipped_cues);
            data.extend(got.data);
            data.cap(cfg.max_rows, &mut rng);
        }
        let rollout_s = clock.elapsed().as_secs_f64();
        let train_loss = fit(&policy, &mut adam, &data, cfg.epochs, cfg.batch, cfg.lr_final_fraction, &mut rng)?;
        let fit_s = clock.elapsed().as_secs_f64() - rollout_s;
        let (val_loss, on_policy_val_loss) = (loss(&policy, &val)?, on_policy_val(&policy)?);
        let r = Round {
            round: round + 1,
            rows: data.len(),
            train_loss,
            val_loss,
            on_policy_val_loss,
            held_share,
            skipped_cues,
            wall_s: wall_before + t0.elapsed().as_secs_f64(),
            rollout_s,
            fit_s,
            validate_s: clock.elapsed().as_secs_f64() - rollout_s - fit_s,
        };
        progress(&r);
        rounds.push(r);
        if let Some(c) = &checkpoint {
            let p = Progress { config: cfg.clone(), rounds: rounds.clone(), adam_step: adam.step };
            save_checkpoint(c, &mut policy, &adam, &data, p)?;
        }
    }
    Ok((policy, rounds))
}
