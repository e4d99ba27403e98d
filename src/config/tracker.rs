//! The learned velocity tracker's training config: environment, rewards, PPO.

use super::ConfigFile;
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrackerTrainConfig {
    /// Seed of every draw. Default 1.
    pub seed: u64,
    /// Robots simulated in parallel. Default 64.
    pub envs: usize,
    /// Worker threads (0 = all cores). Default 0.
    pub threads: usize,
    /// Control steps per robot per PPO iteration (50 Hz). Default 24.
    pub steps_per_iteration: usize,
    /// PPO iterations. Default 1500.
    pub iterations: usize,
    /// Save a checkpoint every this many iterations. Default 50.
    pub checkpoint_every: usize,
    /// Episode length, s. Default 20.
    pub episode_s: f32,
    /// A new command every this many seconds. Default 10.
    pub command_resample_s: f32,
    /// Share of commands that are "stand". Default 0.1.
    pub stand_probability: f32,
    /// What the policy's actions are added to: `trot` (the model-based trot controller's targets) or
    /// `none` (the standing pose, legged_gym's). Default trot.
    pub gait_prior: GaitPrior,
    /// With the trot prior: a swinging foot clears the highest terrain the heightmap shows along its path
    /// by this much, m (0: the prior swings 0.1 m high whatever lies ahead). Default 0 (so a record
    /// written before the option loads as it was trained).
    pub prior_terrain_margin_m: f32,
    /// With the trot prior: each foot's stance height follows the terrain under it (a foot on a box stands
    /// that much higher relative to the hips, less the mean of the four feet), so the trunk stays level and
    /// rises over a step. Default false (so a record written before the option loads as it was trained).
    pub prior_follow_terrain: bool,
    /// With the trot prior: where the heightmap shows obstacles on both sides of the path and none on it (a
    /// gap between tires), each foot lands this much nearer the robot's centre line, m, so the legs fit
    /// through; elsewhere the stance is as wide as ever. Default 0 (off; a record from before the option
    /// loads as it was trained).
    pub prior_gap_narrowing_m: f32,
    /// When the policy runs (evaluation, navigation, the simulator), not in training: the yaw rate it and
    /// its prior are commanded is the command plus the integral of the command's error against the measured
    /// (gyro) yaw rate times this gain, 1/s, so that a policy biased on some turns still turns as asked.
    /// Default 0 (off; a record from before the option loads as it was).
    pub yaw_rate_integral_per_s: f32,
    /// ... the integral clipped to +- this, rad/s. Default 0.6.
    pub yaw_rate_integral_max_radps: f32,
    /// Joint target = prior + action_scale * action, rad. Default 0.25.
    pub action_scale: f32,
    /// Hidden layers of actor and critic. Default [128, 64].
    pub hidden: Vec<usize>,
    /// Initial policy standard deviation. Default 0.3.
    pub init_std: f32,
    pub ppo: PpoConfig,
    pub rewards: RewardScales,
    /// Apply the simulator config's domain randomisation (mass, friction, motor strength, pushes). Default true.
    pub randomize: bool,
    pub curriculum: CurriculumConfig,
    /// Further training stages, run in order by the same command: each starts from the previous stage's
    /// policy (the optimiser afresh) with this config plus the stage's overrides. Default none
    /// (`configs/tracker.toml` lists the shipped tracker's two).
    pub stages: Vec<TrainStage>,
}

/// A training stage after the first: its iterations, and `KEY=VALUE` overrides (as `--tset`) applied to the
/// config for it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainStage {
    /// PPO iterations of this stage.
    pub iterations: usize,
    /// Overrides of the config for this stage, `KEY=VALUE` as `--tset` takes them.
    #[serde(default)]
    pub set: Vec<String>,
}

impl TrackerTrainConfig {
    /// The config of every stage in order: this one (without its stage list), then each stage's overrides on
    /// it with the stage's iterations.
    pub fn stage_configs(&self) -> Result<Vec<TrackerTrainConfig>, super::ConfigError> {
        let first = TrackerTrainConfig { stages: Vec::new(), ..self.clone() };
        let mut out = vec![first.clone()];
        for (k, stage) in self.stages.iter().enumerate() {
            let mut sets = stage.set.clone();
            sets.push(format!("iterations={}", stage.iterations));
            out.push(super::overlay(&first, &format!("stage {} of `stages`", k + 2), &sets)?);
        }
        Ok(out)
    }
}

/// The obstacle curriculum: a share of episodes starts in front of a box (of the robot's level) or a gap
/// between two tires, commanded straight ahead; a robot that gets past goes up a level, one that falls
/// or stalls goes down.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CurriculumConfig {
    /// Share of episodes in front of an obstacle (0: flat ground only). Default 0.
    pub obstacle_probability: f32,
    /// Of those, the share at a tire gap rather than a box. Default 0.3.
    pub tire_probability: f32,
    /// Box height per level, m. Default 0.05 to 0.26 in 8 levels.
    pub box_heights_m: Vec<f32>,
    /// Length of an obstacle episode, s. Default 6.
    pub episode_s: f32,
    /// Forward speed commanded at an obstacle, m/s: uniform in this range. Default [0.5, 1.0].
    pub speed_mps: [f32; 2],
    /// Gap between the tires' outer edges, m (the evaluation's: 0.4). Default 0.4.
    pub tire_gap_m: f32,
}

impl Default for CurriculumConfig {
    fn default() -> Self {
        Self {
            obstacle_probability: 0.0,
            tire_probability: 0.3,
            box_heights_m: vec![0.05, 0.08, 0.11, 0.14, 0.17, 0.20, 0.23, 0.26],
            episode_s: 6.0,
            speed_mps: [0.5, 1.0],
            tire_gap_m: 0.4,
        }
    }
}

/// The gait prior of the learned tracker.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum GaitPrior {
    None,
    Trot,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PpoConfig {
    /// Adam learning rate. Default 3e-4.
    pub learning_rate: f64,
    /// Epochs over each rollout. Default 5.
    pub epochs: usize,
    /// Minibatches per epoch. Default 4.
    pub minibatches: usize,
    /// Discount. Default 0.99.
    pub gamma: f32,
    /// GAE lambda. Default 0.95.
    pub lambda: f32,
    /// Ratio clip. Default 0.2.
    pub clip: f32,
    /// Value loss weight. Default 1.0.
    pub value_coef: f32,
    /// Entropy bonus. Default 0.
    pub entropy_coef: f32,
    /// Gradient norm clip. Default 1.0.
    pub max_grad_norm: f32,
    /// Weight of the symmetry loss (mirror-symmetric actions for mirrored observations, the left-right mirror
    /// of `locomotion::obs::Mirror`; Yu et al. 2018); 0: off. Default 10.
    pub symmetry_coef: f32,
}

/// Reward term weights (legged_gym's, ../shared/reference/robot-facts.md), per second of simulated time.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RewardScales {
    /// Linear velocity tracking. Default 1.
    pub tracking_lin_vel: f32,
    /// Yaw-rate tracking (legged_gym: 0.5). Default 1.
    pub tracking_ang_vel: f32,
    /// Width of the tracking kernels exp(-err^2 / sigma), (m/s)^2. Default 0.25.
    pub tracking_sigma: f32,
    pub lin_vel_z: f32,
    pub ang_vel_xy: f32,
    pub torques: f32,
    pub action_rate: f32,
    pub collision: f32,
    pub dof_pos_limits: f32,
    pub feet_air_time: f32,
    /// Swing time the air-time term rewards beyond (legged_gym: 0.5), s. Default 0.1 (the trot prior's
    /// swings).
    pub feet_air_time_target_s: f32,
    /// Per second a robot at the curriculum's tire gap touches a tire (a foot on it). Default -2.
    pub tire_contact: f32,
    /// Per second of an obstacle episode (commanded straight ahead), x the squared heading error against the
    /// heading it started with, rad^2: holding the line through a start, a climb and a landing. Default 0 (off).
    pub obstacle_heading: f32,
    /// ... x the squared distance of the base from the line it started on, m^2. Default 0 (off).
    pub obstacle_line: f32,
    /// Added once when the robot falls. Default -10.
    pub termination: f32,
}

impl Default for TrackerTrainConfig {
    fn default() -> Self {
        Self {
            seed: 1,
            envs: 64,
            threads: 0,
            steps_per_iteration: 24,
            iterations: 1500,
            checkpoint_every: 50,
            episode_s: 20.0,
            command_resample_s: 10.0,
            stand_probability: 0.1,
            gait_prior: GaitPrior::Trot,
            prior_terrain_margin_m: 0.0,
            prior_follow_terrain: false,
            prior_gap_narrowing_m: 0.0,
            yaw_rate_integral_per_s: 0.0,
            yaw_rate_integral_max_radps: 0.6,
            action_scale: 0.25,
            hidden: vec![128, 64],
            init_std: 0.3,
            ppo: PpoConfig::default(),
            rewards: RewardScales::default(),
            randomize: true,
            curriculum: CurriculumConfig::default(),
            stages: Vec::new(),
        }
    }
}

impl Default for PpoConfig {
    fn default() -> Self {
        Self {
            learning_rate: 3e-4,
            epochs: 5,
            minibatches: 4,
            gamma: 0.99,
            lambda: 0.95,
            clip: 0.2,
            value_coef: 1.0,
            entropy_coef: 0.0,
            max_grad_norm: 1.0,
            symmetry_coef: 10.0,
        }
    }
}

impl Default for RewardScales {
    fn default() -> Self {
        Self {
            tracking_lin_vel: 1.0,
            tracking_ang_vel: 1.0,
            tracking_sigma: 0.25,
            lin_vel_z: -2.0,
            ang_vel_xy: -0.05,
            torques: -2e-4,
            action_rate: -0.01,
            collision: -1.0,
            dof_pos_limits: -10.0,
            feet_air_time: 1.0,
            feet_air_time_target_s: 0.1,
            tire_contact: -2.0,
            obstacle_heading: 0.0,
            obstacle_line: 0.0,
            termination: -10.0,
        }
    }
}

impl ConfigFile for TrackerTrainConfig {
    const NAME: &'static str = "tracker";
    const DEFAULT_PATH: &'static str = "configs/tracker.toml";
    const EMBEDDED: &'static str = include_str!("../../configs/tracker.toml");

    fn validate(&self) -> Result<(), (String, String)> {
        let bad = |k: &str, m: &str| Err((k.to_string(), m.to_string()));
        if self.envs == 0 || self.steps_per_iteration == 0 {
            return bad("envs", "envs and steps_per_iteration must be at least 1");
        }
        if self.ppo.minibatches == 0 || self.ppo.minibatches > self.envs * self.steps_per_iteration {
            return bad("ppo.minibatches", "expected between 1 and envs x steps_per_iteration");
        }
        if self.hidden.is_empty() {
            return bad("hidden", "expected at least one hidden layer");
        }
        let c = &self.curriculum;
        if !(0.0..=1.0).contains(&c.obstacle_probability) || !(0.0..=1.0).contains(&c.tire_probability) {
            return bad("curriculum.obstacle_probability", "probabilities must be in [0, 1]");
        }
        if c.box_heights_m.is_empty() || c.box_heights_m.iter().any(|h| !(*h > 0.0 && *h < 1.0)) {
            return bad("curriculum.box_heights_m", "expected at least one height in (0, 1) m");
        }
        if !(c.episode_s > 0.0 && c.speed_mps[0] >= 0.0 && c.speed_mps[1] >= c.speed_mps[0]) {
            return bad("curriculum.episode_s", "expected a positive episode length and a speed range lo <= hi");
        }
        if !(0.0..=0.08).contains(&self.prior_gap_narrowing_m) {
            return bad("prior_gap_narrowing_m", "expected a narrowing in [0, 0.08] m (the feet stand 0.14 m out)");
        }
        if !(0.0..0.5).contains(&self.prior_terrain_margin_m) {
            return bad("prior_terrain_margin_m", "expected a margin in [0, 0.5) m");
        }
        if !(self.yaw_rate_integral_per_s >= 0.0 && self.yaw_rate_integral_per_s < 100.0) {
            return bad("yaw_rate_integral_per_s", "expected a gain in [0, 100) 1/s");
        }
        if !(self.yaw_rate_integral_max_radps >= 0.0 && self.yaw_rate_integral_max_radps < 10.0) {
            return bad("yaw_rate_integral_max_radps", "expected a limit in [0, 10) rad/s");
        }
        if !(self.ppo.learning_rate > 0.0) {
            return bad("ppo.learning_rate", "expected a positive number");
        }
        for (k, stage) in self.stages.iter().enumerate() {
            let key = format!("stages[{k}]");
            if stage.iterations == 0 {
                return bad(&format!("{key}.iterations"), "expected at least 1");
            }
            if let Some(s) = stage.set.iter().find(|s| s.trim_start().starts_with("stages")) {
                return bad(&format!("{key}.set"), &format!("`{s}`: a stage cannot set the stage list"));
            }
        }
        if !self.stages.is_empty() {
            self.stage_configs().map_err(|e| ("stages".to_string(), e.to_string()))?;
        }
        Ok(())
    }
}
