//! Training and evaluating the navigation module (`configs/nav.toml`; paper IV-C to IV-E, V-B, V-C and
//! its appendix).

use super::ConfigFile;
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NavConfig {
    /// Seed of every draw. Default 1.
    pub seed: u64,
    /// Hidden layers of the policy MLP. Default [256, 128].
    pub hidden: Vec<usize>,
    /// The policy reads the robot's base velocity (x, y, in its gravity-aligned frame) and yaw rate.
    /// Default true.
    pub velocity_input: bool,
    /// The policy also reads the goal it sent one step before (in the current robot frame): a memory of its
    /// progress. Default false.
    pub previous_goal: bool,
    /// The policy also reads the seconds since the verbal command in force was given, / 10 and at most 2 (the
    /// command's clock: where along the demonstration the goal should be). Default true.
    pub command_clock: bool,
    /// Standardise each input (minus its mean over the training demonstrations, divided by its standard
    /// deviation, at least `min_input_std`), the statistics saved with the policy. Default true.
    pub normalize_inputs: bool,
    /// The smallest standard deviation an input is divided by. Default 0.05.
    pub min_input_std: f32,
    /// The local expert's goal is clipped to this distance, m. Default 1.5.
    pub max_goal_m: f32,
    /// The local expert follows the demonstration's robot's path of the last this many seconds, then on to
    /// g*(t), looking `max_goal_m` ahead of the path's point nearest the robot, s; 0: straight toward g*(t).
    /// Default 0.
    pub expert_path_s: f32,
    /// GAIL: weight of the squared distance by which a goal exceeds `max_goal_m` in the generator's loss
    /// (nats / m^2), keeping its goals in the action space. Default 10.
    pub gail_goal_bound_weight: f32,
    /// GAIL: features of the projection discriminator's state-goal product. Default 32.
    pub gail_disc_features: usize,
    /// Progressive goal cueing: a cue's progress is made within this distance of where the demonstration's
    /// robot was, m. Default 0.6.
    pub reach_m: f32,
    /// Progressive goal cueing: a cue's progress is also made once the robot is past where the
    /// demonstration's robot was (ahead along the way it went on), so a robot ahead of the demonstration is
    /// not held back with its goal behind it. Default true (false: the paper's "reached", only within
    /// `reach_m`).
    pub reach_when_passed: bool,
    /// Probability per step of cueing (paper: 0.5); used by `lure`, 0 for `dagger`. Default 0.5.
    pub cue_probability: f32,
    /// Progressive goal cueing also catches up with a robot ahead of the demonstration: when cueing applies,
    /// the timeline jumps to the cue, among the next this many seconds', where the demonstration's robot was
    /// nearest it, so a robot that got ahead is not sent back toward a goal behind it. 0: never (the
    /// timeline then moves one cue a step at most), s. Default 2.
    pub catch_up_s: f32,
    /// Gesture keypoint noise, m (paper: N(0, 0.01)). Default 0.01.
    pub gesture_noise_m: f32,
    /// Each of gesture and speech dropped with this probability per episode (the ablation). Default 0.
    pub modality_dropout: f32,
    /// Gesture augmentation for other people's styles: with this probability per training episode the two
    /// arms swap places in the gesture command (the other hand making the same gesture: handedness).
    /// Default 0.
    pub gesture_swap_arms: f32,
    /// ... and each arm's segments turned toward (factor < 1) or away from (> 1) hanging straight down by a
    /// factor drawn per episode from this range (gesture amplitude). Default [1, 1] (off).
    pub gesture_amplitude: [f32; 2],
    /// DAgger: rounds of rollouts, labels, aggregation and refitting. Default 8.
    pub dagger_iterations: usize,
    /// DAgger's mixture: in round k the expert drives each step with probability dagger_beta^k (0: the
    /// policy alone). Default 0.5.
    pub dagger_beta: f32,
    /// Robots per training episode in a DAgger round. Default 6.
    pub robots_per_episode: usize,
    /// ... shared among this many scenes, each drawn on its own (terrain scaling, distractors), at most one
    /// per robot: the scales an episode meets in training grow with the scenes, not the robots. 1: every
    /// robot in one scene. Default 6.
    pub scenes_per_episode: usize,
    /// Epochs of fitting after each round (BC: per round too, on the demonstrations). Default 6.
    pub epochs: usize,
    /// Minibatch size. Default 512.
    pub batch: usize,
    /// Adam learning rate. Default 1e-3.
    pub learning_rate: f64,
    /// Within each round's fitting the learning rate falls linearly, minibatch by minibatch, from
    /// `learning_rate` to this fraction of it (1: constant). Default 0.1.
    pub lr_final_fraction: f64,
    /// The aggregated data set keeps at most this many rows (a random subset beyond). Default 600000.
    pub max_rows: usize,
    /// A rollout ends after this many times its episode's length. Default 2.
    pub time_limit_factor: f32,
    /// Pushes: a base velocity change up to this, m/s, about every `push_interval_s`. Default 0.5.
    pub push_max_mps: f32,
    pub push_interval_s: f32,
    /// Terrain scale factors drawn per training episode (paper: [0.75, 1.25]). Default [0.75, 1.25].
    pub terrain_scale: [f32; 2],
    /// ... per tile of `terrain_tiles` x `terrain_tiles` over the episode's extent (paper: 3 x 3): each band
    /// along the start's heading and across it stretched by its own factor. 1: one factor for the scene.
    /// Default 3.
    pub terrain_tiles: usize,
    /// The share of training episodes (per round) whose scene is instead scaled by one factor throughout,
    /// drawn from `terrain_scale` as the tiles' are. The evaluation's instances (V-C) scale the whole scene
    /// by 0.8-1.2; a 3 x 3 tiling seldom does, since a tile's footprint scale is the geometric mean of two
    /// draws. Default 0.5 (0: tiles alone, the paper's).
    pub terrain_uniform_share: f32,
    /// Distractors (paper IV-C): up to this many square (box) or circular (cylinder) obstacles added at
    /// random per training episode, at least `distractor_clearance_m` from the demonstrated path, the person
    /// and the scene's obstacles. Default 0.
    pub distractors_max: usize,
    pub distractor_clearance_m: f32,
    /// Their side (box) or diameter (cylinder), m. Default [0.2, 0.5].
    pub distractor_size_m: [f32; 2],
    /// Their height, m. Default [0.1, 0.4].
    pub distractor_height_m: [f32; 2],
    /// Evaluation: the terrain scale factors (paper: five) and robots per episode (paper: 20); robot 0 is
    /// nominal, the others' physics are drawn from the simulator's randomisation ranges. Default [0.8, 0.9,
    /// 1.0, 1.1, 1.2] and 20.
    pub eval_scales: Vec<f32>,
    pub eval_robots: usize,
    /// Share of the sessions (per subject, by file) held out from training for the held-out evaluation.
    /// Default 0.2.
    pub holdout: f32,
}

impl Default for NavConfig {
    fn default() -> Self {
        Self {
            seed: 1,
            hidden: vec![256, 128],
            velocity_input: true,
            previous_goal: false,
            command_clock: true,
            normalize_inputs: true,
            min_input_std: 0.05,
            max_goal_m: 1.5,
            expert_path_s: 0.0,
            gail_goal_bound_weight: 10.0,
            gail_disc_features: 32,
            reach_m: 0.6,
            reach_when_passed: true,
            cue_probability: 0.5,
            catch_up_s: 2.0,
            gesture_noise_m: 0.01,
            modality_dropout: 0.0,
            gesture_swap_arms: 0.0,
            gesture_amplitude: [1.0, 1.0],
            dagger_iterations: 8,
            dagger_beta: 0.5,
            robots_per_episode: 6,
            scenes_per_episode: 6,
            epochs: 6,
            batch: 512,
            learning_rate: 1e-3,
            lr_final_fraction: 0.1,
            max_rows: 600_000,
            time_limit_factor: 2.0,
            push_max_mps: 0.5,
            push_interval_s: 3.0,
            terrain_scale: [0.75, 1.25],
            terrain_tiles: 3,
            terrain_uniform_share: 0.5,
            distractors_max: 0,
            distractor_clearance_m: 0.8,
            distractor_size_m: [0.2, 0.5],
            distractor_height_m: [0.1, 0.4],
            eval_scales: vec![0.8, 0.9, 1.0, 1.1, 1.2],
            eval_robots: 20,
            holdout: 0.2,
        }
    }
}

impl ConfigFile for NavConfig {
    const NAME: &'static str = "nav";
    const DEFAULT_PATH: &'static str = "configs/nav.toml";
    const EMBEDDED: &'static str = include_str!("../../configs/nav.toml");

    fn validate(&self) -> Result<(), (String, String)> {
        let bad = |k: &str, m: &str| Err((k.to_string(), m.to_string()));
        if self.hidden.is_empty() {
            return bad("hidden", "expected at least one hidden layer");
        }
        if self.terrain_tiles == 0 {
            return bad("terrain_tiles", "expected at least one tile");
        }
        if self.batch == 0 || self.robots_per_episode == 0 || self.eval_robots == 0 {
            return bad("batch", "batch, robots_per_episode and eval_robots must be at least 1");
        }
        if self.scenes_per_episode == 0 {
            return bad("scenes_per_episode", "expected at least one scene");
        }
        for (k, p) in [
            ("cue_probability", self.cue_probability),
            ("modality_dropout", self.modality_dropout),
            ("gesture_swap_arms", self.gesture_swap_arms),
            ("holdout", self.holdout),
            ("terrain_uniform_share", self.terrain_uniform_share),
        ] {
            if !(0.0..=1.0).contains(&p) {
                return bad(k, "expected a probability in [0, 1]");
            }
        }
        for (k, t) in [("catch_up_s", self.catch_up_s), ("expert_path_s", self.expert_path_s)] {
            if !(0.0..=600.0).contains(&t) {
                return bad(k, "expected seconds in [0, 600]");
            }
        }
        if !(self.learning_rate > 0.0) || !(self.max_goal_m > 0.0) || !(self.reach_m > 0.0) {
            return bad("learning_rate", "learning_rate, max_goal_m and reach_m must be positive");
        }
        if !(self.lr_final_fraction > 0.0 && self.lr_final_fraction <= 1.0) {
            return bad("lr_final_fraction", "expected a fraction in (0, 1]");
        }
        if !(self.gail_goal_bound_weight >= 0.0) {
            return bad("gail_goal_bound_weight", "expected a weight >= 0");
        }
        if !(self.min_input_std > 0.0) {
            return bad("min_input_std", "expected a positive standard deviation");
        }
        let [a, b] = self.gesture_amplitude;
        if !(a > 0.0 && a <= b && b <= 3.0) {
            return bad("gesture_amplitude", "expected [low, high] with 0 < low <= high <= 3");
        }
        if self.eval_scales.is_empty() || self.eval_scales.iter().any(|s| !(*s > 0.0)) {
            return bad("eval_scales", "expected positive scale factors");
        }
        Ok(())
    }
}
