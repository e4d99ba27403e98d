//! The navigation observation, the policy's input contract (paper III): the gesture command m from the
//! person's keypoints, the embedding of the verbal command in force, the binary obstacle map and the robot's
//! state, laid out as one row by [`NavLayout`] (what a policy file records). One builder, [`Perception`],
//! makes every row: from a demonstration's recorded state (training labels), from a simulated robot (DAgger
//! rollouts, evaluation) and, at deployment, from live inputs.

use super::cueing::Cue;
use crate::geom::{Pose, Vec3, yaw_frame};
use crate::interaction::paraphrase::Paraphrases;
use crate::interaction::{GESTURE_DIM, gesture_command};
use crate::log::HumanMsg;
use crate::rng::Rng;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;

/// What the policy reads, in order: gesture, text embedding, obstacle map (row-major, x then y), state.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct NavLayout {
    pub gesture_dim: usize,
    pub text_dim: usize,
    /// The text encoder's identity ([`crate::interaction::text::TextEncoder::identity`]).
    pub encoder: String,
    pub map_nx: usize,
    pub map_ny: usize,
    /// With `velocity`, the base velocity (x, y) in the gravity-aligned frame and the yaw rate; then, with
    /// `previous_goal`, the goal the robot was sent to one step before, in the current frame (the policy's
    /// memory).
    pub state_dim: usize,
    #[serde(default = "yes")]
    pub velocity: bool,
    #[serde(default)]
    pub previous_goal: bool,
    /// Then, with `command_clock`, the seconds since the verbal command in force was given / 10 (at most 2).
    #[serde(default)]
    pub command_clock: bool,
}

fn yes() -> bool {
    true
}

/// Velocity (x, y) and yaw rate.
pub const STATE_DIM: usize = 3;

/// Which robot-state inputs the policy reads (`configs/nav.toml`: `velocity_input`, `previous_goal`,
/// `command_clock`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StateInputs {
    pub velocity: bool,
    pub previous_goal: bool,
    pub command_clock: bool,
}

impl NavLayout {
    pub fn new(encoder: String, text_dim: usize, map_nx: usize, map_ny: usize, state: StateInputs) -> Self {
        let StateInputs { velocity, previous_goal, command_clock } = state;
        let state_dim = STATE_DIM * usize::from(velocity) + 2 * usize::from(previous_goal) + usize::from(command_clock);
        Self {
            gesture_dim: GESTURE_DIM,
            text_dim,
            encoder,
            map_nx,
            map_ny,
            state_dim,
            velocity,
            previous_goal,
            command_clock,
        }
    }

    /// This layout with the robot-state inputs (velocity, last goal, command clock) of `other`: what a
    /// policy reads of the robot is its own choice, the encoder and the map are the data's.
    pub fn with_state_inputs_of(&self, other: &NavLayout) -> NavLayout {
        NavLayout {
            state_dim: other.state_dim,
            velocity: other.velocity,
            previous_goal: other.previous_goal,
            command_clock: other.command_clock,
            ..self.clone()
        }
    }

    pub fn input_dim(&self) -> usize {
        self.gesture_dim + self.text_dim + self.map_nx * self.map_ny + self.state_dim
    }

    /// The first difference from `other`, as (field, this, other).
    pub fn mismatch(&self, other: &NavLayout) -> Option<(&'static str, String, String)> {
        let f = |n: &'static str, a: String, b: String| (a != b).then_some((n, a, b));
        f("encoder", self.encoder.clone(), other.encoder.clone())
            .or_else(|| f("text_dim", self.text_dim.to_string(), other.text_dim.to_string()))
            .or_else(|| f("gesture_dim", self.gesture_dim.to_string(), other.gesture_dim.to_string()))
            .or_else(|| f("map_nx", self.map_nx.to_string(), other.map_nx.to_string()))
            .or_else(|| f("map_ny", self.map_ny.to_string(), other.map_ny.to_string()))
            .or_else(|| f("state_dim", self.state_dim.to_string(), other.state_dim.to_string()))
            .or_else(|| f("velocity", self.velocity.to_string(), other.velocity.to_string()))
            .or_else(|| f("previous_goal", self.previous_goal.to_string(), other.previous_goal.to_string()))
            .or_else(|| f("command_clock", self.command_clock.to_string(), other.command_clock.to_string()))
    }
}

/// What the policy sees of one robot at one navigation step, before it is laid out.
#[derive(Debug, Clone, Copy)]
pub struct NavObs<'a> {
    /// The person's keypoints; `None` (not tracked, or the modality dropped): a zero gesture.
    pub human: Option<&'a HumanMsg>,
    /// The embedding of the verbal command in force (shorter than the layout's `text_dim`: zero-padded).
    pub text: &'a [f32],
    /// The binary obstacle map around the robot (row-major, x then y).
    pub obstacle_map: &'a [u8],
    pub world_from_base: Pose,
    pub linvel_world: Vec3,
    pub yaw_rate: f32,
    /// Seconds since the verbal command in force was given.
    pub command_age_s: f32,
    /// The goal the robot was sent one step before, world frame.
    pub previous_goal_world: Option<Vec3>,
}

impl NavLayout {
    /// Lays `obs` out as one input row into `out`. `gesture_noise`, when given, is added to every arm
    /// keypoint coordinate (called once per coordinate, in order) before the gesture command is computed.
    pub fn row(&self, obs: &NavObs, gesture_noise: Option<&mut dyn FnMut() -> f32>, out: &mut Vec<f32>) {
        out.clear();
        match obs.human {
            Some(h) => {
                let mut h = h.clone();
                if let Some(noise) = gesture_noise {
                    for k in h.arm_keypoints_mut() {
                        for c in k.iter_mut() {
                            *c += noise();
                        }
                    }
                }
                out.extend_from_slice(&gesture_command(&h, &obs.world_from_base));
            }
            None => out.extend(std::iter::repeat_n(0.0, GESTURE_DIM)),
        }
        out.extend(obs.text.iter().copied().chain(std::iter::repeat(0.0)).take(self.text_dim));
        let cells = self.map_nx * self.map_ny;
        out.extend(obs.obstacle_map.iter().map(|c| f32::from(*c)).chain(std::iter::repeat(0.0)).take(cells));
        if self.velocity {
            let heading = yaw_frame(&obs.world_from_base).rotation;
            let v = heading.inverse() * obs.linvel_world;
            out.extend_from_slice(&[v.x, v.y, obs.yaw_rate]);
        }
        if self.previous_goal {
            let g = obs
                .previous_goal_world
                .map_or(Vec3::ZERO, |g| yaw_frame(&obs.world_from_base).inverse().transform_point(g));
            out.extend_from_slice(&[g.x, g.y]);
        }
        if self.command_clock {
            out.push((obs.command_age_s / 10.0).clamp(0.0, 2.0));
        }
    }
}

/// A policy's output (a goal in the robot's gravity-aligned frame) in the world; a goal that is not finite
/// keeps the robot where it is.
pub fn goal_in_world(world_from_base: &Pose, goal_in_base: [f32; 2]) -> Vec3 {
    let g = if goal_in_base.iter().all(|v| v.is_finite()) { goal_in_base } else { [0.0, 0.0] };
    yaw_frame(world_from_base).transform_point(Vec3::new(g[0], g[1], 0.0))
}

/// Every text a robot can hear, embedded, and the paraphrases training draws from.
#[derive(Clone, Copy)]
pub struct Vocabulary<'a> {
    pub embeddings: &'a HashMap<String, Vec<f32>>,
    pub paraphrases: &'a Paraphrases,
}

/// The robot's side of an observation: where it is, how it moves, what obstacles it sees, and the goal it
/// was sent one step before (its memory).
#[derive(Debug, Clone, Copy)]
pub struct RobotView<'a> {
    pub world_from_base: Pose,
    pub linvel_world: Vec3,
    pub yaw_rate: f32,
    pub obstacle_map: &'a [u8],
    pub previous_goal_world: Option<Vec3>,
}

/// A person's gesture style, as training's augmentation draws it per episode (`nav.gesture_swap_arms`,
/// `nav.gesture_amplitude`): the other arm making the gesture, and arms raised less or more.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GestureStyle {
    pub swap_arms: bool,
    pub amplitude: f32,
}

impl Default for GestureStyle {
    fn default() -> Self {
        Self { swap_arms: false, amplitude: 1.0 }
    }
}

impl GestureStyle {
    /// Draws a style from `cfg`'s ranges; draws nothing where they are off (so runs without them are unchanged).
    pub fn draw(cfg: &crate::config::NavConfig, rng: &mut Rng) -> Self {
        let swap_arms = cfg.gesture_swap_arms > 0.0 && rng.unit() < cfg.gesture_swap_arms;
        let [a, b] = cfg.gesture_amplitude;
        let amplitude = if a < b { rng.uniform(a, b) } else { a };
        Self { swap_arms, amplitude }
    }

    /// Applies the style to a gesture command (`interaction::gesture`: the right arm's two unit segments,
    /// then the left arm's, then the shoulder line, the shoulders' midpoint and the heading).
    pub fn apply(&self, m: &mut [f32]) {
        if self.swap_arms {
            for k in 0..6 {
                m.swap(k, 6 + k);
            }
        }
        if self.amplitude != 1.0 {
            for seg in 0..4 {
                let d = Vec3::new(m[3 * seg], m[3 * seg + 1], m[3 * seg + 2]);
                if d.length() < 1e-6 {
                    continue;
                }
                let down = Vec3::NEG_Z;
                let v = down + (d - down) * self.amplitude;
                let v = if v.length() > 1e-6 { v.normalize() } else { down };
                m[3 * seg..3 * seg + 3].copy_from_slice(&v.to_array());
            }
        }
    }
}

/// Which of the person's modalities reach the policy (the modality ablation, paper V-E): the other is
/// masked for the whole episode, as training's modality dropout masks it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum Modalities {
    #[default]
    Both,
    /// Speech only: the gesture masked.
    Verbal,
    /// Gesture only: the speech masked.
    Gesture,
}

impl Modalities {
    /// (gesture, text) masked.
    pub fn masked(self) -> (bool, bool) {
        (self == Self::Verbal, self == Self::Gesture)
    }

    pub fn name(self) -> &'static str {
        match self {
            Self::Both => "both",
            Self::Verbal => "verbal",
            Self::Gesture => "gesture",
        }
    }
}

/// How one robot perceives an episode's interaction, and the builder of its observation rows. With
/// augmentation (training) each command is heard in a paraphrase drawn once per episode, the keypoints get
/// Gaussian noise, and the gesture or the verbal modality may be dropped for the whole episode.
#[derive(Debug, Clone)]
pub struct Perception {
    augment: bool,
    /// Standard deviation of the keypoint noise, m (0 without augmentation).
    gesture_noise_m: f32,
    drop_gesture: bool,
    drop_text: bool,
    /// Gesture augmentation drawn for the episode: the arms swapped, and the amplitude factor.
    style: GestureStyle,
    /// The wording heard for each command this episode.
    wording: HashMap<String, String>,
}

impl Perception {
    /// A robot's perception: augmented or not, with `gesture_noise_m` keypoint noise when augmented, and the
    /// modalities `(gesture, text)` dropped as given.
    pub fn new(augment: bool, gesture_noise_m: f32, dropped: (bool, bool)) -> Self {
        Self {
            augment,
            gesture_noise_m: if augment { gesture_noise_m } else { 0.0 },
            drop_gesture: dropped.0,
            drop_text: dropped.1,
            style: GestureStyle::default(),
            wording: HashMap::new(),
        }
    }

    /// The same with the episode's gesture style (training's augmentation).
    pub fn with_style(mut self, style: GestureStyle) -> Self {
        self.style = style;
        self
    }

    /// The row of `robot` at `cue` into `out`, its draws (the wording, the noise) from `rng`.
    pub fn observe(
        &mut self,
        layout: &NavLayout,
        vocabulary: Vocabulary,
        cue: &Cue,
        robot: RobotView,
        rng: &mut Rng,
        out: &mut Vec<f32>,
    ) {
        let augment = self.augment;
        let text = cue.command.as_deref().map(|c| {
            if augment {
                self.wording
                    .entry(c.to_string())
                    .or_insert_with(|| vocabulary.paraphrases.draw(c, rng).to_string())
                    .clone()
            } else {
                c.to_string()
            }
        });
        let emb: &[f32] = match (&text, self.drop_text) {
            (Some(t), false) => vocabulary.embeddings.get(t).map_or(&[], |v| v.as_slice()),
            _ => &[],
        };
        let obs = NavObs {
            human: if self.drop_gesture { None } else { cue.human.as_ref() },
            text: emb,
            obstacle_map: robot.obstacle_map,
            world_from_base: robot.world_from_base,
            linvel_world: robot.linvel_world,
            yaw_rate: robot.yaw_rate,
            command_age_s: cue.command_age_s,
            previous_goal_world: robot.previous_goal_world,
        };
        let sigma = self.gesture_noise_m;
        let mut noise = || sigma * rng.normal();
        layout.row(&obs, Some(&mut noise), out);
        if obs.human.is_some() {
            self.style.apply(&mut out[..GESTURE_DIM]);
        }
    }
}

/// A small layout for tests: an 8-d text, a 5 x 4 map, the state inputs as given.
#[cfg(test)]
pub(crate) fn test_layout(velocity: bool, previous_goal: bool, command_clock: bool) -> NavLayout {
    NavLayout::new("test-encoder v1".into(), 8, 5, 4, StateInputs { velocity, previous_goal, command_clock })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gesture_styles_swap_the_arms_and_raise_or_lower_them_and_draw_nothing_when_off() {
        // Right arm straight out to the side (+y), left arm hanging, then the shoulder line, midpoint, heading.
        let m0: Vec<f32> =
            [0.0, 1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, -1.0, 0.0, 1.0, 0.0, 2.0, 0.1, 3.0].to_vec();
        let mut m = m0.clone();
        GestureStyle { swap_arms: true, amplitude: 1.0 }.apply(&mut m);
        assert_eq!(&m[0..6], &m0[6..12]);
        assert_eq!(&m[6..12], &m0[0..6]);
        assert_eq!(&m[12..], &m0[12..], "the shoulders and heading stay");
        let mut m = m0.clone();
        GestureStyle { swap_arms: false, amplitude: 0.5 }.apply(&mut m);
        let h = std::f32::consts::FRAC_1_SQRT_2;
        assert!((m[1] - h).abs() < 1e-6 && (m[2] + h).abs() < 1e-6, "half-way down: {:?}", &m[0..3]);
        assert_eq!(&m[6..], &m0[6..], "a hanging arm stays hanging");
        let mut zero = vec![0.0; GESTURE_DIM];
        GestureStyle { swap_arms: true, amplitude: 1.2 }.apply(&mut zero);
        assert!(zero.iter().all(|v| *v == 0.0), "no person: no gesture");
        let cfg = crate::config::NavConfig::default();
        let (mut a, b) = (Rng::seed(3), Rng::seed(3));
        assert_eq!(GestureStyle::draw(&cfg, &mut a), GestureStyle::default());
        assert_eq!(a.clone().next_u64(), b.clone().next_u64(), "off: no draws");
    }

    use test_layout as layout_with;

    fn layout() -> NavLayout {
        layout_with(true, true, true)
    }

    /// The row of a robot at (1, 0) facing +y, moving 0.5 m/s along +y and turning at 0.2 rad/s, its last
    /// goal at (1, 2), 25 s after the command, with no person, an all-ones text and a full map.
    fn test_row(l: &NavLayout) -> Vec<f32> {
        let pose =
            Pose::from_parts(Vec3::new(1.0, 0.0, 0.3), crate::geom::Quat::from_rotation_z(std::f32::consts::FRAC_PI_2));
        let last_goal = Some(Vec3::new(1.0, 2.0, 0.0));
        let mut out = Vec::new();
        let obs = NavObs {
            human: None,
            text: &[1.0; 8],
            obstacle_map: &[1u8; 20],
            world_from_base: pose,
            linvel_world: Vec3::new(0.0, 0.5, 0.0),
            yaw_rate: 0.2,
            command_age_s: 25.0,
            previous_goal_world: last_goal,
        };
        l.row(&obs, None, &mut out);
        out
    }

    #[test]
    fn input_rows_have_the_layout_and_units() {
        let l = layout();
        let out = test_row(&l);
        assert_eq!(out.len(), l.input_dim());
        assert_eq!(&out[..18], &[0.0; 18]);
        assert_eq!(&out[18..26], &[1.0; 8]);
        assert_eq!(&out[26..46], &[1.0; 20]);
        // Moving along world +y while facing +y: forward in the robot frame.
        let s = &out[46..];
        assert!((s[0] - 0.5).abs() < 1e-5 && s[1].abs() < 1e-5 && (s[2] - 0.2).abs() < 1e-6, "{s:?}");
        // The last goal, 2 m ahead of the robot (facing +y).
        assert!((s[3] - 2.0).abs() < 1e-5 && s[4].abs() < 1e-5, "{s:?}");
        // 25 s since the command, / 10, at most 2.
        assert_eq!(s[5], 2.0);
        // Without the velocity input the state is the last goal and the clock alone.
        let l = layout_with(false, true, true);
        let out = test_row(&l);
        assert_eq!((l.state_dim, out.len()), (3, l.input_dim()));
        let s = &out[46..];
        assert!((s[0] - 2.0).abs() < 1e-5 && s[1].abs() < 1e-5 && s[2] == 2.0, "{s:?}");
    }
}
