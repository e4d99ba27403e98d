//! Frames and transforms: yaw, roll-pitch-yaw, robot-frame projections.
//!
//! We use rapier's math types (glam `Vec3`, `Quat` and rapier's `Pose`) throughout, so the simulator's
//! state needs no conversion. World frame z up, x forward; base frame x forward, y left, z up.

pub use rapier3d::math::{Pose, Rotation as Quat, Vector as Vec3};

/// Rotation from URDF roll-pitch-yaw: R = Rz(yaw) Ry(pitch) Rx(roll).
pub fn quat_from_rpy(roll: f32, pitch: f32, yaw: f32) -> Quat {
    Quat::from_rotation_z(yaw) * Quat::from_rotation_y(pitch) * Quat::from_rotation_x(roll)
}

/// Yaw (heading about world z) of a rotation, in (-pi, pi].
pub fn yaw(q: Quat) -> f32 {
    let fwd = q * Vec3::X;
    fwd.y.atan2(fwd.x)
}

/// Roll and pitch of a rotation (the `Rx`, `Ry` of R = Rz Ry Rx), in rad.
pub fn roll_pitch(q: Quat) -> (f32, f32) {
    let (roll, pitch, _) = rpy(q);
    (roll, pitch)
}

/// Roll, pitch, yaw with R = Rz(yaw) Ry(pitch) Rx(roll).
pub fn rpy(q: Quat) -> (f32, f32, f32) {
    let (yaw, pitch, roll) = q.to_euler(rapier3d::glamx::EulerRot::ZYX);
    (roll, pitch, yaw)
}

/// Angle between the base's z axis and world z, in rad: 0 when the trunk is level.
pub fn tilt(q: Quat) -> f32 {
    (q * Vec3::Z).dot(Vec3::Z).clamp(-1.0, 1.0).acos()
}

/// Gravity direction expressed in the base frame (unit vector; (0, 0, -1) when level).
pub fn projected_gravity(world_from_base: Quat) -> Vec3 {
    world_from_base.inverse() * Vec3::NEG_Z
}

/// The gravity-aligned (yaw-only) frame of a pose: same origin, heading kept, roll and pitch dropped.
pub fn yaw_frame(world_from_base: &Pose) -> Pose {
    Pose::from_parts(world_from_base.translation, Quat::from_rotation_z(yaw(world_from_base.rotation)))
}

/// A world point expressed in the gravity-aligned robot frame of `world_from_base`.
pub fn point_in_yaw_frame(world_from_base: &Pose, point_in_world: Vec3) -> Vec3 {
    yaw_frame(world_from_base).inverse_transform_point(point_in_world)
}

/// Wraps an angle into (-pi, pi].
pub fn wrap_angle(a: f32) -> f32 {
    let two_pi = std::f32::consts::TAU;
    let mut w = (a + std::f32::consts::PI).rem_euclid(two_pi) - std::f32::consts::PI;
    if w <= -std::f32::consts::PI {
        w += two_pi;
    }
    w
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f32::consts::FRAC_PI_2;

    #[test]
    fn rpy_round_trips() {
        let q = quat_from_rpy(0.1, -0.2, 0.3);
        let (r, p, y) = rpy(q);
        assert!((r - 0.1).abs() < 1e-5 && (p + 0.2).abs() < 1e-5 && (y - 0.3).abs() < 1e-5);
        assert!((yaw(q) - 0.3).abs() < 0.05);
    }

    #[test]
    fn yaw_frame_projection() {
        let pose = Pose::from_parts(Vec3::new(1.0, 2.0, 0.3), quat_from_rpy(0.2, 0.1, FRAC_PI_2));
        // A point 1 m ahead of the robot's heading (world +y) is at x = 1 in the yaw frame.
        let p = point_in_yaw_frame(&pose, Vec3::new(1.0, 3.0, 0.3));
        assert!((p - Vec3::new(1.0, 0.0, 0.0)).length() < 1e-5, "{p:?}");
    }

    #[test]
    fn gravity_and_tilt_when_level_and_tipped() {
        assert!((projected_gravity(Quat::IDENTITY) - Vec3::NEG_Z).length() < 1e-6);
        let g = projected_gravity(Quat::from_rotation_x(FRAC_PI_2));
        assert!((g - Vec3::NEG_Y).length() < 1e-5, "{g:?}");
        assert!((tilt(Quat::from_rotation_y(0.3)) - 0.3).abs() < 1e-5);
    }

    #[test]
    fn wraps_angles() {
        assert!((wrap_angle(3.0 * std::f32::consts::PI) - std::f32::consts::PI).abs() < 1e-5);
        assert!((wrap_angle(-0.5) + 0.5).abs() < 1e-6);
    }
}
