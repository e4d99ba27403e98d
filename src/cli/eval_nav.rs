//! `lure eval nav`: the paper's evaluation protocol (V-C) for a navigation policy, on the training
//! episodes and on held-out sessions, as a table, JSON, and (`--report DIR`) a markdown report and a bar
//! chart comparing every method evaluated into that directory.

use super::common::RayJobs;
use super::nav_common::NavInputArgs;
use crate::eval::nav::{JobSpec, NavReport, ReportMeta, Shard, VerbalInput, aggregate, jobs, run_jobs, selected};
use crate::eval::shard::{Partial, PartialFile, PartialSplit, jobs_digest};
use crate::eval::wordings;
use crate::interaction::grounding::Grounding;
use crate::interaction::paraphrase::Paraphrases;
use crate::nav::obs::Modalities;
use crate::nav::policy::NavPolicy;
use crate::scenario::Scenario;
use anyhow::Context;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

#[derive(Debug, clap::Args)]
pub struct NavEvalArgs {
    #[command(flatten)]
    pub input: NavInputArgs,
    /// The policy (from `lure train nav`), `shipped` (assets/policies/nav.safetensors), or `expert` (the local
    /// expert itself).
    #[arg(long, value_name = "FILE")]
    pub policy: PathBuf,
    /// Robots per episode and scale [default: the config's eval_robots, 20]; the first is nominal, the
    /// others' physics (mass, inertia, friction, motor strength) randomised.
    #[arg(long)]
    pub robots: Option<usize>,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
    /// Write `<method>.json` here and regenerate `report.md` and `fig6.svg` from every result in it.
    #[arg(long, value_name = "DIR")]
    pub report: Option<PathBuf>,
    /// Evaluate only this scenario's episodes (repeatable; a run is the same as in a whole evaluation).
    /// Not with `--report`, whose table needs every scenario.
    #[arg(long, value_enum, value_name = "NAME", conflicts_with = "report")]
    pub scenario: Vec<Scenario>,
    /// Reword every verbal command of the sessions with one of this file's wordings per command and episode
    /// (paraphrases.toml's format; e.g. data/wordings-heldout.toml, wordings training never sees).
    #[arg(long, value_name = "FILE")]
    pub wordings: Option<PathBuf>,
    /// Give the policy each command's text as said, not the command grounding understands it as (as `lure
    /// deploy` does, by the deploy config's `[grounding]`; inputs not understood are dropped there).
    #[arg(long)]
    pub no_grounding: bool,
    /// The modalities the policy is given: both, or speech or gesture alone with the other masked (the
    /// modality ablation, paper V-E; for a policy trained with `nav.modality_dropout`).
    #[arg(long, value_enum, default_value_t = Modalities::Both)]
    pub modalities: Modalities,
    /// Draw every run from above as an SVG (obstacles, the recorded trajectory, the robot's path, the
    /// verdict) under `DIR/<method>/<split>/<scenario>/`.
    #[arg(long, value_name = "DIR")]
    pub plots: Option<PathBuf>,
    /// Evaluate only the I-th of N shares of the runs (every N-th episode-and-scale job from the I-th, each
    /// seeded by its episode and scale) and write a partial report (`--partial`); `lure report merge`
    /// combines the N parts into this evaluation's report.
    #[arg(long, value_name = "I/N", conflicts_with_all = ["report", "json"])]
    pub shard: Option<Shard>,
    /// The shard from the environment: a Slurm array task (SLURM_ARRAY_TASK_ID of SLURM_ARRAY_TASK_COUNT)
    /// or a Kubernetes indexed Job (JOB_COMPLETION_INDEX of LURE_SHARDS).
    #[arg(long, conflicts_with_all = ["shard", "report", "json"])]
    pub shard_from_env: bool,
    /// Where a shard's partial report goes (JSON; `-`: one line on stdout).
    #[arg(long, value_name = "FILE|-", default_value = "-")]
    pub partial: String,
    /// Run the evaluation as `--shards` jobs on a Ray cluster (its head's dashboard, e.g.
    /// http://127.0.0.1:8265), each `lure eval nav ... --shard I/N` with this command's other arguments,
    /// then merge them; a failed shard is resubmitted. The workers must see this binary, the data and the
    /// policy at the same paths (a shared file system).
    #[arg(long, value_name = "URL", conflicts_with_all = ["shard", "shard_from_env"])]
    pub ray: Option<String>,
    #[command(flatten)]
    pub jobs: super::common::RayJobs,
    /// Where `--ray`'s shards write their parts: a directory every node sees (removed parts once merged).
    #[arg(long, value_name = "DIR", default_value = "lure-shards", requires = "ray")]
    pub shard_dir: PathBuf,
}

/// The flags of `lure eval nav` that stay with the driver of a `--ray` run (with whether each takes a value).
const DRIVER_FLAGS: &[(&str, bool)] = &[
    RayJobs::FLAGS[0],
    RayJobs::FLAGS[1],
    RayJobs::FLAGS[2],
    RayJobs::FLAGS[3],
    ("--shard-dir", true),
    ("--json", false),
    ("--report", true),
];

/// `--ray`: the evaluation as shards on the cluster, merged.
fn by_ray(a: &NavEvalArgs, url: &str) -> anyhow::Result<Vec<NavReport>> {
    a.jobs.check()?;
    let cluster = crate::cluster::RayCluster::new(url)?;
    let exe = std::env::current_exe().context("finding the lure executable")?;
    let cwd = std::env::current_dir().context("the working directory")?;
    let run = format!("{:x}", std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH)?.as_millis());
    let dir = cwd.join(&a.shard_dir).join(run);
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    let part = |i: usize| dir.join(format!("part-{i}-of-{}.json", a.jobs.shards));
    // This command's arguments but the driver's own.
    let rest = super::common::args_without(DRIVER_FLAGS);
    let tasks: Vec<crate::cluster::Task> = (0..a.jobs.shards)
        .map(|i| {
            let mut args = rest.clone();
            args.extend([
                "--shard".to_string(),
                format!("{i}/{}", a.jobs.shards),
                "--partial".into(),
                part(i).display().to_string(),
            ]);
            let entrypoint = super::common::ray_entrypoint(&cwd, a.jobs.shard_cpus, &exe, &args);
            crate::cluster::Task { name: format!("shard-{i}-of-{}", a.jobs.shards), entrypoint }
        })
        .collect();
    eprintln!("submitting {} shards to {url}: {}", a.jobs.shards, tasks[0].entrypoint);
    let t0 = Instant::now();
    cluster.run_all(&tasks, a.jobs.shard_cpus as f64, a.jobs.retries, |m| eprintln!("ray: {m}"))?;
    let parts = (0..a.jobs.shards)
        .map(|i| Ok((part(i).display().to_string(), crate::eval::shard::read(&part(i))?)))
        .collect::<anyhow::Result<Vec<_>>>()?;
    eprintln!("{} shards done in {:.0} s; merging", a.jobs.shards, t0.elapsed().as_secs_f64());
    let merged = crate::eval::shard::merge(&parts)?;
    let _ = std::fs::remove_dir_all(&dir);
    if let Some(parent) = dir.parent() {
        let _ = std::fs::remove_dir(parent);
    }
    Ok(merged)
}

pub fn run(a: NavEvalArgs) -> anyhow::Result<ExitCode> {
    anyhow::ensure!(
        a.report.is_none() || a.modalities == Modalities::Both,
        "--report compares methods with both modalities (Fig. 6); evaluate --modalities {} without it",
        a.modalities.name()
    );
    if let Some(url) = &a.ray {
        let reports = by_ray(&a, url)?;
        return finish(&a, &reports);
    }
    let mut ctx = a.input.load()?;
    let verbal = verbal_input(&a, &mut ctx)?;
    let expert = a.policy.as_os_str() == "expert";
    let policy_file =
        if expert { a.policy.clone() } else { crate::nav::policy::policy_file(&a.policy.to_string_lossy())? };
    let policy = if expert {
        None
    } else {
        // The robot-state inputs are the policy's own (the config's need not match them); the encoder and
        // the map must be this data's and config's.
        let p = NavPolicy::load_with_own_state_inputs(&policy_file, &ctx.layout)?;
        ctx.layout = p.meta.layout.clone();
        Some(p)
    };
    let cfg = &ctx.cfg;
    let (train_eps, held) = ctx.split();
    let method = policy.as_ref().map_or("expert".to_string(), |p| p.meta.method.clone());
    let rs = ctx.rollout_setup();
    let robots = a.robots.unwrap_or(cfg.eval_robots);
    let shard = match (a.shard, a.shard_from_env) {
        (Some(s), _) => Some(s),
        (None, true) => Some(crate::eval::shard::from_env(|k| std::env::var(k).ok())?),
        (None, false) => None,
    };
    let mut reports = Vec::new();
    let mut parts = Vec::new();
    for (split_name, eps) in [("training", &train_eps), ("held-out", &held)] {
        if eps.is_empty() {
            continue;
        }
        let t0 = Instant::now();
        let plots = a.plots.as_ref().map(|d| d.join(&method).join(split_name));
        let scales = &cfg.eval_scales;
        let all = jobs(eps, &a.scenario, scales);
        let spec = JobSpec {
            policy: policy.as_ref(),
            robots,
            seed: cfg.seed,
            modalities: a.modalities,
            plots: plots.as_deref(),
        };
        let results = run_jobs(&rs, &spec, eps, &all, shard.unwrap_or(Shard::WHOLE))?;
        let meta = ReportMeta {
            policy: policy_file.display().to_string(),
            method: method.clone(),
            split: split_name.into(),
            episodes: eps.iter().filter(|(_, e, _)| selected(&a.scenario, e.scenario)).count(),
            robots,
            scales: cfg.eval_scales.clone(),
            verbal: verbal.clone(),
            modalities: a.modalities,
        };
        let wall_s = t0.elapsed().as_secs_f64();
        if shard.is_some() {
            let ids: Vec<(String, f32)> = all.iter().map(|(k, s)| (eps[*k].2.clone(), *s)).collect();
            parts.push(PartialSplit { meta, jobs: all.len(), jobs_digest: jobs_digest(&ids), results, wall_s });
        } else {
            reports.push(NavReport::new(meta, aggregate(&results), wall_s));
        }
    }
    if let Some(shard) = shard {
        let jobs: usize = parts.iter().map(|p| p.results.len()).sum();
        let total: usize = parts.iter().map(|p| p.jobs).sum();
        let wall: f64 = parts.iter().map(|p| p.wall_s).sum();
        let file = PartialFile { partial: Partial { shard, seed: cfg.seed, splits: parts } };
        if a.partial == "-" {
            outln!("{}", serde_json::to_string(&file)?);
        } else {
            std::fs::write(&a.partial, serde_json::to_string_pretty(&file)? + "\n")
                .with_context(|| format!("writing {}", a.partial))?;
        }
        eprintln!("shard {shard}: {jobs} of {total} jobs (episode x scale, {robots} robots each) in {wall:.0} s");
        return Ok(ExitCode::SUCCESS);
    }
    finish(&a, &reports)
}

/// Prints the reports (a table, `--json`) and writes `--report`.
fn finish(a: &NavEvalArgs, reports: &[NavReport]) -> anyhow::Result<ExitCode> {
    for r in reports {
        eprintln!(
            "{} ({}{}), {} episodes x {} scales x {} robots, {:.0} s",
            r.meta.method,
            r.meta.split,
            if r.meta.modalities == Modalities::Both {
                String::new()
            } else {
                format!(", {} only", r.meta.modalities.name())
            },
            r.meta.episodes,
            r.meta.scales.len(),
            r.meta.robots,
            r.wall_s
        );
        let scales: String = r.meta.scales.iter().map(|s| format!(" {:>6}", format!("x{s}"))).collect();
        eprintln!(
            "  {:<12} {:>8} {:>10} {:>10} {:>6}   success by scale:{scales}",
            "scenario", "success", "error m", "mse m^2", "runs"
        );
        for (k, v) in &r.scenarios {
            let by: String = r
                .meta
                .scales
                .iter()
                .map(|s| {
                    v.success_by_scale.get(&s.to_string()).map_or(format!(" {:>6}", "-"), |x| format!(" {x:>6.2}"))
                })
                .collect();
            eprintln!(
                "  {k:<12} {:>8.3} {:>10.3} {:>10.3} {:>6}   {:>17}{by}",
                v.success_rate, v.navigation_error_m, v.navigation_mse_m2, v.runs, ""
            );
            if !v.failure_kinds.is_empty() {
                let kinds: Vec<String> = v.failure_kinds.iter().map(|(k, n)| format!("{k} {n}")).collect();
                eprintln!("  {:<12} {} failed: {}", "", v.failures.len(), kinds.join(", "));
            }
        }
        eprintln!(
            "  {:<12} {:>8.3} {:>10.3} {:>10.3}   the paper's: {}",
            "average",
            r.success_rate,
            r.navigation_error_m,
            r.navigation_mse_m2,
            if r.average_scenarios.len() < r.scenarios.len() { "all but stop" } else { "every scenario" }
        );
        if r.with_stop.scenarios.len() > r.average_scenarios.len() {
            eprintln!(
                "  {:<12} {:>8.3} {:>10.3} {:>10.3}",
                "with stop", r.with_stop.success_rate, r.with_stop.navigation_error_m, r.with_stop.navigation_mse_m2
            );
        }
    }
    let Some(first) = reports.first() else { anyhow::bail!("no episodes to evaluate") };
    let (verbal, method) = (&first.meta.verbal, &first.meta.method);
    if let Some(g) = &verbal.grounding {
        eprintln!(
            "verbal: {} inputs{} grounded: {} right, {} another command, {} not understood",
            g.inputs,
            verbal.wordings.as_ref().map_or(String::new(), |w| format!(" reworded from {w},")),
            g.right,
            g.wrong,
            g.not_understood
        );
    }
    let json = crate::eval::nav::reports_json(reports)?;
    if a.json {
        outln!("{json}");
    }
    if let Some(dir) = &a.report {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        let path = dir.join(format!("{method}.json"));
        std::fs::write(&path, &json).with_context(|| format!("writing {}", path.display()))?;
        crate::eval::report::write(dir)?;
        eprintln!("report: {}", dir.join("report.md").display());
    }
    Ok(ExitCode::SUCCESS)
}

/// Rewords the sessions' commands (`--wordings`) and grounds them (unless `--no-grounding`), then embeds
/// what the policy will hear where that changed.
fn verbal_input(a: &NavEvalArgs, ctx: &mut crate::nav::context::NavContext) -> anyhow::Result<VerbalInput> {
    let meant = wordings::commands_of(&ctx.scenes);
    let mut v = VerbalInput::default();
    if let Some(f) = &a.wordings {
        let w = Paraphrases::load(Some(f))?;
        v.wordings = Some(f.display().to_string());
        v.reworded = wordings::reword(&mut ctx.scenes, &w, ctx.cfg.seed);
    }
    if !a.no_grounding {
        let enc = a.input.encoder.load()?;
        let p = Paraphrases::load(None)?;
        let g = Grounding::new(enc.as_ref(), &p)?;
        let rules = crate::config::load::<crate::config::DeployConfig>(None, &[])?.value.grounding;
        v.grounding = Some(wordings::ground(&mut ctx.scenes, &meant, enc.as_ref(), &g, &p, &rules)?);
    }
    if wordings::commands_of(&ctx.scenes) != meant {
        ctx.texts = crate::nav::context::texts(&ctx.scenes, &a.input.encoder)?;
    }
    Ok(v)
}
