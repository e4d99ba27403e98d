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

/// Where the four 12-joint blocks start (positions, velocities, last action, prior targets).
const JOINT_BLOCKS: [usize; 4] = [9, 21, 33, 45];
/// Where the heightmap starts.
const SCAN_START: usize = 57;

/// Observation length for a heightmap of `cells` cells.
pub fn obs_dim(cells: usize) -> usize {
    SCAN_START + cells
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

/// The left-right mirror of the observation and of the action (the robot's sagittal plane, y -> -y):
/// `mirrored[j] = sign[j] x original[index[j]]`. Roll and yaw rates, gravity's y, the yaw-rate command and the
/// hip (abduction) joints change sign; the left and right legs swap (FL <-> FR, RL <-> RR, the joint order of
/// configs/robot.toml); the heightmap's rows swap across y = 0. A policy that does on the left what it does
/// on the right satisfies pi(mirror(o)) = mirror(pi(o)) (the symmetry loss of `ppo.symmetry_coef`).
#[derive(Debug, Clone, PartialEq)]
pub struct Mirror {
    pub obs_index: Vec<u32>,
    pub obs_sign: Vec<f32>,
    pub act_index: Vec<u32>,
    pub act_sign: Vec<f32>,
}

/// The joints' mirror: (index, sign) per joint.
fn mirror_joint(j: usize) -> (usize, f32) {
    let (leg, k) = (j / 3, j % 3);
    let other = leg ^ 1; // FL(0) <-> FR(1), RL(2) <-> RR(3)
    (3 * other + k, if k == 0 { -1.0 } else { 1.0 })
}

impl Mirror {
    /// For a heightmap of `nx` x `ny` cells (index ix * ny + iy) on a grid symmetric about y = 0.
    pub fn new(nx: usize, ny: usize) -> Self {
        let mut obs: Vec<(usize, f32)> = Vec::with_capacity(obs_dim(nx * ny));
        obs.extend([(0, -1.0), (1, 1.0), (2, -1.0)]); // angular velocity
        obs.extend([(3, 1.0), (4, -1.0), (5, 1.0)]); // gravity
        obs.extend([(6, 1.0), (7, -1.0), (8, 1.0)]); // command
        for block in JOINT_BLOCKS {
            obs.extend((0..NUM_JOINTS).map(|j| {
                let (m, sign) = mirror_joint(j);
                (block + m, sign)
            }));
        }
        for ix in 0..nx {
            obs.extend((0..ny).map(|iy| (SCAN_START + ix * ny + (ny - 1 - iy), 1.0)));
        }
        let act: Vec<(usize, f32)> = (0..NUM_JOINTS).map(mirror_joint).collect();
        let split =
            |v: Vec<(usize, f32)>| -> (Vec<u32>, Vec<f32>) { v.into_iter().map(|(i, s)| (i as u32, s)).unzip() };
        let (obs_index, obs_sign) = split(obs);
        let (act_index, act_sign) = split(act);
        Self { obs_index, obs_sign, act_index, act_sign }
    }

    fn apply(index: &[u32], sign: &[f32], x: &[f32]) -> Vec<f32> {
        index.iter().zip(sign).map(|(i, s)| s * x[*i as usize]).collect()
    }

    pub fn obs(&self, o: &[f32]) -> Vec<f32> {
        Self::apply(&self.obs_index, &self.obs_sign, o)
    }

    pub fn action(&self, a: &[f32]) -> Vec<f32> {
        Self::apply(&self.act_index, &self.act_sign, a)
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

    /// The observation of robot `s` under `command` over `hm`, standing pose `default`.
    fn observation(
        s: &RobotState,
        command: VelocityCommand,
        hm: &HeightMap,
        default: &[f32; 12],
        last: &[f32; 12],
        prior: &[f32; 12],
    ) -> Vec<f32> {
        let input =
            TrackerInput { state: s, command, heightmap: hm, foot_contacts: [true; 4], default_joint_pos_rad: default };
        let mut out = Vec::new();
        observe(&input, last, prior, &mut out);
        out
    }

    #[test]
    fn the_mirror_of_a_left_turn_is_a_right_turn() {
        let hm = HeightMap { nx: 2, ny: 3, heights_m: vec![0.0, 0.1, 0.2, 0.0, 0.0, 0.3], ground_under_base_m: 0.0 };
        let default = [0.0, 0.9, -1.8, 0.0, 0.9, -1.8, 0.0, 0.9, -1.8, 0.0, 0.9, -1.8];
        let cmd = VelocityCommand { forward_mps: 0.5, yaw_rate_radps: 0.4, stand: false };
        let mut s = state(0.3, Vec3::new(0.2, 0.1, 0.4));
        // Rolled left, the left hips abducted.
        s.world_from_base.rotation = Quat::from_rotation_x(0.1);
        s.joint_pos_rad = default;
        s.joint_pos_rad[0] = 0.2;
        s.joint_pos_rad[6] = 0.1;
        let out = observation(&s, cmd, &hm, &default, &[0.0; 12], &default);
        // The mirrored robot: rolled right, turning right, the right hips abducted outward, the map flipped.
        let mut m = state(0.3, Vec3::new(-0.2, 0.1, -0.4));
        m.world_from_base.rotation = Quat::from_rotation_x(-0.1);
        m.joint_pos_rad = default;
        m.joint_pos_rad[3] = -0.2;
        m.joint_pos_rad[9] = -0.1;
        m.joint_vel_radps = [-2.0, 2.0, 2.0, -2.0, 2.0, 2.0, -2.0, 2.0, 2.0, -2.0, 2.0, 2.0];
        let hm_m = HeightMap { nx: 2, ny: 3, heights_m: vec![0.2, 0.1, 0.0, 0.3, 0.0, 0.0], ground_under_base_m: 0.0 };
        let right = VelocityCommand { yaw_rate_radps: -0.4, ..cmd };
        let want = observation(&m, right, &hm_m, &default, &[0.0; 12], &default);
        let mirror = Mirror::new(2, 3);
        let got = mirror.obs(&out);
        for (j, (g, w)) in got.iter().zip(&want).enumerate() {
            assert!((g - w).abs() < 1e-5, "obs {j}: {g} vs {w}");
        }
        assert_eq!(mirror.obs(&got), out, "an involution");
        let a: Vec<f32> = (0..12).map(|j| j as f32).collect();
        assert_eq!(mirror.action(&a), vec![-3.0, 4.0, 5.0, -0.0, 1.0, 2.0, -9.0, 10.0, 11.0, -6.0, 7.0, 8.0]);
    }

    #[test]
    fn layout_scaling_and_clipping() {
        let hm = HeightMap { nx: 2, ny: 1, heights_m: vec![0.0, 0.1], ground_under_base_m: 0.0 };
        let default = [0.4; 12];
        let cmd = VelocityCommand { forward_mps: 0.5, yaw_rate_radps: 0.4, stand: false };
        let s = state(0.3, Vec3::new(4.0, 0.0, 0.0));
        let out = observation(&s, cmd, &hm, &default, &[0.1; 12], &[0.45; 12]);
        assert_eq!(out.len(), obs_dim(2));
        assert!((out[0] - 1.0).abs() < 1e-6); // 4 rad/s x 0.25
        assert!((out[5] + 1.0).abs() < 1e-6); // gravity straight down
        assert_eq!(&out[6..9], &[1.0, 0.1, 0.0]);
        assert!((out[9] - 0.1).abs() < 1e-6 && (out[21] - 0.1).abs() < 1e-6 && (out[33] - 0.1).abs() < 1e-6);
        assert!((out[45] - 0.05).abs() < 1e-6);
        assert!(out[57].abs() < 1e-6 && (out[58] + 0.1).abs() < 1e-6); // 0.3 - 0.3 - h
        // A simulator gone wrong: no NaN, nothing beyond +-100.
        let bad = state(f32::NAN, Vec3::new(1e6, 0.0, 0.0));
        let out = observation(&bad, cmd, &hm, &default, &[0.0; 12], &[0.4; 12]);
        assert!(out.iter().all(|x| x.is_finite() && x.abs() <= 100.0));
    }
}
