//! What `lure train nav` and `lure eval nav` work with: the sessions of a data directory, reconstructed and
//! split into training and held-out episodes, the text encoder with every command's embedding, the
//! policy's input layout, the robots' tracker, and the rollout setup over them.

use super::obs::{NavLayout, StateInputs, Vocabulary};
use super::rollout::{RolloutSetup, TrackerMaker};
use super::rounds::EpisodeRef;
use crate::config::{self, NavConfig, Overrides, PlannerConfig};
use crate::interaction::paraphrase::Paraphrases;
use crate::interaction::text::{CachedEncoder, EncoderSpec};
use crate::locomotion::policy::{TrackerChoice, tracker_factory};
use crate::scene::Scene;
use crate::sim::Setup;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// Where a navigation command's inputs come from.
#[derive(Debug, Clone)]
pub struct NavInputs<'a> {
    /// Sessions (searched recursively for .mcap).
    pub data: &'a Path,
    /// Subjects whose sessions to use (all when empty).
    pub subjects: &'a [String],
    /// Navigation config file (else configs/nav.toml, else the embedded copy).
    pub config: Option<&'a Path>,
    /// `--set` overrides (`nav.`, `tracker.` run-time options).
    pub sets: &'a Overrides,
    pub tracker: &'a TrackerChoice,
    pub encoder: &'a EncoderSpec,
}

/// (training, held-out) episodes: per subject, every n-th session (n = 1 / holdout) is held out.
pub fn split_sessions(scenes: &[(PathBuf, Scene)], holdout: f32) -> (Vec<EpisodeRef<'_>>, Vec<EpisodeRef<'_>>) {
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

/// Everything a navigation command works with: configs, the reconstructed sessions, the embeddings, the
/// policy's input layout and the robots' tracker.
pub struct NavContext {
    pub setup: Setup,
    pub cfg: NavConfig,
    pub planner: PlannerConfig,
    pub scenes: Vec<(PathBuf, Scene)>,
    pub texts: Texts,
    pub layout: NavLayout,
    pub tracker: Box<TrackerMaker>,
}

impl NavContext {
    /// Loads everything `a` names for the world `setup`.
    pub fn load(setup: Setup, a: &NavInputs) -> anyhow::Result<Self> {
        let cfg = config::load::<NavConfig>(a.config, &a.sets.of("nav"))?.value;
        let planner = config::load::<PlannerConfig>(None, &[])?.value;
        let scenes = crate::scene::load_dir(a.data, a.subjects)?;
        let texts = texts(&scenes, a.encoder)?;
        let g = &setup.sim_cfg.obstacle_map;
        let inputs = StateInputs {
            velocity: cfg.velocity_input,
            previous_goal: cfg.previous_goal,
            command_clock: cfg.command_clock,
        };
        let layout = NavLayout::new(texts.identity.clone(), texts.dim, g.nx, g.ny, inputs);
        let tracker: Box<TrackerMaker> =
            Box::new(tracker_factory(a.tracker, &a.sets.of("tracker"), &setup.sim_cfg, &setup.model));
        Ok(Self { setup, cfg, planner, scenes, texts, layout, tracker })
    }

    /// (training, held-out) episodes by the config's `holdout`.
    pub fn split(&self) -> (Vec<EpisodeRef<'_>>, Vec<EpisodeRef<'_>>) {
        split_sessions(&self.scenes, self.cfg.holdout)
    }

    pub fn rollout_setup(&self) -> RolloutSetup<'_> {
        RolloutSetup {
            setup: &self.setup,
            planner: &self.planner,
            cfg: &self.cfg,
            layout: &self.layout,
            tracker: &self.tracker,
            vocabulary: Vocabulary { embeddings: &self.texts.embeddings, paraphrases: &self.texts.paraphrases },
        }
    }
}
