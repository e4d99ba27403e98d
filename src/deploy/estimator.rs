//! The state estimator (paper IV-F, "Velocity tracker"): base position, orientation and linear velocity at
//! the tracker rate from what a robot senses: the IMU (angular velocity, specific force), the joint encoders
//! and foot contacts (leg kinematics), and the robot's rigid body from the motion capture, late and with
//! dropouts.
//!
//! Position and velocity are a Kalman filter, one 2-state filter per world axis (the model and the noises
//! are the same along each, so the 6-state filter is exactly these three): predicted with the
//! accelerometer rotated into the world, corrected by the mocap position (its latency compensated in the
//! measurement model: the mocap saw the base where it was `latency` ago, `p - v latency`) and by the base
//! velocity the stance legs imply (each stance foot still on the ground: `v = -R (w x r + dr/dt)`).
//! Orientation is the gyro integrated and pulled toward each mocap orientation by a fixed share. During a
//! mocap dropout the legs and the IMU carry the estimate on.

use crate::config::EstimatorConfig;
use crate::geom::{Pose, Quat, Vec3};
use crate::robot::RobotModel;
use crate::sim::{NUM_FEET, NUM_JOINTS};

/// Standard gravity, m/s^2 (the accelerometer measures specific force: acceleration minus gravity).
const G: f32 = 9.81;

/// What the robot's own sensors report once per control period.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Proprioception {
    /// Angular velocity in the base frame, rad/s.
    pub gyro_radps: Vec3,
    /// Specific force in the base frame (at rest: +9.81 up), m/s^2.
    pub accel_mps2: Vec3,
    pub joint_pos_rad: [f32; NUM_JOINTS],
    pub joint_vel_radps: [f32; NUM_JOINTS],
    pub foot_contacts: [bool; NUM_FEET],
}

/// The estimate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    pub world_from_base: Pose,
    pub linvel_world: Vec3,
    pub angvel_world: Vec3,
}

/// One world axis: position and velocity, and their covariance.
#[derive(Debug, Clone, Copy)]
struct Axis {
    x: [f32; 2],
    p: [[f32; 2]; 2],
}

impl Axis {
    fn new(pos: f32, vel: f32, pos_var: f32, vel_var: f32) -> Self {
        Self { x: [pos, vel], p: [[pos_var, 0.0], [0.0, vel_var]] }
    }

    /// x' = F x + B a, P' = F P F^T + Q (white-noise acceleration of variance `q`).
    fn predict(&mut self, dt: f32, a: f32, q: f32) {
        let [pos, vel] = self.x;
        self.x = [pos + vel * dt + 0.5 * a * dt * dt, vel + a * dt];
        let [[p00, p01], [p10, p11]] = self.p;
        let (f01, q00, q01, q11) = (dt, 0.25 * dt.powi(4) * q, 0.5 * dt.powi(3) * q, dt * dt * q);
        self.p = [
            [p00 + f01 * (p10 + p01) + f01 * f01 * p11 + q00, p01 + f01 * p11 + q01],
            [p10 + f01 * p11 + q01, p11 + q11],
        ];
    }

    /// A scalar measurement z = h . x with variance r; with `gate`, one whose innovation is more than `gate`
    /// standard deviations off is refused (an outlier: a slipping foot). Whether it was taken.
    fn update(&mut self, h: [f32; 2], z: f32, r: f32, gate: Option<f32>) -> bool {
        let ph = [self.p[0][0] * h[0] + self.p[0][1] * h[1], self.p[1][0] * h[0] + self.p[1][1] * h[1]];
        let s = h[0] * ph[0] + h[1] * ph[1] + r;
        if !(s > 0.0) || !z.is_finite() {
            return false;
        }
        let y = z - (h[0] * self.x[0] + h[1] * self.x[1]);
        if gate.is_some_and(|g| y * y > g * g * s) {
            return false;
        }
        let k = [ph[0] / s, ph[1] / s];
        self.x = [self.x[0] + k[0] * y, self.x[1] + k[1] * y];
        // P = (I - K h) P, symmetrised.
        let hp = [h[0] * self.p[0][0] + h[1] * self.p[1][0], h[0] * self.p[0][1] + h[1] * self.p[1][1]];
        let mut p = self.p;
        for (i, ki) in k.iter().enumerate() {
            for (j, hpj) in hp.iter().enumerate() {
                p[i][j] -= ki * hpj;
            }
        }
        let off = 0.5 * (p[0][1] + p[1][0]);
        self.p = [[p[0][0].max(1e-12), off], [off, p[1][1].max(1e-12)]];
        true
    }
}

/// The feet's positions in the base frame for joint positions `q`: forward kinematics of the robot model.
#[derive(Debug, Clone)]
pub struct LegKinematics {
    model: std::sync::Arc<RobotModel>,
    /// Each foot's body, the foot point in that body, and the foot sphere's radius (it rolls on the ground).
    feet: Vec<(usize, Vec3, f32)>,
}

impl LegKinematics {
    pub fn new(model: std::sync::Arc<RobotModel>) -> Self {
        let feet = model
            .feet
            .iter()
            .map(|(body, link)| {
                let foot = model.bodies[*body].colliders.iter().find(|c| c.link == *link);
                let at = foot.map_or(Vec3::ZERO, |c| c.body_from_shape.translation);
                let radius = match foot.map(|c| c.shape) {
                    Some(crate::robot::Shape::Sphere { radius }) => radius,
                    _ => 0.0,
                };
                (*body, at, radius)
            })
            .collect();
        Self { model, feet }
    }

    /// The base velocity (world frame) the stance feet imply for orientation `q` and the sensors `s`: a foot
    /// on the ground rolls without slipping, its centre moving at `w_foot x (radius z)`, and that centre is
    /// `p + R r`, so `v = w_foot x (radius z) - R (w x r + dr/dt)`; the mean over the stance feet, and their
    /// number.
    pub fn base_velocity(&self, q: Quat, s: &Proprioception) -> (Vec3, usize) {
        let w = s.gyro_radps;
        let now = self.model.forward_kinematics(Pose::IDENTITY, &s.joint_pos_rad);
        let dq = 1e-3;
        let mut ahead = s.joint_pos_rad;
        for (a, v) in ahead.iter_mut().zip(&s.joint_vel_radps) {
            *a += v * dq;
        }
        let next = self.model.forward_kinematics(Pose::IDENTITY, &ahead);
        let (mut sum, mut n) = (Vec3::ZERO, 0);
        for (k, (body, at, radius)) in self.feet.iter().enumerate() {
            if !s.foot_contacts.get(k).copied().unwrap_or(false) {
                continue;
            }
            let r = now[*body].transform_point(*at);
            let r_dot = (next[*body].transform_point(*at) - r) / dq;
            // The foot body's angular velocity: the base's and the leg joints' together.
            let turn = (next[*body].rotation * now[*body].rotation.inverse()).to_scaled_axis() / dq;
            let w_foot = q * (w + turn);
            let rolling = w_foot.cross(Vec3::new(0.0, 0.0, *radius));
            sum += rolling - q * (w.cross(r) + r_dot);
            n += 1;
        }
        (if n > 0 { sum / n as f32 } else { Vec3::ZERO }, n)
    }
}

/// The estimator.
#[derive(Debug, Clone)]
pub struct Estimator {
    cfg: EstimatorConfig,
    legs: LegKinematics,
    axes: [Axis; 3],
    q: Quat,
    angvel_world: Vec3,
    /// Leg-velocity measurements taken and refused (per axis).
    pub leg_updates: u64,
    pub leg_refusals: u64,
}

impl Estimator {
    /// Starts at `start` (the robot's first mocap pose), at rest.
    pub fn new(cfg: &EstimatorConfig, legs: LegKinematics, start: Pose) -> Self {
        let p = start.translation;
        let pos_var = cfg.mocap_noise_m * cfg.mocap_noise_m;
        let vel_var = 0.1;
        Self {
            cfg: cfg.clone(),
            legs,
            axes: [
                Axis::new(p.x, 0.0, pos_var, vel_var),
                Axis::new(p.y, 0.0, pos_var, vel_var),
                Axis::new(p.z, 0.0, pos_var, vel_var),
            ],
            q: start.rotation,
            angvel_world: Vec3::ZERO,
            leg_updates: 0,
            leg_refusals: 0,
        }
    }

    /// One control period of `dt` seconds: the IMU propagates, the stance legs correct the velocity.
    pub fn step(&mut self, dt: f32, s: &Proprioception) {
        // Orientation: the gyro (base frame) integrated.
        let w = s.gyro_radps;
        let angle = w.length() * dt;
        if angle > 0.0 {
            self.q = (self.q * Quat::from_axis_angle(w / w.length(), angle)).normalize();
        }
        self.angvel_world = self.q * w;
        // Position and velocity: the specific force rotated into the world, gravity added back.
        let a = self.q * s.accel_mps2 - Vec3::new(0.0, 0.0, G);
        let qa = self.cfg.accel_noise_mps2 * self.cfg.accel_noise_mps2;
        for (axis, ai) in self.axes.iter_mut().zip([a.x, a.y, a.z]) {
            axis.predict(dt, ai, qa);
        }
        // The stance legs: a foot on the ground does not move, so the base moves against it.
        let (v, n) = self.legs.base_velocity(self.q, s);
        if n > 0 {
            let r = self.cfg.leg_velocity_noise_mps.powi(2);
            let gate = Some(self.cfg.leg_gate_sigmas);
            for (axis, vi) in self.axes.iter_mut().zip([v.x, v.y, v.z]) {
                if axis.update([0.0, 1.0], vi, r, gate) {
                    self.leg_updates += 1;
                } else {
                    self.leg_refusals += 1;
                }
            }
        }
    }

    /// A mocap pose of the base, captured `latency_s` ago.
    pub fn mocap(&mut self, pose: &Pose, latency_s: f32) {
        let r = self.cfg.mocap_noise_m * self.cfg.mocap_noise_m;
        let p = pose.translation;
        for (axis, z) in self.axes.iter_mut().zip([p.x, p.y, p.z]) {
            axis.update([1.0, -latency_s], z, r, None);
        }
        // Orientation: pulled toward the mocap's (advanced by the gyro over the latency).
        let seen =
            (pose.rotation * Quat::from_scaled_axis(self.q.inverse() * self.angvel_world * latency_s)).normalize();
        let target = if self.q.dot(seen) < 0.0 { -seen } else { seen };
        self.q = self.q.slerp(target, self.cfg.orientation_gain).normalize();
    }

    pub fn estimate(&self) -> Estimate {
        let [x, y, z] = self.axes;
        Estimate {
            world_from_base: Pose::from_parts(Vec3::new(x.x[0], y.x[0], z.x[0]), self.q),
            linvel_world: Vec3::new(x.x[1], y.x[1], z.x[1]),
            angvel_world: self.angvel_world,
        }
    }

    /// Whether every number of the estimate is finite.
    pub fn is_finite(&self) -> bool {
        let e = self.estimate();
        e.world_from_base.translation.is_finite()
            && e.world_from_base.rotation.is_finite()
            && e.linvel_world.is_finite()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_axis_filter_follows_a_constant_velocity_from_noisy_positions() {
        let mut a = Axis::new(0.0, 0.0, 1e-4, 1.0);
        let mut rng = crate::rng::Rng::seed(3);
        let (dt, v) = (0.01f32, 1.0f32);
        for k in 1..=500 {
            a.predict(dt, 0.0, 0.25);
            let t = k as f32 * dt;
            a.update([1.0, 0.0], v * t + 0.002 * rng.normal(), 4e-6, None);
        }
        assert!((a.x[1] - v).abs() < 0.05, "{:?}", a.x);
        assert!((a.x[0] - 5.0).abs() < 0.01, "{:?}", a.x);
        // A late measurement, compensated: the filter is not pulled back by the latency.
        let mut b = a;
        for k in 501..=700 {
            b.predict(dt, 0.0, 0.25);
            let t = k as f32 * dt;
            b.update([1.0, -0.02], v * (t - 0.02), 4e-6, None);
        }
        assert!((b.x[0] - 7.0).abs() < 0.005, "{:?}", b.x);
    }
}
