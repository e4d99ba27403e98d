//! What `lure train nav` and `lure eval nav` share: the sessions of a data directory, reconstructed and
//! split into training and held-out episodes, the text encoder with every command's embedding, the
//! policy's input layout, and the rollout setup.

use super::{Setup, SetupArgs};
use crate::config::{self, NavConfig, PlannerConfig};
use crate::interaction::paraphrase::Paraphrases;
use crate::interaction::text::{CachedEncoder, EncoderSpec};
use crate::locomotion::VelocityTracker;
use crate::locomotion::policy::{TrackerChoice, tracker_factory};
use crate::nav::policy::{NavLayout, StateInputs};
use crate::nav::rollout::RolloutSetup;
use crate::nav::train::EpisodeRef;
use crate::scene::Scene;
use anyhow::Context;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// What `lure train nav` and `lure eval nav` read: the sessions, the configs, the tracker and the encoder.
#[derive(Debug, clap::Args)]
pub struct NavInputArgs {
    #[command(flatten)]
    pub setup: SetupArgs,
    /// Sessions (searched recursively for .mcap), e.g. the default data set data/sessions.
    #[arg(long, value_name = "DIR")]
    pub data: PathBuf,
    /// Subjects whose sessions to use (repeatable) [default: 1, the main demonstrator].
    #[arg(long = "subject", default_values_t = vec!["1".to_string()])]
    pub subjects: Vec<String>,
    /// Navigation config [default: configs/nav.toml, else the embedded copy].
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Override a navigation-config value: `--nset dagger_iterations=2`.
    #[arg(long = "nset", value_name = "KEY=VALUE")]
    pub nsets: Vec<String>,
    /// The robots' velocity tracker: a learned one's file, `trot` (the trot controller) or `shipped` (the
    /// shipped learned tracker).
    #[arg(long, value_name = "FILE|trot|shipped", default_value = "shipped")]
    pub tracker: TrackerChoice,
    /// Change a run-time option of a learned tracker's record for this run (repeatable):
    /// `prior_terrain_margin_m`, `prior_follow_terrain`, `yaw_rate_integral_per_s`, `yaw_rate_integral_max_radps`.
    #[arg(long = "tracker-set", value_name = "KEY=VALUE")]
    pub tracker_sets: Vec<String>,
    /// The text encoder: `minilm` (embedded, offline), `e5:DIR` (the paper's E5, a local Hugging Face
    /// directory with config.json, tokenizer.json, model.safetensors; "query: " prefix) or `bert:DIR` (a
    /// BERT sentence-transformer, no prefix).
    #[arg(long, value_name = "SPEC", default_value = "minilm")]
    pub encoder: EncoderSpec,
}

/// Every session under `dir` of the given subjects (all when empty), reconstructed, in path order.
pub fn load_scenes(dir: &Path, subjects: &[String]) -> anyhow::Result<Vec<(PathBuf, Scene)>> {
    anyhow::ensure!(
        dir.is_dir(),
        "--data {}: no such directory (make the default data set with `lure collect --synthetic --dataset --out {}`)",
        dir.display(),
        dir.display()
    );
    let mut files = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for entry in std::fs::read_dir(&d).with_context(|| format!("reading {}", d.display()))? {
            let p = entry?.path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|e| e == "mcap") {
                files.push(p);
            }
        }
    }
    files.sort();
    let mut out = Vec::new();
    for f in files {
        let s = crate::log::read_session(&f).with_context(|| format!("reading {}", f.display()))?;
        if !subjects.is_empty() && !subjects.contains(&s.info.subject) {
            continue;
        }
        out.push((f, crate::scene::reconstruct(&s)));
    }
    anyhow::ensure!(!out.is_empty(), "--data {}: no sessions of subjects {subjects:?}", dir.display());
    Ok(out)
}

/// (training, held-out) episodes: per subject, every n-th session (n = 1 / holdout) is held out.
pub fn split(scenes: &[(PathBuf, Scene)], holdout: f32) -> (Vec<EpisodeRef<'_>>, Vec<EpisodeRef<'_>>) {
    let period = if holdout > 0.0 { (1.0 / holdout).round().max(2.0) as usize } else { usize::MAX };
    let mut seen: HashMap<String, usize> = HashMap::new();
    let (mut train, mut held) = (Vec::new(), Vec::new());
    for (path, scene) in scenes {
        let k = seen.entry(scene.subject.clone()).or_default();
        let to_held = period != usize::MAX && *k % period == period - 1;
        *k += 1;
        for e in &scene.episodes {
            if e.goals.is_empty() {
                continue;
            }
            let name = format!("{}#{}", path.display(), e.index);
            if to_held { held.push((scene, e, name)) } else { train.push((scene, e, name)) }
        }
    }
    (train, held)
}

/// The encoder's embeddings of every command in `scenes` and all their paraphrases.
pub struct Texts {
    pub identity: String,
    pub dim: usize,
    pub embeddings: HashMap<String, Vec<f32>>,
    pub paraphrases: Paraphrases,
}

pub fn texts(scenes: &[(PathBuf, Scene)], encoder: &EncoderSpec) -> anyhow::Result<Texts> {
    let paraphrases = Paraphrases::load(None)?;
    let mut enc = CachedEncoder::new(encoder.load()?);
    let mut all: Vec<String> = scenes
        .iter()
        .flat_map(|(_, s)| s.episodes.iter().flat_map(|e| e.commands.iter().map(|(_, t)| t.clone())))
        .collect();
    all.sort();
    all.dedup();
    let mut every: Vec<String> = Vec::new();
    for t in &all {
        every.push(t.clone());
        every.extend(paraphrases.of(t).iter().map(|s| s.to_string()));
    }
    every.sort();
    every.dedup();
    let refs: Vec<&str> = every.iter().map(String::as_str).collect();
    enc.warm(&refs)?;
    let mut embeddings = HashMap::new();
    for t in &every {
        embeddings.insert(t.clone(), enc.embed(Some(t))?);
    }
    Ok(Texts { identity: enc.identity(), dim: enc.dim(), embeddings, paraphrases })
}

/// A robots' tracker maker, as `tracker_factory` returns.
pub type TrackerMaker = Box<dyn Fn() -> anyhow::Result<Box<dyn VelocityTracker>> + Send + Sync>;

/// Everything a navigation command works with: configs, the reconstructed sessions, the embeddings, the
/// policy's input layout and the robots' tracker.
pub struct NavContext {
    pub setup: Setup,
    pub cfg: NavConfig,
    pub planner: PlannerConfig,
    pub scenes: Vec<(PathBuf, Scene)>,
    pub texts: Texts,
    pub layout: NavLayout,
    pub tracker: TrackerMaker,
}

impl NavContext {
    pub fn load(a: &NavInputArgs) -> anyhow::Result<Self> {
        let setup = a.setup.load()?;
        let cfg = config::load::<NavConfig>(a.config.as_deref(), &a.nsets)?.value;
        let planner = config::load::<PlannerConfig>(None, &[])?.value;
        let scenes = load_scenes(&a.data, &a.subjects)?;
        let texts = texts(&scenes, &a.encoder)?;
        let g = &setup.sim_cfg.obstacle_map;
        let inputs = StateInputs {
            velocity: cfg.velocity_input,
            previous_goal: cfg.previous_goal,
            command_clock: cfg.command_clock,
        };
        let layout = NavLayout::new(texts.identity.clone(), texts.dim, g.nx, g.ny, inputs);
        let tracker: TrackerMaker =
            Box::new(tracker_factory(&a.tracker, &a.tracker_sets, &setup.sim_cfg, &setup.model));
        Ok(Self { setup, cfg, planner, scenes, texts, layout, tracker })
    }

    /// (training, held-out) episodes by the config's `holdout`.
    pub fn split(&self) -> (Vec<EpisodeRef<'_>>, Vec<EpisodeRef<'_>>) {
        split(&self.scenes, self.cfg.holdout)
    }

    pub fn rollout_setup(&self) -> RolloutSetup<'_> {
        RolloutSetup {
            setup: &self.setup,
            planner: &self.planner,
            cfg: &self.cfg,
            layout: &self.layout,
            tracker: &self.tracker,
            embeddings: &self.texts.embeddings,
            paraphrases: &self.texts.paraphrases,
        }
    }
}
