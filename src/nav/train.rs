//! Training the navigation policy (paper IV-C to IV-E, V-B): `bc` fits the demonstrations alone;
//! `dagger` rolls the current policy out in the reconstructed scenes, labels every visited state with the
//! local expert's goal, aggregates and refits; `lure` is DAgger with progressive goal cueing.

use super::cueing::{Timeline, expert_goal};
use super::data::{Dataset, fit, loss};
use super::policy::{NavPolicy, input_row};
use super::rollout::{Driver, NavEpisode, RolloutOptions, RolloutSetup, rollout};
use crate::geom::{Pose, Quat, Vec3};
use crate::nn::Adam;
use crate::rng::Rng;
use crate::scene::{Episode, Scene};
use rayon::prelude::*;
use serde::Serialize;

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
}

impl Method {
    pub fn name(self) -> &'static str {
        match self {
            Method::Lure => "lure",
            Method::Dagger => "dagger",
            Method::Bc => "bc",
        }
    }
}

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
    let zeros = vec![0.0; rs.layout.text_dim];
    let mut wording = std::collections::HashMap::<String, String>::new();
    let mut row = Vec::new();
    for cue in &tl.cues {
        let i = e.states.partition_point(|(t, _)| *t <= cue.t_ns).saturating_sub(1);
        let Some((_, st)) = e.states.get(i) else { continue };
        let pose = pose_of(st);
        let map = crate::scene::heightmap::heightmap(&scene.obstacles, grid, &pose)
            .obstacle_map(rs.setup.sim_cfg.obstacle_threshold_m);
        let text = cue.command.as_deref().map(|c| {
            if augment {
                wording.entry(c.to_string()).or_insert_with(|| rs.paraphrases.draw(c, rng).to_string()).clone()
            } else {
                c.to_string()
            }
        });
        let emb = text.as_ref().and_then(|t| rs.embeddings.get(t)).map_or(zeros.as_slice(), |v| v.as_slice());
        let sigma = if augment { rs.cfg.gesture_noise_m } else { 0.0 };
        let mut noise = || sigma * rng.normal();
        let v = Vec3::from_array(st.linear_velocity_mps);
        input_row(
            rs.layout,
            cue.human.as_ref(),
            Some(&mut noise),
            emb,
            &map,
            &pose,
            v,
            st.angular_velocity_radps[2],
            &mut row,
        );
        out.push(&row, expert_goal(&pose, cue.goal, rs.cfg.max_goal_m));
    }
}

/// One round's figures.
#[derive(Debug, Clone, Serialize)]
pub struct Round {
    pub round: usize,
    pub rows: usize,
    pub train_loss: f32,
    pub val_loss: f32,
    pub wall_s: f64,
}

/// Trains a policy by `method` on `episodes` (each with its scene); `progress` sees each round.
pub fn train(
    rs: &RolloutSetup,
    episodes: &[(&Scene, &Episode, String)],
    method: Method,
    mut progress: impl FnMut(&Round),
) -> anyhow::Result<(NavPolicy, Vec<Round>)> {
    let cfg = rs.cfg;
    let policy = NavPolicy::new(rs.layout.clone(), &cfg.hidden, method.name())?;
    let mut adam = Adam::new(cfg.learning_rate);
    let mut rng = Rng::fork(cfg.seed, 31);
    let t0 = std::time::Instant::now();
    // Demonstrations: the BC data, the first aggregate of DAgger, and (without augmentation) the
    // validation set every method is scored on.
    // Every fifth episode (when there are five) is kept out of training to validate on.
    let is_val = |k: usize| episodes.len() >= 5 && k % 5 == 4;
    let mut demos = Dataset::new(rs.layout.input_dim());
    let mut val = Dataset::new(rs.layout.input_dim());
    for (k, (scene, e, _)) in episodes.iter().enumerate() {
        let mut r = Rng::fork(cfg.seed, 1000 + k as u64);
        if is_val(k) {
            demo_rows(rs, scene, e, false, &mut r, &mut val);
        } else {
            demo_rows(rs, scene, e, true, &mut r, &mut demos);
        }
    }
    let episodes: Vec<_> = episodes.iter().enumerate().filter(|(k, _)| !is_val(*k)).map(|(_, e)| e).collect();
    let mut data = demos.clone();
    let mut rounds = Vec::new();
    let n_rounds = cfg.dagger_iterations.max(1);
    for round in 0..n_rounds {
        if method != Method::Bc && round > 0 {
            // Roll out the current policy, label what it visits, aggregate.
            let cue = if method == Method::Lure { cfg.cue_probability } else { 0.0 };
            let seeds: Vec<u64> = (0..episodes.len()).map(|k| cfg.seed ^ ((round as u64) << 32) ^ k as u64).collect();
            let sets: Vec<anyhow::Result<Dataset>> = episodes
                .par_iter()
                .zip(seeds)
                .map(|(&&(scene, e, ref name), seed)| {
                    let mut r = Rng::seed(seed);
                    let scale = r.in_range(cfg.terrain_scale);
                    let ep = NavEpisode::new(scene, e, scale, name.clone());
                    let opt = RolloutOptions {
                        robots: cfg.robots_per_episode,
                        cue_probability: cue,
                        augment: true,
                        collect: true,
                        extra_steps: 0,
                        seed,
                    };
                    Ok(rollout(rs, &ep, Driver::Policy(&policy), &opt)?.data)
                })
                .collect();
            for s in sets {
                data.extend(s?);
            }
            data.cap(cfg.max_rows, &mut rng);
        }
        let train_loss = fit(&policy, &mut adam, &data, cfg.epochs, cfg.batch, &mut rng)?;
        let r = Round {
            round,
            rows: data.len(),
            train_loss,
            val_loss: loss(&policy, &val)?,
            wall_s: t0.elapsed().as_secs_f64(),
        };
        progress(&r);
        rounds.push(r);
    }
    Ok((policy, rounds))
}
