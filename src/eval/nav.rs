//! The navigation evaluation protocol (paper V-C): every episode, reset to its recorded start, at each
//! terrain scale factor with N robots, driven by the policy with cueing off (the interaction replays on
//! the simulation clock, then its last cue holds for a second); success by the scenario's criterion
//! against the recorded trajectory, and the navigation error: the distance to the recorded trajectory per
//! frame, averaged over the episode (m; its mean square beside it, m^2).

use super::success::success;
use crate::nav::policy::NavPolicy;
use crate::nav::rollout::{Driver, NavEpisode, RolloutOptions, RolloutSetup, rollout};
use crate::nav::train::EpisodeRef;
use rayon::prelude::*;
use serde::Serialize;
use std::collections::BTreeMap;

/// Steps the last cue holds after the timeline ends (1 s of grace: a robot that overshoots, or is
/// still far, at the episode's end fails).
pub const EXTRA_STEPS: usize = 10;

/// Per scenario.
#[derive(Debug, Clone, Default, Serialize)]
pub struct ScenarioResult {
    pub runs: usize,
    pub success_rate: f32,
    pub navigation_error_m: f32,
    pub navigation_mse_m2: f32,
}

/// A whole evaluation.
#[derive(Debug, Clone, Serialize)]
pub struct NavReport {
    pub policy: String,
    pub method: String,
    pub split: String,
    pub episodes: usize,
    pub robots: usize,
    pub scales: Vec<f32>,
    pub scenarios: BTreeMap<String, ScenarioResult>,
    /// Mean over scenarios.
    pub success_rate: f32,
    pub navigation_error_m: f32,
    pub navigation_mse_m2: f32,
    pub wall_s: f64,
}

/// Evaluates `policy` (or the local expert, with `None`) on `episodes`.
pub fn evaluate(
    rs: &RolloutSetup,
    policy: Option<&NavPolicy>,
    episodes: &[EpisodeRef],
    scales: &[f32],
    robots: usize,
    seed: u64,
) -> anyhow::Result<BTreeMap<String, ScenarioResult>> {
    let jobs: Vec<(usize, f32)> = (0..episodes.len()).flat_map(|k| scales.iter().map(move |s| (k, *s))).collect();
    let results: Vec<anyhow::Result<(String, Vec<(bool, f32, f32)>)>> = jobs
        .par_iter()
        .map(|&(k, scale)| {
            let (scene, e, name) = &episodes[k];
            let ep = NavEpisode::new(scene, e, scale, name.clone());
            let opt = RolloutOptions {
                robots,
                cue_probability: 0.0,
                augment: false,
                collect: false,
                extra_steps: EXTRA_STEPS,
                seed: seed ^ (k as u64) << 8 ^ scale.to_bits() as u64,
            };
            let driver = match policy {
                Some(p) => Driver::Policy(p),
                None => Driver::Expert,
            };
            let out = rollout(rs, &ep, driver, &opt)?;
            let per_robot = out
                .trajectories
                .iter()
                .zip(&out.touched_tire)
                .map(|(traj, touched)| {
                    // Stop: where the robot was meant to halt is the last target goal (the rod lowered
                    // where the robot was when the person said stop).
                    let stop_ref = ep.timeline.cues.last().map(|c| vec![c.goal]).unwrap_or_default();
                    let reference = if ep.scenario == "stop" { &stop_ref } else { &ep.reference };
                    let mut ok = success(&ep.scenario, &ep.obstacles, reference, traj).success;
                    if ep.scenario == "zigzag" && *touched {
                        ok = false;
                    }
                    let n = traj.len().min(ep.reference.len() + EXTRA_STEPS).max(1);
                    let (mut d, mut d2) = (0.0f64, 0.0f64);
                    for (f, p) in traj.iter().take(n).enumerate() {
                        let r = ep.reference[f.min(ep.reference.len().saturating_sub(1))];
                        let e = f64::from((p.truncate() - r.truncate()).length());
                        d += e;
                        d2 += e * e;
                    }
                    (ok, (d / n as f64) as f32, (d2 / n as f64) as f32)
                })
                .collect();
            Ok((ep.scenario.clone(), per_robot))
        })
        .collect();
    let mut by: BTreeMap<String, (usize, usize, f64, f64)> = BTreeMap::new();
    for r in results {
        let (scenario, runs) = r?;
        let entry = by.entry(scenario).or_default();
        for (ok, d, d2) in runs {
            entry.0 += 1;
            entry.1 += usize::from(ok);
            entry.2 += f64::from(d);
            entry.3 += f64::from(d2);
        }
    }
    Ok(by
        .into_iter()
        .map(|(k, (n, ok, d, d2))| {
            let n_f = n.max(1) as f64;
            (
                k,
                ScenarioResult {
                    runs: n,
                    success_rate: (ok as f64 / n_f) as f32,
                    navigation_error_m: (d / n_f) as f32,
                    navigation_mse_m2: (d2 / n_f) as f32,
                },
            )
        })
        .collect())
}

/// Averages over scenarios: (success, error, mse).
pub fn averages(s: &BTreeMap<String, ScenarioResult>) -> (f32, f32, f32) {
    let n = s.len().max(1) as f32;
    (
        s.values().map(|r| r.success_rate).sum::<f32>() / n,
        s.values().map(|r| r.navigation_error_m).sum::<f32>() / n,
        s.values().map(|r| r.navigation_mse_m2).sum::<f32>() / n,
    )
}
