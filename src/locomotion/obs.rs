//! The learned tracker's observation, one layout for training and for running it:
//!
//! | slice | content | scale |
//! |---|---|---|
//! | 0..3 | base angular velocity, base frame | x 0.25 |
//! | 3..6 | gravity direction, base frame | 1 |
//! | 6..9 | command: forward speed, yaw rate, stand flag | x 2, x 0.25, 0/1 |
//! | 9..21 | joint positions minus standing | 1 |
//! | 21..33 | joint velocities | x 0.05 |
//! | 33..45 | last action | 1 |
//! | 45..57 | the gait prior's joint targets minus standing (zeros without a prior) | 1 |
//! | 57.. | heightmap: base height - 0.3 m - terrain height, per cell, clipped to +-1 | 1 |
//!
//! (legged_gym's scales; the base linear velocity is left out: the robot does not measure it.)

use super::tracker::TrackerInput;
use crate::geom::projected_gravity;
use crate::sim::NUM_JOINTS;

/// Observation length for a heightmap of `cells` cells.
pub fn obs_dim(cells: usize) -> usize {
    57 + cells
}

/// Writes the observation of `input` (with the last action) into `out`.
pub fn observe(input: &TrackerInput, last_action: &[f32; NUM_JOINTS], prior: &[f32; NUM_JOINTS], out: &mut Vec<f32>) {
    let s = input.state;
    out.clear();
    out.extend((s.base_angvel_in_base() * 0.25).to_array());
    out.extend(projected_gravity(s.world_from_base.rotation).to_array());
    let c = input.command;
    out.extend([c.forward_mps * 2.0, c.yaw_rate_radps * 0.25, f32::from(u8::from(c.stand))]);
    out.extend(s.joint_pos_rad.iter().zip(input.default_joint_pos_rad).map(|(q, d)| q - d));
    out.extend(s.joint_vel_radps.iter().map(|v| v * 0.05));
    out.extend(last_action);
    out.extend(prior.iter().zip(input.default_joint_pos_rad).map(|(p, d)| p - d));
    let z = s.world_from_base.translation.z;
    out.extend(input.heightmap.heights_m.iter().map(|h| (z - 0.3 - h).clamp(-1.0, 1.0)));
    // As legged_gym: no observation beyond +-100, whatever the simulator does.
    for x in out.iter_mut() {
        *x = if x.is_finite() { x.clamp(-100.0, 100.0) } else { 0.0 };
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::{Pose, Quat, Vec3};
    use crate::locomotion::VelocityCommand;
    use crate::sim::{HeightMap, RobotState};

    fn state(z: f32, w: Vec3) -> RobotState {
        RobotState {
            world_from_base: Pose::from_parts(Vec3::new(0.0, 0.0, z), Quat::IDENTITY),
            base_linvel_world: Vec3::ZERO,
            base_angvel_world: w,
            joint_pos_rad: [0.5; 12],
            joint_vel_radps: [2.0; 12],
        }
    }

    #[test]
    fn layout_scaling_and_clipping() {
        let hm = HeightMap { nx: 2, ny: 1, heights_m: vec![0.0, 0.1], ground_under_base_m: 0.0 };
        let default = [0.4; 12];
        let cmd = VelocityCommand { forward_mps: 0.5, yaw_rate_radps: 0.4, stand: false };
        let s = state(0.3, Vec3::new(4.0, 0.0, 0.0));
        let input = TrackerInput {
            state: &s,
            command: cmd,
            heightmap: &hm,
            foot_contacts: [true; 4],
            default_joint_pos_rad: &default,
        };
        let mut out = Vec::new();
        observe(&input, &[0.1; 12], &[0.45; 12], &mut out);
        assert_eq!(out.len(), obs_dim(2));
        assert!((out[0] - 1.0).abs() < 1e-6); // 4 rad/s x 0.25
        assert!((out[5] + 1.0).abs() < 1e-6); // gravity straight down
        assert_eq!(&out[6..9], &[1.0, 0.1, 0.0]);
        assert!((out[9] - 0.1).abs() < 1e-6 && (out[21] - 0.1).abs() < 1e-6 && (out[33] - 0.1).abs() < 1e-6);
        assert!((out[45] - 0.05).abs() < 1e-6);
        assert!(out[57].abs() < 1e-6 && (out[58] + 0.1).abs() < 1e-6); // 0.3 - 0.3 - h
        // A simulator gone wrong: no NaN, nothing beyond +-100.
        let bad = state(f32::NAN, Vec3::new(1e6, 0.0, 0.0));
        let input = TrackerInput { state: &bad, ..input };
        observe(&input, &[0.0; 12], &[0.4; 12], &mut out);
        assert!(out.iter().all(|x| x.is_finite() && x.abs() <= 100.0));
    }
}
