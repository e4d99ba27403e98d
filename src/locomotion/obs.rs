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
}
