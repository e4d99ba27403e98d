//! The navigation evaluation protocol (paper V-C): every episode, reset to its recorded start, at each
//! terrain scale factor with N robots, driven by the policy with cueing off (the interaction replays on
//! the simulation clock, then its last cue holds for a second); success by the scenario's criterion
//! against the recorded trajectory, and the navigation error: the distance to the recorded trajectory per
//! frame, averaged over the episode (m; its mean square beside it, m^2).

use super::run_plot::{self, RunPicture, file_stem};
use crate::nav::episode::NavEpisode;
use crate::nav::obs::Modalities;
use crate::nav::policy::NavPolicy;
use crate::nav::rollout::{Driver, RolloutOptions, RolloutSetup, rollout};
use crate::nav::rounds::EpisodeRef;
use crate::scenario::{FailureKind, Scenario, success};
use crate::scene::scaling::TerrainScaling;
use anyhow::Context;
use rayon::prelude::*;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::Path;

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
    /// Success per terrain scale factor (the key: the factor as written in the config).
    pub success_by_scale: BTreeMap<String, f32>,
    /// Failed runs per failure kind (a run may fail in several ways; written by key).
    pub failure_kinds: BTreeMap<FailureKind, usize>,
    /// Every failed run and why (the criterion's verdict).
    pub failures: Vec<Failure>,
}

/// A failed run.
#[derive(Debug, Clone, Serialize)]
pub struct Failure {
    pub episode: String,
    pub scale: f32,
    pub robot: usize,
    pub detail: String,
    /// How it failed.
    pub kinds: Vec<FailureKind>,
}

/// One robot's run: its verdict and navigation error (what a shard returns, `--shard`).
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
pub struct Run {
    pub ok: bool,
    pub detail: String,
    pub kinds: Vec<FailureKind>,
    pub error_m: f32,
    pub error2_m2: f32,
}

/// One job of an evaluation: an episode at a terrain scale, all its robots in one world. Jobs are numbered
/// in the order [`jobs`] lists them; each is seeded by its episode and scale, not by its place in a shard.
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
pub struct JobResult {
    /// Its index in [`jobs`].
    pub job: usize,
    pub scenario: String,
    /// The episode's index in the split, and its name.
    pub episode: usize,
    pub episode_name: String,
    pub scale: f32,
    pub runs: Vec<Run>,
}

/// A share of the jobs: the I-th of N (from 0), every N-th job from the I-th.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, serde::Deserialize)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

impl Shard {
    pub const WHOLE: Shard = Shard { index: 0, count: 1 };

    pub fn takes(&self, job: usize) -> bool {
        job % self.count == self.index
    }
}

impl std::str::FromStr for Shard {
    type Err = String;
    /// `I/N`, 0 <= I < N.
    fn from_str(s: &str) -> Result<Self, String> {
        let bad = || format!("`{s}`: expected I/N with 0 <= I < N (e.g. 0/4)");
        let (i, n) = s.split_once('/').ok_or_else(bad)?;
        let (index, count) =
            (i.trim().parse::<usize>().map_err(|_| bad())?, n.trim().parse::<usize>().map_err(|_| bad())?);
        if count == 0 || index >= count || count > 100_000 {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

/// Every job of an evaluation of `episodes` (those of the scenarios in `only`, all if empty) at `scales`,
/// in order: (episode index, scale).
pub fn jobs(episodes: &[EpisodeRef], only: &[Scenario], scales: &[f32]) -> Vec<(usize, f32)> {
    (0..episodes.len())
        .filter(|&k| selected(only, episodes[k].1.scenario))
        .flat_map(|k| scales.iter().map(move |s| (k, *s)))
        .collect()
}

/// A whole evaluation: how it was made (flattened into the same JSON object) and its results.
#[derive(Debug, Clone, Serialize)]
pub struct NavReport {
    #[serde(flatten)]
    pub meta: ReportMeta,
    pub scenarios: BTreeMap<String, ScenarioResult>,
    /// The paper's average: the mean over the scenarios evaluated but stop (`average_scenarios`).
    pub success_rate: f32,
    pub navigation_error_m: f32,
    pub navigation_mse_m2: f32,
    /// The scenarios in that average.
    pub average_scenarios: Vec<String>,
    /// The mean over every scenario evaluated, stop included.
    pub with_stop: Averages,
    pub wall_s: f64,
}

/// The sessions' verbal commands as the policy heard them (`eval::wordings`).
#[derive(Debug, Clone, Default, PartialEq, Serialize, serde::Deserialize)]
pub struct VerbalInput {
    /// The file the commands were reworded from (`None`: as recorded).
    pub wordings: Option<String>,
    /// Commands reworded (every split).
    pub reworded: usize,
    /// What grounding made of them (`None`: the policy heard the text itself).
    pub grounding: Option<super::wordings::GroundingTally>,
}

/// Reports as `lure eval nav --json` prints them (and `lure report merge` writes them).
pub fn reports_json(reports: &[NavReport]) -> anyhow::Result<String> {
    Ok(serde_json::to_string_pretty(&serde_json::json!({ "reports": reports }))?)
}

/// What a report says about how it was made: the policy, the episodes, the robots and scales, and what the
/// policy was given.
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
pub struct ReportMeta {
    pub policy: String,
    pub method: String,
    pub split: String,
    pub episodes: usize,
    pub robots: usize,
    pub scales: Vec<f32>,
    /// How the verbal commands reached the policy: the wordings they were rewritten with, and grounding.
    pub verbal: VerbalInput,
    /// The modalities the policy was given (`both`, or one alone: the ablation).
    pub modalities: Modalities,
}

impl NavReport {
    /// The report of `scenarios`' results, the averages computed.
    pub fn new(meta: ReportMeta, scenarios: BTreeMap<String, ScenarioResult>, wall_s: f64) -> Self {
        let (paper, with_stop) = averages(&scenarios);
        NavReport {
            meta,
            scenarios,
            success_rate: paper.success_rate,
            navigation_error_m: paper.navigation_error_m,
            navigation_mse_m2: paper.navigation_mse_m2,
            average_scenarios: paper.scenarios,
            with_stop,
            wall_s,
        }
    }
}

/// Whether an episode of `scenario` is evaluated when only the scenarios in `only` are asked for (all, if empty).
pub fn selected(only: &[Scenario], scenario: Scenario) -> bool {
    only.is_empty() || only.contains(&scenario)
}

/// Evaluates `policy` (or the local expert, with `None`) on `episodes` (only those of the scenarios in `only`,
/// unless it is empty; each episode's runs are the same either way); with `plots`, each run is also drawn
/// there (`<scenario>/<episode>-x<scale>-r<robot>.svg`).
#[allow(clippy::too_many_arguments)]
pub fn evaluate(
    rs: &RolloutSetup,
    policy: Option<&NavPolicy>,
    episodes: &[EpisodeRef],
    only: &[Scenario],
    scales: &[f32],
    robots: usize,
    seed: u64,
    modalities: Modalities,
    plots: Option<&Path>,
) -> anyhow::Result<BTreeMap<String, ScenarioResult>> {
    let spec = JobSpec { policy, robots, seed, modalities, plots };
    let results = run_jobs(rs, &spec, episodes, &jobs(episodes, only, scales), Shard::WHOLE)?;
    Ok(aggregate(&results))
}

/// How each job is run.
pub struct JobSpec<'a> {
    pub policy: Option<&'a NavPolicy>,
    pub robots: usize,
    pub seed: u64,
    pub modalities: Modalities,
    pub plots: Option<&'a Path>,
}

/// Runs the jobs of `all` that `shard` takes, in parallel; their results in job order.
pub fn run_jobs(
    rs: &RolloutSetup,
    spec: &JobSpec,
    episodes: &[EpisodeRef],
    all: &[(usize, f32)],
    shard: Shard,
) -> anyhow::Result<Vec<JobResult>> {
    let mine: Vec<(usize, (usize, f32))> = all.iter().copied().enumerate().filter(|(j, _)| shard.takes(*j)).collect();
    let (robots, seed, modalities, plots) = (spec.robots, spec.seed, spec.modalities, spec.plots);
    mine.par_iter()
        .map(|&(job, (k, scale))| -> anyhow::Result<JobResult> {
            let (scene, e, name) = &episodes[k];
            let ep = NavEpisode::new(scene, e, &TerrainScaling::Uniform(scale), name.clone());
            let opt = RolloutOptions {
                robots,
                cue_probability: 0.0,
                augment: false,
                vary_robots: true,
                collect: false,
                extra_steps: EXTRA_STEPS,
                seed: seed ^ (k as u64) << 8 ^ scale.to_bits() as u64,
                modalities,
            };
            let driver = match spec.policy {
                Some(p) => Driver::Policy(p),
                None => Driver::Expert,
            };
            let out = rollout(rs, &ep, driver, &opt)?;
            let reference = ep.success_reference();
            let plot_dir = plots.map(|d| d.join(ep.scenario.name()));
            if let Some(dir) = &plot_dir {
                std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
            }
            let mut runs = Vec::with_capacity(robots);
            for (robot, (traj, touched)) in out.trajectories.iter().zip(&out.touched_obstacle).enumerate() {
                let verdict = success(ep.scenario, &ep.obstacles, &reference, traj, *touched);
                let n = traj.len().min(ep.reference.len() + EXTRA_STEPS).max(1);
                let (mut d, mut d2) = (0.0f64, 0.0f64);
                for (f, p) in traj.iter().take(n).enumerate() {
                    let r = ep.reference[f.min(ep.reference.len().saturating_sub(1))];
                    let e = f64::from((p.truncate() - r.truncate()).length());
                    d += e;
                    d2 += e * e;
                }
                if let Some(dir) = &plot_dir {
                    let title = format!("{} ({}), terrain x{scale}, robot {robot}", name, ep.scenario);
                    let picture = RunPicture {
                        title: &title,
                        verdict: &verdict.detail,
                        success: verdict.success,
                        obstacles: &ep.obstacles,
                        reference: &reference,
                        path: traj,
                    };
                    let path = dir.join(format!("{}-x{scale}-r{robot}.svg", file_stem(name)));
                    std::fs::write(&path, run_plot::svg(&picture))
                        .with_context(|| format!("writing {}", path.display()))?;
                }
                runs.push(Run {
                    ok: verdict.success,
                    detail: verdict.detail,
                    kinds: verdict.kinds,
                    error_m: (d / n as f64) as f32,
                    error2_m2: (d2 / n as f64) as f32,
                });
            }
            let (scenario, episode_name) = (ep.scenario.name().to_string(), name.clone());
            Ok(JobResult { job, scenario, episode: k, episode_name, scale, runs })
        })
        .collect()
}

/// The per-scenario results of jobs, taken in job order (a merge of shards sums in the same order as one
/// whole run, so its figures are the same to the bit).
pub fn aggregate(results: &[JobResult]) -> BTreeMap<String, ScenarioResult> {
    #[derive(Default)]
    struct Sums {
        n: usize,
        ok: usize,
        d: f64,
        d2: f64,
        by_scale: BTreeMap<String, (usize, usize)>,
        kinds: BTreeMap<FailureKind, usize>,
        failures: Vec<Failure>,
    }
    let mut ordered: Vec<&JobResult> = results.iter().collect();
    ordered.sort_by_key(|r| r.job);
    let mut by: BTreeMap<String, Sums> = BTreeMap::new();
    for r in ordered {
        let (scale, e) = (r.scale, by.entry(r.scenario.clone()).or_default());
        for (robot, run) in r.runs.iter().enumerate() {
            e.n += 1;
            e.ok += usize::from(run.ok);
            e.d += f64::from(run.error_m);
            e.d2 += f64::from(run.error2_m2);
            let s = e.by_scale.entry(scale.to_string()).or_default();
            s.0 += 1;
            s.1 += usize::from(run.ok);
            if !run.ok {
                for kind in &run.kinds {
                    *e.kinds.entry(*kind).or_default() += 1;
                }
                let (detail, kinds) = (run.detail.clone(), run.kinds.clone());
                e.failures.push(Failure { episode: r.episode_name.clone(), scale, robot, detail, kinds });
            }
        }
    }
    by.into_iter()
        .map(|(k, s)| {
            let n_f = s.n.max(1) as f64;
            (
                k,
                ScenarioResult {
                    runs: s.n,
                    success_rate: (s.ok as f64 / n_f) as f32,
                    navigation_error_m: (s.d / n_f) as f32,
                    navigation_mse_m2: (s.d2 / n_f) as f32,
                    success_by_scale: s
                        .by_scale
                        .into_iter()
                        .map(|(k, (n, ok))| (k, ok as f32 / n.max(1) as f32))
                        .collect(),
                    failure_kinds: s.kinds,
                    failures: s.failures,
                },
            )
        })
        .collect()
}

/// The scenarios the paper averages over (V-C, Fig. 6: "six interactive navigation scenarios"): all but stop,
/// which closes the others' episodes and has no criterion of its own there.
pub fn in_paper_average(scenario: &str) -> bool {
    scenario != Scenario::Stop.name()
}

/// A mean over scenarios (each scenario weighs the same, whatever its number of runs).
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct Averages {
    /// The scenarios averaged, in name order.
    pub scenarios: Vec<String>,
    pub success_rate: f32,
    pub navigation_error_m: f32,
    pub navigation_mse_m2: f32,
}

/// The mean over the scenarios in `s` that `keep` picks.
pub fn average_of(s: &BTreeMap<String, ScenarioResult>, keep: impl Fn(&str) -> bool) -> Averages {
    let picked: Vec<(&String, &ScenarioResult)> = s.iter().filter(|(k, _)| keep(k)).collect();
    let n = picked.len().max(1) as f32;
    Averages {
        scenarios: picked.iter().map(|(k, _)| (*k).clone()).collect(),
        success_rate: picked.iter().map(|(_, r)| r.success_rate).sum::<f32>() / n,
        navigation_error_m: picked.iter().map(|(_, r)| r.navigation_error_m).sum::<f32>() / n,
        navigation_mse_m2: picked.iter().map(|(_, r)| r.navigation_mse_m2).sum::<f32>() / n,
    }
}

/// The paper's average (every scenario evaluated but stop; stop alone, when it is the only one) and the mean
/// over every scenario evaluated, stop included.
pub fn averages(s: &BTreeMap<String, ScenarioResult>) -> (Averages, Averages) {
    let all = average_of(s, |_| true);
    let paper = if s.keys().any(|k| in_paper_average(k)) { average_of(s, in_paper_average) } else { all.clone() };
    (paper, all)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn result(success_rate: f32, navigation_error_m: f32) -> ScenarioResult {
        ScenarioResult { runs: 10, success_rate, navigation_error_m, ..Default::default() }
    }

    #[test]
    fn the_paper_average_leaves_out_stop_and_the_other_keeps_it() {
        let s: BTreeMap<String, ScenarioResult> = [
            ("go-there".to_string(), result(1.0, 0.1)),
            ("jump-over".to_string(), result(0.8, 0.3)),
            ("stop".to_string(), result(0.5, 0.5)),
        ]
        .into();
        let (paper, all) = averages(&s);
        assert_eq!(paper.scenarios, ["go-there", "jump-over"]);
        assert!((paper.success_rate - 0.9).abs() < 1e-6 && (paper.navigation_error_m - 0.2).abs() < 1e-6);
        assert_eq!(all.scenarios, ["go-there", "jump-over", "stop"]);
        assert!((all.success_rate - 2.3 / 3.0).abs() < 1e-6 && (all.navigation_error_m - 0.3).abs() < 1e-6);
        // Stop evaluated alone (`--scenario stop`) is its own average.
        let only_stop: BTreeMap<String, ScenarioResult> = [("stop".to_string(), result(0.5, 0.5))].into();
        let (paper, all) = averages(&only_stop);
        assert_eq!(paper, all);
        assert_eq!(paper.scenarios, ["stop"]);
    }
}
