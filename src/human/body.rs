//! A kinematic upper body: the person's pose on the ground, two arms of upper arm and forearm, and the
//! gestures of the paper's scenarios (V-A) as arm directions over time, so the six keypoints move as a
//! person's would.

use super::Style;
use crate::geom::{Quat, Vec3};
use crate::log::HumanMsg;
use std::f32::consts::TAU;

/// Shoulder height, half shoulder width, upper-arm and forearm lengths, pelvis height (m), scaled by the style's height.
const SHOULDER_Z: f32 = 1.42;
const HALF_SHOULDERS: f32 = 0.19;
const UPPER_ARM: f32 = 0.29;
const FOREARM: f32 = 0.26;
const PELVIS_Z: f32 = 0.95;

/// What the person's arms do.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Gesture {
    /// Arms hanging (come here; between commands).
    Neutral,
    /// Both arms raised (stop).
    BothArmsUp,
    /// The dominant hand points at a world point on the ground (go there).
    Point(Vec3),
    /// One hand raised: +1 left, -1 right (follow me).
    RaiseHand(f32),
    /// Both hands sweep toward a side, +1 left, -1 right, in the person's frame (come around).
    Sweep(f32),
    /// The dominant hand waves over the head (jump over).
    WaveOverHead,
    /// The dominant hand shows a world direction (heading, rad) with a side-to-side motion (zigzag).
    ShowDirection(f32),
}

/// Arm directions (upper arm, forearm) in the person's frame (x forward, y left, z up).
type Arm = (Vec3, Vec3);

fn n(v: Vec3) -> Vec3 {
    v.normalize_or_zero()
}

fn neutral(side: f32) -> Arm {
    (n(Vec3::new(0.05, 0.12 * side, -1.0)), n(Vec3::new(0.25, 0.05 * side, -1.0)))
}

/// Blends an arm from neutral toward `target` by the style's amplitude (1: all the way).
fn blend(side: f32, target: Arm, amount: f32) -> Arm {
    let (u0, f0) = neutral(side);
    (n(u0.lerp(target.0, amount)), n(f0.lerp(target.1, amount)))
}

/// The keypoints of a person at (x, y) facing `yaw`, making `gesture` `t_s` seconds after it began.
/// `ramp` in [0, 1] brings the arms from neutral into the gesture.
pub fn keypoints(position: Vec3, yaw: f32, gesture: Gesture, t_s: f32, ramp: f32, style: &Style) -> HumanMsg {
    let world_from_person = Quat::from_rotation_z(yaw);
    let to_person = |w: Vec3| world_from_person.inverse() * w;
    let dom = style.dominant_side; // +1 left-handed, -1 right-handed
    let a = style.amplitude.clamp(0.3, 1.5) * ramp.clamp(0.0, 1.0);
    let wave = (TAU * style.wave_hz * t_s).sin();
    let height = style.height_scale;
    let shoulder = |side: f32| {
        position
            + world_from_person * Vec3::new(0.0, HALF_SHOULDERS * side, 0.0) * height
            + Vec3::new(0.0, 0.0, SHOULDER_Z * height)
    };
    let arm_for = |side: f32| -> Arm {
        let is_dom = side == dom;
        match gesture {
            Gesture::Neutral => neutral(side),
            Gesture::BothArmsUp => {
                blend(side, (n(Vec3::new(0.35, 0.35 * side, 0.9)), n(Vec3::new(0.2, 0.1 * side, 1.0))), a)
            }
            Gesture::Point(target) => {
                if is_dom {
                    let d = n(to_person(target - shoulder(side)));
                    blend(side, (d, d), a)
                } else {
                    neutral(side)
                }
            }
            Gesture::RaiseHand(s) => {
                if side == s {
                    blend(side, (n(Vec3::new(0.1, 0.25 * side, 1.0)), n(Vec3::new(0.05, 0.05 * side, 1.0))), a)
                } else {
                    neutral(side)
                }
            }
            Gesture::Sweep(s) => {
                // Both arms forward and low, swinging between straight ahead and the side.
                let phase = 0.5 + 0.5 * wave;
                let ang = s * phase * 1.2;
                let d = n(Vec3::new(ang.cos(), ang.sin(), -0.35));
                blend(side, (d, d), a)
            }
            Gesture::WaveOverHead => {
                if is_dom {
                    let u = n(Vec3::new(0.05, 0.35 * side, 1.0));
                    let f = n(Vec3::new(0.1, 0.8 * wave, 1.0));
                    blend(side, (u, f), a)
                } else {
                    neutral(side)
                }
            }
            Gesture::ShowDirection(heading) => {
                if is_dom {
                    let rel = heading - yaw + 0.35 * wave;
                    let u = n(Vec3::new(rel.cos(), rel.sin(), -0.3));
                    let f = n(Vec3::new(rel.cos(), rel.sin(), -0.1));
                    blend(side, (u, f), a)
                } else {
                    neutral(side)
                }
            }
        }
    };
    let joints = |side: f32| {
        let (u, f) = arm_for(side);
        let sh = shoulder(side);
        let el = sh + world_from_person * u * (UPPER_ARM * height);
        let wr = el + world_from_person * f * (FOREARM * height);
        (sh, el, wr)
    };
    let (ls, le, lw) = joints(1.0);
    let (rs, re, rw) = joints(-1.0);
    let arr = |v: Vec3| v.to_array();
    HumanMsg {
        left_shoulder_m: arr(ls),
        left_elbow_m: arr(le),
        left_wrist_m: arr(lw),
        right_shoulder_m: arr(rs),
        right_elbow_m: arr(re),
        right_wrist_m: arr(rw),
        pelvis_m: arr(position + Vec3::new(0.0, 0.0, PELVIS_Z * height)),
        yaw_rad: yaw,
        tracked: true,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn style() -> Style {
        Style::for_subject("1")
    }

    #[test]
    fn pointing_hand_is_on_the_line_to_the_target() {
        let s = style();
        let target = Vec3::new(3.0, 2.0, 0.0);
        let h = keypoints(Vec3::ZERO, 0.3, Gesture::Point(target), 1.0, 1.0, &Style { amplitude: 1.0, ..s });
        let (sh, wr) = if s.dominant_side < 0.0 {
            (Vec3::from_array(h.right_shoulder_m), Vec3::from_array(h.right_wrist_m))
        } else {
            (Vec3::from_array(h.left_shoulder_m), Vec3::from_array(h.left_wrist_m))
        };
        let along = (wr - sh).normalize();
        let to_target = (target - sh).normalize();
        assert!(along.dot(to_target) > 0.999, "{along:?} vs {to_target:?}");
        assert!(((wr - sh).length() - (UPPER_ARM + FOREARM) * s.height_scale).abs() < 1e-4);
    }

    #[test]
    fn stop_raises_both_wrists_above_the_shoulders_and_neutral_hangs() {
        let h = keypoints(Vec3::ZERO, 0.0, Gesture::BothArmsUp, 0.0, 1.0, &style());
        assert!(h.left_wrist_m[2] > h.left_shoulder_m[2] + 0.3 && h.right_wrist_m[2] > h.right_shoulder_m[2] + 0.3);
        let h = keypoints(Vec3::ZERO, 0.0, Gesture::Neutral, 0.0, 1.0, &style());
        assert!(h.left_wrist_m[2] < h.left_shoulder_m[2] - 0.4 && h.right_wrist_m[2] < h.right_shoulder_m[2] - 0.4);
        // Shoulders across the facing direction: left is +y when facing +x.
        assert!(h.left_shoulder_m[1] > h.right_shoulder_m[1]);
    }

    #[test]
    fn raised_hand_is_the_named_side() {
        let h = keypoints(Vec3::ZERO, 0.0, Gesture::RaiseHand(1.0), 0.0, 1.0, &style());
        assert!(h.left_wrist_m[2] > 1.8 && h.right_wrist_m[2] < 1.1);
    }
}
