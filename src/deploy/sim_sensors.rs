//! The simulated robot seen only through sensors (`--robot sim`): an IMU (gyro and accelerometer in the base
//! frame), joint encoders and foot contacts read once per control period, and the robot's rigid body as the
//! mocap would stream it (at its rate, late, noisy, with dropouts). The estimator is exercised exactly as on
//! hardware: nothing here hands it the true state.

use super::estimator::Proprioception;
use crate::config::SimSensorsConfig;
use crate::geom::{Pose, Vec3};
use crate::rng::Rng;
use crate::sim::{NUM_JOINTS, SimWorld};
use std::collections::VecDeque;

/// A mocap pose of the robot and its capture time, s (simulation clock).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MocapSample {
    pub captured_s: f64,
    pub world_from_base: Pose,
}

/// One robot's sensors.
pub struct SimSensors {
    cfg: SimSensorsConfig,
    rng: Rng,
    /// The base velocity at the last proprioception read (the accelerometer differentiates it).
    last_linvel: Option<(f64, Vec3)>,
    next_capture_s: f64,
    /// Captured, not yet delivered: (delivery time, sample).
    in_flight: VecDeque<(f64, MocapSample)>,
    /// While the simulation clock is in one of these (start, end) spans, the mocap loses the robot.
    pub dropouts: Vec<(f64, f64)>,
}

impl SimSensors {
    pub fn new(cfg: &SimSensorsConfig, seed: u64) -> Self {
        Self {
            cfg: cfg.clone(),
            rng: Rng::seed(seed),
            last_linvel: None,
            next_capture_s: 0.0,
            in_flight: VecDeque::new(),
            dropouts: Vec::new(),
        }
    }

    /// Call after every physics step: the mocap captures at its rate.
    pub fn after_physics_step(&mut self, world: &SimWorld, robot: usize) {
        let t = world.time_s();
        if t + 1e-9 < self.next_capture_s {
            return;
        }
        self.next_capture_s = t + 1.0 / f64::from(self.cfg.mocap_hz);
        if self.dropouts.iter().any(|(a, b)| (*a..*b).contains(&t)) {
            return;
        }
        let truth = world.state(robot).world_from_base;
        let sigma = self.cfg.mocap_noise_m;
        let noise = Vec3::new(sigma * self.rng.normal(), sigma * self.rng.normal(), sigma * self.rng.normal());
        let [lo, hi] = self.cfg.mocap_latency_s;
        let latency = f64::from(self.rng.uniform(lo, hi));
        let sample =
            MocapSample { captured_s: t, world_from_base: Pose::from_parts(truth.translation + noise, truth.rotation) };
        self.in_flight.push_back((t + latency, sample));
    }

    /// The mocap samples that have arrived by now.
    pub fn mocap_arrived(&mut self, now_s: f64) -> Vec<MocapSample> {
        let mut out = Vec::new();
        while self.in_flight.front().is_some_and(|(at, _)| *at <= now_s) {
            if let Some((_, s)) = self.in_flight.pop_front() {
                out.push(s);
            }
        }
        out
    }

    /// The IMU, encoders and contacts now.
    pub fn proprioception(&mut self, world: &SimWorld, robot: usize) -> Proprioception {
        let st = world.state(robot);
        let t = world.time_s();
        let to_base = st.world_from_base.rotation.inverse();
        let accel_world = match self.last_linvel {
            Some((t0, v0)) if t > t0 => (st.base_linvel_world - v0) / (t - t0) as f32,
            _ => Vec3::ZERO,
        };
        self.last_linvel = Some((t, st.base_linvel_world));
        let mut noisy =
            |v: Vec3, s: f32| v + Vec3::new(s * self.rng.normal(), s * self.rng.normal(), s * self.rng.normal());
        let gyro = noisy(to_base * st.base_angvel_world, self.cfg.gyro_noise_radps);
        let [bx, by, bz] = self.cfg.accel_bias_mps2;
        let accel = noisy(to_base * (accel_world + Vec3::new(0.0, 0.0, 9.81)), self.cfg.accel_noise_mps2)
            + Vec3::new(bx, by, bz);
        let mut joint_pos_rad = st.joint_pos_rad;
        for q in &mut joint_pos_rad {
            *q += self.cfg.encoder_noise_rad * self.rng.normal();
        }
        let joint_vel_radps: [f32; NUM_JOINTS] = st.joint_vel_radps;
        Proprioception {
            gyro_radps: gyro,
            accel_mps2: accel,
            joint_pos_rad,
            joint_vel_radps,
            foot_contacts: world.foot_contacts(robot),
        }
    }
}
