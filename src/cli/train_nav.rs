//! `lure train nav`: trains the navigation policy by LURE (DAgger with progressive goal cueing), DAgger,
//! BC or GAIL on the sessions of a data directory, with a progress line per round.

use super::common::RayJobs;
use super::nav_common::NavInputArgs;
use crate::nav::rounds::Round;
use crate::nav::train::{Checkpoint, Method, Start, train_with};
use anyhow::Context;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

#[derive(Debug, clap::Args)]
pub struct NavArgs {
    #[command(flatten)]
    pub input: NavInputArgs,
    /// lure (DAgger + progressive goal cueing), dagger (no cueing), bc (demonstrations only) or gail.
    #[arg(long, value_enum, default_value_t = Method::Lure)]
    pub method: Method,
    /// The policy file (safetensors; FILE.json beside it).
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
    /// Continue an interrupted run from its checkpoint at `--out` (written after every round; with
    /// `--nset dagger_iterations=N` it runs up to round N). Not for GAIL.
    #[arg(long)]
    pub resume: bool,
    /// Fine-tune this policy instead of starting afresh (new-user adaptation, paper V-D): its weights and
    /// input standardisation, a fresh optimiser, these sessions' demonstrations, and `nav.dagger_iterations`
    /// more of its rounds (DAgger's mixture continuing from its round count). Its layout must be this data's.
    #[arg(long, value_name = "BASE", conflicts_with = "resume")]
    pub init: Option<PathBuf>,
    /// Run each DAgger round's rollouts as `--shards` jobs on a Ray cluster (its head's dashboard, e.g.
    /// http://127.0.0.1:8265): each round's policy is written beside `--out`, each job rolls out a share of
    /// the scenes (`lure train nav ... --rollout-round K --rollout-share I/N`) into a file beside it, and the
    /// learner aggregates and fits as here. The workers must see this binary, the data and `--out`'s
    /// directory at the same paths. The same policy as without `--ray`, for the same seed.
    #[arg(long, value_name = "URL", conflicts_with = "rollout_round")]
    pub ray: Option<String>,
    #[command(flatten)]
    pub jobs: super::common::RayJobs,
    /// A `--ray` job: roll out round K's share of the scenes with `--rollout-policy` into `--rollout-out`.
    #[arg(long, value_name = "K", requires_all = ["rollout_policy", "rollout_share", "rollout_out"])]
    pub rollout_round: Option<usize>,
    #[arg(long, value_name = "FILE")]
    pub rollout_policy: Option<PathBuf>,
    #[arg(long, value_name = "I/N")]
    pub rollout_share: Option<String>,
    #[arg(long, value_name = "FILE")]
    pub rollout_out: Option<PathBuf>,
}

/// The flags that stay with the learner of a `--ray` run (with whether each takes a value).
const DRIVER_FLAGS: &[(&str, bool)] = &[
    RayJobs::FLAGS[0],
    RayJobs::FLAGS[1],
    RayJobs::FLAGS[2],
    RayJobs::FLAGS[3],
    ("--resume", false),
    ("--init", true),
];

fn parse_share(s: &str) -> anyhow::Result<(usize, usize)> {
    let bad = || anyhow::anyhow!("--rollout-share `{s}`: expected I/N with I < N");
    let (i, n) = s.split_once('/').ok_or_else(bad)?;
    let (i, n) = (i.parse::<usize>().map_err(|_| bad())?, n.parse::<usize>().map_err(|_| bad())?);
    anyhow::ensure!(n > 0 && i < n, bad());
    Ok((i, n))
}

/// A `--ray` job's work: one share of round K's rollouts, written to `--rollout-out`.
fn rollout_worker(a: &NavArgs, round: usize) -> anyhow::Result<ExitCode> {
    let t0 = Instant::now();
    let ctx = a.input.load()?;
    let (train_eps, _) = ctx.split();
    let rs = ctx.rollout_setup();
    let (path, out) =
        (a.rollout_policy.as_deref().unwrap_or(Path::new("")), a.rollout_out.as_deref().unwrap_or(Path::new("")));
    let share = parse_share(a.rollout_share.as_deref().unwrap_or(""))?;
    let policy = crate::nav::policy::NavPolicy::load(path, &ctx.layout).context("--rollout-policy")?;
    let (seed, beta) = crate::nav::train::round_seed_and_beta(&ctx.cfg, round);
    let cue = crate::nav::train::cue_of(&ctx.cfg, a.method);
    let eps = crate::nav::rounds::rollout_episodes(&train_eps);
    let got = crate::nav::rounds::on_policy_share(&rs, &policy, beta, &eps, cue, true, seed, share)?;
    got.save(out)?;
    eprintln!(
        "round {round} share {}/{}: {} of {} scene jobs, {} rows to {} ({:.0} s)",
        share.0,
        share.1,
        got.jobs.len(),
        got.jobs_total,
        got.data.len(),
        out.display(),
        t0.elapsed().as_secs_f64()
    );
    Ok(ExitCode::SUCCESS)
}

/// Rounds' rollouts as jobs on a Ray cluster.
struct RayRollouts {
    cluster: crate::cluster::RayCluster,
    /// The worker's executable and arguments but for the round's own.
    exe: PathBuf,
    args: Vec<String>,
    cwd: PathBuf,
    out: PathBuf,
    shards: usize,
    cpus: usize,
    retries: u32,
    dim: usize,
}

impl crate::nav::train::RoundRollouts for RayRollouts {
    fn rollouts(
        &self,
        _rs: &crate::nav::rollout::RolloutSetup,
        policy: &crate::nav::policy::NavPolicy,
        r: &crate::nav::train::RoundSpec,
    ) -> anyhow::Result<crate::nav::rounds::OnPolicy> {
        let side = |suffix: String| crate::nn::sidecar(&self.out, &suffix);
        let policy_file = side(format!(".round-{}.safetensors", r.round));
        policy.save(&policy_file)?;
        let parts: Vec<PathBuf> =
            (0..self.shards).map(|i| side(format!(".round-{}.part-{i}.safetensors", r.round))).collect();
        let tasks: Vec<crate::cluster::Task> = parts
            .iter()
            .enumerate()
            .map(|(i, part)| {
                let mut args = self.args.clone();
                args.extend([
                    "--rollout-round".to_string(),
                    r.round.to_string(),
                    "--rollout-policy".into(),
                    policy_file.display().to_string(),
                    "--rollout-share".into(),
                    format!("{i}/{}", self.shards),
                    "--rollout-out".into(),
                    part.display().to_string(),
                ]);
                let entrypoint = super::common::ray_entrypoint(&self.cwd, self.cpus, &self.exe, &args);
                crate::cluster::Task { name: format!("round-{}-share-{i}-of-{}", r.round, self.shards), entrypoint }
            })
            .collect();
        self.cluster.run_all(&tasks, self.cpus as f64, self.retries, |m| eprintln!("ray: {m}"))?;
        let shares = parts
            .iter()
            .map(|p| crate::nav::rounds::RolloutShare::load(p, self.dim))
            .collect::<anyhow::Result<Vec<_>>>()?;
        for p in parts.iter().chain([&policy_file]) {
            let _ = std::fs::remove_file(p);
            let _ = std::fs::remove_file(crate::nn::sidecar(p, ".json"));
        }
        crate::nav::rounds::combine(shares, r.cue)
    }
}

pub fn run(a: NavArgs) -> anyhow::Result<ExitCode> {
    if let Some(round) = a.rollout_round {
        return rollout_worker(&a, round);
    }
    let t0 = Instant::now();
    let ctx = a.input.load()?;
    let (cfg, scenes, texts) = (&ctx.cfg, &ctx.scenes, &ctx.texts);
    let (train_eps, held) = ctx.split();
    anyhow::ensure!(!train_eps.is_empty(), "--data {}: no episodes with goals to train on", a.input.data.display());
    eprintln!(
        "train nav --method {}: {} training episodes ({} held out) from {} sessions; {} texts embedded by {}; robots' tracker: {}",
        a.method.name(),
        train_eps.len(),
        held.len(),
        scenes.len(),
        texts.embeddings.len(),
        texts.identity,
        (ctx.tracker)()?.name()
    );
    let rs = ctx.rollout_setup();
    let checkpoint = Checkpoint { path: &a.out, resume: a.resume };
    // GAIL's training loss is its adversarial (generator) loss, not a squared distance.
    let train_loss_unit = if a.method == Method::Gail { "(generator, nats)" } else { "m^2" };
    let base = match &a.init {
        Some(b) => Some(crate::nav::policy::policy_file(&b.to_string_lossy())?),
        None => None,
    };
    let (start, first) = match &base {
        Some(b) => {
            let p = crate::nav::policy::NavPolicy::load(b, &ctx.layout).context("--init")?;
            let first = crate::nav::train::rounds_done(&p);
            (Start::FineTune(Box::new(p)), first)
        }
        None => (Start::Fresh, 0),
    };
    let ray = match &a.ray {
        Some(url) => {
            a.jobs.check()?;
            let exe = std::env::current_exe().context("finding the lure executable")?;
            Some(RayRollouts {
                cluster: crate::cluster::RayCluster::new(url)?,
                exe,
                args: super::common::args_without(DRIVER_FLAGS),
                cwd: std::env::current_dir()?,
                out: a.out.clone(),
                shards: a.jobs.shards,
                cpus: a.jobs.shard_cpus,
                retries: a.jobs.retries,
                dim: ctx.layout.input_dim(),
            })
        }
        None => None,
    };
    let rollouts: &dyn crate::nav::train::RoundRollouts = match &ray {
        Some(r) => r,
        None => &crate::nav::train::Local,
    };
    let (mut policy, rounds) = train_with(
        &rs,
        &train_eps,
        a.method,
        start,
        Some(checkpoint),
        rollouts,
        |r: &Round| {
            let mut held = if r.held_share.is_finite() {
                format!(", cueing held {:.0}% of the steps", 100.0 * r.held_share)
            } else {
                String::new()
            };
            if r.skipped_cues > 0 {
                held += &format!(" and skipped {} cues catching up", r.skipped_cues);
            }
            // GAIL does not roll out the held-out episodes: no on-policy loss to show.
            let on_policy = if r.on_policy_val_loss.is_finite() {
                format!(", {:.4} m^2 (on-policy)", r.on_policy_val_loss)
            } else {
                String::new()
            };
            let split = if r.fit_s > 0.0 {
                format!(" (rollout {:.0} s, fit {:.0} s, validation {:.0} s)", r.rollout_s, r.fit_s, r.validate_s)
            } else {
                String::new()
            };
            eprintln!(
                "round {}/{}: {} rows, train loss {:.4} {train_loss_unit}, validation loss {:.4} m^2 (demonstrations){on_policy}{held}, {:.0} s{split}",
                r.round,
                first + cfg.dagger_iterations.max(1),
                r.rows,
                r.train_loss,
                r.val_loss,
                r.wall_s
            );
        },
    )?;
    // The last checkpoint's record (config, rounds, optimiser step: what `--resume` reads), and the run's.
    let mut record = match std::mem::take(&mut policy.meta.record) {
        serde_json::Value::Object(m) => m,
        _ => serde_json::Map::new(),
    };
    let more = serde_json::json!({
        "data": a.input.data,
        "subjects": a.input.subjects,
        "init": base,
        "training_episodes": train_eps.len(),
        "held_out_episodes": held.len(),
        "wall_s": rounds.last().map_or(0.0, |r| r.wall_s),
        "command_wall_s": t0.elapsed().as_secs_f64(),
        "cores": std::thread::available_parallelism().map_or(1, |n| n.get()),
    });
    if let serde_json::Value::Object(m) = more {
        record.extend(m);
    }
    // A run without checkpoints (GAIL) records its config and rounds here.
    record.entry("config").or_insert(serde_json::to_value(cfg)?);
    record.entry("rounds").or_insert(serde_json::to_value(&rounds)?);
    policy.meta.record = serde_json::Value::Object(record);
    policy.save(&a.out)?;
    eprintln!("wrote {} ({:.0} s)", a.out.display(), t0.elapsed().as_secs_f64());
    Ok(ExitCode::SUCCESS)
}
