//! What every training method's rounds share: the demonstrations as rows and their held-out split, the
//! policy rolled out over a round's episodes with every visited state labelled by the local expert, and a
//! round's figures.

use super::cueing::Timeline;
use super::data::Dataset;
use super::episode::NavEpisode;
use super::obs::{Perception, RobotView};
use super::policy::NavPolicy;
use super::rollout::{Driver, RolloutOptions, RolloutOut, RolloutSetup, rollout};
use crate::geom::{Pose, Quat, Vec3};
use crate::rng::Rng;
use crate::scene::scaling::TerrainScaling;
use crate::scene::{Episode, Scene};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

fn pose_of(s: &crate::log::RobotStateMsg) -> Pose {
    let [x, y, z, w] = s.orientation_xyzw;
    let q = Quat::from_xyzw(x, y, z, w);
    Pose::from_parts(
        Vec3::from_array(s.position_m),
        if q.length_squared() > 1e-9 { q.normalize() } else { Quat::IDENTITY },
    )
}

/// The demonstrations of an episode as rows: the recorded state at each cue with the expert's label.
pub fn demo_rows(rs: &RolloutSetup, scene: &Scene, e: &Episode, augment: bool, rng: &mut Rng, out: &mut Dataset) {
    let tl = Timeline::from_episode(e);
    let grid = &rs.setup.sim_cfg.obstacle_map;
    let mut perception = Perception::new(augment, rs.cfg.gesture_noise_m, (false, false));
    let mut row = Vec::new();
    // The expert's goal of the previous cue, in the world (the policy's memory input).
    let mut last_goal: Option<Vec3> = None;
    for (k, cue) in tl.cues.iter().enumerate() {
        let i = e.states.partition_point(|(t, _)| *t <= cue.t_ns).saturating_sub(1);
        let Some((_, st)) = e.states.get(i) else { continue };
        let pose = pose_of(st);
        let map = crate::scene::heightmap::heightmap(&scene.obstacles, grid, &pose)
            .obstacle_map(rs.setup.sim_cfg.obstacle_threshold_m);
        let view = RobotView {
            world_from_base: pose,
            linvel_world: Vec3::from_array(st.linear_velocity_mps),
            yaw_rate: st.angular_velocity_radps[2],
            obstacle_map: &map,
            previous_goal_world: last_goal,
        };
        perception.observe(rs.layout, rs.vocabulary, cue, view, rng, &mut row);
        let label = tl.expert_label(k, &pose, rs.cfg.max_goal_m, rs.cfg.expert_path_s);
        out.push(&row, label);
        last_goal = Some(crate::geom::yaw_frame(&pose).transform_point(Vec3::new(label[0], label[1], 0.0)));
    }
}

/// JSON writes NaN (a loss not measured) as null; it reads back as NaN.
fn nan_if_null<'de, D: serde::Deserializer<'de>>(d: D) -> Result<f32, D::Error> {
    Ok(Option::<f32>::deserialize(d)?.unwrap_or(f32::NAN))
}

/// One round's figures (round 0: the untrained policy).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Round {
    pub round: usize,
    pub rows: usize,
    /// The fitting loss, m^2 (GAIL: its generator loss).
    #[serde(deserialize_with = "nan_if_null")]
    pub train_loss: f32,
    /// On the held-out episodes' demonstrations, m^2.
    #[serde(deserialize_with = "nan_if_null")]
    pub val_loss: f32,
    /// On the states the policy visits itself in the held-out episodes, against the local expert, m^2.
    #[serde(deserialize_with = "nan_if_null")]
    pub on_policy_val_loss: f32,
    /// The share of the round's rollout steps in which progressive goal cueing held the timeline (LURE;
    /// the paper: the waiting fades out as the policy improves). NaN without cueing or rollouts.
    #[serde(default = "nan", deserialize_with = "nan_if_null")]
    pub held_share: f32,
    /// Cues the round's rollouts skipped catching up with robots ahead of the demonstration (LURE with
    /// `catch_up_s` > 0).
    #[serde(default)]
    pub skipped_cues: u64,
    pub wall_s: f64,
    /// Where the round's time went, s: rolling the policy out (and labelling), fitting, and validating
    /// (both losses). 0 for GAIL, and in checkpoints written before they were recorded.
    #[serde(default)]
    pub rollout_s: f64,
    #[serde(default)]
    pub fit_s: f64,
    #[serde(default)]
    pub validate_s: f64,
}

fn nan() -> f32 {
    f32::NAN
}

impl Round {
    /// Round 0, before any fitting: what the validation losses fall from.
    pub fn untrained(val_loss: f32, on_policy_val_loss: f32) -> Self {
        Self {
            round: 0,
            rows: 0,
            train_loss: f32::NAN,
            val_loss,
            on_policy_val_loss,
            held_share: f32::NAN,
            skipped_cues: 0,
            wall_s: 0.0,
            rollout_s: 0.0,
            fit_s: 0.0,
            validate_s: 0.0,
        }
    }
}

/// What rolling a policy out gave: the labelled states, and the share of steps cueing held.
#[derive(Debug)]
pub struct OnPolicy {
    pub data: Dataset,
    pub held_share: f32,
    pub skipped_cues: u64,
}

/// One scene of a round's rollouts: which episode, which of its scenes, and how many robots.
#[derive(Debug, Clone, Copy, PartialEq)]
struct SceneJob {
    episode: usize,
    scene: usize,
    robots: usize,
}

/// Each of `episodes` rolled out by `robots` robots shared as evenly as possible among `scenes` scenes (at
/// least one robot each, so at most `robots` scenes).
fn scene_jobs(episodes: usize, robots: usize, scenes: usize) -> Vec<SceneJob> {
    let robots = robots.max(1);
    let scenes = scenes.clamp(1, robots);
    (0..episodes)
        .flat_map(|episode| {
            (0..scenes).map(move |scene| SceneJob {
                episode,
                scene,
                robots: robots / scenes + usize::from(scene < robots % scenes),
            })
        })
        .collect()
}

/// The seed of an episode's scene in a round seeded `seed`: scene 0's is what the episode's one scene drew
/// before scenes were shared out, so one scene per episode rolls out as it did.
fn scene_seed(seed: u64, episode: usize, scene: usize) -> u64 {
    seed ^ (episode as u64).wrapping_mul(0x9e37_79b9) ^ (scene as u64).wrapping_mul(0x85eb_ca6b_c2b2_ae35)
}

/// The policy rolled out (with `cue` cueing, no augmentation) over `episodes`, every visited state
/// labelled by the local expert: the data DAgger aggregates, or (on held-out episodes) its validation set.
pub fn on_policy(
    rs: &RolloutSetup,
    policy: &NavPolicy,
    beta: f32,
    episodes: &[&EpisodeRef],
    cue: f32,
    augment: bool,
    seed: u64,
) -> anyhow::Result<OnPolicy> {
    let share = on_policy_share(rs, policy, beta, episodes, cue, augment, seed, (0, 1))?;
    combine(vec![share], cue)
}

/// One scene job's part of a share: its rows (in the share's data, in job order) and counters.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct JobRows {
    pub job: usize,
    pub rows: usize,
    pub steps: u64,
    pub held_steps: u64,
    pub skipped_cues: u64,
}

/// A share of a round's rollouts: the scene jobs `(i, n)` takes (every n-th from the i-th; each seeded by
/// its episode and scene, not by the share), their rows in job order.
#[derive(Debug, Clone)]
pub struct RolloutShare {
    pub jobs_total: usize,
    pub jobs: Vec<JobRows>,
    pub data: Dataset,
}

/// The scene jobs of `share` rolled out, as [`on_policy`] rolls them out.
#[allow(clippy::too_many_arguments)]
pub fn on_policy_share(
    rs: &RolloutSetup,
    policy: &NavPolicy,
    beta: f32,
    episodes: &[&EpisodeRef],
    cue: f32,
    augment: bool,
    seed: u64,
    share: (usize, usize),
) -> anyhow::Result<RolloutShare> {
    let cfg = rs.cfg;
    anyhow::ensure!(share.1 > 0 && share.0 < share.1, "rollout share {}/{}: expected I/N with I < N", share.0, share.1);
    // With augmentation, each episode's robots are shared among its scenes; without, one robot in the
    // recorded scene.
    let all = if augment {
        scene_jobs(episodes.len(), cfg.robots_per_episode, cfg.scenes_per_episode)
    } else {
        scene_jobs(episodes.len(), 1, 1)
    };
    let mine: Vec<(usize, SceneJob)> =
        all.iter().copied().enumerate().filter(|(j, _)| j % share.1 == share.0).collect();
    let sets: Vec<anyhow::Result<RolloutOut>> = mine
        .par_iter()
        .map(|(_, job)| {
            let (scene, e, name) = episodes[job.episode];
            let seed = scene_seed(seed, job.episode, job.scene);
            let mut r = Rng::seed(seed);
            let scaling = if augment {
                TerrainScaling::draw(cfg.terrain_tiles, cfg.terrain_scale, cfg.terrain_uniform_share, &mut r)
            } else {
                TerrainScaling::Uniform(1.0)
            };
            let mut ep = NavEpisode::new(scene, e, &scaling, name.clone());
            if augment {
                ep.add_distractors(cfg, &mut r);
            }
            let opt = RolloutOptions {
                robots: job.robots,
                cue_probability: cue,
                augment,
                vary_robots: false,
                collect: true,
                extra_steps: 0,
                seed,
                modalities: crate::nav::obs::Modalities::Both,
            };
            let driver = if beta > 0.0 { Driver::Mixed { policy, beta } } else { Driver::Policy(policy) };
            rollout(rs, &ep, driver, &opt)
        })
        .collect();
    let mut out = RolloutShare { jobs_total: all.len(), jobs: Vec::new(), data: Dataset::new(rs.layout.input_dim()) };
    for ((job, _), s) in mine.iter().zip(sets) {
        let s = s?;
        let (steps, held_steps, skipped_cues) = (s.steps, s.held_steps, s.skipped_cues);
        out.jobs.push(JobRows { job: *job, rows: s.data.len(), steps, held_steps, skipped_cues });
        out.data.extend(s.data);
    }
    Ok(out)
}

/// Shares of one round's rollouts put together as one whole rollout gives them: every job once, its rows
/// in job order.
pub fn combine(shares: Vec<RolloutShare>, cue: f32) -> anyhow::Result<OnPolicy> {
    let total = shares.first().map_or(0, |s| s.jobs_total);
    anyhow::ensure!(shares.iter().all(|s| s.jobs_total == total), "rollout shares of different rounds");
    anyhow::ensure!(total <= 10_000_000, "a round of {total} rollout jobs (a damaged share?)");
    let dim = shares.first().map_or(0, |s| s.data.dim);
    // Each job's rows: (share, first row, rows).
    let mut at: Vec<Option<(usize, usize, JobRows)>> = vec![None; total];
    for (k, s) in shares.iter().enumerate() {
        anyhow::ensure!(s.data.dim == dim, "rollout shares of different inputs");
        let mut row = 0;
        for j in &s.jobs {
            let slot = at.get_mut(j.job).ok_or_else(|| anyhow::anyhow!("rollout job {} of {total}", j.job))?;
            anyhow::ensure!(slot.is_none(), "rollout job {} given twice", j.job);
            *slot = Some((k, row, *j));
            row += j.rows;
        }
        anyhow::ensure!(
            row == s.data.len(),
            "a rollout share's rows do not add up ({row} listed, {} held)",
            s.data.len()
        );
    }
    let mut data = Dataset::new(dim);
    let (mut steps, mut held, mut skipped_cues) = (0u64, 0u64, 0u64);
    for (job, a) in at.iter().enumerate() {
        let (k, first, j) = a.ok_or_else(|| anyhow::anyhow!("rollout job {job} of {total} is missing"))?;
        let s = &shares[k].data;
        data.rows.extend_from_slice(&s.rows[first * dim..(first + j.rows) * dim]);
        data.labels.extend_from_slice(&s.labels[first..first + j.rows]);
        steps += j.steps;
        held += j.held_steps;
        skipped_cues += j.skipped_cues;
    }
    let held_share = if cue > 0.0 && steps > 0 { held as f32 / steps as f32 } else { f32::NAN };
    Ok(OnPolicy { data, held_share, skipped_cues })
}

impl RolloutShare {
    /// Writes the share: its rows (`path`, safetensors) and its jobs (`path`.json).
    pub fn save(&self, path: &std::path::Path) -> anyhow::Result<()> {
        self.data.save(path)?;
        let meta = serde_json::json!({ "jobs_total": self.jobs_total, "jobs": self.jobs });
        let j = crate::nn::sidecar(path, ".json");
        std::fs::write(&j, serde_json::to_string(&meta)?).map_err(|e| anyhow::anyhow!("writing {}: {e}", j.display()))
    }

    pub fn load(path: &std::path::Path, dim: usize) -> anyhow::Result<Self> {
        let data = Dataset::load(path, dim)?;
        let j = crate::nn::sidecar(path, ".json");
        let text = std::fs::read_to_string(&j).map_err(|e| anyhow::anyhow!("reading {}: {e}", j.display()))?;
        let v: serde_json::Value = serde_json::from_str(&text).map_err(|e| anyhow::anyhow!("{}: {e}", j.display()))?;
        let jobs_total =
            v["jobs_total"].as_u64().ok_or_else(|| anyhow::anyhow!("{}: no jobs_total", j.display()))? as usize;
        let jobs =
            serde_json::from_value(v["jobs"].clone()).map_err(|e| anyhow::anyhow!("{}: jobs: {e}", j.display()))?;
        Ok(Self { jobs_total, jobs, data })
    }
}

/// Whether episode `k` of `n` is held out to validate on (every fifth, when there are five).
pub fn is_validation(n: usize, k: usize) -> bool {
    n >= 5 && k % 5 == 4
}

/// The episodes DAgger rolls out: those [`split_demonstrations`] keeps for training.
pub fn rollout_episodes<'e, 'a>(episodes: &'e [EpisodeRef<'a>]) -> Vec<&'e EpisodeRef<'a>> {
    episodes.iter().enumerate().filter(|(k, _)| !is_validation(episodes.len(), *k)).map(|(_, e)| e).collect()
}

/// An episode to train or evaluate on: its scene, itself and its name.
pub type EpisodeRef<'a> = (&'a Scene, &'a Episode, String);

/// The demonstrations split for training: every fifth episode (when there are five) is held out to
/// validate on.
pub struct Split<'e, 'a> {
    /// The training episodes' demonstrations, augmented.
    pub demos: Dataset,
    /// The held-out episodes' demonstrations, not augmented.
    pub val: Dataset,
    pub train_eps: Vec<&'e EpisodeRef<'a>>,
    pub val_eps: Vec<&'e EpisodeRef<'a>>,
}

pub fn split_demonstrations<'e, 'a>(rs: &RolloutSetup, episodes: &'e [EpisodeRef<'a>]) -> Split<'e, 'a> {
    let is_val = |k: usize| is_validation(episodes.len(), k);
    let mut out = Split {
        demos: Dataset::new(rs.layout.input_dim()),
        val: Dataset::new(rs.layout.input_dim()),
        train_eps: Vec::new(),
        val_eps: Vec::new(),
    };
    for (k, ep) in episodes.iter().enumerate() {
        let (scene, e, _) = ep;
        let mut r = Rng::fork(rs.cfg.seed, 1000 + k as u64);
        if is_val(k) {
            demo_rows(rs, scene, e, false, &mut r, &mut out.val);
            out.val_eps.push(ep);
        } else {
            demo_rows(rs, scene, e, true, &mut r, &mut out.demos);
            out.train_eps.push(ep);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shares_combine_in_job_order_and_bad_sets_are_refused() {
        let share = |jobs: &[(usize, usize)]| {
            let mut data = Dataset::new(1);
            let mut rows = Vec::new();
            for &(job, n) in jobs {
                for r in 0..n {
                    data.push(&[(job * 10 + r) as f32], [job as f32, r as f32]);
                }
                rows.push(JobRows { job, rows: n, steps: 10, held_steps: 5, skipped_cues: 1 });
            }
            RolloutShare { jobs_total: 4, jobs: rows, data }
        };
        let whole = combine(vec![share(&[(0, 2), (1, 1), (2, 0), (3, 3)])], 0.5).unwrap();
        let parts = combine(vec![share(&[(1, 1), (3, 3)]), share(&[(0, 2), (2, 0)])], 0.5).unwrap();
        assert_eq!(
            (parts.data.rows.clone(), parts.data.labels.clone()),
            (whole.data.rows.clone(), whole.data.labels.clone())
        );
        assert_eq!(whole.data.rows, vec![0.0, 1.0, 10.0, 30.0, 31.0, 32.0]);
        assert_eq!((parts.held_share, parts.skipped_cues), (0.5, 4));
        assert!(
            combine(vec![share(&[(0, 2), (1, 1)])], 0.5).unwrap_err().to_string().contains("job 2 of 4 is missing")
        );
        assert!(
            combine(vec![share(&[(0, 2)]), share(&[(0, 2)])], 0.5).unwrap_err().to_string().contains("given twice")
        );
    }

    #[test]
    fn an_episode_s_robots_are_shared_out_among_its_scenes() {
        let robots = |jobs: &[SceneJob]| jobs.iter().map(|j| j.robots).collect::<Vec<_>>();
        // One scene: every robot in it, as before scenes were shared out.
        let one = scene_jobs(2, 4, 1);
        assert_eq!(one, [SceneJob { episode: 0, scene: 0, robots: 4 }, SceneJob { episode: 1, scene: 0, robots: 4 }]);
        // As many scenes as robots: one robot each.
        let four = scene_jobs(3, 4, 4);
        assert_eq!(four.len(), 12);
        assert!(four.iter().all(|j| j.robots == 1));
        assert_eq!(four.iter().filter(|j| j.episode == 2).map(|j| j.scene).collect::<Vec<_>>(), [0, 1, 2, 3]);
        // Uneven: the first scenes take the spare robots; the robots per episode stay the same.
        assert_eq!(robots(&scene_jobs(1, 5, 3)), [2, 2, 1]);
        // More scenes than robots: one robot per scene, no empty scene.
        assert_eq!(robots(&scene_jobs(1, 2, 8)), [1, 1]);
        // Scene 0 draws what the one scene did; the others draw their own.
        assert_eq!(scene_seed(7, 3, 0), 7 ^ 3u64.wrapping_mul(0x9e37_79b9));
        let seeds: std::collections::HashSet<u64> = (0..4).map(|s| scene_seed(7, 3, s)).collect();
        assert_eq!(seeds.len(), 4);
    }
}
