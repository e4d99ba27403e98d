//! `lure train nav`: trains the navigation policy by LURE (DAgger with progressive goal cueing), DAgger,
//! BC or GAIL on the sessions of a data directory, with a progress line per round.

use super::nav_common::NavInputArgs;
use crate::nav::rounds::Round;
use crate::nav::train::{Checkpoint, Method, Start, train};
use anyhow::Context;
use std::path::PathBuf;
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
}

pub fn run(a: NavArgs) -> anyhow::Result<ExitCode> {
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
    let (mut policy, rounds) = train(&rs, &train_eps, a.method, start, Some(checkpoint), |r: &Round| {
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
    })?;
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
