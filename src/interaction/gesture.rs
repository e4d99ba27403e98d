//! The gesture command m (paper IV-F, "Representation").
//!
//! With the six keypoints expressed in the gravity-aligned robot frame (origin at the base, x along the
//! robot's heading, z up), and d(a, b) the unit vector from a to b:
//!
//! m = [d(sh.r, el.r), d(el.r, wr.r), d(sh.l, el.l), d(el.l, wr.l), d(sh.l, sh.r),
//!      ((p_sh.l + p_sh.r) / 2)_xy, phi_h]
//!
//! 5 x 3 + 2 + 1 = 18 numbers. phi_h is the person's heading relative to the robot's, wrapped to
//! (-pi, pi]. A zero-length segment (two keypoints on top of each other) gives a zero vector.

use crate::geom::{Pose, Vec3, point_in_yaw_frame, wrap_angle, yaw};
use crate::log::HumanMsg;

/// Length of the gesture command.
pub const GESTURE_DIM: usize = 18;

fn unit(from: Vec3, to: Vec3) -> Vec3 {
    let d = to - from;
    let n = d.length();
    if n > 1e-9 { d / n } else { Vec3::ZERO }
}

/// The gesture command of `human` seen from a robot at `world_from_base`.
pub fn gesture_command(human: &HumanMsg, world_from_base: &Pose) -> [f32; GESTURE_DIM] {
    let p = |v: [f32; 3]| point_in_yaw_frame(world_from_base, Vec3::from_array(v));
    let (shl, ell, wrl) = (p(human.left_shoulder_m), p(human.left_elbow_m), p(human.left_wrist_m));
    let (shr, elr, wrr) = (p(human.right_shoulder_m), p(human.right_elbow_m), p(human.right_wrist_m));
    let dirs = [unit(shr, elr), unit(elr, wrr), unit(shl, ell), unit(ell, wrl), unit(shl, shr)];
    let mid = (shl + shr) * 0.5;
    let mut m = [0.0; GESTURE_DIM];
    for (k, d) in dirs.iter().enumerate() {
        m[3 * k..3 * k + 3].copy_from_slice(&d.to_array());
    }
    m[15] = mid.x;
    m[16] = mid.y;
    m[17] = wrap_angle(human.yaw_rad - yaw(world_from_base.rotation));
    m
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::Quat;
    use std::f32::consts::FRAC_PI_2;

    /// A person 2 m ahead of the robot, facing it, right arm pointing straight out to their right.
    fn person() -> HumanMsg {
        // Facing -x, towards the robot at the origin: their right is +y, their left -y.
        HumanMsg {
            left_shoulder_m: [2.0, -0.2, 1.4],
            left_elbow_m: [2.0, -0.2, 1.1],
            left_wrist_m: [2.0, -0.2, 0.85],
            right_shoulder_m: [2.0, 0.2, 1.4],
            right_elbow_m: [2.0, 0.5, 1.4],
            right_wrist_m: [2.0, 0.75, 1.4],
            pelvis_m: [2.0, 0.0, 0.9],
            yaw_rad: std::f32::consts::PI,
            tracked: true,
        }
    }

    fn close(a: &[f32], b: &[f32]) {
        assert!(a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-5), "{a:?} vs {b:?}");
    }

    #[test]
    fn hand_computed_robot_at_origin() {
        let m = gesture_command(&person(), &Pose::IDENTITY);
        close(&m[0..3], &[0.0, 1.0, 0.0]); // right upper arm points +y
        close(&m[3..6], &[0.0, 1.0, 0.0]); // right forearm too
        close(&m[6..9], &[0.0, 0.0, -1.0]); // left arm hangs
        close(&m[9..12], &[0.0, 0.0, -1.0]);
        close(&m[12..15], &[0.0, 1.0, 0.0]); // left shoulder to right shoulder
        close(&m[15..17], &[2.0, 0.0]); // shoulder midpoint
        assert!((m[17].abs() - std::f32::consts::PI).abs() < 1e-5); // facing the robot
    }

    #[test]
    fn hand_computed_robot_turned_and_moved() {
        // Robot at (2, -2), heading +y (yaw pi/2), pitched a little: only yaw matters.
        let pose =
            Pose::from_parts(Vec3::new(2.0, -2.0, 0.3), Quat::from_rotation_z(FRAC_PI_2) * Quat::from_rotation_y(0.1));
        let m = gesture_command(&person(), &pose);
        // World +y is the robot's +x; the person is 2 m straight ahead.
        close(&m[0..3], &[1.0, 0.0, 0.0]);
        close(&m[6..9], &[0.0, 0.0, -1.0]);
        close(&m[15..17], &[2.0, 0.0]);
        assert!((m[17] - FRAC_PI_2).abs() < 1e-5, "{}", m[17]);
    }

    #[test]
    fn degenerate_segment_is_zero() {
        let mut h = person();
        h.right_wrist_m = h.right_elbow_m;
        let m = gesture_command(&h, &Pose::IDENTITY);
        close(&m[3..6], &[0.0, 0.0, 0.0]);
    }
}
